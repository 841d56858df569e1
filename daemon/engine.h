// SPDX-License-Identifier: MIT
// havd real-time engine: stream slots, the RT thread, the built-in simulation and the SPSC ring
// of results from the RT thread to the publisher.
#ifndef HAV_ENGINE_H
#define HAV_ENGINE_H

/** Pipeline results the RT thread collects per call (it feeds at most 15 spans at a time). */
#define HAV_ENGINE_BLOCKS 16

#include <stdalign.h>
#include <stdatomic.h>
#include <stdint.h>

#include "ingest.h"
#include "pipeline.h"
#include "spectrum.h"
#include "tuner.h"
#include "twin.h"

#define HAV_ENGINE_SLOTS   65        /**< 64 producers + the simulation */
#define HAV_RESULT_RING    1024u     /**< results in flight, power of two */
#define HAV_ENGINE_CHUNK   1024u     /**< frames per stream read / twin chunk on the RT thread */
#define HAV_LATE_BUCKETS   2000      /**< lateness histogram: 5-us buckets up to 10 ms */
#define HAV_LATE_BUCKET_NS 5000
#define HAV_RESULT_BANDS   48        /**< most spectrum bands carried per result */
#define HAV_SPEC_RING      32768u    /**< spectrum backlog per stream, frames, power of two */

/**
 * Slot life cycle; each transition is made by one side only:
 * FREE -(main)-> READY -(RT)-> ACTIVE -(main)-> DETACH -(RT)-> DETACHED -(main)-> FREE,
 * and ACTIVE -(RT)-> FAULTED (protocol violation; RT stops reading) -(main)-> FREE.
 *
 * Occupants and generations. A slot is reused: after FREE the main thread writes a new
 * occupant's device_id, is_sim, tuner, ... and stores a new gen (a daemon-wide counter, never
 * reused, never 0) before READY. Those fields are stable from READY until the RT thread ends
 * the occupancy (DETACHED or FAULTED, stored with release); the main thread rewrites them only
 * after it has seen that store. So gen names one occupant, and another thread reads a slot
 * like a seqlock (hav_slot_peek): gen, state (READY or ACTIVE), copy the fields, acquire
 * fence, state again (still READY or ACTIVE), gen again (unchanged); any reuse in between
 * changes gen, and the copy is discarded. A check-then-act is still a race (the slot may be
 * reused just after the check), so everything the publisher hands the RT thread carries the
 * generation it was meant for, and the RT thread drops what is not for its occupant:
 *   reset_req  holds the generation whose dose to forget (hav_slot_request_reset);
 *   cmd_*      a seqlock mailbox {gen, mode, pressure} (hav_slot_command), single writer;
 * and every result the RT thread pushes carries the occupant's device_id and gen (copied at
 * push), so a result still in the ring when the slot is reused keeps its own occupant.
 * The RT side stays lock-free and allocation-free: relaxed/acquire/release atomics only.
 */
enum hav_slot_state { HAV_SLOT_FREE = 0, HAV_SLOT_READY, HAV_SLOT_ACTIVE, HAV_SLOT_DETACH,
		      HAV_SLOT_DETACHED, HAV_SLOT_FAULTED };

/** A simulated device's generator state (RT private once the slot is READY). */
typedef struct hav_sim {
	double fs_hz, amplitude, f_op_hz;
	uint64_t n;          /**< frames generated */
	uint64_t t0_ns;      /**< CLOCK_MONOTONIC at start */
	double phase;        /**< percussion phase, cycles */
	double since_impact; /**< s */
	uint64_t rng;
} hav_sim;

