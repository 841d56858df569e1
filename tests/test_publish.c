// SPDX-License-Identifier: MIT
// Tests of havd's publisher (daemon/publish.c) over real loopback DDS: the exposure, set-point,
// spectrum and status samples it makes of the engine's results and status inputs, field by
// field; the commands it takes (mode, pressure, reset) and what it hands the engine's slots
// and the dose journal; bad arguments.
//
// The test plays the RT thread: it pushes hav_result records into the engine's SPSC ring
// exactly as the engine does (engine.h), and reads what the publisher thread writes with its
// own DDS participant. DDS runs on the configuration in $CYCLONEDDS_URI (tests/run.sh exports
// the project's loopback-only dds/loopback.xml and a unique HAV_DDS_TAG); without it the tests
// are skipped rather than run on Cyclone's defaults. Each test has its own topic prefix, so
// tests running in parallel never see each other's samples.
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "havtune/topics.h"

#include "actuator.h"
#include "config.h"
#include "engine.h"
#include "exposure.h"
#include "journal.h"
#include "publish.h"
#include "tuner.h"
#include "support/check.h"

#define SEC UINT64_C(1000000000)
#define T0_S 28800.0 /* ISO 5349-1: 8 h reference duration */

static struct {
	char dir[64], prefix[32];
	hav_config cfg;
	hav_engine *e;
	hav_journal *j;
	hav_status_in in;
	hav_publisher *p;
	dds_entity_t pp;
	dds_entity_t rd[HAV_T_COUNT];
	dds_entity_t cmd_wr;
	uint64_t seq;
} f;

static uint64_t mono_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * SEC + (uint64_t)ts.tv_nsec;
}

static void need_dds(void)
{
	const char *uri = getenv("CYCLONEDDS_URI");

	if (!uri || !*uri)
		cr_skip_test("CYCLONEDDS_URI is not set (tests/run.sh exports the loopback-only "
			     "dds/loopback.xml); never run DDS on Cyclone's defaults");
}

static void setup(void)
{
	char err[600], sub[128];

	need_dds();
	snprintf(f.dir, sizeof f.dir, "/tmp/havpub.XXXXXX");
	cr_assert(mkdtemp(f.dir));
	hav_config_default(&f.cfg);
	snprintf(sub, sizeof sub, "%s/state", f.dir);
	cr_assert_eq(mkdir(sub, 0700), 0);
	snprintf(f.cfg.state_dir, sizeof f.cfg.state_dir, "%s", sub);
	snprintf(sub, sizeof sub, "%s/run", f.dir);
	cr_assert_eq(mkdir(sub, 0700), 0);
	snprintf(f.cfg.runtime_dir, sizeof f.cfg.runtime_dir, "%s", sub);
	snprintf(f.cfg.device_id, sizeof f.cfg.device_id, "pubtest-own");
	snprintf(f.prefix, sizeof f.prefix, "tpub%d_", (int)getpid());
	snprintf(f.cfg.topic_prefix, sizeof f.cfg.topic_prefix, "%s", f.prefix);
	snprintf(f.cfg.mode, sizeof f.cfg.mode, "passive");
	f.cfg.pressure_pa = 1500.0;
	f.cfg.rt_priority = 0;
	f.cfg.dds_domain = -1;

	f.e = hav_engine_create(1.0);
	cr_assert(f.e);
	f.j = hav_journal_open(f.cfg.state_dir, err, sizeof err);
	cr_assert(f.j, "journal: %s", err);
	memset(&f.in, 0, sizeof f.in);
	pthread_mutex_init(&f.in.lock, NULL);
	snprintf(f.in.source, sizeof f.in.source, "stream+sim:builtin");
	snprintf(f.in.devices, sizeof f.in.devices, "pubtest-own,dev-a");
	f.in.producers = 3;
	f.in.drops = 11;
	f.in.rejected = 2;
	f.in.cfg = f.cfg;
	f.p = hav_publisher_create(f.e, f.j, &f.in, &f.cfg, err, sizeof err);
	cr_assert(f.p, "publisher: %s", err);

	f.pp = dds_create_participant(DDS_DOMAIN_DEFAULT, NULL, NULL);
	cr_assert_gt(f.pp, 0, "participant: %s", dds_strretcode(f.pp));
	for (int t = 0; t < HAV_T_COUNT; t++) {
		dds_entity_t tp = hav_topic_create(f.pp, (enum hav_topic)t, f.prefix);
		dds_qos_t *q = hav_topic_qos((enum hav_topic)t);
		cr_assert_gt(tp, 0);
		if (t == HAV_T_COMMAND)
			f.cmd_wr = dds_create_writer(f.pp, tp, q, NULL);
		else
			f.rd[t] = dds_create_reader(f.pp, tp, q, NULL);
		dds_delete_qos(q);
	}
	cr_assert_gt(f.cmd_wr, 0);
	cr_assert_eq(hav_publisher_start(f.p), 0);
	for (int i = 0; i < 500 && !hav_publisher_ready(f.p); i++)
		usleep(10000);
	cr_assert(hav_publisher_ready(f.p));
}

