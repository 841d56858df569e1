// SPDX-License-Identifier: MIT
// Tests of havd's engine (daemon/engine.c): slot generations against reuse, the RT step's
// handling of a producer's bad timestamps, allocation-free RT step.
//
// The engine and the ingest are compiled into this test (the Makefile gives daemon/ and its
// library only to the tests it lists), so that the RT thread's per-slot step (hav_run_slot)
// can be driven one call at a time and every interleaving below is deterministic: the test
// plays the main thread (attach, release), the RT thread (state transitions, hav_run_slot)
// and the publisher (hav_slot_peek, hav_slot_request_reset, hav_slot_command).
#include "../daemon/engine.c"
#include "../daemon/ingest.c"

#include <stdio.h>

#include <criterion/criterion.h>

#include "scenario.h"
#include "support/alloc_count.h"
#include "support/check.h"

#define FS 1000.0
#define T0 UINT64_C(1000000000000) /* RT clock at the start of every occupancy, ns */
#define SEC UINT64_C(1000000000)

/* main: a simulated occupant, as havd.c's hav_manage_sim + hav_slot_prepare make it */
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
	hav_run_slot(e, sl, 0, T0 + SEC);
	cr_assert_eq(hav_slot_peek(sl, &va), 1);
	cr_assert_str_eq(va.device_id, "dev-A");
	release(sl);
	occupy_sim(sl, "dev-B", 2, 0);
	rt_activate(sl);
	hav_run_slot(e, sl, 0, T0 + 2 * SEC);
	cr_assert_eq(dose_frames(sl), 2000u);
	hav_slot_request_reset(sl, va.gen); /* the publisher's late request for dev-A */
	hav_run_slot(e, sl, 0, T0 + 2 * SEC + SEC / 2);
	cr_assert_eq(dose_frames(sl), 2500u, "dev-B's dose was reset by a request for dev-A");
	/* a request for dev-B itself is honoured */
	cr_assert_eq(hav_slot_peek(sl, &vb), 1);
	cr_assert_eq(vb.gen, 2u);
	hav_slot_request_reset(sl, vb.gen);
	hav_run_slot(e, sl, 0, T0 + 3 * SEC);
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
	hav_run_slot(e, sl, 0, T0 + SEC / 2);
	cr_assert_eq(hav_slot_peek(sl, &va), 1);
	cr_assert_eq(va.has_tuner, 1);
	drain(e);
	release(sl);
	occupy_sim(sl, "dev-B", 12, 1);
	hav_slot_command(sl, va.gen, HAV_ABS_OFF, 0.0); /* lands while dev-B is READY */
	rt_activate(sl);
	hav_run_slot(e, sl, 0, T0 + SEC / 2);
	while (hav_engine_pop(e, &r)) {
		cr_assert_eq(r.gen, 12u);
		cr_assert_str_eq(r.device_id, "dev-B");
		cr_assert_eq(r.abs_mode, HAV_ABS_ADAPTIVE, "dev-B obeyed a command for dev-A");
		n++;
	}
	cr_assert_eq(n, 5, "0.5 s = 5 spans");
	cr_assert_eq(hav_slot_peek(sl, &vb), 1);
	hav_slot_command(sl, vb.gen, HAV_ABS_MANUAL, 400.0);
	hav_run_slot(e, sl, 0, T0 + SEC);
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
	hav_run_slot(e, sl, 5, T0 + SEC);
	release(sl);
	occupy_sim(sl, "dev-B", 22, 0);
	rt_activate(sl);
	hav_run_slot(e, sl, 5, T0 + SEC);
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

Test(engine, peek_is_never_torn_by_a_concurrent_reuse, .timeout = 30)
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
	t_end = hav_mono_ns() + SEC / 2;
	while (hav_mono_ns() < t_end || ok < 1000) {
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
		if (hav_mono_ns() > t_end + 20 * SEC)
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
