// SPDX-License-Identifier: MIT
// havd real-time engine (see engine.h). The RT loop below must stay real-time safe: no
// allocation, no logging, no locks shared with other threads, no DDS.
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "config.h"
#include "engine.h"

static pthread_t eng_rt_thread;

static uint64_t eng_mono_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
}

void hav_sim_init(hav_sim *s, double fs_hz, double amplitude, double f_op_hz, uint64_t seed)
{
	memset(s, 0, sizeof *s);
	s->fs_hz = fs_hz;
	s->amplitude = amplitude;
	s->f_op_hz = f_op_hz;
	s->rng = seed | 1u;
	s->since_impact = 1.0;
}

static double eng_sim_noise(hav_sim *s)
{
	/* xorshift64*: deterministic, no library state */
	s->rng ^= s->rng >> 12;
	s->rng ^= s->rng << 25;
	s->rng ^= s->rng >> 27;
	return (double)((s->rng * UINT64_C(2685821657736338717)) >> 11) * (1.0 / 9007199254740992.0) -
	       0.5;
}

/*
 * The fallback simulation (used until the digital twin lands): a percussive drill as a train of
 * impacts at f_op, each ringing the tool at 180 Hz (body) and 90 Hz (handle, through the
 * isolator) with a 6-ms decay, plus the f_op fundamental and a little broadband noise. The
 * handle sees about a third of the body's acceleration.
 */
void hav_sim_generate(hav_sim *s, float *frames, size_t n)
{
	const double dt = 1.0 / s->fs_hz, two_pi = 6.283185307179586;

	for (size_t k = 0; k < n; k++) {
		double t = (double)s->n * dt, env, ring_b, ring_h, fund;

		s->phase += s->f_op_hz * dt;
		s->since_impact += dt;
		if (s->phase >= 1.0) {
			s->phase -= 1.0;
			s->since_impact = 0.0;
		}
		env = exp(-s->since_impact / 0.006);
		ring_b = env * sin(two_pi * 180.0 * s->since_impact);
		ring_h = env * sin(two_pi * 90.0 * s->since_impact);
		fund = sin(two_pi * s->f_op_hz * t);
		float *f = frames + HAV_CH_COUNT * k;
		double a = s->amplitude;
		f[HAV_CH_X] = (float)(a * (0.9 * ring_h + 0.25 * fund) + 0.02 * a * eng_sim_noise(s));
		f[HAV_CH_Y] = (float)(a * (0.4 * ring_h + 0.10 * fund) + 0.02 * a * eng_sim_noise(s));
		f[HAV_CH_Z] = (float)(a * (0.6 * ring_h + 0.15 * fund) + 0.02 * a * eng_sim_noise(s));
		f[HAV_CH_BODY_X] = (float)(3.0 * a * (0.9 * ring_b + 0.3 * fund));
		f[HAV_CH_BODY_Y] = (float)(3.0 * a * (0.3 * ring_b + 0.1 * fund));
		f[HAV_CH_BODY_Z] = (float)(3.0 * a * (0.5 * ring_b + 0.2 * fund));
		s->n++;
	}
}

hav_engine *hav_engine_create(double period_ms)
{
	hav_engine *e;

	if (!(period_ms >= 0.2 && period_ms <= 20.0)) {
		errno = EINVAL;
		return NULL;
	}
	e = calloc(1, sizeof *e);
	if (!e)
		return NULL;
	e->period_ms = period_ms;
	e->wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
	if (e->wake_fd < 0) {
		int err = errno;
		free(e);
		errno = err;
		return NULL;
	}
	for (int i = 0; i < HAV_ENGINE_SLOTS; i++) {
		e->slot[i].s.sock = -1;
		e->slot[i].s.doorbell = -1;
	}
	return e;
}