static void teardown(void)
{
	if (f.p) {
		hav_publisher_stop(f.p);
		hav_publisher_destroy(f.p);
	}
	dds_delete(f.pp);
	hav_journal_close(f.j);
	hav_engine_destroy(f.e);
	pthread_mutex_destroy(&f.in.lock);
	char cmd[128];
	snprintf(cmd, sizeof cmd, "rm -rf '%s'", f.dir);
	cr_expect_eq(system(cmd), 0);
}

/* RT: push one result as engine.c's eng_push does (slot of the ring, then the head with
 * release), wake. */
static void push(const hav_result *r)
{
	uint64_t head = atomic_load_explicit(&f.e->res_head, memory_order_relaxed);
	uint64_t one = 1;

	cr_assert_lt(head - atomic_load(&f.e->res_tail), HAV_RESULT_RING);
	f.e->res[head & (HAV_RESULT_RING - 1)] = *r;
	atomic_store_explicit(&f.e->res_head, head + 1, memory_order_release);
	cr_assert_eq(write(f.e->wake_fd, &one, sizeof one), (ssize_t)sizeof one);
}

/* A span result of a stream device without a tuner, with distinct values in every field. */
static void result(hav_result *r, const char *dev, uint64_t index)
{
	memset(r, 0, sizeof *r);
	snprintf(r->device_id, sizeof r->device_id, "%s", dev);
	r->slot = 1;
	r->gen = 5;
	r->b.index = index;
	r->b.t_end_s = 0.1 * (double)(index + 1);
	r->b.span_s = 0.1;
	r->b.flags = 0x2;
	r->b.span_ahv = 3.25;
	r->b.exposure.ahw[0] = 1.5;
	r->b.exposure.ahw[1] = 2.0;
	r->b.exposure.ahw[2] = 2.5;
	r->b.exposure.ahv = sqrt(1.5 * 1.5 + 2.0 * 2.0 + 2.5 * 2.5);
	r->b.exposure.included_s = 7200.0;
	r->b.exposure.excluded_s = 12.5;
	/* E = a_hv^2 T over the included time */
	r->b.exposure.energy = r->b.exposure.ahv * r->b.exposure.ahv * 7200.0;
	r->b.exposure.run_ahv = 3.0;
	r->b.f_op_hz = 33.0;
	r->b.f_op_valid = 1;
	r->b.xfer.valid = 1;
	r->b.xfer.mag = 0.42;
	r->b.xfer.phase_deg = -95.0;
	r->b.xfer.coh = 0.97;
	r->st.sum_sq[0] = 123.0;
	r->st.n_included = 72000000;
	r->flags_seen = 0x6;
	r->t_last_ns = UINT64_C(123456789012345);
	r->t_done_ns = mono_ns();
	r->f_op_true_hz = NAN;
	r->f_op_hz = 33.0;
	r->kind = HAV_RESULT_SPAN;
}

/* The next sample of device dev on topic t satisfying pred (NULL: any), copied into out; the
 * samples of dev that do not satisfy it are consumed, those of other devices are left. */
typedef int (*pred_fn)(const void *sample, const void *arg);
static int wait_sample(enum hav_topic t, const char *dev, pred_fn pred, const void *arg,
		       void *out, size_t size, double timeout_s)
{
	uint64_t end = mono_ns() + (uint64_t)(timeout_s * 1e9);
	/* a key sample: device_id is the first member (the key) of every topic type */
	union {
		havtune_Exposure x;
		havtune_Spectrum sx;
		havtune_Setpoint sp;
		havtune_Status st;
	} key;

	memset(&key, 0, sizeof key);
	snprintf(key.x.device_id, sizeof key.x.device_id, "%s", dev);
	do {
		void *buf[8] = {NULL};
		dds_sample_info_t si[8];
		dds_instance_handle_t ih = dds_lookup_instance(f.rd[t], &key);
		int n = ih ? dds_take_instance(f.rd[t], buf, si, 8, 8, ih) : 0, found = 0;
		for (int i = 0; i < n; i++) {
			if (found || !si[i].valid_data || strcmp((const char *)buf[i], dev))
				continue;
			if (!pred || pred(buf[i], arg)) {
				memcpy(out, buf[i], size);
				found = 1;
			}
		}
		if (n > 0)
			dds_return_loan(f.rd[t], buf, n);
		if (found)
			return 1;
		usleep(5000);
	} while (mono_ns() < end);
	return 0;
}

