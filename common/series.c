// SPDX-License-Identifier: MIT
// A growable table of parallel double columns (time series the tools collect for plots).
#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "series.h"

void hav_series_init(hav_series *s, int ncol)
{
	memset(s, 0, sizeof *s);
	s->ncol = ncol < 1 ? 1 : ncol > HAV_SERIES_MAX_COLS ? HAV_SERIES_MAX_COLS : ncol;
}

int hav_series_add(hav_series *s, const double *row)
{
	if (s->n == s->cap) {
		size_t cap = s->cap ? 2 * s->cap : 4096;
		for (int k = 0; k < s->ncol; k++) {
			double *c = realloc(s->col[k], cap * sizeof *c);
			if (!c)
				return -ENOMEM; /* columns grown so far keep their rows: still valid */
			s->col[k] = c;
		}
		s->cap = cap;
	}
	for (int k = 0; k < s->ncol; k++)
		s->col[k][s->n] = row[k];
	s->n++;
	return 0;
}

void hav_series_free(hav_series *s)
{
	if (!s)
		return;
	for (int k = 0; k < s->ncol; k++)
		free(s->col[k]);
	hav_series_init(s, s->ncol);
}
