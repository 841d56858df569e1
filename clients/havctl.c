// SPDX-License-Identifier: MIT
// havctl: talk to havd over DDS (echo a topic, status, set mode/pressure, reset the dose).
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <dds/dds.h>

#include "cli.h"
#include "clientcfg.h"
#include "ddssec.h"
#include "havtune/havtune.h"
#include "json.h"
#include "havtune/topics.h"

static void usage(FILE *f)
{
	fprintf(f,
		"usage: havctl [--device ID] [--prefix P] [--dds-domain N] COMMAND\n"
		"  echo TOPIC [--json] [--count N] [--timeout S] [--stamp]\n"
		"        print samples of exposure | spectrum | setpoint | status\n"
		"        (--stamp adds rx_mono_ns, the CLOCK_MONOTONIC time of receipt)\n"
		"  status [--json] [--timeout S]   the daemons' status\n"
		"  ls [--json] [--timeout S]       devices on the domain: source, mode, A(8), age\n"
		"  set mode off|passive|adaptive|manual\n"
		"  set pressure PA                 manual absorber pressure, Pa\n"
		"  reset-exposure                  reset today's dose\n"
		"--device ID selects a device (commands: default \"*\", every device).\n"
		"DDS: CYCLONEDDS_URI as for havd; topics are P + name (default \"havtune_\").\n");
}

static double mono_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static unsigned long long mono_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (unsigned long long)ts.tv_sec * 1000000000ull + (unsigned long long)ts.tv_nsec;
}

static void flags_json(hav_json *j, const char *key, unsigned flags)
{
	static const char *const names[] = {"nonfinite", "overload", "clipping", "underload",
					    "dc_shift", "guard"};
	hav_json_arr(j, key);
	for (unsigned b = 0; b < 6; b++)
		if (flags & (1u << b))
			hav_json_str(j, NULL, names[b]);
	hav_json_end(j);
}