static int eng_push(hav_engine *e, hav_slot *sl, uint32_t idx, const hav_pipeline_block *b,
		    uint64_t t_last_ns, uint64_t now, uint32_t kind)
{
	uint64_t head = atomic_load_explicit(&e->res_head, memory_order_relaxed);
	uint64_t tail = atomic_load_explicit(&e->res_tail, memory_order_acquire);
	hav_result *r;

	if (head - tail >= HAV_RESULT_RING) {
		atomic_fetch_add_explicit(&e->res_dropped, 1, memory_order_relaxed);
		return 0;
	}
	r = &e->res[head & (HAV_RESULT_RING - 1)];
	memcpy(r->device_id, sl->device_id, sizeof r->device_id);
	memcpy(r->operator_id, sl->operator_id, sizeof r->operator_id);
	/* the stream's as its producer reported it at attach; the simulation has none */
	r->calib_time_s = sl->is_sim ? 0 : sl->s.g.calib_time_s;
	r->calib_deviation_pct = sl->is_sim ? NAN : sl->s.g.calib_deviation_pct;
	if (sl->is_sim) {
		memset(r->sensor_model, 0, sizeof r->sensor_model);
		memset(r->sensitivity_mv, 0, sizeof r->sensitivity_mv);
		r->mounting = HAV_SHM_MOUNT_UNKNOWN;
	} else {
		memcpy(r->sensor_model, sl->s.g.sensor_model, sizeof r->sensor_model);
		memcpy(r->sensitivity_mv, sl->s.g.sensitivity_mv, sizeof r->sensitivity_mv);
		r->mounting = sl->s.g.mounting;
	}
	r->slot = idx;
	r->is_sim = (uint32_t)sl->is_sim;
	r->gen = atomic_load_explicit(&sl->gen, memory_order_relaxed);
	r->kind = kind;
	if (b)
		r->b = *b;
	else
		memset(&r->b, 0, sizeof r->b);
	r->has_tuner = sl->tuner != NULL;
	if (sl->tuner) {
		hav_tuner_stats ts;
		r->abs_mode = sl->abs_mode;
		r->sp = sl->tsp;
		hav_tuner_stats_get(sl->tuner, &ts);
		r->switch_ons = ts.switch_ons;
		hav_tuner_state_save(sl->tuner, r->tstate, sizeof r->tstate);
	}
	hav_exposure_save(hav_pipeline_exposure(sl->pl), &r->st);
	r->fs_hz = hav_pipeline_config_get(sl->pl)->fs_hz;
	r->flags_seen = hav_pipeline_flags_seen(sl->pl);
	r->t_last_ns = t_last_ns;
	r->t_done_ns = now;
	r->f_op_true_hz = sl->twin ? sl->f_op_true_hz : NAN;
	r->f_op_hz = b && b->f_op_valid ? b->f_op_hz : NAN;
	r->n_bands = 0;
	if (sl->bands_fresh) {
		r->n_bands = sl->n_bands;
		memcpy(r->band_fc, sl->band_fc, sizeof r->band_fc);
		memcpy(r->band_u, sl->band_u, sizeof r->band_u);
		memcpy(r->band_w, sl->band_w, sizeof r->band_w);
		sl->bands_fresh = 0;
	}
	atomic_store_explicit(&e->res_head, head + 1, memory_order_release);
	return 1;
}

int hav_engine_pop(hav_engine *e, hav_result *out)
{
	uint64_t tail = atomic_load_explicit(&e->res_tail, memory_order_relaxed);
	uint64_t head = atomic_load_explicit(&e->res_head, memory_order_acquire);

	if (tail == head)
		return 0;
	*out = e->res[tail & (HAV_RESULT_RING - 1)];
	atomic_store_explicit(&e->res_tail, tail + 1, memory_order_release);
	return 1;
}

int hav_slot_peek(hav_slot *sl, hav_slot_view *v)
{
	uint64_t g1 = atomic_load_explicit(&sl->gen, memory_order_acquire), g2;
	int st = atomic_load_explicit(&sl->state, memory_order_acquire);

	if (st != HAV_SLOT_READY && st != HAV_SLOT_ACTIVE)
		return 0;
	/* The fields are plain: the main thread rewrites them only after the RT thread has
	 * ended the occupancy, and a reuse shows in state or gen below (engine.h). */
	v->is_sim = sl->is_sim;
	v->has_tuner = sl->tuner != NULL;
	memcpy(v->device_id, sl->device_id, sizeof v->device_id);
	atomic_thread_fence(memory_order_acquire);
	st = atomic_load_explicit(&sl->state, memory_order_acquire);
	g2 = atomic_load_explicit(&sl->gen, memory_order_acquire);
	if ((st != HAV_SLOT_READY && st != HAV_SLOT_ACTIVE) || g1 != g2 || !g1)
		return 0;
	v->device_id[sizeof v->device_id - 1] = 0;
	v->gen = g1;
	v->state = st;
	return 1;
}

