// SPDX-License-Identifier: MIT
// The exposure assessment report of a person's days, drawn with cairo from the record store
// (records.h): PDF (A4 pages) or SVG (one page). What it shows and why: docs/records.md.
#ifndef HAV_REPORT_H
#define HAV_REPORT_H

#include <stddef.h>
#include <time.h>

#include "records.h"

#define HAV_REPORT_DAYS_MAX 366   /**< days in one report */

/**
 * Check an output name before doing the work (option parsing: exit 2 when it fails).
 * @return 0 for a ".pdf" or ".svg" name (case-insensitive); -EINVAL with
 *         "PATH: unknown extension (expected .pdf or .svg)" in err
 */
int hav_report_check_path(const char *path, char *err, size_t errlen);

/** What a report says about itself (the header and footer of every page). */
typedef struct hav_report_info {
	const char *store;        /**< the record store's file name as the reader gave it */
	time_t printed;           /**< when it is made (the header: UTC) */
	const char *verdict;      /**< what verifying the store said, one line (its seals) */
	int verified;             /**< 1: the chain held (verdict drawn green, else red) */
} hav_report_info;

/**
 * Write the assessment of each of days[0..n_days-1] (loaded with hav_records_day_load), one
 * after the other: per day the daily A(8) and points with the verdict against the EAV and
 * ELV, per tool a_hw x y z, a_hv, the trigger time and how it was obtained, A_i(8) and points,
 * the declared-value estimate beside the measurement, measurement quality (validity flags with
 * their time, excluded time), the instruments and their calibration checks, and the seals.
 * PDF: A4 pages, a day starting on a new page; SVG: one page as long as the text.
 * @param path  ".pdf" or ".svg"; written whole or (on failure) removed
 * @return 0; -EINVAL (bad arguments, n_days 0 or over HAV_REPORT_DAYS_MAX, bad extension);
 *         -errno when the file cannot be written; -ENOMEM. err: "PATH: reason"
 */
int hav_report_render(const char *path, const hav_records_day *days, size_t n_days,
		      const hav_report_info *info, char *err, size_t errlen);

/**
 * The report of one person's days from..to (inclusive; NULL: no bound) out of a store:
 * hav_records_days, hav_records_day_load each, hav_records_verify of the whole store (with
 * pub_pem, the site's public key, its signatures too; NULL: the chain only), whose verdict
 * every day's seal section states, hav_report_render.
 * @return 0; -ENOENT (no day of that person in the range: err says so); as hav_report_render;
 *         -EIO (the store could not be read)
 */
int hav_report_write(hav_records *r, const char *store_name, const char *operator_id,
		     const char *from, const char *to, const char *pub_pem, const char *path,
		     char *err, size_t errlen);

#endif
