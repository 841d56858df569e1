// SPDX-License-Identifier: MIT
// Minimal streaming JSON writer for the tools' --json output.
#include <math.h>
#include <stdio.h>

#include "json.h"
#include "validity.h"

void hav_json_init(hav_json *j, FILE *f)
{
	j->f = f;
	j->depth = 0;
	j->count[0] = 0;
}

static void str_out(FILE *f, const char *s)
{
	fputc('"', f);
	for (; *s; s++) {
		unsigned char c = (unsigned char)*s;
		if (c == '"' || c == '\\')
			fprintf(f, "\\%c", c);
		else if (c == '\n')
			fputs("\\n", f);
		else if (c == '\t')
			fputs("\\t", f);
		else if (c < 0x20)
			fprintf(f, "\\u%04x", c);
		else
			fputc(c, f);
	}
	fputc('"', f);
}

static void member(hav_json *j, const char *key)
{
	if (j->count[j->depth]++)
		fputc(',', j->f);
	if (key) {
		str_out(j->f, key);
		fputc(':', j->f);
	}
}

static void open_(hav_json *j, const char *key, char open, char close)
{
	member(j, key);
	fputc(open, j->f);
	if (j->depth < HAV_JSON_MAX_DEPTH - 1)
		j->depth++;
	j->count[j->depth] = 0;
	j->close[j->depth] = close;
}

void hav_json_obj(hav_json *j, const char *key) { open_(j, key, '{', '}'); }
void hav_json_arr(hav_json *j, const char *key) { open_(j, key, '[', ']'); }

void hav_json_end(hav_json *j)
{
	if (j->depth == 0)
		return;
	fputc(j->close[j->depth], j->f);
	if (--j->depth == 0)
		fputc('\n', j->f);
}

void hav_json_num(hav_json *j, const char *key, double v)
{
	member(j, key);
	if (isfinite(v))
		fprintf(j->f, "%.9g", v);
	else
		fputs("null", j->f);
}

void hav_json_int(hav_json *j, const char *key, long long v)
{
	member(j, key);
	fprintf(j->f, "%lld", v);
}

void hav_json_str(hav_json *j, const char *key, const char *s)
{
	member(j, key);
	if (s)
		str_out(j->f, s);
	else
		fputs("null", j->f);
}

void hav_json_bool(hav_json *j, const char *key, int v)
{
	member(j, key);
	fputs(v ? "true" : "false", j->f);
}

void hav_json_null(hav_json *j, const char *key)
{
	member(j, key);
	fputs("null", j->f);
}

void hav_json_flags(hav_json *j, const char *key, unsigned flags)
{
	hav_json_arr(j, key);
	for (int b = 0; b < HAV_FLAG_COUNT; b++)
		if (flags & (1u << b))
			hav_json_str(j, NULL, hav_validity_flag_name(b));
	hav_json_end(j);
}
