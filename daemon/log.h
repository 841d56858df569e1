// SPDX-License-Identifier: MIT
// havd logging: level checked before formatting; stderr lines with sd-daemon priority prefixes.
#ifndef HAV_LOG_H
#define HAV_LOG_H

/** Levels, most severe first (the numbers are syslog's, so journald files them right). */
enum hav_log_level { HAV_LOG_ERR = 3, HAV_LOG_WARN = 4, HAV_LOG_NOTICE = 5, HAV_LOG_INFO = 6,
		     HAV_LOG_DEBUG = 7 };

/** Current level (messages above it are not even formatted). Never call from the RT thread. */
extern int hav_log_level;

/** Write one line "<N>havd: ..." to stderr; use the macros. */
void hav_log_write(int level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#define hav_log(level, ...)                                   \
	do {                                                  \
		if ((level) <= hav_log_level)                 \
			hav_log_write((level), __VA_ARGS__);  \
	} while (0)
#define hav_err(...)    hav_log(HAV_LOG_ERR, __VA_ARGS__)
#define hav_warn(...)   hav_log(HAV_LOG_WARN, __VA_ARGS__)
#define hav_notice(...) hav_log(HAV_LOG_NOTICE, __VA_ARGS__)
#define hav_info(...)   hav_log(HAV_LOG_INFO, __VA_ARGS__)
#define hav_debug(...)  hav_log(HAV_LOG_DEBUG, __VA_ARGS__)

/** Parse "err|warning|notice|info|debug"; -1 when unknown. */
int hav_log_level_parse(const char *s);

#endif