void hav_slot_request_reset(hav_slot *sl, uint64_t gen)
{
	atomic_store_explicit(&sl->reset_req, gen, memory_order_release);
}

void hav_slot_command(hav_slot *sl, uint64_t gen, int mode, double pa)
{
	uint64_t s = atomic_load_explicit(&sl->cmd_seq, memory_order_relaxed);

	/* seqlock write: odd while the fields change (the RT thread then waits a span) */
	atomic_store_explicit(&sl->cmd_seq, s + 1, memory_order_relaxed);
	atomic_thread_fence(memory_order_release);
	atomic_store_explicit(&sl->cmd_gen, gen, memory_order_relaxed);
	atomic_store_explicit(&sl->cmd_mode, mode, memory_order_relaxed);
	atomic_store_explicit(&sl->cmd_pa, pa, memory_order_relaxed);
	atomic_store_explicit(&sl->cmd_seq, s + 2, memory_order_release);
}

/* The publisher's mailbox: 1 with its command when a new, complete one is there for this
 * occupant. One being written is taken at the next span; one for an earlier occupant of the
 * slot (it was reused after the publisher looked) is dropped. */
static int eng_take_command(hav_slot *sl, int *mode, double *pa)
{
	uint64_t s = atomic_load_explicit(&sl->cmd_seq, memory_order_acquire), g;

	if (s == sl->cmd_applied || (s & 1u))
		return 0;
	g = atomic_load_explicit(&sl->cmd_gen, memory_order_relaxed);
	*mode = atomic_load_explicit(&sl->cmd_mode, memory_order_relaxed);
	*pa = atomic_load_explicit(&sl->cmd_pa, memory_order_relaxed);
	atomic_thread_fence(memory_order_acquire);
	if (atomic_load_explicit(&sl->cmd_seq, memory_order_relaxed) != s)
		return 0;
	sl->cmd_applied = s;
	return g == atomic_load_explicit(&sl->gen, memory_order_relaxed);
}

/* A mode onto the tuner's override (docs/daemon.md "Absorber modes"). */
static void eng_override(hav_slot *sl, int m, double pa)
{
	switch (m) {
	case HAV_ABS_OFF:
		hav_tuner_override(sl->tuner, HAV_TUNER_OVERRIDE_OFF, 0.0);
		break;
	case HAV_ABS_PASSIVE:
	case HAV_ABS_MANUAL:
		if (hav_tuner_override(sl->tuner, HAV_TUNER_OVERRIDE_PRESSURE, pa) < 0)
			return; /* non-finite: keep what is in force */
		break;
	default:
		m = HAV_ABS_ADAPTIVE;
		hav_tuner_override(sl->tuner, HAV_TUNER_OVERRIDE_NONE, 0.0);
	}
	sl->abs_mode = m;
}

/* The configured mode (main, at attach), then the operator's (publisher, later). */
static void eng_apply_mode(hav_slot *sl)
{
	uint64_t seq = atomic_load_explicit(&sl->ovr_seq, memory_order_acquire);
	int m;
	double pa;

	if (seq != sl->ovr_applied) {
		sl->ovr_applied = seq;
		eng_override(sl, atomic_load_explicit(&sl->ovr_mode, memory_order_relaxed),
			     atomic_load_explicit(&sl->ovr_pa, memory_order_relaxed));
	}
	if (eng_take_command(sl, &m, &pa) && m >= 0)
		eng_override(sl, m, pa);
}

/* One span through the tuner (dsp/tuner.h "Use"): the pipeline's tracker and transmissibility
 * at f_op, the twin's effective pressure (its pressure sensor), or for a stream the last
 * pressure its producer measured in the span (measured_pa; NaN: none, the tuner models it). */
