// SPDX-License-Identifier: MIT
// Shared-memory ABI between producers (acquisition drivers, havreplay --to-daemon) and havd.
#ifndef HAV_SHM_ABI_H
#define HAV_SHM_ABI_H

/*
 * One producer = one device = one sealed memfd holding
 *
 *   offset 0                      struct hav_shm_header  (geometry; written once by the producer
 *                                                         before attach, copied by havd at attach)
 *   offset HAV_SHM_PROD_OFFSET    struct hav_shm_prod    (cache line written only by the producer)
 *   offset HAV_SHM_CONS_OFFSET    struct hav_shm_cons    (cache line written only by havd)
 *   offset HAV_SHM_RING_OFFSET    struct hav_shm_frame[capacity]
 *
 * Indices are free-running 64-bit frame counts: frame i lives in slot i & (capacity - 1).
 * The producer writes frames [write_idx, ...), then stores write_idx with release; havd loads it
 * with acquire, reads the frames, then stores read_idx with release. The producer never waits:
 * when write_idx - read_idx == capacity the frame is dropped and counted in prod.dropped.
 * havd trusts nothing in the mapping: it keeps its own read index, rejects a write index that
 * moves backwards or more than capacity ahead, checks each frame's seq against its index and
 * copies the header privately at attach.
 *
 * Set-up: the producer connects a SOCK_SEQPACKET Unix socket to $HAV_RUNTIME_DIR/producer.sock
 * and sends one struct hav_shm_hello with the memfd (sealed F_SEAL_SHRINK | F_SEAL_GROW |
 * F_SEAL_SEAL) in SCM_RIGHTS; havd answers one struct hav_shm_reply. The connection then stays
 * open for the life of the stream: its hang-up tells each side that the other has gone. A clean
 * detach sends HAV_SHM_MSG_BYE first, so havd can tell a detach from a crash.
 *
 * Doorbell: havd's reply carries an eventfd in SCM_RIGHTS and keeps cons.wake_idx at the
 * index whose frame completes its next processing span. A producer whose write moves
 * write_idx from below wake_idx to at or above it writes 1 to the eventfd, so havd processes
 * the span at once instead of at its next poll (1 ms by default). The doorbell is optional on
 * both sides: without it havd polls.
 *
 * Absorber pressure (optional, same ABI version): a frame may carry the absorber's measured
 * air pressure in pressure_pa, valid only when its HAV_SHM_FRAME_PRESSURE flag is set. A
 * producer without a pressure sensor leaves the flag clear (the field is then ignored; an
 * older producer writes 0 there and never sets the flag). havd takes a pressure that is finite
 * and within [HAV_SHM_PRESSURE_MIN, HAV_SHM_PRESSURE_MAX]; any other is ignored and counted
 * as a bad sample, and the stream carries on. The tuner of the device gets the last valid
 * pressure of each processing span (none in the span: it models the pressure from its own
 * commands), which enables its actuator watch.
 */

#include <errno.h>
#include <stdalign.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include <havtune/api.h>

#define HAV_SHM_MAGIC       UINT64_C(0x3130524853564148) /**< "HAVSHR01" little endian */
#define HAV_SHM_VERSION     1u
#define HAV_SHM_CACHELINE   64
#define HAV_SHM_DEVICE_MAX  64        /**< device id bytes including the NUL */
#define HAV_SHM_OPERATOR_MAX 48       /**< operator id bytes including the NUL */
#define HAV_SHM_CAP_MIN     256u      /**< smallest ring, frames (power of two) */
#define HAV_SHM_CAP_MAX     (1u << 22) /**< largest ring, frames (power of two) */
#define HAV_SHM_FS_MIN      1000.0    /**< accepted sample rates, Hz */
#define HAV_SHM_FS_MAX      100000.0
#define HAV_SHM_RANGE_MAX   1.0e6     /**< largest declared full scale, m/s^2 */
/** A sample whose magnitude exceeds this is treated as non-finite (flagged, excluded), m/s^2. */
#define HAV_SHM_ABS_MAX     1.0e6f
/** Largest lead of a frame's t_ns over havd's CLOCK_MONOTONIC when it reads the frame, ns
 * (room for a sample clock's drift over days; CLOCK_REALTIME, for one, is decades ahead). */
