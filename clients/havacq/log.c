// SPDX-License-Identifier: MIT
// havacq logging: one line per event on stderr, with sd-daemon priority prefixes under systemd.
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "havacq.h"

static const char *acq_log_device;

void acq_log_set_device(const char *id)
{
	acq_log_device = id;
}

void acq_log(int level, const char *fmt, ...)
{
	char line[1024], pre[8] = "";
	va_list ap;
	/* journald reads "<N>" as the priority; a terminal or a test log gets the plain line */
	int journal = getenv("JOURNAL_STREAM") != NULL;

	va_start(ap, fmt);
	vsnprintf(line, sizeof line, fmt, ap);
	va_end(ap);
	if (journal)
		snprintf(pre, sizeof pre, "<%d>", level);
	/* one write per line: stderr is unbuffered */
	fprintf(stderr, "%shavacq: %s%s%s\n", pre, acq_log_device ? acq_log_device : "",
		acq_log_device ? ": " : "", line);
}
