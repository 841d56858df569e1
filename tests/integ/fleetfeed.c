// SPDX-License-Identifier: MIT
// fleetfeed: havfleet's test peer. Publishes Partial samples (as havd will), sends alert
// acknowledgements, and prints the Operator and Alert samples it reads as JSON lines.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <dds/dds.h>

#include "exposure.h"
#include "partial.h"
#include "havtune/havtune.h"
#include "havtune/topics.h"

static void usage(void)
{
	fprintf(stderr,
		"usage: fleetfeed pub SECONDS   < lines \"DEVICE OPERATOR DAY AHV TRIGGER_S "
		"[EXCLUDED_S OVERLOAD_S ACTIVE RUN_AHV]\"\n"
		"         publish each line as a Partial (A_i(8) and points from AHV and TRIGGER_S),\n"
		"         a line \"sleep S\" pauses; then stay SECONDS (transient-local)\n"
		"       fleetfeed listen operator|alert SECONDS [COUNT]\n"
		"       fleetfeed ack ALERT_ID BY\n"
		"       fleetfeed hostile DAY SECONDS\n"
		"         publish, as a rogue writer could, an Operator and an active Alert of DAY\n"
		"         whose strings hold an escape sequence, a newline and non-ASCII bytes,\n"
		"         and 9 more active alerts of that person, and an Exposure of a device\n"
		"         of that name\n"
		"       fleetfeed html SECONDS\n"
		"         publish an Exposure and an active Alert whose strings are HTML markup\n"
		"         that runs script when a page parses it (havweb's pages must show text)\n"
		"       fleetfeed load DEVICES OPERATORS HZ SECONDS\n"
		"         each device (held by operator i %% OPERATORS) publishes a partial at HZ;\n"
		"         the operator samples read back give the latency partial -> person's day\n"
		"         (one JSON line: sent, reflected, p50_ms, p99_ms, max_ms)\n"
		"       fleetfeed devices DEVICES HZ SECONDS\n"
		"         each device (feed-NN) publishes an Exposure and a Status at HZ, its A(8)\n"
		"         and a_hv rising with every sample (havweb's fleet page at rate)\n"
		"prefix: $HAV_TOPIC_PREFIX or havtune_\n");
	exit(2);
}

static const char *prefix(void)
{
	const char *p = getenv("HAV_TOPIC_PREFIX");
	return p && *p ? p : "havtune_";
}

static dds_entity_t endpoint(dds_entity_t pp, enum hav_topic t, int wr)
{
	dds_entity_t tp = hav_topic_create(pp, t, prefix()), e;
	dds_qos_t *q = hav_topic_qos(t);
	/* the listener keeps every sample of every writer: the test compares writers */
	if (!wr)
		dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
	if (tp < 0) {
		fprintf(stderr, "fleetfeed: topic: %s\n", dds_strretcode(tp));
		exit(1);
	}
	e = wr ? dds_create_writer(pp, tp, q, NULL) : dds_create_reader(pp, tp, q, NULL);
	dds_delete_qos(q);
	if (e < 0) {
		fprintf(stderr, "fleetfeed: endpoint: %s\n", dds_strretcode(e));
		exit(1);
	}
	return e;
}

static void num(const char *k, double v, int comma)
{
	if (isfinite(v))
		printf("\"%s\":%.17g%s", k, v, comma ? "," : "");
	else
		printf("\"%s\":null%s", k, comma ? "," : "");
}

