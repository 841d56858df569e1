// SPDX-License-Identifier: MIT
// INI files through libinih, with the line number of every key (for "FILE:LINE: ..." errors).
#ifndef HAV_INIFILE_H
#define HAV_INIFILE_H

#include <stddef.h>

/**
 * Called per key; returns 0 to go on, or -1 after writing its one-line problem to err (the
 * parse stops there).
 */
typedef int (*hav_ini_key_fn)(void *user, const char *section, const char *name,
			      const char *value, int line, char *err, size_t errlen);

/**
 * Parse an INI file: havd.conf, every client's configuration and the scenarios. The file
 * must be a regular file or a link to one (hav_conffile_open: a directory read as an empty
 * file was "configuration ok", a FIFO hung a start or a SIGHUP); what libinih would read
 * otherwise than written is refused at its line: a NUL byte (fgets, and libinih, saw
 * "adaptive<NUL>junk" as "adaptive"), a line longer than libinih's buffer (it read the rest
 * as a line of its own), a continuation line (Debian's libinih is built with
 * INI_ALLOW_MULTILINE: an indented line after a key is that key's value again, whatever it
 * holds; a prebuilt library cannot turn it off, so the reader follows libinih's rule and
 * refuses it). A key given twice (in one section, opened once or again) is refused at its
 * second line, "[SECTION] KEY: given again (first at line N)": last-wins let a later line
 * override the one a reader had checked. The first problem is reported, control characters
 * of the file's text quoted.
 * @param path  the file
 * @param fn    called for every key, in order
 * @param err   receives "PATH: cannot open: ...", "PATH: a FIFO, not a regular file",
 *              "PATH:LINE: not an INI line (expected ...)", the reader's problem (a NUL
 *              byte, a long or a continuation line, a key given twice) or fn's, prefixed by
 *              "PATH:LINE: "
 * @return 0, -ENOENT (missing or not readable: "PATH: cannot open: ..."), or -EINVAL (bad
 *         file; both exit 2)
 */
int hav_ini_parse_file(const char *path, hav_ini_key_fn fn, void *user, char *err,
		       size_t errlen);

#endif
