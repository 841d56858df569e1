// SPDX-License-Identifier: MIT
// havweb's configuration: one table of keys ([http] listen, assets, users, session_minutes,
// session_max_hours, tls_cert, tls_key, server_names, max_sessions, read; [dds] domain,
// topic_prefix; [store] path), the loopback rule of the listen address (another address only
// with TLS and a user file), and where the pages are.
#include <arpa/inet.h>
#include <strings.h>
#include <errno.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "clientcfg.h"
#include "havweb.h"
#include "inifile.h"

#ifndef HAV_DATADIR
#define HAV_DATADIR "/usr/local/share/havtune"
#endif

enum kind { K_LISTEN, K_ASSETS, K_USERS, K_SESSION, K_SESSION_MAX, K_CERT, K_KEY, K_DOMAIN,
	    K_PREFIX, K_STORE, K_NAMES, K_NSESS, K_READ };

static const char *const read_names[] = {"auto", "anyone", "logged_in"}; /* enum web_read */

struct key {
	const char *section, *name;
	enum kind kind;
};

static const struct key keys[] = {
	{"http", "listen", K_LISTEN},
	{"http", "assets", K_ASSETS},
	{"http", "users", K_USERS},
	{"http", "session_minutes", K_SESSION},
	{"http", "session_max_hours", K_SESSION_MAX},
	{"http", "max_sessions", K_NSESS},
	{"http", "tls_cert", K_CERT},
	{"http", "tls_key", K_KEY},
	{"http", "server_names", K_NAMES},
	{"http", "read", K_READ},
	{"dds", "domain", K_DOMAIN},
	{"dds", "topic_prefix", K_PREFIX},
	{"store", "path", K_STORE},
};

int web_opts_default(web_opts *o, char *err, size_t errlen)
{
	memset(o, 0, sizeof *o);
	snprintf(o->listen, sizeof o->listen, "%s", WEB_LISTEN_DEFAULT);
	o->dds_domain = -1;
	o->session_minutes = WEB_SESSION_MINUTES_DEFAULT;
	o->session_max_hours = WEB_SESSION_MAX_HOURS_DEFAULT;
	o->max_sessions = WEB_SESSIONS_DEFAULT;
	snprintf(o->store, sizeof o->store, "%s", WEB_STORE_DEFAULT);
	snprintf(o->prefix, sizeof o->prefix, "%s", HAV_TOPIC_PREFIX_DEFAULT);
	return hav_client_topic_prefix_env(o->prefix, err, errlen) < 0 ? -EINVAL : 0;
}

void web_config_print(const web_opts *o, FILE *out)
{
	for (size_t i = 0; i < sizeof keys / sizeof *keys; i++) {
		const struct key *k = &keys[i];
		fprintf(out, "%s.%s = ", k->section, k->name);
		switch (k->kind) {
		case K_LISTEN: fprintf(out, "%s\n", o->listen); break;
		case K_ASSETS: fprintf(out, "%s\n", o->assets); break;
		case K_USERS: fprintf(out, "%s\n", *o->users ? o->users : "none"); break;
		case K_SESSION: fprintf(out, "%g\n", o->session_minutes); break;
		case K_SESSION_MAX: fprintf(out, "%g\n", o->session_max_hours); break;
		case K_NSESS: fprintf(out, "%ld\n", o->max_sessions); break;
		case K_CERT: fprintf(out, "%s\n", *o->tls_cert ? o->tls_cert : "none"); break;
		case K_KEY: fprintf(out, "%s\n", *o->tls_key ? o->tls_key : "none"); break;
		case K_DOMAIN:
			if (o->dds_domain < 0)
				fprintf(out, "default\n");
			else
				fprintf(out, "%ld\n", o->dds_domain);
			break;
		case K_PREFIX: fprintf(out, "%s\n", o->prefix); break;
		case K_STORE: fprintf(out, "%s\n", *o->store ? o->store : "none"); break;
		case K_NAMES: fprintf(out, "%s\n", *o->server_names ? o->server_names : "none"); break;
		case K_READ: fprintf(out, "%s\n", read_names[o->read]); break;
		}
	}
}

int web_addr_loopback(const struct sockaddr_storage *ss)
{
	if (ss->ss_family == AF_INET)
		return (ntohl(((const struct sockaddr_in *)(const void *)ss)->sin_addr.s_addr) >> 24) ==
		       127;
	return ss->ss_family == AF_INET6 &&
	       IN6_IS_ADDR_LOOPBACK(&((const struct sockaddr_in6 *)(const void *)ss)->sin6_addr);
}