static void print_sample(int t, const void *s, int json, int stamp, unsigned long long rx_ns)
{
	hav_json j;

	hav_json_init(&j, stdout);
	if (t == HAV_T_EXPOSURE) {
		const havtune_Exposure *x = s;
		if (!json) {
			printf("%s ahv %.4g m/s^2  A(8) %.4g m/s^2  points %.1f  T %.1f s  flags 0x%x\n",
			       x->device_id, x->ahv, x->a8, x->points, x->exposure_time_s, x->flags);
			return;
		}
		hav_json_obj(&j, NULL);
		hav_json_str(&j, "device_id", x->device_id);
		hav_json_obj(&j, "ahw");
		hav_json_num(&j, "x", x->ahw.x);
		hav_json_num(&j, "y", x->ahw.y);
		hav_json_num(&j, "z", x->ahw.z);
		hav_json_end(&j);
		hav_json_num(&j, "ahv", x->ahv);
		hav_json_num(&j, "run_ahv", x->run_ahv);
		hav_json_num(&j, "span_ahv", x->span_ahv);
		hav_json_num(&j, "a8", x->a8);
		hav_json_num(&j, "points", x->points);
		hav_json_num(&j, "time_to_eav_s", x->time_to_eav_s);
		hav_json_num(&j, "time_to_elv_s", x->time_to_elv_s);
		hav_json_num(&j, "exposure_time_s", x->exposure_time_s);
		hav_json_num(&j, "excluded_s", x->excluded_s);
		flags_json(&j, "flags", x->flags);
		flags_json(&j, "flags_seen", x->flags_seen);
		hav_json_int(&j, "span_index", (long long)x->span_index);
		hav_json_int(&j, "sample_t_ns", (long long)x->sample_t_ns);
		hav_json_str(&j, "day", x->day);
	} else if (t == HAV_T_SPECTRUM) {
		const havtune_Spectrum *x = s;
		if (!json) {
			printf("%s f_op %.4g Hz, %u bands\n", x->device_id, x->f_op_hz,
			       x->bands._length);
			return;
		}
		hav_json_obj(&j, NULL);
		hav_json_str(&j, "device_id", x->device_id);
		hav_json_num(&j, "f_op_hz", x->f_op_hz);
		hav_json_arr(&j, "bands");
		for (uint32_t i = 0; i < x->bands._length; i++) {
			hav_json_obj(&j, NULL);
			hav_json_num(&j, "fc_hz", x->bands._buffer[i].fc_hz);
			hav_json_num(&j, "unweighted", x->bands._buffer[i].unweighted);
			hav_json_num(&j, "weighted", x->bands._buffer[i].weighted);
			hav_json_end(&j);
		}
		hav_json_end(&j);
	} else if (t == HAV_T_SETPOINT) {
		const havtune_Setpoint *x = s;
		if (!json) {
			printf("%s mode %s pressure %.0f Pa f_I %.4g Hz f_op %.4g Hz conf %.2f T %.3g\n",
			       x->device_id, x->mode, x->pressure_pa, x->target_f_i_hz, x->f_op_hz,
			       x->confidence, x->transmissibility);
			return;
		}
		hav_json_obj(&j, NULL);
		hav_json_str(&j, "device_id", x->device_id);
		hav_json_str(&j, "mode", x->mode);
		hav_json_num(&j, "pressure_pa", x->pressure_pa);
		hav_json_num(&j, "target_f_i_hz", x->target_f_i_hz);
		hav_json_num(&j, "f_op_hz", x->f_op_hz);
		hav_json_num(&j, "confidence", x->confidence);
		hav_json_num(&j, "transmissibility", x->transmissibility);
		hav_json_num(&j, "transmissibility_phase_deg", x->transmissibility_phase_deg);
		hav_json_num(&j, "coherence", x->coherence);
	} else {
		const havtune_Status *x = s;
		if (!json) {
			printf("%s: %s, %u producers, source %s, rt %s, drops %llu, overruns %llu, "
			       "lateness p50/p99/max %.0f/%.0f/%.0f us, up %.0f s, devices %s\n",
			       x->device_id, x->version, x->producers, x->source, x->rt_mode,
			       (unsigned long long)x->drops, (unsigned long long)x->overruns,
			       x->lateness_p50_us, x->lateness_p99_us, x->lateness_max_us, x->uptime_s,
			       x->devices);
			return;
		}
		hav_json_obj(&j, NULL);
		hav_json_str(&j, "device_id", x->device_id);
		hav_json_str(&j, "source", x->source);
		hav_json_str(&j, "rt_mode", x->rt_mode);
		hav_json_str(&j, "version", x->version);
		hav_json_int(&j, "producers", x->producers);
		hav_json_int(&j, "drops", (long long)x->drops);
		hav_json_int(&j, "bad_frames", (long long)x->bad_frames);
		hav_json_int(&j, "rejected", (long long)x->rejected);
		hav_json_int(&j, "overruns", (long long)x->overruns);
		hav_json_num(&j, "lateness_p50_us", x->lateness_p50_us);
		hav_json_num(&j, "lateness_p99_us", x->lateness_p99_us);
		hav_json_num(&j, "lateness_max_us", x->lateness_max_us);
		hav_json_num(&j, "uptime_s", x->uptime_s);
		hav_json_str(&j, "devices", x->devices);
	}
	if (stamp)
		hav_json_int(&j, "rx_mono_ns", (long long)rx_ns);
	hav_json_end(&j);
}

static const char *sample_device(int t, const void *s)
{
	/* device_id is the first member of every type */
	(void)t;
	return (const char *)s;
}

