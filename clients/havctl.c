// SPDX-License-Identifier: MIT
// havctl: talk to havd over DDS (echo a topic, status, set mode/pressure, reset the dose).
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <dds/dds.h>

#include "cli.h"
#include "clientcfg.h"
#include "ddssec.h"
#include "havtune/havtune.h"
#include "havtune/ids.h"
#include "havtune/topics.h"
#include "json.h"
#include "partial.h"
#include "validity.h"

static void usage(FILE *f)
{
	fprintf(f,
		"usage: havctl [--device ID] [--prefix P] [--dds-domain N] COMMAND\n"
		"  echo TOPIC [--json] [--count N] [--timeout S] [--stamp]\n"
		"        print samples of exposure | spectrum | setpoint | status | partial |\n"
		"        operator | alert\n"
		"        (--stamp adds rx_mono_ns, the CLOCK_MONOTONIC time of receipt, and\n"
		"        src_mono_ns, the writer's source timestamp on that clock)\n"
		"  status [--json] [--timeout S]   the daemons' status\n"
		"  ls [--json] [--timeout S]       devices on the domain: source, mode, A(8), age\n"
		"  operators [--json] [--timeout S]  people's exposure today (from havfleet)\n"
		"  assign DEVICE OPERATOR          DEVICE is held by OPERATOR until release\n"
		"  release DEVICE                  back to its producer's operator, or nobody\n"
		"  ack ALERT_ID                    acknowledge an alert (as $USER)\n"
		"  set mode off|passive|adaptive|manual\n"
		"  set pressure PA                 manual absorber pressure, Pa\n"
		"  reset-exposure                  reset today's dose\n"
		"--device ID selects a device (commands: default \"*\", every device).\n"
		"DDS: CYCLONEDDS_URI as for havd; topics are P + name (default \"havtune_\").\n");
}

/* What the command line asks for. */
struct ctl_opts {
	const char *dev;        /* --device: NULL or "*" = every device */
	const char *prefix;     /* --prefix, else the configuration's */
	long domain;            /* --dds-domain, else the configuration's; -1 = Cyclone's */
	long count;             /* --count; 0 = no count */
	double timeout;         /* --timeout, s */
	int json, stamp;        /* --json, --stamp */
	const char *cmd;        /* echo, status, ls, set, reset-exposure */
	const char *arg1, *arg2; /* the command's operands */
	int topic;              /* echo: enum hav_topic */
	int kind;               /* set, reset-exposure: havtune_CommandKind */
	double pressure;        /* set pressure: Pa */
};

static double mono_s(void)
{
	struct timespec ts;

	(void)clock_gettime(CLOCK_MONOTONIC, &ts); /* cannot fail: a valid clock and pointer */
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static unsigned long long mono_ns(void)
{
	struct timespec ts;

	(void)clock_gettime(CLOCK_MONOTONIC, &ts); /* as in mono_s */
	return (unsigned long long)ts.tv_sec * 1000000000ull + (unsigned long long)ts.tv_nsec;
}

/* An id as a text line may show it: a valid one unchanged, anything else escaped (an id read
 * from DDS is untrusted: it must not write control characters to the terminal). */
static const char *shown(const char *id, char buf[HAV_DEVICE_ID_ESCAPED_SIZE])
{
	(void)hav_device_id_escape(buf, HAV_DEVICE_ID_ESCAPED_SIZE, id, SIZE_MAX); /* cut: "..." */
	return buf;
}

/* a_hw per axis as {"x", "y", "z"} */
static void axes_json(hav_json *j, const char *key, const havtune_Axes *a)
{
	hav_json_obj(j, key);
	hav_json_num(j, "x", a->x);
	hav_json_num(j, "y", a->y);
	hav_json_num(j, "z", a->z);
	hav_json_end(j);
}

static void print_exposure(hav_json *j, const havtune_Exposure *x, int json)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (!json) {
		printf("%s ahv %.4g m/s^2  A(8) %.4g m/s^2  points %.1f  T %.1f s  flags 0x%x\n",
		       shown(x->device_id, e), x->ahv, x->a8, x->points, x->exposure_time_s,
		       x->flags);
		return;
	}
	hav_json_obj(j, NULL);
	hav_json_str(j, "device_id", x->device_id);
	axes_json(j, "ahw", &x->ahw);
	hav_json_num(j, "ahv", x->ahv);
	hav_json_num(j, "run_ahv", x->run_ahv);
	hav_json_num(j, "span_ahv", x->span_ahv);
	hav_json_num(j, "a8", x->a8);
	hav_json_num(j, "points", x->points);
	hav_json_num(j, "time_to_eav_s", x->time_to_eav_s);
	hav_json_num(j, "time_to_elv_s", x->time_to_elv_s);
	hav_json_num(j, "exposure_time_s", x->exposure_time_s);
	hav_json_num(j, "excluded_s", x->excluded_s);
	hav_json_flags(j, "flags", x->flags);
	hav_json_flags(j, "flags_seen", x->flags_seen);
	hav_json_int(j, "span_index", (long long)x->span_index);
	hav_json_int(j, "sample_t_ns", (long long)x->sample_t_ns);
	hav_json_str(j, "day", x->day);
	hav_json_int(j, "calibration_time_s", (long long)x->calibration_time_s);
	hav_json_num(j, "calibration_deviation_pct", x->calibration_deviation_pct);
}

static void print_spectrum(hav_json *j, const havtune_Spectrum *x, int json)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (!json) {
		printf("%s f_op %.4g Hz, %u bands\n", shown(x->device_id, e), x->f_op_hz,
		       x->bands._length);
		return;
	}
	hav_json_obj(j, NULL);
	hav_json_str(j, "device_id", x->device_id);
	hav_json_num(j, "f_op_hz", x->f_op_hz);
	hav_json_arr(j, "bands");
	for (uint32_t i = 0; i < x->bands._length; i++) {
		hav_json_obj(j, NULL);
		hav_json_num(j, "fc_hz", x->bands._buffer[i].fc_hz);
		hav_json_num(j, "unweighted", x->bands._buffer[i].unweighted);
		hav_json_num(j, "weighted", x->bands._buffer[i].weighted);
		hav_json_end(j);
	}
	hav_json_end(j);
}

static void print_setpoint(hav_json *j, const havtune_Setpoint *x, int json)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (!json) {
		printf("%s mode %s pressure %.0f Pa f_I %.4g Hz f_op %.4g Hz conf %.2f T %.3g\n",
		       shown(x->device_id, e), x->mode, x->pressure_pa, x->target_f_i_hz,
		       x->f_op_hz, x->confidence, x->transmissibility);
		return;
	}
	hav_json_obj(j, NULL);
	hav_json_str(j, "device_id", x->device_id);
	hav_json_str(j, "mode", x->mode);
	hav_json_num(j, "pressure_pa", x->pressure_pa);
	hav_json_num(j, "target_f_i_hz", x->target_f_i_hz);
	hav_json_num(j, "f_op_hz", x->f_op_hz);
	hav_json_num(j, "confidence", x->confidence);
	hav_json_num(j, "transmissibility", x->transmissibility);
	hav_json_num(j, "transmissibility_phase_deg", x->transmissibility_phase_deg);
	hav_json_num(j, "coherence", x->coherence);
}

