// SPDX-License-Identifier: MIT
// Device ids and topic prefixes (see havtune/ids.h).
#include <havtune/ids.h>
#include <havtune/shm_abi.h>

_Static_assert(HAV_DEVICE_ID_MAX + 1 == HAV_SHM_DEVICE_MAX, "the ABI's device_id field");

static int hav_ascii_alnum(char c)
{
	return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
}

HAV_API int hav_device_id_valid(const char *id)
{
	size_t n;

	if (!id)
		return 0;
	for (n = 0; id[n]; n++)
		if (n >= HAV_DEVICE_ID_MAX ||
		    !(hav_ascii_alnum(id[n]) || id[n] == '.' || id[n] == '_' || id[n] == '-'))
			return 0;
	return n > 0;
}

HAV_API int hav_topic_prefix_valid(const char *prefix)
{
	size_t n;

	if (!prefix)
		return 0;
	for (n = 0; prefix[n]; n++)
		if (n >= HAV_TOPIC_PREFIX_MAX || !(hav_ascii_alnum(prefix[n]) || prefix[n] == '_'))
			return 0;
	return 1;
}
