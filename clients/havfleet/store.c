// SPDX-License-Identifier: MIT
// havfleet seal | verify | history: the record store's commands, on the database file itself
// (SQLite's locking lets them run beside a running havfleet). docs/records.md, havfleet(8).
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <havtune/ids.h>

#include "cli.h"
#include "day.h"
#include "havfleet.h"
#include "records.h"
#include "report.h"

enum { O_DAY = 1, O_CONFIG, O_DB, O_KEY, O_OPERATOR, O_DEVICE, O_FROM, O_TO, O_JSON, O_CSV,
       O_HELP, O_OUT, O_BEFORE, O_EXPORT };

struct cmd {
	const char *name, *day, *config, *db, *key, *op, *dev, *from, *to, *out, *before, *export;
	int csv, help;
	fleet_opts o;
	char path[600];
};

static int bad(const struct cmd *c, const char *fmt, const char *arg)
{
	char q[200];

	fprintf(stderr, "havfleet %s: ", c->name);
	fprintf(stderr, fmt, hav_cli_quote(arg, q, sizeof q));
	fputc('\n', stderr);
	return HAV_EXIT_USAGE;
}

/* Options of every subcommand; those a subcommand does not take are refused by it. */
static int parse(struct cmd *c, int argc, char **argv, const char *allowed)
{
	static const struct option opts[] = {
		{"day", required_argument, NULL, O_DAY}, {"config", required_argument, NULL, O_CONFIG},
		{"db", required_argument, NULL, O_DB}, {"key", required_argument, NULL, O_KEY},
		{"operator", required_argument, NULL, O_OPERATOR},
		{"device", required_argument, NULL, O_DEVICE}, {"from", required_argument, NULL, O_FROM},
		{"to", required_argument, NULL, O_TO}, {"json", no_argument, NULL, O_JSON},
		{"csv", no_argument, NULL, O_CSV}, {"help", no_argument, NULL, O_HELP},
		{"out", required_argument, NULL, O_OUT}, {"before", required_argument, NULL, O_BEFORE},
		{"export", required_argument, NULL, O_EXPORT}, {NULL, 0, NULL, 0}};
	char err[700];
	int k, idx;

	c->name = argv[0];
	c->config = getenv("HAV_FLEET_CONFIG");
	optind = 1;
	opterr = 0;
	while ((k = getopt_long(argc, argv, "", opts, &idx)) != -1) {
		if (k == '?' || k == ':' || !strchr(allowed, 'a' + k))
			return bad(c, "%s: unknown option or missing value (see havfleet(8))",
				   argv[optind - 1]);
		switch (k) {
		case O_DAY: c->day = optarg; break;
		case O_CONFIG: c->config = optarg; break;
		case O_DB: c->db = optarg; break;
		case O_KEY: c->key = optarg; break;
		case O_OPERATOR: c->op = optarg; break;
		case O_DEVICE: c->dev = optarg; break;
		case O_FROM: c->from = optarg; break;
		case O_TO: c->to = optarg; break;
		case O_JSON: c->csv = 0; break;
		case O_CSV: c->csv = 1; break;
		case O_HELP: c->help = 1; break;
		case O_OUT: c->out = optarg; break;
		case O_BEFORE: c->before = optarg; break;
		case O_EXPORT: c->export = optarg; break;
		}
	}
	if (optind < argc)
		return bad(c, "unexpected argument %s", argv[optind]);
	if (fleet_opts_default(&c->o, err, sizeof err) < 0 ||
	    (c->config && *c->config && fleet_config_load(&c->o, c->config, err, sizeof err) < 0)) {
		fprintf(stderr, "havfleet %s: %s\n", c->name, err);
		return HAV_EXIT_USAGE;
	}
	if (c->db)
		snprintf(c->path, sizeof c->path, "%s", c->db);
	else
		fleet_store_path(&c->o, c->path, sizeof c->path);
	if (!c->help && !c->path[0]) {
		fprintf(stderr, "havfleet %s: no record store: give --db FILE, or [store] path in "
			"the config\n", c->name);
		return HAV_EXIT_USAGE;
	}
	return 0;
}

/* The allowed-option strings: 'a' + option code. */
#define A(x) ((char)('a' + (x)))

static hav_records *open_store(const struct cmd *c, int flags, int *rc)
{
	char err[700];
	hav_records *r = hav_records_open(c->path, flags, err, sizeof err);

	if (!r) {
		fprintf(stderr, "havfleet %s: %s\n", c->name, err);
		/* not a store, a hostile file, a newer schema, no file: bad input; else a failure */
		*rc = errno == EIO || errno == ENOMEM ? HAV_EXIT_FAIL : HAV_EXIT_USAGE;
	}
	return r;
}

