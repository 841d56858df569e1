// SPDX-License-Identifier: MIT
// Tests of havd's engine (daemon/engine.c): slot generations against reuse, the RT step's
// handling of a producer's bad timestamps and of its measured absorber pressure,
// allocation-free RT step.
//
// The test links havd's library and drives the RT thread's per-slot step (hav_engine_run_slot,
// engine.h) one call at a time, so that every interleaving below is deterministic: the test
// plays the main thread (attach, release), the RT thread (state transitions, the slot step)
// and the publisher (hav_slot_peek, hav_slot_request_reset, hav_slot_command).
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "havtune/producer.h"

#include "config.h"
#include "engine.h"
#include "ingest.h"
#include "scenario.h"
#include "support/alloc_count.h"
#include "support/check.h"

#define FS 1000.0
#define T0 UINT64_C(1000000000000) /* RT clock at the start of every occupancy, ns */
#define SEC UINT64_C(1000000000)

static uint64_t mono_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * SEC + (uint64_t)ts.tv_nsec;
}

/* main: a simulated occupant, as havd.c's manage_sim + slot_prepare make it */
static void occupy_sim(hav_slot *sl, const char *id, uint64_t gen, int with_tuner)
{
	hav_pipeline_config pc;

	cr_assert_eq(atomic_load(&sl->state), HAV_SLOT_FREE);
	sl->is_sim = 1;
	snprintf(sl->device_id, sizeof sl->device_id, "%s", id);
	hav_sim_init(&sl->sim, FS, 10.0, 30.0, gen);
	sl->twin = NULL;
	hav_pipeline_config_default(&pc, FS);
	pc.track = 1;
	sl->pl = hav_pipeline_create(&pc);
	cr_assert(sl->pl);
	sl->spec = NULL;
	sl->tuner = NULL;
	if (with_tuner) {
		hav_scenario sc;
		hav_tuner_params tp;
		hav_scenario_default(&sc);
		hav_tuner_params_default(&tp, &sc.twin.plant, &sc.twin.actuator);
		sl->tuner = hav_tuner_create(&tp);
		cr_assert(sl->tuner);
		memset(&sl->tsp, 0, sizeof sl->tsp);
		sl->ovr_applied = 0;
		sl->abs_mode = HAV_ABS_ADAPTIVE;
		atomic_store(&sl->ovr_mode, HAV_ABS_ADAPTIVE); /* the configured mode */
		atomic_store(&sl->ovr_pa, 0.0);
		atomic_store(&sl->ovr_seq, 1);
	}
	atomic_store(&sl->frames, 0);
	atomic_store(&sl->reset_req, 0);
	atomic_store(&sl->gen, gen);
	atomic_store(&sl->state, HAV_SLOT_READY);
}

/* RT: READY -> ACTIVE */
static void rt_activate(hav_slot *sl)
{
	int st = HAV_SLOT_READY;

	sl->sim.t0_ns = T0;
	cr_assert(atomic_compare_exchange_strong(&sl->state, &st, HAV_SLOT_ACTIVE));
	hav_engine_slot_begin(sl);
}

/* main + RT: ACTIVE -> DETACH -> DETACHED, then main frees the occupant */
static void release(hav_slot *sl)
{
	int st = HAV_SLOT_ACTIVE;

	cr_assert(atomic_compare_exchange_strong(&sl->state, &st, HAV_SLOT_DETACH));
	atomic_store_explicit(&sl->state, HAV_SLOT_DETACHED, memory_order_release);
	hav_pipeline_destroy(sl->pl);
	sl->pl = NULL;
	hav_tuner_destroy(sl->tuner);
	sl->tuner = NULL;
	atomic_store(&sl->state, HAV_SLOT_FREE);
}

/* frames counted by the occupant's exposure (included or excluded since create/reset) */
static uint64_t dose_frames(hav_slot *sl)
{
	hav_exposure_state st;

	hav_exposure_save(hav_pipeline_exposure(sl->pl), &st);
	return st.n_included + st.n_excluded;
}

static void drain(hav_engine *e)
{
	hav_result r;

	while (hav_engine_pop(e, &r))
		;
}

Test(engine, peek_sees_only_a_whole_occupant)
{
	hav_engine *e = hav_engine_create(1.0);
	hav_slot *sl;
	hav_slot_view v;

	cr_assert(e);
	sl = &e->slot[3];
	cr_assert_eq(hav_slot_peek(sl, &v), 0, "FREE");
	occupy_sim(sl, "dev-A", 7, 0);
	cr_assert_eq(hav_slot_peek(sl, &v), 1, "READY");
	cr_assert_eq(v.gen, 7u);
	cr_assert_str_eq(v.device_id, "dev-A");
	cr_assert_eq(v.is_sim, 1);
	cr_assert_eq(v.has_tuner, 0);
	rt_activate(sl);
	cr_assert_eq(hav_slot_peek(sl, &v), 1, "ACTIVE");
	cr_assert_eq(v.state, HAV_SLOT_ACTIVE);
	atomic_store(&sl->state, HAV_SLOT_DETACH);
	cr_assert_eq(hav_slot_peek(sl, &v), 0, "DETACH");
	atomic_store(&sl->state, HAV_SLOT_FAULTED);
	cr_assert_eq(hav_slot_peek(sl, &v), 0, "FAULTED");
	atomic_store(&sl->state, HAV_SLOT_ACTIVE);
	atomic_store(&sl->gen, 0);
	cr_assert_eq(hav_slot_peek(sl, &v), 0, "generation 0 is no occupant");
	atomic_store(&sl->gen, 7);
	release(sl);
	hav_engine_destroy(e);
}

