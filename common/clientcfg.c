// SPDX-License-Identifier: MIT
// What a client takes from havd's configuration: DDS domain, topic prefix, runtime directory.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <havtune/ids.h>

#include "cli.h"
#include "clientcfg.h"
#include "inifile.h"

/* One key of havd's file: the three a client takes, the rest are havd's own. */
static int on_key(void *user, const char *section, const char *name, const char *value,
		  int line, char *err, size_t errlen)
{
	hav_client_config *c = user;
	char q[200];

	(void)line; /* hav_ini_parse_file puts "PATH:LINE: " before err */
	if (!strcmp(section, "dds") && !strcmp(name, "domain")) {
		if (!strcmp(value, "default"))
			c->dds_domain = -1;
		else if (hav_cli_long(value, "domain", 0, 232, &c->dds_domain, err, errlen) < 0)
			return -1;
	} else if (!strcmp(section, "dds") && !strcmp(name, "topic_prefix")) {
		if (!hav_topic_prefix_valid(value)) {
			snprintf(err, errlen, "topic_prefix: \"%s\" is not " HAV_TOPIC_PREFIX_RULE,
				 hav_cli_quote(value, q, sizeof q));
			return -1;
		}
		snprintf(c->topic_prefix, sizeof c->topic_prefix, "%s", value);
	} else if (!strcmp(section, "daemon") && !strcmp(name, "runtime_dir")) {
		snprintf(c->runtime_dir, sizeof c->runtime_dir, "%s", value);
	}
	return 0;
}

int hav_client_topic_prefix_env(char prefix[HAV_TOPIC_PREFIX_MAX + 1], char *err, size_t errlen)
{
	const char *e = getenv("HAV_TOPIC_PREFIX");
	char q[200];

	if (!e || !*e)
		return 0;
	/* a bad one is an error, not a fall-back to the default: a test (or a second site)
	 * would land on the production topics */
	if (!hav_topic_prefix_valid(e)) {
		snprintf(err, errlen, "$HAV_TOPIC_PREFIX: \"%s\" is not " HAV_TOPIC_PREFIX_RULE,
			 hav_cli_quote(e, q, sizeof q));
		return -EINVAL;
	}
	snprintf(prefix, HAV_TOPIC_PREFIX_MAX + 1, "%s", e);
	return 1;
}

int hav_client_config_load(hav_client_config *c, char *err, size_t errlen)
{
	const char *e;

	memset(c, 0, sizeof *c);
	c->dds_domain = -1;
	snprintf(c->topic_prefix, sizeof c->topic_prefix, HAV_TOPIC_PREFIX_DEFAULT);
	snprintf(c->runtime_dir, sizeof c->runtime_dir, "/run/havd");
	if ((e = getenv("HAV_RUNTIME_DIR")) && *e)
		snprintf(c->runtime_dir, sizeof c->runtime_dir, "%s", e);
	if (hav_client_topic_prefix_env(c->topic_prefix, err, errlen) < 0)
		return -EINVAL;
	if (!(e = getenv("HAV_CONFIG")) || !*e)
		return 0;
	return hav_ini_parse_file(e, on_key, c, err, errlen) < 0 ? -EINVAL : 0;
}