static int sp_mode_is(const void *s, const void *mode)
{
	return !strcmp(((const havtune_Setpoint *)s)->mode, mode);
}

static void command(const char *dev, havtune_CommandKind kind, const char *mode, double pa)
{
	havtune_Command c;
	dds_publication_matched_status_t ms;

	for (int i = 0; i < 500; i++) {
		dds_get_publication_matched_status(f.cmd_wr, &ms);
		if (ms.current_count > 0)
			break;
		usleep(10000);
	}
	cr_assert_gt(ms.current_count, 0, "the publisher's command reader never matched");
	memset(&c, 0, sizeof c);
	snprintf(c.device_id, sizeof c.device_id, "%s", dev);
	c.kind = kind;
	snprintf(c.mode, sizeof c.mode, "%s", mode ? mode : "");
	c.pressure_pa = pa;
	c.seq = ++f.seq;
	cr_assert_eq(dds_write(f.cmd_wr, &c), 0);
	cr_assert_eq(dds_wait_for_acks(f.cmd_wr, DDS_SECS(5)), 0);
}

/* Make dev known to the publisher (its first result) and take its first set-point. */
static void known(const char *dev, havtune_Setpoint *sp)
{
	hav_result r;

	result(&r, dev, 0);
	push(&r);
	cr_assert(wait_sample(HAV_T_SETPOINT, dev, NULL, NULL, sp, sizeof *sp, 5),
		  "no set-point of %s", dev);
}

Test(publish, exposure_sample_is_the_result_converted)
{
	hav_result r;
	havtune_Exposure x;
	char day[16];
	int32_t today;

	setup();
	today = hav_journal_day((int64_t)time(NULL), f.cfg.rollover_min);
	result(&r, "dev-a", 41);
	push(&r);
	cr_assert(wait_sample(HAV_T_EXPOSURE, "dev-a", NULL, NULL, &x, sizeof x, 5), "no exposure");
	cr_expect_str_eq(x.device_id, "dev-a");
	/* copied as they are */
	cr_expect_eq(x.ahw.x, 1.5);
	cr_expect_eq(x.ahw.y, 2.0);
	cr_expect_eq(x.ahw.z, 2.5);
	cr_expect_eq(x.ahv, r.b.exposure.ahv);
	cr_expect_eq(x.run_ahv, 3.0);
	cr_expect_eq(x.span_ahv, 3.25);
	cr_expect_eq(x.exposure_time_s, 7200.0);
	cr_expect_eq(x.excluded_s, 12.5);
	cr_expect_eq(x.flags, 0x2u);
	cr_expect_eq(x.flags_seen, 0x6u);
	cr_expect_eq(x.span_index, 41u);
	cr_expect_eq(x.sample_t_ns, UINT64_C(123456789012345));
	/* derived: ISO 5349-1 eq. 2 A(8) = a_hv sqrt(T/T0) (2 h of it: a_hv/2), HSE points
	 * 100 (A(8)/2.5)^2, time to EAV/ELV T0 (limit/a_hv)^2; 1e-12 relative: rounding only */
	HAV_CHECK_REL(x.a8, r.b.exposure.ahv * sqrt(7200.0 / T0_S), 1e-12);
	HAV_CHECK_REL(x.points, 100.0 * pow(x.a8 / 2.5, 2), 1e-12);
	HAV_CHECK_REL(x.time_to_eav_s, T0_S * pow(2.5 / r.b.exposure.ahv, 2), 1e-12);
	HAV_CHECK_REL(x.time_to_elv_s, T0_S * pow(5.0 / r.b.exposure.ahv, 2), 1e-12);
	snprintf(day, sizeof day, "%04d-%02d-%02d", (int)(today / 10000), (int)(today / 100 % 100),
		 (int)(today % 100));
	cr_expect_str_eq(x.day, day);
	/* a silent device: zero dose, the limits infinitely far */
	result(&r, "dev-z", 0);
	memset(&r.b.exposure, 0, sizeof r.b.exposure);
	push(&r);
	cr_assert(wait_sample(HAV_T_EXPOSURE, "dev-z", NULL, NULL, &x, sizeof x, 5));
	cr_expect_eq(x.a8, 0.0);
	cr_expect_eq(x.points, 0.0);
	cr_expect(isinf(x.time_to_eav_s) && x.time_to_eav_s > 0, "time to EAV %g", x.time_to_eav_s);
	hav_publisher_stop(f.p);
	/* the journal holds the result's accumulator for today */
	hav_exposure_state st;
	cr_assert_eq(hav_journal_lookup(f.j, "dev-a", today, &st), 0);
	cr_expect_eq(st.sum_sq[0], 123.0);
	cr_expect_eq(st.n_included, 72000000u);
	hav_publisher_destroy(f.p);
	f.p = NULL;
	teardown();
}

