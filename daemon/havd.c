// SPDX-License-Identifier: MIT
// havd: the real-time hand-arm vibration daemon (shm ingest, RT pipeline, DDS, dose journal).
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <systemd/sd-daemon.h>

#include "cli.h"
#include "config.h"
#include "day.h"
#include "ddssec.h"
#include "engine.h"
#include "ingest.h"
#include "journal.h"
#include "log.h"
#include "publish.h"
#include "recording.h"
#include "scenario.h"
#include "tunerstate.h"

#define HAV_SIM_SLOT (HAV_ENGINE_SLOTS - 1)

/* Set by the signal handler, acted on by the main loop. */
static volatile sig_atomic_t stop_flag, reload_flag, stall_flag;

static void on_signal(int sig)
{
	if (sig == SIGTERM || sig == SIGINT)
		stop_flag = 1;
	else if (sig == SIGHUP)
		reload_flag = 1;
	else if (sig == SIGUSR2)
		stall_flag = 1;
}

struct havd {
	hav_config cfg;
	const char *config_path;
	hav_engine *e;
	hav_journal *j;
	hav_publisher *pub;
	hav_status_in in;
	int lfd;
	char sock_path[300];
	uint64_t drops_done;     /* dropped frames of streams already detached */
	uint64_t rejected;
	uint64_t gen;
	char last_status[384];  /* a STATUS= line: source, count, rt mode and devices[256] */
	const char *argv0;
	hav_scenario sim_scn;    /* the twin's scenario: drill and nominal plant/actuator */
	hav_scenario plant_scn;  /* nominal absorber of stream devices ([absorber] plant) */
	hav_ingest_lobby lobby;  /* connections waiting for their hello */
	/* Producers answered "attached" whose slot is reserved but not yet prepared: a pipeline
	 * takes 20-100 ms to build, so a burst of 64 built before answering kept the last ones
	 * past their 2-s wait. They are built one per main-loop turn after the answers; the
	 * ring holds what they write meanwhile. Main thread only; the slots stay FREE. */
	struct pending_stream {
		unsigned idx;
		hav_ingest_stream s;
	} pending[HAV_ENGINE_SLOTS];
	unsigned npending;
	struct refuse_rate {   /* refused connections: at most HAV_REFUSE_LINES lines a second */
		uint64_t window_ns;
		unsigned lines;
		uint64_t quiet;  /* refusals not logged in the window */
	} rl;
};

/* Lines a second about refused connections: a storm of them must not flood the journal. */
#define HAV_REFUSE_LINES 10

/* A scenario by name or path ("" = the built-in default); 0 or -EINVAL with err set. */
static int load_scenario(const struct havd *d, const char *key, const char *name,
			 hav_scenario *s, char *err, size_t errlen)
{
	char path[512], e2[400];

	hav_scenario_default(s);
	if (!*name)
		return 0;
	if (hav_scenario_resolve(name, d->argv0, path, sizeof path) < 0) {
		snprintf(err, errlen, "%s: scenario \"%s\" not found (a file, or NAME.ini in "
				      "$HAV_SCENARIO_DIR, ./scenarios or the installed scenarios)",
			 key, name);
		return -EINVAL;
	}
	if (hav_scenario_load(path, s, e2, sizeof e2) < 0) {
		snprintf(err, errlen, "%s: %s", key, e2);
		return -EINVAL;
	}
	return 0;
}

static uint64_t now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
}

static void usage(FILE *f)
{
	fprintf(f,
		"usage: havd [options]\n"
		"Real-time hand-arm vibration daemon: shared-memory ingest, ISO 5349-1 exposure,\n"
		"DDS publishing, dose journal. Runs in the foreground (systemd Type=notify).\n"
		"  --config FILE      INI configuration (default: $HAV_CONFIG, else none)\n"
		"  --sim              force the simulation of the daemon's own device\n"
		"  --device-id ID     id of the daemon's own device ([A-Za-z0-9._-], <= 63)\n"
		"  --state-dir DIR    dose journal and tuner state directory (default\n"
		"                     $HAV_STATE_DIR, /var/lib/havd)\n"
		"  --runtime-dir DIR  producer socket directory (default $HAV_RUNTIME_DIR, /run/havd)\n"
		"  --dds-domain N     DDS domain 0..232 (default: CycloneDDS's)\n"
		"  --live             one line per device per second on stdout (make run)\n"
		"  --check-config     validate the configuration and exit\n"
		"  --help             this text\n"
		"Environment: HAV_CONFIG, HAV_STATE_DIR, HAV_RUNTIME_DIR, HAV_TOPIC_PREFIX,\n"
		"HAV_SCENARIO_DIR, CYCLONEDDS_URI.\n"
		"Signals: TERM/INT stop (dose flushed), HUP reloads log level, dose and sim settings.\n");
}