#define HAV_SHM_T_AHEAD_MAX_NS UINT64_C(60000000000)
/** Accepted measured absorber pressures (HAV_SHM_FRAME_PRESSURE), Pa; others are ignored. */
#define HAV_SHM_PRESSURE_MIN (-1.0e3f)
#define HAV_SHM_PRESSURE_MAX 1.0e7f
#define HAV_SHM_CALIB_DEV_MIN (-100.0f) /**< accepted calibration deviations, % */
#define HAV_SHM_CALIB_DEV_MAX 1000.0f
#define HAV_SHM_CALIB_AHEAD_S 86400     /**< a check may lie this far after havd's clock, s */
#define HAV_SHM_SOCKET_NAME "producer.sock"
/** header_size of the first version of the header (up to calib_deviation_pct): havd takes it
 *  too, with the instrument unknown */
#define HAV_SHM_HEADER_SIZE_V1 200u
#define HAV_SHM_SENSOR_MODEL_MAX 32     /**< sensor model bytes including the NUL */
#define HAV_SHM_SENSITIVITY_MIN 1.0e-3f /**< accepted sensitivities, mV per m/s^2 (or 0) */
#define HAV_SHM_SENSITIVITY_MAX 1.0e5f

/** How the handle's sensor is fixed (ISO 5349-2 §6.1, Annex D): header field mounting. */
enum hav_shm_mounting {
	HAV_SHM_MOUNT_UNKNOWN = 0,  /**< "unknown": not said */
	HAV_SHM_MOUNT_ADAPTOR,      /**< "adaptor": held between hand and handle (ISO 5349-2 D.3) */
	HAV_SHM_MOUNT_CLAMP,        /**< "clamp": a clamp or band on the handle */
	HAV_SHM_MOUNT_STUD,         /**< "stud": screwed to a stud in the handle */
	HAV_SHM_MOUNT_ADHESIVE,     /**< "adhesive": cemented or glued */
	HAV_SHM_MOUNT_MAGNET,       /**< "magnet": a magnetic base */
	HAV_SHM_MOUNTINGS
};

/** Slots of a frame's a[] and bits of the header's present mask (bit i = slot i). */
enum hav_shm_slot {
	HAV_SHM_SLOT_X = 0, HAV_SHM_SLOT_Y, HAV_SHM_SLOT_Z,             /**< handle axes */
	HAV_SHM_SLOT_BODY_X, HAV_SHM_SLOT_BODY_Y, HAV_SHM_SLOT_BODY_Z,  /**< drill body axes */
	HAV_SHM_SLOTS
};
#define HAV_SHM_PRESENT_HANDLE 0x07u /**< the three handle slots */
#define HAV_SHM_PRESENT_BODY   0x38u /**< the three body slots */

/** Frame flags (set by the producer). */
enum hav_shm_frame_flag {
	HAV_SHM_FRAME_GAP   = 1u << 0, /**< frames were lost before this one (acquisition overrun) */
	HAV_SHM_FRAME_FAULT = 1u << 1, /**< the sensor reported a fault: samples are not valid
					*   (the accelerations; pressure_pa has its own flag) */
	HAV_SHM_FRAME_PRESSURE = 1u << 2, /**< pressure_pa holds a measured pressure */
};

/** One frame: 48 bytes. */
typedef struct hav_shm_frame {
	/** sample time, ns, CLOCK_MONOTONIC of the producer's host (the host havd runs on),
	 *  non-decreasing within the stream and at most HAV_SHM_T_AHEAD_MAX_NS ahead of havd's
	 *  clock; or 0: no time for this frame (not checked). A frame that breaks this is a
	 *  protocol violation: havd takes the frames before it and disconnects the stream. */
	uint64_t t_ns;
	uint64_t seq;    /**< must equal the frame's free-running index */
	uint32_t flags;  /**< enum hav_shm_frame_flag */
	float a[HAV_SHM_SLOTS]; /**< acceleration per enum hav_shm_slot, m/s^2; absent ones ignored */
	/** measured absorber air pressure (the tuner's effective pressure), Pa,
	 *  HAV_SHM_PRESSURE_MIN..HAV_SHM_PRESSURE_MAX, finite; read only when flags has
	 *  HAV_SHM_FRAME_PRESSURE (was uint32_t reserved, left 0: no pressure) */
	float pressure_pa;
} hav_shm_frame;