Test(publish, setpoint_without_tuner_is_the_configured_mode)
{
	havtune_Setpoint sp;
	havtune_Spectrum sx;

	setup();
	known("dev-a", &sp);
	cr_expect_str_eq(sp.mode, "passive");
	cr_expect_eq(sp.pressure_pa, 1500.0);
	cr_expect(isnan(sp.target_f_i_hz), "no target without a tuner: %g", sp.target_f_i_hz);
	cr_expect_eq(sp.f_op_hz, 33.0);
	cr_expect_eq(sp.confidence, 0.0);
	cr_expect_eq(sp.transmissibility, 0.42);
	cr_expect_eq(sp.transmissibility_phase_deg, -95.0);
	cr_expect_eq(sp.coherence, 0.97);
	/* without bands, an empty band list still carries f_op */
	cr_assert(wait_sample(HAV_T_SPECTRUM, "dev-a", NULL, NULL, &sx, sizeof sx, 5));
	cr_expect_eq(sx.f_op_hz, 33.0);
	teardown();
}

Test(publish, setpoint_with_tuner_is_the_tuners)
{
	hav_result r;
	havtune_Setpoint sp;

	setup();
	result(&r, "dev-t", 0);
	r.has_tuner = 1;
	r.abs_mode = HAV_ABS_ADAPTIVE;
	r.sp.mode = HAV_TUNER_TRACKING;
	r.sp.pressure_pa = 265.0;
	r.sp.target_f_i_hz = 29.5;
	r.sp.f_op_hz = 33.25;
	r.sp.confidence = 0.8;
	r.b.xfer.valid = 0;
	push(&r);
	cr_assert(wait_sample(HAV_T_SETPOINT, "dev-t", NULL, NULL, &sp, sizeof sp, 5));
	cr_expect_str_eq(sp.mode, "tracking");
	cr_expect_eq(sp.pressure_pa, 265.0);
	cr_expect_eq(sp.target_f_i_hz, 29.5);
	cr_expect_eq(sp.f_op_hz, 33.25, "the tuner's f_op, not the tracker's");
	cr_expect_eq(sp.confidence, 0.8);
	cr_expect(isnan(sp.transmissibility), "no valid estimate: NaN, got %g", sp.transmissibility);
	/* a new tuner state goes out at once; a fault shows whatever the mode */
	r.b.index = 1;
	r.sp.mode = HAV_TUNER_FAULT;
	r.sp.pressure_pa = 40000.0;
	push(&r);
	cr_assert(wait_sample(HAV_T_SETPOINT, "dev-t", sp_mode_is, "fault", &sp, sizeof sp, 5));
	cr_expect_eq(sp.pressure_pa, 40000.0);
	/* not adaptive: the operator's mode */
	r.b.index = 2;
	r.abs_mode = HAV_ABS_MANUAL;
	r.sp.mode = HAV_TUNER_MANUAL;
	r.sp.pressure_pa = 700.0;
	push(&r);
	cr_assert(wait_sample(HAV_T_SETPOINT, "dev-t", sp_mode_is, "manual", &sp, sizeof sp, 5));
	cr_expect_eq(sp.pressure_pa, 700.0);
	teardown();
}