static void eng_tune(hav_slot *sl, const hav_pipeline_block *b, double measured_pa)
{
	hav_tuner_input in;

	eng_apply_mode(sl);
	if (sl->twin) {
		hav_twin_state ts;
		hav_twin_state_get(hav_twin_source_twin(sl->twin), &ts);
		measured_pa = ts.pressure_pa;
	}
	hav_pipeline_tuner_input(b, &sl->t_center_s, sl->xfer_delay_s, measured_pa, &in);
	hav_tuner_execute(sl->tuner, &in, &sl->tsp);
	/* The absorber changed state (switch-on): the transmissibility averages still hold the
	 * old plant and would keep the coherence low for a second; restart them. */
	if (sl->tsp.restart_estimate) {
		hav_pipeline_restart_xfer(sl->pl);
		sl->restarts++;
	}
	/* closes the loop on the twin: takes effect from the next generated chunk */
	if (sl->twin)
		hav_twin_source_set_pressure(sl->twin, sl->tsp.pressure_pa);
}

/* An occupancy starts (READY -> ACTIVE, by the RT thread): its pipeline is new, and so is
 * the span the measured pressure is collected over. */
void hav_engine_slot_begin(hav_slot *sl)
{
	sl->p_fill = 0;
	sl->p_have = 0;
	sl->p_last = NAN;
}

/* The last valid measured pressure of each span completed by the next m frames of pres (NaN
 * where none); the pipeline's spans are `span` frames from the start of the occupancy, so
 * p_fill follows its partial span. At most max spans are reported (the rest still count). */
size_t hav_engine_span_pressures(hav_slot *sl, const float *pres, size_t m, size_t span,
				  double *out, size_t max)
{
	size_t ns = 0;

	for (size_t k = 0; k < m; k++) {
		if (!isnan(pres[k])) {
			sl->p_last = pres[k];
			sl->p_have = 1;
		}
		if (++sl->p_fill >= span) {
			if (ns < max)
				out[ns++] = sl->p_have ? (double)sl->p_last : NAN;
			sl->p_fill = 0;
			sl->p_have = 0;
		}
	}
	return ns;
}

/* Feed n frames of e->buf through a slot's pipeline and push the spans it completes; pres: the
 * frames' measured pressures (a stream's e->pbuf), or NULL (the simulation). */
static int eng_process(hav_engine *e, hav_slot *sl, uint32_t idx, size_t n, uint64_t t_last_ns,
		       int finite, const float *pres)
{
	size_t nb;
	double span_pa[HAV_ENGINE_BLOCKS];

	(void)finite;
	if (sl->spec) {
		for (size_t k = 0; k < n; k++) {
			float *d = sl->spec_buf + 3 * (sl->spec_w & (HAV_SPEC_RING - 1));
			const float *f = e->buf + HAV_CH_COUNT * k;
			/* the spectrum needs finite input: a bad sample counts as 0 */
			for (int c = 0; c < 3; c++)
				d[c] = isfinite(f[c]) ? f[c] : 0.0f;
			sl->spec_w++;
		}
		if (sl->spec_w - sl->spec_r > HAV_SPEC_RING)
			sl->spec_r = sl->spec_w - HAV_SPEC_RING;
	}
	/* At most 15 spans per call, so that none completes without a result slot (a read of
	 * HAV_ENGINE_CHUNK = 1024 frames holds up to 102 spans of 0.01 s at 1 kHz). */
	const hav_pipeline_config *pc = hav_pipeline_config_get(sl->pl);
	size_t span = (size_t)lround(pc->span_s * pc->fs_hz);
	size_t step = 15 * (span ? span : 1);
	int pushed = 0;

	for (size_t off = 0; off < n; off += step) {
		size_t m = n - off < step ? n - off : step;
		size_t np = pres && sl->tuner ? hav_engine_span_pressures(sl, pres + off, m,
									   span ? span : 1, span_pa,
									   HAV_ENGINE_BLOCKS)
					      : 0;
		nb = hav_pipeline_execute(sl->pl, e->buf + HAV_CH_COUNT * off, m, e->blocks,
					  HAV_ENGINE_BLOCKS);
		uint64_t now = nb ? eng_mono_ns() : 0;
		for (size_t k = 0; k < nb; k++) {
			if (sl->tuner)
				eng_tune(sl, &e->blocks[k], k < np ? span_pa[k] : NAN);
			pushed += eng_push(e, sl, idx, &e->blocks[k], t_last_ns, now,
					   HAV_RESULT_SPAN);
		}
	}
	atomic_fetch_add_explicit(&sl->frames, n, memory_order_relaxed);
	return pushed;
}