static void print_status(hav_json *j, const havtune_Status *x, int json)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (!json) {
		printf("%s: %s, %u producers, source %s, rt %s, drops %llu, overruns %llu, "
		       "lateness p50/p99/max %.0f/%.0f/%.0f us, up %.0f s, devices %s",
		       shown(x->device_id, e), x->version, x->producers, x->source, x->rt_mode,
		       (unsigned long long)x->drops, (unsigned long long)x->overruns,
		       x->lateness_p50_us, x->lateness_p99_us, x->lateness_max_us, x->uptime_s,
		       x->devices);
		/* still one line per sample: the alert (havd(8) State alerts) at its end, escaped
		 * as every text from DDS */
		if (x->state_alerts) {
			char a[4 * sizeof x->state_alert + 1]; /* 4 bytes a byte: never cut */
			(void)hav_device_id_escape(a, sizeof a, x->state_alert, sizeof x->state_alert);
			printf(", state alerts %u: %s", (unsigned)x->state_alerts, a);
		}
		putchar('\n');
		return;
	}
	hav_json_obj(j, NULL);
	hav_json_str(j, "device_id", x->device_id);
	hav_json_str(j, "source", x->source);
	hav_json_str(j, "rt_mode", x->rt_mode);
	hav_json_str(j, "version", x->version);
	hav_json_int(j, "producers", x->producers);
	hav_json_int(j, "drops", (long long)x->drops);
	hav_json_int(j, "bad_frames", (long long)x->bad_frames);
	hav_json_int(j, "rejected", (long long)x->rejected);
	hav_json_int(j, "overruns", (long long)x->overruns);
	hav_json_num(j, "lateness_p50_us", x->lateness_p50_us);
	hav_json_num(j, "lateness_p99_us", x->lateness_p99_us);
	hav_json_num(j, "lateness_max_us", x->lateness_max_us);
	hav_json_num(j, "uptime_s", x->uptime_s);
	hav_json_str(j, "devices", x->devices);
	hav_json_int(j, "state_alerts", (long long)x->state_alerts);
	hav_json_str(j, "state_alert", x->state_alert);
}

static void print_partial(hav_json *j, const havtune_Partial *x, int json)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE], o[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (!json) {
		printf("%s %s %s: ahv %.4g m/s^2 over %.1f s (%s)  A(8) %.4g m/s^2  points %.1f  "
		       "excluded %.1f s%s\n", shown(x->device_id, e), shown(x->operator_id, o), x->day,
		       x->ahv, x->trigger_time_s, x->trigger, x->a8, x->points, x->excluded_s,
		       x->active ? "  active" : "");
		return;
	}
	hav_json_obj(j, NULL);
	hav_json_str(j, "device_id", x->device_id);
	hav_json_str(j, "operator_id", x->operator_id);
	hav_json_str(j, "day", x->day);
	hav_json_str(j, "daemon_id", x->daemon_id);
	axes_json(j, "ahw", &x->ahw);
	hav_json_num(j, "ahv", x->ahv);
	hav_json_num(j, "trigger_time_s", x->trigger_time_s);
	hav_json_str(j, "trigger", x->trigger);
	hav_json_num(j, "a8", x->a8);
	hav_json_num(j, "points", x->points);
	hav_json_num(j, "excluded_s", x->excluded_s);
	hav_json_num(j, "idle_s", x->idle_s);
	hav_json_flags(j, "flags_seen", x->flags_seen);
	hav_json_obj(j, "flag_s");
	for (uint32_t b = 0; b < x->flag_s._length && b < HAV_FLAG_COUNT; b++)
		hav_json_num(j, hav_validity_flag_name((int)b), x->flag_s._buffer[b]);
	hav_json_end(j);
	hav_json_num(j, "run_ahv", x->run_ahv);
	hav_json_bool(j, "active", x->active);
	hav_json_num(j, "declared_ahv", x->declared_ahv);
	hav_json_num(j, "declared_a8", x->declared_a8);
	hav_json_int(j, "calibration_time_s", (long long)x->calibration_time_s);
	hav_json_num(j, "calibration_deviation_pct", x->calibration_deviation_pct);
	hav_json_str(j, "tool_model", x->tool_model);
	hav_json_str(j, "sensor_model", x->sensor_model);
	axes_json(j, "sensitivity_mv", &x->sensitivity_mv);
	hav_json_str(j, "mounting", x->mounting);
	/* by name, as flag_s (a mode of a later havd by its number) */
	hav_json_obj(j, "mode_s");
	for (uint32_t m = 0; m < x->mode_s._length && x->mode_s._buffer; m++) {
		char name[24];
		hav_json_num(j, hav_partial_mode_label(m, name), x->mode_s._buffer[m]);
	}
	hav_json_end(j);
}

static void print_operator(hav_json *j, const havtune_Operator *x, int json)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE], d[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (!json) {
		printf("%-20s %s  A(8) %6.3f m/s^2  points %6.1f  %-9s  to EAV %8.0f s  to ELV "
		       "%8.0f s  tools", shown(x->operator_id, e), x->day, x->a8, x->points,
		       x->status, x->time_to_eav_s, x->time_to_elv_s);
		for (uint32_t i = 0; i < x->tools._length; i++)
			printf("%s%s", i ? "," : " ", shown(x->tools._buffer[i].device_id, d));
		printf("\n");
		return;
	}
	hav_json_obj(j, NULL);
	hav_json_str(j, "operator_id", x->operator_id);
	hav_json_str(j, "day", x->day);
	hav_json_num(j, "a8", x->a8);
	hav_json_num(j, "points", x->points);
	hav_json_str(j, "status", x->status);
	hav_json_num(j, "time_to_eav_s", x->time_to_eav_s);
	hav_json_num(j, "time_to_elv_s", x->time_to_elv_s);
	hav_json_arr(j, "tools");
	for (uint32_t i = 0; i < x->tools._length; i++) {
		const havtune_ToolShare *t = &x->tools._buffer[i];
		hav_json_obj(j, NULL);
		hav_json_str(j, "device_id", t->device_id);
		hav_json_num(j, "a_hv", t->ahv);
		hav_json_num(j, "trigger_time_s", t->trigger_time_s);
		hav_json_num(j, "a8", t->a8);
		hav_json_num(j, "points", t->points);
		hav_json_end(j);
	}
	hav_json_end(j);
}

