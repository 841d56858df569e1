// SPDX-License-Identifier: MIT
// havacq: real accelerometers (ALSA capture, Linux IIO triggered buffers) into havd.
#ifndef ACQ_HAVACQ_H
#define ACQ_HAVACQ_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <sys/types.h>

#include <havtune/producer.h>
#include <havtune/shm_abi.h>

#include "recording.h" /* hav_channel_map_parse_p, HAV_CH_PRESSURE */

/** Capture channels at most (ALSA interfaces: 2..8; IIO scan elements). */
#define ACQ_CH_MAX 16
/** Frames per read at most (a period). */
#define ACQ_BLOCK_MAX 8192
/** A frame's time is never more than this ahead of the clock when written, ns: 1/60 of the
 *  ABI's HAV_SHM_T_AHEAD_MAX_NS, so that havd, reading later, never sees it too far ahead. */
#define ACQ_T_LEAD_MAX_NS (HAV_SHM_T_AHEAD_MAX_NS / 60)

enum acq_backend_kind { ACQ_BACKEND_ALSA = 0, ACQ_BACKEND_IIO = 1 };

/* ---- configuration (config.c): one key table drives the INI file and the options ---- */

typedef struct acq_config {
	/* [device] */
	char device_id[64];
	int backend;             /**< enum acq_backend_kind */
	double rate_hz;          /**< Hz; 0: ALSA 48000, IIO the device's sampling_frequency */
	char channels[256];      /**< the capture's channels in order -> slots; "": default */
	double range;            /**< declared full scale, m/s^2; 0: from the scales */
	char socket[256];        /**< havd's producer socket; "": as $HAV_CONFIG / environment */
	char operator_id[64];    /**< "" or hav_operator_id_valid: sent in the hello (attach_as) */
	char state_dir[256];     /**< where calibration checks are recorded */
	double retry_max_s;      /**< longest wait between reattach attempts, s */
	double report_interval_s;/**< one statistics line per interval, s; 0: none */
	/* [alsa] */
	char pcm[128];
	int format;              /**< enum acq_pcm_format; ACQ_FMT_AUTO */
	double period_ms, buffer_ms;
	double scale;            /**< m/s^2 at digital full scale, every channel; 0: sensitivity */
	double full_scale_v;     /**< the interface's input at digital full scale, V (peak) */
	char sensitivity[256];   /**< V per m/s^2 per capture channel (one value: all) */
	double pressure_scale;   /**< Pa at digital full scale of a pressure channel */
	/* [iio] */
	char iio[128];           /**< iio:deviceN, N, or the device's name */
	char trigger[64];        /**< written to trigger/current_trigger when set */
	int timestamp;           /**< enable the timestamp channel when the device has one */
	double iio_buffer_s;     /**< buffer/length, s of scans */
	/* [sensor] the handle sensor, sent to havd with the stream (hav_producer_attach_instr) */
	char sensor_model[HAV_SHM_SENSOR_MODEL_MAX]; /**< "" unknown, else HAV_MODEL_RULE */
	char mounting_name[16];  /**< a hav_shm_mounting_name */
	/* [calibration] */
	char factor[256];        /**< calibration factor per capture channel (one value: all) */
	double ref_hz, ref_level, seconds, tolerance_pct, freq_tolerance_pct;
	char axis[16];
	/* command line only */
	char config_path[256];
	int check;               /**< --check-calibration */
	int json;                /**< --json: one JSON line of results on stdout */
	/* derived by acq_config_finish */
	int map[ACQ_CH_MAX];     /**< slot per capture channel: 0..5, HAV_CH_PRESSURE, -1 skip */
	int nmap;                /**< 0: the backend's default map */
	double sens[ACQ_CH_MAX];
	int nsens;
	double calib[ACQ_CH_MAX];
	int ncalib;
	int axis_slot;           /**< slot of --axis */
	uint32_t mounting;       /**< enum hav_shm_mounting of mounting_name */
} acq_config;

/**
 * Fill c from the defaults, then the INI file (--config FILE), then the options of argv.
 * @return 0; 1 when --help was printed; -EINVAL with "FILE:LINE: key: ..." or
 *         "--option: ..." in err (exit 2)
 */
int acq_config_load(acq_config *c, int argc, char **argv, char *err, size_t errlen);
/** Check the whole (lists against each other, the backend's needs). 0 or -EINVAL with err. */
int acq_config_finish(acq_config *c, char *err, size_t errlen);
/** Print --help to f. */
void acq_config_usage(FILE *f);
/** The key table, for tests: key i's section, name, long option (or NULL) and default;
 *  -1 past the last key. */
int acq_config_key(size_t i, const char **section, const char **name, const char **opt,
		   const char **def);