/* The publisher looked at the slot for dev-A and decided to reset it; before its request
 * lands, dev-A detaches and dev-B takes the slot. The old publisher stored reset_req = 1
 * after its check, which zeroed dev-B's dose; the request now names dev-A's generation. */
Test(engine, late_reset_for_the_old_occupant_leaves_the_new_one_alone)
{
	hav_engine *e = hav_engine_create(1.0);
	hav_slot *sl = &e->slot[0];
	hav_slot_view va, vb;

	occupy_sim(sl, "dev-A", 1, 0);
	rt_activate(sl);
	hav_engine_run_slot(e, sl, 0, T0 + SEC);
	cr_assert_eq(hav_slot_peek(sl, &va), 1);
	cr_assert_str_eq(va.device_id, "dev-A");
	release(sl);
	occupy_sim(sl, "dev-B", 2, 0);
	rt_activate(sl);
	hav_engine_run_slot(e, sl, 0, T0 + 2 * SEC);
	cr_assert_eq(dose_frames(sl), 2000u);
	hav_slot_request_reset(sl, va.gen); /* the publisher's late request for dev-A */
	hav_engine_run_slot(e, sl, 0, T0 + 2 * SEC + SEC / 2);
	cr_assert_eq(dose_frames(sl), 2500u, "dev-B's dose was reset by a request for dev-A");
	/* a request for dev-B itself is honoured */
	cr_assert_eq(hav_slot_peek(sl, &vb), 1);
	cr_assert_eq(vb.gen, 2u);
	hav_slot_request_reset(sl, vb.gen);
	hav_engine_run_slot(e, sl, 0, T0 + 3 * SEC);
	cr_assert_eq(dose_frames(sl), 500u, "the reset happens before the next frames");
	drain(e);
	release(sl);
	hav_engine_destroy(e);
}

/* Same for an operator's mode: a `set mode off` meant for dev-A must not switch dev-B's
 * absorber off. */
Test(engine, late_command_for_the_old_occupant_leaves_the_new_one_alone)
{
	hav_engine *e = hav_engine_create(1.0);
	hav_slot *sl = &e->slot[0];
	hav_slot_view va, vb;
	hav_result r;
	int n = 0;

	occupy_sim(sl, "dev-A", 11, 1);
	rt_activate(sl);
	hav_engine_run_slot(e, sl, 0, T0 + SEC / 2);
	cr_assert_eq(hav_slot_peek(sl, &va), 1);
	cr_assert_eq(va.has_tuner, 1);
	drain(e);
	release(sl);
	occupy_sim(sl, "dev-B", 12, 1);
	hav_slot_command(sl, va.gen, HAV_ABS_OFF, 0.0); /* lands while dev-B is READY */
	rt_activate(sl);
	hav_engine_run_slot(e, sl, 0, T0 + SEC / 2);
	while (hav_engine_pop(e, &r)) {
		cr_assert_eq(r.gen, 12u);
		cr_assert_str_eq(r.device_id, "dev-B");
		cr_assert_eq(r.abs_mode, HAV_ABS_ADAPTIVE, "dev-B obeyed a command for dev-A");
		n++;
	}
	cr_assert_eq(n, 5, "0.5 s = 5 spans");
	cr_assert_eq(hav_slot_peek(sl, &vb), 1);
	hav_slot_command(sl, vb.gen, HAV_ABS_MANUAL, 400.0);
	hav_engine_run_slot(e, sl, 0, T0 + SEC);
	while (hav_engine_pop(e, &r))
		cr_assert_eq(r.abs_mode, HAV_ABS_MANUAL, "dev-B's own command");
	release(sl);
	hav_engine_destroy(e);
}

/* Results still in the ring when the slot is reused keep their own occupant. */
Test(engine, results_carry_their_occupant_across_reuse)
{
	hav_engine *e = hav_engine_create(1.0);
	hav_slot *sl = &e->slot[5];
	hav_result r;
	int na = 0, nb = 0;

	occupy_sim(sl, "dev-A", 21, 0);
	rt_activate(sl);
	hav_engine_run_slot(e, sl, 5, T0 + SEC);
	release(sl);
	occupy_sim(sl, "dev-B", 22, 0);
	rt_activate(sl);
	hav_engine_run_slot(e, sl, 5, T0 + SEC);
	while (hav_engine_pop(e, &r)) {
		cr_assert_eq(r.slot, 5u);
		if (r.gen == 21u) {
			cr_assert_str_eq(r.device_id, "dev-A");
			cr_assert_eq(nb, 0, "dev-A's results come first");
			na++;
		} else {
			cr_assert_eq(r.gen, 22u);
			cr_assert_str_eq(r.device_id, "dev-B");
			nb++;
		}
	}
	cr_assert_eq(na, 10);
	cr_assert_eq(nb, 10);
	release(sl);
	hav_engine_destroy(e);
}

/* A reader against a slot being reused as fast as possible: every view it accepts is one
 * occupant's. The device id spells (a hash of) the generation twice, so a copy torn between
 * two occupants shows as a mismatch with the view's gen, or between its two halves. */
