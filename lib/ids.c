// SPDX-License-Identifier: MIT
// Device ids and topic prefixes (see havtune/ids.h).
#include <stdint.h>
#include <string.h>

#include <havtune/ids.h>
#include <havtune/shm_abi.h>

_Static_assert(HAV_DEVICE_ID_MAX + 1 == HAV_SHM_DEVICE_MAX, "the ABI's device_id field");

static int ascii_alnum(char c)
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
		    !(ascii_alnum(id[n]) || id[n] == '.' || id[n] == '_' || id[n] == '-'))
			return 0;
	return n > 0;
}

HAV_API int hav_operator_id_valid(const char *id)
{
	return hav_device_id_valid(id) && strlen(id) <= HAV_OPERATOR_ID_MAX &&
	       strcmp(id, HAV_OPERATOR_UNASSIGNED) != 0;
}

HAV_API int hav_model_valid(const char *s, size_t max)
{
	size_t n;

	if (!s || !*s || *s == ' ')
		return 0;
	for (n = 0; s[n]; n++)
		if (n >= max || !(ascii_alnum(s[n]) || strchr(" ._/+()-", s[n])))
			return 0;
	return s[n - 1] != ' ';
}

HAV_API int hav_topic_prefix_valid(const char *prefix)
{
	size_t n;

	if (!prefix)
		return 0;
	for (n = 0; prefix[n]; n++)
		if (n >= HAV_TOPIC_PREFIX_MAX || !(ascii_alnum(prefix[n]) || prefix[n] == '_'))
			return 0;
	return 1;
}

/* The escape of one byte into e (at most 4 characters, no NUL); its length. */
static size_t escape_byte(char e[4], unsigned char c)
{
	static const char hex[] = "0123456789abcdef";

	switch (c) {
	case '\\': case '"': e[0] = '\\'; e[1] = (char)c; return 2;
	case '\n': e[0] = '\\'; e[1] = 'n'; return 2;
	case '\r': e[0] = '\\'; e[1] = 'r'; return 2;
	case '\t': e[0] = '\\'; e[1] = 't'; return 2;
	default: break;
	}
	if (c >= 0x20 && c < 0x7f) {
		e[0] = (char)c;
		return 1;
	}
	e[0] = '\\';
	e[1] = 'x';
	e[2] = hex[c >> 4];
	e[3] = hex[c & 0xf];
	return 4;
}

HAV_API size_t hav_device_id_escape(char *out, size_t outlen, const char *id, size_t idlen)
{
	size_t need = 0, w = 0, limit, i;
	char e[4];

	if (!id) {
		id = "(null)";
		idlen = SIZE_MAX;
	}
	for (i = 0; i < idlen && id[i]; i++)
		need += escape_byte(e, (unsigned char)id[i]);
	if (!outlen)
		return need;
	/* cut: whole escapes only, then "..." when there is room for it */
	limit = need < outlen ? need : outlen > 4 ? outlen - 4 : outlen - 1;
	for (i = 0; i < idlen && id[i]; i++) {
		size_t k = escape_byte(e, (unsigned char)id[i]);
		if (w + k > limit)
			break;
		memcpy(out + w, e, k);
		w += k;
	}
	if (need >= outlen && outlen > 4) {
		memcpy(out + w, "...", 3);
		w += 3;
	}
	out[w] = 0;
	return need;
}
