// SPDX-License-Identifier: MIT
// Today's dose per device: an append-only journal of CRC-checked records in the state directory.
#ifndef HAV_JOURNAL_H
#define HAV_JOURNAL_H

/*
 * $HAV_STATE_DIR/dose.journal holds fixed-size records {magic, version, seq, wall time, dose day,
 * device id, hav_exposure_state, CRC-32}. hav_journal_put only updates an in-memory table;
 * hav_journal_flush appends one record per changed device and fdatasync()s, which the daemon
 * calls at least once a second (so SIGKILL or power loss loses at most that). At open the file
 * is read up to the first record that is short or fails its magic or CRC (a torn write or a
 * corruption): that tail is dropped with a warning, never trusted, and the file is compacted to
 * one record per device (written to a temporary file, fsync'd, renamed over, directory fsync'd).
 * Thread safe (one mutex); never call from the RT thread.
 */

#include <stddef.h>
#include <stdint.h>

#include "exposure.h"

typedef struct hav_journal hav_journal;

/** Most devices the journal tracks. */
#define HAV_JOURNAL_DEVICES 128

/**
 * Open (creating the directory's journal if needed), recover and compact.
 * @param dir  state directory (must exist)
 * @param err  one-line reason on failure
 * @return the journal, or NULL with errno set
 */
hav_journal *hav_journal_open(const char *dir, char *err, size_t errlen);

/** Bytes of torn or corrupt tail dropped at open (0 when the file was clean). */
uint64_t hav_journal_dropped_bytes(const hav_journal *j);

/**
 * Today's dose of a device.
 * @param day  dose day as YYYYMMDD (see hav_journal_day)
 * @return 0 with *out filled, -ENOENT when there is none for that day, -EINVAL bad argument
 */
int hav_journal_lookup(hav_journal *j, const char *device_id, int32_t day,
		       hav_exposure_state *out);

/**
 * Record a device's dose (in memory until the next flush).
 * @return 0, -ENOSPC (table full), -EINVAL
 */
int hav_journal_put(hav_journal *j, const char *device_id, int32_t day,
		    const hav_exposure_state *st);

/** Append the changed devices and fdatasync; compacts when the file passes 4 MiB. 0 or -errno. */
int hav_journal_flush(hav_journal *j);

/** Flush and free (NULL-safe). */
void hav_journal_close(hav_journal *j);

/**
 * The dose day of a wall-clock time: the local date of (t - rollover_min minutes).
 * @param t_s           seconds since the epoch
 * @param rollover_min  0..1439
 * @return YYYYMMDD
 */
int32_t hav_journal_day(int64_t t_s, int rollover_min);


#endif
