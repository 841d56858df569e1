// SPDX-License-Identifier: MIT
// What a client takes from havd's configuration: DDS domain, topic prefix, runtime directory.
#ifndef HAV_CLIENTCFG_H
#define HAV_CLIENTCFG_H

#include <stddef.h>

#include <havtune/ids.h>

/** The daemon settings a client must agree on. */
typedef struct hav_client_config {
	long dds_domain;         /**< DDS domain 0..232, or -1 for Cyclone's default */
	char topic_prefix[HAV_TOPIC_PREFIX_MAX + 1]; /**< topic name prefix (havtune/ids.h) */
	char runtime_dir[256];   /**< havd's runtime directory (the producer socket's) */
	int env_runtime_bad;     /**< $HAV_RUNTIME_DIR refused and not (yet) overridden */
} hav_client_config;

/**
 * Fill c as havd would see it: built-in defaults, then the environment ($HAV_RUNTIME_DIR,
 * $HAV_TOPIC_PREFIX), then the file $HAV_CONFIG when set ([dds] domain, [dds] topic_prefix,
 * [daemon] runtime_dir; other keys are havd's and ignored here). Command-line options of
 * the client apply after this.
 * A runtime directory is taken whole (1..255 characters) or refused, never cut: a
 * $HAV_RUNTIME_DIR the file does not override, or the file's [daemon] runtime_dir.
 * @param err  receives "FILE:LINE: key: problem", "FILE: cannot open", "$HAV_TOPIC_PREFIX:
 *             ... is not ..." or "$HAV_RUNTIME_DIR: ... must be 1..255 characters"
 * @return 0, or -EINVAL (bad file or value, a $HAV_TOPIC_PREFIX that is not a prefix, a
 *         runtime directory too long; exit 2)
 */
int hav_client_config_load(hav_client_config *c, char *err, size_t errlen);

/**
 * $HAV_TOPIC_PREFIX into prefix when it is set (and not empty): every client's one reading.
 * @return 1 (copied), 0 (not set: prefix untouched), or -EINVAL with "$HAV_TOPIC_PREFIX:
 *         "..." is not ..." in err when it is not a topic prefix (never a fall-back)
 */
int hav_client_topic_prefix_env(char prefix[HAV_TOPIC_PREFIX_MAX + 1], char *err, size_t errlen);

#endif
