// SPDX-License-Identifier: MIT
// Tests of common/inifile: the loader of havacq.conf, havfleet.conf, havweb.conf and
// havvalve.conf (and the line reader havd.conf shares) refuses, with one line naming the file
// and line, what is no configuration file and what libinih would read otherwise than written.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "inifile.h"

static char dir[64];

static void setup(void)
{
	snprintf(dir, sizeof dir, "/tmp/havini.XXXXXX");
	cr_assert(mkdtemp(dir));
}

static void teardown(void)
{
	char cmd[128];
	snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
	cr_assert_eq(system(cmd), 0);
}

static const char *file(const char *name, const char *text, size_t len)
{
	static char path[8][128];
	static int k;
	char *p = path[k++ % 8];
	snprintf(p, 128, "%s/%s", dir, name);
	FILE *f = fopen(p, "w");
	cr_assert_not_null(f);
	cr_assert_eq(fwrite(text, 1, len, f), len);
	fclose(f);
	return p;
}

struct seen {
	int n;
	char last[128];
};

static int on_key(void *user, const char *section, const char *name, const char *value,
		  int line, char *err, size_t errlen)
{
	struct seen *s = user;
	(void)line;
	s->n++;
	snprintf(s->last, sizeof s->last, "[%s] %s = %s", section, name, value);
	if (!strcmp(name, "bad")) {
		snprintf(err, errlen, "[%s] bad: refused", section);
		return -1;
	}
	return 0;
}

#define TEXT(t) t, sizeof t - 1

/* The file of text is refused with an error starting "PATH" + expect, one line; keys >= 0:
 * that many keys reached the key function (none after the problem). */
static void expect_refused(size_t i, const char *text, size_t len, const char *expect, int keys)
{
	const char *p = file("c.conf", text, len);
	char err[700], want[200];
	struct seen s = {0};

	cr_assert_eq(hav_ini_parse_file(p, on_key, &s, err, sizeof err), -EINVAL, "case %zu loaded",
		     i);
	snprintf(want, sizeof want, "%s%s", p, expect);
	cr_assert(!strncmp(err, want, strlen(want)), "case %zu: \"%s\", want \"%s...\"", i, err,
		  want);
	cr_assert_null(strchr(err, '\n'));
	if (keys >= 0)
		cr_assert_eq(s.n, keys, "case %zu: %d keys", i, s.n);
}

Test(inifile, what_libinih_would_misread_is_refused_at_its_line, .init = setup,
     .fini = teardown)
{
	static const struct { const char *text; size_t len; const char *expect; } cases[] = {
		{TEXT("[a]\nkey = adaptive\0junk\n"), ":2: a NUL byte in the line"},
		{TEXT("[a]\nkey = abc\n  def\n"), ":3: a continuation line"},
		{TEXT("[a]\nkey = abc\n\t[b]\n"), ":3: a continuation line"},
		{TEXT("[a]\nnot a line\nbad = 1\n"), ":2: not an INI line"},
		{TEXT("[a]\nx = 1\nbad = 1\n  more\n"), ":3: [a] bad: refused"},
	};
	char err[700];
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
		expect_refused(i, cases[i].text, cases[i].len, cases[i].expect, -1);
	/* a long line */
	char longl[5000];
	memset(longl, 'x', sizeof longl);
	memcpy(longl, "[a]\nk = ", 8);
	longl[sizeof longl - 1] = '\n';
	const char *p = file("long.conf", longl, sizeof longl);
	cr_assert_eq(hav_ini_parse_file(p, on_key, &(struct seen){0}, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, ":2: line longer than"), "%s", err);
	/* what still loads: indented comments and blank lines, an indented first key of a
	 * section */
	struct seen s = {0};
	p = file("ok.conf", TEXT("[a]\n  ; a comment\n\n  k = 1\nj = 2\n   # another\n"));
	cr_assert_eq(hav_ini_parse_file(p, on_key, &s, err, sizeof err), 0, "%s", err);
	cr_assert_eq(s.n, 2);
	cr_assert_str_eq(s.last, "[a] j = 2");
}