static int parse_args(struct havd *d, int argc, char **argv, int *check_only)
{
	static const struct option opts[] = {
		{"config", required_argument, NULL, 'c'}, {"sim", no_argument, NULL, 's'},
		{"device-id", required_argument, NULL, 'd'},
		{"state-dir", required_argument, NULL, 'S'},
		{"runtime-dir", required_argument, NULL, 'R'},
		{"dds-domain", required_argument, NULL, 'D'},
		{"check-config", no_argument, NULL, 'k'}, {"help", no_argument, NULL, 'h'},
		{"live", no_argument, NULL, 'l'},
		{NULL, 0, NULL, 0}};
	const char *dev = NULL, *sdir = NULL, *rdir = NULL, *dom = NULL;
	char err[512];
	int sim = 0, live = 0, o;

	d->config_path = getenv("HAV_CONFIG");
	if (d->config_path && !*d->config_path)
		d->config_path = NULL;
	opterr = 0;
	while ((o = getopt_long(argc, argv, "", opts, NULL)) != -1) {
		switch (o) {
		case 'c': d->config_path = optarg; break;
		case 's': sim = 1; break;
		case 'd': dev = optarg; break;
		case 'S': sdir = optarg; break;
		case 'R': rdir = optarg; break;
		case 'D': dom = optarg; break;
		case 'k': *check_only = 1; break;
		case 'l': live = 1; break;
		case 'h': usage(stdout); exit(HAV_EXIT_OK);
		default:
			fprintf(stderr, "havd: %s: unknown option or missing value (see --help)\n",
				hav_cli_quote(argv[optind - 1], err, sizeof err));
			return -EINVAL;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "havd: %s: unexpected argument (see --help)\n",
			hav_cli_quote(argv[optind], err, sizeof err));
		return -EINVAL;
	}
	hav_config_default(&d->cfg);
	if (d->config_path && hav_config_load(&d->cfg, d->config_path, err, sizeof err) < 0) {
		fprintf(stderr, "havd: %s\n", err);
		return -EINVAL;
	}
	const struct { const char *opt, *sec, *key, *val; } ovr[] = {
		{ "--device-id", "daemon", "device_id", dev },
		{ "--state-dir", "daemon", "state_dir", sdir },
		{ "--runtime-dir", "daemon", "runtime_dir", rdir },
		{ "--dds-domain", "dds", "domain", dom },
	};
	for (size_t i = 0; i < sizeof ovr / sizeof *ovr; i++)
		if (ovr[i].val &&
		    hav_config_set(&d->cfg, ovr[i].sec, ovr[i].key, ovr[i].val, err, sizeof err) < 0) {
			/* the message names the config key ("domain: ..."): name the option */
			const char *why = strstr(err, ": ");
			fprintf(stderr, "havd: %s: %s\n", ovr[i].opt, why ? why + 2 : err);
			return -EINVAL;
		}
	/* after the file and the options: a variable they override is not used */
	if (hav_config_env_check(&d->cfg, err, sizeof err) < 0) {
		fprintf(stderr, "havd: %s\n", err);
		return -EINVAL;
	}
	if (sim)
		d->cfg.sim = HAV_SIM_FORCE;
	d->cfg.live = live;
	if (load_scenario(d, "[sim] scenario", d->cfg.sim_scenario, &d->sim_scn, err,
			  sizeof err) < 0 ||
	    load_scenario(d, "[absorber] plant",
			  *d->cfg.plant ? d->cfg.plant : d->cfg.sim_scenario, &d->plant_scn, err,
			  sizeof err) < 0) {
		fprintf(stderr, "havd: %s%s%s\n", d->config_path ? d->config_path : "",
			d->config_path ? ": " : "", err);
		return -EINVAL;
	}
	return 0;
}

static int make_dir(const char *dir)
{
	struct stat st;

	if (stat(dir, &st) == 0)
		return S_ISDIR(st.st_mode) ? 0 : -ENOTDIR;
	return mkdir(dir, 0750) == 0 ? 0 : -errno;
}

/* The dose journal. A state directory that cannot be made or written is no reason to stop:
 * the journal keeps the dose in memory, raises the status alert, logs once and retries.
 * Something other than a regular file in the journal's place is refused (exit 2). */
static int open_journal(struct havd *d)
{
	char err[600];

	/* unchecked: a failure is the journal's to report (it retries the directory too) */
	(void)make_dir(d->cfg.state_dir);
	d->j = hav_journal_open(d->cfg.state_dir, err, sizeof err);
	if (!d->j) {
		int e = errno; /* before the log line's stdio may change it */
		hav_err("dose journal: %s", err);
		return e == EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
	}
	return HAV_EXIT_OK;
}

static unsigned count_producers(const struct havd *d)
{
	unsigned n = 0;

	for (unsigned i = 0; i < d->cfg.max_producers; i++)
		if (atomic_load(&d->e->slot[i].state) != HAV_SLOT_FREE)
			n++;
	return n + d->npending;
}

/* The tuner of a slot from its nominal absorber, with the learned state of the device loaded
 * when the file passes every check (otherwise ignored with a warning, never trusted). */
