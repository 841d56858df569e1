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
 * Parse an INI file.
 * @param path  the file
 * @param fn    called for every key, in order
 * @param err   receives "PATH: cannot open: ...", "PATH:LINE: not an INI line (expected ...)" or fn's problem
 *              prefixed by "PATH:LINE: "
 * @return 0, or -EINVAL (bad file; exit 2)
 */
int hav_ini_parse_file(const char *path, hav_ini_key_fn fn, void *user, char *err,
		       size_t errlen);

#endif
