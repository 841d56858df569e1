// SPDX-License-Identifier: MIT
// A growable table of parallel double columns (time series the tools collect for plots).
#ifndef HAV_SERIES_H
#define HAV_SERIES_H

#include <stddef.h>

#define HAV_SERIES_MAX_COLS 8

typedef struct hav_series {
	double *col[HAV_SERIES_MAX_COLS]; /**< column k, n values */
	int ncol;                         /**< columns, 1..HAV_SERIES_MAX_COLS */
	size_t n, cap;                    /**< rows held, rows allocated */
} hav_series;

/** Empty table of ncol columns (1..HAV_SERIES_MAX_COLS; clamped). Allocates nothing yet. */
void hav_series_init(hav_series *s, int ncol);
/** Append one row of ncol values. 0, or -ENOMEM (the table is unchanged). */
int hav_series_add(hav_series *s, const double *row);
/** Free the columns (the table is empty again; NULL-safe). */
void hav_series_free(hav_series *s);

#endif