int hav_engine_run_slot(hav_engine *e, hav_slot *sl, uint32_t idx, uint64_t now)
{
	int pushed = 0;
	uint64_t gen = atomic_load_explicit(&sl->gen, memory_order_relaxed);
	uint64_t rq = atomic_exchange_explicit(&sl->reset_req, 0, memory_order_acq_rel);

	if (rq && rq == gen)
		hav_exposure_reset(hav_pipeline_exposure(sl->pl));
	if (sl->is_sim) {
		/* Generate what is due by the clock, in chunks of the private buffer. */
		uint64_t due = (uint64_t)((double)(now - sl->sim.t0_ns) * 1e-9 * sl->sim.fs_hz);
		int cm;
		double pa, cpa;
		if (sl->twin && !sl->tuner && eng_take_command(sl, &cm, &cpa) && cm < 0 &&
		    cpa >= 0.0 && isfinite(cpa))
			atomic_store_explicit(&sl->pressure_pa, cpa, memory_order_relaxed);
		pa = atomic_load_explicit(&sl->pressure_pa, memory_order_relaxed);
		if (sl->twin && !sl->tuner && pa != sl->pressure_applied) {
			hav_twin_source_set_pressure(sl->twin, pa);
			sl->pressure_applied = pa;
		}
		while (sl->sim.n < due) {
			uint64_t left = due - sl->sim.n;
			size_t n = left < HAV_ENGINE_CHUNK ? (size_t)left : HAV_ENGINE_CHUNK;
			if (sl->twin) {
				hav_twin_source_execute(sl->twin, e->buf, e->fop, n);
				sl->sim.n += n;
				sl->f_op_true_hz = e->fop[n - 1];
			} else {
				hav_sim_generate(&sl->sim, e->buf, n);
			}
			pushed += eng_process(e, sl, idx, n, now, 1, NULL);
		}
		return pushed;
	}
	for (int it = 0; it < 64; it++) {
		uint64_t bad0 = sl->s.nonfinite, r0 = sl->s.ridx, bf0 = sl->s.bad_frames;
		ssize_t n = hav_ingest_read_p(&sl->s, e->buf, e->pbuf, HAV_ENGINE_CHUNK, now);
		/* frames, not samples: a frame with a bad acceleration or a rejected pressure */
		if (sl->s.bad_frames != bf0)
			atomic_fetch_add_explicit(&sl->bad, sl->s.bad_frames - bf0,
						  memory_order_relaxed);
		if (n < 0) {
			/* The frames before the bad one are good: they count, and so does the
			 * partial span they end on, before the main thread sees FAULTED and
			 * frees the slot (the results are pushed first). */
			uint64_t good = sl->s.ridx - r0;
			int want = HAV_SLOT_ACTIVE;
			if (good)
				pushed += eng_process(e, sl, idx, (size_t)good, sl->s.last_t_ns,
						      sl->s.nonfinite == bad0, e->pbuf);
			if (atomic_load_explicit(&sl->state, memory_order_acquire) ==
			    HAV_SLOT_ACTIVE) {
				if (hav_pipeline_flush(sl->pl, &e->blocks[0]))
					pushed += eng_push(e, sl, idx, &e->blocks[0],
							   sl->s.last_t_ns, eng_mono_ns(),
							   HAV_RESULT_SPAN);
				/* the end of the stream: its tuner's last state, its operator's
				 * session no longer active */
				pushed += eng_push(e, sl, idx, NULL, sl->s.last_t_ns,
						   eng_mono_ns(), HAV_RESULT_FINAL);
			}
			/* the last touch of the shared memory: once FAULTED is seen the main thread
			 * may unmap it */
			atomic_store_explicit(&sl->s.cons->heartbeat_ns, now, memory_order_relaxed);
			/* only an active slot faults: a DETACH the main thread set must stand */
			atomic_compare_exchange_strong_explicit(&sl->state, &want, HAV_SLOT_FAULTED,
								memory_order_acq_rel,
								memory_order_acquire);
			return pushed;
		}
		if (n == 0)
			break;
		pushed += eng_process(e, sl, idx, (size_t)n, sl->s.last_t_ns, sl->s.nonfinite == bad0,
				      e->pbuf);
	}
	atomic_store_explicit(&sl->s.cons->heartbeat_ns, now, memory_order_relaxed);
	return pushed;
}

