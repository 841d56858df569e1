// SPDX-License-Identifier: MIT
// INI files through libinih, with the line number of every key (for "FILE:LINE: ..." errors).
#ifndef HAV_INIFILE_H
#define HAV_INIFILE_H

#include <stddef.h>

#include <stdio.h>

/**
 * The line reader both INI parsers give libinih's ini_parse_stream (havd.conf's and
 * hav_ini_parse_file's), so that what libinih would misread is refused at its line instead:
 * - a NUL byte (fgets, and libinih, saw "adaptive<NUL>junk" as "adaptive");
 * - a line longer than libinih's buffer (it read the rest as a line of its own);
 * - a continuation line: Debian's libinih is built with INI_ALLOW_MULTILINE, so an indented
 *   line after a key is that key's value again ("device_id = abc" then "  def" makes it
 *   "def"), whatever it holds; a prebuilt library cannot turn it off, so the reader follows
 *   libinih's rule (a non-blank line that is not a comment, starting with white space, after a
 *   key of the same section) and refuses it.
 * A read error ends the file with read_errno set. Zero it, set f, hand hav_ini_read and the
 * struct to ini_parse_stream, free buf after.
 */
typedef struct hav_ini_lines {
	FILE *f;
	char *buf;      /**< getline's: the whole line, NUL bytes and all */
	size_t cap;
	int line;       /**< lines read */
	int failed;     /**< the line of the first problem, 0 none (a key handler sets it too):
			 *   nothing after it is read */
	int read_errno; /**< a read failed: the file ends there but is no good */
	int key_seen;   /**< a key since the last [section] (libinih's prev_name) */
	char why[600];  /**< the problem at line failed */
} hav_ini_lines;

/** ini_parse_stream's reader; stream is a hav_ini_lines. */
char *hav_ini_read(char *str, int num, void *stream);

/**
 * After ini_parse_stream(hav_ini_read, l, ...) returned rc: 0, or the first problem in one line
 * (a read error, libinih's syntax error, the reader's or a key handler's problem at its line,
 * control characters quoted) and a negative errno.
 */
int hav_ini_verdict(const hav_ini_lines *l, int rc, const char *path, char *err,
		    size_t errlen);

/**
 * Open a configuration file as a stream (hav_conffile_open: a regular file or a link to one,
 * never a FIFO or a device waited on). NULL with err set ("PATH: a FIFO, not a regular file").
 */
FILE *hav_ini_open(const char *path, char *err, size_t errlen);

/**
 * Called per key; returns 0 to go on, or -1 after writing its one-line problem to err (the
 * parse stops there).
 */
typedef int (*hav_ini_key_fn)(void *user, const char *section, const char *name,
			      const char *value, int line, char *err, size_t errlen);

/**
 * Parse an INI file.
 * @param path  the file
 * @param fn    called for every key, in order
 * @param err   receives "PATH: cannot open: ...", "PATH: a FIFO, not a regular file",
 *              "PATH:LINE: not an INI line (expected ...)", the reader's problem
 *              (hav_ini_lines) or fn's, prefixed by "PATH:LINE: "
 * @return 0, or -EINVAL (bad file; exit 2)
 */
int hav_ini_parse_file(const char *path, hav_ini_key_fn fn, void *user, char *err,
		       size_t errlen);

#endif