static void print_alert(hav_json *j, const havtune_Alert *x, int json)
{
	char e[4 * sizeof x->alert_id + 1], by[HAV_DEVICE_ID_ESCAPED_SIZE];

	(void)hav_device_id_escape(e, sizeof e, x->alert_id, sizeof x->alert_id); /* never cut */
	if (!json) {
		printf("%s %s %s %s: value %.4g threshold %.4g%s%s\n", e, x->severity, x->state,
		       x->day, x->value, x->threshold, x->ack_by[0] ? "  by " : "",
		       x->ack_by[0] ? shown(x->ack_by, by) : "");
		return;
	}
	hav_json_obj(j, NULL);
	hav_json_str(j, "alert_id", x->alert_id);
	hav_json_str(j, "kind", x->kind);
	hav_json_str(j, "severity", x->severity);
	hav_json_str(j, "state", x->state);
	hav_json_str(j, "operator_id", x->operator_id);
	hav_json_str(j, "device_id", x->device_id);
	hav_json_str(j, "day", x->day);
	hav_json_num(j, "value", x->value);
	hav_json_num(j, "threshold", x->threshold);
	hav_json_str(j, "message", x->message);
	hav_json_int(j, "raised_ns", (long long)x->raised_ns);
	hav_json_int(j, "changed_ns", (long long)x->changed_ns);
	hav_json_str(j, "ack_by", x->ack_by);
}

/* One sample: a line of text, or a JSON object (with rx_mono_ns under --stamp). */
static void print_sample(int t, const void *s, int json, int stamp, unsigned long long rx_ns,
			 long long src_mono_ns)
{
	hav_json j;

	hav_json_init(&j, stdout);
	if (t == HAV_T_EXPOSURE)
		print_exposure(&j, s, json);
	else if (t == HAV_T_SPECTRUM)
		print_spectrum(&j, s, json);
	else if (t == HAV_T_SETPOINT)
		print_setpoint(&j, s, json);
	else if (t == HAV_T_PARTIAL)
		print_partial(&j, s, json);
	else if (t == HAV_T_OPERATOR)
		print_operator(&j, s, json);
	else if (t == HAV_T_ALERT)
		print_alert(&j, s, json);
	else
		print_status(&j, s, json);
	if (!json)
		return;
	if (stamp) {
		hav_json_int(&j, "rx_mono_ns", (long long)rx_ns);
		hav_json_int(&j, "src_mono_ns", src_mono_ns);
	}
	hav_json_end(&j);
}

/* The device a sample is about: device_id is the first member of every type but Operator (a
 * person: about no one device, NULL) and Alert (its device_id, "" for a person's alert). */
static const char *sample_device(int t, const void *s)
{
	if (t == HAV_T_OPERATOR)
		return NULL;
	if (t == HAV_T_ALERT)
		return ((const havtune_Alert *)s)->device_id;
	return (const char *)s;
}

/* Whether dev (--device) names one device, rather than every one. */
static int named(const char *dev)
{
	return dev && strcmp(dev, "*");
}

/* Whether a sample of device id is for the devices dev selects (NULL id: any). */
static int selected(const char *dev, const char *id)
{
	return !named(dev) || !id || !strcmp(dev, id);
}

