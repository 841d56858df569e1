// SPDX-License-Identifier: MIT
// Tests of lib/ids: the device-id and topic-prefix rules of the contract, edges and hostile input.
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
