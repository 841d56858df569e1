// SPDX-License-Identifier: MIT
// havvalve: follows one device's absorber set-point (DDS) on the pressure regulator, and puts
// it in the safe state when the set-points stop, go stale or at exit (havvalve(8)).
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <dds/dds.h>
#include <systemd/sd-daemon.h>

#include <havtune/topics.h>

#include "ddssec.h"
#include "cli.h"
#include "havvalve.h"

static volatile sig_atomic_t valve_stop_sig, valve_hup;

/* HUP is havd's reload; havvalve has nothing to reload, and a reload must not move the valve:
 * it stays and says so. Any other signal we catch ends it through the safe state. */
static void valve_on_signal(int sig)
{
	if (sig == SIGHUP)
		valve_hup = 1;
	else
		valve_stop_sig = sig;
}

/* the signals sent from outside whose default action ends the process with the valve where it
 * was (or, SIGHUP, one systemd counts as a clean end and would not restart): the handler takes
 * them all, so only SIGKILL and a crash (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT: no safe way
 * to go on) end it elsewhere; the real-time signals are taken below. The terminal's stop
 * signals (SIGTSTP, SIGTTIN, SIGTTOU) are ignored: stopped, havvalve could not time out;
 * SIGSTOP cannot be, and leaves the valve where it is until SIGCONT (or, under systemd, the
 * watchdog) */
static const int valve_stop_signals[] = {
	SIGTERM, SIGINT,  SIGQUIT, SIGHUP,  SIGUSR1, SIGUSR2, SIGALRM, SIGVTALRM,
	SIGPROF, SIGXCPU, SIGXFSZ, SIGIO,   SIGPWR,  SIGSYS,  SIGTRAP,
#ifdef SIGSTKFLT /* not on every architecture */
	SIGSTKFLT,
#endif
};

/* "SIGTERM", "SIGRTMIN+3"; "error" when no signal ended the loop */
static const char *valve_stop_name(int sig, char *buf, size_t len)
{
	const char *ab = sig > 0 ? sigabbrev_np(sig) : NULL;
	if (!sig)
		return "error";
	if (ab)
		snprintf(buf, len, "SIG%s", ab);
	else if (sig >= SIGRTMIN && sig <= SIGRTMAX)
		snprintf(buf, len, "SIGRTMIN+%d", sig - SIGRTMIN);
	else
		snprintf(buf, len, "signal %d", sig);
	return buf;
}

static void usage(FILE *f)
{
	fprintf(f,
		"usage: havvalve [--config FILE] [--device-id ID] [--dds-domain N]\n"
		"                [--sysfs-root DIR] [--check-config]\n"
		"Follows DEVICE's absorber set-point (DDS topic PREFIX + \"setpoint\") on a pressure\n"
		"regulator driven by an IIO DAC channel or a PWM channel, and puts it in the safe\n"
		"state (stiff or vent) when set-points stop or go stale and at exit. havvalve(8).\n"
		"  --config FILE    INI configuration ([valve], [dds], [output], [map])\n"
		"  --device-id ID   whose set-point to follow ([valve] device_id)\n"
		"  --dds-domain N   0..232 ([dds] domain)\n"
		"  --sysfs-root DIR the directory standing for / ([output] sysfs_root,\n"
		"                   $HAV_SYSFS_ROOT): a fixture tree in tests\n"
		"  --check-config   check the configuration and an IIO DAC's codes, print the map,\n"
		"                   exit\n");
}