static int do_echo(dds_entity_t pp, const struct ctl_opts *o, int t, long count)
{
	dds_entity_t tp = hav_topic_create(pp, (enum hav_topic)t, o->prefix), rd, ws, rc_cond;
	dds_qos_t *q;
	double t_end = mono_s() + o->timeout;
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
	rc_cond = ws < 0 ? ws : dds_create_readcondition(rd, DDS_ANY_STATE);
	dds_return_t ar = rc_cond < 0 ? rc_cond : dds_waitset_attach(ws, rc_cond, 0);
	if (ar < 0) {
		fprintf(stderr, "havctl: waitset: %s\n", dds_strretcode(ar));
		return HAV_EXIT_FAIL;
	}
	while (count <= 0 || got < count) {
		double left = t_end - mono_s();
		void *buf[16] = {NULL};
		dds_sample_info_t si[16];
		dds_return_t w;
		int n;

		if (left <= 0)
			break;
		w = dds_waitset_wait(ws, NULL, 0, DDS_SECS(1) < (dds_duration_t)(left * 1e9)
							  ? DDS_SECS(1) : (dds_duration_t)(left * 1e9));
		n = w < 0 ? w : dds_take(rd, buf, si, 16, 16);
		if (n < 0) {
			fprintf(stderr, "havctl: echo %s: %s\n", hav_topic_name((enum hav_topic)t),
				dds_strretcode(n));
			return HAV_EXIT_FAIL;
		}
		unsigned long long rx_ns = mono_ns(); /* receipt: one stamp per take */
		/* the writer's source timestamp (CLOCK_REALTIME at dds_write) on this clock: on
		 * one host, the time the sample was published (bench_ingest splits the latency) */
		long long rt_to_mono = (long long)rx_ns - (long long)dds_time();
		for (int i = 0; i < n && (count <= 0 || got < count); i++) {
			if (!si[i].valid_data || !selected(o->dev, sample_device(t, buf[i])))
				continue;
			print_sample(t, buf[i], o->json, o->stamp, rx_ns,
				     (long long)si[i].source_timestamp + rt_to_mono);
			got++;
		}
		/* a loan of rd's own samples: returning it cannot fail */
		if (n > 0)
			(void)dds_return_loan(rd, buf, n);
		fflush(stdout); /* a write error shows at the end: run() checks stdout */
	}
	if (count > 0 && got < count) {
		fprintf(stderr, "havctl: echo %s: %ld of %ld samples within %g s\n",
			hav_topic_name((enum hav_topic)t), got, count, o->timeout);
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

/* The devices seen; full when one more would not fit (it is then left out, and said so). */
struct dev_table {
	struct dev_view v[MAX_DEV];
	int n, full;
};

static struct dev_view *view_of(struct dev_table *d, const char *id)
{
	for (int i = 0; i < d->n; i++)
		if (!strcmp(d->v[i].id, id))
			return &d->v[i];
	if (d->n == MAX_DEV) {
		d->full = 1;
		return NULL;
	}
	struct dev_view *w = &d->v[d->n++];
	memset(w, 0, sizeof *w);
	snprintf(w->id, sizeof w->id, "%s", id);
	snprintf(w->source, sizeof w->source, "-");
	snprintf(w->mode, sizeof w->mode, "-");
	return w;
}

/* A status sample: the daemon's own device and its streams. */
static void gather_status(struct dev_table *d, const havtune_Status *st)
{
	char list[256], *save = NULL;

	snprintf(list, sizeof list, "%s", st->devices);
	for (char *id = strtok_r(list, ",", &save); id; id = strtok_r(NULL, ",", &save)) {
		struct dev_view *w = view_of(d, id);
		if (w) /* NULL: the table is full, d->full says so */
			snprintf(w->source, sizeof w->source, "%s",
				 strcmp(id, st->device_id) ? "stream" : st->source);
	}
}

/* An exposure (r 0) or set-point (r 1) sample of a selected device. 1 when taken in. */
static int gather_sample(struct dev_table *d, int r, const void *s, dds_time_t t_src,
			 const char *dev)
{
	const char *id = sample_device(HAV_T_EXPOSURE, s);
	struct dev_view *w;

	if (!selected(dev, id) || !(w = view_of(d, id)))
		return 0;
	if (r == 0) {
		const havtune_Exposure *e = s;
		w->a8 = e->a8;
		w->exposure_s = e->exposure_time_s;
		w->t_exp = t_src;
		w->have_exp = 1;
	} else {
		const havtune_Setpoint *sp = s;
		snprintf(w->mode, sizeof w->mode, "%s", sp->mode);
		w->pressure_pa = sp->pressure_pa;
		w->have_sp = 1;
	}
	return 1;
}

/* Take what the readers (exposure, set-point, status; 0 = none) hold into the table; the
 * samples taken, or a negative DDS return code. */
static int gather(const dds_entity_t rd[3], struct dev_table *d, const char *dev)
{
	void *buf[16];
	dds_sample_info_t si[16];
	int got = 0;

	for (int r = 0; r < 3; r++) {
		int k;
		if (rd[r] <= 0)
			continue;
		memset(buf, 0, sizeof buf);
		while ((k = dds_take(rd[r], buf, si, 16, 16)) > 0) {
			for (int i = 0; i < k; i++) {
				if (!si[i].valid_data)
					continue;
				if (r == 2)
					gather_status(d, buf[i]);
				else
					got += gather_sample(d, r, buf[i], si[i].source_timestamp,
							     dev);
			}
			(void)dds_return_loan(rd[r], buf, k); /* rd's own loan: cannot fail */
			memset(buf, 0, sizeof buf);
		}
		if (k < 0)
			return k;
	}
	return got;
}

/* More than MAX_DEV devices: say that the rest are left out. */
static void note_full(const struct dev_table *d, const char *what)
{
	if (d->full)
		fprintf(stderr, "havctl: more than %d devices on the domain: %s the first %d only\n",
			MAX_DEV, what, MAX_DEV);
}

static void ls_row(const struct dev_view *v, dds_time_t now, int json)
{
	double age = v->have_exp ? (double)(now - v->t_exp) / 1e9 : NAN;
	char e[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (json) {
		hav_json j;
		hav_json_init(&j, stdout);
		hav_json_obj(&j, NULL);
		hav_json_str(&j, "device_id", v->id);
		hav_json_str(&j, "source", v->source);
		hav_json_str(&j, "mode", v->mode);
		hav_json_num(&j, "a8", v->have_exp ? v->a8 : NAN);
		hav_json_num(&j, "age_s", age);
		hav_json_end(&j);
	} else if (v->have_exp) {
		printf("%-24s %-18s %-13s %9.3f %7.1fs\n", shown(v->id, e), v->source, v->mode,
		       v->a8, age);
	} else {
		printf("%-24s %-18s %-13s %9s %8s\n", shown(v->id, e), v->source, v->mode, "-",
		       "-");
	}
}

/* ls: devices seen on the domain with their source, mode, today's A(8) and the age of their
 * last exposure sample. */
static int do_ls(dds_entity_t pp, const struct ctl_opts *o)
{
	const dds_entity_t rd[3] = { reader_for(pp, o->prefix, HAV_T_EXPOSURE),
				     reader_for(pp, o->prefix, HAV_T_SETPOINT),
				     reader_for(pp, o->prefix, HAV_T_STATUS) };
	/* listens --timeout when shorter than the default 5 s, else 1 s (havctl(1)) */
	double listen = o->timeout < 5 ? o->timeout : 1.0, t_end = mono_s() + listen;
	struct dev_table d = { .n = 0 };
	int rc = 0;

	for (int r = 0; r < 3; r++)
		if (rd[r] < 0) {
			fprintf(stderr, "havctl: reader: %s\n", dds_strretcode(rd[r]));
			return HAV_EXIT_FAIL;
		}
	while (mono_s() < t_end && (rc = gather(rd, &d, o->dev)) >= 0)
		dds_sleepfor(DDS_MSECS(50));
	if (rc < 0) {
		fprintf(stderr, "havctl: ls: %s\n", dds_strretcode(rc));
		return HAV_EXIT_FAIL;
	}
	dds_time_t now = dds_time();
	if (!o->json)
		printf("%-24s %-18s %-13s %9s %8s\n", "DEVICE", "SOURCE", "MODE", "A(8)", "AGE");
	for (int i = 0; i < d.n; i++)
		ls_row(&d.v[i], now, o->json);
	note_full(&d, "listed");
	if (!d.n && named(o->dev)) {
		fprintf(stderr, "havctl: ls: device %s not seen within %g s\n", o->dev, listen);
		return HAV_EXIT_FAIL;
	}
	return HAV_EXIT_OK;
}

/* Does the set-point / exposure of w show the command's effect? */
static int effect_shows(const struct ctl_opts *o, const struct dev_view *w,
			double exposure_before)
{
	static const char *const tuner_states[] = { "idle", "switched_off", "tracking", "hold",
						    "fault" };
	switch (o->kind) {
	case havtune_CMD_RESET_EXPOSURE:
		return w->have_exp && (w->exposure_s < exposure_before - 1e-9 || w->exposure_s <= 0.2);
	case havtune_CMD_SET_MODE:
		if (!w->have_sp)
			return 0;
		if (!strcmp(o->arg2, "adaptive")) {
			for (size_t i = 0; i < sizeof tuner_states / sizeof *tuner_states; i++)
				if (!strcmp(w->mode, tuner_states[i]))
					return 1;
			return !strcmp(w->mode, "adaptive");
		}
		return !strcmp(w->mode, o->arg2);
	default: /* set pressure: manual at that pressure. A manual override is exact (havd
		  * clamps it to the actuator and nothing else), so a tolerance of 1 Pa would take
		  * the set-point of before the command (a tuned 300.9 Pa for a request of 300) as
		  * its effect and print it. */
		return w->have_sp && !strcmp(w->mode, "manual") &&
		       fabs(w->pressure_pa - o->pressure) <= fmax(0.01, 1e-9 * fabs(o->pressure));
	}
}

/* A role without the command grant (a viewer): say so in one line. */
static dds_entity_t refused_by_security(void)
{
	fprintf(stderr, "havctl: %s may not send commands (its DDS Security permissions have no "
		"publish grant for the command topic)\n", hav_dds_security_subject());
	return DDS_RETCODE_NOT_ALLOWED_BY_SECURITY;
}

#define MAX_PEERS 64

/* The participants of the endpoints matched with e (a reader: the writers; a writer: the
 * readers); their number, at most MAX_PEERS. */
static int matched_participants(dds_entity_t e, int writers, dds_guid_t *out)
{
	dds_instance_handle_t h[MAX_PEERS];
	dds_return_t n = writers ? dds_get_matched_publications(e, h, MAX_PEERS)
				 : dds_get_matched_subscriptions(e, h, MAX_PEERS);
	int k = 0;

	for (int i = 0; i < (int)n && i < MAX_PEERS; i++) {
		dds_builtintopic_endpoint_t *ep = writers ? dds_get_matched_publication_data(e, h[i])
							  : dds_get_matched_subscription_data(e, h[i]);
		if (!ep)
			continue;
		out[k++] = ep->participant_key;
		dds_builtintopic_free_endpoint(ep);
	}
	return k;
}

/* Has every havd seen (a participant whose Status writer has matched st) a command reader
 * matched with wr? Commands are volatile: a write sent when only havfleet's command reader
 * had matched (it also reads commands, for acknowledgements) was lost for a havd whose
 * reader matched a moment later (tests/integ/havd_operators.sh under ASan). */
static int every_havd_matched(dds_entity_t st, dds_entity_t wr)
{
	dds_guid_t d[MAX_PEERS], r[MAX_PEERS];
	int nd = matched_participants(st, 1, d), nr = matched_participants(wr, 0, r);

	if (nd == 0)
		return 0;
	for (int i = 0; i < nd; i++) {
		int found = 0;
		for (int j = 0; j < nr && !found; j++)
			found = !memcmp(&d[i], &r[j], sizeof d[i]);
		if (!found)
			return 0;
	}
	return 1;
}

/* The command's writer, once the readers it is for have matched (commands are volatile):
 * for havd's commands every havd seen on the domain, for an acknowledgement a havfleet. */
static dds_entity_t command_writer(dds_entity_t pp, const struct ctl_opts *o, double t_end)
{
	dds_entity_t tp = hav_topic_create(pp, HAV_T_COMMAND, o->prefix), wr;
	dds_entity_t st = o->kind == havtune_CMD_ACK_ALERT ? 0
							  : reader_for(pp, o->prefix, HAV_T_STATUS);
	dds_publication_matched_status_t ms;
	dds_qos_t *q;

	if (tp == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY)
		return refused_by_security();
	if (tp < 0) {
		fprintf(stderr, "havctl: topic: %s\n", dds_strretcode(tp));
		return tp;
	}
	q = hav_topic_qos(HAV_T_COMMAND);
	wr = dds_create_writer(pp, tp, q, NULL);
	dds_delete_qos(q);
	if (wr == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY)
		return refused_by_security();
	if (wr < 0) {
		fprintf(stderr, "havctl: writer: %s\n", dds_strretcode(wr));
		return wr;
	}
	for (;;) {
		dds_return_t r = dds_get_publication_matched_status(wr, &ms);
		if (r < 0) {
			fprintf(stderr, "havctl: writer: %s\n", dds_strretcode(r));
			return r;
		}
		/* st stays with the participant, deleted with it when havctl ends */
		if (ms.current_count > 0 && (st <= 0 || every_havd_matched(st, wr)))
			return wr;
		if (mono_s() > t_end) {
			fprintf(stderr, "havctl: no %s found within %g s\n",
				o->kind == havtune_CMD_ACK_ALERT ? "havfleet" : "havd", o->timeout);
			return DDS_RETCODE_TIMEOUT;
		}
		dds_sleepfor(DDS_MSECS(20));
	}
}

/* The command's line for a device whose effect showed. */
static void command_done(const struct ctl_opts *o, const struct dev_view *v, double before)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (o->kind == havtune_CMD_RESET_EXPOSURE)
		printf("%s: dose reset (exposure time %.1f s -> %.1f s)\n", shown(v->id, e), before,
		       v->exposure_s);
	else if (o->kind == havtune_CMD_SET_MODE)
		printf("%s: mode %s (set-point: %s)\n", shown(v->id, e), o->arg2, v->mode);
	else
		printf("%s: manual pressure %.0f Pa\n", shown(v->id, e), v->pressure_pa);
}

/* The line for a device whose effect did not show. */
static void command_failed(const struct ctl_opts *o, const struct dev_view *v)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (o->kind == havtune_CMD_SET_PRESSURE && v->have_sp && !strcmp(v->mode, "manual"))
		fprintf(stderr, "havctl: %s: manual, but held at %.0f Pa, not %.0f Pa (outside "
			"the actuator's limits?)\n", shown(v->id, e), v->pressure_pa, o->pressure);
	else
		fprintf(stderr, "havctl: %s: the command was acknowledged but its effect did "
			"not show within %g s\n", shown(v->id, e), o->timeout);
}

/* Send a command; a daemon's reader must acknowledge it, and its effect must show in the next
 * set-point (mode, pressure) or exposure sample (reset) of every addressed device that
 * publishes; otherwise report which and exit 1. */
static int do_command(dds_entity_t pp, const struct ctl_opts *o)
{
	const dds_entity_t rd[3] = { reader_for(pp, o->prefix, HAV_T_EXPOSURE),
				     reader_for(pp, o->prefix, HAV_T_SETPOINT), 0 };
	double t_end = mono_s() + o->timeout, before[MAX_DEV];
	struct dev_table d = { .n = 0 };
	int ok[MAX_DEV] = { 0 }, g;
	havtune_Command c;
	dds_entity_t wr;

	if (rd[0] < 0 || rd[1] < 0) {
		fprintf(stderr, "havctl: topic: %s\n", dds_strretcode(rd[0] < 0 ? rd[0] : rd[1]));
		return HAV_EXIT_FAIL;
	}
	if ((wr = command_writer(pp, o, t_end)) < 0)
		return HAV_EXIT_FAIL;
	/* The addressed devices as they stand (transient-local: their current values). */
	for (double t_seen = mono_s() + 0.3; mono_s() < t_seen;) {
		if ((g = gather(rd, &d, o->dev)) < 0) {
			fprintf(stderr, "havctl: %s\n", dds_strretcode(g));
			return HAV_EXIT_FAIL;
		}
		dds_sleepfor(DDS_MSECS(20));
	}
	if (named(o->dev))
		(void)view_of(&d, o->dev); /* a named device must answer, seen or not (a full
					       table: d.full says so below) */
	for (int i = 0; i < d.n; i++) {
		before[i] = d.v[i].have_exp ? d.v[i].exposure_s : INFINITY;
		d.v[i].have_exp = d.v[i].have_sp = 0; /* only samples after the command count */
	}
	memset(&c, 0, sizeof c);
	snprintf(c.device_id, sizeof c.device_id, "%s", o->dev ? o->dev : "*");
	c.kind = (havtune_CommandKind)o->kind;
	snprintf(c.mode, sizeof c.mode, "%s", o->kind == havtune_CMD_SET_MODE ? o->arg2 : "");
	c.pressure_pa = o->pressure;
	c.seq = (uint64_t)time(NULL);
	if (dds_write(wr, &c) < 0 || dds_wait_for_acks(wr, DDS_SECS(2)) < 0) {
		fprintf(stderr, "havctl: command not acknowledged\n");
		return HAV_EXIT_FAIL;
	}
	int left = d.n;
	while (left > 0 && mono_s() < t_end) {
		int n0 = d.n;
		if ((g = gather(rd, &d, o->dev)) < 0) {
			fprintf(stderr, "havctl: %s\n", dds_strretcode(g));
			return HAV_EXIT_FAIL;
		}
		for (int i = n0; i < d.n; i++)
			before[i] = INFINITY; /* appeared after the command */
		left = 0;
		for (int i = 0; i < d.n; i++) {
			if (!ok[i] && effect_shows(o, &d.v[i], before[i])) {
				ok[i] = 1;
				command_done(o, &d.v[i], before[i]);
			}
			left += !ok[i];
		}
		if (left)
			dds_sleepfor(DDS_MSECS(20));
	}
	for (int i = 0; i < d.n; i++)
		if (!ok[i])
			command_failed(o, &d.v[i]);
	note_full(&d, "the effect was checked on");
	if (!d.n)
		printf("command acknowledged (no device has published yet)\n");
	return left ? HAV_EXIT_FAIL : HAV_EXIT_OK;
}

/* ---- operators and alerts (havfleet's topics) ------------------------------------------ */

#define MAX_OPERATORS 256

/* operators: each person's day as havfleet last published it (transient-local: the current
 * values arrive at once), read after listening like ls. */
static int do_operators(dds_entity_t pp, const struct ctl_opts *o)
{
	dds_entity_t rd = reader_for(pp, o->prefix, HAV_T_OPERATOR);
	double listen = o->timeout < 5 ? o->timeout : 1.0;
	void *buf[MAX_OPERATORS] = {NULL};
	dds_sample_info_t si[MAX_OPERATORS];
	hav_json j;

	if (rd < 0) {
		fprintf(stderr, "havctl: reader: %s\n", dds_strretcode(rd));
		return HAV_EXIT_FAIL;
	}
	dds_sleepfor((dds_duration_t)(listen * 1e9));
	/* keep-last 1 per (operator, day): read gives each one's latest */
	int n = dds_read(rd, buf, si, MAX_OPERATORS, MAX_OPERATORS);
	if (n < 0) {
		fprintf(stderr, "havctl: operators: %s\n", dds_strretcode(n));
		return HAV_EXIT_FAIL;
	}
	if (!o->json)
		printf("%-20s %-10s  %s\n", "OPERATOR", "DAY", "EXPOSURE");
	int shown_n = 0;
	for (int i = 0; i < n; i++) {
		if (!si[i].valid_data)
			continue;
		hav_json_init(&j, stdout);
		print_operator(&j, buf[i], o->json);
		if (o->json)
			hav_json_end(&j);
		shown_n++;
	}
	if (n > 0)
		(void)dds_return_loan(rd, buf, n); /* rd's own loan */
	if (n == MAX_OPERATORS)
		fprintf(stderr, "havctl: operators: only the first %d listed\n", MAX_OPERATORS);
	if (!shown_n && !o->json)
		printf("(no operator's exposure seen within %g s: is havfleet running?)\n", listen);
	return HAV_EXIT_OK;
}

/* Whether a Partial sample shows dev held by op. */
static int partial_shows(const havtune_Partial *x, const char *dev, const char *op)
{
	return x->active && !strcmp(x->device_id, dev) && !strcmp(x->operator_id, op);
}

/* Whether an Alert sample shows the alert acknowledged. */
static int alert_shows(const havtune_Alert *x, const char *id)
{
	return !strcmp(x->alert_id, id) && !strcmp(x->state, "acknowledged");
}

/* assign, release, ack: send the command; for assign, the device's next partial must show the
 * operator holding it (a device that is not publishing takes it at its next span: said so);
 * for ack, havfleet's alert must show it acknowledged. */
static int do_fleet_command(dds_entity_t pp, const struct ctl_opts *o)
{
	enum hav_topic watch = o->kind == havtune_CMD_ACK_ALERT ? HAV_T_ALERT : HAV_T_PARTIAL;
	dds_entity_t rd = reader_for(pp, o->prefix, watch);
	dds_entity_t rx = reader_for(pp, o->prefix, HAV_T_EXPOSURE);
	double t_end = mono_s() + o->timeout;
	char e[HAV_DEVICE_ID_ESCAPED_SIZE], op[HAV_DEVICE_ID_ESCAPED_SIZE];
	const char *user = getenv("USER");
	havtune_Command c;
	dds_entity_t wr;
	int seen_exposure = 0;

	if (rd < 0 || rx < 0) {
		fprintf(stderr, "havctl: reader: %s\n", dds_strretcode(rd < 0 ? rd : rx));
		return HAV_EXIT_FAIL;
	}
	if ((wr = command_writer(pp, o, t_end)) < 0)
		return HAV_EXIT_FAIL;
	memset(&c, 0, sizeof c);
	c.kind = (havtune_CommandKind)o->kind;
	c.seq = (uint64_t)time(NULL);
	snprintf(c.sender, sizeof c.sender, "%s", user && hav_device_id_valid(user) ? user
											 : "havctl");
	if (o->kind == havtune_CMD_ACK_ALERT) {
		snprintf(c.device_id, sizeof c.device_id, "*");
		snprintf(c.alert_id, sizeof c.alert_id, "%s", o->arg1);
	} else {
		snprintf(c.device_id, sizeof c.device_id, "%s", o->arg1);
		if (o->kind == havtune_CMD_ASSIGN)
			snprintf(c.operator_id, sizeof c.operator_id, "%s", o->arg2);
	}
	/* what was there before the command does not count; the loans returned below are rd's
	 * and rx's own, which cannot fail */
	void *buf[16] = {NULL};
	dds_sample_info_t si[16];
	int n;
	while ((n = dds_take(rd, buf, si, 16, 16)) > 0)
		(void)dds_return_loan(rd, buf, n);
	if (dds_write(wr, &c) < 0 || dds_wait_for_acks(wr, DDS_SECS(2)) < 0) {
		fprintf(stderr, "havctl: command not acknowledged\n");
		return HAV_EXIT_FAIL;
	}
	if (o->kind == havtune_CMD_RELEASE) {
		printf("%s: released (its producer's operator, or nobody, holds it)\n",
		       shown(o->arg1, e));
		return HAV_EXIT_OK;
	}
	double t_sent = mono_s();
	while (mono_s() < t_end) {
		/* an ack is volatile and idempotent: sent again each second, so that a havfleet
		 * whose command reader matched after the first (havd's matched it) still gets it */
		if (o->kind == havtune_CMD_ACK_ALERT && mono_s() - t_sent > 1.0) {
			t_sent = mono_s();
			if (dds_write(wr, &c) < 0) {
				fprintf(stderr, "havctl: ack: write failed\n");
				return HAV_EXIT_FAIL;
			}
		}
		n = dds_take(rd, buf, si, 16, 16);
		for (int i = 0; i < n; i++) {
			if (!si[i].valid_data)
				continue;
			if (o->kind == havtune_CMD_ACK_ALERT ? alert_shows(buf[i], o->arg1)
							     : partial_shows(buf[i], o->arg1, o->arg2)) {
				(void)dds_return_loan(rd, buf, n);
				if (o->kind == havtune_CMD_ACK_ALERT)
					printf("%s: acknowledged by %s\n", o->arg1, c.sender);
				else
					printf("%s: held by %s\n", shown(o->arg1, e), shown(o->arg2, op));
				return HAV_EXIT_OK;
			}
		}
		if (n > 0)
			(void)dds_return_loan(rd, buf, n);
		int m = dds_take(rx, buf, si, 16, 16);
		for (int i = 0; i < m; i++)
			seen_exposure |= si[i].valid_data &&
					 !strcmp(((const havtune_Exposure *)buf[i])->device_id, o->arg1);
		if (m > 0)
			(void)dds_return_loan(rx, buf, m);
		dds_sleepfor(DDS_MSECS(20));
	}
	if (o->kind == havtune_CMD_ASSIGN && !seen_exposure) {
		printf("%s: assignment to %s acknowledged (the device is not publishing: it takes "
		       "effect at its next span)\n", shown(o->arg1, e), shown(o->arg2, op));
		return HAV_EXIT_OK;
	}
	if (o->kind == havtune_CMD_ACK_ALERT)
		fprintf(stderr, "havctl: ack: alert %s not shown acknowledged within %g s (no such "
			"alert?)\n", shown(o->arg1, e), o->timeout);
	else
		fprintf(stderr, "havctl: assign: %s did not show %s holding it within %g s\n",
			shown(o->arg1, e), shown(o->arg2, op), o->timeout);
	return HAV_EXIT_FAIL;
}

/* ---- the command line ------------------------------------------------------------------ */

enum { OPT_DEVICE = 0x100, OPT_PREFIX, OPT_DOMAIN, OPT_JSON, OPT_STAMP, OPT_COUNT, OPT_TIMEOUT,
       OPT_HELP };

/* "havctl: MSG" on stderr; HAV_EXIT_USAGE. */
static int bad(const char *msg)
{
	fprintf(stderr, "havctl: %s\n", msg);
	return HAV_EXIT_USAGE;
}

/* getopt_long's '?' or ':' as one line naming what was given. */
static int bad_option(int code, char **argv)
{
	char msg[320], e[HAV_DEVICE_ID_ESCAPED_SIZE];
	const char *arg = argv[optind - 1];

	if (optopt && optopt < 0x100)
		snprintf(msg, sizeof msg, "-%c: unknown option (see --help)", optopt);
	else if (code == ':')
		snprintf(msg, sizeof msg, "%s: missing value (see --help)", shown(arg, e));
	else
		snprintf(msg, sizeof msg, "%s: unknown option (see --help)", shown(arg, e));
	return bad(msg);
}

/* A device id given on the command line: "*" (every device) or the contract's syntax. */
static int check_device(const char *dev)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE], msg[400];

	if (!strcmp(dev, "*") || hav_device_id_valid(dev))
		return 0;
	snprintf(msg, sizeof msg, "--device: \"%s\" is not " HAV_DEVICE_ID_RULE " (or *)",
		 shown(dev, e));
	return bad(msg);
}