Test(publish, spectrum_bands_are_copied)
{
	hav_result r;
	dds_sample_info_t si;
	void *buf[1] = {NULL};
	int got = 0;

	setup();
	result(&r, "dev-s", 0);
	r.n_bands = 3;
	for (int i = 0; i < 3; i++) {
		r.band_fc[i] = 25.0 * pow(2.0, i / 3.0);
		r.band_u[i] = 1.0 + i;
		r.band_w[i] = 0.5 + i;
	}
	r.f_op_hz = 31.0;
	push(&r);
	for (int k = 0; k < 500 && !got; k++) {
		int n = dds_take(f.rd[HAV_T_SPECTRUM], buf, &si, 1, 1);
		if (n > 0) {
			const havtune_Spectrum *sx = buf[0];
			if (si.valid_data && !strcmp(sx->device_id, "dev-s") && sx->bands._length) {
				got = 1;
				cr_expect_eq(sx->bands._length, 3u);
				for (uint32_t i = 0; i < 3 && i < sx->bands._length; i++) {
					cr_expect_eq(sx->bands._buffer[i].fc_hz, r.band_fc[i]);
					cr_expect_eq(sx->bands._buffer[i].unweighted, r.band_u[i]);
					cr_expect_eq(sx->bands._buffer[i].weighted, r.band_w[i]);
				}
				cr_expect_eq(sx->f_op_hz, 31.0);
			}
			dds_return_loan(f.rd[HAV_T_SPECTRUM], buf, n);
		} else {
			usleep(10000);
		}
	}
	cr_assert(got, "no spectrum with bands");
	teardown();
}

Test(publish, status_reports_the_inputs_and_the_engine)
{
	havtune_Status s;

	setup();
	atomic_store(&f.e->res_dropped, 4);
	atomic_store(&f.e->overruns, 9);
	atomic_store(&f.e->slot[2].bad, 5);
	atomic_store(&f.e->slot[7].bad, 6);
	pthread_mutex_lock(&f.in.lock);
	f.in.producers = 2;
	f.in.changed = 1; /* publish now */
	pthread_mutex_unlock(&f.in.lock);
	cr_assert(wait_sample(HAV_T_STATUS, "pubtest-own", NULL, NULL, &s, sizeof s, 5));
	/* the first status may predate the change: take the newest */
	for (int i = 0; i < 100 && s.producers != 2; i++)
		wait_sample(HAV_T_STATUS, "pubtest-own", NULL, NULL, &s, sizeof s, 0.05);
	cr_expect_eq(s.producers, 2u);
	cr_expect_str_eq(s.source, "stream+sim:builtin");
	cr_expect_str_eq(s.devices, "pubtest-own,dev-a");
	cr_expect_eq(s.drops, 11u + 4u, "producers' drops + the result ring's");
	cr_expect_eq(s.rejected, 2u);
	cr_expect_eq(s.bad_frames, 11u, "summed over the slots");
	cr_expect_eq(s.overruns, 9u);
	cr_expect_str_eq(s.rt_mode, "degraded", "no SCHED_FIFO engine here");
	cr_expect(!strncmp(s.version, "havd ", 5), "version %s", s.version);
	cr_expect(s.uptime_s >= 0 && s.uptime_s < 60, "uptime %g", s.uptime_s);
	teardown();
}

Test(publish, set_pressure_and_mode_commands)
{
	havtune_Setpoint sp;

	setup();
	known("dev-a", &sp);
	known("dev-b", &sp);
	command("dev-a", havtune_CMD_SET_PRESSURE, NULL, 1234.0);
	cr_assert(wait_sample(HAV_T_SETPOINT, "dev-a", sp_mode_is, "manual", &sp, sizeof sp, 5),
		  "set pressure: no manual set-point");
	cr_expect_eq(sp.pressure_pa, 1234.0);
	/* out of range and unknown: ignored, nothing published (an unknown kind cannot be sent:
	 * Cyclone's serializer refuses an enum value outside CommandKind) */
	command("dev-a", havtune_CMD_SET_PRESSURE, NULL, 2e7);
	command("dev-a", havtune_CMD_SET_PRESSURE, NULL, NAN);
	command("dev-a", havtune_CMD_SET_MODE, "sideways", 0);
	cr_expect(!wait_sample(HAV_T_SETPOINT, "dev-a", NULL, NULL, &sp, sizeof sp, 0.5),
		  "an ignored command published a set-point (mode %s, %g Pa)", sp.mode,
		  sp.pressure_pa);
	/* dev-b untouched by dev-a's commands */
	cr_expect(!wait_sample(HAV_T_SETPOINT, "dev-b", NULL, NULL, &sp, sizeof sp, 0.1));
	/* a mode for every device ("*"); each set-point keeps its own pressure */
	command("*", havtune_CMD_SET_MODE, "off", 0);
	cr_assert(wait_sample(HAV_T_SETPOINT, "dev-a", sp_mode_is, "off", &sp, sizeof sp, 5));
	cr_expect_eq(sp.pressure_pa, 1234.0);
	cr_assert(wait_sample(HAV_T_SETPOINT, "dev-b", sp_mode_is, "off", &sp, sizeof sp, 5));
	cr_expect_eq(sp.pressure_pa, 1500.0);
	teardown();
}

