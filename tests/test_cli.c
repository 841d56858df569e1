// SPDX-License-Identifier: MIT
// Tests of common/cli and json: strict parsing with messages, and JSON output.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "cli.h"
#include "clientcfg.h"
#include "json.h"

Test(cli, numbers)
{
	double d;
	long l;
	char err[128];
	cr_assert_eq(hav_cli_double("2.5e3", "--fs", 1, 1e6, &d, err, sizeof err), 0);
	HAV_CHECK_DELTA(d, 2500, 0);
	cr_assert_eq(hav_cli_double("2.5x", "--fs", 1, 1e6, &d, err, sizeof err), -EINVAL);
	cr_assert_str_eq(err, "--fs: \"2.5x\" is not a finite number");
	cr_assert_eq(hav_cli_double("nan", "--fs", 1, 1e6, &d, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_cli_double("", "--fs", 1, 1e6, &d, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_cli_double("0.5", "--fs", 1, 1e6, &d, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "out of range"));
	cr_assert_eq(hav_cli_long("12", "--seed", 0, 100, &l, err, sizeof err), 0);
	cr_assert_eq(l, 12);
	cr_assert_eq(hav_cli_long("1.5", "--seed", 0, 100, &l, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_cli_long("101", "--seed", 0, 100, &l, err, sizeof err), -EINVAL);
}

Test(cli, durations)
{
	double s;
	char err[128];
	const char *ok[] = { "2.5h", "90m", "90min", "3600s", "3600" };
	const double want[] = { 9000, 5400, 5400, 3600, 3600 };
	for (int i = 0; i < 5; i++) {
		cr_assert_eq(hav_cli_duration(ok[i], "--exposure-time", &s, err, sizeof err), 0);
		HAV_CHECK_DELTA(s, want[i], 0);
	}
	/* 1e308 h is finite as a number and infinite in seconds (found by tests/fuzz/fuzz_cli) */
	const char *bad[] = { "", "h", "2x", "-1h", "1hh", "inf", "1e308h", "1e307m" };
	for (int i = 0; i < 8; i++) {
		cr_assert_eq(hav_cli_duration(bad[i], "--exposure-time", &s, err, sizeof err), -EINVAL,
			     "accepted \"%s\"", bad[i]);
		cr_assert(strstr(err, "expected e.g. 2.5h"), "%s", err);
	}
}

/* An argument is quoted in the message with its control characters shown (fuzz_cli). */
Test(cli, messages_are_one_line)
{
	double d;
	long l;
	char err[128];
	cr_assert_eq(hav_cli_double("1\n2", "--fs", 1, 1e6, &d, err, sizeof err), -EINVAL);
	cr_assert_str_eq(err, "--fs: \"1\\x0a2\" is not a finite number");
	cr_assert_eq(hav_cli_long("1\r", "--count", 0, 9, &l, err, sizeof err), -EINVAL);
	cr_assert_str_eq(err, "--count: \"1\\x0d\" is not an integer");
	cr_assert_eq(hav_cli_duration("2\nh", "--exposure-time", &d, err, sizeof err), -EINVAL);
	cr_assert(!strncmp(err, "--exposure-time: \"2\\x0ah\" is not", 30), "%s", err);
	/* strtod and strtol skip leading white space, a line feed too: out of range, quoted */
	cr_assert_eq(hav_cli_double("\n5e6", "--fs", 1, 1e6, &d, err, sizeof err), -EINVAL);
	cr_assert(!strchr(err, '\n'), "%s", err);
	cr_assert_eq(hav_cli_long("\n99", "--count", 0, 9, &l, err, sizeof err), -EINVAL);
	cr_assert(!strchr(err, '\n'), "%s", err);
}

Test(cli, quote_shows_control_characters_and_cuts)
{
	char q[16], big[64];
	cr_assert_str_eq(hav_cli_quote("plain", q, sizeof q), "plain");
	cr_assert_str_eq(hav_cli_quote("a\rb\nc\x7f", big, sizeof big), "a\\x0db\\x0ac\\x7f");
	cr_assert_str_eq(hav_cli_quote(NULL, q, sizeof q), "");
	/* all of it when it fits exactly; else cut between characters, with a marker */
	cr_assert_str_eq(hav_cli_quote("0123456789abcde", q, sizeof q), "0123456789abcde");
	cr_assert_str_eq(hav_cli_quote("0123456789abcdef", q, sizeof q), "0123456789ab...");
	cr_assert_str_eq(hav_cli_quote("\t\t\t\t", q, sizeof q), "\\x09\\x09\\x09...");
	cr_assert_str_eq(hav_cli_quote("\t", q, 6), "\\x09");
	cr_assert_str_eq(hav_cli_quote("\t\t", q, 6), "...");
	cr_assert_str_eq(hav_cli_quote("ab", q, 2), "");
	/* a UTF-8 character is never cut in two: e-acute's two bytes or none */
	cr_assert_str_eq(hav_cli_quote("0123456789a\xc3\xa9xyz", q, sizeof q), "0123456789a...");
	cr_assert_str_eq(hav_cli_quote("0123456789\xc3\xa9wxyz", q, sizeof q),
			 "0123456789\xc3\xa9...");
	/* UTF-8 is left as it is: only what breaks or rewrites a line is escaped */
	cr_assert_str_eq(hav_cli_quote("m/s\xc2\xb2", q, sizeof q), "m/s\xc2\xb2");
	cr_assert_str_eq(hav_cli_quote("\xe2\x82\xac\xf0\x9f\x94\xa7", q, sizeof q),
			 "\xe2\x82\xac\xf0\x9f\x94\xa7");
	/* the C1 CSI, raw (not UTF-8) and as U+009B; a stray continuation byte; a sequence
	 * cut short by the end; an overlong slash; a surrogate; a right-to-left override */
	cr_assert_str_eq(hav_cli_quote("a\x9b" "31m", big, sizeof big), "a\\x9b31m");
	cr_assert_str_eq(hav_cli_quote("a\xc2\x9b" "31m", big, sizeof big), "a\\xc2\\x9b31m");
	cr_assert_str_eq(hav_cli_quote("\x80z", big, sizeof big), "\\x80z");
	cr_assert_str_eq(hav_cli_quote("z\xe2\x82", big, sizeof big), "z\\xe2\\x82");
	cr_assert_str_eq(hav_cli_quote("\xc0\xaf", big, sizeof big), "\\xc0\\xaf");
	cr_assert_str_eq(hav_cli_quote("\xed\xa0\x80", big, sizeof big), "\\xed\\xa0\\x80");
	cr_assert_str_eq(hav_cli_quote("id\xe2\x80\xaegnp.exe", big, sizeof big),
			 "id\\xe2\\x80\\xaegnp.exe");
	cr_assert_str_eq(hav_cli_quote("a\xe2\x80\xa8z", big, sizeof big), "a\\xe2\\x80\\xa8z");
	/* the ranges' edges, escaped inside and kept just outside */
	static const struct {
		const char *in, *out;
	} edge[] = {
		{ "\xc2\x9f", "\\xc2\\x9f" },	     { "\xc2\xa0", "\xc2\xa0" },
		{ "\x1f", "\\x1f" },		     { " ", " " },
		{ "~", "~" },			     { "\xd8\x9c", "\\xd8\\x9c" },
		{ "\xd8\x9b", "\xd8\x9b" },	     { "\xe2\x80\x8a", "\xe2\x80\x8a" },
		{ "\xe2\x80\x8b", "\\xe2\\x80\\x8b" }, { "\xe2\x80\x8f", "\\xe2\\x80\\x8f" },
		{ "\xe2\x80\x90", "\xe2\x80\x90" }, { "\xe2\x80\xa7", "\xe2\x80\xa7" },
		{ "\xe2\x80\xae", "\\xe2\\x80\\xae" }, { "\xe2\x80\xaf", "\xe2\x80\xaf" },
		{ "\xe2\x81\xa5", "\xe2\x81\xa5" }, { "\xe2\x81\xa6", "\\xe2\\x81\\xa6" },
		{ "\xe2\x81\xa9", "\\xe2\\x81\\xa9" }, { "\xe2\x81\xaa", "\xe2\x81\xaa" },
		{ "\xef\xbb\xbf", "\\xef\\xbb\\xbf" }, { "\xef\xbb\xbe", "\xef\xbb\xbe" },
	};
	for (size_t k = 0; k < sizeof edge / sizeof edge[0]; k++)
		cr_assert_str_eq(hav_cli_quote(edge[k].in, big, sizeof big), edge[k].out, "edge %zu",
				 k);
	cr_assert(hav_cli_quote_escapes(0x9b) && hav_cli_quote_escapes(0x202e));
	cr_assert(!hav_cli_quote_escapes(0xe9) && !hav_cli_quote_escapes(0x10ffff));
}

Test(cli, utf8_char_len)
{
	cr_assert_eq(hav_utf8_char_len(""), 0);
	cr_assert_eq(hav_utf8_char_len("a"), 1);
	cr_assert_eq(hav_utf8_char_len("\xc3\xa9"), 2);
	cr_assert_eq(hav_utf8_char_len("\xe2\x82\xac"), 3);
	cr_assert_eq(hav_utf8_char_len("\xf0\x9f\x94\xa7"), 4);
	cr_assert_eq(hav_utf8_char_len("\xf4\x8f\xbf\xbf"), 4); /* U+10FFFF */
	cr_assert_eq(hav_utf8_char_len("\xf4\x90\x80\x80"), 0); /* past it */
	cr_assert_eq(hav_utf8_char_len("\xf5\x80\x80\x80"), 0);
	cr_assert_eq(hav_utf8_char_len("\xc1\xbf"), 0);	 /* overlong */
	cr_assert_eq(hav_utf8_char_len("\xe0\x9f\xbf"), 0); /* overlong */
	cr_assert_eq(hav_utf8_char_len("\xf0\x8f\xbf\xbf"), 0);
	cr_assert_eq(hav_utf8_char_len("\xed\xbf\xbf"), 0); /* surrogate */
	cr_assert_eq(hav_utf8_char_len("\xbf"), 0);
	cr_assert_eq(hav_utf8_char_len("\xe2\x82"), 0); /* cut short by the NUL */
	cr_assert_eq(hav_utf8_char_len("\xe2" "a" "\x82"), 0);
}

Test(json, writes_valid_nested_json)
{
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);
	hav_json j;
	hav_json_init(&j, f);
	hav_json_obj(&j, NULL);
	hav_json_num(&j, "a", 1.5);
	hav_json_num(&j, "nan", NAN);
	hav_json_int(&j, "i", -3);
	hav_json_str(&j, "s", "q\"\\\n");
	hav_json_str(&j, "n", NULL);
	hav_json_arr(&j, "arr");
	hav_json_bool(&j, NULL, 1);
	hav_json_obj(&j, NULL);
	hav_json_null(&j, "z");
	hav_json_end(&j);
	hav_json_end(&j);
	hav_json_end(&j);
	fclose(f);
	cr_assert_str_eq(buf, "{\"a\":1.5,\"nan\":null,\"i\":-3,\"s\":\"q\\\"\\\\\\n\",\"n\":null,"
			      "\"arr\":[true,{\"z\":null}]}\n");
	free(buf);
}

#include "series.h"

Test(series, grows_and_keeps_every_row)
{
	hav_series s;
	hav_series_init(&s, 3);
	for (int i = 0; i < 10000; i++) {
		const double row[3] = { i, 2.0 * i, -i };
		cr_assert_eq(hav_series_add(&s, row), 0);
	}
	cr_assert_eq(s.n, 10000u);
	cr_assert(s.cap >= s.n);
	for (int i = 0; i < 10000; i += 997)
		cr_assert(s.col[0][i] == i && s.col[1][i] == 2.0 * i && s.col[2][i] == -i);
	hav_series_free(&s);
	cr_assert_eq(s.n, 0u);
	cr_assert_null(s.col[0]);
	hav_series_init(&s, 99);
	cr_assert_eq(s.ncol, HAV_SERIES_MAX_COLS, "clamped");
	hav_series_free(NULL);
}

/* What a client takes of havd's settings: a $HAV_TOPIC_PREFIX that is not a prefix is an
 * error naming it, never a silent fall-back to the default prefix (the production topics) */
Test(clientcfg, a_bad_topic_prefix_in_the_environment_is_an_error)
{
	hav_client_config c;
	char err[256];
	unsetenv("HAV_CONFIG");
	setenv("HAV_TOPIC_PREFIX", "site2_", 1);
	cr_assert_eq(hav_client_config_load(&c, err, sizeof err), 0);
	cr_assert_str_eq(c.topic_prefix, "site2_");
	setenv("HAV_TOPIC_PREFIX", "bad-prefix\x1b[2J", 1);
	cr_assert_eq(hav_client_config_load(&c, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "$HAV_TOPIC_PREFIX: \"bad-prefix\\x1b[2J\" is not"), "%s", err);
	cr_assert(!strchr(err, '\n') && !strchr(err, '\x1b'), "%s", err);
	unsetenv("HAV_TOPIC_PREFIX");
	cr_assert_eq(hav_client_config_load(&c, err, sizeof err), 0);
	cr_assert_str_eq(c.topic_prefix, HAV_TOPIC_PREFIX_DEFAULT);
}

/* A runtime directory is taken whole or refused: one cut at the buffer would name another
 * directory. A $HAV_RUNTIME_DIR the $HAV_CONFIG file overrides is not used. */
Test(clientcfg, a_runtime_dir_too_long_is_refused_not_cut)
{
	hav_client_config c;
	char err[512], longv[400], path[] = "/tmp/havclientcfg.XXXXXX";
	memset(longv, 'r', sizeof longv - 1);
	longv[0] = '/';
	longv[sizeof longv - 1] = '\0';
	unsetenv("HAV_CONFIG");
	unsetenv("HAV_TOPIC_PREFIX");
	setenv("HAV_RUNTIME_DIR", longv, 1);
	cr_assert_eq(hav_client_config_load(&c, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "$HAV_RUNTIME_DIR: \"/rrr") == err &&
		  strstr(err, "...\" must be 1..255 characters"), "%s", err);
	/* the file's [daemon] runtime_dir overrides it */
	int fd = mkstemp(path);
	cr_assert(fd >= 0);
	FILE *f = fdopen(fd, "w");
	fputs("[daemon]\nruntime_dir = /tmp/rt\n", f);
	fclose(f);
	setenv("HAV_CONFIG", path, 1);
	cr_assert_eq(hav_client_config_load(&c, err, sizeof err), 0, "%s", err);
	cr_assert_str_eq(c.runtime_dir, "/tmp/rt");
	/* and an empty one in the file is refused at its line (a line cannot hold 256) */
	f = fopen(path, "w");
	fputs("[daemon]\nruntime_dir =\n", f);
	fclose(f);
	unsetenv("HAV_RUNTIME_DIR");
	cr_assert_eq(hav_client_config_load(&c, err, sizeof err), -EINVAL);
	char want[128];
	snprintf(want, sizeof want, "%s:2: runtime_dir: \"\" must be 1..255 characters", path);
	cr_assert_str_eq(err, want);
	unlink(path);
	unsetenv("HAV_CONFIG");
	setenv("HAV_RUNTIME_DIR", "/tmp/x", 1);
	cr_assert_eq(hav_client_config_load(&c, err, sizeof err), 0, "%s", err);
	cr_assert_str_eq(c.runtime_dir, "/tmp/x");
	unsetenv("HAV_RUNTIME_DIR");
}