int fleet_cmd_seal(int argc, char **argv)
{
	const char allowed[] = {A(O_DAY), A(O_CONFIG), A(O_DB), A(O_HELP), 0};
	struct cmd c;
	hav_records *r;
	char err[700], before[32];
	size_t n;
	int rc;

	memset(&c, 0, sizeof c);
	if ((rc = parse(&c, argc, argv, allowed)))
		return rc;
	if (c.help) {
		printf("usage: havfleet seal [--day DAY] [--config FILE] [--db FILE]\n"
		       "Seals the day's final rows (default: every day before today) into the\n"
		       "store's hash chain, signed with [store] signing_key when configured.\n");
		return HAV_EXIT_OK;
	}
	if (c.day && !hav_records_day_valid(c.day))
		return bad(&c, "--day: %s is not a day YYYY-MM-DD", c.day);
	if (!(r = open_store(&c, 0, &rc)))
		return rc;
	if (c.o.signing_key[0] && hav_records_set_key(r, c.o.signing_key, err, sizeof err) < 0) {
		fprintf(stderr, "havfleet seal: %s\n", err);
		hav_records_close(r);
		return HAV_EXIT_USAGE;
	}
	hav_day_local(time(NULL), before, sizeof before);
	rc = hav_records_seal(r, c.day, before, &n, err, sizeof err);
	if (rc < 0) {
		fprintf(stderr, "havfleet seal: %s\n", err);
		hav_records_close(r);
		return HAV_EXIT_FAIL;
	}
	printf("havfleet seal: %s: %zu rows sealed (%s %s)%s\n", c.path, n,
	       c.day ? "day" : "days before", c.day ? c.day : before,
	       c.o.signing_key[0] ? ", signed" : "");
	hav_records_close(r);
	return HAV_EXIT_OK;
}

int fleet_cmd_verify(int argc, char **argv)
{
	const char allowed[] = {A(O_KEY), A(O_CONFIG), A(O_DB), A(O_HELP), 0};
	struct cmd c;
	hav_records *r;
	hav_records_verdict v;
	char err[700], start[HAV_RECORDS_SEAL_HEX], head[HAV_RECORDS_SEAL_HEX];
	int rc;

	memset(&c, 0, sizeof c);
	if ((rc = parse(&c, argc, argv, allowed)))
		return rc;
	if (c.help) {
		printf("usage: havfleet verify [--db FILE] [--key PUB] [--config FILE]\n"
		       "Checks the store's hash chain (and each signature with the site's public\n"
		       "key): exit 0 when it holds, 1 naming the first bad record, 2 bad usage.\n");
		return HAV_EXIT_OK;
	}
	/* read only: an auditor's copy is not changed by checking it */
	if (!(r = open_store(&c, HAV_RECORDS_READONLY, &rc)))
		return rc;
	rc = hav_records_verify(r, c.key, &v, err, sizeof err);
	hav_records_close(r);
	if (rc < 0) {
		fprintf(stderr, "havfleet verify: %s\n", err);
		return rc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
	}
	if (rc > 0) {
		fprintf(stderr, "havfleet verify: %s\n", v.bad);
		return HAV_EXIT_FAIL;
	}
	printf("havfleet verify: %s: %zu rows of %zu days verified (%s); %zu live rows not yet "
	       "sealed\n", c.path, v.rows, v.days,
	       c.key ? "chain and signatures" : "chain only, signatures not checked", v.unsealed);
	/* the ends, to link a store with its exports: an export's last seal is where the next
	 * file's chain starts (docs/records.md, retention) */
	hav_records_seal_hex(v.start, start);
	hav_records_seal_hex(v.head, head);
	printf("havfleet verify: seals %lld..%lld; starts after %s%s; last seal %s\n",
	       (long long)v.first, (long long)v.last, v.first > 1 ? "checkpoint " : "the origin ",
	       start, head);
	return HAV_EXIT_OK;
}

