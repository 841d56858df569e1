// SPDX-License-Identifier: MIT
// Operator sessions: who holds each device, and the partial exposure per (device, operator, day).
#ifndef HAV_SESSIONS_H
#define HAV_SESSIONS_H

/*
 * Who holds a device is, in this order: the operator a command assigned (CMD_ASSIGN, until
 * CMD_RELEASE), the operator the producer named when it attached (hav_producer_attach_as), or
 * nobody ("unassigned": the time still counts for the device's own dose, and is published as a
 * partial of its own so that the fleet can see it). Each processed span of a device goes to the
 * partial (dsp/partial.h) of (device, holder, dose day).
 *
 * The table is saved to $HAV_STATE_DIR/sessions.state (a snapshot: header with magic, version,
 * count and CRC-32, then fixed-size records; written to a temporary file, fsync'd, renamed over,
 * directory fsync'd) by hav_sessions_flush, or by havd's store thread from the image the
 * publisher makes at each of the dose journal's flushes (store.h), so a SIGKILL loses at most
 * that interval. At open the file is trusted only when it is
 * a regular file (not followed through a symbolic link), of a plausible size, with the right
 * magic, version and CRC, and every record passes the id rules and hav_partial_check; anything
 * else is set aside as sessions.state.bad with a warning and the table starts empty (the
 * devices' doses, in the journal, are not touched). Not thread safe: the publisher thread owns it.
 */

#include <stddef.h>
#include <stdint.h>

#include <havtune/ids.h>
#include <havtune/shm_abi.h>

#include "partial.h"

/** Most (device, operator, day) partials held (today's and yesterday's until pruned). */
#define HAV_SESSIONS_MAX 512
/** Most command assignments held. */
#define HAV_SESSIONS_HOLDERS 128

/** The instrument chain of the stream whose spans a partial holds (shm_abi.h's header: its
 *  calibration check and handle sensor), kept with the partial so that a restarted havd
 *  publishes it before the tool streams again. */
typedef struct hav_session_instr {
	int64_t calib_time_s;      /**< Unix s; 0: no check on record */
	double calib_deviation_pct; /**< %; NaN when calib_time_s is 0 */
	char sensor_model[HAV_SHM_SENSOR_MODEL_MAX]; /**< "" unknown */
	float sensitivity_mv[3];   /**< mV per m/s^2 per handle axis; 0 unknown */
	uint32_t mounting;         /**< enum hav_shm_mounting */
} hav_session_instr;

/** One (device, operator, day) partial. */
typedef struct hav_session {
	char device_id[64];
	char operator_id[64];
	int32_t day;              /**< YYYYMMDD */
	hav_partial p;
	double run_ahv;           /**< running a_hv of the device at its last span, m/s^2 */
	int active;               /**< the operator holds the device now */
	hav_session_instr instr;  /**< the chain of its latest span (none: all zero, NaN) */
	int dirty;                /**< changed since it was last published (the caller clears it) */
	uint64_t t_pub_ns;        /**< the caller's: when it was last published */
} hav_session;

typedef struct hav_sessions hav_sessions;

/**
 * Open the table, restoring sessions.state from dir when it is sound.
 * @param dir   state directory (must exist), or NULL: memory only (tests)
 * @param warn  receives a one-line warning when a file was set aside ("" otherwise)
 * @return the table, or NULL (out of memory)
 */
hav_sessions *hav_sessions_open(const char *dir, char *warn, size_t warnlen);

/** Free (NULL-safe); does not flush. */
void hav_sessions_close(hav_sessions *s);

/**
 * Assign a device to an operator by command (overrides the producer's operator until release).
 * With HAV_SESSIONS_HOLDERS assignments held, the oldest of a device without a session in the
 * table (never measured in the days kept) gives way; a table full of devices with sessions
 * refuses.
 * @param device_id  a valid device id (havtune/ids.h)
 * @param operator_id a valid id of the same syntax, not "unassigned"
 * @param dropped    receives the device whose assignment gave way ("" none; may be NULL)
 * @return 0, -EINVAL (bad id), -ENOSPC (too many assignments of measured devices)
 */
int hav_sessions_assign(hav_sessions *s, const char *device_id, const char *operator_id,
			char *dropped, size_t droppedlen);

/** End a command assignment: the producer's operator (or nobody) holds it again. 0 or -ENOENT. */
int hav_sessions_release(hav_sessions *s, const char *device_id);

/**
 * Who holds a device now.
 * @param producer_op  the operator the device's producer named ("" or NULL: none)
 * @return the operator id (never NULL; HAV_OPERATOR_UNASSIGNED when nobody)
 */
const char *hav_sessions_holder(const hav_sessions *s, const char *device_id,
				const char *producer_op);

/**
 * Add one processed span of a device to its holder's partial of the day; the other partials of
 * that device and day become inactive.
 * @param producer_op  as hav_sessions_holder
 * @param day          dose day, YYYYMMDD
 * @param span_ahw     the span's weighted r.m.s. per axis, m/s^2
 * @param span_s       its duration, s
 * @param triggered    1 when the tool ran in the span (hav_trigger_test)
 * @param flags        the span's validity flags (0: included)
 * @param mode         the absorber's mode in the span (enum hav_partial_mode)
 * @param run_ahv      the device's running a_hv now, m/s^2
 * @param instr        the instrument chain of the span's stream (copied), or NULL: unchanged
 * @return the session the span went to, or NULL (-EINVAL span, table full: errno set)
 */
hav_session *hav_sessions_add(hav_sessions *s, const char *device_id, const char *producer_op,
			      int32_t day, const double span_ahw[3], double span_s, int triggered,
			      unsigned flags, unsigned mode, double run_ahv,
			      const hav_session_instr *instr);

/** Sessions now held, and the i-th of them (0..count-1; NULL beyond). */
size_t hav_sessions_count(const hav_sessions *s);
hav_session *hav_sessions_at(hav_sessions *s, size_t i);

/**
 * Mark a device's sessions of a day inactive (its stream ended); dirty when that changed.
 * @return the number of sessions changed
 */
int hav_sessions_idle(hav_sessions *s, const char *device_id);

/**
 * Forget the sessions whose day is not today and whose device matches pattern ("*" all).
 * @return the number removed
 */
int hav_sessions_prune(hav_sessions *s, int32_t today);

/**
 * Forget today's partials of the devices matching pattern (a dose reset): "*" or an exact id.
 * @return the number removed
 */
int hav_sessions_reset(hav_sessions *s, const char *pattern, int32_t today);

/**
 * Write the snapshot when anything changed since the last flush (no-op for a memory table):
 * hav_sessions_image, then hav_sessions_write, on the caller's thread.
 * @return 0 or -errno (the table is kept; the next flush tries again)
 */
int hav_sessions_flush(hav_sessions *s);

/**
 * The snapshot as the file holds it, when anything changed since the last image (memory only:
 * havd's publisher makes it and hands it to its store thread, store.h, which writes it).
 * The table counts as unchanged afterwards: whoever writes the image keeps it until written.
 * @param image  malloc'd, the caller's; NULL when unchanged or a memory table
 * @return 0, -ENOMEM, -EINVAL
 */
int hav_sessions_image(hav_sessions *s, void **image, size_t *len);

/** The file's path; NULL for a memory table. */
const char *hav_sessions_path(const hav_sessions *s);

/**
 * Write an image to path: a temporary file (anything in its place replaced, never written
 * through), fsync, rename over, directory fsync. Waits for the disk; any thread.
 * @return 0 or -errno (the file as it was stays)
 */
int hav_sessions_write(const char *path, const void *image, size_t len);

#endif