Test(publish, simulation_pressure_goes_to_its_slot)
{
	havtune_Setpoint sp;
	hav_slot *sl;
	hav_result r;

	setup();
	/* main: a simulated occupant without a tuner in slot 4, generation 17 */
	sl = &f.e->slot[4];
	sl->is_sim = 1;
	snprintf(sl->device_id, sizeof sl->device_id, "sim-1");
	atomic_store(&sl->gen, 17);
	atomic_store(&sl->state, HAV_SLOT_ACTIVE);
	result(&r, "sim-1", 0);
	r.is_sim = 1;
	r.slot = 4;
	r.gen = 17;
	push(&r);
	cr_assert(wait_sample(HAV_T_SETPOINT, "sim-1", NULL, NULL, &sp, sizeof sp, 5));
	command("sim-1", havtune_CMD_SET_PRESSURE, NULL, 800.0);
	cr_assert(wait_sample(HAV_T_SETPOINT, "sim-1", sp_mode_is, "manual", &sp, sizeof sp, 5));
	/* the twin's pressure, addressed to the occupant seen; mode -1: pressure only */
	cr_expect_eq(atomic_load(&sl->cmd_gen), 17u);
	cr_expect_eq(atomic_load(&sl->cmd_mode), -1);
	cr_expect_eq(atomic_load(&sl->cmd_pa), 800.0);
	cr_expect_eq(atomic_load(&sl->cmd_seq) % 2, 0u, "mailbox left mid-write");
	teardown();
}

Test(publish, reset_command_names_the_occupant_and_zeroes_the_journal)
{
	hav_slot *sl;
	hav_result r;
	havtune_Exposure x;
	hav_exposure_state st;
	int32_t today;

	setup();
	today = hav_journal_day((int64_t)time(NULL), f.cfg.rollover_min);
	/* main: stream occupants dev-r (slot 3, generation 23) and dev-other (slot 6, 24) */
	sl = &f.e->slot[3];
	snprintf(sl->device_id, sizeof sl->device_id, "dev-r");
	atomic_store(&sl->gen, 23);
	atomic_store(&sl->state, HAV_SLOT_ACTIVE);
	snprintf(f.e->slot[6].device_id, sizeof f.e->slot[6].device_id, "dev-other");
	atomic_store(&f.e->slot[6].gen, 24);
	atomic_store(&f.e->slot[6].state, HAV_SLOT_ACTIVE);
	result(&r, "dev-r", 0);
	r.slot = 3;
	r.gen = 23;
	push(&r);
	result(&r, "dev-other", 0);
	push(&r);
	cr_assert(wait_sample(HAV_T_EXPOSURE, "dev-r", NULL, NULL, &x, sizeof x, 5));
	/* dev-gone streamed earlier today and has a dose in the journal, but no stream now */
	memset(&st, 0, sizeof st);
	st.n_included = 1000;
	cr_assert_eq(hav_journal_put(f.j, "dev-gone", today, &st, 0.0), 0);
	command("dev-r", havtune_CMD_RESET_EXPOSURE, NULL, 0);
	command("dev-gone", havtune_CMD_RESET_EXPOSURE, NULL, 0);
	/* #12.4: resets of ids the journal never saw take no room in its table */
	for (int i = 0; i < 140; i++) {
		char id[32];
		snprintf(id, sizeof id, "bogus-%d", i);
		command(id, havtune_CMD_RESET_EXPOSURE, NULL, 0);
	}
	/* commands are taken in order: once dev-last is zeroed, the bogus ones were handled */
	st.n_included = 1000;
	cr_assert_eq(hav_journal_put(f.j, "dev-last", today, &st, 0.0), 0);
	command("dev-last", havtune_CMD_RESET_EXPOSURE, NULL, 0);
	for (int i = 0; i < 500; i++) {
		if (hav_journal_lookup(f.j, "dev-last", today, &st) == 0 && st.n_included == 0)
			break;
		usleep(10000);
	}
	cr_assert_eq(st.n_included, 0u, "the last reset was handled");
	for (int i = 0; i < 500 && !atomic_load(&sl->reset_req); i++)
		usleep(10000);
	cr_expect_eq(atomic_load(&sl->reset_req), 23u, "the request names generation 23");
	cr_expect_eq(atomic_load(&f.e->slot[6].reset_req), 0u);
	usleep(200000);
	hav_publisher_stop(f.p);
	cr_assert_eq(hav_journal_lookup(f.j, "dev-r", today, &st), 0);
	cr_expect_eq(st.sum_sq[0], 0.0);
	cr_expect_eq(st.n_included, 0u);
	/* a device without a stream now: its journal entry is zeroed too */
	cr_assert_eq(hav_journal_lookup(f.j, "dev-gone", today, &st), 0);
	cr_expect_eq(st.n_included, 0u);
	cr_expect_eq(hav_journal_lookup(f.j, "bogus-139", today, &st), -ENOENT);
	hav_journal_health h;
	hav_journal_health_get(f.j, &h);
	cr_expect_eq(h.devices, 4u, "dev-r, dev-gone, dev-last, dev-other: none for a bogus id");
	cr_expect_eq(h.alerts, 0u);
	cr_assert_eq(hav_journal_lookup(f.j, "dev-other", today, &st), 0);
	cr_expect_eq(st.n_included, 72000000u, "another device's dose is kept");
	hav_publisher_destroy(f.p);
	f.p = NULL;
	teardown();
}