struct churn {
	hav_slot *sl;
	_Atomic int stop;
	_Atomic uint64_t gens;
};

static void spell(char *id, uint64_t gen)
{
	/* written one byte at a time, slowly, like any plain copy racing a reader */
	char tmp[64];
	unsigned long long x = (unsigned long long)(gen * UINT64_C(0x9E3779B97F4A7C15));
	snprintf(tmp, sizeof tmp, "g%020llu-%040llu", x, x); /* every digit changes */
	for (size_t i = 0; i < sizeof tmp; i++)
		((volatile char *)id)[i] = tmp[i];
}

static void *churn_main(void *arg)
{
	struct churn *c = arg;
	uint64_t gen = 1;

	while (!atomic_load(&c->stop)) {
		int st = HAV_SLOT_ACTIVE;
		/* main: DETACH; RT: DETACHED; main: rewrite, new gen, READY; RT: ACTIVE */
		atomic_compare_exchange_strong(&c->sl->state, &st, HAV_SLOT_DETACH);
		atomic_store_explicit(&c->sl->state, HAV_SLOT_DETACHED, memory_order_release);
		atomic_store(&c->sl->state, HAV_SLOT_FREE);
		gen++;
		spell(c->sl->device_id, gen);
		((volatile hav_slot *)c->sl)->is_sim = (int)(gen & 1u);
		atomic_store(&c->sl->gen, gen);
		atomic_store(&c->sl->state, HAV_SLOT_READY);
		st = HAV_SLOT_READY;
		atomic_compare_exchange_strong(&c->sl->state, &st, HAV_SLOT_ACTIVE);
		atomic_store(&c->gens, gen);
	}
	return NULL;
}

Test(engine, peek_is_never_torn_by_a_concurrent_reuse)
{
	static hav_slot sl;
	struct churn c = {.sl = &sl};
	pthread_t th;
	uint64_t ok = 0, torn = 0, naive_torn = 0, t_end;
	char want[64];

	spell(sl.device_id, 1);
	sl.is_sim = 1;
	atomic_store(&sl.gen, 1);
	atomic_store(&sl.state, HAV_SLOT_ACTIVE);
	pthread_create(&th, NULL, churn_main, &c);
	t_end = mono_ns() + SEC / 2;
	while (mono_ns() < t_end || ok < 1000) {
		hav_slot_view v;
		char naive[64];
		if (hav_slot_peek(&sl, &v)) {
			ok++;
			spell(want, v.gen);
			if (strcmp(v.device_id, want) || v.is_sim != (int)(v.gen & 1u))
				torn++;
		}
		/* the old publisher's read: state, then the id, no re-check (reported only) */
		if (atomic_load_explicit(&sl.state, memory_order_acquire) == HAV_SLOT_ACTIVE) {
			for (size_t i = 0; i < sizeof naive; i++)
				naive[i] = ((volatile char *)sl.device_id)[i];
			naive[63] = 0;
			if (naive[0] == 'g' && strncmp(naive + 1, naive + 42, 20))
				naive_torn++;
		}
		if (mono_ns() > t_end + 20 * SEC)
			break;
	}
	atomic_store(&c.stop, 1);
	pthread_join(th, NULL);
	cr_log_info("peek: %llu views accepted, %llu torn; a read without the re-check: %llu torn"
		    " (%llu reuses)", (unsigned long long)ok, (unsigned long long)torn,
		    (unsigned long long)naive_torn, (unsigned long long)atomic_load(&c.gens));
	cr_assert_gt(ok, 0u);
	cr_assert_eq(torn, 0u, "%llu of %llu accepted views were torn", (unsigned long long)torn,
		     (unsigned long long)ok);
}

/* A stream over a ring in this process's memory, as hav_ingest_attach would map it. */
struct ring {
	void *mem;
	hav_shm_prod *prod;
	hav_shm_frame *f;
	uint32_t cap;
};

static void ring_open(struct ring *r, hav_ingest_stream *s, uint32_t cap)
{
	size_t size = HAV_SHM_RING_OFFSET + (size_t)cap * sizeof(hav_shm_frame);

	r->mem = aligned_alloc(64, size);
	cr_assert(r->mem);
	memset(r->mem, 0, size);
	r->cap = cap;
	r->prod = (hav_shm_prod *)((char *)r->mem + HAV_SHM_PROD_OFFSET);
	r->f = (hav_shm_frame *)((char *)r->mem + HAV_SHM_RING_OFFSET);
	memset(s, 0, sizeof *s);
	snprintf(s->g.device_id, sizeof s->g.device_id, "dev-T");
	s->g.fs_hz = FS;
	s->g.present = 0x3f;
	s->g.capacity = cap;
	s->sock = -1;
	s->doorbell = -1;
	s->prod = r->prod;
	s->cons = (hav_shm_cons *)((char *)r->mem + HAV_SHM_CONS_OFFSET);
	s->ring = r->f;
	s->mask = cap - 1;
}

/* main + RT: a stream occupant without a tuner over a new ring of 4096 frames, ACTIVE */
static void occupy_stream(hav_slot *sl, struct ring *r, const char *id, uint64_t gen)
{
	hav_pipeline_config pc;

	ring_open(r, &sl->s, 4096);
	sl->is_sim = 0;
	snprintf(sl->device_id, sizeof sl->device_id, "%s", id);
	hav_pipeline_config_default(&pc, FS);
	sl->pl = hav_pipeline_create(&pc);
	cr_assert(sl->pl);
	atomic_store(&sl->gen, gen);
	atomic_store(&sl->state, HAV_SLOT_READY);
	rt_activate(sl);
}

