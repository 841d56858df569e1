// SPDX-License-Identifier: MIT
// The tuner's learned state per device in the state directory: one small CRC-checked file each.
#ifndef HAV_TUNERSTATE_H
#define HAV_TUNERSTATE_H

/*
 * $HAV_STATE_DIR/tuner-<device>.state holds the blob of hav_tuner_state_save wrapped in a
 * header of its own (little-endian):
 *   0   magic "HAVTSF01"            8 bytes
 *   8   file version (1)            u32
 *   12  blob length (1..4096)       u32
 *   16  device id, NUL-padded       64 bytes
 *   80  blob                        length bytes
 *   ..  CRC-32 of everything before u32
 * It is written atomically (temporary file, fsync, rename, directory fsync), so a crash leaves
 * the old file or the new one, and read back with every field checked: a torn, corrupt,
 * foreign or other-version file is reported and must be ignored, never trusted. The blob's own
 * checks (magic, version, CRC, nominal-plant fingerprint) are hav_tuner_state_load's.
 * Not real-time: call from the main or the publisher thread.
 */

#include <stddef.h>

/** File format version written and accepted. */
#define HAV_TSTATE_VERSION 1u
/** Largest blob a file may carry, bytes. */
#define HAV_TSTATE_MAX_BLOB 4096u
/** Header bytes before the blob. */
#define HAV_TSTATE_HEADER 80u

/**
 * The file name of a device's state.
 * @param dir  state directory
 * @param dev  device id (1..63 of [A-Za-z0-9._-])
 * @param out  receives DIR/tuner-DEV.state
 * @return 0, or -ENAMETOOLONG / -EINVAL
 */
int hav_tstate_path(const char *dir, const char *dev, char *out, size_t outlen);

/**
 * Write a device's blob atomically.
 * @param blob  1..HAV_TSTATE_MAX_BLOB bytes
 * @param err   one-line reason on failure (may be NULL)
 * @return 0, -EINVAL (bad arguments) or -errno of the failing call
 */
int hav_tstate_write(const char *dir, const char *dev, const void *blob, size_t len, char *err,
		     size_t errlen);

/**
 * Check a tuner state file's image in memory (the parser of hav_tstate_read, and the fuzz
 * harnesses' entry point): every header field, the length, the CRC, the device.
 * @param file  the file's bytes (any); n  their count
 * @param dev   the device the file must belong to
 * @param blob  room for cap bytes; len  receives the blob length
 * @param err   one-line reason on failure (without the path)
 * @return as hav_tstate_read (but never -ENOENT)
 */
int hav_tstate_parse(const void *file, size_t n, const char *dev, void *blob, size_t cap,
		     size_t *len, char *err, size_t errlen);

/**
 * Read and check a device's file (anything but a regular file is refused without blocking).
 * @param blob  room for cap bytes
 * @param len   receives the blob length
 * @param err   one-line reason on failure, e.g. "torn: 90 bytes, the header says 340"
 * @return 0; -ENOENT (no file); -EINVAL (torn, corrupt, another device's, not a regular file,
 *         bad arguments);
 *         -EPROTONOSUPPORT (another file version); -EFBIG (blob larger than cap); -errno
 */
int hav_tstate_read(const char *dir, const char *dev, void *blob, size_t cap, size_t *len,
		    char *err, size_t errlen);

#endif