typedef struct hav_slot {
	_Atomic int state;        /**< enum hav_slot_state */
	_Atomic uint64_t reset_req; /**< publisher -> RT: gen whose dose to forget (0: none) */
	int is_sim;
	_Atomic uint64_t gen;     /**< the occupant: set by main at every attach, before READY */
	char device_id[64];
	char operator_id[64];     /**< who the producer says holds the tool ("" none): set by main
				   *   at attach, before READY */
	hav_ingest_stream s;      /**< the stream (not for the simulation) */
	hav_sim sim;
	hav_twin_source *twin;    /**< the digital twin as the simulation, or NULL: built-in */
	_Atomic double pressure_pa; /**< main (at attach), then RT (from cmd_pa): twin set-point, Pa */
	double pressure_applied;  /**< RT private */
	double f_op_true_hz;      /**< RT private: the twin's true operating frequency, Hz */
	hav_pipeline *pl;
	/* The adaptive tuner (made by main before the slot is READY; NULL: none). The RT thread
	 * calls it once per span. The main thread sets the configured mode at attach through
	 * the ovr_* atomics (values first, then ovr_seq); the publisher passes the operator's
	 * mode and pressure through the cmd_* mailbox, tagged with the generation. */
	hav_tuner *tuner;
	_Atomic int ovr_mode;         /**< main -> RT: enum hav_abs_mode configured at attach */
	_Atomic double ovr_pa;        /**< main -> RT: its passive/manual pressure, Pa */
	_Atomic uint64_t ovr_seq;     /**< main -> RT: bumped after each change */
	uint64_t ovr_applied;         /**< RT private: ovr_seq last applied */
	_Atomic uint64_t cmd_seq;     /**< publisher -> RT: seqlock, odd while being written */
	_Atomic uint64_t cmd_gen;     /**< publisher -> RT: the occupant the command is for */
	_Atomic int cmd_mode;         /**< publisher -> RT: enum hav_abs_mode, or -1: pressure only */
	_Atomic double cmd_pa;        /**< publisher -> RT: pressure, Pa */
	uint64_t cmd_applied;         /**< RT private: cmd_seq last taken */
	int abs_mode;                 /**< RT private: enum hav_abs_mode in force */
	double xfer_delay_s;          /**< age of the pipeline's transmissibility estimate, s */
	double t_center_s;            /**< RT private: stream time of the last tracker estimate */
	hav_tuner_setpoint tsp;       /**< RT private: the tuner's last set-point */
	uint64_t restarts;            /**< RT private: restart_estimate requests (not acted on) */
	/* A stream's measured absorber pressure (hav_shm_abi.h), per pipeline span: the frames
	 * of the span so far and the last valid pressure among them (RT private; cleared by
	 * hav_slot_begin when an occupancy starts). */
	uint32_t p_fill;              /**< frames of the current span so far */
	int p_have;                   /**< p_last is from the current span */
	float p_last;                 /**< Pa */
	/* Spectrum, fed from the handle channels on period ticks only, one stream per tick, so
	 * that its 3 x 32k-point FFTs never delay a span that has just completed. */
	hav_spectrum *spec;       /**< made by main, or NULL */
	float *spec_buf;          /**< HAV_SPEC_RING frames of 3 floats (handle x,y,z) */
	uint64_t spec_w, spec_r;  /**< RT private */
	uint64_t spec_fed;        /**< frames fed to the spectrum */
	uint64_t spec_last_bands; /**< spec_fed at the last band computation */
	int bands_fresh;          /**< RT private: bands below wait for the next result */
	uint32_t n_bands;
	double band_fc[HAV_RESULT_BANDS], band_u[HAV_RESULT_BANDS], band_w[HAV_RESULT_BANDS];
	_Atomic uint64_t frames;  /**< frames processed */
	_Atomic uint64_t bad;     /**< frames with a sample replaced by NaN or a pressure ignored
				   *   (every occupant so far: the status's bad_frames sums it) */
} hav_slot;

/** HAV_RESULT_SPAN: a processed span; HAV_RESULT_FINAL: the end of a stream (no span), with
 *  the tuner's state at detach when the slot has a tuner. */
enum hav_result_kind { HAV_RESULT_SPAN = 0, HAV_RESULT_FINAL = 1 };