int web_listen_parse(const char *s, const char *what, int remote_ok, struct sockaddr_storage *ss,
		     char *err, size_t errlen)
{
	char host[64], q[80];
	const char *colon, *port;
	size_t hl;
	long p;

	memset(ss, 0, sizeof *ss);
	hav_cli_quote(s, q, sizeof q);
	if (s[0] == '[') {
		const char *end = strchr(s, ']');
		if (!end || end[1] != ':')
			goto form;
		hl = (size_t)(end - s - 1);
		if (hl >= sizeof host)
			goto form;
		memcpy(host, s + 1, hl);
		port = end + 2;
	} else {
		colon = strrchr(s, ':');
		if (!colon || strchr(s, ':') != colon)
			goto form;
		hl = (size_t)(colon - s);
		if (hl >= sizeof host)
			goto form;
		memcpy(host, s, hl);
		port = colon + 1;
	}
	host[hl] = 0;
	if (hav_cli_long(port, what, 0, 65535, &p, err, errlen) < 0)
		return -EINVAL;
	if (!strcmp(host, "localhost"))
		snprintf(host, sizeof host, "127.0.0.1");
	struct sockaddr_in *v4 = (struct sockaddr_in *)ss;
	struct sockaddr_in6 *v6 = (struct sockaddr_in6 *)ss;
	if (inet_pton(AF_INET, host, &v4->sin_addr) == 1) {
		v4->sin_family = AF_INET;
		v4->sin_port = htons((uint16_t)p);
	} else if (inet_pton(AF_INET6, host, &v6->sin6_addr) == 1) {
		v6->sin6_family = AF_INET6;
		v6->sin6_port = htons((uint16_t)p);
	} else {
		goto form;
	}
	if (web_addr_loopback(ss) || remote_ok)
		return 0;
	snprintf(err, errlen, "%s: \"%s\" is not a loopback address: havweb serves other hosts "
		 "only with TLS and a user file ([http] tls_cert, tls_key and users)", what, q);
	return -EINVAL;
form:
	snprintf(err, errlen, "%s: \"%s\" is not an address and port (expected 127.0.0.1:8470, "
		 "[::1]:8470 or localhost:8470)", what, q);
	return -EINVAL;
}

static int set_key(void *user, const char *section, const char *name, const char *value,
		   int line, char *err, size_t errlen)
{
	web_opts *o = user;
	struct sockaddr_storage ss;

	/* the parser prefixes FILE:LINE */
	for (size_t i = 0; i < sizeof keys / sizeof *keys; i++) {
		const struct key *k = &keys[i];
		if (strcmp(k->section, section) || strcmp(k->name, name))
			continue;
		switch (k->kind) {
		case K_LISTEN:
			/* the form here; another host's address once the whole file is read */
			if (strlen(value) >= sizeof o->listen) {
				snprintf(err, errlen, "listen: too long (expected 127.0.0.1:8470)");
				return -1;
			}
			if (web_listen_parse(value, name, 1, &ss, err, errlen) < 0)
				return -1;
			snprintf(o->listen, sizeof o->listen, "%s", value);
			o->listen_line = line;
			return 0;
		case K_USERS:
		case K_CERT:
		case K_KEY: {
			char *dst = k->kind == K_USERS ? o->users : k->kind == K_CERT ? o->tls_cert
										 : o->tls_key;
			if (!*value || strlen(value) >= PATH_MAX) {
				snprintf(err, errlen, "%s: expected a file", name);
				return -1;
			}
			snprintf(dst, PATH_MAX, "%s", value);
			return 0;
		}
		case K_SESSION:
			if (hav_cli_double(value, name, 0.01, 1440, &o->session_minutes, err,
					   errlen) < 0)
				return -1;
			return 0;
		case K_SESSION_MAX:
			return hav_cli_double(value, name, 0.001, 168, &o->session_max_hours, err,
					      errlen) < 0 ? -1 : 0;
		case K_READ:
			for (int r = 0; r < (int)(sizeof read_names / sizeof *read_names); r++)
				if (!strcmp(value, read_names[r])) {
					o->read = (enum web_read)r;
					return 0;
				}
			snprintf(err, errlen, "read: expected auto, anyone or logged_in");
			return -1;
		case K_NSESS:
			return hav_cli_long(value, name, 8, 4096, &o->max_sessions, err, errlen) < 0
				? -1 : 0;
		case K_ASSETS:
			if (!*value || strlen(value) >= sizeof o->assets) {
				snprintf(err, errlen, "assets: expected a folder (1..%zu chars)",
					 sizeof o->assets - 1);
				return -1;
			}
			snprintf(o->assets, sizeof o->assets, "%s", value);
			return 0;
		case K_DOMAIN:
			if (!strcmp(value, "default")) {
				o->dds_domain = -1;
				return 0;
			}
			if (hav_cli_long(value, name, 0, 232, &o->dds_domain, err, errlen) < 0)
				return -1;
			return 0;
		case K_PREFIX:
			if (!hav_topic_prefix_valid(value)) {
				snprintf(err, errlen,
					 "topic_prefix: \"%.40s\" is not " HAV_TOPIC_PREFIX_RULE, value);
				return -1;
			}
			snprintf(o->prefix, sizeof o->prefix, "%s", value);
			return 0;
		case K_NAMES:
			/* the host names a browser may call this server by (DNS rebinding) */
			if (strlen(value) >= sizeof o->server_names ||
			    strspn(value, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
				   "0123456789.-, ") != strlen(value)) {
				snprintf(err, errlen, "server_names: expected host names separated by "
					 "commas (letters, digits, . and -; at most %zu characters)",
					 sizeof o->server_names - 1);
				return -1;
			}
			snprintf(o->server_names, sizeof o->server_names, "%s",
				 strcmp(value, "none") ? value : "");
			return 0;
		case K_STORE:
			/* havfleet's file, opened read only; none: no history */
			if (!*value || strlen(value) >= sizeof o->store) {
				snprintf(err, errlen, "path: expected a file or none");
				return -1;
			}
			snprintf(o->store, sizeof o->store, "%s", strcmp(value, "none") ? value : "");
			return 0;
		}
	}
	snprintf(err, errlen, "[%.20s] %.40s: unknown key", section, name);
	return -1;
}