/* On a period tick: feed one stream's spectrum backlog; bands once a second of its stream. */
static void eng_feed_spectrum(hav_engine *e)
{
	for (uint32_t k = 0; k < HAV_ENGINE_SLOTS; k++) {
		uint32_t i = (e->spec_rr + k) % HAV_ENGINE_SLOTS;
		hav_slot *sl = &e->slot[i];

		if (!sl->spec || sl->spec_w == sl->spec_r ||
		    atomic_load_explicit(&sl->state, memory_order_acquire) != HAV_SLOT_ACTIVE)
			continue;
		while (sl->spec_r < sl->spec_w) {
			uint64_t off = sl->spec_r & (HAV_SPEC_RING - 1);
			uint64_t n = sl->spec_w - sl->spec_r;
			if (n > HAV_SPEC_RING - off)
				n = HAV_SPEC_RING - off;
			hav_spectrum_execute(sl->spec, sl->spec_buf + 3 * off, (size_t)n);
			sl->spec_r += n;
			sl->spec_fed += n;
		}
		if ((double)(sl->spec_fed - sl->spec_last_bands) >=
		    (sl->is_sim ? sl->sim.fs_hz : sl->s.g.fs_hz)) {
			size_t nb = hav_spectrum_band_count(sl->spec);
			sl->spec_last_bands = sl->spec_fed;
			if (nb <= HAV_RESULT_BANDS &&
			    hav_spectrum_bands(sl->spec, HAV_SPECTRUM_VECTOR, sl->band_u, sl->band_w) ==
				    (int)nb) {
				for (size_t b = 0; b < nb; b++)
					hav_spectrum_band(sl->spec, b, NULL, &sl->band_fc[b], NULL, NULL);
				sl->n_bands = (uint32_t)nb;
				sl->bands_fresh = 1;
			}
		}
		e->spec_rr = i + 1;
		return;
	}
}

/* The doorbells of the active streams: a producer rings its own at the end of a span. */
struct eng_bells {
	struct pollfd pfd[HAV_ENGINE_SLOTS];
	uint32_t slot[HAV_ENGINE_SLOTS];
	nfds_t n;
};

/* Sleep until the next period or until a producer rings at the end of a span: 1 when one
 * rang; *now is the time after the sleep. */
static int eng_wait(hav_engine *e, struct eng_bells *b, uint64_t next, uint64_t *now)
{
	struct timespec ts;
	int rung = 0;

	b->n = 0;
	for (uint32_t i = 0; i < HAV_ENGINE_SLOTS; i++) {
		hav_slot *sl = &e->slot[i];
		if (!sl->is_sim && sl->s.doorbell >= 0 &&
		    atomic_load_explicit(&sl->state, memory_order_acquire) == HAV_SLOT_ACTIVE) {
			b->slot[b->n] = i;
			b->pfd[b->n++] = (struct pollfd){.fd = sl->s.doorbell, .events = POLLIN};
		}
	}
	*now = eng_mono_ns();
	if (*now < next) {
		ts.tv_sec = (time_t)((next - *now) / UINT64_C(1000000000));
		ts.tv_nsec = (long)((next - *now) % UINT64_C(1000000000));
		rung = ppoll(b->pfd, b->n, &ts, NULL) > 0;
		*now = eng_mono_ns();
	}
	return rung;
}

/* Wake the publisher through its eventfd (non-blocking). */
static void eng_wake_publisher(hav_engine *e)
{
	const uint64_t one = 1;

	if (write(e->wake_fd, &one, sizeof one) < 0) {
		/* unchecked: it fails only when the count would overflow, and then the
		 * publisher has a wake-up pending anyway */
	}
}

/* A span is complete: process just the streams that rang, at once; the others (and a
 * spectrum FFT they may owe) wait for the period tick. */
