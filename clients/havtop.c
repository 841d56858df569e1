// SPDX-License-Identifier: MIT
// havtop: terminal dashboard over DDS: each device's dose against EAV/ELV, tuning, spectrum;
// each person's day across tools (havfleet's operator and alert topics).
#include <errno.h>
#include <getopt.h>
#include <locale.h>
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <curses.h>
#include <dds/dds.h>

#include "cli.h"
#include "clientcfg.h"
#include "ddssec.h"
#include "havtune/havtune.h"
#include "havtune/ids.h"
#include "plot.h"
#include "roles.h"
#include "havtune/topics.h"
#include "validity.h"

/* ISO 5349-1 / Directive 2002/44/EC daily exposure action and limit values, A(8), m/s^2 */
#define EAV 2.5
#define ELV 5.0
#define MAX_DEV 64
#define MAX_OPS 256
#define MAX_ALERTS 512
#define MAX_TOOLS 64 /* the bound of Operator.tools in idl/havtune.idl */
#define STALE_S 3.0

static void usage(FILE *f)
{
	fprintf(f,
		"usage: havtop [--device ID] [--domain N] [--interval S] [--prefix P] [--no-color]\n"
		"              [--operators]\n"
		"Terminal dashboard of the havd daemons on the DDS domain: per device today's\n"
		"A(8) against EAV (2.5 m/s^2) and ELV (5 m/s^2), points, time left to each, a_hv,\n"
		"f_op, f_I, pressure, mode, confidence, the weighted one-third-octave spectrum, flags.\n"
		"  --device ID    show this device only (default: every device on the domain)\n"
		"  --domain N     DDS domain id, 0..232 [CycloneDDS default]\n"
		"  --interval S   redraw period, s, 0.1..60 [0.5]\n"
		"  --prefix P     topic name prefix [$HAV_TOPIC_PREFIX or \"havtune_\"]\n"
		"  --no-color     no colours (also when NO_COLOR is set or the terminal has none)\n"
		"  --operators    start in the operators view: each person's A(8) today across\n"
		"                 tools, points, status, time to EAV/ELV, tools, active alerts\n"
		"keys: Up/Down/Tab select a device, Enter toggles list+detail / detail only,\n"
		"      r reset the selected device's dose (asks y/n), m change its mode,\n"
		"      o operators view / devices view, q quit.\n"
		"DDS: CYCLONEDDS_URI as for havd. Exit 0 on q, 2 on bad usage, 1 on failure.\n");
}

struct device {
	char id[64];
	havtune_Exposure exp;
	havtune_Setpoint sp;
	double f_op_spec;
	havtune_Band bands[64];
	uint32_t nbands;
	double t_exp, t_sp, t_spec; /* monotonic receipt time, s; 0 = never */
};

struct daemon_status {
	havtune_Status st;
	double t;
};

static struct device devs[MAX_DEV];
static int ndev;
static struct daemon_status stats[MAX_DEV];
static int nstat;

/* One tool's share of a person's day: a private copy of a ToolShare (no pointer into a loan). */
struct tool {
	char device_id[64];
	double ahv, trigger_time_s, a8, points;
};

/* A person's day as havfleet last published it (the Operator topic), copied. */
struct person {
	char id[64], day[32], status[16];
	double a8, points, time_to_eav_s, time_to_elv_s;
	struct tool tools[MAX_TOOLS];
	uint32_t ntools;
};

/* An alert's latest state (the Alert topic), copied. */
struct alert {
	char id[128], kind[32], severity[16], state[16], operator_id[64], device_id[64], day[32];
	char message[256];
	double value, threshold;
};

static struct person ops[MAX_OPS];
static int nops;
static struct alert alerts[MAX_ALERTS];
static int nalerts;
static unsigned long long dropped_ops, dropped_alerts; /* samples for which a table was full */
static int fleet_writers = -1; /* havfleet instances the operator reader matches; -1 unknown */
static volatile sig_atomic_t quit_flag;
static const char *only; /* --device: the one device shown, or NULL for all */
static int use_color;

enum { PAIR_OK = 1, PAIR_WARN, PAIR_BAD, PAIR_HEAD, PAIR_BAR };