/** Immutable geometry, written before attach. */
typedef struct hav_shm_header {
	uint64_t magic;          /**< HAV_SHM_MAGIC */
	uint32_t version;        /**< HAV_SHM_VERSION */
	/** sizeof(hav_shm_header) (256); havd also takes HAV_SHM_HEADER_SIZE_V1 from an older
	 *  producer, copying only those bytes (the instrument below then unknown) */
	uint32_t header_size;
	uint32_t frame_size;     /**< sizeof(hav_shm_frame) */
	uint32_t capacity;       /**< frames in the ring, power of two, CAP_MIN..CAP_MAX */
	uint64_t ring_offset;    /**< HAV_SHM_RING_OFFSET */
	uint64_t total_size;     /**< ring_offset + capacity * frame_size, bytes */
	double fs_hz;            /**< sample rate, Hz, FS_MIN..FS_MAX */
	double range;            /**< declared sensor full scale, m/s^2, 0 (unknown)..RANGE_MAX */
	uint32_t present;        /**< mask of present slots (bit = enum hav_shm_slot), 1..0x3f */
	int8_t channel_map[HAV_SHM_SLOTS]; /**< sensor channel per slot, -1 absent (information) */
	uint8_t reserved0[2];
	char device_id[HAV_SHM_DEVICE_MAX]; /**< NUL-terminated, [A-Za-z0-9._-], 1..63 chars */
	uint64_t producer_start_ns; /**< CLOCK_MONOTONIC when the producer created the ring, ns */
	/** who holds the tool, as the producer knows it (a badge reader at the tool): "" none,
	 *  else NUL-terminated, the device id's syntax, not "unassigned"; a command assignment
	 *  overrides it (was reserved, left 0 by older producers: none) */
	char operator_id[HAV_SHM_OPERATOR_MAX];
	/** the sensor chain's last field calibration check, as the producer has it on record
	 *  (havacq --check-calibration): when, Unix time, s, 0 none (was reserved, left 0 by
	 *  older producers: none); else at most a day after havd's clock */
	uint32_t calib_time_s;
	/** that check's level deviation from the reference, %, finite, -100..1000; 0 when
	 *  calib_time_s is 0 */
	float calib_deviation_pct;
	/* --- the instrument (added after HAV_SHM_HEADER_SIZE_V1; a header of that size has
	 *     none: havd takes these fields as unknown) --- */
	/** the handle sensor's model as the producer knows it (its configuration): "" unknown,
	 *  else NUL-terminated, HAV_MODEL_RULE (havtune/ids.h) within 31 characters */
	char sensor_model[HAV_SHM_SENSOR_MODEL_MAX];
	/** the handle sensor's sensitivity per handle axis x, y, z, mV per m/s^2: 0 unknown
	 *  (a digital sensor has none), else finite, HAV_SHM_SENSITIVITY_MIN..MAX */
	float sensitivity_mv[3];
	/** how the handle sensor is mounted: enum hav_shm_mounting */
	uint32_t mounting;
	uint8_t reserved1[8];    /**< 0 */
} hav_shm_header;

/** Written only by the producer. */
typedef struct hav_shm_prod {
	alignas(HAV_SHM_CACHELINE) _Atomic uint64_t write_idx; /**< frames published */
	_Atomic uint64_t dropped;      /**< frames dropped because the ring was full */
	_Atomic uint64_t heartbeat_ns; /**< CLOCK_MONOTONIC at the producer's last write, ns */
} hav_shm_prod;

/** Written only by havd. */
typedef struct hav_shm_cons {
	alignas(HAV_SHM_CACHELINE) _Atomic uint64_t read_idx; /**< frames consumed */
	_Atomic uint64_t heartbeat_ns; /**< CLOCK_MONOTONIC at havd's last pass over the ring, ns */
	_Atomic uint32_t state;        /**< enum hav_shm_cons_state */
	_Atomic uint64_t wake_idx;     /**< ring the doorbell when write_idx reaches this */
} hav_shm_cons;

/** What havd says about a stream in cons.state. */
enum hav_shm_cons_state { HAV_SHM_CONS_NONE = 0, HAV_SHM_CONS_ATTACHED = 1, HAV_SHM_CONS_REJECTED = 2 };

#define HAV_SHM_PROD_OFFSET 256u
#define HAV_SHM_CONS_OFFSET 320u
#define HAV_SHM_RING_OFFSET 384u

_Static_assert(sizeof(hav_shm_frame) == 48, "frame ABI");
_Static_assert(offsetof(hav_shm_frame, pressure_pa) == 44, "frame ABI: pressure_pa");
_Static_assert(sizeof(hav_shm_header) <= HAV_SHM_PROD_OFFSET, "header ABI");
_Static_assert(offsetof(hav_shm_header, operator_id) == 144, "header ABI: operator_id");
_Static_assert(offsetof(hav_shm_header, calib_time_s) == 192, "header ABI: calib_time_s");
_Static_assert(offsetof(hav_shm_header, calib_deviation_pct) == 196, "header ABI: calib_deviation_pct");
_Static_assert(offsetof(hav_shm_header, sensor_model) == HAV_SHM_HEADER_SIZE_V1,
	       "header ABI: the instrument follows the first version's header");