/** What the RT thread hands the publisher per processed span. */
typedef struct hav_result {
	char device_id[64];
	char operator_id[64];     /**< the slot's producer-named operator ("" none) */
	int64_t calib_time_s;     /**< the stream's last calibration check, Unix s (0: none) */
	double calib_deviation_pct; /**< its level deviation, % (NaN: none) */
	char sensor_model[HAV_SHM_SENSOR_MODEL_MAX]; /**< the stream's handle sensor ("" unknown) */
	float sensitivity_mv[3];  /**< its sensitivity per handle axis, mV per m/s^2 (0 unknown) */
	uint32_t mounting;        /**< how it is mounted, enum hav_shm_mounting */
	uint32_t slot;
	uint32_t is_sim;
	uint64_t gen;
	hav_pipeline_block b;
	hav_exposure_state st;
	double fs_hz;             /**< the stream's rate, Hz: st's counts are at it */
	unsigned flags_seen;
	uint64_t t_last_ns;       /**< t_ns of the span's last sample (producer clock) */
	uint64_t t_done_ns;       /**< CLOCK_MONOTONIC when the span was processed */
	double f_op_true_hz;      /**< simulation only: the twin's true f_op, Hz (NaN otherwise) */
	double f_op_hz;           /**< tracked operating frequency, Hz (NaN: not locked) */
	uint32_t kind;            /**< enum hav_result_kind */
	uint32_t has_tuner;       /**< the fields below are set */
	int abs_mode;             /**< enum hav_abs_mode in force */
	hav_tuner_setpoint sp;    /**< the tuner's set-point after this span */
	uint64_t switch_ons;
	unsigned char tstate[HAV_TUNER_STATE_SIZE]; /**< hav_tuner_state_save of now */
	uint32_t n_bands;         /**< one-third-octave bands below (0: none this span) */
	double band_fc[HAV_RESULT_BANDS];   /**< nominal centres, Hz */
	double band_u[HAV_RESULT_BANDS];    /**< unweighted vector r.m.s. of the handle, m/s^2 */
	double band_w[HAV_RESULT_BANDS];    /**< Wh-weighted, m/s^2 */
} hav_result;

typedef struct hav_engine {
	hav_slot slot[HAV_ENGINE_SLOTS];
	/* RT -> publisher SPSC ring */
	alignas(64) _Atomic uint64_t res_head;
	alignas(64) _Atomic uint64_t res_tail;
	alignas(64) _Atomic uint64_t res_dropped;
	hav_result res[HAV_RESULT_RING];
	int wake_fd;              /**< eventfd the RT thread signals after pushing results */
	/* RT thread statistics (written by RT, read relaxed by others) */
	_Atomic uint64_t heartbeat;   /**< RT loop passes */
	_Atomic uint64_t overruns;
	_Atomic uint64_t late_max_ns;
	_Atomic uint64_t late_hist[HAV_LATE_BUCKETS + 1];
	_Atomic int stop;
	_Atomic int stall_s;      /**< test hook: RT thread sleeps this long once (SIGUSR2) */
	double period_ms;
	uint32_t spec_rr;         /**< RT private: round robin over the spectra */
	int rt_fifo;              /**< 1 when the thread got SCHED_FIFO */
	int locked;               /**< 1 when mlockall succeeded */
	/* RT thread private buffers */
	float buf[HAV_ENGINE_CHUNK * 6];
	float pbuf[HAV_ENGINE_CHUNK]; /**< a stream read's measured pressures, Pa (NaN: none) */
	double fop[HAV_ENGINE_CHUNK];
	hav_pipeline_block blocks[HAV_ENGINE_BLOCKS];
} hav_engine;

/**
 * Allocate the engine (zeroed, eventfd made).
 * @param period_ms  RT period, ms, 0.2..20
 * @return engine or NULL with errno
 */
hav_engine *hav_engine_create(double period_ms);

/**
 * Start the RT thread.
 * @param priority  SCHED_FIFO priority 1..99, 0 = normal scheduling
 * @param cpu       CPU to pin to, -1 = none
 * @param lock      1: mlockall(MCL_CURRENT | MCL_FUTURE) when permitted
 * @return 0 or -errno; e->rt_fifo and e->locked say what was granted
 */
