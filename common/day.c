// SPDX-License-Identifier: MIT
// Days and times as the programs write them (see day.h).
#include <errno.h>
#include <stdio.h>

#include "day.h"

int hav_day_parse(const char *s, time_t *t)
{
	static const int mdays[12] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
	int v[8], k = 0, y, m, d;

	if (!s)
		return -EINVAL;
	for (int i = 0; i < 10; i++) {
		if (i == 4 || i == 7) {
			if (s[i] != '-')
				return -EINVAL;
		} else if (s[i] < '0' || s[i] > '9') {
			return -EINVAL;
		} else {
			v[k++] = s[i] - '0';
		}
	}
	if (s[10])
		return -EINVAL;
	y = v[0] * 1000 + v[1] * 100 + v[2] * 10 + v[3];
	m = v[4] * 10 + v[5];
	d = v[6] * 10 + v[7];
	if (y < 1970 || m < 1 || m > 12 || d < 1 || d > mdays[m - 1] ||
	    (m == 2 && d == 29 && !(y % 4 == 0 && (y % 100 != 0 || y % 400 == 0))))
		return -EINVAL;
	int yy = m <= 2 ? y - 1 : y, era = yy / 400, yoe = yy - era * 400;
	int doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
	int doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
	*t = (time_t)(era * 146097 + doe - 719468) * 86400;
	return 0;
}

void hav_day_local(time_t t, char *day, size_t cap)
{
	struct tm tm;

	localtime_r(&t, &tm);
	strftime(day, cap, "%Y-%m-%d", &tm);
}

void hav_utc_string(int64_t t, char *buf, size_t cap)
{
	time_t tt = (time_t)t;
	struct tm tm;

	/* a time no calendar holds (an edited file's 1e18 s): said, not an uninitialised tm */
	if (!gmtime_r(&tt, &tm) || tm.tm_year > 9999 - 1900 || tm.tm_year < -1900) {
		snprintf(buf, cap, "(no such time)");
		return;
	}
	strftime(buf, cap, "%Y-%m-%dT%H:%M:%SZ", &tm);
}
