// SPDX-License-Identifier: MIT
// havweb: the site's read-only web dashboard (fleet, people, alerts, one device) over DDS.
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <sodium.h>
#include <sys/stat.h>
#include <systemd/sd-daemon.h>

#include "cli.h"
#include "ddssec.h"
#include "havweb.h"

static volatile sig_atomic_t stop_flag;

static void on_signal(int sig)
{
	(void)sig;
	stop_flag = 1;
}

static void usage(FILE *f)
{
	fprintf(f,
		"usage: havweb [--config FILE] [--listen ADDR:PORT] [--assets DIR] [--dds-domain N]\n"
		"              [--prefix P] [--duration S] [--check-config] [--help]\n"
		"       havweb passwd --users FILE NAME viewer|supervisor   (password on stdin)\n"
		"The site's web dashboard: the fleet of devices, people's daily exposure, alerts and\n"
		"each device's trends, live (Server-Sent Events) from the DDS domain. Read-only for\n"
		"everyone; with a user file ([http] users) a supervisor logs in to acknowledge alerts\n"
		"and send commands. Another host than loopback only with TLS and a user file.\n"
		"  --config FILE      havweb(8) CONFIGURATION [$HAV_WEB_CONFIG; none: defaults]\n"
		"  --listen ADDR:PORT 127.0.0.0/8 or [::1] (another: TLS and users), port 0 any free\n"
		"                     [" WEB_LISTEN_DEFAULT "]\n"
		"  --assets DIR       the pages [the tree's web/ for a build, else " HAV_DATADIR "/web]\n"
		"  --dds-domain N     DDS domain id, 0..232 [the config's, else CycloneDDS default]\n"
		"  --prefix P         topic name prefix [the config's, else $HAV_TOPIC_PREFIX or\n"
		"                     \"havtune_\"]\n"
		"  --duration S       stop after S seconds (tests) [run until SIGTERM]\n"
		"  --check-config     print every setting as it would run, then exit 0 (2 if bad)\n"
		"DDS: CYCLONEDDS_URI as for havd. Exit 0 on SIGTERM/SIGINT, 2 on bad usage or\n"
		"config, 1 on failure.\n");
}

/* The address served, for the log line: http://127.0.0.1:8470/ or http://[::1]:8470/. */
static void url_of(const struct sockaddr_storage *ss, const char *scheme, unsigned port,
		   char *buf, size_t n)
{
	char a[INET6_ADDRSTRLEN] = "?";

	if (ss->ss_family == AF_INET6) {
		inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)ss)->sin6_addr, a, sizeof a);
		snprintf(buf, n, "%s://[%s]:%u/", scheme, a, port);
	} else {
		inet_ntop(AF_INET, &((const struct sockaddr_in *)ss)->sin_addr, a, sizeof a);
		snprintf(buf, n, "%s://%s:%u/", scheme, a, port);
	}
}

/* A PEM file whole (the TLS certificate or key), NUL-terminated; NULL with one line in err.
 * secret: a private key, which no one but its owner may read or write (group and others'
 * bits clear), as havd's DDS Security key. */
static char *read_pem(const char *path, const char *what, int secret, char *err, size_t errlen)
{
	struct stat st;
	char *buf;
	int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);

	if (fd < 0 || fstat(fd, &st) < 0 || !S_ISREG(st.st_mode) || st.st_size > (1 << 20)) {
		snprintf(err, errlen, "%s %.200s: %s", what, path,
			 fd < 0 ? strerror(errno) : "not a regular file of at most 1 MiB");
		if (fd >= 0)
			close(fd);
		return NULL;
	}
	if (secret && (st.st_mode & 077)) {
		snprintf(err, errlen, "%s %.200s: the private key is open to others (mode %04o; "
			 "chmod 600 it, or give it through systemd's LoadCredential=)", what, path,
			 (unsigned)(st.st_mode & 07777));
		close(fd);
		return NULL;
	}
	if (!(buf = calloc(1, (size_t)st.st_size + 1))) {
		close(fd);
		snprintf(err, errlen, "%s: no memory", what);
		return NULL;
	}
	ssize_t n = read(fd, buf, (size_t)st.st_size);
	close(fd);
	if (n != st.st_size || !strstr(buf, "-----BEGIN ")) {
		snprintf(err, errlen, "%s %.200s: not a PEM file", what, path);
		free(buf);
		return NULL;
	}
	return buf;
}