static void eng_rung(hav_engine *e, const struct eng_bells *b, uint64_t now)
{
	uint64_t v;

	for (nfds_t k = 0; k < b->n; k++) {
		hav_slot *sl = &e->slot[b->slot[k]];
		if (!(b->pfd[k].revents & POLLIN))
			continue;
		if (read(b->pfd[k].fd, &v, sizeof v) < 0) {
			/* unchecked: the ring, not the count, says what came; a readable
			 * eventfd's 8-byte read does not fail, and were it to, the next ppoll
			 * would only return at once */
		}
		/* wake the publisher per stream, not per pass: it publishes this span on the
		 * other core while the next stream is processed (8 spans ending in one
		 * millisecond no longer wait for each other) */
		if (atomic_load_explicit(&sl->state, memory_order_acquire) == HAV_SLOT_ACTIVE &&
		    hav_engine_run_slot(e, sl, b->slot[k], now) > 0)
			eng_wake_publisher(e);
	}
}

/* The period tick's lateness (histogram, maximum, overruns) and the next tick. */
static uint64_t eng_tick(hav_engine *e, uint64_t now, uint64_t next, uint64_t period)
{
	uint64_t late = now > next ? now - next : 0;

	atomic_fetch_add_explicit(&e->late_hist[late / HAV_LATE_BUCKET_NS < HAV_LATE_BUCKETS
							? late / HAV_LATE_BUCKET_NS
							: HAV_LATE_BUCKETS],
				  1, memory_order_relaxed);
	if (late > atomic_load_explicit(&e->late_max_ns, memory_order_relaxed))
		atomic_store_explicit(&e->late_max_ns, late, memory_order_relaxed);
	if (late > period)
		atomic_fetch_add_explicit(&e->overruns, 1, memory_order_relaxed);
	next += period;
	if (late > 10 * period)
		next = now + period; /* do not try to catch up a long stall */
	return next;
}

/* The periodic pass over the slots: READY ones begin, DETACH ones end, ACTIVE ones run.
 * Returns the results pushed. */
static int eng_pass(hav_engine *e, uint64_t now)
{
	int pushed = 0;

	for (uint32_t i = 0; i < HAV_ENGINE_SLOTS; i++) {
		hav_slot *sl = &e->slot[i];
		int st = atomic_load_explicit(&sl->state, memory_order_acquire);

		if (st == HAV_SLOT_READY) {
			if (sl->is_sim)
				sl->sim.t0_ns = now;
			/* READY -> ACTIVE unless the main thread has asked to DETACH meanwhile (a
			 * plain store would overwrite that, and the main thread would wait for a
			 * release that never comes) */
			if (atomic_compare_exchange_strong_explicit(
				    &sl->state, &st, HAV_SLOT_ACTIVE, memory_order_acq_rel,
				    memory_order_acquire)) {
				hav_engine_slot_begin(sl);
				st = HAV_SLOT_ACTIVE;
			}
		}
		if (st == HAV_SLOT_DETACH) {
			/* Take what the ring still holds and the partial last span, so that the
			 * dose published last is the whole stream's. */
			if (!sl->is_sim && sl->s.fault == HAV_INGEST_OK)
				pushed += hav_engine_run_slot(e, sl, i, now);
			if (hav_pipeline_flush(sl->pl, &e->blocks[0]))
				pushed += eng_push(e, sl, i, &e->blocks[0], sl->s.last_t_ns,
						   eng_mono_ns(), HAV_RESULT_SPAN);
			/* the end of the stream: the tuner's last state for the state file, the
			 * operator's session no longer active */
			pushed += eng_push(e, sl, i, NULL, sl->s.last_t_ns, eng_mono_ns(),
					   HAV_RESULT_FINAL);
			atomic_store_explicit(&sl->state, HAV_SLOT_DETACHED, memory_order_release);
			continue;
		}
		if (st == HAV_SLOT_ACTIVE)
			pushed += hav_engine_run_slot(e, sl, i, now);
	}
	return pushed;
}