_Static_assert(offsetof(hav_shm_header, sensitivity_mv) == 232, "header ABI: sensitivity_mv");
_Static_assert(offsetof(hav_shm_header, mounting) == 244, "header ABI: mounting");
_Static_assert(sizeof(hav_shm_header) == HAV_SHM_PROD_OFFSET, "header ABI: 256 bytes");
_Static_assert(sizeof(hav_shm_prod) == HAV_SHM_CACHELINE, "prod line");
_Static_assert(sizeof(hav_shm_cons) == HAV_SHM_CACHELINE, "cons line");

/** Socket messages (SOCK_SEQPACKET, one struct per message). */
enum hav_shm_msg { HAV_SHM_MSG_HELLO = 1, HAV_SHM_MSG_REPLY = 2, HAV_SHM_MSG_BYE = 3 };

/** Producer -> havd, with the memfd in SCM_RIGHTS. */
typedef struct hav_shm_hello {
	uint32_t magic;    /**< (uint32_t)HAV_SHM_MAGIC */
	uint32_t type;     /**< HAV_SHM_MSG_HELLO or HAV_SHM_MSG_BYE */
	uint32_t version;  /**< HAV_SHM_VERSION */
	uint32_t reserved;
	uint64_t size;     /**< memfd size, bytes */
} hav_shm_hello;

/** havd -> producer, with the doorbell eventfd in SCM_RIGHTS when accepted. */
typedef struct hav_shm_reply {
	uint32_t magic;    /**< (uint32_t)HAV_SHM_MAGIC */
	uint32_t type;     /**< HAV_SHM_MSG_REPLY */
	int32_t status;    /**< 0 accepted, or a negative errno */
	uint32_t slot;     /**< havd's stream number (information) */
	char message[112]; /**< one line: why it was refused, or "attached" */
} hav_shm_reply;

/**
 * The ABI's rules for a stream's settings, in one place: the producer library checks them
 * before it attaches, havd checks the header it receives against them.
 * @param device_id  havtune/ids.h: HAV_DEVICE_ID_RULE
 * @param fs_hz      sample rate, Hz, HAV_SHM_FS_MIN..HAV_SHM_FS_MAX
 * @param range      declared sensor full scale, m/s^2, 0 (unknown)..HAV_SHM_RANGE_MAX
 * @param present    mask of present slots, 1..0x3f
 * @param capacity   ring frames, a power of two, HAV_SHM_CAP_MIN..HAV_SHM_CAP_MAX
 * @param err        receives "field: value is ... (expected ...)" on failure
 * @return 0, or -EINVAL
 */
HAV_API int hav_shm_stream_check(const char *device_id, double fs_hz, double range,
				 uint32_t present, uint32_t capacity, char *err, size_t errlen);

/**
 * The ABI's rule for the calibration fields of the header, for both sides as above.
 * @param time_s         the check's Unix time, s; 0: none on record
 * @param deviation_pct  its level deviation, %, HAV_SHM_CALIB_DEV_MIN..MAX, finite; 0 when
 *                       time_s is 0
 * @param now_s          the checking side's clock (Unix time, s): time_s may be at most
 *                       HAV_SHM_CALIB_AHEAD_S after it
 * @param err            receives "calib_...: value is ... (expected ...)" on failure
 * @return 0, or -EINVAL
 */
HAV_API int hav_shm_calib_check(uint32_t time_s, float deviation_pct, int64_t now_s, char *err,
				size_t errlen);

/**
 * The ABI's rule for the instrument fields of the header, for both sides as above.
 * @param model           the sensor_model field: NUL-terminated within cap bytes, "" or
 *                        HAV_MODEL_RULE within HAV_SHM_SENSOR_MODEL_MAX - 1 characters
 * @param cap             bytes of model that may be read (the field's size)
 * @param sensitivity_mv  three sensitivities, mV per m/s^2: each 0 or finite within
 *                        HAV_SHM_SENSITIVITY_MIN..HAV_SHM_SENSITIVITY_MAX
 * @param mounting        enum hav_shm_mounting, below HAV_SHM_MOUNTINGS
 * @param err             receives "sensor_model: ..." (or the field at fault) on failure
 * @return 0, or -EINVAL
 */
HAV_API int hav_shm_instrument_check(const char *model, size_t cap, const float sensitivity_mv[3],
				     uint32_t mounting, char *err, size_t errlen);

/** "unknown", "adaptor", "clamp", "stud", "adhesive", "magnet" (enum hav_shm_mounting), or
 *  NULL for any other value. */
HAV_API const char *hav_shm_mounting_name(uint32_t mounting);

/** The mounting of a name as above, or -1. */
HAV_API int hav_shm_mounting_from_name(const char *name);

#endif