static void slot_tuner(struct havd *d, hav_slot *sl, const hav_twin_params *nominal,
		       unsigned present)
{
	hav_tuner_params tp;
	unsigned char blob[HAV_TUNER_STATE_SIZE];
	char err[600];
	size_t len = 0;
	int rc;

	sl->tuner = NULL;
	if (hav_pipeline_xfer_channel(sl->pl) < 0) {
		int wa = nominal->working_axis;
		if (!(present & HAV_MASK_BODY))
			hav_notice("%s: no body channels: no transmissibility, no tuner",
				   sl->device_id);
		else
			hav_notice("%s: no %s or no handle %s (the absorber's working axis): no "
				   "transmissibility, no tuner", sl->device_id,
				   hav_channel_name(HAV_CH_BODY_X + wa), hav_channel_name(HAV_CH_X + wa));
		return;
	}
	hav_tuner_params_default(&tp, &nominal->plant, &nominal->actuator);
	tp.detune = d->cfg.detune;
	if (hav_tuner_params_check(&tp, err, sizeof err) < 0 || !(sl->tuner = hav_tuner_create(&tp))) {
		hav_warn("%s: no tuner (%s)", sl->device_id, sl->tuner ? strerror(errno) : err);
		return;
	}
	sl->xfer_delay_s = hav_pipeline_xfer_delay_s(sl->pl);
	sl->t_center_s = 0.0;
	sl->restarts = 0;
	memset(&sl->tsp, 0, sizeof sl->tsp);
	sl->tsp.pressure_pa = nominal->actuator.off;
	sl->tsp.target_f_i_hz = sl->tsp.f_op_hz = NAN;
	/* the configured mode, applied by the RT thread at the first span */
	sl->ovr_applied = 0;
	sl->abs_mode = HAV_ABS_ADAPTIVE;
	atomic_store(&sl->ovr_mode, hav_config_mode_parse(d->cfg.mode));
	atomic_store(&sl->ovr_pa, d->cfg.pressure_pa);
	atomic_store(&sl->ovr_seq, 1);
	/* a state the store has not written yet (a detach just before) is newer than the file */
	rc = hav_publisher_tuner_state(d->pub, sl->device_id, blob, sizeof blob, &len);
	if (rc != 0)
		rc = hav_tstate_read(d->cfg.state_dir, sl->device_id, blob, sizeof blob, &len, err,
				     sizeof err);
	if (rc == -ENOENT) {
		hav_info("%s: no learned tuner state yet: the nominal map", sl->device_id);
		return;
	}
	if (rc == 0) {
		rc = hav_tuner_state_load(sl->tuner, blob, len);
		if (rc == -EPROTONOSUPPORT)
			snprintf(err, sizeof err, "tuner state of another version (this build: %u)",
				 HAV_TUNER_STATE_VERSION);
		else if (rc == -ESTALE)
			snprintf(err, sizeof err, "tuner state made for another nominal absorber");
		else if (rc < 0)
			snprintf(err, sizeof err, "tuner state rejected (size, magic, CRC or values)");
	}
	if (rc < 0) {
		hav_warn("%s: learned tuner state ignored: %s: starting from the nominal map",
			 sl->device_id, err);
		return;
	}
	hav_tuner_stats ts;
	hav_tuner_stats_get(sl->tuner, &ts);
	hav_notice("%s: learned tuner state loaded (%llu measurements learned, trim %+.4f)",
		   sl->device_id, (unsigned long long)ts.learned, ts.trim);
}

/* Today's dose of a slot's device from the journal, when it is plausible at the stream's rate. */
static void slot_restore(struct havd *d, hav_slot *sl, double fs)
{
	int32_t day = hav_journal_day((int64_t)time(NULL), d->cfg.rollover_min);
	hav_exposure_state st;
	char why[200];
	int rc = hav_journal_restore(d->j, sl->device_id, day, fs, &st, why, sizeof why);

	if (rc == -ENOENT)
		return;
	if (rc == 0 && (rc = hav_exposure_load(hav_pipeline_exposure(sl->pl), &st)) < 0)
		snprintf(why, sizeof why, "%s", strerror(-rc));
	if (rc < 0)
		hav_warn("%s: journal state rejected (%s): dose starts at zero", sl->device_id, why);
	else
		hav_info("%s: restored today's dose (%.1f s counted)", sl->device_id,
			 (double)st.n_included / fs);
}

/* Create the pipeline of a slot and restore today's dose of its device. */
static int slot_prepare(struct havd *d, hav_slot *sl, double fs, double range,
			unsigned present, const hav_twin_params *nominal)
{
	hav_pipeline_config pc;

	hav_pipeline_config_default(&pc, fs);
	pc.range = range;
	pc.present = present;
	pc.span_s = d->cfg.span_s;
	pc.track = 1;          /* f_op and body->handle transmissibility */
	pc.working_axis = nominal->working_axis; /* the absorber's, as the tuner's */
	pc.spectrum = 0;       /* the engine runs the spectrum off the span path (engine.h) */
	sl->pl = hav_pipeline_create(&pc);
	if (!sl->pl)
		return -errno;
	sl->spec = NULL;
	sl->spec_buf = NULL;
	sl->spec_w = sl->spec_r = sl->spec_fed = sl->spec_last_bands = 0;
	sl->bands_fresh = 0;
	sl->n_bands = 0;
	if (present & HAV_MASK_HANDLE) {
		hav_spectrum_config sc;
		hav_spectrum_config_default(&sc, fs, 3);
		sc.stride = 3;
		sc.avg_tau_s = 10.0; /* a live view: 10-s exponential average */
		sl->spec = hav_spectrum_create(&sc);
		sl->spec_buf = malloc(sizeof(float) * 3 * HAV_SPEC_RING);
		if (!sl->spec || !sl->spec_buf) {
			hav_warn("%s: no spectrum (%s)", sl->device_id, strerror(errno));
			hav_spectrum_destroy(sl->spec);
			free(sl->spec_buf);
			sl->spec = NULL;
			sl->spec_buf = NULL;
		} else {
			memset(sl->spec_buf, 0, sizeof(float) * 3 * HAV_SPEC_RING); /* fault it in */
		}
	}
	slot_restore(d, sl, fs);
	slot_tuner(d, sl, nominal, present);
	atomic_store(&sl->frames, 0);
	/* sl->bad is not cleared: the status's bad_frames is their sum over the slots and must
	 * not go down when a slot is reused */
	atomic_store(&sl->reset_req, 0);
	sl->gen = ++d->gen;
	return 0;
}