static void *eng_rt_main(void *arg)
{
	hav_engine *e = arg;
	const uint64_t period = (uint64_t)(e->period_ms * 1e6);
	struct eng_bells bells;
	uint64_t next = eng_mono_ns() + period, now, work;
	int stall;

	while (!atomic_load_explicit(&e->stop, memory_order_acquire)) {
		if (eng_wait(e, &bells, next, &now)) {
			eng_rung(e, &bells, now);
			atomic_fetch_add_explicit(&e->heartbeat, 1, memory_order_release);
			/* a producer ringing faster than the period must not starve the periodic
			 * pass (simulation, attach/detach handshakes, spectra, statistics) */
			now = eng_mono_ns();
			if (now < next)
				continue;
		}
		next = eng_tick(e, now, next, period);
		/* Test hook (test.hooks = true, SIGUSR2): stop making progress so that the
		 * watchdog pings stop; never enabled in production. */
		if ((stall = atomic_exchange_explicit(&e->stall_s, 0, memory_order_acq_rel)) > 0) {
			sleep((unsigned)stall);
			now = eng_mono_ns();
			next = now + period;
		}
		if (eng_pass(e, now))
			eng_wake_publisher(e);
		eng_feed_spectrum(e);
		work = eng_mono_ns() - now;
		if (work > period)
			atomic_fetch_add_explicit(&e->overruns, 1, memory_order_relaxed);
		atomic_fetch_add_explicit(&e->heartbeat, 1, memory_order_release);
	}
	/* Leave no slot waiting for an acknowledgement. */
	for (uint32_t i = 0; i < HAV_ENGINE_SLOTS; i++) {
		int st = atomic_load_explicit(&e->slot[i].state, memory_order_acquire);
		if (st == HAV_SLOT_DETACH)
			atomic_store_explicit(&e->slot[i].state, HAV_SLOT_DETACHED,
					      memory_order_release);
	}
	return NULL;
}

int hav_engine_start(hav_engine *e, int priority, int cpu, int lock)
{
	pthread_attr_t attr;
	struct sched_param sp = {.sched_priority = priority};
	int rc;

	/* MCL_ONFAULT: lock pages as they are touched, so that the 8-MiB stacks of the DDS
	 * threads are not populated; the RT buffers are touched below. */
#ifdef MCL_ONFAULT
	if (lock)
		e->locked = mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) == 0;
#else
	if (lock)
		e->locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
#endif
	/* Touch the RT-private buffers so that no page fault happens in the loop. */
	memset(e->buf, 0, sizeof e->buf);
	memset(e->pbuf, 0, sizeof e->pbuf);
	memset(e->res, 0, sizeof e->res);
	/* unchecked: the attr calls fail only on values out of range (rt_priority and rt_cpu
	 * are checked by the config), and pthread_create reports what it cannot honour */
	pthread_attr_init(&attr);
	if (priority > 0) {
		pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
		pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
		pthread_attr_setschedparam(&attr, &sp);
	}
	if (cpu >= 0) {
		cpu_set_t set;
		CPU_ZERO(&set);
		CPU_SET((size_t)cpu, &set);
		pthread_attr_setaffinity_np(&attr, sizeof set, &set);
	}
	rc = pthread_create(&eng_rt_thread, &attr, eng_rt_main, e);
	e->rt_fifo = rc == 0 && priority > 0;
	if (rc == EPERM && priority > 0) {
		/* Not permitted (no CAP_SYS_NICE, RLIMIT_RTPRIO 0): degraded mode. */
		pthread_attr_setinheritsched(&attr, PTHREAD_INHERIT_SCHED);
		rc = pthread_create(&eng_rt_thread, &attr, eng_rt_main, e);
	}
	pthread_attr_destroy(&attr);
	return -rc;
}

void hav_engine_stop(hav_engine *e)
{
	atomic_store_explicit(&e->stop, 1, memory_order_release);
	pthread_join(eng_rt_thread, NULL); /* fails only for a thread never started or detached */
}

void hav_engine_destroy(hav_engine *e)
{
	if (!e)
		return;
	close(e->wake_fd); /* unchecked: an eventfd's close loses nothing */
	free(e);
}

double hav_engine_lateness_us(const hav_engine *e, double q)
{
	uint64_t total = 0, acc = 0, target;

	for (int i = 0; i <= HAV_LATE_BUCKETS; i++)
		total += atomic_load_explicit(&e->late_hist[i], memory_order_relaxed);
	if (!total)
		return 0.0;
	target = (uint64_t)ceil(q * (double)total);
	if (target < 1)
		target = 1;
	for (int i = 0; i <= HAV_LATE_BUCKETS; i++) {
		acc += atomic_load_explicit(&e->late_hist[i], memory_order_relaxed);
		if (acc >= target)
			return (i + 1) * HAV_LATE_BUCKET_NS / 1000.0; /* bucket's upper edge */
	}
	return HAV_LATE_BUCKETS * HAV_LATE_BUCKET_NS / 1000.0;
}