int fleet_cmd_history(int argc, char **argv)
{
	const char allowed[] = {A(O_OPERATOR), A(O_DEVICE), A(O_FROM), A(O_TO), A(O_JSON),
				A(O_CSV), A(O_CONFIG), A(O_DB), A(O_HELP), 0};
	struct cmd c;
	hav_records *r;
	char err[700];
	long n;
	int rc;

	memset(&c, 0, sizeof c);
	if ((rc = parse(&c, argc, argv, allowed)))
		return rc;
	if (c.help) {
		printf("usage: havfleet history --operator ID | --device ID [--from DAY] [--to DAY]\n"
		       "                        [--json|--csv] [--db FILE] [--config FILE]\n"
		       "Prints the stored rows (every amendment) as JSON lines or CSV.\n");
		return HAV_EXIT_OK;
	}
	if (!c.op == !c.dev)
		return bad(&c, "%s: give exactly one of --operator and --device",
			   c.op ? c.op : "");
	if (c.op && !hav_operator_id_valid(c.op) && strcmp(c.op, HAV_OPERATOR_UNASSIGNED))
		return bad(&c, "--operator: %s is not " HAV_OPERATOR_ID_RULE, c.op);
	if (c.dev && !hav_device_id_valid(c.dev))
		return bad(&c, "--device: %s is not " HAV_DEVICE_ID_RULE, c.dev);
	if (c.from && !hav_records_day_valid(c.from))
		return bad(&c, "--from: %s is not a day YYYY-MM-DD", c.from);
	if (c.to && !hav_records_day_valid(c.to))
		return bad(&c, "--to: %s is not a day YYYY-MM-DD", c.to);
	if (!(r = open_store(&c, HAV_RECORDS_READONLY, &rc)))
		return rc;
	n = hav_records_history(r, c.op, c.dev, c.from, c.to, c.csv ? HAV_RECORDS_CSV
					: HAV_RECORDS_JSON, stdout, err, sizeof err);
	hav_records_close(r);
	if (n < 0) {
		fprintf(stderr, "havfleet history: %s\n", err);
		return HAV_EXIT_FAIL;
	}
	return fflush(stdout) ? HAV_EXIT_FAIL : HAV_EXIT_OK;
}