static double valve_mono(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Options and configuration; returns an exit code, or -1 to run. */
static int valve_setup(int argc, char **argv, valve_config *c, int *check_only)
{
	const char *cfg = NULL, *dev = NULL, *root = NULL;
	long domain = -2;
	char err[600], q[80]; /* q: an argument quoted escaped (it goes to the journal) */

	static const struct option opts[] = {
		{"help", no_argument, NULL, 'h'}, {"config", required_argument, NULL, 'c'},
		{"device-id", required_argument, NULL, 'i'},
		{"sysfs-root", required_argument, NULL, 'r'},
		{"dds-domain", required_argument, NULL, 'd'},
		{"check-config", no_argument, NULL, 'k'}, {NULL, 0, NULL, 0}};
	int ch;

	optind = 1;
	opterr = 0;
	while ((ch = getopt_long(argc, argv, "", opts, NULL)) != -1) {
		switch (ch) {
		case 'h': usage(stdout); return HAV_EXIT_OK;
		case 'c': cfg = optarg; break;
		case 'i': dev = optarg; break;
		case 'r': root = optarg; break;
		case 'd':
			if (hav_cli_long(optarg, "--dds-domain", 0, 232, &domain, err, sizeof err) < 0)
				goto bad;
			break;
		case 'k': *check_only = 1; break;
		default:
			(void)hav_device_id_escape(q, sizeof q, argv[optind - 1], SIZE_MAX);
			fprintf(stderr, "havvalve: %s: unknown option or missing value (see --help)\n",
				q);
			return HAV_EXIT_USAGE;
		}
	}
	if (optind < argc) {
		(void)hav_device_id_escape(q, sizeof q, argv[optind], SIZE_MAX);
		fprintf(stderr, "havvalve: %s: unexpected argument (see --help)\n", q);
		return HAV_EXIT_USAGE;
	}
	if (valve_config_defaults(c, err, sizeof err) < 0 ||
	    (cfg && valve_config_file(c, cfg, err, sizeof err) < 0))
		goto bad;
	if (dev && valve_config_set(c, "valve", "device_id", dev, err, sizeof err) < 0)
		goto bad;
	if (root && valve_config_set(c, "output", "sysfs_root", root, err, sizeof err) < 0)
		goto bad;
	if (domain >= 0)
		c->dds_domain = domain;
	if (valve_config_finish(c, cfg ? cfg : "configuration", err, sizeof err) < 0)
		goto bad;
	valve_log_level = c->log_level;
	return -1;
bad:
	fprintf(stderr, "havvalve: %s\n", err);
	return HAV_EXIT_USAGE;
}

/* Where the map does not give a set-point its pressure's output within the actuator's
 * limits: the output limits cut it (a set-point there gets the limit), or a table narrower
 * than p_min_pa..p_max_pa holds its end; one warning line each, in buf (which == 0 the cut,
 * 1 the table's ends); NULL when there is none. */
static const char *valve_map_warning(const valve_config *c, int which, char *buf, size_t n)
{
	const hav_valvemap *m = &c->map;
	double at;

	if (which == 0 && hav_valvemap_saturates(m, &at)) {
		snprintf(buf, n, "%s: [map] output_min..output_max %g..%g cut the map (at %g Pa its "
			 "output is %g): a set-point there gets the limit", c->where, c->out_min,
			 c->out_max, at, hav_valvemap_unclamped(m, at));
		return buf;
	}
	if (which == 1 && (hav_valvemap_holds(m, c->p_min_pa) || hav_valvemap_holds(m, c->p_max_pa))) {
		snprintf(buf, n, "%s: [map] table's points %g..%g Pa do not span p_min_pa..p_max_pa "
			 "%g..%g: a set-point beyond them gets the output of the nearer end",
			 c->where, m->p[0], m->p[m->n - 1], c->p_min_pa, c->p_max_pa);
		return buf;
	}
	return NULL;
}

static void valve_print_map(const valve_config *c)
{
	const hav_valvemap *m = &c->map;

	printf("device %s, timeout %g s, safe state %s", c->device_id, c->timeout_s,
	       c->safe == VALVE_SAFE_STIFF ? "stiff" : "vent");
	if (c->safe == VALVE_SAFE_STIFF)
		printf(" (%g Pa)", c->safe_pressure_pa);
	printf("\npressure %g..%g Pa -> output %g..%g (%s)\n", c->p_min_pa, c->p_max_pa, m->out_min,
	       m->out_max, c->backend == VALVE_IIO ? "V, IIO DAC" : "duty, PWM");
	for (int i = 0; i < m->n; i++)
		printf("  %10.1f Pa -> %.6g\n", m->p[i], hav_valvemap_output(m, m->p[i]));
	char cut[600];
	for (int w = 0; w < 2; w++)
		if (valve_map_warning(c, w, cut, sizeof cut))
			printf("map: warning: %s: %s\n", c->device_id, cut);
}

/* --check-config's look at the output: an IIO DAC found is read (nothing is written: its
 * scale and offset) and its codes checked against the safe level and the map as at start
 * (exit 2 when the safe level is beyond them, a warning line when the map is); one that is
 * there but cannot be read is the error it is at start (exit 1); a raw file this user may not
 * write is a warning (the service's user may); a DAC not there is said and not held against
 * the configuration (it may be checked off the rig). A PWM channel is not opened: opening
 * exports it and writes its period. */
static int valve_check_output(const valve_config *c)
{
	valve_follow f;
	valve_output *o;
	char err[1400];
	int rc, w;

	valve_follow_init(&f, c);
	if (!(o = valve_output_open(c, f.level, 1, &rc, err, sizeof err))) {
		if (rc == -EPERM || rc == -ENODEV) { /* PWM; no such DAC */
			printf("output: %s%s\n", rc == -ENODEV ? "not checked: " : "", err);
			return HAV_EXIT_OK;
		}
		fprintf(stderr, "havvalve: %s: output: %s\n", c->device_id, err);
		return HAV_EXIT_FAIL;
	}
	if (valve_output_warning(o))
		printf("output: warning: %s: %s\n", c->device_id, valve_output_warning(o));
	rc = valve_output_check(o, c, f.level, err, sizeof err);
	if (rc < 0)
		fprintf(stderr, "havvalve: %s: %s\n", c->device_id, err);
	else if (rc > 0)
		printf("output: warning: %s: %s\n", c->device_id, err);
	else
		printf("output: %s: the safe level and the map's outputs are codes of it\n",
		       valve_output_name(o));
	if (rc >= 0 && (w = valve_output_writable(o)) < 0)
		printf("output: warning: %s: %s: not writable by this user (%s): the service's "
		       "user must be able to write it\n", c->device_id, valve_output_raw_file(o),
		       strerror(-w));
	valve_output_close(o);
	return rc < 0 ? HAV_EXIT_USAGE : HAV_EXIT_OK;
}

/* The DDS reader of the set-point topic, with the contract's QoS; -1 on failure (logged). */
static dds_entity_t valve_reader(const valve_config *c, dds_entity_t *pp)
{
	dds_entity_t tp, rd;
	dds_qos_t *q;

	*pp = hav_dds_participant(c->dds_domain);
	if (*pp < 0) {
		valve_log(VALVE_ERR, "DDS participant: %s", dds_strretcode(*pp));
		return -1;
	}
	if ((tp = hav_topic_create(*pp, HAV_T_SETPOINT, c->topic_prefix)) < 0) {
		valve_log(VALVE_ERR, "DDS topic %ssetpoint: %s", c->topic_prefix,
			  dds_strretcode(tp));
		return -1;
	}
	q = hav_topic_qos(HAV_T_SETPOINT);
	rd = dds_create_reader(*pp, tp, q, NULL);
	dds_delete_qos(q);
	if (rd < 0) {
		valve_log(VALVE_ERR, "DDS reader: %s", dds_strretcode(rd));
		return -1;
	}
	return rd;
}

/* Whether a line said at *t_said (NAN: never) may be said again at now: at most once a minute
 * (a writer or a hand that keeps doing it must not flood the journal); if so, now is kept. */
static int valve_once_a_minute(double *t_said, double now)
{
	if (now - *t_said < 60.0)
		return 0;
	*t_said = now;
	return 1;
}

struct valve_run {
	const valve_config *c;
	valve_follow f;
	valve_output *out;
	int writer_alive;
	double t_gone_said; /* when "writer gone" was last said (NAN: never) */
	double t_readback;  /* when the raw file was last read back */
	double t_overwritten_said; /* when a value written from outside was last said (NAN) */
	double t_unread_said; /* when a failed read-back was last said (NAN) */
};

/* The level a raw value applies, "4.999 V", and the one asked for when the code was clamped
 * ("4.999 V (8.889 V asked: beyond the codes)"): the log says what the regulator gets. */
static const char *valve_level_text(const valve_output *o, double level, long long raw,
				    char *buf, size_t n)
{
	double got = valve_output_level(o, raw);
	const char *u = valve_output_unit(o);

	if (valve_output_clamped(o, level))
		snprintf(buf, n, "%.4g %s (%.4g %s asked: beyond the codes)", got, u, level, u);
	else
		snprintf(buf, n, "%.4g %s", got, u);
	return buf;
}

/* Write the follow state's level; one log line for a transition. 0, or -1 (logged). */
static int valve_apply(struct valve_run *r, int what)
{
	char err[1400], st[64], p[32], lv[80];
	long long raw = valve_output_raw(r->out, r->f.level);

	if (what == VALVE_SAME)
		return 0;
	if (valve_output_write(r->out, raw, err, sizeof err) < 0) {
		valve_log(VALVE_ERR, "%s: %s", r->c->device_id, err);
		return -1;
	}
	if (isfinite(r->f.pressure_pa)) /* + 0.0: -0.3 Pa (p_min_pa < 0) is "0 Pa", not "-0" */
		snprintf(p, sizeof p, "%.0f Pa", round(r->f.pressure_pa) + 0.0);
	else
		snprintf(p, sizeof p, "vent");
	if (what == VALVE_TRANSITION)
		valve_log(VALVE_NOTICE, "%s: %s: %s: %s -> %s, raw %lld (%s)", r->c->device_id,
			  valve_state_name(&r->f, st, sizeof st), r->f.why, p,
			  valve_level_text(r->out, r->f.level, raw, lv, sizeof lv), raw,
			  valve_output_name(r->out));
	else
		valve_log(VALVE_DEBUG, "%s: %s -> raw %lld", r->c->device_id, p, raw);
	return 0;
}

/* Take every set-point waiting; those of our device go to the state machine. */
static int valve_take(struct valve_run *r, dds_entity_t rd)
{
	void *buf[16] = {NULL};
	dds_sample_info_t si[16];
	int n = 0;

	/* at most 64 takes a wake-up (1024 samples): a writer flooding the topic must not keep
	 * the loop from its timeout, its signals and the watchdog */
	for (int takes = 0; takes < 64 && (n = dds_take(rd, buf, si, 16, 16)) > 0; takes++) {
		for (int i = 0; i < n; i++) {
			const havtune_Setpoint *s = buf[i];
			if (strcmp(s->device_id, r->c->device_id))
				continue;
			if (!si[i].valid_data) {
				/* the writer went (havd stopped or unreachable); the timeout decides.
				 * Said at most once a minute: a writer that writes and disposes in
				 * turn must not flood the journal */
				if (r->writer_alive && valve_once_a_minute(&r->t_gone_said, valve_mono()))
					valve_log(VALVE_NOTICE, "%s: set-point writer gone; safe state "
						  "after %g s without a set-point", r->c->device_id,
						  r->c->timeout_s);
				r->writer_alive = 0;
				continue;
			}
			r->writer_alive = 1;
			double age = (double)(dds_time() - si[i].source_timestamp) * 1e-9;
			int what = valve_follow_sample(&r->f, s->pressure_pa, s->mode, age,
						       valve_mono());
			/* the loans returned here are rd's own: that cannot fail */
			if (valve_apply(r, what) < 0) {
				dds_return_loan(rd, buf, n);
				return -1;
			}
		}
		dds_return_loan(rd, buf, n);
		if (n < 16)
			break;
	}
	/* a take that fails leaves the reader's condition raised: the waitset would wake at once
	 * for ever, no set-point followed, nothing said. The end, through the safe state */
	if (n < 0) {
		valve_log(VALVE_ERR, "%s: DDS take: %s", r->c->device_id, dds_strretcode(n));
		return -1;
	}
	return 0;
}

/* Once a second, the output read back (valve_output_refresh): what another hand changed is
 * made right, with a warning at most once a minute; a read that fails is a warning as
 * often. 0, or -1 (logged) when the device is gone or a write failed. */
static int valve_check_written(struct valve_run *r)
{
	double now = valve_mono();
	char err[1400], found[1300];
	int rc;

	if (now - r->t_readback < 1.0)
		return 0;
	r->t_readback = now;
	/* a write that fails, or a device gone, ends it (through the safe state); a read that
	 * fails otherwise is said, at most once a minute, and the output left as written (a
	 * bus's passing error must not restart the service) */
	if ((rc = valve_output_refresh(r->out, found, sizeof found, err, sizeof err)) < 0) {
		valve_log(VALVE_ERR, "%s: %s", r->c->device_id, err);
		return -1;
	}
	if (rc == VALVE_REFRESH_UNREAD) {
		if (valve_once_a_minute(&r->t_unread_said, now))
			valve_log(VALVE_WARN, "%s: %s; the output is left as written",
				  r->c->device_id, err);
	} else if (rc > 0 && valve_once_a_minute(&r->t_overwritten_said, now)) {
		valve_log(VALVE_WARN, "%s: %s, not the %lld written: written again", r->c->device_id,
			  found, valve_output_raw(r->out, r->f.level));
	}
	return 0;
}

static int valve_loop(struct valve_run *r, dds_entity_t pp, dds_entity_t rd)
{
	dds_entity_t ws = dds_create_waitset(pp), cond = dds_create_readcondition(rd, DDS_ANY_STATE);
	uint64_t wd_usec = 0;
	double t_wd = 0.0;
	dds_return_t wrc = ws < 0 ? ws : cond < 0 ? cond : dds_waitset_attach(ws, cond, 0);
	int rc = 0;

	/* without the waitset the loop would spin instead of waiting: an error, as the reader's */
	if (wrc < 0) {
		valve_log(VALVE_ERR, "DDS waitset: %s", dds_strretcode(wrc));
		rc = -1;
	}
	if (sd_watchdog_enabled(0, &wd_usec) <= 0)
		wd_usec = 0;
	while (!rc && !valve_stop_sig) {
		if (valve_hup) {
			valve_hup = 0;
			valve_log(VALVE_NOTICE, "%s: SIGHUP ignored: nothing to reload (a restart "
				  "reads the configuration); the output stays as it is",
				  r->c->device_id);
		}
		/* 50 ms: the timeout's resolution and the latency of SIGTERM */
		if ((wrc = dds_waitset_wait(ws, NULL, 0, DDS_MSECS(50))) < 0) {
			valve_log(VALVE_ERR, "DDS waitset: %s", dds_strretcode(wrc));
			rc = -1;
			break;
		}
		if (valve_take(r, rd) < 0 ||
		    valve_apply(r, valve_follow_tick(&r->f, valve_mono())) < 0 ||
		    valve_check_written(r) < 0) {
			rc = -1;
			break;
		}
		/* sd_notify's result is not checked here or below: 0 outside systemd, and a lost
		 * notification is systemd's to act on (a missed ping restarts us) */
		if (wd_usec && valve_mono() - t_wd >= (double)wd_usec * 0.5e-6) {
			sd_notify(0, "WATCHDOG=1");
			t_wd = valve_mono();
		}
	}
	dds_delete(ws); /* unchecked: the participant's delete at exit takes it too */
	return rc;
}

int main(int argc, char **argv)
{
	valve_config c;
	struct valve_run r = {0};
	struct sigaction sa;
	char err[1400], st[64], lv[80], sn[24];
	int check_only = 0, rc;
	dds_entity_t pp = 0, rd;

	if ((rc = valve_setup(argc, argv, &c, &check_only)) >= 0)
		return rc;
	if (check_only) {
		valve_print_map(&c);
		return valve_check_output(&c);
	}
	/* a secured domain's files checked before anything starts (the valve role of
	 * dds/secure/roles: it reads set-points only): one line and exit 2 when bad */
	if (hav_dds_security_check("havvalve") < 0)
		return HAV_EXIT_USAGE;
	/* every signal whose default would end us with the valve where it is, or whose death
	 * systemd counts as clean (HUP, PIPE) and so would not restart us; the results are not
	 * checked: sigaction cannot fail for these signals and a valid handler (Cyclone's
	 * threads block none of them: whichever thread takes one, the flag is the loop's) */
	memset(&sa, 0, sizeof sa);
	sa.sa_handler = valve_on_signal;
	for (size_t i = 0; i < sizeof valve_stop_signals / sizeof *valve_stop_signals; i++)
		sigaction(valve_stop_signals[i], &sa, NULL);
	for (int sig = SIGRTMIN; sig <= SIGRTMAX; sig++)
		sigaction(sig, &sa, NULL);
	/* a reader of stderr gone (a closed pipe, journald restarted): the log line is lost, the
	 * valve is not */
	sa.sa_handler = SIG_IGN;
	sigaction(SIGPIPE, &sa, NULL);
	sigaction(SIGTSTP, &sa, NULL);
	sigaction(SIGTTIN, &sa, NULL);
	sigaction(SIGTTOU, &sa, NULL);
	r.c = &c;
	r.t_gone_said = r.t_overwritten_said = r.t_unread_said = NAN;
	valve_follow_init(&r.f, &c);
	if (!(r.out = valve_output_open(&c, r.f.level, 0, &rc, err, sizeof err))) {
		valve_log(VALVE_ERR, "output: %s", err);
		return HAV_EXIT_FAIL;
	}
	/* before anything is written: a safe level the DAC would clamp is a configuration that
	 * cannot be made safe, refused as one (exit 2); the output keeps what it had */
	if ((rc = valve_output_check(r.out, &c, r.f.level, err, sizeof err)) < 0) {
		valve_log(VALVE_ERR, "%s: %s", c.device_id, err);
		valve_output_close(r.out);
		return HAV_EXIT_USAGE;
	}
	if (rc > 0)
		valve_log(VALVE_WARN, "%s: %s", c.device_id, err);
	for (int w = 0; w < 2; w++)
		if (valve_map_warning(&c, w, err, sizeof err))
			valve_log(VALVE_WARN, "%s: %s", c.device_id, err);
	/* the safe state first, before anything is known */
	if (valve_apply(&r, VALVE_TRANSITION) < 0 || (rd = valve_reader(&c, &pp)) < 0) {
		if (pp > 0)
			dds_delete(pp); /* unchecked: failing already */
		valve_output_close(r.out);
		return HAV_EXIT_FAIL;
	}
	sd_notify(0, "READY=1");
	rc = valve_loop(&r, pp, rd);
	/* exit: the safe state, whatever the state was, and it stays there */
	sd_notify(0, "STOPPING=1");
	valve_follow_safe(&r.f, "exit");
	long long raw = valve_output_raw(r.out, r.f.level);
	/* written even when it was already (a hand may have since), a PWM channel's polarity
	 * and period made right first */
	if (valve_output_reassert(r.out, raw, err, sizeof err) < 0) {
		valve_log(VALVE_ERR, "%s: exit (%s): the safe state could not be written: %s",
			  c.device_id, valve_stop_name(valve_stop_sig, sn, sizeof sn), err);
		rc = -1;
	} else {
		valve_log(VALVE_NOTICE, "%s: exit (%s): left %s -> %s, raw %lld (%s)",
			  c.device_id, valve_stop_name(valve_stop_sig, sn, sizeof sn),
			  valve_state_name(&r.f, st, sizeof st),
			  valve_level_text(r.out, r.f.level, raw, lv, sizeof lv), raw,
			  valve_output_name(r.out));
	}
	dds_delete(pp); /* unchecked: at exit, after the safe state was written */
	valve_output_close(r.out);
	return rc < 0 ? HAV_EXIT_FAIL : HAV_EXIT_OK;
}
