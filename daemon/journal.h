// SPDX-License-Identifier: MIT
// Today's dose per device: an append-only journal of CRC-checked records in the state directory.
#ifndef HAV_JOURNAL_H
#define HAV_JOURNAL_H

/*
 * $HAV_STATE_DIR/dose.journal holds fixed-size records (hav_journal_rec below). hav_journal_put
 * only updates an in-memory table; hav_journal_flush appends one record per changed device and
 * fdatasync()s, which the daemon calls at least once a second (so SIGKILL or power loss loses at
 * most that). Thread safe; never call from the RT thread. A flush waits for the disk without
 * the table's lock: puts, lookups and the health go on meanwhile (only a journal that could
 * not be read at start, while a retry reads it, holds them), and what is put during a flush is
 * written by the next one; flushes run one at a time.
 *
 * Recovery (at open): the file is scanned record by record; where a record fails its magic,
 * version or CRC the scan resynchronises on the next magic that starts a valid record, so one
 * damaged byte costs the record it is in and nothing after it. A record whose CRC holds is still
 * refused when its values cannot be (hav_journal_implausible: a day in the future or not a
 * date, more samples than a day holds, energies not finite or negative...). Later records of a
 * device replace earlier ones. What was skipped (damaged stretches with their offsets, refused
 * records with their reasons) is logged in one line, the damaged file is kept as
 * dose.journal.damaged, and the journal is compacted to one record per device with a dose
 * (temporary file, fsync, rename, directory fsync).
 *
 * Failures never cost the dose in memory: an append cut short (ENOSPC, EDQUOT, EFBIG, EIO, a
 * failed fdatasync) is undone by truncating the file back to its last good length, the devices
 * stay to be written and every flush tries again; a state directory that cannot be written
 * (or a journal that cannot be read) leaves the journal in memory, retried every
 * HAV_JOURNAL_RETRY_S. A journal read late is read into a table of its own and merged: what
 * was put since open wins (a reset too), a reset of a device the file does not know goes, and
 * a dose of the file the table has no room for is raised as damage (the file kept as
 * dose.journal.damaged). Each condition is logged once when it starts and once when it ends, and
 * is raised in hav_journal_health for the status topic. Anything but a regular file at the
 * journal's path (FIFO, socket, device, directory, symbolic link) is refused at open.
 */

#include <stddef.h>
#include <stdint.h>

#include "exposure.h"

typedef struct hav_journal hav_journal;

/** The on-disk record (host byte order; the file is not meant to move between machines). */
typedef struct hav_journal_rec {
	uint32_t magic;           /**< HAV_JOURNAL_MAGIC */
	uint32_t version;         /**< HAV_JOURNAL_VERSION */
	uint64_t seq;             /**< write sequence number */
	int64_t wall_s;           /**< wall-clock time of the write, s since the epoch */
	int32_t day;              /**< dose day YYYYMMDD */
	uint32_t state_size;      /**< sizeof(hav_exposure_state) */
	char device_id[64];       /**< NUL-terminated, hav_device_id_valid */
	hav_exposure_state st;    /**< the accumulator (hav_exposure_save) */
	float fs_hz;              /**< the rate its counts are at, Hz (version 2; 0 in a record
				   *   of version 1, whose rate is not known) */
	uint32_t crc;             /**< CRC-32 of every byte before it */
} hav_journal_rec;

#define HAV_JOURNAL_MAGIC   0x4a564148u /**< "HAVJ" in the file (little-endian) */
#define HAV_JOURNAL_VERSION 2u /**< written; version 1 (no rate) is read too */

/** Devices the in-memory table holds at first; it grows, doubling, up to the cap. */
#define HAV_JOURNAL_DEVICES 128
/** Most devices with a dose the table holds (entries of past days and of devices without a
 * dose make room first: see hav_journal_put). */
#define HAV_JOURNAL_DEVICES_MAX 4096
/** Seconds between attempts to open a journal that could not be written. */
#define HAV_JOURNAL_RETRY_S 2
/** Longest dose day, s: 24 h, an hour of daylight-saving change and an hour of clock steps. */
#define HAV_JOURNAL_DAY_S 93600.0