int fleet_cmd_report(int argc, char **argv)
{
	const char allowed[] = {A(O_OPERATOR), A(O_DAY), A(O_TO), A(O_OUT), A(O_KEY), A(O_CONFIG),
				A(O_DB), A(O_HELP), 0};
	struct cmd c;
	hav_records *r;
	char err[700];
	int rc;

	memset(&c, 0, sizeof c);
	if ((rc = parse(&c, argc, argv, allowed)))
		return rc;
	if (c.help) {
		printf("usage: havfleet report --operator ID --day DAY [--to DAY] --out FILE.pdf|.svg\n"
		       "                       [--key PUB] [--db FILE] [--config FILE]\n"
		       "Writes the exposure assessment of a person's day (or days DAY..TO): A(8) and\n"
		       "its verdict, each tool's measurement, quality, instruments and seals.\n");
		return HAV_EXIT_OK;
	}
	if (!c.op)
		return bad(&c, "%s: --operator ID is required", "");
	if (!hav_operator_id_valid(c.op))
		return bad(&c, "--operator: %s is not " HAV_OPERATOR_ID_RULE, c.op);
	if (!c.day)
		return bad(&c, "%s: --day DAY is required", "");
	if (!hav_records_day_valid(c.day))
		return bad(&c, "--day: %s is not a day YYYY-MM-DD", c.day);
	if (c.to && !hav_records_day_valid(c.to))
		return bad(&c, "--to: %s is not a day YYYY-MM-DD", c.to);
	if (c.to && strcmp(c.to, c.day) < 0)
		return bad(&c, "--to: %s is before --day", c.to);
	if (!c.out)
		return bad(&c, "%s: --out FILE.pdf|FILE.svg is required", "");
	if (hav_report_check_path(c.out, err, sizeof err) < 0) {
		fprintf(stderr, "havfleet report: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	if (!(r = open_store(&c, HAV_RECORDS_READONLY, &rc)))
		return rc;
	rc = hav_report_write(r, c.path, c.op, c.day, c.to ? c.to : c.day, c.key, c.out, err,
			      sizeof err);
	hav_records_close(r);
	if (rc < 0) {
		fprintf(stderr, "havfleet report: %s\n", err);
		return rc == -ENOENT || rc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
	}
	printf("havfleet report: %s: operator %s, %s%s%s\n", c.out, c.op, c.day,
	       c.to ? " to " : "", c.to ? c.to : "");
	return HAV_EXIT_OK;
}

void fleet_day_minus(const char *day, long n, char *out, size_t cap)
{
	struct tm tm;
	time_t t;

	out[0] = 0;
	if (hav_day_parse(day, &t) < 0)
		return;
	t -= (time_t)n * 86400;
	if (t < 0 || !gmtime_r(&t, &tm))
		return;  /* before 1970: no dose day is */
	strftime(out, cap, "%Y-%m-%d", &tm);
}

int fleet_store_prune(hav_records *r, const fleet_opts *o, const char *store, const char *before,
		      const char *export, hav_records_pruned *p, char *used, size_t usedlen,
		      char *err, size_t errlen)
{
	char when[HAV_UTC_SIZE], stamp[32];
	size_t k = 0;

	if (export) {
		snprintf(used, usedlen, "%s", export);
	} else {
		/* records-before-DAY-at-YYYYMMDDTHHMMSSZ.db: a new name for every prune */
		hav_utc_string((int64_t)time(NULL), when, sizeof when);
		for (const char *c = when; *c && k + 1 < sizeof stamp; c++)
			if (*c != '-' && *c != ':')
				stamp[k++] = *c;
		stamp[k] = 0;
		if (o->export_dir[0])
			snprintf(used, usedlen, "%s/records-before-%s-at-%s.db", o->export_dir,
				 before, stamp);
		else
			snprintf(used, usedlen, "%.*srecords-before-%s-at-%s.db",
				 strrchr(store, '/') ? (int)(strrchr(store, '/') - store + 1) : 0,
				 store, before, stamp);
	}
	return hav_records_prune(r, before, used, p, err, errlen);
}

int fleet_cmd_prune(int argc, char **argv)
{
	const char allowed[] = {A(O_BEFORE), A(O_EXPORT), A(O_CONFIG), A(O_DB), A(O_HELP), 0};
	struct cmd c;
	hav_records *r;
	hav_records_pruned p;
	char err[900], before[32], used[700], today[32];
	int rc;

	memset(&c, 0, sizeof c);
	if ((rc = parse(&c, argc, argv, allowed)))
		return rc;
	if (c.help) {
		printf("usage: havfleet prune [--before DAY] [--export FILE] [--db FILE] [--config FILE]\n"
		       "Moves the sealed rows of the days before DAY (default: today less [store]\n"
		       "retention_days) into a new export store, verified before any row is removed.\n");
		return HAV_EXIT_OK;
	}
	if (c.before && !hav_records_day_valid(c.before))
		return bad(&c, "--before: %s is not a day YYYY-MM-DD", c.before);
	if (!c.before && !c.o.retention_days)
		return bad(&c, "%s[store] retention_days is 0 (keep everything): give --before DAY",
			   "");
	if (c.export && !*c.export)
		return bad(&c, "--export: %s is not a file name", c.export);
	hav_day_local(time(NULL), today, sizeof today);
	/* a day of the future is a slip of the keyboard (a year too far): it would move every
	 * sealed day, closing them all to their late partials */
	if (c.before && strcmp(c.before, today) > 0)
		return bad(&c, "--before: %s is after today", c.before);
	if (c.before)
		snprintf(before, sizeof before, "%s", c.before);
	else
		fleet_day_minus(today, c.o.retention_days, before, sizeof before);
	if (!before[0]) {
		/* retention_days reaches before 1970: no day is that old */
		printf("havfleet prune: %s: no day is older than %ld days; nothing to move\n",
		       c.path, c.o.retention_days);
		return HAV_EXIT_OK;
	}
	if (!(r = open_store(&c, 0, &rc)))
		return rc;
	/* a signed store's checkpoint is signed with the site's key, as seal signs */
	if (c.o.signing_key[0] && hav_records_set_key(r, c.o.signing_key, err, sizeof err) < 0) {
		fprintf(stderr, "havfleet prune: %s\n", err);
		hav_records_close(r);
		return HAV_EXIT_USAGE;
	}
	rc = fleet_store_prune(r, &c.o, c.path, before, c.export, &p, used, sizeof used, err,
			       sizeof err);
	hav_records_close(r);
	if (rc < 0) {
		fprintf(stderr, "havfleet prune: %s\n", err);
		return rc == -EEXIST || rc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
	}
	if (!p.rows)
		printf("havfleet prune: %s: nothing sealed before %s to move; no export made\n",
		       c.path, before);
	else
		printf("havfleet prune: %s: seals %lld..%lld (%zu rows, days before %s) moved to "
		       "%s; the store's chain now starts after seal %lld\n", c.path,
		       (long long)p.first, (long long)p.last, p.rows, before, used,
		       (long long)p.last);
	return HAV_EXIT_OK;
}