static int pub(dds_entity_t pp, double linger)
{
	dds_entity_t wr = endpoint(pp, HAV_T_PARTIAL, 1);
	char line[512];
	int n = 0;

	while (fgets(line, sizeof line, stdin)) {
		havtune_Partial s;
		double flag_s[8] = {0}, mode_s[HAV_PMODE_COUNT] = {0}, ahv, t, excl = 0, ovl = 0, run = -1, sl;
		int active = 1;
		char dev[64], op[64], day[32];

		if (sscanf(line, "sleep %lf", &sl) == 1) {
			dds_sleepfor((dds_duration_t)(sl * 1e9));
			continue;
		}
		if (sscanf(line, "%63s %63s %31s %lf %lf %lf %lf %d %lf", dev, op, day, &ahv, &t, &excl,
			   &ovl, &active, &run) < 5) {
			fprintf(stderr, "fleetfeed: bad line: %s", line);
			return 2;
		}
		memset(&s, 0, sizeof s);
		snprintf(s.device_id, sizeof s.device_id, "%s", dev);
		snprintf(s.operator_id, sizeof s.operator_id, "%s", op);
		snprintf(s.day, sizeof s.day, "%s", day);
		snprintf(s.daemon_id, sizeof s.daemon_id, "fleetfeed");
		s.ahw.x = s.ahw.y = s.ahw.z = ahv / sqrt(3.0);
		s.ahv = ahv;
		s.trigger_time_s = t;
		snprintf(s.trigger, sizeof s.trigger, "always");
		s.a8 = hav_a8(ahv, t);
		s.points = hav_points(s.a8);
		s.excluded_s = excl;
		flag_s[1] = ovl;
		s.flag_s._length = s.flag_s._maximum = 8;
		s.flag_s._buffer = flag_s;
		s.run_ahv = run >= 0 ? run : ahv;
		s.active = active != 0;
		s.declared_ahv = s.declared_a8 = NAN;
		/* the instrument chain and the modes a stream from havacq would bring: the whole
		 * trigger time tracked */
		snprintf(s.tool_model, sizeof s.tool_model, "RH 572E");
		snprintf(s.sensor_model, sizeof s.sensor_model, "356A02");
		s.sensitivity_mv.x = 1.04;
		s.sensitivity_mv.y = 1.021;
		s.sensitivity_mv.z = 0.987;
		snprintf(s.mounting, sizeof s.mounting, "adaptor");
		mode_s[HAV_PMODE_TRACKING] = t + excl;
		s.mode_s._length = s.mode_s._maximum = HAV_PMODE_COUNT;
		s.mode_s._buffer = mode_s;
		if (dds_write(wr, &s) < 0) {
			fprintf(stderr, "fleetfeed: write failed\n");
			return 1;
		}
		n++;
	}
	fprintf(stderr, "fleetfeed: published %d partials\n", n);
	dds_sleepfor((dds_duration_t)(linger * 1e9));
	return 0;
}

static int listen(dds_entity_t pp, const char *what, double seconds, long count)
{
	int is_op = !strcmp(what, "operator");
	dds_entity_t rd = endpoint(pp, is_op ? HAV_T_OPERATOR : HAV_T_ALERT, 0);
	struct timespec t0, t1;
	long got = 0;

	clock_gettime(CLOCK_MONOTONIC, &t0);
	for (;;) {
		void *buf[16] = {0};
		dds_sample_info_t si[16];
		int n = dds_take(rd, buf, si, 16, 16);
		for (int i = 0; i < n; i++) {
			if (!si[i].valid_data)
				continue;
			if (is_op) {
				const havtune_Operator *o = buf[i];
				printf("{\"writer\":\"%llx\",\"operator_id\":\"%s\",\"day\":\"%s\",",
				       (unsigned long long)si[i].publication_handle, o->operator_id, o->day);
				num("a8", o->a8, 1);
				num("points", o->points, 1);
				printf("\"status\":\"%s\",", o->status);
				num("time_to_eav_s", o->time_to_eav_s, 1);
				num("time_to_elv_s", o->time_to_elv_s, 1);
				printf("\"tools\":[");
				for (uint32_t k = 0; k < o->tools._length; k++) {
					const havtune_ToolShare *t = &o->tools._buffer[k];
					printf("%s{\"device_id\":\"%s\",", k ? "," : "", t->device_id);
					num("a_hv", t->ahv, 1);
					num("trigger_time_s", t->trigger_time_s, 1);
					num("a8", t->a8, 1);
					num("points", t->points, 0);
					printf("}");
				}
				printf("]}\n");
			} else {
				const havtune_Alert *a = buf[i];
				printf("{\"writer\":\"%llx\",", (unsigned long long)si[i].publication_handle);
				printf("\"alert_id\":\"%s\",\"kind\":\"%s\",\"severity\":\"%s\","
				       "\"state\":\"%s\",\"operator_id\":\"%s\",\"device_id\":\"%s\","
				       "\"day\":\"%s\",", a->alert_id, a->kind, a->severity, a->state,
				       a->operator_id, a->device_id, a->day);
				num("value", a->value, 1);
				num("threshold", a->threshold, 1);
				printf("\"raised_ns\":%llu,\"changed_ns\":%llu,\"ack_by\":\"%s\"}\n",
				       (unsigned long long)a->raised_ns, (unsigned long long)a->changed_ns,
				       a->ack_by);
			}
			fflush(stdout);
			if (count > 0 && ++got >= count) {
				dds_return_loan(rd, buf, n);
				return 0;
			}
		}
		if (n > 0)
			dds_return_loan(rd, buf, n);
		clock_gettime(CLOCK_MONOTONIC, &t1);
		if ((double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec) > seconds)
			return count > 0 ? 1 : 0;
		dds_sleepfor(DDS_MSECS(10));
	}
}