static int do_echo(dds_entity_t pp, const char *prefix, int t, const char *dev, long count,
		   double timeout, int json, int stamp)
{
	dds_entity_t tp = hav_topic_create(pp, (enum hav_topic)t, prefix), rd, ws, rc_cond;
	dds_qos_t *q;
	double t_end = mono_s() + timeout;
	long got = 0;

	if (tp < 0) {
		fprintf(stderr, "havctl: topic: %s\n", dds_strretcode(tp));
		return HAV_EXIT_FAIL;
	}
	q = hav_topic_qos((enum hav_topic)t);
	rd = dds_create_reader(pp, tp, q, NULL);
	dds_delete_qos(q);
	if (rd < 0) {
		fprintf(stderr, "havctl: reader: %s\n", dds_strretcode(rd));
		return HAV_EXIT_FAIL;
	}
	ws = dds_create_waitset(pp);
	rc_cond = dds_create_readcondition(rd, DDS_ANY_STATE);
	dds_waitset_attach(ws, rc_cond, 0);
	while (count <= 0 || got < count) {
		double left = t_end - mono_s();
		void *buf[16] = {NULL};
		dds_sample_info_t si[16];
		int n;

		if (left <= 0)
			break;
		dds_waitset_wait(ws, NULL, 0, DDS_SECS(1) < (dds_duration_t)(left * 1e9)
						      ? DDS_SECS(1) : (dds_duration_t)(left * 1e9));
		n = dds_take(rd, buf, si, 16, 16);
		unsigned long long rx_ns = mono_ns(); /* receipt: one stamp per take */
		for (int i = 0; i < n && (count <= 0 || got < count); i++) {
			if (!si[i].valid_data)
				continue;
			if (dev && strcmp(dev, "*") && strcmp(dev, sample_device(t, buf[i])))
				continue;
			print_sample(t, buf[i], json, stamp, rx_ns);
			got++;
		}
		if (n > 0)
			dds_return_loan(rd, buf, n);
		fflush(stdout);
	}
	if (count > 0 && got < count) {
		fprintf(stderr, "havctl: echo %s: %ld of %ld samples within %g s\n",
			hav_topic_name((enum hav_topic)t), got, count, timeout);
		return HAV_EXIT_FAIL;
	}
	return HAV_EXIT_OK;
}

/* A reader of one topic with its QoS (transient-local topics deliver the current values). */
static dds_entity_t reader_for(dds_entity_t pp, const char *prefix, enum hav_topic t)
{
	dds_entity_t tp = hav_topic_create(pp, t, prefix);
	if (tp < 0)
		return tp;
	dds_qos_t *q = hav_topic_qos(t);
	dds_entity_t rd = dds_create_reader(pp, tp, q, NULL);
	dds_delete_qos(q);
	return rd;
}

#define MAX_DEV 64

/* What havctl knows of a device. */
struct dev_view {
	char id[64];
	char mode[16], source[32];
	double a8, exposure_s, pressure_pa;
	dds_time_t t_exp;       /* source time of the last exposure sample */
	int have_exp, have_sp;
};

static struct dev_view *view_of(struct dev_view *v, int *n, const char *id)
{
	for (int i = 0; i < *n; i++)
		if (!strcmp(v[i].id, id))
			return &v[i];
	if (*n == MAX_DEV)
		return NULL;
	memset(&v[*n], 0, sizeof v[*n]);
	snprintf(v[*n].id, sizeof v[*n].id, "%s", id);
	snprintf(v[*n].source, sizeof v[*n].source, "-");
	snprintf(v[*n].mode, sizeof v[*n].mode, "-");
	return &v[(*n)++];
}

