// SPDX-License-Identifier: MIT
// Days and times as the programs write them: a dose day "YYYY-MM-DD" (checked and turned into
// its midnight), the local day of a time, and a time as "YYYY-MM-DDTHH:MM:SSZ" (UTC). One
// rule for havfleet's join, its record store, havd's and havacq's log lines.
#ifndef HAV_DAY_H
#define HAV_DAY_H

#include <stddef.h>
#include <stdint.h>
#include <time.h>

#define HAV_DAY_SIZE 11     /**< "YYYY-MM-DD" and its NUL */
#define HAV_UTC_SIZE 21     /**< "YYYY-MM-DDTHH:MM:SSZ" and its NUL */

/**
 * Parse a day: exactly "YYYY-MM-DD", a real date (leap years), from 1970 on.
 * @param t  receives its midnight UTC (days from civil, H. Hinnant); may not be NULL
 * @return 0, or -EINVAL (NULL, another form, no such date)
 */
int hav_day_parse(const char *s, time_t *t);

/** The local day of t ("YYYY-MM-DD") into day (cap >= HAV_DAY_SIZE). */
void hav_day_local(time_t t, char *day, size_t cap);

/** t (Unix time, s) as "YYYY-MM-DDTHH:MM:SSZ" into buf (cap >= HAV_UTC_SIZE); a t outside
 *  the years 0..9999 as "(no such time)". */
void hav_utc_string(int64_t t, char *buf, size_t cap);

#endif