/* havweb passwd --users FILE NAME ROLE: the password from stdin (no echo on a terminal). */
static int do_passwd(int argc, char **argv)
{
	char pw[WEB_PASSWORD_MAX + 2], err[400];
	struct termios t0, t1;
	int tty = isatty(0), rc;

	if (argc != 6 || strcmp(argv[2], "--users")) {
		fprintf(stderr, "havweb: passwd: expected --users FILE NAME viewer|supervisor\n");
		return HAV_EXIT_USAGE;
	}
	if (sodium_init() < 0) {
		fprintf(stderr, "havweb: libsodium: cannot start\n");
		return HAV_EXIT_FAIL;
	}
	if (tty) {
		fprintf(stderr, "password for %s: ", argv[4]);
		if (tcgetattr(0, &t0) == 0) {
			t1 = t0;
			t1.c_lflag &= ~(tcflag_t)ECHO;
			(void)tcsetattr(0, TCSAFLUSH, &t1);
		}
	}
	char *got = fgets(pw, sizeof pw, stdin);
	if (tty) {
		(void)tcsetattr(0, TCSAFLUSH, &t0);
		fputc('\n', stderr);
	}
	if (!got)
		pw[0] = 0;
	pw[strcspn(pw, "\r\n")] = 0;
	rc = web_users_passwd(argv[3], argv[4], argv[5], pw, err, sizeof err);
	sodium_memzero(pw, sizeof pw);
	if (rc < 0) {
		fprintf(stderr, "havweb: passwd: %s\n", err);
		return rc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
	}
	printf("%s: %s %s (%s)\n", argv[3], rc ? "replaced" : "added", argv[4], argv[5]);
	return HAV_EXIT_OK;
}

/* Serve until a signal or the duration; 0, or 1 on a failure. */
static int run(const web_opts *o, const struct sockaddr_storage *ss, const web_users *users,
	       const char *cert, const char *key)
{
	web_model *m = web_model_create();
	web_history *hist = web_history_create(o->store);
	web_http *h = NULL;
	char err[400], url[96];
	struct timespec t0, t;
	const struct timespec tick = {0, 100000000L};

	if (!m || !hist) {
		web_log("no memory for the model");
		web_model_destroy(m);
		web_history_destroy(hist);
		return 1;
	}
	if (web_dds_start(m, o->dds_domain, o->prefix, err, sizeof err) < 0) {
		web_log("%s", err);
		web_model_destroy(m);
		web_history_destroy(hist);
		return 1;
	}
	if (!(h = web_http_start(ss, m, o, users, cert, key, hist))) {
		web_dds_stop(m);
		web_model_destroy(m);
		web_history_destroy(hist);
		return 1;
	}
	url_of(ss, cert ? "https" : "http", web_http_port(h), url, sizeof url);
	web_log("serving %s (pages from %s, topics %s*; %s; %s; history from %s)", url, o->assets,
		o->prefix, users && users->n ? "logins from the user file" : "read-only, no logins",
		o->read == WEB_READ_LOGGED_IN ? "read by logged-in users only" : "read by anyone",
		*o->store ? o->store : "no record store");
	sd_notify(0, "READY=1");
	clock_gettime(CLOCK_MONOTONIC, &t0);
	while (!stop_flag) {
		nanosleep(&tick, NULL);
		clock_gettime(CLOCK_MONOTONIC, &t);
		double up = (double)(t.tv_sec - t0.tv_sec) +
			    (double)(t.tv_nsec - t0.tv_nsec) * 1e-9;
		if (o->duration_s > 0 && up >= o->duration_s)
			break;
	}
	sd_notify(0, "STOPPING=1");
	/* the event streams end with the model, then the server stops its connections */
	web_dds_stop(m);
	web_http_stop(h);
	web_model_destroy(m);
	web_history_destroy(hist);
	web_log("stopped");
	return 0;
}

