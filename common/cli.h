// SPDX-License-Identifier: MIT
// Command-line helpers shared by the tools: strict number and duration parsing with messages.
#ifndef HAV_CLI_H
#define HAV_CLI_H

#include <stddef.h>

/** Exit codes of every program (DESIGN.md). */
enum { HAV_EXIT_OK = 0, HAV_EXIT_FAIL = 1, HAV_EXIT_USAGE = 2 };

/**
 * Parse a finite double from the whole of s.
 * @param what  the option or field name for the message (e.g. "--fs")
 * @param lo,hi accepted range, inclusive
 * @return 0, or -EINVAL with "WHAT: "S" is not ... (expected ...)" in err
 */
int hav_cli_double(const char *s, const char *what, double lo, double hi, double *out,
		   char *err, size_t errlen);
/** Parse a non-negative integer from the whole of s within [lo, hi]; as hav_cli_double. */
int hav_cli_long(const char *s, const char *what, long lo, long hi, long *out, char *err,
		 size_t errlen);
/**
 * Parse a duration such as "2.5h", "90m", "3600s" or "3600" (seconds) into seconds.
 * @return 0, or -EINVAL with a message naming `what` and the expected form
 */
int hav_cli_duration(const char *s, const char *what, double *out_s, char *err, size_t errlen);

/**
 * Input text as a one-line message may quote it: a control character (a CR would send a
 * terminal's cursor back over the line, a LF forge a line of its own) becomes \xNN, and a long
 * text is cut to what fits.
 * @param s    NUL-terminated text (NULL gives "")
 * @param buf  receives the quoted text, always NUL-terminated
 * @param n    size of buf, >= 6
 * @return buf
 */
const char *hav_cli_quote(const char *s, char *buf, size_t n);

#endif