static double mono_s(void)
{
	struct timespec ts;

	(void)clock_gettime(CLOCK_MONOTONIC, &ts); /* cannot fail: a valid clock and pointer */
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void on_signal(int sig)
{
	(void)sig;
	quit_flag = 1;
}

static struct device *device_get(const char *id)
{
	for (int i = 0; i < ndev; i++)
		if (!strcmp(devs[i].id, id))
			return &devs[i];
	if (ndev == MAX_DEV || !*id || (only && strcmp(id, only)))
		return NULL;
	struct device *d = &devs[ndev++];
	memset(d, 0, sizeof *d);
	snprintf(d->id, sizeof d->id, "%s", id);
	d->f_op_spec = NAN;
	return d;
}

/* A string from DDS as printable ASCII (hav_device_id_escape): a hostile id, status or
 * message (every string a sample carries) can neither move the cursor nor forge a row. */
#define ESC_SIZE (4 * 256 + 1)
static const char *esc(char out[ESC_SIZE], const char *s)
{
	(void)hav_device_id_escape(out, ESC_SIZE, s, SIZE_MAX); /* a cut one ends in "..." */
	return out;
}

/* ---- DDS ------------------------------------------------------------------------------- */

/* The participant with a reader of every state topic and the command writer. */
struct bus {
	dds_entity_t pp, rd[HAV_T_COUNT], wr;
	unsigned rd_mask; /* the topics of rd[] (1u << t) */
	unsigned long long seq;
};

static int bus_open(struct bus *c, long domain, const char *prefix, char *err, size_t n)
{
	unsigned cmd;

	memset(c, 0, sizeof *c);
	c->pp = hav_dds_participant(domain);
	if (c->pp < 0) {
		snprintf(err, n, "DDS participant: %s", dds_strretcode(c->pp));
		return -EIO;
	}
	/* What havtop reads is the viewer's row of dds/secure/roles that it shows: the devices
	 * view's exposure, spectrum, set-point and status, and the operators view's operator and
	 * alert (havfleet's join); not partial, which havfleet has already summed into each
	 * person's day. It sends commands as the supervisor's row allows (refused for a viewer's
	 * identity). */
	if (hav_role_topics("viewer", HAV_ROLE_SUBSCRIBE, &c->rd_mask) < 0 ||
	    hav_role_topics("supervisor", HAV_ROLE_PUBLISH, &cmd) < 0 ||
	    (c->rd_mask & (1u << HAV_T_COMMAND))) {
		snprintf(err, n, "dds/secure/roles: no viewer or supervisor row, or a viewer reads "
			 "commands");
		return -EINVAL;
	}
	c->rd_mask &= (1u << HAV_T_EXPOSURE) | (1u << HAV_T_SPECTRUM) | (1u << HAV_T_SETPOINT) |
		      (1u << HAV_T_STATUS) | (1u << HAV_T_OPERATOR) | (1u << HAV_T_ALERT);
	for (int t = 0; t < HAV_T_COUNT; t++) {
		dds_entity_t tp;
		dds_qos_t *q;
		if (!((c->rd_mask | (cmd & (1u << HAV_T_COMMAND))) & (1u << t)))
			continue;
		tp = hav_topic_create(c->pp, (enum hav_topic)t, prefix);
		if (t == HAV_T_COMMAND && tp == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY)
			continue; /* a viewer's identity: read-only (send_command says so) */
		if (tp < 0) {
			snprintf(err, n, "topic %s: %s", hav_topic_name((enum hav_topic)t),
				 dds_strretcode(tp));
			return -EIO;
		}
		q = hav_topic_qos((enum hav_topic)t);
		if (t == HAV_T_COMMAND)
			c->wr = dds_create_writer(c->pp, tp, q, NULL);
		else
			c->rd[t] = dds_create_reader(c->pp, tp, q, NULL);
		dds_delete_qos(q);
		if ((t == HAV_T_COMMAND ? c->wr : c->rd[t]) < 0) {
			snprintf(err, n, "%s %s: %s", t == HAV_T_COMMAND ? "writer" : "reader",
				 hav_topic_name((enum hav_topic)t),
				 dds_strretcode(t == HAV_T_COMMAND ? c->wr : c->rd[t]));
			return -EIO;
		}
	}
	return 0;
}

/* A bounded string field of a sample into dst (NUL-terminated even when the field was not);
 * the bytes stay as sent: they are escaped where they are drawn. */
static void copy_field(char *dst, size_t n, const char *src, size_t srcn)
{
	size_t k = 0;

	while (k + 1 < n && k < srcn && src[k])
		k++;
	memcpy(dst, src, k);
	dst[k] = 0;
}

#define COPY(dst, src) copy_field((dst), sizeof(dst), (src), sizeof(src))

/* An Operator sample into the people's table (one entry per operator and day); the sequence
 * of tools copied, at most MAX_TOOLS. */
static void person_take(const havtune_Operator *o)
{
	struct person *p = NULL;
	char id[64], day[32];

	COPY(id, o->operator_id);
	COPY(day, o->day);
	for (int k = 0; k < nops && !p; k++)
		if (!strcmp(ops[k].id, id) && !strcmp(ops[k].day, day))
			p = &ops[k];
	if (!p) {
		if (nops == MAX_OPS) {
			dropped_ops++;
			return;
		}
		p = &ops[nops++];
	}
	memset(p, 0, sizeof *p);
	memcpy(p->id, id, sizeof id);
	memcpy(p->day, day, sizeof day);
	COPY(p->status, o->status);
	p->a8 = o->a8;
	p->points = o->points;
	p->time_to_eav_s = o->time_to_eav_s;
	p->time_to_elv_s = o->time_to_elv_s;
	p->ntools = o->tools._length < MAX_TOOLS ? o->tools._length : MAX_TOOLS;
	for (uint32_t k = 0; k < p->ntools && o->tools._buffer; k++) {
		const havtune_ToolShare *ts = &o->tools._buffer[k];
		COPY(p->tools[k].device_id, ts->device_id);
		p->tools[k].ahv = ts->ahv;
		p->tools[k].trigger_time_s = ts->trigger_time_s;
		p->tools[k].a8 = ts->a8;
		p->tools[k].points = ts->points;
	}
	if (!o->tools._buffer)
		p->ntools = 0;
}

/* An Alert sample into the alerts' table: its latest state by id. */
static void alert_take(const havtune_Alert *s)
{
	struct alert *a = NULL;
	char id[128];

	COPY(id, s->alert_id);
	for (int k = 0; k < nalerts && !a; k++)
		if (!strcmp(alerts[k].id, id))
			a = &alerts[k];
	if (!a) {
		if (nalerts == MAX_ALERTS) {
			dropped_alerts++;
			return;
		}
		a = &alerts[nalerts++];
	}
	memcpy(a->id, id, sizeof id);
	COPY(a->kind, s->kind);
	COPY(a->severity, s->severity);
	COPY(a->state, s->state);
	COPY(a->operator_id, s->operator_id);
	COPY(a->device_id, s->device_id);
	COPY(a->day, s->day);
	COPY(a->message, s->message);
	a->value = s->value;
	a->threshold = s->threshold;
}

/* Take what has arrived; 1 when something changed. */
static int bus_poll(struct bus *c)
{
	int changed = 0;
	double now = mono_s();

	for (int t = 0; t < HAV_T_COUNT; t++) {
		void *buf[16];
		dds_sample_info_t si[16];
		int n;

		if (!(c->rd_mask & (1u << t)))
			continue;
		/* n < 0 (a DDS error) leaves the topic to the next poll, which tries again; the
		 * screen's STALE marks show a topic that stays silent */
		do {
			memset(buf, 0, sizeof buf);
			n = dds_take(c->rd[t], buf, si, 16, 16);
			for (int i = 0; i < n; i++) {
				if (!si[i].valid_data)
					continue;
				changed = 1;
				if (t == HAV_T_STATUS) {
					const havtune_Status *s = buf[i];
					int k;
					for (k = 0; k < nstat; k++)
						if (!strcmp(stats[k].st.device_id, s->device_id))
							break;
					if (k == nstat && nstat < MAX_DEV)
						nstat++;
					if (k < MAX_DEV) {
						stats[k].st = *s;
						stats[k].t = now;
					}
					continue;
				}
				if (t == HAV_T_OPERATOR) {
					person_take(buf[i]);
					continue;
				}
				if (t == HAV_T_ALERT) {
					alert_take(buf[i]);
					continue;
				}
				/* device_id is the first member of the device topics' types */
				struct device *d = device_get((const char *)buf[i]);
				if (!d)
					continue;
				if (t == HAV_T_EXPOSURE) {
					d->exp = *(const havtune_Exposure *)buf[i];
					d->t_exp = now;
				} else if (t == HAV_T_SETPOINT) {
					d->sp = *(const havtune_Setpoint *)buf[i];
					d->t_sp = now;
				} else if (t == HAV_T_SPECTRUM) {
					const havtune_Spectrum *s = buf[i];
					uint32_t nb = s->bands._length < 64 ? s->bands._length : 64;
					d->f_op_spec = s->f_op_hz;
					d->nbands = nb;
					if (nb)
						memcpy(d->bands, s->bands._buffer, nb * sizeof d->bands[0]);
					d->t_spec = now;
				}
			}
			if (n > 0) /* the reader's own loan: returning it cannot fail */
				(void)dds_return_loan(c->rd[t], buf, n);
		} while (n == 16);
	}
	if (c->rd_mask & (1u << HAV_T_OPERATOR)) {
		/* the people's rows stay when havfleet goes (the last values it published); the
		 * header says that nobody publishes them any more */
		dds_subscription_matched_status_t ms;
		int w = dds_get_subscription_matched_status(c->rd[HAV_T_OPERATOR], &ms) < 0
				? -1 : (int)ms.current_count;
		changed |= w != fleet_writers;
		fleet_writers = w;
	}
	return changed;
}

/* Send a command to one device; a one-line result in msg. */
static int send_command(struct bus *c, const char *dev, havtune_CommandKind kind,
			const char *mode, char *msg, size_t n)
{
	dds_publication_matched_status_t ms;
	havtune_Command cmd;
	char e[ESC_SIZE];

	if (!c->wr) {
		snprintf(msg, n, "this identity may not send commands (DDS Security permissions)");
		return -EPERM;
	}
	if (dds_get_publication_matched_status(c->wr, &ms) < 0 || ms.current_count == 0) {
		snprintf(msg, n, "no havd is listening for commands");
		return -ENOENT;
	}
	memset(&cmd, 0, sizeof cmd);
	snprintf(cmd.device_id, sizeof cmd.device_id, "%s", dev);
	cmd.kind = kind;
	snprintf(cmd.mode, sizeof cmd.mode, "%s", mode ? mode : "");
	cmd.seq = ++c->seq;
	if (dds_write(c->wr, &cmd) < 0 || dds_wait_for_acks(c->wr, DDS_SECS(1)) < 0) {
		snprintf(msg, n, "%.100s: command not acknowledged", esc(e, dev));
		return -EIO;
	}
	if (kind == havtune_CMD_RESET_EXPOSURE)
		snprintf(msg, n, "%.100s: dose reset sent (acknowledged)", esc(e, dev));
	else
		snprintf(msg, n, "%.100s: mode %s sent (acknowledged)", esc(e, dev), mode);
	return 0;
}

/* ---- drawing --------------------------------------------------------------------------- */

/* Text clipped at the right edge (a long line must never wrap onto the next row). */
static void vput(int y, int x, const char *fmt, va_list ap)
{
	char buf[512];
	int cols = getmaxx(stdscr);

	if (y < 0)
		getyx(stdscr, y, x);
	if (x >= cols)
		return;
	vsnprintf(buf, sizeof buf, fmt, ap);
	mvaddnstr(y, x, buf, cols - x);
}

__attribute__((format(printf, 3, 4))) static void put(int y, int x, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vput(y, x, fmt, ap);
	va_end(ap);
}

/* Continue at the cursor. */
__attribute__((format(printf, 1, 2))) static void more(const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vput(-1, 0, fmt, ap);
	va_end(ap);
}

static void style_on(int pair, int extra)
{
	if (use_color && pair)
		attron(COLOR_PAIR(pair));
	if (extra)
		attron(extra);
}

static void style_off(int pair, int extra)
{
	if (use_color && pair)
		attroff(COLOR_PAIR(pair));
	if (extra)
		attroff(extra);
}

static int level_pair(double a8)
{
	return a8 >= ELV ? PAIR_BAD : a8 >= EAV ? PAIR_WARN : PAIR_OK;
}

static void fmt_dur(char *s, size_t n, double t)
{
	if (!isfinite(t) || t > 99.0 * 3600.0)
		snprintf(s, n, "never");
	else if (t <= 0.0)
		snprintf(s, n, "reached");
	else if (t >= 3600.0)
		snprintf(s, n, "%dh%02dm", (int)(t / 3600.0), (int)fmod(t / 60.0, 60.0));
	else if (t >= 60.0)
		snprintf(s, n, "%dm%02ds", (int)(t / 60.0), (int)fmod(t, 60.0));
	else
		snprintf(s, n, "%.0fs", t);
}

static void fmt_hz(char *s, size_t n, double f)
{
	if (isfinite(f) && f > 0.0)
		snprintf(s, n, "%.1f Hz", f);
	else
		snprintf(s, n, "--");
}

static void flag_names(char *s, size_t n, unsigned flags)
{
	size_t k = 0;

	s[0] = 0;
	for (int b = 0; b < HAV_FLAG_COUNT && k < n; b++)
		if (flags & (1u << b))
			k += (size_t)snprintf(s + k, n - k, "%s%s", k ? "," : "",
					      hav_validity_flag_name(b));
	if (flags >> HAV_FLAG_COUNT && k < n)
		snprintf(s + k, n - k, "%s0x%x", k ? "," : "",
			 flags & ~((1u << HAV_FLAG_COUNT) - 1u)); /* bits this build does not name */
	if (!flags)
		snprintf(s, n, "none");
}

static double f_op_of(const struct device *d)
{
	return isfinite(d->f_op_spec) && d->t_spec > 0 ? d->f_op_spec : d->sp.f_op_hz;
}

/* The scale of a gauge showing a8 (m/s^2): ELV and a8 both inside. */
static double gauge_scale(double a8)
{
	return isfinite(a8) ? fmax(6.0, 1.2 * a8) : 6.0;
}

/* The bar of A(8) against EAV and ELV, w + 2 cells from x: 0..scale m/s^2 over w cells, E at
 * EAV and L at ELV (| before the fill reaches them), the cells coloured by the level. The
 * devices view's gauge and each row of the operators view. Narrowed to the screen's width
 * (a cell past the edge would wrap onto the next row); the cells it took, 0 when fewer than
 * 5 bar cells fit. */
static int gauge_bar(int y, int x, int w, double a8, double scale)
{
	if (x + w + 2 > getmaxx(stdscr))
		w = getmaxx(stdscr) - x - 2;
	if (w < 5)
		return 0;
	int fill = isfinite(a8) ? (int)lround(fmin(fmax(a8, 0.0) / scale, 1.0) * w) : 0;
	int ce = (int)lround(EAV / scale * w), cl = (int)lround(ELV / scale * w);

	mvaddch(y, x, '[');
	for (int i = 0; i < w; i++) {
		double v = (i + 0.5) / w * scale;
		int pair = i < fill ? level_pair(v) : 0;
		chtype ch = i < fill ? '#' : '.';
		if (i == ce)
			ch = i < fill ? 'E' : '|';
		else if (i == cl)
			ch = i < fill ? 'L' : '|';
		style_on(pair, 0);
		mvaddch(y, x + 1 + i, ch);
		style_off(pair, 0);
	}
	addch(']');
	return w + 2;
}

/* The devices view's gauge: the bar, EAV and ELV named below it. */
static void gauge(int y, int x, int w, double a8)
{
	double scale = gauge_scale(a8);
	int ce = (int)lround(EAV / scale * w), cl = (int)lround(ELV / scale * w);

	(void)gauge_bar(y, x, w, a8, scale); /* w fits: the callers keep it inside the screen */
	if (ce < w)
		put(y + 1, x + 1 + ce - 2, "EAV %.1f", EAV);
	if (cl < w)
		put(y + 1, x + 1 + cl - 2, "ELV %.1f", ELV);
}

/* Weighted one-third-octave band r.m.s. as vertical bars, 40 dB from the largest band. */
static void spectrum(int y, int x, int w, int h, const struct device *d)
{
	double mx = 0.0;
	int cw;

	if (h < 3 || w < 20)
		return;
	put(y, x, "weighted one-third-octave bands, m/s^2 r.m.s. (40 dB scale)");
	if (!d->nbands) {
		put(y + 1, x, "  (no band spectrum published yet)");
		return;
	}
	uint32_t imx = 0;
	for (uint32_t i = 0; i < d->nbands; i++)
		if (isfinite(d->bands[i].weighted) && d->bands[i].weighted > mx) {
			mx = d->bands[i].weighted;
			imx = i;
		}
	cw = w / (int)d->nbands;
	if (cw < 2)
		cw = 2;
	if (cw > 5)
		cw = 5;
	int rows = h - 3;
	char lm[16];
	hav_plot_band_label(lm, sizeof lm, d->bands[imx].fc_hz);
	put(y, x + 62, "  top %.3g in the %s Hz band", mx, lm);
	for (uint32_t i = 0; i < d->nbands && (int)(i + 1) * cw <= w; i++) {
		double v = d->bands[i].weighted;
		double lv = mx > 0.0 && v > 0.0 ? 1.0 + 20.0 * log10(v / mx) / 40.0 : 0.0;
		int bar = (int)lround(fmax(0.0, lv) * rows);
		int cx = x + (int)i * cw;
		style_on(PAIR_BAR, 0);
		for (int r = 0; r < bar; r++)
			for (int k = 0; k < cw - 1; k++)
				mvaddch(y + rows - r, cx + k, use_color ? ' ' | A_REVERSE : '#');
		style_off(PAIR_BAR, 0);
		/* label every band that fits: one per octave when the columns are narrow */
		int every = cw >= 5 ? 1 : cw >= 3 ? 2 : 3;
		if (i % (uint32_t)every == 0) {
			char l[16];
			int kilo = d->bands[i].fc_hz >= 995.0;
			hav_plot_band_label(l, sizeof l, d->bands[i].fc_hz / (kilo ? 1000.0 : 1.0));
			put(y + rows + 1, cx, "%s%s", l, kilo ? "k" : "");
		}
	}
	put(y + rows + 2, x, "Hz");
}

/* Detail of one device from row y down to row bottom (inclusive). */
static void detail(int y, int bottom, int cols, const struct device *d, double now)
{
	const havtune_Exposure *e = &d->exp;
	const struct daemon_status *ds = NULL;
	char a[32], b[32], c[32], fl[96], fs[96], e1[ESC_SIZE], e2[ESC_SIZE], e3[ESC_SIZE];
	int x = 1;

	for (int k = 0; k < nstat; k++)
		if (!strcmp(stats[k].st.device_id, d->id) || strstr(stats[k].st.devices, d->id))
			ds = &stats[k];
	style_on(PAIR_HEAD, A_BOLD);
	put(y, x, "device %s", esc(e1, d->id));
	style_off(PAIR_HEAD, A_BOLD);
	if (d->t_exp > 0)
		more("   day %s   included %.0f s   excluded %.0f s", esc(e1, e->day),
		     e->exposure_time_s, e->excluded_s);
	if (d->t_exp == 0 || now - d->t_exp > STALE_S) {
		/* a daemon that stopped publishing: the numbers above are old */
		style_on(PAIR_BAD, A_BOLD);
		more(d->t_exp == 0 ? "   NO EXPOSURE YET" : "   STALE %.0f s", now - d->t_exp);
		style_off(PAIR_BAD, A_BOLD);
	}
	y += 2;
	if (d->t_exp > 0) {
		style_on(level_pair(e->a8), A_BOLD);
		put(y, x, "A(8) %.3f m/s^2", e->a8);
		style_off(level_pair(e->a8), A_BOLD);
		more("  %s", e->a8 >= ELV ? "ABOVE ELV" : e->a8 >= EAV ? "above EAV" : "below EAV");
		gauge(y + 1, x, cols - 4 > 60 ? 60 : cols - 4, e->a8);
		y += 3;
		/* time_to_*_s is the whole-day exposure at today's a_hv; what is left is that
		 * minus the time already counted */
		fmt_dur(a, sizeof a, e->time_to_eav_s - e->exposure_time_s);
		fmt_dur(b, sizeof b, e->time_to_elv_s - e->exposure_time_s);
		put(y++, x, "points %.0f   time left to EAV %s   to ELV %s", e->points, a, b);
		put(y++, x, "a_hv now %.2f  running %.2f (1 s)  today %.2f m/s^2   "
			    "a_hw x %.2f y %.2f z %.2f", e->span_ahv, e->run_ahv, e->ahv, e->ahw.x,
		    e->ahw.y, e->ahw.z);
	} else {
		put(y, x, "A(8) --  (waiting for the exposure topic)");
		y += 5;
	}
	fmt_hz(a, sizeof a, f_op_of(d));
	fmt_hz(b, sizeof b, d->sp.target_f_i_hz);
	if (d->t_sp > 0) {
		snprintf(c, sizeof c, "%.1f kPa", d->sp.pressure_pa / 1000.0);
		put(y++, x, "f_op %s   f_I %s   pressure %s   mode %s   confidence %.2f", a, b,
			 c, esc(e1, d->sp.mode), d->sp.confidence);
	} else {
		put(y++, x, "f_op %s   f_I --   pressure --   mode --   (no set-point yet)", a);
	}
	flag_names(fl, sizeof fl, d->t_exp > 0 ? e->flags : 0);
	flag_names(fs, sizeof fs, d->t_exp > 0 ? e->flags_seen : 0);
	style_on(d->t_exp > 0 && e->flags ? PAIR_WARN : 0, 0);
	put(y++, x, "flags now %s   seen today %s", fl, fs);
	style_off(d->t_exp > 0 && e->flags ? PAIR_WARN : 0, 0);
	if (ds)
		put(y++, x, "havd %s: %s, rt %s, producers %u, drops %llu, overruns %llu, "
				 "up %.0f s", esc(e1, ds->st.device_id), esc(e2, ds->st.source),
			 esc(e3, ds->st.rt_mode),
			 ds->st.producers, (unsigned long long)ds->st.drops,
			 (unsigned long long)ds->st.overruns, ds->st.uptime_s);
	y++;
	spectrum(y, x, cols - 2, bottom - y + 1 > 16 ? 16 : bottom - y + 1, d);
}

static void list(int y, int rows, int sel, double now)
{
	char a[32], b[32], g[16], e[ESC_SIZE];

	style_on(PAIR_HEAD, A_BOLD);
	put(y++, 1, "%-16s %7s %6s %8s %8s %8s %-8s %5s", "DEVICE", "A(8)", "POINTS", "TO EAV",
		 "A_HV NOW", "F_OP", "MODE", "AGE");
	style_off(PAIR_HEAD, A_BOLD);
	int first = sel >= rows ? sel - rows + 1 : 0;
	for (int i = first; i < ndev && i - first < rows; i++) {
		const struct device *d = &devs[i];
		double age = d->t_exp > 0 ? fmax(0.0, now - d->t_exp) : INFINITY;
		fmt_dur(a, sizeof a, d->exp.time_to_eav_s - d->exp.exposure_time_s);
		fmt_hz(b, sizeof b, f_op_of(d));
		if (i == sel)
			attron(A_REVERSE);
		put(y, 0, "%c%-16.16s ", i == sel ? '>' : ' ', esc(e, d->id));
		if (d->t_exp > 0) {
			style_on(i == sel ? 0 : level_pair(d->exp.a8), 0);
			more("%7.3f", d->exp.a8);
			style_off(i == sel ? 0 : level_pair(d->exp.a8), 0);
		} else {
			more("%7s", "--");
		}
		if (!isfinite(age))
			snprintf(g, sizeof g, "--");
		else if (age > 99.0)
			snprintf(g, sizeof g, "99+s");
		else
			snprintf(g, sizeof g, "%.0fs", age);
		more(" %6.0f %8s %8.2f %8s %-8.8s %5s", d->exp.points, d->t_exp > 0 ? a : "--",
		       d->exp.run_ahv, b, d->t_sp > 0 ? esc(e, d->sp.mode) : "--", g);
		if (i == sel)
			attroff(A_REVERSE);
		y++;
	}
}

/* ---- the operators view --------------------------------------------------------------- */

/* Whether day is YYYY-MM-DD (havd's dose day). */
static int day_valid(const char *day)
{
	for (int i = 0; i < 10; i++)
		if (i == 4 || i == 7 ? day[i] != '-' : !(day[i] >= '0' && day[i] <= '9'))
			return 0;
	return day[10] == 0;
}

/* Today as the fleet sees it: the latest well-formed day of any person (havd's day, in the
 * daemons' time zone and rollover, not havtop's clock); "" before any. */
static const char *fleet_today(void)
{
	const char *d = "";

	for (int k = 0; k < nops; k++)
		if (day_valid(ops[k].day) && strcmp(ops[k].day, d) > 0)
			d = ops[k].day;
	return d;
}

static int alert_active(const struct alert *a)
{
	return !strcmp(a->state, "raised");
}

/* Today's people, most exposed first, into idx; their count. */
static int people_today(int *idx, const char *today)
{
	int n = 0;

	for (int k = 0; k < nops; k++) {
		if (!*today || strcmp(ops[k].day, today))
			continue;
		int j = n++;
		/* insertion: A(8) down, then the id (a NaN A(8) last) */
		while (j > 0) {
			const struct person *q = &ops[idx[j - 1]];
			double a = isfinite(ops[k].a8) ? ops[k].a8 : -1.0;
			double b = isfinite(q->a8) ? q->a8 : -1.0;
			if (a < b || (a == b && strcmp(ops[k].id, q->id) >= 0))
				break;
			idx[j] = idx[j - 1];
			j--;
		}
		idx[j] = k;
	}
	return n;
}

#define ALERT_LINES 4 /* a person's alert lines at most, then "... n more" */

/* The person's active alerts today, drawn from row y when draw is set; the rows they take
 * (at most ALERT_LINES + 1, whatever a writer publishes). */
static int person_alerts(const struct person *p, int y, int draw)
{
	char e1[ESC_SIZE], e2[ESC_SIZE], e3[ESC_SIZE];
	int n = 0, more_n = 0;

	for (int k = 0; k < nalerts; k++) {
		const struct alert *a = &alerts[k];
		if (!alert_active(a) || strcmp(a->operator_id, p->id) || strcmp(a->day, p->day))
			continue;
		if (n == ALERT_LINES) {
			more_n++;
			continue;
		}
		if (draw) {
			int pair = !strcmp(a->severity, "critical") ? PAIR_BAD : PAIR_WARN;
			style_on(pair, A_BOLD);
			put(y + n, 3, "! ALERT %s (%s)", esc(e1, a->kind), esc(e2, a->severity));
			style_off(pair, A_BOLD);
			more(" %s  [%s]", esc(e3, a->message), esc(e1, a->id));
		}
		n++;
	}
	if (more_n && draw)
		put(y + n, 3, "! ... %d more active alert%s", more_n, more_n == 1 ? "" : "s");
	return n + (more_n > 0);
}

/* One person's row at y: id, A(8), points, status, the bar (one scale for every row), time to
 * EAV and ELV at the tool in use now, the tools with their A_i(8). */
static void person_row(int y, const struct person *p, int selected, double scale)
{
	char e[ESC_SIZE], a[32], b[32], tools[512];
	size_t k = 0;

	if (selected)
		attron(A_REVERSE);
	put(y, 0, "%c%-16.16s ", selected ? '>' : ' ', esc(e, p->id));
	style_on(selected ? 0 : level_pair(p->a8), 0);
	more("%7.3f", p->a8);
	style_off(selected ? 0 : level_pair(p->a8), 0);
	more(" %6.0f ", p->points);
	style_on(selected ? 0 : level_pair(p->a8), 0);
	more("%-9.9s", esc(e, p->status));
	style_off(selected ? 0 : level_pair(p->a8), 0);
	fmt_dur(a, sizeof a, p->time_to_eav_s);
	fmt_dur(b, sizeof b, p->time_to_elv_s);
	more(" %7s %7s ", a, b);
	if (selected)
		attroff(A_REVERSE);
	int cy, cx;
	getyx(stdscr, cy, cx);
	if (cy != y)
		return; /* the columns so far reached the right edge (the cursor wrapped) */
	cx += gauge_bar(y, cx, 20, p->a8, scale);
	tools[0] = 0;
	for (uint32_t i = 0; i < p->ntools && k < sizeof tools; i++)
		k += (size_t)snprintf(tools + k, sizeof tools - k, "%s%s %.3f", i ? ", " : "",
				      esc(e, p->tools[i].device_id), p->tools[i].a8);
	put(y, cx, " %s", p->ntools ? tools : "(no tool)");
}

/* The operators view from row y down to row bottom (inclusive); sel is clamped to the
 * people shown. */
static void operators_view(int y, int bottom, int *sel, int *first)
{
	static int idx[MAX_OPS];
	const char *today = fleet_today();
	char e[ESC_SIZE], e2[ESC_SIZE], e3[ESC_SIZE];
	int n = people_today(idx, today), ndevalerts = 0;
	double mx = 0.0;

	for (int k = 0; k < nalerts; k++)
		ndevalerts += alert_active(&alerts[k]) && !alerts[k].operator_id[0] &&
			      !strcmp(alerts[k].day, today);
	style_on(PAIR_HEAD, A_BOLD);
	put(y++, 1, "%-16s %7s %6s %-9s %7s %7s %-22s %s", "OPERATOR", "A(8)", "POINTS", "STATUS",
	    "TO EAV", "TO ELV", "0..EAV 2.5..ELV 5", "TOOLS (A_i(8))");
	style_off(PAIR_HEAD, A_BOLD);
	if (!n) {
		put(y, 1, "no operator's exposure %s%s (is havfleet running? the operator topic)",
		    *today ? "today " : "yet", *today ? esc(e, today) : "");
		return;
	}
	if (*sel >= n)
		*sel = n - 1;
	if (*sel < 0)
		*sel = 0;
	for (int i = 0; i < n; i++)
		if (isfinite(ops[idx[i]].a8) && ops[idx[i]].a8 > mx)
			mx = ops[idx[i]].a8;
	/* the device alerts keep their rows at the bottom; the people scroll above them */
	int dev_rows = ndevalerts ? 1 + (ndevalerts < 4 ? ndevalerts : 4) : 0;
	int avail = bottom - y + 1 - dev_rows;
	if (*first > *sel)
		*first = *sel;
	for (;;) {
		int h = 0;
		for (int i = *first; i <= *sel; i++)
			h += 1 + person_alerts(&ops[idx[i]], 0, 0);
		if (h <= avail || *first == *sel)
			break;
		(*first)++;
	}
	for (int i = *first; i < n && y <= bottom - dev_rows; i++) {
		const struct person *p = &ops[idx[i]];
		int na = person_alerts(p, 0, 0);
		if (y + na > bottom - dev_rows && i != *first)
			break;
		person_row(y, p, i == *sel, gauge_scale(mx));
		person_alerts(p, y + 1, 1);
		y += 1 + na;
	}
	if (ndevalerts) {
		int yy = bottom - dev_rows + 1, shown_n = 0;
		style_on(PAIR_HEAD, A_BOLD);
		put(yy++, 1, "device alerts today (%d)", ndevalerts);
		style_off(PAIR_HEAD, A_BOLD);
		for (int k = 0; k < nalerts && shown_n < 4; k++) {
			const struct alert *a = &alerts[k];
			if (!alert_active(a) || a->operator_id[0] || strcmp(a->day, today))
				continue;
			style_on(PAIR_WARN, 0);
			put(yy++, 3, "! ALERT %s (%s) %s", esc(e, a->kind), esc(e2, a->severity),
			    esc(e3, a->message));
			style_off(PAIR_WARN, 0);
			shown_n++;
		}
	}
}

struct ui {
	int sel, zoom;
	int view;               /* 0 devices, 'o' operators */
	int op_sel, op_first;   /* the operators view's selection and first row shown */
	char msg[256];
	double msg_t;
	int prompt; /* 0 none, 'r' reset confirmation, 'm' mode choice */
};

/* The people of the fleet's day. */
static int people_count(void)
{
	const char *today = fleet_today();
	int n = 0;

	for (int k = 0; k < nops; k++)
		n += *today && !strcmp(ops[k].day, today);
	return n;
}

/* The top row: the view, what it shows, the domain, the clock, the keys. */
static void header(const struct ui *u, long domain, int cols)
{
	time_t wall = time(NULL);
	struct tm tm;
	char clock[16], e[ESC_SIZE];

	localtime_r(&wall, &tm);
	strftime(clock, sizeof clock, "%H:%M:%S", &tm);
	style_on(PAIR_HEAD, A_BOLD);
	if (u->view == 'o') {
		int np = people_count();
		const char *today = fleet_today();
		put(0, 0, "havtop  operators  %d %s  day %s  ", np, np == 1 ? "person" : "people",
		    *today ? esc(e, today) : "--");
		if (fleet_writers == 0) {
			style_on(PAIR_BAD, A_BOLD);
			more("NO HAVFLEET  ");
			style_off(PAIR_BAD, A_BOLD);
			style_on(PAIR_HEAD, A_BOLD);
		}
	} else {
		put(0, 0, "havtop  %d device%s  ", ndev, ndev == 1 ? "" : "s");
	}
	if (domain < 0)
		more("default domain  %s", clock);
	else
		more("domain %ld  %s", domain, clock);
	style_off(PAIR_HEAD, A_BOLD);
	if (u->view == 'o' && cols >= 100)
		put(0, cols - 38, "Up/Down select  o devices view  q quit");
	else if (u->view == 'o')
		put(0, cols - 9, "  Tab o q"); /* to the edge: over a long header */
	else if (cols >= 100)
		put(0, cols - 64, "Up/Down/Tab select  Enter view  r reset  m mode  o ops  q quit");
	else
		put(0, cols - 19, "  Tab Enter r m o q");
}

static void draw(struct ui *u, long domain, double now)
{
	int rows, cols, y;
	char e[ESC_SIZE];

	getmaxyx(stdscr, rows, cols);
	erase();
	header(u, domain, cols);
	if (rows < 12 || cols < 60) {
		put(2, 0, "terminal too small (%dx%d, need 60x12)", cols, rows);
		refresh();
		return;
	}
	y = 2;
	if (u->view == 'o') {
		operators_view(y, rows - 2, &u->op_sel, &u->op_first);
		if (dropped_ops || dropped_alerts)
			put(rows - 2, 1, "(tables full: %llu operator and %llu alert samples "
					 "not shown)", dropped_ops, dropped_alerts);
	} else if (!ndev) {
		put(y, 1, "waiting for havd on the DDS domain (exposure topic)...");
	} else {
		if (!u->zoom) {
			int lr = ndev < 6 ? ndev : 6;
			list(y, lr, u->sel, now);
			y += lr + 2;
			mvhline(y - 1, 0, '-', cols);
		}
		detail(y, rows - 2, cols, &devs[u->sel], now);
	}
	if (u->prompt == 'r')
		snprintf(u->msg, sizeof u->msg, "Reset today's dose of %.100s? (y/n)",
			 esc(e, devs[u->sel].id));
	else if (u->prompt == 'm')
		snprintf(u->msg, sizeof u->msg,
			 "Mode of %.100s: o off, p passive, a adaptive, m manual; "
			 "other key cancels",
			 esc(e, devs[u->sel].id));
	if (u->msg[0] && (u->prompt || now - u->msg_t < 8.0)) {
		style_on(u->prompt ? PAIR_WARN : 0, A_BOLD);
		put(rows - 1, 0, "%.*s", cols - 1, u->msg);
		style_off(u->prompt ? PAIR_WARN : 0, A_BOLD);
	}
	refresh();
}

static void set_msg(struct ui *u, const char *m)
{
	snprintf(u->msg, sizeof u->msg, "%s", m);
	u->msg_t = mono_s();
}

/* The selection keys of both views: +1 (Down, Tab, j), -1 (Up, Shift-Tab, k), or 0. */
static int move_of(int ch)
{
	switch (ch) {
	case KEY_DOWN:
	case '\t':
	case 'j':
		return 1;
	case KEY_UP:
	case KEY_BTAB:
	case 'k':
		return -1;
	default:
		return 0;
	}
}

/* One key; 1 to quit. */
static int on_key(struct ui *u, struct bus *c, int ch)
{
	char m[256];

	if (u->prompt == 'r') {
		u->prompt = 0;
		if (ch == 'y' || ch == 'Y') {
			/* success or not, m says which, and the status line shows it */
			(void)send_command(c, devs[u->sel].id, havtune_CMD_RESET_EXPOSURE, NULL, m,
					   sizeof m);
			set_msg(u, m);
		} else {
			set_msg(u, "reset cancelled");
		}
		return 0;
	}
	if (u->prompt == 'm') {
		const char *mode = ch == 'o' ? "off" : ch == 'p' ? "passive" : ch == 'a' ? "adaptive"
				 : ch == 'm' ? "manual" : NULL;
		u->prompt = 0;
		if (mode) {
			/* as for the reset: m is the result, shown */
			(void)send_command(c, devs[u->sel].id, havtune_CMD_SET_MODE, mode, m,
					   sizeof m);
			set_msg(u, m);
		} else {
			set_msg(u, "mode unchanged");
		}
		return 0;
	}
	if (ch == 'o' || ch == 'O') {
		u->view = u->view == 'o' ? 0 : 'o';
		clear(); /* the other view's rows repainted whole */
		return 0;
	}
	if (u->view == 'o') {
		int np = people_count();
		int mv = move_of(ch);
		if (mv) {
			if (np)
				u->op_sel = (u->op_sel + np + mv) % np;
			return 0;
		}
		switch (ch) {
		case 'q':
		case 'Q':
			return 1;
		case 'r':
		case 'm':
			set_msg(u, "r and m act on a device: o for the devices view");
			break;
		case KEY_RESIZE:
			clear();
			break;
		default:
			break;
		}
		return 0;
	}
	int mv = move_of(ch);
	if (mv) {
		if (ndev)
			u->sel = (u->sel + ndev + mv) % ndev;
		return 0;
	}
	switch (ch) {
	case 'q':
	case 'Q':
		return 1;
	case '\n':
	case '\r':
	case KEY_ENTER:
		u->zoom = !u->zoom;
		break;
	case 'r':
		if (ndev)
			u->prompt = 'r';
		break;
	case 'm':
		if (ndev)
			u->prompt = 'm';
		break;
	case KEY_RESIZE:
		clear(); /* repaint everything at the new size */
		break;
	default:
		break;
	}
	return 0;
}

/* ---- the command line and the main loop ---------------------------------------------- */

/* What the command line asks for. */
struct top_opts {
	const char *device;     /* --device: the one device shown, or NULL for all */
	const char *prefix;     /* --prefix, else the configuration's */
	long domain;            /* --domain, else the configuration's; -1 = Cyclone's */
	double interval;        /* --interval, s */
	int no_color;           /* --no-color or $NO_COLOR */
	int operators;          /* --operators: start in the operators view */
};

/* "havtop: MSG" on stderr; HAV_EXIT_USAGE. */
static int bad(const char *msg)
{
	fprintf(stderr, "havtop: %s\n", msg);
	return HAV_EXIT_USAGE;
}

/* An id or prefix quoted in a message: escaped, it cannot write to the terminal. */
static int bad_value(const char *opt, const char *v, const char *rule)
{
	char e[HAV_DEVICE_ID_ESCAPED_SIZE], msg[400];

	(void)hav_device_id_escape(e, sizeof e, v, SIZE_MAX); /* a cut one ends in "..." */
	snprintf(msg, sizeof msg, "%s: \"%s\" is not %s", opt, e, rule);
	return bad(msg);
}

enum { OPT_DEVICE = 0x100, OPT_DOMAIN, OPT_INTERVAL, OPT_PREFIX, OPT_NO_COLOR, OPT_OPERATORS };

/* One option's value into o; 0 or HAV_EXIT_USAGE. */
static int take(struct top_opts *o, int code, const char *v)
{
	char err[256];

	switch (code) {
	case OPT_DEVICE:
		o->device = v;
		return hav_device_id_valid(v) ? 0 : bad_value("--device", v, HAV_DEVICE_ID_RULE);
	case OPT_DOMAIN:
		return hav_cli_long(v, "--domain", 0, 232, &o->domain, err, sizeof err) ? bad(err)
											: 0;
	case OPT_INTERVAL:
		return hav_cli_double(v, "--interval", 0.1, 60.0, &o->interval, err, sizeof err)
			       ? bad(err) : 0;
	case OPT_PREFIX:
		o->prefix = v;
		return hav_topic_prefix_valid(v) ? 0
						 : bad_value("--prefix", v, HAV_TOPIC_PREFIX_RULE);
	case OPT_NO_COLOR:
		o->no_color = 1;
		return 0;
	case OPT_OPERATORS:
		o->operators = 1;
		return 0;
	default: /* not reached: the table holds only the codes above */
		return bad("an option without a handler");
	}
}

/* The command line into o (after the configuration's defaults). -1 to run, else the exit
 * status: HAV_EXIT_OK after --help, HAV_EXIT_USAGE after a one-line message. */
static int parse(int argc, char **argv, struct top_opts *o)
{
	static const struct option opts[] = {
		{ "help", no_argument, NULL, 'h' },
		{ "device", required_argument, NULL, OPT_DEVICE },
		{ "domain", required_argument, NULL, OPT_DOMAIN },
		{ "dds-domain", required_argument, NULL, OPT_DOMAIN },
		{ "interval", required_argument, NULL, OPT_INTERVAL },
		{ "prefix", required_argument, NULL, OPT_PREFIX },
		{ "no-color", no_argument, NULL, OPT_NO_COLOR },
		{ "operators", no_argument, NULL, OPT_OPERATORS },
		{ 0 },
	};
	int code, at = optind, rc;

	opterr = 0; /* the message below names the argument */
	/* "+": an operand ends the options (and is an error below); ":": a missing value is
	 * told from an unknown option */
	while ((code = getopt_long(argc, argv, "+:", opts, NULL)) != -1) {
		if (code == 'h') {
			usage(stdout);
			return HAV_EXIT_OK;
		}
		if (code == '?' || code == ':')
			break;
		if ((rc = take(o, code, optarg)))
			return rc;
		at = optind;
	}
	if (code == -1 && optind >= argc)
		return -1;
	/* unknown, missing value (argv[at], the element getopt was on), or an operand */
	fprintf(stderr, "havtop: %s: unknown option or missing value (see --help)\n",
		argv[code == -1 ? optind : at]);
	return HAV_EXIT_USAGE;
}

/* curses in cbreak mode, keys decoded, colours unless no_color or the terminal has none. */
static int screen_open(int no_color)
{
	if (!initscr())
		return -1;
	/* these fail only on a terminal without the feature: the dashboard works without */
	(void)cbreak();
	(void)noecho();
	(void)keypad(stdscr, TRUE);
	(void)curs_set(0);
	use_color = !no_color && has_colors();
	if (use_color) {
		(void)start_color();
		/* -1 (the terminal's own background) needs it; without, the pairs below fall back
		 * to the default colours (ncurses maps -1 to COLOR_BLACK/WHITE) */
		(void)use_default_colors();
		(void)init_pair(PAIR_OK, COLOR_GREEN, -1);
		(void)init_pair(PAIR_WARN, COLOR_YELLOW, -1);
		(void)init_pair(PAIR_BAD, COLOR_RED, -1);
		(void)init_pair(PAIR_HEAD, COLOR_CYAN, -1);
		(void)init_pair(PAIR_BAR, COLOR_GREEN, -1);
	}
	return 0;
}

/* Keys, polls and redraws until q or a signal. */
static void main_loop(struct bus *c, const struct top_opts *o)
{
	struct ui u;
	int tick = (int)(o->interval * 1000.0), dirty = 1;
	double next = 0.0;

	memset(&u, 0, sizeof u);
	u.view = o->operators ? 'o' : 0;
	timeout(tick < 100 ? tick : 100);
	while (!quit_flag) {
		int ch = getch();
		if (ch != ERR) { /* ERR: no key within the tick */
			if (on_key(&u, c, ch))
				break;
			dirty = 1;
		}
		double now = mono_s();
		if (now >= next) {
			dirty |= bus_poll(c);
			next = now + o->interval;
			dirty = 1; /* ages and the clock move */
		}
		if (dirty) {
			if (u.sel >= ndev)
				u.sel = ndev ? ndev - 1 : 0;
			draw(&u, o->domain, now);
			dirty = 0;
		}
	}
}

int main(int argc, char **argv)
{
	struct top_opts o = { .interval = 0.5 };
	hav_client_config cc;
	char err[256];
	struct bus c;
	int rc;

	if (hav_client_config_load(&cc, err, sizeof err) < 0)
		return bad(err);
	o.prefix = cc.topic_prefix;
	o.domain = cc.dds_domain;
	o.no_color = getenv("NO_COLOR") && *getenv("NO_COLOR");
	if ((rc = parse(argc, argv, &o)) >= 0)
		return rc;
	if (hav_dds_security_check("havtop") < 0)
		return HAV_EXIT_USAGE;
	if (bus_open(&c, o.domain, o.prefix, err, sizeof err) < 0) {
		fprintf(stderr, "havtop: %s\n", err);
		if (c.pp > 0)
			(void)dds_delete(c.pp); /* exiting: its entities go with the process anyway */
		return HAV_EXIT_FAIL;
	}
	if (o.device) {
		only = o.device;
		(void)device_get(o.device); /* the first entry: the table has room */
	}
	/* NULL: the C locale stays, the screen then keeps to ASCII */
	(void)setlocale(LC_ALL, "");
	/* SIG_ERR only for an invalid signal number */
	(void)signal(SIGINT, on_signal);
	(void)signal(SIGTERM, on_signal);
	(void)signal(SIGHUP, on_signal);
	if (screen_open(o.no_color) < 0) {
		fprintf(stderr, "havtop: cannot initialise the terminal (TERM=%s)\n",
			getenv("TERM") ? getenv("TERM") : "");
		(void)dds_delete(c.pp); /* as above */
		return HAV_EXIT_FAIL;
	}
	main_loop(&c, &o);
	(void)endwin(); /* ERR only when curses was not initialised */
	(void)dds_delete(c.pp); /* as above */
	return HAV_EXIT_OK;
}
