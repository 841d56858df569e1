// SPDX-License-Identifier: MIT
// The syntax of havtune's names: device ids and DDS topic prefixes (the one place they are ruled).
#ifndef HAVTUNE_IDS_H
#define HAVTUNE_IDS_H

#include <stddef.h>

#include <havtune/api.h>

/*
 * A device id names one tool's stream everywhere: the shared-memory header, the DDS keys, the
 * dose journal, the command line. It is 1..HAV_DEVICE_ID_MAX characters of [A-Za-z0-9._-]
 * (no space, no control or non-ASCII character, nothing a log line or a file name could be
 * forged with). Every program checks it at every entry point with hav_device_id_valid.
 *
 * A topic prefix goes before every topic name ("havtune_" + "exposure"): 0..HAV_TOPIC_PREFIX_MAX
 * characters of [A-Za-z0-9_], default HAV_TOPIC_PREFIX_DEFAULT; $HAV_TOPIC_PREFIX or the
 * configuration's [dds] topic_prefix changes it (a test domain, a second site on one network).
 */

/** Longest device id, characters (the ABI's field holds one more, the NUL). */
#define HAV_DEVICE_ID_MAX 63
/** The rule, for error messages: "device_id: \"x y\" is not " HAV_DEVICE_ID_RULE. */
#define HAV_DEVICE_ID_RULE "1..63 chars of [A-Za-z0-9._-]"
/** Operator ids (who holds a tool) have the device id's characters, up to this many (the
 *  shared-memory header's field holds one more, the NUL). */
#define HAV_OPERATOR_ID_MAX 47
/** The id reserved for the time nobody holds a tool. */
#define HAV_OPERATOR_UNASSIGNED "unassigned"
/** The operator id rule, for error messages. */
#define HAV_OPERATOR_ID_RULE "1..47 chars of [A-Za-z0-9._-], not \"unassigned\""
/** Longest topic prefix, characters. */
#define HAV_TOPIC_PREFIX_MAX 31
/** The rule, for error messages. */
#define HAV_TOPIC_PREFIX_RULE "0..31 chars of [A-Za-z0-9_]"
/** The prefix of every topic unless configured otherwise. */
#define HAV_TOPIC_PREFIX_DEFAULT "havtune_"

/**
 * Whether id is a valid device id.
 * @param id  NUL-terminated string, or NULL (not valid)
 * @return 1 when id is HAV_DEVICE_ID_RULE, else 0
 */
HAV_API int hav_device_id_valid(const char *id);

/** Size of a buffer that holds the escape of any HAV_SHM_DEVICE_MAX-byte field, NUL
 *  included (a byte takes at most 4 characters). */
#define HAV_DEVICE_ID_ESCAPED_SIZE (4 * (HAV_DEVICE_ID_MAX + 1) + 1)

/**
 * Write id as printable ASCII for a message or a log line, so that a hostile id (an invalid
 * one from a command line, a DDS command or a producer's hello) can neither forge a line nor
 * hide what it was. Bytes 0x20..0x7e are copied, but for the backslash and the double quote,
 * which get a backslash before them; newline, carriage return and tab become the two
 * characters \n, \r and \t; any other byte (control, DEL, non-ASCII: the UTF-8 of e-acute is
 * \xc3\xa9) becomes \xHH. A valid device id is written unchanged. Meant for every name of the
 * contract a message quotes (a topic prefix too). When the escape does not fit, out ends with
 * "..." after the last whole escaped byte that fits.
 * @param out     receives the escape, NUL-terminated whenever outlen > 0; may be NULL when
 *                outlen is 0 (to measure)
 * @param outlen  size of out, bytes, 0..SIZE_MAX; HAV_DEVICE_ID_ESCAPED_SIZE holds the escape
 *                of any ABI-sized field
 * @param id      the bytes to escape: up to the first NUL or idlen bytes, whichever comes
 *                first (a fixed-size field need not be terminated); NULL is written (null)
 * @param idlen   most bytes of id read, 0..SIZE_MAX (SIZE_MAX for a NUL-terminated string)
 * @return the length of the whole escape, without the NUL: >= outlen when out was cut
 */
HAV_API size_t hav_device_id_escape(char *out, size_t outlen, const char *id, size_t idlen);

/**
 * Whether id names an operator: 1..HAV_OPERATOR_ID_MAX of a device id's characters, and not
 * HAV_OPERATOR_UNASSIGNED.
 * @param id  NUL-terminated string, or NULL (not valid)
 * @return 1 when id is HAV_OPERATOR_ID_RULE, else 0
 */
HAV_API int hav_operator_id_valid(const char *id);

/** The rule of a model name (a tool's, a sensor's), for error messages. */
#define HAV_MODEL_RULE "chars of [A-Za-z0-9 ._/+()-], not starting or ending with a space"

/**
 * Whether s is a model name: 1..max characters of [A-Za-z0-9 ._/+()-] (a space inside, none
 * first or last): nothing that could forge a log line, a CSV field or a JSON string.
 * @param s    NUL-terminated string, or NULL (not valid)
 * @param max  longest accepted, characters
 * @return 1 when valid, else 0
 */
HAV_API int hav_model_valid(const char *s, size_t max);

/**
 * Whether prefix is a valid topic prefix.
 * @param prefix  NUL-terminated string, or NULL (not valid); "" is valid
 * @return 1 when prefix is HAV_TOPIC_PREFIX_RULE, else 0
 */
HAV_API int hav_topic_prefix_valid(const char *prefix);

#endif