/* the producer: n frames of a 80-Hz sine stamped t0 + k * step (ns) */
static void ring_write(struct ring *r, uint64_t n, uint64_t t0, int64_t step)
{
	uint64_t w = atomic_load(&r->prod->write_idx);

	for (uint64_t k = 0; k < n; k++) {
		hav_shm_frame *f = &r->f[(w + k) & (r->cap - 1)];
		float v = (float)(10.0 * sin(6.283185307179586 * 80.0 * (double)(w + k) / FS));
		f->seq = w + k;
		f->t_ns = (uint64_t)((int64_t)t0 + (int64_t)k * step);
		f->flags = 0;
		for (int c = 0; c < 6; c++)
			f->a[c] = v;
	}
	atomic_store(&r->prod->write_idx, w + n);
}

static void ring_stamp(struct ring *r, uint64_t idx, uint64_t t_ns)
{
	r->f[idx & (r->cap - 1)].t_ns = t_ns;
}

/* frame idx (written, not yet published or read) carries pa with the given extra flags */
static void ring_pressure(struct ring *r, uint64_t idx, float pa, uint32_t flags)
{
	hav_shm_frame *f = &r->f[idx & (r->cap - 1)];

	f->pressure_pa = pa;
	f->flags |= flags;
}

Test(ingest_time, backwards_is_a_fault_after_the_good_frames)
{
	struct ring r;
	hav_ingest_stream s;
	float out[6 * 16];

	ring_open(&r, &s, 256);
	ring_write(&r, 8, 5000, 100);
	ring_stamp(&r, 5, 5250); /* frame 4 is at 5400 */
	cr_assert_eq(hav_ingest_read_at(&s, out, 16, 10 * SEC), -EPROTO);
	cr_assert_eq(s.fault, HAV_INGEST_BAD_TIME);
	cr_assert_eq(s.fault_at, 5u);
	cr_assert_eq(s.fault_t_ns, 5250u);
	cr_assert_eq(s.ridx, 5u, "the frames before the bad one are taken");
	cr_assert_eq(s.last_t_ns, 5400u, "the time published is the last good frame's");
	cr_assert(strstr(hav_ingest_fault_name(s.fault), "t_ns"), "the message names the field");
	free(r.mem);
}

Test(ingest_time, equal_and_zero_stamps_are_accepted)
{
	struct ring r;
	hav_ingest_stream s;
	float out[6 * 16];

	ring_open(&r, &s, 256);
	ring_write(&r, 4, 7000, 0);          /* four frames at the same time */
	ring_write(&r, 2, 0, 0);             /* no time: not checked */
	ring_write(&r, 2, 7000, 10);         /* and on from where the clock was */
	cr_assert_eq(hav_ingest_read_at(&s, out, 16, 10 * SEC), 8);
	cr_assert_eq(s.fault, HAV_INGEST_OK);
	cr_assert_eq(s.last_t_ns, 7010u);
	/* a zero in between does not lower the bar */
	ring_write(&r, 1, 0, 0);
	ring_write(&r, 1, 6999, 0);
	cr_assert_eq(hav_ingest_read_at(&s, out, 16, 10 * SEC), -EPROTO);
	cr_assert_eq(s.fault, HAV_INGEST_BAD_TIME);
	cr_assert_eq(s.fault_at, 9u);
	free(r.mem);
}

Test(ingest_time, far_future_is_a_fault)
{
	struct ring r;
	hav_ingest_stream s;
	float out[6 * 16];
	const uint64_t now = 100 * SEC;

	ring_open(&r, &s, 256);
	ring_write(&r, 1, now + HAV_SHM_T_AHEAD_MAX_NS, 0); /* at the limit: a drifting clock */
	cr_assert_eq(hav_ingest_read_at(&s, out, 16, now), 1);
	ring_write(&r, 1, now + HAV_SHM_T_AHEAD_MAX_NS + 1, 0);
	cr_assert_eq(hav_ingest_read_at(&s, out, 16, now), -EPROTO);
	cr_assert_eq(s.fault, HAV_INGEST_FUTURE_TIME);
	cr_assert_eq(s.fault_at, 1u);
	cr_assert(strstr(hav_ingest_fault_name(s.fault), "t_ns"));
	free(r.mem);
}

Test(ingest_time, realtime_stamps_are_not_monotonic)
{
	struct ring r;
	hav_ingest_stream s;
	float out[6 * 16];
	struct timespec ts;

	clock_gettime(CLOCK_REALTIME, &ts);
	ring_open(&r, &s, 256);
	ring_write(&r, 4, (uint64_t)ts.tv_sec * SEC + (uint64_t)ts.tv_nsec, 1000000);
	cr_assert_eq(hav_ingest_read_at(&s, out, 16, mono_ns()), -EPROTO);
	cr_assert_eq(s.fault, HAV_INGEST_FUTURE_TIME);
	cr_assert_eq(s.fault_at, 0u);
	free(r.mem);
	/* without a clock (hav_ingest_read) only the order is checked */
	ring_open(&r, &s, 256);
	ring_write(&r, 4, (uint64_t)ts.tv_sec * SEC, 1000000);
	cr_assert_eq(hav_ingest_read(&s, out, 16), 4);
	free(r.mem);
}

