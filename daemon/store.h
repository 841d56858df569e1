// SPDX-License-Identifier: MIT
// havd's store thread: everything of the daemon that waits for the disk.
#ifndef HAV_STORE_H
#define HAV_STORE_H

/*
 * The dose journal's flush (fdatasync), the operator sessions' snapshot (sessions.state: fsync,
 * rename, directory fsync) and the tuners' learned states (tuner-DEV.state: the same) run on a
 * thread of their own, at normal priority, so that the publisher thread, which hands every
 * span's exposure to DDS, never waits for the disk (it did, once a second: bench_havd.sh saw
 * every stream's span that ended during the flush published ~1 ms late on an ext4 disk; an SD
 * card's sync takes tens of milliseconds). The publisher only copies memory into it:
 *
 * - hav_store_kick, at every flush interval: the journal's flush (the journal's own locking
 *   lets the publisher go on putting doses meanwhile, journal.h) and the newest sessions image
 *   (hav_sessions_image), which replaces one not yet written; an image that fails to be
 *   written is kept and tried again at the next kick, unless a newer one came.
 * - hav_store_tuner: a device's learned state, the newest replacing one not yet written, written
 *   at once (before the round's journal flush); a write that fails is tried again retry_s later
 *   (at the first kick after), until it works or a newer state comes. Until it is written, a
 *   device that attaches again starts from it (hav_store_tuner_peek), not from its file. Failures are logged when they start and when they end, and raised
 *   for the status (hav_store_tuner_alert).
 *
 * hav_store_stop writes everything posted before it (the journal flushed once more) and ends
 * the thread. The store's lock inherits priority (the publisher runs SCHED_FIFO), and nothing
 * is logged or waited for while it is held. Never call from the RT thread.
 */

#include <stddef.h>

#include "journal.h"

typedef struct hav_store hav_store;

/**
 * Start the thread.
 * @param j          the dose journal, flushed at each kick (not owned)
 * @param state_dir  where the tuner states go
 * @return the store, or NULL with errno set (the thread could not be started)
 */
hav_store *hav_store_start(hav_journal *j, const char *state_dir);

/**
 * Flush the journal, and write a sessions image when one is given: image (malloc'd, from
 * hav_sessions_image) is taken over, NULL for none; path is where it goes. Does not wait.
 */
void hav_store_kick(hav_store *st, const char *path, void *image, size_t len);

/**
 * Write a device's learned tuner state (the blob is copied). Does not wait.
 * @param retry_s  after a failed write, try again this much later
 * @return 0, -EINVAL (bad id or length), -ENOSPC (4096 devices' states waiting
 *         or failing at once), -ENOMEM
 */
int hav_store_tuner(hav_store *st, const char *device_id, const void *blob, size_t len,
		    double retry_s);

/**
 * The newest tuner state handed over for a device and not yet written (waiting, being written
 * or failing): what a device that attaches again must start from rather than its file.
 * @return 0 with the blob, -ENOENT (its file is the newest), -ENOSPC (cap too small), -EINVAL
 */
int hav_store_tuner_peek(hav_store *st, const char *device_id, void *blob, size_t cap,
			 size_t *len);

/**
 * While any device's tuner state fails to be written: 1, with the latest failure's text of a
 * device still failing ("tuner state of DEV not saved: PATH: REASON", cut to n); else 0.
 */
int hav_store_tuner_alert(hav_store *st, char *text, size_t n);

/** Write everything posted, flush the journal, end the thread and free the store. NULL: no-op. */
void hav_store_stop(hav_store *st);

#endif