/* Take a slot back from the RT thread, let the publisher see its last results, free it. */
static void slot_release(struct havd *d, hav_slot *sl)
{
	uint64_t t0 = now_ns(), head;
	int st = atomic_load(&sl->state);

	/* ACTIVE/READY -> DETACH by compare-and-swap: the RT thread may move the slot on
	 * (READY -> ACTIVE, ACTIVE -> FAULTED) between our load and our store */
	while ((st == HAV_SLOT_ACTIVE || st == HAV_SLOT_READY) &&
	       !atomic_compare_exchange_strong(&sl->state, &st, HAV_SLOT_DETACH))
		;
	if (st == HAV_SLOT_ACTIVE || st == HAV_SLOT_READY) {
		while (atomic_load(&sl->state) != HAV_SLOT_DETACHED && now_ns() - t0 < UINT64_C(3000000000))
			usleep(500);
		if (atomic_load(&sl->state) != HAV_SLOT_DETACHED) {
			/* The RT thread is stuck (a stall): leak rather than free under it. */
			hav_err("%s: RT thread did not release the stream; leaking it", sl->device_id);
			return;
		}
	}
	head = atomic_load(&d->e->res_head);
	t0 = now_ns();
	while (d->pub && atomic_load(&d->e->res_tail) < head && now_ns() - t0 < UINT64_C(1000000000))
		usleep(500);
	if (!sl->is_sim) {
		d->drops_done += hav_ingest_dropped(&sl->s);
		hav_ingest_close(&sl->s);
	}
	hav_pipeline_destroy(sl->pl);
	sl->pl = NULL;
	hav_twin_source_destroy(sl->twin);
	sl->twin = NULL;
	hav_tuner_destroy(sl->tuner);
	sl->tuner = NULL;
	hav_spectrum_destroy(sl->spec);
	sl->spec = NULL;
	free(sl->spec_buf);
	sl->spec_buf = NULL;
	atomic_store(&sl->state, HAV_SLOT_FREE);
}

/* Whether a line about a refused connection may go out now (HAV_REFUSE_LINES a second); at a
 * new second the refusals not logged in the last one are summed up in one line. */
static int refuse_log_ok(struct havd *d, uint64_t now)
{
	struct refuse_rate *r = &d->rl;

	if (now - r->window_ns >= UINT64_C(1000000000)) {
		if (r->quiet)
			hav_warn("producer socket: %llu more connections refused in the last second "
				 "(not logged one by one)", (unsigned long long)r->quiet);
		r->window_ns = now;
		r->lines = 0;
		r->quiet = 0;
	}
	if (r->lines < HAV_REFUSE_LINES) {
		r->lines++;
		return 1;
	}
	r->quiet++;
	return 0;
}

/* Answer a connection that will not attach, close it, count it. */
static void refuse(struct havd *d, int conn, int rc, const char *why)
{
	if (refuse_log_ok(d, now_ns()))
		hav_warn("producer refused: %s", why);
	hav_ingest_reply(conn, rc, 0, why, -1); /* best effort: the peer may be gone */
	close(conn); /* unchecked: a socket's close loses nothing */
	d->rejected++;
}

/* Slot i is answered for and waits for its pipeline (pending_stream). */
static int slot_pending(const struct havd *d, unsigned i, const char *device_id)
{
	for (unsigned k = 0; k < d->npending; k++)
		if (d->pending[k].idx == i || (device_id && !strcmp(d->pending[k].s.g.device_id,
								     device_id)))
			return 1;
	return 0;
}

/* A hello was accepted: reserve a slot, answer, and leave the pipeline to build_next. */
static void admit(struct havd *d, int conn, hav_ingest_stream *sp)
{
	hav_ingest_stream s = *sp;
	int found = 0;
	unsigned idx = 0;
	char err[256];
	int rc = 0;

	/* A producer for the daemon's own device replaces its simulation (auto), after the
	 * simulation's last results are in the journal so that the stream continues the
	 * dose; with --sim the device is taken. */
	hav_slot *simsl = &d->e->slot[HAV_SIM_SLOT];
	if (!strcmp(s.g.device_id, simsl->device_id) &&
	    atomic_load(&simsl->state) != HAV_SLOT_FREE) {
		if (d->cfg.sim == HAV_SIM_FORCE) {
			rc = -EBUSY;
			snprintf(err, sizeof err, "device %s is simulated (--sim)", s.g.device_id);
		} else {
			slot_release(d, simsl);
			hav_notice("simulation stopped: a producer streams device %s", s.g.device_id);
		}
	}
	if (!rc && slot_pending(d, HAV_ENGINE_SLOTS, s.g.device_id)) {
		rc = -EBUSY;
		snprintf(err, sizeof err, "device %s is already streaming", s.g.device_id);
	}
	for (unsigned i = 0; i < d->cfg.max_producers && !rc; i++) {
		int st = atomic_load(&d->e->slot[i].state);
		if (st != HAV_SLOT_FREE && !strcmp(d->e->slot[i].device_id, s.g.device_id)) {
			rc = -EBUSY;
			snprintf(err, sizeof err, "device %s is already streaming", s.g.device_id);
			break;
		}
		if (st == HAV_SLOT_FREE && !found && !slot_pending(d, i, NULL)) {
			found = 1;
			idx = i;
		}
	}
	if (!rc && !found) {
		rc = -ENOSPC;
		snprintf(err, sizeof err, "all %u producer slots are taken", d->cfg.max_producers);
	}
	if (rc < 0) {
		hav_warn("producer pid %d (%s) refused: %s", (int)s.g.pid, s.g.device_id, err);
		hav_ingest_reply(conn, rc, 0, err, -1); /* best effort: the peer may be gone */
		hav_ingest_close(&s);
		d->rejected++;
		return;
	}
	if (hav_ingest_doorbell(&s, (uint32_t)lround(d->cfg.span_s * s.g.fs_hz)) < 0)
		hav_warn("producer pid %d (%s): no doorbell (%s): polled", (int)s.g.pid,
			 s.g.device_id, strerror(errno));
	if (hav_ingest_reply(conn, 0, idx, "attached", s.doorbell) < 0) {
		hav_warn("producer pid %d (%s): reply failed", (int)s.g.pid, s.g.device_id);
		hav_ingest_close(&s);
		return;
	}
	d->pending[d->npending++] = (struct pending_stream){.idx = idx, .s = s};
}

/* Build the pipeline of the oldest answered producer and hand its slot to the RT thread. A
 * pipeline that cannot be built closes the connection: the producer sees havd hang up. */