/* The optional pressure: only with its flag, only finite and within the ABI's range; a bad
 * one is counted and lost, never the frame or the stream (hav_shm_abi.h). */
Test(ingest_pressure, flag_range_and_finiteness)
{
	struct ring r;
	hav_ingest_stream s;
	float out[6 * 16], pa[16];
	static const struct { float pa; uint32_t flags; int ok; } in[] = {
		{123.0f, 0, 0},                     /* no flag: the field means nothing */
		{35000.0f, HAV_SHM_FRAME_PRESSURE, 1},
		{NAN, HAV_SHM_FRAME_PRESSURE, -1},
		{INFINITY, HAV_SHM_FRAME_PRESSURE, -1},
		{HAV_SHM_PRESSURE_MAX, HAV_SHM_FRAME_PRESSURE, 1},
		{1.1e7f, HAV_SHM_FRAME_PRESSURE, -1},
		{HAV_SHM_PRESSURE_MIN, HAV_SHM_FRAME_PRESSURE, 1},
		{-1001.0f, HAV_SHM_FRAME_PRESSURE, -1},
		{-INFINITY, HAV_SHM_FRAME_PRESSURE, -1},
		{500.0f, HAV_SHM_FRAME_PRESSURE | HAV_SHM_FRAME_FAULT, 1}, /* the accelerations' fault */
		{0.0f, 0, 0},                       /* an old producer's frame */
	};
	const size_t n = sizeof in / sizeof in[0];

	ring_open(&r, &s, 256);
	ring_write(&r, n, 5000, 100);
	atomic_store(&r.prod->write_idx, 0); /* amend the frames before they are published */
	for (size_t k = 0; k < n; k++)
		ring_pressure(&r, k, in[k].pa, in[k].flags);
	atomic_store(&r.prod->write_idx, n);
	for (size_t k = 0; k < 16; k++)
		pa[k] = -7.0f;
	cr_assert_eq(hav_ingest_read_p(&s, out, pa, 16, 10 * SEC), (ssize_t)n);
	cr_assert_eq(s.fault, HAV_INGEST_OK, "a bad pressure is not a protocol violation");
	for (size_t k = 0; k < n; k++) {
		if (in[k].ok > 0)
			cr_assert_eq(pa[k], in[k].pa, "frame %zu: %g", k, (double)pa[k]);
		else
			cr_assert(isnan(pa[k]), "frame %zu: %g is not NaN", k, (double)pa[k]);
	}
	cr_assert_eq(pa[n], -7.0f, "written beyond the frames read");
	cr_assert_eq(s.bad_pressure, 5u);
	cr_assert_eq(s.nonfinite, 6u, "only the FAULT frame's accelerations");
	cr_assert_eq(s.bad_frames, 6u, "five bad pressures and one FAULT frame, once each");
	cr_assert(isnan(out[6 * 9]) && isfinite(out[6 * 10]));
	/* without a pressure buffer the frames are the same and a bad pressure still counts */
	ring_write(&r, 2, 7000, 100);
	atomic_store(&r.prod->write_idx, n);
	ring_pressure(&r, n, 2e7f, HAV_SHM_FRAME_PRESSURE);
	ring_pressure(&r, n + 1, 300.0f, HAV_SHM_FRAME_PRESSURE);
	atomic_store(&r.prod->write_idx, n + 2);
	cr_assert_eq(hav_ingest_read(&s, out, 16), 2);
	cr_assert_eq(s.bad_pressure, 6u);
	cr_assert_eq(s.bad_frames, 7u);
	free(r.mem);
}

/* havd's side of one attach, on a thread: the producer's attach waits for the reply */
struct pserver {
	char dir[64], path[128], err[256];
	int lfd, rc;
	pthread_t th;
	hav_ingest_stream s;
};

static void *pserver_main(void *arg)
{
	struct pserver *sv = arg;
	struct pollfd pf = {.fd = sv->lfd, .events = POLLIN};
	int conn;

	poll(&pf, 1, 3000);
	conn = accept4(sv->lfd, NULL, NULL, SOCK_CLOEXEC);
	/* the attach never blocks (-EAGAIN until the hello is there): wait for it, as havd's
	 * lobby does */
	if (conn >= 0) {
		pf = (struct pollfd){.fd = conn, .events = POLLIN};
		poll(&pf, 1, 3000);
	}
	sv->rc = conn < 0 ? -errno : hav_ingest_attach(conn, &sv->s, sv->err, sizeof sv->err);
	if (conn >= 0)
		hav_ingest_reply(conn, sv->rc, 0, sv->rc ? sv->err : "attached", -1);
	if (conn >= 0 && sv->rc < 0)
		close(conn);
	return NULL;
}

/* The producer library writes the pressure and its flag per frame; the old call never sets
 * the flag, even when asked to, and leaves the field 0 as older producers did. */