/* stderr to a file while a test runs (the publisher logs there from its thread) */
static int log_begin(char *path, size_t n)
{
	int saved = dup(2), fd;

	snprintf(path, n, "%s/log", f.dir);
	fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
	cr_assert(fd >= 0 && saved >= 0);
	cr_assert_eq(dup2(fd, 2), 2);
	close(fd);
	return saved;
}

static char *log_end(int saved, const char *path)
{
	static char text[1 << 16];
	FILE *fp;
	size_t n;

	fflush(stderr);
	cr_assert_eq(dup2(saved, 2), 2);
	close(saved);
	fp = fopen(path, "r");
	cr_assert(fp);
	n = fread(text, 1, sizeof text - 1, fp);
	text[n] = 0;
	fclose(fp);
	return text;
}

Test(publish, reset_for_unknown_or_invalid_ids_takes_no_journal_entry)
{
	/* #12.4: 140 resets for ids the daemon never saw filled the 128-entry table, and a real
	 * device's dose was then never journaled. #12.3: ids that are not the syntax were acted
	 * on, journaled and logged verbatim (a newline forged a line). */
	static const char *const invalid[] = {"", "dev ", "a\nforged: dose reset for *",
					      "%s%n", "\xc3\xa9t\xc3\xa9", "x/../y"};
	hav_exposure_state st;
	hav_result r;
	havtune_Exposure x;
	char bogus[32], logpath[128];
	int32_t today, saved;

	setup();
	today = hav_journal_day((int64_t)time(NULL), f.cfg.rollover_min);
	saved = log_begin(logpath, sizeof logpath);
	for (int i = 0; i < 140; i++) {
		snprintf(bogus, sizeof bogus, "bogus-%d", i);
		command(bogus, havtune_CMD_RESET_EXPOSURE, NULL, 0);
	}
	for (size_t i = 0; i < sizeof invalid / sizeof invalid[0]; i++) {
		command(invalid[i], havtune_CMD_RESET_EXPOSURE, NULL, 0);
		command(invalid[i], havtune_CMD_SET_PRESSURE, NULL, 2000.0);
	}
	/* the commands are taken in order: once the last is in, so are the others */
	command("bogus-last", havtune_CMD_RESET_EXPOSURE, NULL, 0);
	usleep(300000);
	/* a real device's dose after all that */
	result(&r, "dev-real", 0);
	push(&r);
	cr_assert(wait_sample(HAV_T_EXPOSURE, "dev-real", NULL, NULL, &x, sizeof x, 5));
	hav_publisher_stop(f.p);
	char *log = log_end(saved, logpath);
	cr_assert_eq(hav_journal_lookup(f.j, "dev-real", today, &st), 0,
		     "the real device's dose has no journal entry");
	cr_expect_eq(st.n_included, 72000000u);
	for (int i = 0; i < 140; i += 13) {
		snprintf(bogus, sizeof bogus, "bogus-%d", i);
		cr_expect_eq(hav_journal_lookup(f.j, bogus, today, &st), -ENOENT,
			     "%s took a journal entry", bogus);
	}
	for (size_t i = 1; i < sizeof invalid / sizeof invalid[0]; i++)
		cr_expect_eq(hav_journal_lookup(f.j, invalid[i], today, &st), -ENOENT,
			     "invalid id %zu took a journal entry", i);
	/* logged escaped, on its own line: no line of the log begins with the forged text */
	cr_expect(strstr(log, "\"a\\nforged: dose reset for *\" is neither"), "log:\n%s", log);
	cr_expect(strstr(log, "\"\\xc3\\xa9t\\xc3\\xa9\""), "log:\n%s", log);
	cr_expect(!strstr(log, "\nforged"), "a forged line in the log:\n%s", log);
	cr_expect(strstr(log, "bogus-7: no such device here"), "log:\n%s", log);
	cr_expect(!strstr(log, "dose reset for %s%n"), "an invalid id was acted on:\n%s", log);
	hav_publisher_destroy(f.p);
	f.p = NULL;
	teardown();
}