/* Take what the readers hold into the views; returns samples taken. */
static int gather(dds_entity_t rd_exp, dds_entity_t rd_sp, dds_entity_t rd_st,
		  struct dev_view *v, int *n, const char *dev)
{
	void *buf[16];
	dds_sample_info_t si[16];
	int got = 0;
	for (int r = 0; r < 3; r++) {
		dds_entity_t rd = r == 0 ? rd_exp : r == 1 ? rd_sp : rd_st;
		if (rd <= 0)
			continue;
		int k;
		memset(buf, 0, sizeof buf);
		while ((k = dds_take(rd, buf, si, 16, 16)) > 0) {
			for (int i = 0; i < k; i++) {
				if (!si[i].valid_data)
					continue;
				if (r == 2) { /* status: the daemon's own device and its streams */
					const havtune_Status *st = buf[i];
					char list[256], *save = NULL;
					snprintf(list, sizeof list, "%s", st->devices);
					for (char *d = strtok_r(list, ",", &save); d;
					     d = strtok_r(NULL, ",", &save)) {
						struct dev_view *w = view_of(v, n, d);
						if (w)
							snprintf(w->source, sizeof w->source, "%s",
								 strcmp(d, st->device_id) ? "stream"
											  : st->source);
					}
					continue;
				}
				const char *id = sample_device(0, buf[i]);
				if (dev && strcmp(dev, "*") && strcmp(dev, id))
					continue;
				struct dev_view *w = view_of(v, n, id);
				if (!w)
					continue;
				got++;
				if (r == 0) {
					const havtune_Exposure *e = buf[i];
					w->a8 = e->a8;
					w->exposure_s = e->exposure_time_s;
					w->t_exp = si[i].source_timestamp;
					w->have_exp = 1;
				} else {
					const havtune_Setpoint *sp = buf[i];
					snprintf(w->mode, sizeof w->mode, "%s", sp->mode);
					w->pressure_pa = sp->pressure_pa;
					w->have_sp = 1;
				}
			}
			dds_return_loan(rd, buf, k);
			memset(buf, 0, sizeof buf);
		}
	}
	return got;
}

/* ls: devices seen on the domain with their source, mode, today's A(8) and the age of their
 * last exposure sample. */
static int do_ls(dds_entity_t pp, const char *prefix, const char *dev, double timeout, int json)
{
	dds_entity_t re = reader_for(pp, prefix, HAV_T_EXPOSURE);
	dds_entity_t rs = reader_for(pp, prefix, HAV_T_SETPOINT);
	dds_entity_t rt = reader_for(pp, prefix, HAV_T_STATUS);
	struct dev_view v[MAX_DEV];
	int n = 0;
	double t_end = mono_s() + timeout;

	if (re < 0 || rs < 0 || rt < 0) {
		fprintf(stderr, "havctl: reader: %s\n", dds_strretcode(re < 0 ? re : rs < 0 ? rs : rt));
		return HAV_EXIT_FAIL;
	}
	while (mono_s() < t_end) {
		gather(re, rs, rt, v, &n, dev);
		dds_sleepfor(DDS_MSECS(50));
	}
	dds_time_t now = dds_time();
	if (!json)
		printf("%-24s %-18s %-13s %9s %8s\n", "DEVICE", "SOURCE", "MODE", "A(8)", "AGE");
	for (int i = 0; i < n; i++) {
		double age = v[i].have_exp ? (double)(now - v[i].t_exp) / 1e9 : NAN;
		if (json) {
			hav_json j;
			hav_json_init(&j, stdout);
			hav_json_obj(&j, NULL);
			hav_json_str(&j, "device_id", v[i].id);
			hav_json_str(&j, "source", v[i].source);
			hav_json_str(&j, "mode", v[i].mode);
			hav_json_num(&j, "a8", v[i].have_exp ? v[i].a8 : NAN);
			hav_json_num(&j, "age_s", age);
			hav_json_end(&j);
		} else if (v[i].have_exp) {
			printf("%-24s %-18s %-13s %9.3f %7.1fs\n", v[i].id, v[i].source, v[i].mode,
			       v[i].a8, age);
		} else {
			printf("%-24s %-18s %-13s %9s %8s\n", v[i].id, v[i].source, v[i].mode, "-",
			       "-");
		}
	}
	if (!n && dev && strcmp(dev, "*")) {
		fprintf(stderr, "havctl: ls: device %s not seen within %g s\n", dev, timeout);
		return HAV_EXIT_FAIL;
	}
	return HAV_EXIT_OK;
}