/* One option's value into o (both the global and a command's); 0 or an exit status. */
static int take(struct ctl_opts *o, int code, const char *v)
{
	char err[256], e[HAV_DEVICE_ID_ESCAPED_SIZE], msg[400];

	switch (code) {
	case OPT_DEVICE:
		o->dev = v;
		return check_device(v);
	case OPT_PREFIX:
		if (!hav_topic_prefix_valid(v)) {
			snprintf(msg, sizeof msg, "--prefix: \"%s\" is not " HAV_TOPIC_PREFIX_RULE,
				 shown(v, e));
			return bad(msg);
		}
		o->prefix = v;
		return 0;
	case OPT_DOMAIN:
		return hav_cli_long(v, "--dds-domain", 0, 232, &o->domain, err, sizeof err)
			       ? bad(err) : 0;
	case OPT_JSON: o->json = 1; return 0;
	case OPT_STAMP: o->stamp = 1; return 0;
	case OPT_COUNT:
		return hav_cli_long(v, "--count", 1, 1000000000L, &o->count, err, sizeof err)
			       ? bad(err) : 0;
	case OPT_TIMEOUT:
		return hav_cli_double(v, "--timeout", 0.0, 86400.0, &o->timeout, err, sizeof err)
			       ? bad(err) : 0;
	default: /* not reached: the tables hold only the codes above */
		return bad("an option without a handler");
	}
}

