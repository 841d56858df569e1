// SPDX-License-Identifier: MIT
// INI files with line numbers (inifile.h).
#include <ctype.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <ini.h>

#include "cli.h"
#include "inifile.h"
#include "statefile.h"

/* The line reader given to ini_parse_stream (see inifile.h for what it refuses). */
struct ini_lines {
	FILE *f;
	char *buf;      /* getline's: the whole line, NUL bytes and all */
	size_t cap;
	int line;       /* lines read */
	int failed;     /* the line of the first problem, 0 none (the key function's too): nothing
			 * after it is read */
	int read_errno; /* a read failed: the file ends there but is no good */
	int key_seen;   /* a key since the last [section] (libinih's prev_name) */
	char why[600];  /* the problem at line failed */
};

/* Refuse a line libinih would misread: NULL ends its reading there (the line never reaches
 * it: a continuation's text must not become a value). */
static char *refuse(struct ini_lines *l, const char *why)
{
	snprintf(l->why, sizeof l->why, "%s", why);
	l->failed = l->line;
	return NULL;
}

static char *ini_read(char *str, int num, void *stream)
{
	struct ini_lines *l = stream;
	ssize_t n;
	size_t len;
	const char *t;

	if (l->failed)
		return NULL; /* the first problem is the one reported: nothing after it is read */
	errno = 0;
	if ((n = getline(&l->buf, &l->cap, l->f)) < 0) {
		/* not the end of the file: a read error, or no memory for the line */
		if (!feof(l->f))
			l->read_errno = errno ? errno : EIO;
		return NULL;
	}
	l->line++;
	len = (size_t)n;
	if (memchr(l->buf, '\0', len))
		return refuse(l, "a NUL byte in the line (not a text file?)");
	if (len && l->buf[len - 1] == '\n')
		len--;
	if (len > (size_t)num - 2) {
		char why[64];
		snprintf(why, sizeof why, "line longer than %d characters", num - 2);
		return refuse(l, why);
	}
	for (t = l->buf; isspace((unsigned char)*t); t++)
		;
	if (*t && !strchr(";#", *t)) {
		if (t > l->buf && l->key_seen)
			return refuse(l, "a continuation line (indented, after a key): not supported, "
					 "write the value on the key's line");
		if (*t == '[' && strchr(t, ']'))
			l->key_seen = 0;
		else if (strpbrk(t, "=:"))
			l->key_seen = 1;
	}
	memcpy(str, l->buf, len);
	str[len] = '\0';
	return str;
}

static FILE *ini_open(const char *path, char *err, size_t errlen)
{
	int fd = hav_conffile_open(path, err, errlen);
	FILE *f;

	if (fd < 0) {
		if (fd != -EINVAL) /* -EINVAL: err names the kind of file it is */
			snprintf(err, errlen, "%s: cannot open: %s", path, strerror(-fd));
		errno = -fd;
		return NULL;
	}
	if (!(f = fdopen(fd, "r"))) {
		int e = errno;
		snprintf(err, errlen, "%s: cannot open: %s", path, strerror(e));
		close(fd); /* unchecked: nothing was read */
		errno = e;
	}
	return f;
}

static int ini_verdict(const struct ini_lines *l, int rc, const char *path, char *err,
		       size_t errlen)
{
	if (l->read_errno) {
		snprintf(err, errlen, "%s:%d: cannot read: %s", path, l->line + 1,
			 strerror(l->read_errno));
		return -l->read_errno;
	}
	/* libinih's syntax error is the first problem when it comes before the reader's or the
	 * key's (which stop the reading at their line) */
	if (rc > 0 && (!l->failed || rc < l->failed)) {
		snprintf(err, errlen, "%s:%d: not an INI line (expected [section] or key = value)",
			 path, rc);
		return -EINVAL;
	}
	if (l->failed) {
		/* the problem may quote the file's text: a CR or another control character of
		 * it is shown as \\xNN, not sent to the terminal or the journal (tests/fuzz) */
		char q[4 * sizeof l->why];
		snprintf(err, errlen, "%s:%d: %s", path, l->failed, hav_cli_quote(l->why, q, sizeof q));
		return -EINVAL;
	}
	if (rc != 0) {
		/* -1 (no file) and -2 (no memory) of libinih; the file was opened before */
		snprintf(err, errlen, "%s: cannot parse (libinih error %d)", path, rc);
		return -EINVAL;
	}
	return 0;
}

