// SPDX-License-Identifier: MIT
// Recordings: read and write the CSV and libsndfile formats of DESIGN.md ("Recordings").
#ifndef HAV_RECORDING_H
#define HAV_RECORDING_H

#include <stddef.h>
#include <sys/types.h>

#include "frame.h" /* enum hav_channel: the slots of a frame */


/** Name of a channel slot as used in CSV headers and --channels ("x" ... "body_z"). */
const char *hav_channel_name(int ch);
/** Slot of a channel name, or -1 when the name is unknown. */
int hav_channel_from_name(const char *name);
/**
 * An axis named "x", "y" or "z" (a scenario's [twin] working_axis, havreplay --working-axis)
 * as 0, 1 or 2; -1 for anything else.
 */
int hav_axis_from_name(const char *name);
/** Parse a --channels list such as "x,y,z,body_x" into map[0..n-1]; "-" or "skip" skips a
 *  file channel (slot -1). Returns the count, or -EINVAL with a reason in err. */
int hav_channel_map_parse(const char *list, int *map, int max, char *err, size_t errlen);
/** The slot an absorber pressure channel gets in a channel map (not a frame slot). */
#define HAV_CH_PRESSURE HAV_CH_COUNT
/**
 * hav_channel_map_parse for a capture that may carry the absorber's pressure sensor (havacq):
 * with allow_pressure, "pressure" maps a channel to HAV_CH_PRESSURE (at most once); at least
 * one acceleration slot must be named either way.
 * @return the count, or -EINVAL with a reason in err
 */
int hav_channel_map_parse_p(const char *list, int *map, int max, int allow_pressure, char *err,
			    size_t errlen);

/** How to open a recording; zero-initialise, then set what the user gave. */
typedef struct hav_recording_opts {
	double fs_hz;        /**< sample rate when given (--fs), Hz; 0 = from the file */
	const char *channels;/**< --channels list, or NULL for the default map */
	double scale;        /**< multiplier to m/s^2 for integer PCM (--scale); 0 = 1 */
} hav_recording_opts;

typedef struct hav_recording hav_recording;

/** Facts about an open recording. */
typedef struct hav_recording_info {
	double fs_hz;                 /**< sample rate, Hz (> 0) */
	long long frames;             /**< frame count when known in advance, else -1 */
	int present[HAV_CH_COUNT];    /**< 1 where the recording has that channel */
	int n_present;                /**< number of channels present */
	const char *format;           /**< "csv", or libsndfile's format name */
} hav_recording_info;

/**
 * Open a recording for reading; the format comes from its content (CSV when it is text with a
 * header row, otherwise anything libsndfile reads).
 * @param path  file to read
 * @param opts  options, or NULL for defaults
 * @param err   receives a one-line reason "FILE:LINE: column \"c\": problem (expected ...)"
 * @return the reader, or NULL with err set (bad input: exit 2)
 */
hav_recording *hav_recording_open(const char *path, const hav_recording_opts *opts,
				  char *err, size_t errlen);
/** Facts about the recording (valid until close). */
const hav_recording_info *hav_recording_info_get(const hav_recording *r);
/**
 * Read up to n frames, each HAV_CH_COUNT floats in m/s^2 (absent channels read 0).
 * @return frames read (0 at end), or -EINVAL with err set when the file is malformed
 */
ssize_t hav_recording_read(hav_recording *r, float *frames, size_t n, char *err, size_t errlen);
/** Close and free (NULL-safe). */
void hav_recording_close(hav_recording *r);

typedef struct hav_recording_writer hav_recording_writer;

/**
 * Create a recording: ".csv" writes CSV with a `t` column and the named channels; any other
 * extension libsndfile knows (".wav", ".flac", ".au", ...) writes that format, float PCM where
 * the format allows it, else 24-bit PCM scaled by 1/scale.
 * @param path   output file
 * @param fs_hz  sample rate, Hz (> 0)
 * @param chans  the slots to write, in file order (values of enum hav_channel)
 * @param nch    1..HAV_CH_COUNT
 * @param scale  m/s^2 per integer count for integer formats (0 = 1/8388608 of 1000 m/s^2)
 * @return the writer, or NULL with err set
 */
hav_recording_writer *hav_recording_writer_open(const char *path, double fs_hz, const int *chans,
						int nch, double scale, char *err, size_t errlen);
/** Append n frames of HAV_CH_COUNT floats (only the chosen slots are written). 0 or -errno. */
int hav_recording_writer_write(hav_recording_writer *w, const float *frames, size_t n);
/** Flush and close (NULL-safe). 0 or -errno. */
int hav_recording_writer_close(hav_recording_writer *w);

#endif