/* Does the set-point / exposure of w show the command's effect? */
static int effect_shows(int kind, const char *mode, double pressure, const struct dev_view *w,
			double exposure_before)
{
	static const char *const tuner_states[] = { "idle", "switched_off", "tracking", "hold",
						    "fault" };
	switch (kind) {
	case havtune_CMD_RESET_EXPOSURE:
		return w->have_exp && (w->exposure_s < exposure_before - 1e-9 || w->exposure_s <= 0.2);
	case havtune_CMD_SET_MODE:
		if (!w->have_sp)
			return 0;
		if (!strcmp(mode, "adaptive")) {
			for (size_t i = 0; i < sizeof tuner_states / sizeof *tuner_states; i++)
				if (!strcmp(w->mode, tuner_states[i]))
					return 1;
			return !strcmp(w->mode, "adaptive");
		}
		return !strcmp(w->mode, mode);
	default: /* set pressure: manual at that pressure (the rate limit may take a moment) */
		return w->have_sp && !strcmp(w->mode, "manual") &&
		       fabs(w->pressure_pa - pressure) <= fmax(1.0, 1e-6 * pressure);
	}
}

/* A role without the command grant (a viewer): say so in one line. */
static int refused_by_security(void)
{
	fprintf(stderr, "havctl: %s may not send commands (its DDS Security permissions have no "
		"publish grant for the command topic)\n", hav_dds_security_subject());
	return HAV_EXIT_FAIL;
}

/* Send a command; a daemon's reader must acknowledge it, and its effect must show in the next
 * set-point (mode, pressure) or exposure sample (reset) of every addressed device that
 * publishes; otherwise report which and exit 1. */
static int do_command(dds_entity_t pp, const char *prefix, const char *dev, int kind,
		      const char *mode, double pressure, double timeout)
{
	dds_entity_t tp = hav_topic_create(pp, HAV_T_COMMAND, prefix), wr;
	dds_entity_t re = reader_for(pp, prefix, HAV_T_EXPOSURE);
	dds_entity_t rs = reader_for(pp, prefix, HAV_T_SETPOINT);
	dds_publication_matched_status_t ms;
	havtune_Command c;
	dds_qos_t *q;
	double t_end = mono_s() + timeout;
	struct dev_view v[MAX_DEV];
	double before[MAX_DEV];
	int n = 0, ok[MAX_DEV] = { 0 };

	if (tp == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY)
		return refused_by_security();
	if (tp < 0 || re < 0 || rs < 0) {
		fprintf(stderr, "havctl: topic: %s\n", dds_strretcode(tp < 0 ? tp : re < 0 ? re : rs));
		return HAV_EXIT_FAIL;
	}
	q = hav_topic_qos(HAV_T_COMMAND);
	wr = dds_create_writer(pp, tp, q, NULL);
	dds_delete_qos(q);
	if (wr == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY)
		return refused_by_security();
	if (wr < 0) {
		fprintf(stderr, "havctl: writer: %s\n", dds_strretcode(wr));
		return HAV_EXIT_FAIL;
	}
	/* Commands are volatile: wait until a daemon's reader has matched. */
	for (;;) {
		dds_get_publication_matched_status(wr, &ms);
		if (ms.current_count > 0)
			break;
		if (mono_s() > t_end) {
			fprintf(stderr, "havctl: no havd found within %g s\n", timeout);
			return HAV_EXIT_FAIL;
		}
		dds_sleepfor(DDS_MSECS(20));
	}
	/* The addressed devices as they stand (transient-local: their current values). */
	for (double t_seen = mono_s() + 0.3; mono_s() < t_seen;) {
		gather(re, rs, 0, v, &n, dev);
		dds_sleepfor(DDS_MSECS(20));
	}
	if (dev && strcmp(dev, "*"))
		view_of(v, &n, dev); /* a named device must answer, seen or not */
	for (int i = 0; i < n; i++) {
		before[i] = v[i].have_exp ? v[i].exposure_s : INFINITY;
		v[i].have_exp = v[i].have_sp = 0; /* only samples after the command count */
	}
	memset(&c, 0, sizeof c);
	snprintf(c.device_id, sizeof c.device_id, "%s", dev ? dev : "*");
	c.kind = (havtune_CommandKind)kind;
	snprintf(c.mode, sizeof c.mode, "%s", mode ? mode : "");
	c.pressure_pa = pressure;
	c.seq = (uint64_t)time(NULL);
	if (dds_write(wr, &c) < 0 || dds_wait_for_acks(wr, DDS_SECS(2)) < 0) {
		fprintf(stderr, "havctl: command not acknowledged\n");
		return HAV_EXIT_FAIL;
	}
	int left = n;
	while (left > 0 && mono_s() < t_end) {
		int n0 = n;
		gather(re, rs, 0, v, &n, dev);
		for (int i = n0; i < n; i++)
			before[i] = INFINITY; /* appeared after the command */
		left = 0;
		for (int i = 0; i < n; i++) {
			if (!ok[i] && effect_shows(kind, mode, pressure, &v[i], before[i])) {
				ok[i] = 1;
				if (kind == havtune_CMD_RESET_EXPOSURE)
					printf("%s: dose reset (exposure time %.1f s -> %.1f s)\n", v[i].id,
					       before[i], v[i].exposure_s);
				else if (kind == havtune_CMD_SET_MODE)
					printf("%s: mode %s (set-point: %s)\n", v[i].id, mode, v[i].mode);
				else
					printf("%s: manual pressure %.0f Pa\n", v[i].id, v[i].pressure_pa);
			}
			left += !ok[i];
		}
		if (left)
			dds_sleepfor(DDS_MSECS(20));
	}
	for (int i = 0; i < n; i++) {
		if (ok[i])
			continue;
		if (kind == havtune_CMD_SET_PRESSURE && v[i].have_sp && !strcmp(v[i].mode, "manual"))
			fprintf(stderr, "havctl: %s: manual, but held at %.0f Pa, not %.0f Pa (outside "
				"the actuator's limits?)\n", v[i].id, v[i].pressure_pa, pressure);
		else
			fprintf(stderr, "havctl: %s: the command was acknowledged but its effect did "
				"not show within %g s\n", v[i].id, timeout);
	}
	if (!n)
		printf("command acknowledged (no device has published yet)\n");
	return left ? HAV_EXIT_FAIL : HAV_EXIT_OK;
}

