// SPDX-License-Identifier: MIT
// INI files with line numbers (inifile.h).
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include <ini.h>

#include "inifile.h"

struct ctx {
	FILE *f;
	const char *path;
	int line;    /* counted by the reader: Debian's libinih handler gets no line number */
	hav_ini_key_fn fn;
	void *user;
	char *err;
	size_t errlen;
	int bad;
};

static char *reader(char *str, int num, void *stream)
{
	struct ctx *x = stream;
	char *r = fgets(str, num, x->f);
	size_t len = r ? strlen(r) : 0;

	if (r)
		x->line++;
	/* libinih reads the rest of a longer line as a line of its own (the value cut, the rest a
	 * syntax error on a line that is not there): refuse the line instead, as havd.conf does */
	if (len + 1 == (size_t)num && r[len - 1] != '\n' && !feof(x->f) && !x->bad) {
		snprintf(x->err, x->errlen, "%s:%d: line longer than %d characters", x->path,
			 x->line, num - 2);
		x->bad = 1;
	}
	return r;
}

static int on_key(void *user, const char *section, const char *name, const char *value)
{
	struct ctx *x = user;
	char why[600];

	if (x->bad)
		return 1; /* the first problem is the one reported */
	if (x->fn(x->user, section, name, value, x->line, why, sizeof why) < 0) {
		snprintf(x->err, x->errlen, "%s:%d: %s", x->path, x->line, why);
		x->bad = 1;
	}
	return 1;
}

int hav_ini_parse_file(const char *path, hav_ini_key_fn fn, void *user, char *err,
		       size_t errlen)
{
	struct ctx x = { NULL, path, 0, fn, user, err, errlen, 0 };
	int rc;

	if (!(x.f = fopen(path, "r"))) {
		snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
		return -EINVAL;
	}
	rc = ini_parse_stream(reader, &x, on_key, &x);
	fclose(x.f); /* unchecked: read only */
	if (x.bad)
		return -EINVAL;
	if (rc > 0) {
		snprintf(err, errlen, "%s:%d: not an INI line (expected [section] or key = value)",
			 path, rc);
		return -EINVAL;
	}
	if (rc < 0) {
		snprintf(err, errlen, "%s: cannot read", path);
		return -EINVAL;
	}
	return 0;
}