/* The keys given so far, "SECTION\nNAME" in an open-addressed table with the line of each:
 * a key given twice is refused at its second line (last-wins let a second safe_pressure_pa
 * further down a file override the one a reader checked). */
struct ini_seen {
	char **key;
	int *line;
	size_t cap, n;
};

static uint64_t seen_hash(const char *s)
{
	uint64_t h = 1469598103934665603ull; /* FNV-1a */

	for (; *s; s++)
		h = (h ^ (unsigned char)*s) * 1099511628211ull;
	return h;
}

/* The line of an earlier key of the same section and name, 0 when it is new (and now held),
 * -ENOMEM */
static int seen_add(struct ini_seen *t, const char *section, const char *name, int line)
{
	size_t i, len = strlen(section) + strlen(name) + 2;
	char *k;

	if (2 * (t->n + 1) > t->cap) {
		size_t cap = t->cap ? 2 * t->cap : 64;
		char **key = calloc(cap, sizeof *key);
		int *ln = calloc(cap, sizeof *ln);
		if (!key || !ln) {
			free(key);
			free(ln);
			return -ENOMEM;
		}
		for (i = 0; i < t->cap; i++)
			if (t->key[i]) {
				size_t j = seen_hash(t->key[i]) & (cap - 1);
				while (key[j])
					j = (j + 1) & (cap - 1);
				key[j] = t->key[i];
				ln[j] = t->line[i];
			}
		free(t->key);
		free(t->line);
		t->key = key;
		t->line = ln;
		t->cap = cap;
	}
	if (!(k = malloc(len)))
		return -ENOMEM;
	snprintf(k, len, "%s\n%s", section, name);
	for (i = seen_hash(k) & (t->cap - 1); t->key[i]; i = (i + 1) & (t->cap - 1))
		if (!strcmp(t->key[i], k)) {
			free(k);
			return t->line[i];
		}
	t->key[i] = k;
	t->line[i] = line;
	t->n++;
	return 0;
}

static void seen_free(struct ini_seen *t)
{
	for (size_t i = 0; i < t->cap; i++)
		free(t->key[i]);
	free(t->key);
	free(t->line);
}

struct ctx {
	struct ini_lines l;
	struct ini_seen seen;
	const char *path;
	hav_ini_key_fn fn;
	void *user;
};

static int on_key(void *user, const char *section, const char *name, const char *value)
{
	struct ctx *x = user;
	int first;

	if (x->l.failed)
		return 1; /* the first problem is the one reported */
	if (!name)
		return 1; /* a new section (a libinih built to report them): not a key */
	if ((first = seen_add(&x->seen, section, name, x->l.line)) != 0) {
		/* the file's text in why is quoted by ini_verdict */
		if (first < 0)
			snprintf(x->l.why, sizeof x->l.why, "no memory for the keys read");
		else if (*section)
			snprintf(x->l.why, sizeof x->l.why, "[%s] %s: given again (first at line %d): "
				 "a key is given once", section, name, first);
		else
			snprintf(x->l.why, sizeof x->l.why, "%s: given again (first at line %d): a "
				 "key is given once", name, first);
		x->l.failed = x->l.line;
		return 1;
	}
	if (x->fn(x->user, section, name, value, x->l.line, x->l.why, sizeof x->l.why) < 0)
		x->l.failed = x->l.line;
	return 1;
}

int hav_ini_parse_file(const char *path, hav_ini_key_fn fn, void *user, char *err,
		       size_t errlen)
{
	struct ctx x = { .path = path, .fn = fn, .user = user };
	int rc;

	if (!(x.l.f = ini_open(path, err, errlen)))
		return errno == ENOENT || errno == EACCES ? -ENOENT : -EINVAL;
	rc = ini_parse_stream(ini_read, &x.l, on_key, &x);
	seen_free(&x.seen);
	free(x.l.buf);
	fclose(x.l.f); /* unchecked: read only */
	if ((rc = ini_verdict(&x.l, rc, path, err, errlen)) < 0)
		return -EINVAL;
	return 0;
}
