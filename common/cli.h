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
 * Input text as a one-line message may quote it. Valid UTF-8 stays as it is; a character
 * hav_cli_quote_escapes names (a CR would send a terminal's cursor back over the line, a LF
 * forge a line of its own, U+009B open an escape sequence, U+202E reverse what follows) and a
 * byte that is not part of a UTF-8 character become \xNN per byte. A text that does not fit
 * is cut between characters and ends in "...".
 * @param s    NUL-terminated text (NULL gives "")
 * @param buf  receives the quoted text, always NUL-terminated
 * @param n    size of buf, >= 4
 * @return buf
 */
const char *hav_cli_quote(const char *s, char *buf, size_t n);

/**
 * The length of the UTF-8 character that s starts with: 1 to 4, or 0 at the NUL and for a
 * byte that does not start a valid character (a stray continuation byte, an overlong form, a
 * UTF-16 surrogate, a code point past U+10FFFF, a sequence cut short). Reads no further than
 * a NUL.
 */
int hav_utf8_char_len(const char *s);

/**
 * 1 when hav_cli_quote shows code point cp escaped: the C0 and C1 controls and DEL
 * (U+0000-001F, U+007F-009F), the Arabic letter mark U+061C, the zero-width characters and
 * the directional marks U+200B-200F, the line and paragraph separators and the
 * bidirectional embeddings and overrides U+2028-202E, the isolates U+2066-2069 and the
 * zero-width no-break space U+FEFF; else 0.
 */
int hav_cli_quote_escapes(unsigned cp);

#endif