Test(producer, write_p_flags_each_frame_and_write_never_does)
{
	struct pserver sv;
	hav_producer_config c;
	hav_producer *p;
	float fr[6 * 4] = {0}, pa[4] = {NAN, 1234.5f, 2e7f, NAN}, out[6 * 8], got[8];
	const hav_shm_frame *ring;
	char err[256];

	memset(&sv, 0, sizeof sv);
	snprintf(sv.dir, sizeof sv.dir, "/tmp/havpres.XXXXXX");
	cr_assert(mkdtemp(sv.dir));
	snprintf(sv.path, sizeof sv.path, "%s/producer.sock", sv.dir);
	sv.lfd = hav_ingest_listen(sv.path, 0660, sv.err, sizeof sv.err);
	cr_assert(sv.lfd >= 0, "%s", sv.err);
	pthread_create(&sv.th, NULL, pserver_main, &sv);
	hav_producer_config_default(&c, "dev-W", 10000.0);
	c.socket_path = sv.path;
	c.capacity = 256;
	p = hav_producer_attach(&c, err, sizeof err);
	pthread_join(sv.th, NULL);
	cr_assert(p, "%s", err);
	cr_assert_eq(sv.rc, 0, "%s", sv.err);
	cr_assert_eq(hav_producer_write_p(NULL, fr, NULL, pa, 1, 0), -EINVAL);
	cr_assert_eq(hav_producer_write_p(p, NULL, NULL, pa, 1, 0), -EINVAL);
	cr_assert_eq(hav_producer_write_p(p, NULL, NULL, NULL, 0, 0), 0);
	cr_assert_eq(hav_producer_write_p(p, fr, NULL, pa, 4, 0), 4);
	cr_assert_eq(hav_producer_write_p(p, fr, NULL, NULL, 2, HAV_SHM_FRAME_GAP), 2);
	cr_assert_eq(hav_producer_write(p, fr, NULL, 2, HAV_SHM_FRAME_PRESSURE), 2);
	ring = (const hav_shm_frame *)((char *)hav_producer_shm(p, NULL) + HAV_SHM_RING_OFFSET);
	for (int k = 0; k < 8; k++) {
		int with = k == 1 || k == 2;
		cr_assert_eq(!!(ring[k].flags & HAV_SHM_FRAME_PRESSURE), with, "frame %d", k);
		cr_assert_eq(ring[k].pressure_pa, with ? pa[k] : 0.0f, "frame %d", k);
	}
	cr_assert_eq(ring[4].flags, (uint32_t)HAV_SHM_FRAME_GAP, "the caller's flags are kept");
	cr_assert_eq(hav_ingest_read_p(&sv.s, out, got, 8, 0), 8);
	cr_assert_eq(got[1], 1234.5f);
	cr_assert(isnan(got[0]) && isnan(got[2]) && isnan(got[3]) && isnan(got[7]));
	cr_assert_eq(sv.s.bad_pressure, 1u, "2e7 Pa is beyond the ABI's range");
	hav_producer_detach(p);
	hav_ingest_close(&sv.s);
	close(sv.lfd);
	unlink(sv.path);
	rmdir(sv.dir);
}

/* The tuner's pressure of a span is the last valid one among the span's frames, whichever
 * read (and chunk) they came in; NaN when the span had none. */
Test(engine, span_pressure_is_the_last_valid_one_of_the_span)
{
	hav_slot *sl = calloc(1, sizeof *sl);
	float p[250];
	double out[HAV_ENGINE_BLOCKS];

	cr_assert(sl);
	hav_engine_slot_begin(sl);
	for (int k = 0; k < 250; k++)
		p[k] = NAN;
	p[10] = 1.0f;
	p[50] = 2.0f;   /* span 0: frames 0..99, last valid 2 */
	p[220] = 3.0f;  /* span 2 (frames 200..299) begins here */
	cr_assert_eq(hav_engine_span_pressures(sl, p, 250, 100, out, HAV_ENGINE_BLOCKS), 2u);
	cr_assert_eq(out[0], 2.0);
	cr_assert(isnan(out[1]), "span 1 had no pressure: %g", out[1]);
	/* the rest of span 2 comes in the next read: 3 from the previous one stands */
	cr_assert_eq(hav_engine_span_pressures(sl, p + 100, 50, 100, out, HAV_ENGINE_BLOCKS), 1u);
	cr_assert_eq(out[0], 3.0);
	/* nothing in span 3 (and a wrong max: spans beyond it are still counted) */
	cr_assert_eq(hav_engine_span_pressures(sl, p + 100, 100, 100, out, 0), 0u);
	cr_assert_eq(hav_engine_span_pressures(sl, p + 100, 100, 100, out, HAV_ENGINE_BLOCKS), 1u);
	cr_assert(isnan(out[0]));
	/* a new occupancy forgets the partial span of the last one */
	cr_assert_eq(hav_engine_span_pressures(sl, p, 60, 100, out, HAV_ENGINE_BLOCKS), 0u);
	hav_engine_slot_begin(sl);
	cr_assert_eq(hav_engine_span_pressures(sl, p + 100, 100, 100, out, HAV_ENGINE_BLOCKS), 1u);
	cr_assert(isnan(out[0]), "the last occupant's pressure leaked: %g", out[0]);
	free(sl);
}

/* A stream slot with a tuner fed 3 s of frames carrying pa (NaN: no pressure flag). The
 * sine gives the tracker nothing, so the tuner stays stiff and commands the switch-off
 * pressure (40 kPa): a measured pressure far from it is an actuator fault. */