/* The global options, up to the command (the first operand). 0, -1 after --help, or an exit
 * status. */
static int parse_global(int argc, char **argv, struct ctl_opts *o)
{
	static const struct option opts[] = {
		{ "help", no_argument, NULL, OPT_HELP },
		{ "device", required_argument, NULL, OPT_DEVICE },
		{ "prefix", required_argument, NULL, OPT_PREFIX },
		{ "dds-domain", required_argument, NULL, OPT_DOMAIN },
		{ NULL, 0, NULL, 0 },
	};
	int code, rc;

	opterr = 0; /* the messages name the argument given */
	optind = 1;
	/* "+": stop at the command, whose own options follow it */
	while ((code = getopt_long(argc, argv, "+:", opts, NULL)) != -1) {
		if (code == OPT_HELP)
			return -1;
		if (code == '?' || code == ':')
			return bad_option(code, argv);
		if ((rc = take(o, code, optarg)))
			return rc;
	}
	if (optind >= argc)
		return bad("missing command (see --help)");
	o->cmd = argv[optind];
	return 0;
}

/* The next operand of the command (at most two); 0 or HAV_EXIT_USAGE. */
static int operand(struct ctl_opts *o, const char *v)
{
	char msg[320], e[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (!o->arg1) {
		o->arg1 = v;
	} else if (!o->arg2) {
		o->arg2 = v;
	} else {
		snprintf(msg, sizeof msg, "%s: unexpected argument", shown(v, e));
		return bad(msg);
	}
	return 0;
}

/* The command's operands and options, in any order (argv[0] is the command). 0 or an exit
 * status. */
static int parse_command(int argc, char **argv, struct ctl_opts *o)
{
	static const struct option opts[] = {
		{ "json", no_argument, NULL, OPT_JSON },
		{ "stamp", no_argument, NULL, OPT_STAMP },
		{ "count", required_argument, NULL, OPT_COUNT },
		{ "timeout", required_argument, NULL, OPT_TIMEOUT },
		{ "device", required_argument, NULL, OPT_DEVICE },
		{ NULL, 0, NULL, 0 },
	};
	int code, rc;

	optind = 0; /* a new argument vector: getopt starts over */
	/* "-": operands come back in order as code 1, whatever POSIXLY_CORRECT says */
	while ((code = getopt_long(argc, argv, "-:", opts, NULL)) != -1) {
		if (code == 1)
			rc = operand(o, optarg);
		else if (code == '?' || code == ':')
			rc = bad_option(code, argv);
		else
			rc = take(o, code, optarg);
		if (rc)
			return rc;
	}
	for (; optind < argc; optind++) /* what follows "--" */
		if ((rc = operand(o, argv[optind])))
			return rc;
	return 0;
}

/* The command and its operands make sense (before DDS starts, so that usage errors are
 * quick). 0 or HAV_EXIT_USAGE. */
static int check_command(struct ctl_opts *o)
{
	char err[400], e[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (!strcmp(o->cmd, "echo")) {
		o->topic = o->arg1 ? hav_topic_from_name(o->arg1) : -1;
		if (o->topic < 0 || o->topic == HAV_T_COMMAND) {
			fprintf(stderr, "havctl: echo: TOPIC \"%s\" is not exposure, spectrum, "
					"setpoint, status, partial, operator or alert\n",
				o->arg1 ? shown(o->arg1, e) : "");
			return HAV_EXIT_USAGE;
		}
	} else if (!strcmp(o->cmd, "assign") || !strcmp(o->cmd, "release")) {
		int assign = !strcmp(o->cmd, "assign");
		o->kind = assign ? havtune_CMD_ASSIGN : havtune_CMD_RELEASE;
		if (!o->arg1 || (assign && !o->arg2) || (!assign && o->arg2))
			return bad(assign ? "assign: expected DEVICE OPERATOR"
					  : "release: expected DEVICE");
		if (!hav_device_id_valid(o->arg1)) {
			snprintf(err, sizeof err, "%s: DEVICE \"%s\" is not " HAV_DEVICE_ID_RULE,
				 o->cmd, shown(o->arg1, e));
			return bad(err);
		}
		if (assign && !hav_operator_id_valid(o->arg2)) {
			snprintf(err, sizeof err, "assign: OPERATOR \"%s\" is not "
				 HAV_OPERATOR_ID_RULE, shown(o->arg2, e));
			return bad(err);
		}
	} else if (!strcmp(o->cmd, "ack")) {
		o->kind = havtune_CMD_ACK_ALERT;
		if (!o->arg1 || o->arg2)
			return bad("ack: expected ALERT_ID");
		size_t len = strlen(o->arg1);
		int ok = len > 0 && len < 128;
		for (size_t i = 0; ok && i < len; i++)
			ok = o->arg1[i] > 0x20 && o->arg1[i] < 0x7f;
		if (!ok) {
			snprintf(err, sizeof err, "ack: ALERT_ID \"%s\" is not 1..127 printable "
				 "characters (as havctl echo alert shows them)", shown(o->arg1, e));
			return bad(err);
		}
	} else if (!strcmp(o->cmd, "set")) {
		if (!o->arg1 || !o->arg2 || (strcmp(o->arg1, "mode") && strcmp(o->arg1, "pressure")))
			return bad("set: expected \"mode MODE\" or \"pressure PA\"");
		if (!strcmp(o->arg1, "mode")) {
			o->kind = havtune_CMD_SET_MODE;
			if (strcmp(o->arg2, "off") && strcmp(o->arg2, "passive") &&
			    strcmp(o->arg2, "adaptive") && strcmp(o->arg2, "manual")) {
				fprintf(stderr, "havctl: set mode: \"%s\" is not off, passive, "
						"adaptive or manual\n", o->arg2);
				return HAV_EXIT_USAGE;
			}
		} else {
			o->kind = havtune_CMD_SET_PRESSURE;
			if (hav_cli_double(o->arg2, "pressure", 0.0, 1e7, &o->pressure, err,
					   sizeof err) < 0)
				return bad(err);
		}
	} else if (!strcmp(o->cmd, "reset-exposure")) {
		o->kind = havtune_CMD_RESET_EXPOSURE;
	} else if (strcmp(o->cmd, "status") && strcmp(o->cmd, "ls") &&
		   strcmp(o->cmd, "operators")) {
		fprintf(stderr, "havctl: %s: unknown command (see --help)\n", o->cmd);
		return HAV_EXIT_USAGE;
	}
	return 0;
}

static int run(const struct ctl_opts *o)
{
	dds_entity_t pp;
	int rc;

	if (hav_dds_security_check("havctl") < 0)
		return HAV_EXIT_USAGE;
	pp = hav_dds_participant(o->domain);

	if (pp < 0) {
		fprintf(stderr, "havctl: DDS participant: %s\n", dds_strretcode(pp));
		return HAV_EXIT_FAIL;
	}
	if (!strcmp(o->cmd, "echo"))
		rc = do_echo(pp, o, o->topic, o->count);
	else if (!strcmp(o->cmd, "status"))
		rc = do_echo(pp, o, HAV_T_STATUS, o->count ? o->count : 1);
	else if (!strcmp(o->cmd, "ls"))
		rc = do_ls(pp, o);
	else if (!strcmp(o->cmd, "operators"))
		rc = do_operators(pp, o);
	else if (o->kind == havtune_CMD_ASSIGN || o->kind == havtune_CMD_RELEASE ||
		 o->kind == havtune_CMD_ACK_ALERT)
		rc = do_fleet_command(pp, o);
	else
		rc = do_command(pp, o);
	/* the process ends: the participant and everything in it go with it either way */
	(void)dds_delete(pp);
	if (fflush(stdout) && rc == HAV_EXIT_OK) {
		fprintf(stderr, "havctl: stdout: %s\n", strerror(errno));
		rc = HAV_EXIT_FAIL;
	}
	return rc;
}

int main(int argc, char **argv)
{
	struct ctl_opts o = { .timeout = 5.0 };
	hav_client_config cc;
	char err[256];
	int rc;

	if (hav_client_config_load(&cc, err, sizeof err) < 0)
		return bad(err);
	o.prefix = cc.topic_prefix;
	o.domain = cc.dds_domain;
	if ((rc = parse_global(argc, argv, &o)) < 0) {
		usage(stdout);
		return HAV_EXIT_OK;
	}
	if (rc || (rc = parse_command(argc - optind, argv + optind, &o)) ||
	    (rc = check_command(&o)))
		return rc;
	return run(&o);
}
