// SPDX-License-Identifier: MIT
// libFuzzer harness: what the programs parse from their command line and environment
// (common/cli.c, hav_channel_map_parse, the id and prefix rules of libhavtune). The input is
// one argument; each parser gets it.
#include <errno.h>
#include <math.h>
#include <string.h>

#include <havtune/ids.h>

#include "cli.h"
#include "fuzz.h"
#include "recording.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static char arg[4096];
	char err[1024];
	int map[HAV_CH_COUNT + 2];
	double d;
	long l;

	if (size >= sizeof arg)
		return 0;
	memcpy(arg, data, size);
	arg[size] = 0;

	err[0] = 0;
	if (hav_cli_duration(arg, "--exposure-time", &d, err, sizeof err) == 0)
		FZ_ASSERT(isfinite(d) && d >= 0, "duration \"%s\" = %g s", arg, d);
	else
		FZ_ASSERT(err[0] && fz_one_line(err, sizeof err), "not one line: %s", err);

	err[0] = 0;
	if (hav_cli_double(arg, "--fs", 1, 1e6, &d, err, sizeof err) == 0)
		FZ_ASSERT(isfinite(d) && d >= 1 && d <= 1e6, "\"%s\" = %g", arg, d);
	else
		FZ_ASSERT(err[0] && fz_one_line(err, sizeof err), "not one line: %s", err);

	err[0] = 0;
	if (hav_cli_long(arg, "--count", 0, 1000, &l, err, sizeof err) == 0)
		FZ_ASSERT(l >= 0 && l <= 1000, "\"%s\" = %ld", arg, l);
	else
		FZ_ASSERT(err[0] && fz_one_line(err, sizeof err), "not one line: %s", err);

	err[0] = 0;
	int n = hav_channel_map_parse(arg, map, HAV_CH_COUNT, err, sizeof err);
	if (n >= 0) {
		unsigned seen = 0;
		FZ_ASSERT(n >= 1 && n <= HAV_CH_COUNT, "\"%s\": %d channels", arg, n);
		for (int i = 0; i < n; i++) {
			FZ_ASSERT(map[i] >= -1 && map[i] < HAV_CH_COUNT, "slot %d", map[i]);
			if (map[i] < 0)
				continue;
			FZ_ASSERT(!(seen & (1u << map[i])), "\"%s\": slot %d twice", arg, map[i]);
			seen |= 1u << map[i];
		}
	} else {
		FZ_ASSERT(n == -EINVAL, "returned %d", n);
		FZ_ASSERT(err[0] && fz_one_line(err, sizeof err), "not one line: %s", err);
	}

	/* an embedded NUL ends the argument as exec would: the rules see the string before it */
	size_t len = strlen(arg);

	/* the quotation of hostile text: valid UTF-8 with nothing hav_cli_quote_escapes names,
	 * the whole quotation when it fits, else a prefix of it cut between characters and
	 * marked "..." */
	static char whole[4 * sizeof arg], part[40];
	hav_cli_quote(arg, whole, sizeof whole);
	for (size_t cap = 4; cap <= sizeof part; cap += 9) {
		hav_cli_quote(arg, part, cap);
		size_t pl = strnlen(part, cap);
		FZ_ASSERT(pl < cap, "not terminated within %zu", cap);
		for (size_t i = 0; i < pl;) {
			int cl = hav_utf8_char_len(part + i);
			FZ_ASSERT(cl > 0, "invalid UTF-8 at %zu of \"%s\"", i, part);
			const unsigned char *u = (const unsigned char *)part + i;
			unsigned cp = cl == 1 ? u[0] : u[0] & (0x7fu >> cl);
			for (int k = 1; k < cl; k++)
				cp = cp << 6 | (u[k] & 0x3fu);
			FZ_ASSERT(!hav_cli_quote_escapes(cp), "U+%04X left in \"%s\"", cp, part);
			i += (size_t)cl;
		}
		if (strlen(whole) < cap) {
			FZ_ASSERT(!strcmp(part, whole), "cut though it fits in %zu", cap);
		} else {
			FZ_ASSERT(pl >= 3 && !strcmp(part + pl - 3, "..."), "cut unmarked: %s", part);
			FZ_ASSERT(!strncmp(part, whole, pl - 3), "not a prefix: %s", part);
		}
	}
	if (hav_device_id_valid(arg)) {
		FZ_ASSERT(len >= 1 && len <= HAV_DEVICE_ID_MAX, "id of %zu bytes", len);
		for (size_t i = 0; i < len; i++)
			FZ_ASSERT(strchr("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
					 "0123456789._-", arg[i]), "id byte %#x",
				  (unsigned char)arg[i]);
	}
	if (hav_topic_prefix_valid(arg)) {
		FZ_ASSERT(len <= HAV_TOPIC_PREFIX_MAX, "prefix of %zu", len);
		for (size_t i = 0; i < len; i++)
			FZ_ASSERT(strchr("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
					 "0123456789_", arg[i]), "prefix byte %#x",
				  (unsigned char)arg[i]);
	}
	return 0;
}