/* The hostile strings: ESC [2J (clear screen), a newline, a bell, UTF-8 e-acute. */
#define HOSTILE "ev\x1b[2Jil\n\x07\xc3\xa9"

static int hostile(dds_entity_t pp, const char *day, double linger)
{
	dds_entity_t wo = endpoint(pp, HAV_T_OPERATOR, 1), wa = endpoint(pp, HAV_T_ALERT, 1);
	havtune_ToolShare tool;
	havtune_Operator o;
	havtune_Alert a;

	memset(&tool, 0, sizeof tool);
	snprintf(tool.device_id, sizeof tool.device_id, "%s", "to\x1b]0;pwned\x07ol");
	tool.ahv = 3.0;
	tool.trigger_time_s = 3600;
	tool.a8 = hav_a8(3.0, 3600);
	tool.points = hav_points(tool.a8);
	memset(&o, 0, sizeof o);
	snprintf(o.operator_id, sizeof o.operator_id, "%s", HOSTILE);
	snprintf(o.day, sizeof o.day, "%s", day);
	o.a8 = tool.a8;
	o.points = tool.points;
	snprintf(o.status, sizeof o.status, "%s", "\x1b[31mbad");
	o.time_to_eav_s = o.time_to_elv_s = INFINITY;
	o.tools._length = o.tools._maximum = 1;
	o.tools._buffer = &tool;
	memset(&a, 0, sizeof a);
	snprintf(a.alert_id, sizeof a.alert_id, "eav/%s/%s", HOSTILE, day);
	snprintf(a.kind, sizeof a.kind, "%s", "eav");
	snprintf(a.severity, sizeof a.severity, "%s", "warning");
	snprintf(a.state, sizeof a.state, "%s", "raised");
	snprintf(a.operator_id, sizeof a.operator_id, "%s", HOSTILE);
	snprintf(a.day, sizeof a.day, "%s", day);
	snprintf(a.message, sizeof a.message, "%s", "line one\nFORGED ROW\x1b[H");
	if (dds_write(wo, &o) < 0 || dds_write(wa, &a) < 0) {
		fprintf(stderr, "fleetfeed: write failed\n");
		return 1;
	}
	/* and a device of that name, for the devices view */
	dds_entity_t wx = endpoint(pp, HAV_T_EXPOSURE, 1);
	havtune_Exposure x;
	memset(&x, 0, sizeof x);
	snprintf(x.device_id, sizeof x.device_id, "%s", HOSTILE);
	snprintf(x.day, sizeof x.day, "%s", "20\x1b[2J\nFORGED");
	x.a8 = 1.0;
	x.points = hav_points(1.0);
	x.time_to_eav_s = x.time_to_elv_s = INFINITY;
	if (dds_write(wx, &x) < 0)
		return 1;
	/* a flood of alerts for the same person: the screen gives them a bounded number of rows */
	for (int i = 0; i < 9; i++) {
		snprintf(a.alert_id, sizeof a.alert_id, "flood/%d", i);
		snprintf(a.kind, sizeof a.kind, "flood");
		snprintf(a.message, sizeof a.message, "flood %d", i);
		if (dds_write(wa, &a) < 0)
			return 1;
	}
	dds_sleepfor((dds_duration_t)(linger * 1e9));
	return 0;
}

/* Markup that would run script if a page took it as HTML; printable ASCII, so no escape of
 * the device id's changes it. */
#define HTML_DEV "<img src=x onerror=\"document.title='pwned'\">"
#define HTML_MSG "<script>document.title='pwned'</script><b>bold</b>"

static int html(dds_entity_t pp, double linger)
{
	dds_entity_t wx = endpoint(pp, HAV_T_EXPOSURE, 1), wa = endpoint(pp, HAV_T_ALERT, 1);
	havtune_Exposure x;
	havtune_Alert a;

	memset(&x, 0, sizeof x);
	snprintf(x.device_id, sizeof x.device_id, "%s", HTML_DEV);
	snprintf(x.day, sizeof x.day, "%s", "<i>day</i>");
	x.a8 = 0.5;
	x.points = hav_points(0.5);
	x.time_to_eav_s = x.time_to_elv_s = INFINITY;
	memset(&a, 0, sizeof a);
	snprintf(a.alert_id, sizeof a.alert_id, "html/%s", HTML_DEV);
	snprintf(a.kind, sizeof a.kind, "%s", "<u>kind</u>");
	snprintf(a.severity, sizeof a.severity, "%s", "warning");
	snprintf(a.state, sizeof a.state, "%s", "raised");
	snprintf(a.device_id, sizeof a.device_id, "%s", HTML_DEV);
	snprintf(a.message, sizeof a.message, "%s", HTML_MSG);
	if (dds_write(wx, &x) < 0 || dds_write(wa, &a) < 0) {
		fprintf(stderr, "fleetfeed: write failed\n");
		return 1;
	}
	dds_sleepfor((dds_duration_t)(linger * 1e9));
	return 0;
}

