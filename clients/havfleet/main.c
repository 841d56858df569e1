// SPDX-License-Identifier: MIT
// havfleet: a person's daily exposure across the tools and hosts of a site, and its alerts.
#include <errno.h>
#include <getopt.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "ddssec.h"
#include "havfleet.h"

static volatile sig_atomic_t stop_flag;

static void on_signal(int sig)
{
	(void)sig;
	stop_flag = 1;
}

static void usage(FILE *f)
{
	fprintf(f,
		"usage: havfleet [--config FILE] [--prefix P] [--domain N] [--duration S]\n"
		"                [--check-config] [--help]\n"
		"       havfleet seal [--day DAY] [--config FILE] [--db FILE]\n"
		"       havfleet verify [--db FILE] [--key PUB] [--config FILE]\n"
		"       havfleet history --operator ID | --device ID [--from DAY] [--to DAY]\n"
		"                        [--json|--csv] [--db FILE] [--config FILE]\n"
		"       havfleet report --operator ID --day DAY [--to DAY] --out FILE.pdf|.svg\n"
		"                       [--key PUB] [--db FILE] [--config FILE]\n"
		"       havfleet prune [--before DAY] [--export FILE] [--db FILE] [--config FILE]\n"
		"Joins the partial exposures every havd on the DDS domain publishes into each\n"
		"person's daily exposure (A(8) = sqrt(sum A_i(8)^2), points, time left to the EAV and\n"
		"ELV) and alerts (approaching the EAV, EAV, ELV, doubtful measurements, actuator\n"
		"faults), published on the operator and alert topics. Any number may run.\n"
		"With [store] enabled it keeps every row in a sealed record store (docs/records.md):\n"
		"seal closes a day, verify checks the chain, history prints the rows, report\n"
		"writes a day's assessment (PDF or SVG), prune moves old sealed days to an export.\n"
		"  --config FILE   havfleet.conf(5) [$HAV_FLEET_CONFIG; none: built-in defaults]\n"
		"  --prefix P      topic name prefix [the config's, else $HAV_TOPIC_PREFIX or \"havtune_\"]\n"
		"  --domain N      DDS domain id, 0..232 [the config's, else CycloneDDS default]\n"
		"  --duration S    stop after S seconds (tests) [run until SIGTERM]\n"
		"  --check-config  print every setting as it would run, then exit 0 (2 if bad)\n"
		"DDS: CYCLONEDDS_URI as for havd. Exit 0 on SIGTERM/SIGINT, 2 on bad usage or\n"
		"config, 1 on failure.\n");
}

int main(int argc, char **argv)
{
	static const struct option opts[] = {
		{"config", required_argument, NULL, 'c'}, {"prefix", required_argument, NULL, 'p'},
		{"domain", required_argument, NULL, 'd'}, {"duration", required_argument, NULL, 't'},
		{"check-config", no_argument, NULL, 'k'}, {"help", no_argument, NULL, 'h'},
		{NULL, 0, NULL, 0}};
	const char *cfg = getenv("HAV_FLEET_CONFIG"), *prefix = NULL, *domain = NULL,
		   *duration = NULL;
	fleet_opts o;
	char err[400], q[160]; /* q: an argument quoted (hav_cli_quote) */
	int c, check = 0, rc;
	char store[600];
	hav_records *rec = NULL;

	if (argc > 1 && !strcmp(argv[1], "seal"))
		return fleet_cmd_seal(argc - 1, argv + 1);
	if (argc > 1 && !strcmp(argv[1], "verify"))
		return fleet_cmd_verify(argc - 1, argv + 1);
	if (argc > 1 && !strcmp(argv[1], "history"))
		return fleet_cmd_history(argc - 1, argv + 1);
	if (argc > 1 && !strcmp(argv[1], "report"))
		return fleet_cmd_report(argc - 1, argv + 1);
	if (argc > 1 && !strcmp(argv[1], "prune"))
		return fleet_cmd_prune(argc - 1, argv + 1);
	opterr = 0;
	while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
		switch (c) {
		case 'c': cfg = optarg; break;
		case 'p': prefix = optarg; break;
		case 'd': domain = optarg; break;
		case 't': duration = optarg; break;
		case 'k': check = 1; break;
		case 'h': usage(stdout); return HAV_EXIT_OK;
		default:
			fprintf(stderr, "havfleet: %s: unknown option or missing value (see --help)\n",
				hav_cli_quote(argv[optind - 1], q, sizeof q));
			return HAV_EXIT_USAGE;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "havfleet: unexpected argument \"%s\" (see --help)\n",
			hav_cli_quote(argv[optind], q, sizeof q));
		return HAV_EXIT_USAGE;
	}
	if (fleet_opts_default(&o, err, sizeof err) < 0 ||
	    (cfg && *cfg && fleet_config_load(&o, cfg, err, sizeof err) < 0)) {
		fprintf(stderr, "havfleet: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	if (prefix) {
		if (!hav_topic_prefix_valid(prefix)) {
			fprintf(stderr, "havfleet: --prefix: \"%s\" is not " HAV_TOPIC_PREFIX_RULE "\n",
				hav_cli_quote(prefix, q, sizeof q));
			return HAV_EXIT_USAGE;
		}
		snprintf(o.prefix, sizeof o.prefix, "%s", prefix);
	}
	if ((domain && hav_cli_long(domain, "--domain", 0, 232, &o.dds_domain, err, sizeof err) < 0) ||
	    (duration && hav_cli_double(duration, "--duration", 0.1, 1e9, &o.duration_s, err,
					sizeof err) < 0)) {
		fprintf(stderr, "havfleet: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	if (check) {
		fleet_config_print(&o, stdout);
		return HAV_EXIT_OK;
	}
	/* a secured domain's files checked before DDS starts: one line and exit 2 when bad */
	if (hav_dds_security_check("havfleet") < 0)
		return HAV_EXIT_USAGE;
	/* the record store and its key checked before DDS starts: one line and exit 2 */
	if (*fleet_store_path(&o, store, sizeof store)) {
		rec = hav_records_open(store, HAV_RECORDS_CREATE, err, sizeof err);
		if (!rec) {
			fprintf(stderr, "havfleet: %s\n", err);
			return errno == EIO || errno == ENOMEM || errno == ENOSPC ? HAV_EXIT_FAIL
										 : HAV_EXIT_USAGE;
		}
		if (o.signing_key[0] && hav_records_set_key(rec, o.signing_key, err, sizeof err) < 0) {
			fprintf(stderr, "havfleet: %s\n", err);
			hav_records_close(rec);
			return HAV_EXIT_USAGE;
		}
		fleet_log("record store %s (schema %d)%s", store, hav_records_version(rec),
			  o.signing_key[0] ? ", seals signed" : "");
		/* made from a file that was there, empty: a store truncated, its records gone */
		if (hav_records_was_empty(rec))
			fleet_log("ALERT record store %s: the file was there but empty, made a new "
				  "store (a store truncated or replaced? its records are not in it)",
				  store);
	} else {
		fleet_log("no record store ([store] enabled = %s, no state directory)",
			  o.store_enabled ? "auto" : "false");
	}
	signal(SIGTERM, on_signal);
	signal(SIGINT, on_signal);
	signal(SIGPIPE, SIG_IGN);
	rc = fleet_run(&o, rec, &stop_flag);
	hav_records_close(rec);
	return rc ? HAV_EXIT_FAIL : HAV_EXIT_OK;
}