static void build_next(struct havd *d)
{
	hav_ingest_stream s;
	hav_slot *sl;
	int rc;

	if (!d->npending)
		return;
	s = d->pending[0].s;
	sl = &d->e->slot[d->pending[0].idx];
	memmove(&d->pending[0], &d->pending[1], --d->npending * sizeof d->pending[0]);
	sl->is_sim = 0;
	memcpy(sl->device_id, s.g.device_id, sizeof sl->device_id);
	memcpy(sl->operator_id, s.g.operator_id, sizeof sl->operator_id);
	if (d->cfg.test_build_delay_ms > 0)
		usleep((useconds_t)(d->cfg.test_build_delay_ms * 1e3));
	rc = slot_prepare(d, sl, s.g.fs_hz, s.g.range, s.g.present, &d->plant_scn.twin);
	if (rc < 0) {
		hav_err("producer pid %d (%s) dropped: pipeline for %g Hz: %s", (int)s.g.pid,
			s.g.device_id, s.g.fs_hz, strerror(-rc));
		hav_ingest_close(&s);
		d->rejected++;
		return;
	}
	sl->s = s;
	atomic_store(&sl->state, HAV_SLOT_READY);
	char cal[96] = "";
	if (s.g.calib_time_s) {
		char when[HAV_UTC_SIZE];
		hav_utc_string(s.g.calib_time_s, when, sizeof when);
		snprintf(cal, sizeof cal, ", calibration checked %s (deviation %.2f %%)", when,
			 s.g.calib_deviation_pct);
	}
	/* the model was checked at attach (HAV_MODEL_RULE): it cannot forge the line */
	char sensor[160] = "";
	if (s.g.sensor_model[0] || s.g.mounting != HAV_SHM_MOUNT_UNKNOWN ||
	    s.g.sensitivity_mv[0] != 0.0f || s.g.sensitivity_mv[1] != 0.0f ||
	    s.g.sensitivity_mv[2] != 0.0f)
		snprintf(sensor, sizeof sensor, ", sensor %s (%g/%g/%g mV per m/s^2, mounting %s)",
			 s.g.sensor_model[0] ? s.g.sensor_model : "unknown",
			 (double)s.g.sensitivity_mv[0], (double)s.g.sensitivity_mv[1],
			 (double)s.g.sensitivity_mv[2], hav_shm_mounting_name(s.g.mounting));
	hav_notice("producer pid %d uid %u attached: device %s, %g Hz, range %g m/s^2, "
		   "slots 0x%x, ring %u frames%s%s%s%s", (int)s.g.pid, (unsigned)s.g.uid,
		   s.g.device_id, s.g.fs_hz, s.g.range, s.g.present, s.g.capacity,
		   s.g.operator_id[0] ? ", operator " : "", s.g.operator_id, cal, sensor);
}

/* Try the hello of waiting connection i (never blocks): 1 when it left the lobby (attached
 * or refused), 0 when it is still waiting. */
static int take_hello(struct havd *d, unsigned i)
{
	hav_ingest_stream s;
	char err[256];
	int conn = d->lobby.w[i].fd;
	int rc = hav_ingest_attach(conn, &s, err, sizeof err);

	if (rc == -EAGAIN)
		return 0;
	hav_ingest_lobby_remove(&d->lobby, i);
	if (rc < 0)
		refuse(d, conn, rc, err);
	else
		admit(d, conn, &s);
	return 1;
}

/* The waiting connections after a poll: those that became readable, then those whose time
 * is up (a hello that came meanwhile is still taken). pfd[k] is lobby entry k. */
static void lobby_step(struct havd *d, const struct pollfd *pfd, unsigned n)
{
	char why[160];
	int i;

	/* from the end: taking entry k out moves only the later ones */
	for (unsigned k = n; k-- > 0;)
		if (k < d->lobby.n && pfd[k].revents)
			take_hello(d, k);
	while ((i = hav_ingest_lobby_expired(&d->lobby, now_ns())) >= 0) {
		hav_ingest_waiting w = d->lobby.w[i];
		if (take_hello(d, (unsigned)i))
			continue;
		hav_ingest_lobby_remove(&d->lobby, (unsigned)i);
		snprintf(why, sizeof why, "pid %d uid %u: no hello within %.0f s", (int)w.peer.pid,
			 (unsigned)w.peer.uid, (double)HAV_INGEST_HELLO_NS * 1e-9);
		refuse(d, w.fd, -ETIMEDOUT, why);
	}
}

/* New connections wait for their hello in the lobby (the oldest refused when
 * HAV_INGEST_WAIT_MAX already wait); a hello already there is taken now. Nothing here waits
 * on a socket. */
static void accept_new(struct havd *d)
{
	char err[256], why[200];
	int conn;

	for (unsigned k = 0; k < HAV_INGEST_WAIT_MAX &&
			     (conn = accept4(d->lfd, NULL, NULL, SOCK_CLOEXEC | SOCK_NONBLOCK)) >= 0;
	     k++) {
		hav_ingest_peer peer;
		hav_ingest_waiting old;
		uint64_t now = now_ns();

		/* who it is, for the log; a peer that may not produce is refused once its hello
		 * is in (hav_ingest_attach), so that it reads the reason before the close */
		hav_ingest_peer_check(conn, &peer, err, sizeof err);
		if (hav_ingest_lobby_add(&d->lobby, conn, &peer, now, &old)) {
			snprintf(why, sizeof why, "pid %d uid %u: %d connections already wait for "
				 "their hello (the most havd keeps): the oldest goes after %.0f ms",
				 (int)old.peer.pid, (unsigned)old.peer.uid, HAV_INGEST_WAIT_MAX,
				 (double)(now - old.since_ns) * 1e-6);
			refuse(d, old.fd, -EBUSY, why);
		}
		take_hello(d, d->lobby.n - 1);
	}
}