static int ack(dds_entity_t pp, const char *id, const char *by)
{
	dds_entity_t wr = endpoint(pp, HAV_T_COMMAND, 1);
	dds_publication_matched_status_t ms;
	havtune_Command c;

	for (int i = 0; i < 500; i++) {
		dds_get_publication_matched_status(wr, &ms);
		if (ms.current_count > 0)
			break;
		dds_sleepfor(DDS_MSECS(10));
	}
	memset(&c, 0, sizeof c);
	snprintf(c.device_id, sizeof c.device_id, "*");
	c.kind = havtune_CMD_ACK_ALERT;
	snprintf(c.alert_id, sizeof c.alert_id, "%s", id);
	snprintf(c.sender, sizeof c.sender, "%s", by);
	if (dds_write(wr, &c) < 0)
		return 1;
	dds_sleepfor(DDS_MSECS(300)); /* reliable: let it be delivered before the writer goes */
	return 0;
}

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int dcmp(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

#define LOAD_VERS 64 /* publish times kept per device: versions older than that are not timed */

/* The scale benchmark's load: partials at a rate, and the latency to the person's day that
 * first shows each version (trigger_time_s = version x 0.1 s identifies it). */
static int load(dds_entity_t pp, int ndev, int nop, double hz, double seconds)
{
	dds_entity_t wr = endpoint(pp, HAV_T_PARTIAL, 1), rd = endpoint(pp, HAV_T_OPERATOR, 0);
	double *t_pub = calloc((size_t)ndev * LOAD_VERS, sizeof *t_pub);
	long *ver = calloc((size_t)ndev, sizeof *ver), *seen = calloc((size_t)ndev, sizeof *seen);
	size_t cap = (size_t)(ndev * hz * seconds) + 16, nlat = 0;
	double *lat = malloc(cap * sizeof *lat), flag_s[8] = {0};
	double t0 = now_s(), next = t0, per_tick, credit = 0;
	long sent = 0;
	int dev = 0;

	if (!t_pub || !ver || !seen || !lat)
		return 1;
	/* 1 ms ticks: the devices' updates spread evenly over each period */
	per_tick = ndev * hz / 1000.0;
	while (now_s() - t0 < seconds) {
		credit += per_tick;
		for (; credit >= 1; credit -= 1) {
			havtune_Partial s;
			long v = ++ver[dev];
			memset(&s, 0, sizeof s);
			snprintf(s.device_id, sizeof s.device_id, "load-dev-%d", dev);
			snprintf(s.operator_id, sizeof s.operator_id, "load-op-%d", dev % nop);
			snprintf(s.day, sizeof s.day, "2026-12-17");
			s.ahv = 3.0;
			s.trigger_time_s = 0.1 * (double)v;
			s.a8 = hav_a8(3.0, s.trigger_time_s);
			s.points = hav_points(s.a8);
			s.flag_s._length = s.flag_s._maximum = 8;
			s.flag_s._buffer = flag_s;
			s.run_ahv = 3.0;
			s.active = 1;
			s.declared_ahv = s.declared_a8 = NAN;
			t_pub[(size_t)dev * LOAD_VERS + (size_t)(v % LOAD_VERS)] = now_s();
			if (dds_write(wr, &s) < 0)
				return 1;
			sent++;
			dev = (dev + 1) % ndev;
		}
		for (;;) {
			void *buf[64] = {0};
			dds_sample_info_t si[64];
			int n = dds_take(rd, buf, si, 64, 64);
			double t = now_s();
			if (n <= 0)
				break;
			for (int i = 0; i < n; i++) {
				const havtune_Operator *o = buf[i];
				if (!si[i].valid_data)
					continue;
				for (uint32_t k = 0; k < o->tools._length; k++) {
					int d = atoi(o->tools._buffer[k].device_id + 9);
					long v = lround(o->tools._buffer[k].trigger_time_s / 0.1);
					if (d < 0 || d >= ndev || v <= seen[d] || v > ver[d])
						continue;
					seen[d] = v;
					if (ver[d] - v < LOAD_VERS && nlat < cap)
						lat[nlat++] = t - t_pub[(size_t)d * LOAD_VERS +
									(size_t)(v % LOAD_VERS)];
				}
			}
			dds_return_loan(rd, buf, n);
		}
		next += 0.001;
		if (next > now_s())
			dds_sleepfor((dds_duration_t)((next - now_s()) * 1e9));
	}
	qsort(lat, nlat, sizeof *lat, dcmp);
	printf("{\"sent\":%ld,\"reflected\":%zu,\"p50_ms\":%.3f,\"p99_ms\":%.3f,\"max_ms\":%.3f}\n",
	       sent, nlat, nlat ? 1e3 * lat[nlat / 2] : NAN,
	       nlat ? 1e3 * lat[(size_t)(0.99 * (double)(nlat - 1))] : NAN,
	       nlat ? 1e3 * lat[nlat - 1] : NAN);
	free(t_pub);
	free(ver);
	free(seen);
	free(lat);
	return nlat ? 0 : 1;
}

/* havweb's fleet page at rate: every device an Exposure and its daemon's Status per period,
 * spread evenly over it; each sample's values differ from the last, so every row changes. */
static int devices(dds_entity_t pp, int ndev, double hz, double seconds)
{
	dds_entity_t wx = endpoint(pp, HAV_T_EXPOSURE, 1), ws = endpoint(pp, HAV_T_STATUS, 1);
	double t0 = now_s(), next = t0;
	long k = 0;

	if (ndev < 1 || ndev > 999 || !(hz > 0))
		return 2;
	while (now_s() - t0 < seconds) {
		havtune_Exposure x;
		havtune_Status st;
		int dev = (int)(k % ndev);
		double v = (double)(k / ndev + 1);

		memset(&x, 0, sizeof x);
		snprintf(x.device_id, sizeof x.device_id, "feed-%02d", dev);
		snprintf(x.day, sizeof x.day, "2026-12-24");
		x.a8 = 0.001 * v + 0.01 * dev;
		x.points = hav_points(x.a8);
		x.ahv = 2.0;
		x.run_ahv = 2.0 + 0.01 * v;
		x.exposure_time_s = 0.1 * v;
		x.time_to_eav_s = x.time_to_elv_s = INFINITY;
		x.calibration_deviation_pct = NAN;
		memset(&st, 0, sizeof st);
		snprintf(st.device_id, sizeof st.device_id, "feed-%02d", dev);
		snprintf(st.source, sizeof st.source, "sim:builtin");
		snprintf(st.rt_mode, sizeof st.rt_mode, "normal");
		if (dds_write(wx, &x) < 0 || dds_write(ws, &st) < 0) {
			fprintf(stderr, "fleetfeed: write failed\n");
			return 1;
		}
		k++;
		next += 1.0 / (hz * ndev);
		if (next > now_s())
			dds_sleepfor((dds_duration_t)((next - now_s()) * 1e9));
	}
	fprintf(stderr, "fleetfeed: published %ld exposures\n", k);
	return 0;
}

int main(int argc, char **argv)
{
	dds_entity_t pp;
	int rc;

	if (argc < 3)
		usage();
	pp = dds_create_participant(DDS_DOMAIN_DEFAULT, NULL, NULL);
	if (pp < 0) {
		fprintf(stderr, "fleetfeed: participant: %s\n", dds_strretcode(pp));
		return 1;
	}
	if (!strcmp(argv[1], "pub"))
		rc = pub(pp, atof(argv[2]));
	else if (!strcmp(argv[1], "listen") && argc >= 4)
		rc = listen(pp, argv[2], atof(argv[3]), argc > 4 ? atol(argv[4]) : 0);
	else if (!strcmp(argv[1], "load") && argc == 6)
		rc = load(pp, atoi(argv[2]), atoi(argv[3]), atof(argv[4]), atof(argv[5]));
	else if (!strcmp(argv[1], "ack") && argc == 4)
		rc = ack(pp, argv[2], argv[3]);
	else if (!strcmp(argv[1], "hostile") && argc == 4)
		rc = hostile(pp, argv[2], atof(argv[3]));
	else if (!strcmp(argv[1], "devices") && argc == 5)
		rc = devices(pp, atoi(argv[2]), atof(argv[3]), atof(argv[4]));
	else if (!strcmp(argv[1], "html") && argc == 3)
		rc = html(pp, atof(argv[2]));
	else
		usage();
	dds_delete(pp);
	return rc;
}