int hav_engine_start(hav_engine *e, int priority, int cpu, int lock);

/** Ask the RT thread to stop and join it. */
void hav_engine_stop(hav_engine *e);

/** Free (NULL-safe); slots must have been released. */
void hav_engine_destroy(hav_engine *e);

/** Pop one result (publisher thread). 1 with *out filled, 0 when empty. */
int hav_engine_pop(hav_engine *e, hav_result *out);

/** What a thread other than main may know of a slot's occupant (see hav_slot_peek). */
typedef struct hav_slot_view {
	uint64_t gen;             /**< the occupant's generation (never 0) */
	int state;                /**< HAV_SLOT_READY or HAV_SLOT_ACTIVE */
	int is_sim;
	int has_tuner;
	char device_id[64];
} hav_slot_view;

/**
 * Take a consistent view of a slot's occupant (seqlock read; any thread, no lock).
 * @param sl  slot
 * @param v   filled when 1 is returned
 * @return 1 when the slot is READY or ACTIVE and the copy is of one occupant, 0 otherwise
 *         (free, detaching, faulted, or reused while it was read)
 */
int hav_slot_peek(hav_slot *sl, hav_slot_view *v);

/**
 * Ask the RT thread to forget today's dose of one occupant (publisher thread).
 * @param gen  hav_slot_view.gen of that occupant; a later occupant of the slot ignores it
 */
void hav_slot_request_reset(hav_slot *sl, uint64_t gen);

/**
 * Hand a command to one occupant (publisher thread only: the mailbox has a single writer).
 * The last command wins; the RT thread applies it at its next span, and drops it when the
 * slot has been reused meanwhile.
 * @param gen   hav_slot_view.gen of that occupant
 * @param mode  enum hav_abs_mode for its tuner, or -1: pa is the set-point of a simulation
 *              without a tuner (the twin's pressure)
 * @param pa    pressure, Pa, finite and >= 0 (otherwise the RT thread keeps what is in force)
 */
void hav_slot_command(hav_slot *sl, uint64_t gen, int mode, double pa);

/** Lateness percentile q (0..1) over the histogram so far, us. */
double hav_engine_lateness_us(const hav_engine *e, double q);

/**
 * Fill a simulation generator.
 * @param fs_hz      Hz
 * @param amplitude  peak handle acceleration, m/s^2
 * @param f_op_hz    percussion frequency, Hz
 */
void hav_sim_init(hav_sim *s, double fs_hz, double amplitude, double f_op_hz, uint64_t seed);

/** Generate n frames (HAV_CH_COUNT floats each), m/s^2; pure arithmetic. */
void hav_sim_generate(hav_sim *s, float *frames, size_t n);

/*
 * The RT thread's steps, one call at a time: used by the RT thread itself and by
 * tests/test_engine.c, which plays the RT thread to make every interleaving deterministic.
 * Nothing else calls them.
 */

/**
 * One pass of the RT thread over one slot: state transitions, the due simulation chunks or the
 * stream's new frames through the pipeline, results pushed to the publisher (RT thread only).
 * @param idx  the slot's index in e->slot
 * @param now  the RT clock, CLOCK_MONOTONIC ns
 * @return results pushed
 */
int hav_engine_run_slot(hav_engine *e, hav_slot *sl, uint32_t idx, uint64_t now);

/** An occupancy starts (READY -> ACTIVE): the measured-pressure span starts empty. */
void hav_engine_slot_begin(hav_slot *sl);

/**
 * The last valid measured pressure of each span completed by the next m frames of pres.
 * @param pres  m measured pressures, Pa, NaN where a frame has none
 * @param span  frames per span, >= 1 (spans count from the start of the occupancy)
 * @param out   receives up to max pressures, Pa, NaN for a span without one
 * @return spans reported (at most max; the rest still count)
 */
size_t hav_engine_span_pressures(hav_slot *sl, const float *pres, size_t m, size_t span,
				 double *out, size_t max);

#endif
