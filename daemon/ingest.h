// SPDX-License-Identifier: MIT
// havd side of the shared-memory ingest: listen, attach (validate + map), read, detect hang-ups.
#ifndef HAV_INGEST_H
#define HAV_INGEST_H

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include "havtune/shm_abi.h"

/** Why a stream was found broken by hav_ingest_read (the main loop logs it). */
enum hav_ingest_fault {
	HAV_INGEST_OK = 0,
	HAV_INGEST_BAD_INDEX = 1, /**< write index moved backwards or more than capacity ahead */
	HAV_INGEST_BAD_SEQ = 2,   /**< a frame's seq is not its index */
	HAV_INGEST_BAD_TIME = 3,  /**< a frame's t_ns is before an earlier frame's */
	HAV_INGEST_FUTURE_TIME = 4, /**< a frame's t_ns is beyond now + HAV_SHM_T_AHEAD_MAX_NS */
};

/** The geometry copied privately at attach. */
typedef struct hav_ingest_geom {
	char device_id[HAV_SHM_DEVICE_MAX];
	char operator_id[HAV_SHM_OPERATOR_MAX]; /**< "" none, else hav_operator_id_valid */
	double fs_hz;        /**< Hz */
	double range;        /**< m/s^2, 0 unknown */
	unsigned present;    /**< slot mask */
	int8_t channel_map[6];
	uint32_t capacity;   /**< frames */
	pid_t pid;           /**< peer credentials of the connection */
	uid_t uid;
} hav_ingest_geom;

/** One attached stream. Fields are the ingest module's; read them, do not write them. */
typedef struct hav_ingest_stream {
	hav_ingest_geom g;
	int sock;                   /**< the set-up connection, open for the stream's life */
	void *map;
	size_t size;
	hav_shm_prod *prod;
	hav_shm_cons *cons;
	const hav_shm_frame *ring;
	uint32_t mask;
	uint64_t ridx;              /**< havd's own read index */
	uint64_t frames;            /**< frames consumed */
	uint64_t nonfinite;         /**< samples replaced by NaN (non-finite, > HAV_SHM_ABS_MAX, fault) */
	uint64_t bad_pressure;      /**< pressures ignored (flagged, but non-finite or beyond
				     *   HAV_SHM_PRESSURE_MIN..MAX) */
	uint64_t last_t_ns;         /**< t_ns of the last frame read (0: that frame had none) */
	uint64_t t_prev_ns;         /**< largest non-zero t_ns read: the next may not be below */
	uint64_t fault_t_ns;        /**< the offending t_ns (BAD_TIME, FUTURE_TIME) */
	int doorbell;               /**< eventfd the producer rings at span ends, or -1 */
	uint32_t span_frames;       /**< frames per processing span (for cons.wake_idx), or 0 */
	enum hav_ingest_fault fault;/**< set by hav_ingest_read when it returns -EPROTO */
	uint64_t fault_at;          /**< index where the fault was seen */
} hav_ingest_stream;

/**
 * Bind and listen on a SOCK_SEQPACKET Unix socket (an old socket file is replaced).
 * @param path  socket path, < 108 bytes
 * @param mode  file mode of the socket, e.g. 0660
 * @return listening fd (non-blocking, close-on-exec) or -errno with err set
 */
int hav_ingest_listen(const char *path, unsigned mode, char *err, size_t errlen);

/**
 * Receive a producer's hello on a new connection, check its credentials, seals and geometry,
 * and map the ring. On failure nothing stays mapped; the caller answers with hav_ingest_reply.
 * @param conn  accepted connection (blocking reads with a short timeout are set here)
 * @param s     filled on success (s->sock = conn)
 * @return 0, or -EACCES (credentials), -EPROTO (bad hello), -EINVAL (bad geometry, seals or
 *         size), -errno of a system call; err says why in one line
 */
int hav_ingest_attach(int conn, hav_ingest_stream *s, char *err, size_t errlen);

/**
 * Answer a hello.
 * @param status    0 accepted or a negative errno
 * @param slot      havd's stream number
 * @param msg       one line (truncated to 111 bytes)
 * @param doorbell  eventfd handed to the producer (-1: none)
 * @return 0 or -errno
 */
int hav_ingest_reply(int conn, int status, uint32_t slot, const char *msg, int doorbell);

/**
 * Create the stream's doorbell (an eventfd) and arm it for spans of span_frames frames.
 * @param span_frames  frames per processing span, >= 1
 * @return 0 or -errno (the stream then works by polling)
 */
int hav_ingest_doorbell(hav_ingest_stream *s, uint32_t span_frames);

/**
 * Copy up to max frames out of the ring into HAV_CH_COUNT-float frames and release them to the
 * producer. Real-time safe: no allocation, no system call, no lock. Absent slots read 0;
 * non-finite samples, samples beyond HAV_SHM_ABS_MAX and frames flagged FAULT read NaN (the
 * pipeline's validity stage flags and excludes them). A frame whose t_ns (when not 0) is below
 * an earlier frame's, or more than HAV_SHM_T_AHEAD_MAX_NS ahead of now_ns, is a protocol
 * violation like a bad seq: the frames before it are taken, it and the rest are not.
 * @param out     room for max frames of 6 floats
 * @param now_ns  CLOCK_MONOTONIC now, ns (0: no check against the clock)
 * @return frames copied (0 when the ring is empty), or -EPROTO when the producer broke the
 *         protocol (s->fault says how, s->fault_at where; the frames before it were copied:
 *         s->ridx moved by their count; the stream must then be closed)
 */
ssize_t hav_ingest_read_at(hav_ingest_stream *s, float *out, size_t max, uint64_t now_ns);

/**
 * hav_ingest_read_at, and the frames' measured absorber pressures. A pressure counts when its
 * frame has HAV_SHM_FRAME_PRESSURE and it is finite and within HAV_SHM_PRESSURE_MIN..MAX
 * (whatever HAV_SHM_FRAME_FAULT says of the accelerations); a flagged one that is not is
 * counted in s->bad_pressure and ignored (the stream carries on). Real-time safe.
 * @param pressure  room for max pressures, Pa (NaN: none for that frame), or NULL
 * @return as hav_ingest_read_at; pressure[0..return) is written
 */
ssize_t hav_ingest_read_p(hav_ingest_stream *s, float *out, float *pressure, size_t max,
			  uint64_t now_ns);

/** hav_ingest_read_at without the check against the clock (now_ns = 0). */
ssize_t hav_ingest_read(hav_ingest_stream *s, float *out, size_t max);

/** Frames waiting in the ring (0 if the write index is wild). Real-time safe. */
uint64_t hav_ingest_pending(const hav_ingest_stream *s);

/** Frames the producer says it dropped (ring full). */
uint64_t hav_ingest_dropped(const hav_ingest_stream *s);

/**
 * Look at the connection without blocking.
 * @return 0 still attached, 1 clean detach (goodbye received, or hang-up after it),
 *         -EPIPE the producer went away without a goodbye (crash), -EPROTO garbage on the socket
 */
int hav_ingest_check(hav_ingest_stream *s);

/** Unmap and close; safe on a stream whose attach failed (sock = -1, map = NULL). */
void hav_ingest_close(hav_ingest_stream *s);

/** "bad write index", "bad frame sequence", ... */
const char *hav_ingest_fault_name(enum hav_ingest_fault f);

#endif
