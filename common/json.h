// SPDX-License-Identifier: MIT
// Minimal streaming JSON writer for the tools' --json output (numbers, strings, nesting).
#ifndef HAV_JSON_H
#define HAV_JSON_H

#include <stdio.h>

#define HAV_JSON_MAX_DEPTH 16

typedef struct hav_json {
	FILE *f;
	int depth;
	int count[HAV_JSON_MAX_DEPTH]; /* members written at each level */
	char close[HAV_JSON_MAX_DEPTH]; /* '}' or ']' for each open level */
} hav_json;

/** Start writing to f (nothing is written yet). */
void hav_json_init(hav_json *j, FILE *f);
/** Open an object; key is NULL at top level or inside an array. */
void hav_json_obj(hav_json *j, const char *key);
/** Open an array; key is NULL inside an array. */
void hav_json_arr(hav_json *j, const char *key);
/** Close the innermost object or array; at depth 0 also writes a newline. */
void hav_json_end(hav_json *j);
/** A number (%.9g); non-finite values are written as null. */
void hav_json_num(hav_json *j, const char *key, double v);
/** An integer. */
void hav_json_int(hav_json *j, const char *key, long long v);
/** A string, escaped; NULL writes null. */
void hav_json_str(hav_json *j, const char *key, const char *s);
/** true/false. */
void hav_json_bool(hav_json *j, const char *key, int v);
/** null. */
void hav_json_null(hav_json *j, const char *key);
/** An array of the names of the validity flags set in flags (dsp/validity.h's table, the one
 *  havreplay and havtop print); a bit this build does not know is left out. */
void hav_json_flags(hav_json *j, const char *key, unsigned flags);

#endif
