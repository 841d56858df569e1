// SPDX-License-Identifier: MIT
// The syntax of havtune's names: device ids and DDS topic prefixes (the one place they are ruled).
#ifndef HAVTUNE_IDS_H
#define HAVTUNE_IDS_H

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

/**
 * Whether prefix is a valid topic prefix.
 * @param prefix  NUL-terminated string, or NULL (not valid); "" is valid
 * @return 1 when prefix is HAV_TOPIC_PREFIX_RULE, else 0
 */
HAV_API int hav_topic_prefix_valid(const char *prefix);

#endif