static void check_streams(struct havd *d)
{
	for (unsigned i = 0; i < d->cfg.max_producers; i++) {
		hav_slot *sl = &d->e->slot[i];
		int st = atomic_load(&sl->state), rc;

		if (st == HAV_SLOT_FREE || st == HAV_SLOT_DETACH || st == HAV_SLOT_DETACHED)
			continue;
		if (st == HAV_SLOT_FAULTED) {
			hav_warn("producer pid %d (%s) disconnected: %s at frame %llu; other "
				 "streams carry on", (int)sl->s.g.pid, sl->device_id,
				 hav_ingest_fault_name(sl->s.fault),
				 (unsigned long long)sl->s.fault_at);
			d->rejected++;
			slot_release(d, sl);
			continue;
		}
		rc = hav_ingest_check(&sl->s);
		if (rc == 0)
			continue;
		if (rc == 1)
			hav_notice("producer pid %d (%s) detached after %llu frames", (int)sl->s.g.pid,
				   sl->device_id, (unsigned long long)atomic_load(&sl->frames));
		else if (rc == -EPIPE)
			hav_warn("producer pid %d (%s) lost without detaching (crashed?) after %llu "
				 "frames", (int)sl->s.g.pid, sl->device_id,
				 (unsigned long long)atomic_load(&sl->frames));
		else {
			hav_warn("producer pid %d (%s) disconnected: garbage on its socket",
				 (int)sl->s.g.pid, sl->device_id);
			d->rejected++;
		}
		slot_release(d, sl);
	}
}

static void manage_sim(struct havd *d)
{
	hav_slot *sl = &d->e->slot[HAV_SIM_SLOT];
	int want = d->cfg.sim == HAV_SIM_FORCE || (d->cfg.sim == HAV_SIM_AUTO && !count_producers(d));
	int st = atomic_load(&sl->state);

	if (want && st == HAV_SLOT_FREE) {
		sl->is_sim = 1;
		snprintf(sl->device_id, sizeof sl->device_id, "%s", d->cfg.device_id);
		sl->operator_id[0] = 0; /* nobody, unless assigned by command */
		hav_sim_init(&sl->sim, d->cfg.sim_fs_hz, d->cfg.sim_amplitude, d->cfg.sim_f_op_hz,
			     (uint64_t)time(NULL));
		sl->twin = NULL;
		/* The scenario's twin is the nominal absorber the tuner is told about; the twin
		 * runs "true" parameters perturbed from it (seeded: the same absorber at every
		 * start, so what was learned stays true), starting in the stiff state. */
		hav_scenario sc = d->sim_scn;
		hav_twin_params tp;
		hav_scenario_set_rate(&sc, d->cfg.sim_fs_hz, (uint64_t)time(NULL));
		if (d->cfg.sim_twin) {
			sc.drill.noise_rms = 0.0; /* the twin's sensor model adds the noise */
			if (hav_twin_params_perturb(&sc.twin, d->cfg.sim_seed, d->cfg.sim_perturb,
						    &tp) == 0) {
				tp.pressure_pa = tp.actuator.off;
				tp.excitation_hz = sc.drill.f_op_hz;
				sl->twin = hav_twin_source_create(&sc.drill, &tp);
			}
			if (!sl->twin)
				hav_warn("digital twin unavailable (%s): built-in simulation instead",
					 strerror(errno));
		}
		atomic_store(&sl->pressure_pa, d->cfg.pressure_pa);
		sl->pressure_applied = -1.0;
		sl->f_op_true_hz = NAN;
		if (slot_prepare(d, sl, d->cfg.sim_fs_hz, 0.0, 0x3fu, &sc.twin) < 0) {
			hav_err("simulation pipeline: %s", strerror(errno));
			hav_twin_source_destroy(sl->twin);
			sl->twin = NULL;
			return;
		}
		atomic_store(&sl->state, HAV_SLOT_READY);
		hav_notice("simulation started for device %s (%s, %g Hz)", sl->device_id,
			   sl->twin ? "digital twin: drill excitation through the absorber handle"
				    : "built-in percussive source", d->cfg.sim_fs_hz);
	} else if (!want && st == HAV_SLOT_ACTIVE) {
		slot_release(d, sl);
		hav_notice("simulation stopped: a producer is attached");
	}
}

static void update_status(struct havd *d, int notify)
{
	char devices[256] = "", line[384];
	uint64_t drops = d->drops_done;
	unsigned np = 0;
	size_t off = 0;
	int sim = atomic_load(&d->e->slot[HAV_SIM_SLOT].state) != HAV_SLOT_FREE;
	const char *simname = d->e->slot[HAV_SIM_SLOT].twin ? "sim:twin" : "sim:builtin";
	char src[32];

	for (unsigned i = 0; i < HAV_ENGINE_SLOTS; i++) {
		hav_slot *sl = &d->e->slot[i];
		int st = atomic_load(&sl->state);
		if (st == HAV_SLOT_FREE)
			continue;
		if (i != HAV_SIM_SLOT) {
			np++;
			drops += hav_ingest_dropped(&sl->s);
		}
		if (off < sizeof devices - 1)
			off += (size_t)snprintf(devices + off, sizeof devices - off, "%s%s",
						off ? "," : "", sl->device_id);
	}
	if (off >= sizeof devices)
		off = sizeof devices - 1;
	pthread_mutex_lock(&d->in.lock);
	if (np != d->in.producers || strcmp(devices, d->in.devices))
		d->in.changed = 1;
	d->in.producers = np;
	d->in.drops = drops;
	d->in.rejected = d->rejected;
	snprintf(src, sizeof src, "%s%s%s", np ? "stream" : "", np && sim ? "+" : "",
		 sim ? simname : np ? "" : "none");
	if (strcmp(src, d->in.source))
		d->in.changed = 1;
	snprintf(d->in.source, sizeof d->in.source, "%s", src);
	snprintf(d->in.devices, sizeof d->in.devices, "%s", devices);
	d->in.cfg = d->cfg;
	pthread_mutex_unlock(&d->in.lock);
	snprintf(line, sizeof line, "STATUS=source=%s producers=%u rt=%s devices=%s", src, np,
		 d->e->rt_fifo ? "fifo" : "degraded", devices);
	if (notify && strcmp(line, d->last_status)) {
		sd_notify(0, line);
		snprintf(d->last_status, sizeof d->last_status, "%s", line);
	}
}

