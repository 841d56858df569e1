// SPDX-License-Identifier: MIT
// Tests of lib/ids: the device-id and topic-prefix rules of the contract, edges and hostile input.
#include <stdint.h>
#include <string.h>

#include <criterion/criterion.h>

#include <havtune/ids.h>
#include <havtune/shm_abi.h>

Test(ids, device_id_accepts_the_rule)
{
	char max[HAV_DEVICE_ID_MAX + 1];

	cr_assert(hav_device_id_valid("a"));
	cr_assert(hav_device_id_valid("drill-7.site_A"));
	cr_assert(hav_device_id_valid("0.-_Zz9"));
	memset(max, 'x', HAV_DEVICE_ID_MAX);
	max[HAV_DEVICE_ID_MAX] = 0;
	cr_assert(hav_device_id_valid(max), "63 characters are allowed");
	cr_assert_eq(HAV_DEVICE_ID_MAX + 1, HAV_SHM_DEVICE_MAX, "the ABI's field holds the NUL");
}

Test(ids, device_id_refuses_everything_else)
{
	char big[HAV_DEVICE_ID_MAX + 2];
	static const char *const bad[] = {
		"", " ", "a b", "a ", " a", "a\nb", "a\tb", "a/b", "../x", "%s%n", "a*", "*",
		"\xc3\xa9t\xc3\xa9", "a\x7f", "a:b", "a,b", "a;b", "a\"b", "a\\b", "\x1b[31m",
	};

	cr_assert(!hav_device_id_valid(NULL));
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
		cr_assert(!hav_device_id_valid(bad[i]), "accepted \"%s\"", bad[i]);
	memset(big, 'x', HAV_DEVICE_ID_MAX + 1);
	big[HAV_DEVICE_ID_MAX + 1] = 0;
	cr_assert(!hav_device_id_valid(big), "64 characters must be refused, not cut");
}

Test(ids, topic_prefix)
{
	char max[HAV_TOPIC_PREFIX_MAX + 2];

	cr_assert(hav_topic_prefix_valid(HAV_TOPIC_PREFIX_DEFAULT));
	cr_assert(hav_topic_prefix_valid(""), "an empty prefix is allowed");
	cr_assert(hav_topic_prefix_valid("site_2_"));
	cr_assert(!hav_topic_prefix_valid(NULL));
	cr_assert(!hav_topic_prefix_valid("havtune/"));
	cr_assert(!hav_topic_prefix_valid("a-b"));
	cr_assert(!hav_topic_prefix_valid("a.b"));
	cr_assert(!hav_topic_prefix_valid("a b"));
	cr_assert(!hav_topic_prefix_valid("\xc3\xa9"));
	memset(max, 'p', HAV_TOPIC_PREFIX_MAX);
	max[HAV_TOPIC_PREFIX_MAX] = 0;
	cr_assert(hav_topic_prefix_valid(max));
	max[HAV_TOPIC_PREFIX_MAX] = 'p';
	max[HAV_TOPIC_PREFIX_MAX + 1] = 0;
	cr_assert(!hav_topic_prefix_valid(max), "32 characters must be refused");
}

/* esc ID: the escape of a NUL-terminated id in a buffer that never cuts it */
static const char *esc(const char *id)
{
	static char out[1024];
	size_t n = hav_device_id_escape(out, sizeof out, id, SIZE_MAX);
	cr_assert_eq(n, strlen(out), "the length returned is the length written when it fits");
	return out;
}

Test(ids, device_id_escape_hostile_ids)
{
	char id100[101];

	cr_assert_str_eq(esc("drill-7.site_A"), "drill-7.site_A", "a valid id is unchanged");
	cr_assert_str_eq(esc(""), "");
	cr_assert_str_eq(esc("a\nb"), "a\\nb", "a newline cannot forge a line");
	cr_assert_str_eq(esc("a\r\tb"), "a\\r\\tb");
	cr_assert_str_eq(esc("\xc3\xa9t\xc3\xa9"), "\\xc3\\xa9t\\xc3\\xa9", "non-ASCII as bytes");
	cr_assert_str_eq(esc("%s%n"), "%s%n", "printable stays (never a format)");
	cr_assert_str_eq(esc("a "), "a ", "a trailing space stays, the message quotes it");
	cr_assert_str_eq(esc("\"q\"\\"), "\\\"q\\\"\\\\", "quote and backslash escaped");
	cr_assert_str_eq(esc("\x1b[31m\x7f\x01"), "\\x1b[31m\\x7f\\x01", "ESC, DEL, controls");
	cr_assert_str_eq(esc(NULL), "(null)");
	memset(id100, 'x', 100);
	id100[100] = 0;
	cr_assert_str_eq(esc(id100), id100, "a long id is shown whole when it fits");
	for (int c = 1; c < 256; c++) {
		char in[2] = { (char)c, 0 };
		const char *o = esc(in);
		for (const char *p = o; *p; p++)
			cr_assert(*p >= 0x20 && *p < 0x7f, "byte 0x%02x escaped to a non-printable", c);
	}
}

Test(ids, device_id_escape_bounds)
{
	char out[HAV_DEVICE_ID_ESCAPED_SIZE], field[HAV_SHM_DEVICE_MAX], small[8];

	/* an ABI field without its NUL, every byte the longest escape: fits exactly */
	memset(field, 0x80, sizeof field);
	memset(out, 'Z', sizeof out);
	cr_assert_eq(hav_device_id_escape(out, sizeof out, field, sizeof field),
		     4 * sizeof field);
	cr_assert_eq(strlen(out), 4 * sizeof field, "nothing read past the field");
	cr_assert_str_eq(out + 4 * (sizeof field - 1), "\\x80");
	/* cut: whole escapes, then "..." */
	cr_assert_eq(hav_device_id_escape(small, sizeof small, "abcdefghij", SIZE_MAX), 10);
	cr_assert_str_eq(small, "abcd...");
	cr_assert_eq(hav_device_id_escape(small, sizeof small, "a\xff\xff", SIZE_MAX), 9);
	cr_assert_str_eq(small, "a...", "never half an escape");
	cr_assert_eq(hav_device_id_escape(small, 3, "abcdef", SIZE_MAX), 6);
	cr_assert_str_eq(small, "ab", "no room for the dots: cut");
	cr_assert_eq(hav_device_id_escape(small, 1, "abc", SIZE_MAX), 3);
	cr_assert_str_eq(small, "");
	cr_assert_eq(hav_device_id_escape(NULL, 0, "a\n", SIZE_MAX), 3, "measure only");
	cr_assert_eq(hav_device_id_escape(small, sizeof small, "abcdef", 2), 2, "idlen bounds");
	cr_assert_str_eq(small, "ab");
	cr_assert_eq(hav_device_id_escape(small, sizeof small, "abcdefg", SIZE_MAX), 7);
	cr_assert_str_eq(small, "abcdefg", "7 characters fit 8 bytes uncut");
}