static void run_stream_pressure(float pa, hav_tuner_setpoint *sp, hav_tuner_stats *ts,
				uint64_t *bad)
{
	hav_engine *e = hav_engine_create(1.0);
	hav_slot *sl = &e->slot[3];
	hav_pipeline_config pc;
	hav_scenario sc;
	hav_tuner_params tp;
	struct ring r;
	long a0;

	cr_assert(e);
	ring_open(&r, &sl->s, 4096);
	sl->is_sim = 0;
	snprintf(sl->device_id, sizeof sl->device_id, "dev-P");
	hav_pipeline_config_default(&pc, FS);
	pc.track = 1;
	sl->pl = hav_pipeline_create(&pc);
	cr_assert(sl->pl);
	hav_scenario_default(&sc);
	hav_tuner_params_default(&tp, &sc.twin.plant, &sc.twin.actuator);
	sl->tuner = hav_tuner_create(&tp);
	cr_assert(sl->tuner);
	memset(&sl->tsp, 0, sizeof sl->tsp);
	sl->ovr_applied = 0;
	sl->abs_mode = HAV_ABS_ADAPTIVE;
	atomic_store(&sl->ovr_mode, HAV_ABS_ADAPTIVE);
	atomic_store(&sl->ovr_seq, 1);
	atomic_store(&sl->gen, 51);
	atomic_store(&sl->state, HAV_SLOT_READY);
	rt_activate(sl);
	const uint64_t t0 = mono_ns() - 10 * SEC;
	a0 = hav_test_alloc_count();
	for (int i = 0; i < 30; i++) {
		uint64_t w = atomic_load(&r.prod->write_idx);
		ring_write(&r, 100, t0 + w * UINT64_C(1000000), 1000000);
		if (!isnan(pa)) {
			atomic_store(&r.prod->write_idx, w);
			/* one reading per 25 frames, as a slower pressure sensor would give */
			for (uint64_t k = 0; k < 100; k += 25)
				ring_pressure(&r, w + k, pa, HAV_SHM_FRAME_PRESSURE);
			atomic_store(&r.prod->write_idx, w + 100);
		}
		hav_engine_run_slot(e, sl, 3, mono_ns());
		drain(e);
	}
	cr_assert_eq(hav_test_alloc_count(), a0, "the RT step allocated");
	cr_assert_eq(atomic_load(&sl->state), HAV_SLOT_ACTIVE, "the stream was faulted");
	cr_assert_eq(atomic_load(&sl->frames), 3000u);
	*sp = sl->tsp;
	hav_tuner_stats_get(sl->tuner, ts);
	*bad = atomic_load(&sl->bad);
	hav_tuner_destroy(sl->tuner);
	hav_pipeline_destroy(sl->pl);
	free(r.mem);
	hav_engine_destroy(e);
}

Test(engine, stream_pressure_reaches_the_tuner)
{
	hav_tuner_setpoint sp;
	hav_tuner_stats ts;
	uint64_t bad;

	/* no pressure: modelled from the commands, nothing to watch */
	run_stream_pressure(NAN, &sp, &ts, &bad);
	cr_assert_neq(sp.mode, HAV_TUNER_FAULT);
	cr_assert_eq(ts.actuator_faults, 0u);
	cr_assert_eq(bad, 0u);
	cr_assert_eq(sp.pressure_pa, 40000.0, "stiff: %g", sp.pressure_pa);
	/* measured where commanded: no fault */
	run_stream_pressure(40000.0f, &sp, &ts, &bad);
	cr_assert_neq(sp.mode, HAV_TUNER_FAULT);
	cr_assert_eq(ts.actuator_faults, 0u);
	/* the valve does not follow: FAULT (latched) after act_fault_s (1 s) */
	run_stream_pressure(0.0f, &sp, &ts, &bad);
	cr_assert_eq(sp.mode, HAV_TUNER_FAULT, "mode %d", sp.mode);
	cr_assert_eq(ts.actuator_faults, 1u);
	cr_assert_eq(bad, 0u);
	/* a pressure havd cannot trust never reaches the tuner; it is counted as a bad sample */
	run_stream_pressure(2e7f, &sp, &ts, &bad);
	cr_assert_neq(sp.mode, HAV_TUNER_FAULT);
	cr_assert_eq(ts.actuator_faults, 0u);
	cr_assert_eq(bad, 120u, "30 reads x 4 readings");
}

/* The RT step on a stream whose clock jumps back: the frames before it count (whole spans
 * and the partial last one), the slot is FAULTED for the main thread to release. The old
 * step published the bad time as sample_t_ns and carried on. */