/** Calibration factor of capture channel ch (1 when not configured). */
double acq_config_factor(const acq_config *c, int ch);
/**
 * The handle sensor as havacq reports it to havd: [sensor] model and mounting, and per handle
 * axis the [alsa] sensitivity of the capture channel mapped to it, in mV per m/s^2 (0: no
 * channel, no sensitivity given, or IIO: a digital sensor has none).
 * @param map  slot per capture channel (nch of them), as the stream maps them
 */
void acq_config_instrument(const acq_config *c, const int *map, int nch,
			   hav_producer_instrument *ins);
/** Name of a slot of the map: "x".."body_z", "pressure", "-". */
const char *acq_slot_name(int slot);

/* ---- logging (log.c): one line per fault, sd-daemon priority prefix under systemd ---- */

enum { ACQ_LOG_ERR = 3, ACQ_LOG_WARN = 4, ACQ_LOG_NOTICE = 5, ACQ_LOG_INFO = 6 };
void acq_log(int level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/** Prefix of every line after "havacq: " (the device id); NULL: none. */
void acq_log_set_device(const char *id);

/* ---- sample decoding (decode.c): pure arithmetic ---- */

enum acq_pcm_format { ACQ_FMT_AUTO = 0, ACQ_FMT_S16_LE, ACQ_FMT_S24_LE, ACQ_FMT_S24_3LE,
		      ACQ_FMT_S32_LE, ACQ_FMT_FLOAT_LE, ACQ_FMT_COUNT };
/** Name ("S16_LE", ...) of a format; "auto" for ACQ_FMT_AUTO. */
const char *acq_pcm_format_name(int fmt);
/** Bytes per sample of a format (0 for auto). */
size_t acq_pcm_format_bytes(int fmt);
/**
 * Decode n interleaved frames of nch samples to floats: value = sample / full scale * gain[c],
 * computed in float as libsndfile and havreplay do (so that the same samples give the same
 * values).
 * @param gain  per channel, m/s^2 (or Pa) at digital full scale
 */
void acq_pcm_decode(int fmt, const void *buf, size_t n, int nch, const float *gain, float *out);

/** An IIO scan element type, e.g. "be:s12/16>>4" (Documentation/ABI/testing/sysfs-bus-iio). */
typedef struct acq_iio_type {
	int be;            /**< 1 big endian, 0 little */
	int is_signed;
	unsigned bits;     /**< significant bits, 1..64 */
	unsigned storage;  /**< storage bits: 8, 16, 32 or 64 */
	unsigned shift;    /**< right shift before masking */
} acq_iio_type;
/**
 * Parse a scan element type "[be|le]:[s|u]BITS/STORAGE[Xrepeat]>>SHIFT".
 * @return 0, or -EINVAL with the reason (what is expected) in err
 */
int acq_iio_type_parse(const char *s, acq_iio_type *t, char *err, size_t errlen);
/** The raw value of one element at p (storage/8 bytes): shifted, masked, sign-extended. */
int64_t acq_iio_decode(const acq_iio_type *t, const uint8_t *p);

/** One enabled element of a scan, for the layout. */
typedef struct acq_iio_elem {
	unsigned index;    /**< scan index */
	acq_iio_type type;
	size_t offset;     /**< filled by acq_iio_layout, bytes from the scan's start */
} acq_iio_elem;
/**
 * The kernel's scan layout (iio_compute_scan_bytes): elements in index order, each aligned
 * to its own storage size, the scan padded to its largest element.
 * @param e  n elements sorted by index
 * @return the scan's size, bytes
 */
size_t acq_iio_layout(acq_iio_elem *e, size_t n);

/* ---- timing (clock.c): sample count anchored to CLOCK_MONOTONIC, drift in ppm ---- */

typedef struct acq_clock {
	double fs_hz;
	double nominal;     /**< ns per frame at the nominal rate */
	double slope;       /**< estimated ns per frame (clamped to +-max_ppm) */
	double prior;       /**< slope carried over a gap */
	double w;           /**< sum of decayed observation weights */
	double mk, mt;      /**< weighted means: frame index, time (ns) */
	double vk, ckt;     /**< weighted variance of the index, covariance index-time */
	double k_last;      /**< index of the last observation */
	double span;        /**< frames covered by the observations since the anchor */
	double tau_s;       /**< forgetting time constant, s */
	double max_ppm;     /**< the estimate is held within nominal +- this */
	double raw_ppm;     /**< the unclamped estimate */
	uint64_t last_t;    /**< last time stamped (never decreases) */
	uint64_t clamped;   /**< stamps held back or forward to keep the rules */
	int anchored;
} acq_clock;

/** Start a clock at fs_hz (Hz, > 0): no observation yet, drift 0. */
void acq_clock_init(acq_clock *c, double fs_hz);
/**
 * The device says frame k (index since the start) was sampled at t_ns (CLOCK_MONOTONIC).
 * Observations may jitter (scheduling); the estimate is a least-squares line through them,
 * forgetting with tau_s.
 */
void acq_clock_observe(acq_clock *c, uint64_t k, uint64_t t_ns);
/** Frames were lost: the next observation re-anchors the line, the drift is kept. */
void acq_clock_gap(acq_clock *c);
/**
 * Times of frames k0..k0+n-1: the line, held non-decreasing and at most ACQ_T_LEAD_MAX_NS
 * ahead of now_ns (both counted in clamped).
 */
void acq_clock_stamp(acq_clock *c, uint64_t k0, size_t n, uint64_t now_ns, uint64_t *t_ns);
/** The sample clock's drift against CLOCK_MONOTONIC, ppm (+: the device runs slow). */
double acq_clock_drift_ppm(const acq_clock *c);

/* ---- calibration check (calib.c) ---- */

typedef struct acq_calib_result {
	double f_hz;          /**< measured frequency, Hz */
	double level;         /**< measured r.m.s. of the fundamental, m/s^2 */
	double residual;      /**< r.m.s. of what is not the fitted sine, m/s^2 */
	double deviation_pct; /**< (level / ref_level - 1) * 100 */
	double freq_dev_pct;  /**< (f_hz / ref_hz - 1) * 100 */
	double correction;    /**< ref_level / level: multiply a scale by it */
	int pass;             /**< deviation and frequency within their tolerances */
} acq_calib_result;
/**
 * Measure a reference exciter's sine in x (n samples at fs_hz): frequency and level by a
 * four-parameter least-squares sine fit (IEEE 1057) started from the zero crossings.
 * @return 0, or -EINVAL when x holds no usable sine (err says why)
 */
int acq_calib_measure(const float *x, size_t n, double fs_hz, double ref_hz, double ref_level,
		      double tol_pct, double freq_tol_pct, acq_calib_result *r, char *err,
		      size_t errlen);
/**
 * Append the check as one JSON line to DIR/calibration-DEVICE.jsonl (made if missing).
 * @return 0 or -errno with err naming the file
 */
int acq_calib_record(const acq_config *c, const acq_calib_result *r, const char *corrected,
		     double corrected_value, char *path, size_t pathlen, char *err,
		     size_t errlen);

/**
 * The latest check on record for the device (the last line of DIR/calibration-DEVICE.jsonl),
 * for the stream's hello (hav_producer_attach_cal). The file is a state file: a link, FIFO
 * or anything but a regular file, a record of another device or one that does not parse is
 * refused with err naming the file and line.
 * @return 1 found (*out filled), 0 no check on record (no file, or empty), -errno / -EINVAL
 */
int acq_calib_last(const acq_config *c, hav_producer_calibration *out, char *err,
		   size_t errlen);

/* ---- sources (alsa.c, iio.c): open, read blocks of decoded values, close ---- */

/** What a read learned of the device's own time: frame k of the block sampled at t_ns. */
typedef struct acq_obs {
	int valid;
	size_t k;          /**< frame within the block just read (may be n: the next one) */
	uint64_t t_ns;     /**< CLOCK_MONOTONIC */
} acq_obs;

typedef struct acq_source acq_source;
struct acq_source {
	const char *kind;              /**< "alsa", "iio" */
	double fs_hz;                  /**< the device's rate, Hz */
	int nch;                       /**< values per frame (the capture's channels) */
	int default_map[ACQ_CH_MAX];   /**< slot per channel when --channels is not given */
	double full_scale[ACQ_CH_MAX]; /**< each channel's full scale, m/s^2 (or Pa); 0 unknown */
	char desc[256];                /**< one line: device, format, rate, channels */
	size_t block;                  /**< frames a read returns at most */
	/**
	 * Wait up to timeout_ms for frames and decode up to n of them (nch floats each, m/s^2
	 * or Pa, calibration applied).
	 * @return frames; 0 none yet; -EPIPE frames were lost (overrun: xrun, IIO buffer full),
	 *         the next read goes on; -ENODEV the device has gone; -ENODATA the source ended
	 *         (a file); other -errno: failed
	 */
	ssize_t (*read)(acq_source *s, float *v, size_t n, acq_obs *obs, int timeout_ms,
			char *err, size_t errlen);
	void (*close)(acq_source *s);  /**< stop, close and free */
	void *priv;
};

/**
 * Open the configured device.
 * @return the source, or NULL with errno: ENOENT/ENODEV (absent: retry later), EINVAL (a bad
 *         description or setting: exit 2), other (failed); err says why in one line
 */
acq_source *acq_alsa_open(const acq_config *c, char *err, size_t errlen);
acq_source *acq_iio_open(const acq_config *c, char *err, size_t errlen);

/** CLOCK_MONOTONIC, ns. */
uint64_t acq_now_ns(void);

#endif