/** Conditions raised in hav_journal_health (the status topic's state_alerts bits). */
enum hav_journal_alert {
	/** A device's dose could not be put: HAV_JOURNAL_DEVICES_MAX devices with a dose today. */
	HAV_JOURNAL_ALERT_FULL = 1u << 0,
	/** Appends (or a compaction) fail: disk full, quota, I/O error; undone, retried. */
	HAV_JOURNAL_ALERT_WRITE = 1u << 1,
	/** No journal file in use: the state directory cannot be written or the journal cannot be
	 * read; the dose is in memory only, retried every HAV_JOURNAL_RETRY_S. */
	HAV_JOURNAL_ALERT_DIR = 1u << 2,
	/** The journal read at open had damaged or implausible records (skipped; until restart). */
	HAV_JOURNAL_ALERT_DAMAGED = 1u << 3,
};

/** What a recovery found (hav_journal_scan_get). */
#define HAV_JOURNAL_SCAN_LIST 4
typedef struct hav_journal_scan {
	uint64_t bytes;            /**< bytes read */
	uint64_t records;          /**< records taken */
	size_t devices;            /**< devices with a dose in the table afterwards */
	uint64_t damaged_bytes;    /**< bytes in which no valid record starts (torn, flipped, foreign) */
	uint32_t regions;          /**< stretches of such bytes */
	uint64_t region_off[HAV_JOURNAL_SCAN_LIST]; /**< the first ones: offsets, bytes */
	uint64_t region_len[HAV_JOURNAL_SCAN_LIST];
	uint32_t implausible;      /**< records with a valid CRC refused for their values */
	uint64_t implausible_off[HAV_JOURNAL_SCAN_LIST];
	char implausible_why[2][128]; /**< the first two reasons ("dev-1: day 20990101 ...") */
	uint32_t overflow;         /**< records of devices beyond HAV_JOURNAL_DEVICES_MAX */
	uint32_t stale;            /**< devices whose latest record is of a day before yesterday */
} hav_journal_scan;

/** The journal's conditions now (hav_journal_health_get). */
typedef struct hav_journal_health {
	uint32_t alerts;           /**< enum hav_journal_alert bits raised now */
	char text[128];            /**< the most severe raised condition in words; "" when none */
	size_t devices;            /**< entries in the table */
	int writable;              /**< 1: a journal file is open for appending */
} hav_journal_health;

/**
 * Open (creating the journal if needed, and the directory when missing), recover, compact.
 * @param dir  state directory
 * @param err  one-line reason on failure
 * @return the journal, also when the directory cannot be written or the file read (then in
 *         memory, HAV_JOURNAL_ALERT_DIR raised, logged once); NULL with errno EINVAL when the
 *         journal's path holds anything but a regular file (err names it and its kind), ENOMEM,
 *         or ENAMETOOLONG
 */
hav_journal *hav_journal_open(const char *dir, char *err, size_t errlen);

/**
 * Recover a journal image in memory, as hav_journal_open would, without any file I/O or log
 * (the fuzz harnesses' and tests' entry point). The journal returned is not backed by a file:
 * lookups work, flushes write nothing.
 * @param buf    the image (any bytes); len  its size
 * @param now_s  the wall clock the days are checked against, s since the epoch
 * @param scan   receives what the scan found (may be NULL)
 * @return the journal, or NULL (ENOMEM; EINVAL when buf is NULL with len > 0)
 */
hav_journal *hav_journal_recover_buf(const void *buf, size_t len, int64_t now_s,
				     hav_journal_scan *scan);

/**
 * Recover a journal file read-only (no compaction, no log): like hav_journal_recover_buf.
 * @param path   the file (a regular file; anything else is refused without opening it)
 * @param err    one-line reason on failure
 * @return the journal, or NULL with errno (ENOENT, EINVAL not a regular file, EACCES, ...)
 */
hav_journal *hav_journal_recover_file(const char *path, int64_t now_s, hav_journal_scan *scan,
				      char *err, size_t errlen);

/** What the recovery at open found (zeroes for a fresh journal). Unlocked: call it before
 * anything else flushes (a flush's retried read writes it), as the tests do. */
void hav_journal_scan_get(const hav_journal *j, hav_journal_scan *out);

/**
 * The scan in one log line: "dose.journal: recovered 319 records of 13 devices; skipped 232
 * bytes of torn or corrupt data in 1 region (232 at 0); ..." (empty when nothing was skipped).
 * @return the length written (snprintf)
 */