Test(publish, every_setpoint_is_within_the_actuator)
{
	/* #12.2: a stream device without a tuner published pressure_pa 1e7 on `set pressure
	 * 1e7`; the simulation's twin was handed it too. */
	hav_actuator_params ap;
	havtune_Setpoint sp;
	hav_slot *sl;
	hav_result r;

	hav_actuator_params_default(&ap);
	setup();
	/* limits that are not a range are refused (and change nothing) */
	cr_expect_eq(hav_publisher_set_limits(f.p, 2, 0.0, 1.0), -EINVAL);
	cr_expect_eq(hav_publisher_set_limits(f.p, 0, -1.0, 1.0), -EINVAL);
	cr_expect_eq(hav_publisher_set_limits(f.p, 0, 5.0, 5.0), -EINVAL);
	cr_expect_eq(hav_publisher_set_limits(f.p, 1, NAN, 1.0), -EINVAL);
	cr_expect_eq(hav_publisher_set_limits(f.p, 1, 0.0, INFINITY), -EINVAL);
	known("dev-a", &sp);
	command("dev-a", havtune_CMD_SET_PRESSURE, NULL, 1e7);
	cr_assert(wait_sample(HAV_T_SETPOINT, "dev-a", sp_mode_is, "manual", &sp, sizeof sp, 5));
	cr_expect_eq(sp.pressure_pa, ap.p_max, "published %g Pa, the actuator stops at %g Pa",
		     sp.pressure_pa, ap.p_max);
	/* a simulated device without a tuner: the twin gets the clamped pressure too */
	sl = &f.e->slot[4];
	sl->is_sim = 1;
	snprintf(sl->device_id, sizeof sl->device_id, "sim-1");
	atomic_store(&sl->gen, 17);
	atomic_store(&sl->state, HAV_SLOT_ACTIVE);
	result(&r, "sim-1", 0);
	r.is_sim = 1;
	r.slot = 4;
	r.gen = 17;
	push(&r);
	cr_assert(wait_sample(HAV_T_SETPOINT, "sim-1", NULL, NULL, &sp, sizeof sp, 5));
	command("sim-1", havtune_CMD_SET_PRESSURE, NULL, 9.5e6);
	cr_assert(wait_sample(HAV_T_SETPOINT, "sim-1", sp_mode_is, "manual", &sp, sizeof sp, 5));
	cr_expect_eq(sp.pressure_pa, ap.p_max);
	cr_expect_eq(atomic_load(&sl->cmd_pa), ap.p_max);
	/* within the range it is taken as it is */
	command("dev-a", havtune_CMD_SET_PRESSURE, NULL, 1234.0);
	cr_assert(wait_sample(HAV_T_SETPOINT, "dev-a", NULL, NULL, &sp, sizeof sp, 5));
	cr_expect_eq(sp.pressure_pa, 1234.0);
	teardown();
}

Test(publish, bad_arguments)
{
	char err[600] = "";
	hav_config c;
	hav_status_in in;
	hav_engine *e;

	need_dds();
	hav_publisher_destroy(NULL);
	hav_config_default(&c);
	snprintf(c.topic_prefix, sizeof c.topic_prefix, "bad prefix!");
	memset(&in, 0, sizeof in);
	pthread_mutex_init(&in.lock, NULL);
	e = hav_engine_create(1.0);
	cr_assert(e);
	cr_expect_null(hav_publisher_create(e, NULL, &in, &c, err, sizeof err));
	cr_expect(strstr(err, "DDS topic bad prefix!exposure"), "message: %s", err);
	cr_expect_eq(hav_publisher_set_limits(NULL, 0, 0.0, 1.0), -EINVAL);
	hav_engine_destroy(e);
	pthread_mutex_destroy(&in.lock);
}