Test(inifile, only_a_regular_file_or_a_link_to_one, .init = setup, .fini = teardown)
{
	char fifo[96], link[96], flink[96], sub[96], err[700];
	const char *good = file("good.conf", TEXT("[a]\nk = v\n"));
	snprintf(fifo, sizeof fifo, "%s/fifo.conf", dir);
	snprintf(link, sizeof link, "%s/link.conf", dir);
	snprintf(flink, sizeof flink, "%s/flink.conf", dir);
	snprintf(sub, sizeof sub, "%s/sub.conf", dir);
	cr_assert_eq(mkfifo(fifo, 0600), 0);
	cr_assert_eq(symlink(good, link), 0);
	cr_assert_eq(symlink(fifo, flink), 0);
	cr_assert_eq(mkdir(sub, 0700), 0);
	alarm(10); /* a FIFO waited on is a failure, not a hang */
	const struct { const char *path, *expect; } bad[] = {
		{fifo, ": a FIFO, not a regular file"},
		{flink, ": a FIFO, not a regular file"},
		{sub, ": a directory, not a regular file"},
		{"/dev/null", ": a character device, not a regular file"},
	};
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		char want[200];
		cr_assert_eq(hav_ini_parse_file(bad[i].path, on_key, &(struct seen){0}, err,
						sizeof err), -EINVAL, "%s loaded", bad[i].path);
		snprintf(want, sizeof want, "%s%s", bad[i].path, bad[i].expect);
		cr_assert_str_eq(err, want);
	}
	struct seen s = {0};
	cr_assert_eq(hav_ini_parse_file(link, on_key, &s, err, sizeof err), 0, "%s", err);
	cr_assert_str_eq(s.last, "[a] k = v");
	alarm(0);
}

Test(inifile, a_key_given_twice_is_refused_at_its_second_line, .init = setup, .fini = teardown)
{
	/* keys: how many reached the key function (none after the second) */
	static const struct { const char *text; size_t len; const char *expect; int keys; }
	cases[] = {
		{TEXT("[valve]\nsafe_pressure_pa = 40000\np_max_pa = 45000\nsafe_pressure_pa = 0\n"),
		 ":4: [valve] safe_pressure_pa: given again (first at line 2): a key is given once",
		 2},
		/* a section opened again is the same section */
		{TEXT("[a]\nk = 1\n[b]\nk = 2\n[a]\nk = 3\n"),
		 ":6: [a] k: given again (first at line 2)", 2},
		/* a key outside any section is not one of a section's */
		{TEXT("top = 1\n[x]\ny = 1\ntop = 2\ntop = 3\n"), ":5: [x] top: given again "
		 "(first at line 4)", 3},
		{TEXT("top = 1\ntop = 2\n"), ":2: top: given again (first at line 1)", 1},
		/* nothing after the second is read */
		{TEXT("[a]\nk = 1\nk = 2\nj = 3\nbad = 4\n"), ":3: [a] k: given again (first at "
		 "line 2)", 1},
	};
	char err[700], want[200];
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
		expect_refused(i, cases[i].text, cases[i].len, cases[i].expect, cases[i].keys);
	/* the same name in other sections, and 5000 distinct keys (the table grows), load */
	size_t cap = 5000 * 24 + 64, used = 0;
	char *big = malloc(cap);
	cr_assert_not_null(big);
	used += (size_t)snprintf(big + used, cap - used, "[a]\nk = 1\n[b]\nk = 1\n[c]\n");
	for (int i = 0; i < 5000; i++)
		used += (size_t)snprintf(big + used, cap - used, "key%d = %d\n", i, i);
	const char *p = file("big.conf", big, used);
	struct seen s = {0};
	cr_assert_eq(hav_ini_parse_file(p, on_key, &s, err, sizeof err), 0, "%s", err);
	cr_assert_eq(s.n, 5002);
	/* and after the table grew, a key held before it grew and the last one, each again,
	 * are refused at their line */
	static const struct { const char *line, *expect; } again[] = {
		{"key4999 = again\n", ":5006: [c] key4999: given again (first at line 5005)"},
		{"key0 = again\n", ":5006: [c] key0: given again (first at line 6)"},
		{"[a]\nk = again\n", ":5007: [a] k: given again (first at line 2)"},
	};
	for (size_t i = 0; i < sizeof again / sizeof again[0]; i++) {
		size_t u = used + (size_t)snprintf(big + used, cap - used, "%s", again[i].line);
		p = file("big2.conf", big, u);
		s = (struct seen){0};
		cr_assert_eq(hav_ini_parse_file(p, on_key, &s, err, sizeof err), -EINVAL);
		snprintf(want, sizeof want, "%s%s", p, again[i].expect);
		cr_assert(!strncmp(err, want, strlen(want)), "\"%s\", want \"%s\"", err, want);
	}
	free(big);
}