static void reload_config(struct havd *d)
{
	hav_config c;
	char err[512];

	if (!d->config_path) {
		hav_notice("SIGHUP: no configuration file to reload");
		return;
	}
	sd_notify(0, "RELOADING=1");
	hav_config_default(&c);
	if (hav_config_load(&c, d->config_path, err, sizeof err) < 0) {
		hav_err("SIGHUP: %s (keeping the running configuration)", err);
	} else {
		hav_config_apply_reloadable(&d->cfg, &c);
		hav_log_level = d->cfg.log_level;
		hav_notice("SIGHUP: reloaded log level, dose and simulation settings from %s "
			   "(other keys need a restart)", d->config_path);
	}
	sd_notify(0, "READY=1");
}

/* SIGTERM/SIGINT stop, SIGHUP reloads, SIGUSR2 is the stall test hook; the handler only sets
 * a flag. Unchecked: sigaction and signal fail only on a bad signal number or handler. */
static void install_signals(void)
{
	struct sigaction sa;

	memset(&sa, 0, sizeof sa);
	sa.sa_handler = on_signal;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGTERM, &sa, NULL);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGHUP, &sa, NULL);
	sigaction(SIGUSR2, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);
	signal(SIGXFSZ, SIG_IGN); /* a file-size limit fails the write (EFBIG), never kills havd */
}

static void log_up(const struct havd *d)
{
	char dom_s[16] = "default";

	if (d->cfg.dds_domain >= 0)
		snprintf(dom_s, sizeof dom_s, "%d", d->cfg.dds_domain);
	hav_notice("havd up: device %s, state %s, socket %s, DDS domain %s, topics %s*, rt %s, "
		   "span %g s", d->cfg.device_id, d->cfg.state_dir, d->sock_path, dom_s,
		   d->cfg.topic_prefix, d->e->rt_fifo ? "SCHED_FIFO" : "degraded", d->cfg.span_s);
}

/* One turn's I/O: the simulation started or stopped, then a wait on the producer socket,
 * the lobby and the active streams (none while an answered producer waits for its pipeline,
 * else until the next hello times out, at most 50 ms), then what came. */
static void io_turn(struct havd *d)
{
	struct pollfd pfd[1 + HAV_INGEST_WAIT_MAX + HAV_ENGINE_SLOTS];
	nfds_t n = 0;
	unsigned nwait = d->lobby.n;

	manage_sim(d);
	pfd[n++] = (struct pollfd){.fd = d->lfd, .events = POLLIN};
	for (unsigned i = 0; i < nwait; i++)
		pfd[n++] = (struct pollfd){.fd = d->lobby.w[i].fd, .events = POLLIN};
	for (unsigned i = 0; i < d->cfg.max_producers; i++)
		if (atomic_load(&d->e->slot[i].state) == HAV_SLOT_ACTIVE)
			pfd[n++] = (struct pollfd){.fd = d->e->slot[i].s.sock,
						   .events = POLLIN | POLLRDHUP};
	/* unchecked: on EINTR (a signal, acted on below) or any other error every revents stays
	 * 0, and the turn goes on to what needs no event (timeouts, builds, stream checks) */
	poll(pfd, n, d->npending ? 0 : hav_ingest_lobby_timeout_ms(&d->lobby, now_ns(), 50));
	lobby_step(d, pfd + 1, nwait);
	if (pfd[0].revents & POLLIN)
		accept_new(d);
	build_next(d);
	check_streams(d);
}

/* What SIGHUP and SIGUSR2 asked for since the last turn. */
static void take_signals(struct havd *d)
{
	if (reload_flag) {
		reload_flag = 0;
		reload_config(d);
	}
	if (stall_flag) {
		stall_flag = 0;
		if (d->cfg.test_hooks) {
			hav_warn("test hook: stalling the RT thread for 5 s");
			atomic_store(&d->e->stall_s, 5);
		} else {
			hav_notice("SIGUSR2 ignored (test.hooks is off)");
		}
	}
}

/* What systemd has been told: READY=1 once, the STATUS= line, the watchdog's pings. No
 * sd_notify result is checked in havd: it is 0 outside systemd, and a notification lost is
 * systemd's to act on (no READY fails the start, no WATCHDOG restarts havd). */
struct sd_state {
	uint64_t wd_usec;  /* 0: no watchdog */
	uint64_t last_wd, last_hb, last_status;
	int ready;
};

static void notify_turn(struct havd *d, struct sd_state *sd)
{
	uint64_t now = now_ns(), hb = atomic_load(&d->e->heartbeat);

	if (!sd->ready && hb > 0 && hav_publisher_ready(d->pub)) {
		sd->ready = 1;
		update_status(d, 0);
		sd_notify(0, "READY=1");
	}
	if (now - sd->last_status > UINT64_C(200000000)) {
		sd->last_status = now;
		update_status(d, sd->ready);
	}
	/* Ping only while the RT thread makes progress: a stuck RT loop gets us restarted. */
	if (sd->ready && sd->wd_usec && hb != sd->last_hb &&
	    (now - sd->last_wd) / 1000 >= sd->wd_usec / 4) {
		sd->last_hb = hb;
		sd->last_wd = now;
		sd_notify(0, "WATCHDOG=1");
	}
}

