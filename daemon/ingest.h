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

/** Who is at the other end of a connection (SO_PEERCRED). */
typedef struct hav_ingest_peer {
	pid_t pid;
	uid_t uid;
	gid_t gid;             /**< primary group */
	int via_group;         /**< 1: allowed as a member of havd's group (primary or supplementary) */
} hav_ingest_peer;

/** The geometry copied privately at attach. */
typedef struct hav_ingest_geom {
	char device_id[HAV_SHM_DEVICE_MAX];
	char operator_id[HAV_SHM_OPERATOR_MAX]; /**< "" none, else hav_operator_id_valid */
	int64_t calib_time_s;       /**< last field calibration check, Unix time, s; 0 none */
	double calib_deviation_pct; /**< its level deviation, %; NaN when none */
	/* the handle sensor (a first-version header, HAV_SHM_HEADER_SIZE_V1: "", 0, unknown) */
	char sensor_model[HAV_SHM_SENSOR_MODEL_MAX]; /**< "" unknown, else hav_model_valid */
	float sensitivity_mv[3];    /**< per handle axis x, y, z, mV per m/s^2; 0 unknown */
	uint32_t mounting;          /**< enum hav_shm_mounting */
	double fs_hz;        /**< Hz */
	double range;        /**< m/s^2, 0 unknown */
	unsigned present;    /**< slot mask */
	int8_t channel_map[6];
	uint32_t capacity;   /**< frames */
	pid_t pid;           /**< peer credentials of the connection */
	uid_t uid;
	gid_t gid;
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
	uint64_t bad_frames;        /**< frames with a sample replaced by NaN or a pressure
				     *   ignored, each counted once (the status's bad_frames) */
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
 * Whether the peer of a connection may produce: root, havd's own user, or a member of havd's
 * group, as its primary group or a supplementary one (SO_PEERGROUPS, Linux >= 4.13; on an
 * older kernel only the primary group counts). Never blocks.
 * @param peer  filled (also when refused, for the log)
 * @return 0 allowed, -EACCES not (err names pid, uid and gid), -errno of getsockopt
 */
int hav_ingest_peer_check(int conn, hav_ingest_peer *peer, char *err, size_t errlen);

/**
 * Take a producer's hello from a connection if it has come, then check its credentials
 * (hav_ingest_peer_check: after the hello is read, so that a refused peer can read the reply
 * before the close), seals and geometry, and map the ring. Never blocks: a connection
 * whose hello has not arrived yet gives -EAGAIN and can be tried again when it is readable
 * (the caller keeps the deadline: hav_ingest_lobby). On failure nothing stays mapped; the
 * caller answers with hav_ingest_reply.
 * @param conn  accepted connection
 * @param s     filled on success (s->sock = conn)
 * @return 0, -EAGAIN (no hello yet; err untouched), -EACCES (credentials), -EPROTO (bad
 *         hello, or the peer hung up), -EINVAL (bad geometry, seals or size), -errno of a
 *         system call; err says why in one line, peer ids escaped (havtune/ids.h)
 */
int hav_ingest_attach(int conn, hav_ingest_stream *s, char *err, size_t errlen);

/** Connections that may wait for their hello at once; beyond it the oldest is refused. */
#define HAV_INGEST_WAIT_MAX 64
/** How long a connection may take to send its hello, ns. */
#define HAV_INGEST_HELLO_NS UINT64_C(1000000000)

/** A connection waiting for its hello. */
typedef struct hav_ingest_waiting {
	int fd;
	uint64_t since_ns;     /**< CLOCK_MONOTONIC when it was accepted, ns */
	hav_ingest_peer peer;
} hav_ingest_waiting;

/**
 * The connections accepted but not yet attached, oldest first, each with its own deadline, so
 * that a silent or slow client never holds up the main loop or another producer: the main
 * loop polls them with everything else and calls hav_ingest_attach when one is readable.
 * Plain data, main thread only.
 */
typedef struct hav_ingest_lobby {
	hav_ingest_waiting w[HAV_INGEST_WAIT_MAX];
	unsigned n;
} hav_ingest_lobby;

/** An empty lobby. */
void hav_ingest_lobby_init(hav_ingest_lobby *l);

/**
 * Let a connection wait for its hello. When HAV_INGEST_WAIT_MAX already wait, the oldest is
 * taken out first and handed back in *evicted for the caller to refuse and close.
 * @param now_ns  CLOCK_MONOTONIC, ns
 * @return 1 when *evicted was filled, else 0
 */
int hav_ingest_lobby_add(hav_ingest_lobby *l, int fd, const hav_ingest_peer *peer,
			 uint64_t now_ns, hav_ingest_waiting *evicted);

/** Take entry i out (the later ones move down by one); its fd is the caller's. */
void hav_ingest_lobby_remove(hav_ingest_lobby *l, unsigned i);

/**
 * Index of a connection whose deadline (since_ns + HAV_INGEST_HELLO_NS) has passed, or -1.
 * @param now_ns  CLOCK_MONOTONIC, ns
 */
int hav_ingest_lobby_expired(const hav_ingest_lobby *l, uint64_t now_ns);

/**
 * Milliseconds until the nearest deadline (0 if one has passed), at most cap_ms.
 * @param now_ns  CLOCK_MONOTONIC, ns
 */
int hav_ingest_lobby_timeout_ms(const hav_ingest_lobby *l, uint64_t now_ns, int cap_ms);

/** Close every waiting connection (at exit). */
void hav_ingest_lobby_close_all(hav_ingest_lobby *l);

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
