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
} hav_client_config;

/**
 * Fill c as havd would see it: built-in defaults, then the environment ($HAV_RUNTIME_DIR,
 * $HAV_TOPIC_PREFIX), then the file $HAV_CONFIG when set ([dds] domain, [dds] topic_prefix,
 * [daemon] runtime_dir; other keys are havd's and ignored here). Command-line options of
 * the client apply after this.
 * @param err  receives "FILE:LINE: key: problem" or "FILE: cannot open" on failure
 * @return 0, or -EINVAL (bad file or value; exit 2)
 */
int hav_client_config_load(hav_client_config *c, char *err, size_t errlen);

#endif