int main(int argc, char **argv)
{
	static const struct option opts[] = {
		{"config", required_argument, NULL, 'c'}, {"listen", required_argument, NULL, 'l'},
		{"assets", required_argument, NULL, 'a'},
		{"dds-domain", required_argument, NULL, 'd'},
		{"prefix", required_argument, NULL, 'p'},
		{"duration", required_argument, NULL, 't'},
		{"check-config", no_argument, NULL, 'k'}, {"help", no_argument, NULL, 'h'},
		{NULL, 0, NULL, 0}};
	const char *cfg = getenv("HAV_WEB_CONFIG"), *listen = NULL, *assets = NULL,
		   *prefix = NULL, *domain = NULL, *duration = NULL;
	struct sockaddr_storage ss;
	web_opts o;
	char err[400], q[80];
	int c, check = 0;

	if (argc > 1 && !strcmp(argv[1], "passwd"))
		return do_passwd(argc, argv);
	opterr = 0;
	while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
		switch (c) {
		case 'c': cfg = optarg; break;
		case 'l': listen = optarg; break;
		case 'a': assets = optarg; break;
		case 'd': domain = optarg; break;
		case 'p': prefix = optarg; break;
		case 't': duration = optarg; break;
		case 'k': check = 1; break;
		case 'h': usage(stdout); return HAV_EXIT_OK;
		default:
			fprintf(stderr,
				"havweb: %s: unknown option or missing value (see --help)\n",
				hav_cli_quote(argv[optind - 1], q, sizeof q));
			return HAV_EXIT_USAGE;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "havweb: unexpected argument \"%s\" (see --help)\n",
			hav_cli_quote(argv[optind], q, sizeof q));
		return HAV_EXIT_USAGE;
	}
	if (web_opts_default(&o, err, sizeof err) < 0 ||
	    (cfg && *cfg && web_config_load(&o, cfg, err, sizeof err) < 0)) {
		fprintf(stderr, "havweb: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	if (listen) {
		if (strlen(listen) >= sizeof o.listen) {
			fprintf(stderr, "havweb: --listen: too long (expected 127.0.0.1:8470)\n");
			return HAV_EXIT_USAGE;
		}
		snprintf(o.listen, sizeof o.listen, "%s", listen);
	}
	if (assets) {
		if (!*assets || strlen(assets) >= sizeof o.assets) {
			fprintf(stderr, "havweb: --assets: expected a folder\n");
			return HAV_EXIT_USAGE;
		}
		snprintf(o.assets, sizeof o.assets, "%s", assets);
	}
	if (prefix) {
		if (!hav_topic_prefix_valid(prefix)) {
			fprintf(stderr,
				"havweb: --prefix: \"%s\" is not " HAV_TOPIC_PREFIX_RULE "\n",
				hav_cli_quote(prefix, q, sizeof q));
			return HAV_EXIT_USAGE;
		}
		snprintf(o.prefix, sizeof o.prefix, "%s", prefix);
	}
	if ((domain &&
	     hav_cli_long(domain, "--dds-domain", 0, 232, &o.dds_domain, err, sizeof err) < 0) ||
	    (duration && hav_cli_double(duration, "--duration", 0.1, 1e9, &o.duration_s, err,
					sizeof err) < 0) ||
	    web_listen_parse(o.listen, listen ? "--listen" : "listen", web_remote_ok(&o), &ss, err,
			     sizeof err) < 0 ||
	    web_assets_check(&o, err, sizeof err) < 0) {
		fprintf(stderr, "havweb: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	if (!*o.tls_cert != !*o.tls_key) {
		fprintf(stderr, "havweb: [http] tls_cert and tls_key: both or neither\n");
		return HAV_EXIT_USAGE;
	}
	if (o.read == WEB_READ_AUTO) /* anyone on loopback, logged-in users on another host */
		o.read = web_addr_loopback(&ss) ? WEB_READ_ANYONE : WEB_READ_LOGGED_IN;
	if (o.read == WEB_READ_LOGGED_IN && !*o.users) {
		fprintf(stderr, "havweb: [http] read = logged_in: no one could read without a user "
			"file ([http] users)\n");
		return HAV_EXIT_USAGE;
	}
	if (sodium_init() < 0) {
		fprintf(stderr, "havweb: libsodium: cannot start\n");
		return HAV_EXIT_FAIL;
	}
	web_users users = {NULL, 0};
	char *cert = NULL, *key = NULL;
	if (*o.users && web_users_load(o.users, &users, err, sizeof err) < 0) {
		fprintf(stderr, "havweb: users %s\n", err);
		return HAV_EXIT_USAGE;
	}
	if (*o.tls_cert && (!(cert = read_pem(o.tls_cert, "tls_cert", 0, err, sizeof err)) ||
			    !(key = read_pem(o.tls_key, "tls_key", 1, err, sizeof err)))) {
		fprintf(stderr, "havweb: %s\n", err);
		free(cert);
		web_users_free(&users);
		return HAV_EXIT_USAGE;
	}
	if (check) {
		web_config_print(&o, stdout);
		free(cert);
		if (key)
			sodium_memzero(key, strlen(key));
		free(key);
		web_users_free(&users);
		return HAV_EXIT_OK;
	}
	/* a secured domain's files checked before DDS starts: one line and exit 2 when bad */
	if (hav_dds_security_check("havweb") < 0)
		return HAV_EXIT_USAGE;
	signal(SIGTERM, on_signal);
	signal(SIGINT, on_signal);
	signal(SIGPIPE, SIG_IGN);
	int rc = run(&o, &ss, &users, cert, key) ? HAV_EXIT_FAIL : HAV_EXIT_OK;
	free(cert);
	if (key)
		sodium_memzero(key, strlen(key));
	free(key);
	web_users_free(&users);
	return rc;
}
