// SPDX-License-Identifier: MIT
// What a client takes from havd's configuration: DDS domain, topic prefix, runtime directory.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <havtune/ids.h>
#include <ini.h>

#include "cli.h"
#include "clientcfg.h"

struct ctx {
	hav_client_config *c;
	const char *path;
	char *err;
	size_t errlen;
	int bad;
	FILE *f;
	int line;   /* counted by the reader: this libinih's handler has no line number */
};

static char *reader(char *str, int num, void *stream)
{
	struct ctx *x = stream;
	char *r = fgets(str, num, x->f);
	if (r)
		x->line++;
	return r;
}

static int on_key(void *user, const char *section, const char *name, const char *value)
{
	struct ctx *x = user;
	const int lineno = x->line;
	char why[200];

	if (x->bad)
		return 1;
	if (!strcmp(section, "dds") && !strcmp(name, "domain")) {
		if (!strcmp(value, "default")) {
			x->c->dds_domain = -1;
		} else if (hav_cli_long(value, "domain", 0, 232, &x->c->dds_domain, why,
					sizeof why) < 0) {
			snprintf(x->err, x->errlen, "%s:%d: %s", x->path, lineno, why);
			x->bad = 1;
		}
	} else if (!strcmp(section, "dds") && !strcmp(name, "topic_prefix")) {
		if (!hav_topic_prefix_valid(value)) {
			snprintf(x->err, x->errlen, "%s:%d: topic_prefix: \"%s\" is not "
				 HAV_TOPIC_PREFIX_RULE, x->path, lineno, value);
			x->bad = 1;
		} else {
			snprintf(x->c->topic_prefix, sizeof x->c->topic_prefix, "%s", value);
		}
	} else if (!strcmp(section, "daemon") && !strcmp(name, "runtime_dir")) {
		snprintf(x->c->runtime_dir, sizeof x->c->runtime_dir, "%s", value);
	}
	return 1;
}

int hav_client_config_load(hav_client_config *c, char *err, size_t errlen)
{
	const char *e;
	struct ctx x = { c, NULL, err, errlen, 0, NULL, 0 };

	memset(c, 0, sizeof *c);
	c->dds_domain = -1;
	snprintf(c->topic_prefix, sizeof c->topic_prefix, HAV_TOPIC_PREFIX_DEFAULT);
	snprintf(c->runtime_dir, sizeof c->runtime_dir, "/run/havd");
	if ((e = getenv("HAV_RUNTIME_DIR")) && *e)
		snprintf(c->runtime_dir, sizeof c->runtime_dir, "%s", e);
	if ((e = getenv("HAV_TOPIC_PREFIX")) && *e && hav_topic_prefix_valid(e))
		snprintf(c->topic_prefix, sizeof c->topic_prefix, "%s", e);
	if (!(e = getenv("HAV_CONFIG")) || !*e)
		return 0;
	x.path = e;
	if (!(x.f = fopen(e, "r"))) {
		snprintf(err, errlen, "%s: cannot open (HAV_CONFIG): %s", e, strerror(errno));
		return -EINVAL;
	}
	int rc = ini_parse_stream(reader, &x, on_key, &x);
	fclose(x.f);
	if (x.bad)
		return -EINVAL;
	if (rc > 0) {
		snprintf(err, errlen, "%s:%d: not an INI line", e, rc);
		return -EINVAL;
	}
	return 0;
}