int hav_journal_scan_line(const hav_journal_scan *s, const char *path, char *buf, size_t n);

/** Bytes of torn or corrupt data skipped at open (0 when the file was clean). Unlocked, as
 * hav_journal_scan_get. */
uint64_t hav_journal_dropped_bytes(const hav_journal *j);

/** The conditions now raised (alerts 0 and text "" for NULL). */
void hav_journal_health_get(hav_journal *j, hav_journal_health *out);

/**
 * Why a record with a valid CRC cannot be true: the device id is not valid, the day is not a
 * calendar date from 2000 on or lies after the local date of now_s, more samples are counted
 * than HAV_JOURNAL_DAY_S holds at HAV_SHM_FS_MAX (at the record's own rate, when it has one),
 * the rate is not 0 or a rate a stream may have, an energy sum is not finite, negative, or
 * more than its samples could hold at HAV_SHM_ABS_MAX, the running r.m.s. state is out of range
 * (a running mean square above what that level gives, a sub-block sum above its samples').
 * @return 0 when plausible, -ERANGE with why set
 */
int hav_journal_implausible(const hav_journal_rec *r, int64_t now_s, char *why, size_t whylen);

/**
 * Today's dose of a device.
 * @param day  dose day as YYYYMMDD (see hav_journal_day)
 * @return 0 with *out filled, -ENOENT when there is none for that day, -EINVAL bad argument
 */
int hav_journal_lookup(hav_journal *j, const char *device_id, int32_t day,
		       hav_exposure_state *out);

/**
 * Today's dose of a device for a stream at fs_hz: hav_journal_lookup, its counts rescaled from
 * the rate they were taken at to fs_hz (the tool's next stream may come at another rate, or
 * after havd's simulation: the dose's time and energy are what is kept, not the counts; the
 * current running-r.m.s. sub-block starts anew); a record without a rate (version 1) is read
 * at fs_hz. The counts must then fit in HAV_JOURNAL_DAY_S.
 * @param fs_hz  the stream's sample rate, Hz (> 0)
 * @param why    the reason when implausible (may be NULL)
 * @return 0, -ENOENT, -ERANGE (implausible at this rate: start from zero), -EINVAL
 */
int hav_journal_restore(hav_journal *j, const char *device_id, int32_t day, double fs_hz,
			hav_exposure_state *out, char *why, size_t whylen);

/**
 * Record a device's dose, its counts at fs_hz (in memory until the next flush; 0: a reset,
 * or a rate not known). A dose of nothing (no sample
 * counted or excluded) for a device the journal has no entry for takes no entry. When the
 * table is full, an entry of an earlier day, or of a device without a dose, that is already on
 * disk makes room; else the table grows up to HAV_JOURNAL_DEVICES_MAX.
 * @param device_id  hav_device_id_valid
 * @param day        dose day YYYYMMDD
 * @return 0, -ENOSPC (HAV_JOURNAL_DEVICES_MAX devices with a dose: logged once and raised as
 *         HAV_JOURNAL_ALERT_FULL until a flush with no refusal), -EINVAL
 */
int hav_journal_put(hav_journal *j, const char *device_id, int32_t day,
		    const hav_exposure_state *st, double fs_hz);

/**
 * Append the changed devices and fdatasync; compacts when the file passes 4 MiB; retries a
 * journal that could not be opened (every HAV_JOURNAL_RETRY_S). Waits for the disk, so havd
 * calls it from its store thread (store.h), never the publisher's. Failures are logged by the
 * journal itself, once per condition.
 * @return 0 or -errno of the failing call (the dose stays in memory, to be written next time)
 */
int hav_journal_flush(hav_journal *j);

/**
 * Flush (with one more attempt at a journal that could not be opened) and free (NULL-safe).
 * @return 0, or -errno when the dose of some device could not be written (logged)
 */
int hav_journal_close(hav_journal *j);

/**
 * The dose day of a wall-clock time: the local date of (t - rollover_min minutes).
 * @param t_s           seconds since the epoch
 * @param rollover_min  0..1439
 * @return YYYYMMDD
 */
int32_t hav_journal_day(int64_t t_s, int rollover_min);

/** Whether day is a calendar date YYYYMMDD from 2000 on (a dose day a record may carry). */
int hav_journal_day_valid(int32_t day);

#endif