Test(engine, backwards_time_faults_the_stream_and_keeps_its_dose)
{
	hav_engine *e = hav_engine_create(1.0);
	hav_slot *sl = &e->slot[2];
	hav_result res;
	struct ring r;
	uint64_t t0 = mono_ns(), last_t = 0, n = 0;
	hav_exposure_state st;

	memset(&st, 0, sizeof st); /* read only after a result set it (n == 13 below) */

	occupy_stream(sl, &r, "dev-T", 31);
	ring_write(&r, 1000, t0 - 2 * SEC, 1000000); /* 1 s of good frames */
	hav_engine_run_slot(e, sl, 2, mono_ns());
	cr_assert_eq(atomic_load(&sl->state), HAV_SLOT_ACTIVE);
	ring_write(&r, 250, t0 - SEC, 1000000);      /* 0.25 s more */
	ring_write(&r, 100, t0 - 3 * SEC, 1000000);  /* then the clock jumps 2 s back */
	hav_engine_run_slot(e, sl, 2, mono_ns());
	cr_assert_eq(atomic_load(&sl->state), HAV_SLOT_FAULTED);
	cr_assert_eq(sl->s.fault, HAV_INGEST_BAD_TIME);
	cr_assert_eq(sl->s.fault_at, 1250u);
	int finals = 0;
	while (hav_engine_pop(e, &res)) {
		cr_assert_str_eq(res.device_id, "dev-T");
		cr_assert_geq(res.t_last_ns, last_t, "sample_t_ns went backwards");
		last_t = res.t_last_ns;
		st = res.st;
		if (res.kind == HAV_RESULT_FINAL) {
			finals++; /* the end of the stream, after its spans */
			continue;
		}
		cr_assert_eq(finals, 0, "a span after the stream's end");
		n++;
	}
	cr_assert_eq(n, 13u, "12 spans and the partial 13th");
	cr_assert_eq(finals, 1, "one end-of-stream result (the operator's session ends there)");
	cr_assert_eq(st.n_included + st.n_excluded, 1250u, "the last result has the whole dose");
	cr_assert_eq(last_t, t0 - SEC + 249 * UINT64_C(1000000));
	hav_pipeline_destroy(sl->pl);
	free(r.mem);
	hav_engine_destroy(e);
}

Test(engine, rt_step_allocates_nothing)
{
	hav_engine *e = hav_engine_create(1.0);
	hav_slot *sl = &e->slot[0], *st = &e->slot[1];
	hav_pipeline_config pc;
	hav_slot_view v;
	struct ring r;
	long a0;

	occupy_sim(sl, "dev-A", 41, 0);
	rt_activate(sl);
	ring_open(&r, &st->s, 4096);
	hav_pipeline_config_default(&pc, FS);
	st->pl = hav_pipeline_create(&pc);
	cr_assert(st->pl);
	atomic_store(&st->gen, 42);
	atomic_store(&st->state, HAV_SLOT_READY);
	rt_activate(st);
	cr_assert_eq(hav_slot_peek(sl, &v), 1);
	a0 = hav_test_alloc_count();
	hav_slot_request_reset(sl, v.gen);
	hav_slot_command(sl, v.gen, -1, 300.0);
	hav_engine_run_slot(e, sl, 0, T0 + SEC);
	ring_write(&r, 1000, mono_ns() - SEC, 1000000);
	hav_engine_run_slot(e, st, 1, mono_ns());
	ring_write(&r, 10, 1, 0); /* backwards: the fault path too */
	hav_engine_run_slot(e, st, 1, mono_ns());
	cr_assert_eq(hav_test_alloc_count(), a0, "the RT step allocated");
	cr_assert_eq(atomic_load(&st->state), HAV_SLOT_FAULTED);
	drain(e);
	release(sl);
	hav_pipeline_destroy(st->pl);
	free(r.mem);
	hav_engine_destroy(e);
}

/* The stream's instrument (its geometry, from the header at attach) rides on every result
 * for the publisher, as the calibration does; a simulated occupant of the same slot has none
 * ("", 0, unknown), not the last stream's. */
Test(engine, results_carry_the_streams_instrument)
{
	hav_engine *e = hav_engine_create(1.0);
	hav_slot *sl = &e->slot[4];
	hav_result res;
	struct ring r;
	int n = 0;

	cr_assert(e);
	occupy_stream(sl, &r, "dev-I", 41);
	/* as hav_ingest_attach copies it from the header */
	snprintf(sl->s.g.sensor_model, sizeof sl->s.g.sensor_model, "PCB 356A45");
	sl->s.g.sensitivity_mv[0] = 10.2f;
	sl->s.g.sensitivity_mv[1] = 10.4f;
	sl->s.g.sensitivity_mv[2] = 0.0f;
	sl->s.g.mounting = HAV_SHM_MOUNT_ADAPTOR;
	ring_write(&r, 300, mono_ns() - SEC, 1000000);
	hav_engine_run_slot(e, sl, 4, mono_ns());
	while (hav_engine_pop(e, &res)) {
		cr_assert_str_eq(res.sensor_model, "PCB 356A45");
		cr_assert_eq(res.sensitivity_mv[0], 10.2f);
		cr_assert_eq(res.sensitivity_mv[1], 10.4f);
		cr_assert_eq(res.sensitivity_mv[2], 0.0f);
		cr_assert_eq(res.mounting, (uint32_t)HAV_SHM_MOUNT_ADAPTOR);
		n++;
	}
	cr_assert_gt(n, 0);
	release(sl);
	free(r.mem);
	/* the slot's stream geometry is left as it was: the twin must not report it */
	occupy_sim(sl, "dev-S", 42, 0);
	rt_activate(sl);
	hav_engine_run_slot(e, sl, 4, T0 + SEC);
	n = 0;
	while (hav_engine_pop(e, &res)) {
		cr_assert_str_eq(res.sensor_model, "");
		cr_assert_eq(res.sensitivity_mv[0], 0.0f);
		cr_assert_eq(res.mounting, (uint32_t)HAV_SHM_MOUNT_UNKNOWN);
		n++;
	}
	cr_assert_gt(n, 0);
	release(sl);
	hav_engine_destroy(e);
}