/* The main loop, until SIGTERM or SIGINT. */
static void serve(struct havd *d)
{
	struct sd_state sd = {0};

	if (sd_watchdog_enabled(0, &sd.wd_usec) <= 0)
		sd.wd_usec = 0;
	while (!stop_flag) {
		io_turn(d);
		take_signals(d);
		notify_turn(d, &sd);
	}
}

/* Every stream taken back (its last results published and journaled), then the publisher
 * stopped and the connections that were not streaming yet closed. */
static void stop_streams(struct havd *d)
{
	for (unsigned i = 0; i < HAV_ENGINE_SLOTS; i++)
		if (atomic_load(&d->e->slot[i].state) != HAV_SLOT_FREE)
			slot_release(d, &d->e->slot[i]);
	hav_publisher_stop(d->pub);
	hav_ingest_lobby_close_all(&d->lobby);
	while (d->npending)
		hav_ingest_close(&d->pending[--d->npending].s);
}

int main(int argc, char **argv)
{
	static struct havd dd;
	struct havd *d = &dd;
	uint64_t t_stop = 0;
	char err[512];
	int check_only = 0, rc, code = HAV_EXIT_FAIL;

	d->argv0 = argv[0];
	if (parse_args(d, argc, argv, &check_only) < 0)
		return HAV_EXIT_USAGE;
	hav_log_level = d->cfg.log_level;
	if (hav_dds_security_check("havd") < 0)
		return HAV_EXIT_USAGE;
	if (check_only) {
		printf("havd: configuration ok\n");
		return HAV_EXIT_OK;
	}
	install_signals();
	pthread_mutex_init(&d->in.lock, NULL); /* unchecked: with default attributes it cannot fail */
	d->lfd = -1;
	hav_ingest_lobby_init(&d->lobby);

	if ((rc = make_dir(d->cfg.runtime_dir)) < 0) {
		hav_err("%s: %s", d->cfg.runtime_dir, strerror(-rc));
		return HAV_EXIT_FAIL;
	}
	if ((rc = open_journal(d)) != HAV_EXIT_OK)
		return rc;
	d->e = hav_engine_create(d->cfg.rt_period_ms);
	if (!d->e) {
		hav_err("engine: %s", strerror(errno));
		goto out_journal;
	}
	update_status(d, 0);
	d->pub = hav_publisher_create(d->e, d->j, &d->in, &d->cfg, err, sizeof err);
	if (!d->pub) {
		hav_err("%s", err);
		goto out_engine;
	}
	/* every published set-point within its actuator, tuner or not (#12.2) */
	if (hav_publisher_set_limits(d->pub, 0, d->plant_scn.twin.actuator.p_min,
				     d->plant_scn.twin.actuator.p_max) < 0 ||
	    hav_publisher_set_limits(d->pub, 1, d->sim_scn.twin.actuator.p_min,
				     d->sim_scn.twin.actuator.p_max) < 0) {
		hav_err("actuator limits %g..%g Pa / %g..%g Pa are not a range",
			d->plant_scn.twin.actuator.p_min, d->plant_scn.twin.actuator.p_max,
			d->sim_scn.twin.actuator.p_min, d->sim_scn.twin.actuator.p_max);
		goto out_pub;
	}
	snprintf(d->sock_path, sizeof d->sock_path, "%.250s/%s", d->cfg.runtime_dir, HAV_SHM_SOCKET_NAME);
	d->lfd = hav_ingest_listen(d->sock_path, d->cfg.socket_mode, err, sizeof err);
	if (d->lfd < 0) {
		hav_err("producer socket: %s", err);
		goto out_pub;
	}
	if ((rc = hav_engine_start(d->e, d->cfg.rt_priority, d->cfg.rt_cpu, d->cfg.lock_memory)) < 0) {
		hav_err("RT thread: %s", strerror(-rc));
		goto out_sock;
	}
	if (!d->e->rt_fifo)
		hav_warn("RT thread: SCHED_FIFO %d not permitted: degraded mode (normal scheduling)",
			 d->cfg.rt_priority);
	if (d->cfg.lock_memory && !d->e->locked)
		hav_warn("mlockall not permitted: memory may page (raise LimitMEMLOCK)");
	if ((rc = hav_publisher_start(d->pub)) < 0) {
		hav_err("publisher thread: %s", strerror(-rc));
		goto out_rt;
	}
	log_up(d);
	serve(d);
	code = HAV_EXIT_OK;
	t_stop = now_ns();
	sd_notify(0, "STOPPING=1\nSTATUS=stopping: flushing the dose");
	hav_notice("stopping");
	stop_streams(d);
out_rt:
	hav_engine_stop(d->e);
out_sock:
	/* unchecked: at exit; a socket file left behind is replaced by the next start */
	close(d->lfd);
	unlink(d->sock_path);
out_pub:
	hav_publisher_destroy(d->pub);
	d->pub = NULL;
out_engine:
	for (unsigned i = 0; i < HAV_ENGINE_SLOTS; i++)
		if (d->e) {
			hav_pipeline_destroy(d->e->slot[i].pl);
			hav_tuner_destroy(d->e->slot[i].tuner);
		}
	hav_engine_destroy(d->e);
out_journal:
	rc = hav_journal_close(d->j);
	if (code == HAV_EXIT_OK)
		hav_notice("stopped in %.0f ms, %s", (double)(now_ns() - t_stop) / 1e6,
			   rc == 0 ? "dose journal flushed" : "dose journal NOT written (see above)");
	return code;
}