int main(int argc, char **argv)
{
	const char *dev = NULL, *prefix;
	char err[256];
	double timeout = 5.0, pressure = 0.0, d;
	long count = 0, domain = -1;
	int json = 0, stamp = 0, i = 1, t, rc;
	dds_entity_t pp;

	hav_client_config cc;
	if (hav_client_config_load(&cc, err, sizeof err) < 0)
		goto bad;
	prefix = cc.topic_prefix;
	domain = cc.dds_domain;
	for (; i < argc && argv[i][0] == '-'; i++) {
		if (!strcmp(argv[i], "--help")) {
			usage(stdout);
			return HAV_EXIT_OK;
		} else if (!strcmp(argv[i], "--device") && i + 1 < argc) {
			dev = argv[++i];
		} else if (!strcmp(argv[i], "--prefix") && i + 1 < argc) {
			prefix = argv[++i];
		} else if (!strcmp(argv[i], "--dds-domain") && i + 1 < argc) {
			if (hav_cli_long(argv[++i], "--dds-domain", 0, 232, &domain, err, sizeof err) < 0)
				goto bad;
		} else {
			fprintf(stderr, "havctl: %s: unknown option (see --help)\n", argv[i]);
			return HAV_EXIT_USAGE;
		}
	}
	if (i >= argc) {
		fprintf(stderr, "havctl: missing command (see --help)\n");
		return HAV_EXIT_USAGE;
	}
	const char *cmd = argv[i++];
	const char *arg1 = NULL, *arg2 = NULL;
	for (; i < argc; i++) {
		if (!strcmp(argv[i], "--json"))
			json = 1;
		else if (!strcmp(argv[i], "--stamp"))
			stamp = 1;
		else if (!strcmp(argv[i], "--count") && i + 1 < argc) {
			if (hav_cli_long(argv[++i], "--count", 1, 1000000000L, &count, err, sizeof err) < 0)
				goto bad;
		} else if (!strcmp(argv[i], "--timeout") && i + 1 < argc) {
			if (hav_cli_double(argv[++i], "--timeout", 0.0, 86400.0, &timeout, err,
					   sizeof err) < 0)
				goto bad;
		} else if (!strcmp(argv[i], "--device") && i + 1 < argc) {
			dev = argv[++i];
		} else if (argv[i][0] == '-' && argv[i][1] == '-') {
			fprintf(stderr, "havctl: %s: unknown option (see --help)\n", argv[i]);
			return HAV_EXIT_USAGE;
		} else if (!arg1) {
			arg1 = argv[i];
		} else if (!arg2) {
			arg2 = argv[i];
		} else {
			fprintf(stderr, "havctl: %s: unexpected argument\n", argv[i]);
			return HAV_EXIT_USAGE;
		}
	}
	/* Validate before starting DDS so that usage errors are quick. */
	t = -1;
	if (!strcmp(cmd, "echo")) {
		if (!arg1 || (t = hav_topic_from_name(arg1)) < 0 || t == HAV_T_COMMAND) {
			fprintf(stderr, "havctl: echo: TOPIC \"%s\" is not exposure, spectrum, "
					"setpoint or status\n", arg1 ? arg1 : "");
			return HAV_EXIT_USAGE;
		}
	} else if (!strcmp(cmd, "set")) {
		if (!arg1 || !arg2 || (strcmp(arg1, "mode") && strcmp(arg1, "pressure"))) {
			fprintf(stderr, "havctl: set: expected \"mode MODE\" or \"pressure PA\"\n");
			return HAV_EXIT_USAGE;
		}
		if (!strcmp(arg1, "mode") && strcmp(arg2, "off") && strcmp(arg2, "passive") &&
		    strcmp(arg2, "adaptive") && strcmp(arg2, "manual")) {
			fprintf(stderr, "havctl: set mode: \"%s\" is not off, passive, adaptive or "
					"manual\n", arg2);
			return HAV_EXIT_USAGE;
		}
		if (!strcmp(arg1, "pressure") &&
		    hav_cli_double(arg2, "pressure", 0.0, 1e7, &d, err, sizeof err) < 0)
			goto bad;
		if (!strcmp(arg1, "pressure"))
			pressure = d;
	} else if (strcmp(cmd, "status") && strcmp(cmd, "ls") && strcmp(cmd, "reset-exposure")) {
		fprintf(stderr, "havctl: %s: unknown command (see --help)\n", cmd);
		return HAV_EXIT_USAGE;
	}
	if (hav_dds_security_check("havctl") < 0)
		return HAV_EXIT_USAGE;
	pp = hav_dds_participant(domain);
	if (pp < 0) {
		fprintf(stderr, "havctl: DDS participant: %s\n", dds_strretcode(pp));
		return HAV_EXIT_FAIL;
	}
	if (!strcmp(cmd, "echo"))
		rc = do_echo(pp, prefix, t, dev, count, timeout, json, stamp);
	else if (!strcmp(cmd, "status"))
		rc = do_echo(pp, prefix, HAV_T_STATUS, dev, count ? count : 1, timeout, json, stamp);
	else if (!strcmp(cmd, "ls"))
		rc = do_ls(pp, prefix, dev, timeout < 5 ? timeout : 1.0, json);
	else if (!strcmp(cmd, "reset-exposure"))
		rc = do_command(pp, prefix, dev, havtune_CMD_RESET_EXPOSURE, NULL, 0.0, timeout);
	else if (!strcmp(arg1, "mode"))
		rc = do_command(pp, prefix, dev, havtune_CMD_SET_MODE, arg2, 0.0, timeout);
	else
		rc = do_command(pp, prefix, dev, havtune_CMD_SET_PRESSURE, NULL, pressure, timeout);
	dds_delete(pp);
	return rc;
bad:
	fprintf(stderr, "havctl: %s\n", err);
	return HAV_EXIT_USAGE;
}
