// SPDX-License-Identifier: MIT
// Producer side of the havd shared-memory ingest: attach a device, write frames, detach.
#ifndef HAV_PRODUCER_H
#define HAV_PRODUCER_H

/*
 * Call sequence (havreplay --to-daemon, an acquisition driver):
 *
 *   hav_producer_config c;
 *   hav_producer_config_default(&c, "drill-7", 10000.0);
 *   c.range = 2000.0; c.present = HAV_SHM_PRESENT_HANDLE | HAV_SHM_PRESENT_BODY;   (optional)
 *   hav_producer *p = hav_producer_attach(&c, err, sizeof err);      (NULL: errno, err says why)
 *   for each block of n frames (HAV_SHM_SLOTS floats each, m/s^2):
 *       r = hav_producer_write(p, frames, NULL, n, 0);   never blocks; r < n: dropped (counted)
 *       r == -EPIPE: havd has gone (restart): hav_producer_detach, then attach again
 *       with an absorber pressure sensor: hav_producer_write_p(p, frames, NULL, pa, n, 0)
 *   hav_producer_drain(p, 5.0);                          wait until havd has consumed everything
 *   hav_producer_detach(p);
 *
 * The library is not thread safe: one thread writes a producer. hav_producer_write performs no
 * allocation and no blocking call (at most one non-blocking recv every 100 ms to notice that
 * havd has gone), so it may be called from an acquisition thread.
 */

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include <havtune/api.h>
#include <havtune/shm_abi.h>

/** Settings of a producer; start from hav_producer_config_default. */
typedef struct hav_producer_config {
	const char *socket_path; /**< NULL: $HAV_RUNTIME_DIR/producer.sock, else /run/havd/... */
	const char *device_id;   /**< 1..63 chars of [A-Za-z0-9._-]; one producer per device */
	double fs_hz;            /**< sample rate, Hz, HAV_SHM_FS_MIN..HAV_SHM_FS_MAX */
	double range;            /**< sensor full scale, m/s^2, 0 (unknown)..HAV_SHM_RANGE_MAX */
	unsigned present;        /**< mask of slots carried (bit = enum hav_shm_slot), 1..0x3f */
	int channel_map[HAV_SHM_SLOTS]; /**< sensor channel per slot, -1 absent (information for havd) */
	uint32_t capacity;       /**< ring frames, power of two; 0 = about 2 s of frames */
	double timeout_s;        /**< how long attach waits to connect and for havd's answer, s, > 0 */
} hav_producer_config;

/**
 * Defaults: the environment's socket, all six slots present (identity channel map), range
 * unknown, a 2-s ring, a 2-s attach timeout.
 * @param device_id  device id (kept by pointer until attach)
 * @param fs_hz      sample rate, Hz
 */
HAV_API void hav_producer_config_default(hav_producer_config *c, const char *device_id,
					double fs_hz);

/** The socket path a NULL socket_path means: $HAV_RUNTIME_DIR/producer.sock or the default. */
HAV_API const char *hav_producer_default_socket(char *buf, size_t len);

typedef struct hav_producer hav_producer;

/**
 * Create the ring (a sealed memfd), connect to havd and attach.
 * @param c    settings (validated: EINVAL with err naming the field)
 * @param err  receives a one-line reason on failure
 * @return the producer, or NULL with errno: EINVAL (bad settings), ENOENT/ECONNREFUSED (no
 *         havd), EBUSY (the device is already streaming), EACCES (refused), ETIMEDOUT, ENOMEM
 */
HAV_API hav_producer *hav_producer_attach(const hav_producer_config *c, char *err, size_t errlen);

/**
 * As hav_producer_attach, naming who holds the tool (an operator id from a badge reader at the
 * tool, or havreplay --operator): havd counts the stream's exposure to that operator unless a
 * command (havctl assign) says otherwise.
 * @param operator_id  NULL or "": nobody; else 1..63 chars of [A-Za-z0-9._-], not "unassigned"
 *                     (EINVAL with err naming operator_id otherwise)
 */
HAV_API hav_producer *hav_producer_attach_as(const hav_producer_config *c,
					     const char *operator_id, char *err, size_t errlen);

/** The sensor chain's last field calibration check (a reference exciter on one axis). */
typedef struct hav_producer_calibration {
	int64_t time_s;        /**< when, Unix time, s; 0: none on record */
	double deviation_pct;  /**< the level measured against the reference's, %:
				*   HAV_SHM_CALIB_DEV_MIN..HAV_SHM_CALIB_DEV_MAX */
} hav_producer_calibration;

