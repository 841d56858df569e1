// SPDX-License-Identifier: MIT
// Latest-state block: havd's latest exposure and set-point per device, read-only, seqlocked.
#ifndef HAV_STATE_ABI_H
#define HAV_STATE_ABI_H

/*
 * $HAV_RUNTIME_DIR/state.shm (mode 0644), for local consumers (an actuator's controller) that
 * want the latest values without DDS: open it O_RDONLY, mmap PROT_READ, MAP_SHARED, check the
 * header, then read entries with hav_state_read. havd is the only writer. Each entry is
 * guarded by a seqlock: seq is odd while havd writes the entry; a reader copies the entry
 * between two equal even reads of seq. Entries are claimed in order and never move; a device
 * that is gone keeps its last values (t_update_ns tells their age).
 */

#include <errno.h>
#include <stdatomic.h>
#include <stdint.h>
#include <string.h>

#define HAV_STATE_MAGIC   UINT64_C(0x3130415453564148) /**< "HAVSTA01" little endian */
#define HAV_STATE_VERSION 1u
#define HAV_STATE_DEVICES 64
#define HAV_STATE_FILE    "state.shm"

/** The values of one device (a plain copy: no atomics). */
typedef struct hav_state_values {
	char device_id[64];
	uint64_t t_update_ns;   /**< CLOCK_MONOTONIC of the update, ns */
	double ahw[3];          /**< m/s^2 r.m.s. today */
	double ahv;             /**< m/s^2 */
	double run_ahv;         /**< running 1-s vector r.m.s., m/s^2 */
	double a8;              /**< today's A(8) so far, m/s^2 */
	double points;          /**< HSE points */
	double exposure_time_s; /**< s counted today */
	uint32_t flags;         /**< validity flags of the last span */
	uint32_t is_sim;        /**< 1 when the values come from the simulation */
	char mode[16];          /**< absorber mode */
	double pressure_pa;     /**< set-point pressure, Pa */
	double target_f_i_hz;   /**< Hz, NaN when none */
	double f_op_hz;         /**< Hz, NaN when not tracked */
	double confidence;      /**< 0..1 */
} hav_state_values;

typedef struct hav_state_entry {
	_Atomic uint32_t seq;   /**< seqlock: odd while being written */
	uint32_t used;          /**< 1 once claimed */
	hav_state_values v;
} hav_state_entry;

typedef struct hav_state_shm {
	uint64_t magic;         /**< HAV_STATE_MAGIC */
	uint32_t version;       /**< HAV_STATE_VERSION */
	uint32_t entry_size;    /**< sizeof(hav_state_entry) */
	uint32_t n_entries;     /**< HAV_STATE_DEVICES */
	_Atomic uint32_t n_used;/**< entries claimed so far */
	uint64_t daemon_start_ns; /**< CLOCK_MONOTONIC at havd's start (changes on restart) */
	uint8_t reserved[32];
	hav_state_entry e[HAV_STATE_DEVICES];
} hav_state_shm;

/**
 * Copy entry i consistently.
 * @param m    the mapping (header checked by the caller)
 * @param i    0..n_used-1
 * @param out  receives the values
 * @return 0, -EAGAIN when havd kept writing during 100 attempts, -ENOENT when unused, -EINVAL
 */
static inline int hav_state_read(const hav_state_shm *m, unsigned i, hav_state_values *out)
{
	if (!m || !out || i >= HAV_STATE_DEVICES)
		return -EINVAL;
	for (int tries = 0; tries < 100; tries++) {
		const hav_state_entry *e = &m->e[i];
		uint32_t s0 = atomic_load_explicit(&e->seq, memory_order_acquire);
		if (s0 & 1u)
			continue;
		if (!e->used)
			return -ENOENT;
		memcpy(out, (const void *)&e->v, sizeof *out);
		atomic_thread_fence(memory_order_acquire);
		if (atomic_load_explicit(&e->seq, memory_order_relaxed) == s0) {
			out->device_id[sizeof out->device_id - 1] = 0;
			out->mode[sizeof out->mode - 1] = 0;
			return 0;
		}
	}
	return -EAGAIN;
}

#endif
