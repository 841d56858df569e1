// SPDX-License-Identifier: MIT
// havweb: the site's read-only web dashboard (fleet, people, alerts, one device) over DDS.
#include <errno.h>
#include <getopt.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <arpa/inet.h>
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
		"The site's read-only web dashboard: the fleet of devices, people's daily exposure,\n"
		"alerts and each device's trends, live (Server-Sent Events) from the DDS domain.\n"
		"Serves the loopback address only (a reverse proxy or an SSH tunnel for others).\n"
		"  --config FILE      havweb(8) CONFIGURATION [$HAV_WEB_CONFIG; none: defaults]\n"
		"  --listen ADDR:PORT 127.0.0.0/8 or [::1], port 0 any free [" WEB_LISTEN_DEFAULT "]\n"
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
static void url_of(const struct sockaddr_storage *ss, unsigned port, char *buf, size_t n)
{
	char a[INET6_ADDRSTRLEN] = "?";

	if (ss->ss_family == AF_INET6) {
		inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)ss)->sin6_addr, a, sizeof a);
		snprintf(buf, n, "http://[%s]:%u/", a, port);
	} else {
		inet_ntop(AF_INET, &((const struct sockaddr_in *)ss)->sin_addr, a, sizeof a);
		snprintf(buf, n, "http://%s:%u/", a, port);
	}
}

/* Serve until a signal or the duration; 0, or 1 on a failure. */
static int run(const web_opts *o, const struct sockaddr_storage *ss)
{
	web_model *m = web_model_create();
	web_http *h = NULL;
	char err[400], url[96];
	struct timespec t0, t;
	const struct timespec tick = {0, 100000000L};

	if (!m) {
		web_log("no memory for the model");
		return 1;
	}
	if (web_dds_start(m, o->dds_domain, o->prefix, err, sizeof err) < 0) {
		web_log("%s", err);
		web_model_destroy(m);
		return 1;
	}
	if (!(h = web_http_start(ss, o->assets, m))) {
		web_dds_stop(m);
		web_model_destroy(m);
		return 1;
	}
	url_of(ss, web_http_port(h), url, sizeof url);
	web_log("serving %s (pages from %s, topics %s*)", url, o->assets, o->prefix);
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
	web_opts_default(&o);
	if (cfg && *cfg && web_config_load(&o, cfg, err, sizeof err) < 0) {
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
	    web_listen_parse(o.listen, listen ? "--listen" : "listen", &ss, err, sizeof err) < 0 ||
	    web_assets_check(&o, err, sizeof err) < 0) {
		fprintf(stderr, "havweb: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	if (check) {
		web_config_print(&o, stdout);
		return HAV_EXIT_OK;
	}
	/* a secured domain's files checked before DDS starts: one line and exit 2 when bad */
	if (hav_dds_security_check("havweb") < 0)
		return HAV_EXIT_USAGE;
	signal(SIGTERM, on_signal);
	signal(SIGINT, on_signal);
	signal(SIGPIPE, SIG_IGN);
	return run(&o, &ss) ? HAV_EXIT_FAIL : HAV_EXIT_OK;
}