int web_config_load(web_opts *o, const char *path, char *err, size_t errlen)
{
	struct sockaddr_storage ss;
	char e[300];

	o->listen_line = 0;
	if (hav_ini_parse_file(path, set_key, o, err, errlen) < 0)
		return -EINVAL;
	if (o->listen_line && web_listen_parse(o->listen, "listen", web_remote_ok(o), &ss, e,
					       sizeof e) < 0) {
		snprintf(err, errlen, "%s:%d: %s", path, o->listen_line, e);
		return -EINVAL;
	}
	return 0;
}

int web_remote_ok(const web_opts *o)
{
	return *o->users && *o->tls_cert && *o->tls_key;
}

/* Whether DIR/index.html is there. */
static int has_index(const char *dir)
{
	char p[PATH_MAX + 16];

	snprintf(p, sizeof p, "%s/index.html", dir);
	return access(p, R_OK) == 0;
}

int web_assets_check(web_opts *o, char *err, size_t errlen)
{
	if (!*o->assets) {
		char exe[PATH_MAX], tree[PATH_MAX];
		ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
		/* a build's bin/ (build/bin/havweb, build/asan/bin/havweb): the pages of the same
		 * tree (it has clients/havweb/), never a stale installed copy */
		if (n > 0) {
			exe[n] = 0;
			for (int up = 1; up <= 4 && !*o->assets; up++) {
				char *sl = strrchr(exe, '/');
				if (!sl)
					break;
				*sl = 0;
				if (up < 3)
					continue;
				if (snprintf(tree, sizeof tree, "%s/clients/havweb/main.c", exe) <
					    (int)sizeof tree && access(tree, R_OK) == 0 &&
				    snprintf(tree, sizeof tree, "%s/web", exe) < (int)sizeof tree &&
				    has_index(tree))
					snprintf(o->assets, sizeof o->assets, "%s", tree);
			}
		}
		if (!*o->assets)
			snprintf(o->assets, sizeof o->assets, "%s/web", HAV_DATADIR);
	}
	if (!has_index(o->assets)) {
		snprintf(err, errlen, "assets %.200s: no index.html there (--assets DIR, or [http] "
			 "assets)", o->assets);
		return -ENOENT;
	}
	return 0;
}

int web_host_ok(const char *host, const char *names)
{
	char h[256], v4[4];
	const char *end;
	size_t n;

	if (!host || !*host || strlen(host) >= sizeof h)
		return 0;
	/* the port off: "[v6]:port", "name:port", "a.b.c.d:port" */
	if (host[0] == '[') {
		end = strchr(host, ']');
		if (!end || (end[1] && (end[1] != ':' || !end[2] ||
					strspn(end + 2, "0123456789") != strlen(end + 2))))
			return 0;
		n = (size_t)(end - host - 1);
		memcpy(h, host + 1, n);
		h[n] = 0;
		unsigned char v6[16];
		return inet_pton(AF_INET6, h, v6) == 1;
	}
	end = strchr(host, ':');
	n = end ? (size_t)(end - host) : strlen(host);
	if (end && (!end[1] || strspn(end + 1, "0123456789") != strlen(end + 1)))
		return 0;
	memcpy(h, host, n);
	h[n] = 0;
	/* an address is no name a page of another site can point at this server: DNS
	 * rebinding needs a name */
	if (inet_pton(AF_INET, h, v4) == 1 || !strcasecmp(h, "localhost"))
		return 1;
	for (const char *p = names; p && *p;) {
		size_t len;
		p += strspn(p, ", ");
		len = strcspn(p, ", ");
		if (len && len == n && !strncasecmp(p, h, n))
			return 1;
		p += len;
	}
	return 0;
}