/**
 * As hav_producer_attach_as, with the last calibration check of the sensor chain: havd
 * publishes it with the stream's exposure and partials, and havfleet raises an alert when it
 * failed or is missing (havfleet.conf(5) [alerts]).
 * @param cal  NULL or time_s 0: none on record; else time_s in 1..2^32-1 and at most a day
 *             ahead of this clock, deviation_pct finite and within the ABI's range (EINVAL
 *             with err naming the field otherwise)
 */
HAV_API hav_producer *hav_producer_attach_cal(const hav_producer_config *c,
					      const char *operator_id,
					      const hav_producer_calibration *cal, char *err,
					      size_t errlen);

/** The handle sensor of the stream, for the exposure records (ISO 5349-2 §6.1: the
 *  transducer, its sensitivity and how it is mounted). */
typedef struct hav_producer_instrument {
	const char *sensor_model;  /**< NULL or "": unknown; else HAV_MODEL_RULE, 1..31 chars */
	double sensitivity_mv[3];  /**< per handle axis x, y, z, mV per m/s^2; 0 unknown, else
				    *   HAV_SHM_SENSITIVITY_MIN..HAV_SHM_SENSITIVITY_MAX */
	unsigned mounting;         /**< enum hav_shm_mounting */
} hav_producer_instrument;

/**
 * As hav_producer_attach_cal, with the handle sensor: havd publishes it with the stream's
 * partials and havfleet keeps it in the exposure records (havfleet(8) REPORT).
 * @param ins  NULL: unknown; else checked by hav_shm_instrument_check (EINVAL with err
 *             naming the field)
 */
HAV_API hav_producer *hav_producer_attach_instr(const hav_producer_config *c,
						const char *operator_id,
						const hav_producer_calibration *cal,
						const hav_producer_instrument *ins, char *err,
						size_t errlen);

/**
 * Publish n frames; never blocks.
 * @param frames  n frames of HAV_SHM_SLOTS (6) floats, m/s^2
 * @param t_ns    n sample times (ns, CLOCK_MONOTONIC), or NULL: the time of the call
 * @param n       frames, any count
 * @param flags   enum hav_shm_frame_flag applied to every frame of the call (without
 *                HAV_SHM_FRAME_PRESSURE: these frames carry no pressure)
 * @return frames written (the rest were dropped and counted), -EPIPE when havd has gone,
 *         -EINVAL on a bad argument
 */
HAV_API ssize_t hav_producer_write(hav_producer *p, const float *frames, const uint64_t *t_ns,
				   size_t n, uint32_t flags);

/**
 * Publish n frames with the absorber's measured pressure; never blocks. As hav_producer_write,
 * and frame k carries pressure_pa[k] (HAV_SHM_FRAME_PRESSURE set) unless it is NaN.
 * @param frames       n frames of HAV_SHM_SLOTS (6) floats, m/s^2
 * @param t_ns         n sample times (ns, CLOCK_MONOTONIC), or NULL: the time of the call
 * @param pressure_pa  n measured absorber pressures, Pa, HAV_SHM_PRESSURE_MIN..
 *                     HAV_SHM_PRESSURE_MAX (havd ignores and counts others), NaN: none for
 *                     that frame; or NULL: no pressure (hav_producer_write)
 * @param n            frames, any count
 * @param flags        enum hav_shm_frame_flag applied to every frame of the call
 *                     (HAV_SHM_FRAME_PRESSURE is set per frame from pressure_pa, not here)
 * @return frames written (the rest were dropped and counted), -EPIPE when havd has gone,
 *         -EINVAL on a bad argument
 */
HAV_API ssize_t hav_producer_write_p(hav_producer *p, const float *frames, const uint64_t *t_ns,
				     const float *pressure_pa, size_t n, uint32_t flags);

/** 1 while havd holds the connection, 0 once it has gone (checked now, non-blocking). */
HAV_API int hav_producer_alive(hav_producer *p);

/** Frames dropped so far because the ring was full. */
HAV_API uint64_t hav_producer_dropped(const hav_producer *p);

/** Frames written but not yet consumed by havd. */
HAV_API uint64_t hav_producer_pending(const hav_producer *p);

/**
 * Wait until havd has consumed every frame written.
 * @param timeout_s  s, >= 0
 * @return 0, -ETIMEDOUT, -EPIPE (havd gone)
 */
HAV_API int hav_producer_drain(hav_producer *p, double timeout_s);

/**
 * The mapping itself, for tests that must write what a broken producer would (test hook).
 * @param size  receives the mapping's size, bytes (may be NULL)
 */
HAV_API void *hav_producer_shm(hav_producer *p, size_t *size);

/** Say goodbye (a clean detach), unmap and free; NULL-safe. 0 or -errno of the goodbye. */
HAV_API int hav_producer_detach(hav_producer *p);

#endif
