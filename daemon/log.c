// SPDX-License-Identifier: MIT
// havd logging (see log.h).
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "log.h"

int hav_log_level = HAV_LOG_INFO;

void hav_log_write(int level, const char *fmt, ...)
{
	char line[1024];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(line, sizeof line, fmt, ap);
	va_end(ap);
	/* One write per line so that concurrent threads never interleave inside a line. */
	fprintf(stderr, "<%d>havd: %s\n", level, line);
}

int hav_log_level_parse(const char *s)
{
	static const struct { const char *name; int level; } t[] = {
		{"err", HAV_LOG_ERR}, {"error", HAV_LOG_ERR}, {"warning", HAV_LOG_WARN},
		{"warn", HAV_LOG_WARN}, {"notice", HAV_LOG_NOTICE}, {"info", HAV_LOG_INFO},
		{"debug", HAV_LOG_DEBUG},
	};

	for (size_t i = 0; i < sizeof t / sizeof t[0]; i++)
		if (!strcmp(s, t[i].name))
			return t[i].level;
	return -1;
}
