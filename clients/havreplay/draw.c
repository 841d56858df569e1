// SPDX-License-Identifier: MIT
// havreplay --plot: the replay page of common/plot.h from what the report holds.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>

#include "havreplay.h"
#include "plot.h"

int rp_draw_plot(const struct rp_report *r, const char *out, char *err, size_t errlen)
{
	size_t nb = r->spec ? hav_spectrum_band_count(r->spec) : 0;
	double *fc = calloc(nb + 1, sizeof *fc), *u = calloc(nb + 1, sizeof *u);
	double *w = calloc(nb + 1, sizeof *w), *tt = calloc(r->n_track + 1, sizeof *tt);
	double *fo = calloc(r->n_track + 1, sizeof *fo);
	int *va = calloc(r->n_track + 1, sizeof *va), rc = -ENOMEM;

	if (!fc || !u || !w || !tt || !fo || !va) {
		snprintf(err, errlen, "%s: out of memory", out);
		goto done;
	}
	if (nb && hav_spectrum_bands(r->spec, HAV_SPECTRUM_VECTOR, u, w) < 0)
		nb = 0; /* shorter than one spectrum segment: no band panel */
	for (size_t i = 0; i < nb; i++)
		(void)hav_spectrum_band(r->spec, i, NULL, &fc[i], NULL, NULL); /* i < nb: no error */
	for (size_t i = 0; i < r->n_track; i++) {
		tt[i] = r->track[i].t_center_s;
		fo[i] = r->track[i].f_hz;
		va[i] = r->track[i].valid;
	}
	hav_plot_replay pr = {
		.title = r->path, .exposure_time_s = r->exposure_s,
		.fc_hz = fc, .unweighted = u, .weighted = w, .n_bands = nb,
		.t_s = r->run.col[0], .ahv = r->run.col[1], .n_ahv = r->run.n,
		.track_t_s = tt, .f_op_hz = fo, .valid = va, .n_track = r->n_track,
	};
	rc = hav_plot_replay_page(out, &pr, err, errlen);
done:
	free(fc);
	free(u);
	free(w);
	free(tt);
	free(fo);
	free(va);
	return rc;
}
