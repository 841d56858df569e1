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

/* A runtime directory whole or not at all: one cut would name another directory (havd's
 * [daemon] runtime_dir takes 1..255 characters). */
static int runtime_dir_set(char dst[256], const char *v, const char *what, char *err,
			   size_t errlen)
{
	char q[200];

	if (!*v || strlen(v) > 255) {
		snprintf(err, errlen, "%s: \"%s\" must be 1..255 characters", what,
			 hav_cli_quote(v, q, sizeof q));
		return -EINVAL;
	}
	memcpy(dst, v, strlen(v) + 1);
	return 0;
}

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
		if (runtime_dir_set(c->runtime_dir, value, "runtime_dir", err, errlen) < 0)
			return -1;
		c->env_runtime_bad = 0; /* the file's overrides the environment's */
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
	char env_err[300];
	const char *e;

	memset(c, 0, sizeof *c);
	c->dds_domain = -1;
	snprintf(c->topic_prefix, sizeof c->topic_prefix, HAV_TOPIC_PREFIX_DEFAULT);
	snprintf(c->runtime_dir, sizeof c->runtime_dir, "/run/havd");
	if ((e = getenv("HAV_RUNTIME_DIR")) && *e &&
	    runtime_dir_set(c->runtime_dir, e, "$HAV_RUNTIME_DIR", env_err, sizeof env_err) < 0)
		c->env_runtime_bad = 1; /* an error unless $HAV_CONFIG's file sets it */
	if (hav_client_topic_prefix_env(c->topic_prefix, err, errlen) < 0)
		return -EINVAL;
	if ((e = getenv("HAV_CONFIG")) && *e && hav_ini_parse_file(e, on_key, c, err, errlen) < 0)
		return -EINVAL;
	if (c->env_runtime_bad) {
		snprintf(err, errlen, "%s", env_err);
		return -EINVAL;
	}
	return 0;
}
