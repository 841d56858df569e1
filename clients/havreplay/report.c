// SPDX-License-Identifier: MIT
// havreplay's report of an offline run: one JSON object (--json) or the text summary.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "exposure.h"
#include "havreplay.h"
#include "json.h"

static void fmt_duration(char *buf, size_t n, double s)
{
	if (!isfinite(s))
		snprintf(buf, n, "never");
	else if (s >= 3600)
		snprintf(buf, n, "%.2f h", s / 3600);
	else if (s >= 60)
		snprintf(buf, n, "%.1f min", s / 60);
	else
		snprintf(buf, n, "%.1f s", s);
}

/* The band r.m.s. of the vector sum (rows 0..nb-1) and, with axes, of x, y, z after it (rows
 * nb..4nb-1). *u and *w NULL when there are no bands; -ENOMEM. */
static int band_rows(const struct rp_report *r, int axes, double **u, double **w, int *ok)
{
	size_t nb = hav_spectrum_band_count(r->spec), rows = axes ? 4 * nb : nb;

	*u = calloc(rows + 1, sizeof **u);
	*w = calloc(rows + 1, sizeof **w);
	if (!*u || !*w) {
		free(*u);
		free(*w);
		return -ENOMEM;
	}
	/* -EAGAIN: shorter than one spectrum segment (said on stderr already): no rows */
	*ok = hav_spectrum_bands(r->spec, HAV_SPECTRUM_VECTOR, *u, *w) >= 0;
	for (int a = 0; *ok && axes && a < 3; a++)
		*ok = hav_spectrum_bands(r->spec, a, *u + (size_t)(a + 1) * nb,
					 *w + (size_t)(a + 1) * nb) >= 0;
	return 0;
}

static void json_bands(hav_json *j, const struct rp_report *r, const double *u, const double *w,
		       int ok)
{
	static const char *const axis[3] = { "x", "y", "z" };
	size_t nb = hav_spectrum_band_count(r->spec);

	hav_json_arr(j, "bands");
	for (size_t i = 0; ok && i < nb; i++) {
		double nominal = NAN;
		/* i < the band count: cannot fail */
		(void)hav_spectrum_band(r->spec, i, NULL, &nominal, NULL, NULL);
		hav_json_obj(j, NULL);
		hav_json_num(j, "fc_hz", nominal);
		hav_json_str(j, "label", hav_spectrum_band_label(r->spec, i));
		hav_json_num(j, "unweighted", u[i]);
		hav_json_num(j, "weighted", w[i]);
		for (int a = 0; a < 3; a++) {
			hav_json_obj(j, axis[a]);
			hav_json_num(j, "unweighted", u[(size_t)(a + 1) * nb + i]);
			hav_json_num(j, "weighted", w[(size_t)(a + 1) * nb + i]);
			hav_json_end(j);
		}
		hav_json_end(j);
	}
	hav_json_end(j);
}

static void json_track(hav_json *j, const struct rp_report *r)
{
	const hav_xfer_point *x = &r->last.xfer;

	hav_json_str(j, "track_axis", r->track_axis);
	hav_json_arr(j, "track");
	for (size_t i = 0; i < r->n_track; i++) {
		hav_json_obj(j, NULL);
		hav_json_num(j, "t_s", r->track[i].t_center_s);
		hav_json_num(j, "f_op_hz", r->track[i].valid ? r->track[i].f_hz : NAN);
		hav_json_bool(j, "valid", r->track[i].valid);
		hav_json_end(j);
	}
	hav_json_end(j);
	hav_json_obj(j, "transmissibility");
	hav_json_num(j, "f_hz", x->f_hz);
	/* null when not valid, as f_hz: a 0 would read as perfect isolation */
	hav_json_num(j, "mag", x->valid ? x->mag : NAN);
	hav_json_num(j, "phase_deg", x->valid ? x->phase_deg : NAN);
	hav_json_num(j, "coherence", x->valid ? x->coh : NAN);
	hav_json_bool(j, "valid", x->valid);
	hav_json_str(j, "axis", r->xfer_axis);
	hav_json_end(j);
}

int rp_print_json(const struct rp_report *r)
{
	static const char *const axis[3] = { "x", "y", "z" };
	double *u = NULL, *w = NULL;
	int ok = 0;
	hav_json j;

	if (r->spec && band_rows(r, 1, &u, &w, &ok))
		return -ENOMEM;
	hav_json_init(&j, stdout);
	hav_json_obj(&j, NULL);
	hav_json_str(&j, "file", r->path);
	hav_json_str(&j, "format", r->info->format);
	hav_json_num(&j, "fs_hz", r->info->fs_hz);
	hav_json_num(&j, "duration_s", r->duration_s);
	hav_json_num(&j, "exposure_time_s", r->exposure_s);
	hav_json_obj(&j, "ahw");
	for (int a = 0; a < 3; a++)
		hav_json_num(&j, axis[a], r->ex.ahw[a]);
	hav_json_end(&j);
	hav_json_num(&j, "ahv", r->ex.ahv);
	hav_json_num(&j, "a8", r->a8);
	hav_json_num(&j, "points", r->points);
	hav_json_num(&j, "time_to_eav_s", r->t_eav);
	hav_json_num(&j, "time_to_elv_s", r->t_elv);
	hav_json_num(&j, "dy_years", r->dy);
	hav_json_str(&j, "status", hav_exposure_status_name(hav_exposure_status_of(r->a8)));
	hav_json_num(&j, "running_ahv_max", r->ex.run_ahv_max);
	hav_json_num(&j, "included_s", r->ex.included_s);
	hav_json_num(&j, "excluded_s", r->ex.excluded_s);
	hav_json_arr(&j, "flags");
	for (int b = 0; b < HAV_FLAG_COUNT; b++)
		if (r->flags & (1u << b))
			hav_json_str(&j, NULL, hav_validity_flag_name(b));
	if (r->band_limited)
		hav_json_str(&j, NULL, "band_limited");
	hav_json_end(&j);
	hav_json_obj(&j, "flag_durations_s");
	for (int b = 0; b < HAV_FLAG_COUNT; b++)
		if (r->flags & (1u << b))
			hav_json_num(&j, hav_validity_flag_name(b), r->flag_s[b]);
	hav_json_end(&j);
	hav_json_num(&j, "f_op_hz", r->f_op_hz); /* null unless --track found a valid one */
	if (r->spec)
		json_bands(&j, r, u, w, ok);
	if (r->tracking)
		json_track(&j, r);
	hav_json_end(&j);
	free(u);
	free(w);
	return 0;
}

static void summary_track(const struct rp_report *r)
{
	size_t nv = 0;

	for (size_t i = 0; i < r->n_track; i++)
		nv += r->track[i].valid != 0;
	if (isfinite(r->f_op_hz))
		printf("  f_op           %.2f Hz (median of %zu valid of %zu updates, %s)\n",
		       r->f_op_hz, nv, r->n_track, r->track_axis);
	else
		printf("  f_op           none found (%zu updates, %s)\n", r->n_track, r->track_axis);
	if (r->last.xfer.valid)
		printf("  |T| at f_op    %.3f, %.1f deg, coherence %.2f (body_%s -> handle %s)\n",
		       r->last.xfer.mag, r->last.xfer.phase_deg, r->last.xfer.coh, r->xfer_axis,
		       r->xfer_axis);
}

int rp_print_summary(const struct rp_report *r)
{
	char a[32], b[32], c[32];
	const hav_recording_info *in = r->info;
	double *u = NULL, *w = NULL;
	int ok = 0;

	if (r->spec && band_rows(r, 0, &u, &w, &ok))
		return -ENOMEM;
	printf("havreplay: %s (%s, %d channel%s, %g Hz, %.3f s)\n", r->path, in->format,
	       in->n_present, in->n_present == 1 ? "" : "s", in->fs_hz, r->duration_s);
	printf("  weighting      Wh, ISO 5349-1 / ISO 8041-1%s\n",
	       r->band_limited ? " (band limited: fs < 5 kHz, see havreplay(1))" : "");
	printf("  a_hw x y z     %.3f  %.3f  %.3f m/s^2 r.m.s.\n", r->ex.ahw[0], r->ex.ahw[1],
	       r->ex.ahw[2]);
	printf("  a_hv           %.3f m/s^2   (running 1 s r.m.s. max %.3f)\n", r->ex.ahv,
	       r->ex.run_ahv_max);
	fmt_duration(a, sizeof a, r->exposure_s);
	printf("  A(8)           %.3f m/s^2 for %s of exposure: %s\n", r->a8, a,
	       r->a8 > HAV_ELV ? "ABOVE the exposure limit value (5 m/s^2)"
	       : r->a8 > HAV_EAV ? "above the exposure action value (2.5 m/s^2)"
			       : "below the exposure action value (2.5 m/s^2)");
	fmt_duration(b, sizeof b, r->t_eav);
	fmt_duration(c, sizeof c, r->t_elv);
	printf("  points         %.0f  (EAV 100, ELV 400); time to EAV %s, to ELV %s\n", r->points,
	       b, c);
	if (isfinite(r->dy))
		printf("  Dy             %.1f years to 10 %% finger blanching (ISO 5349-1 Annex C)\n",
		       r->dy);
	if (r->tracking)
		summary_track(r);
	if (r->spec && ok) {
		printf("  1/3 octave     band Hz   unweighted   Wh-weighted  (vector sum, m/s^2)\n");
		for (size_t i = 0; i < hav_spectrum_band_count(r->spec); i++)
			printf("                 %7s   %10.3f   %10.3f\n",
			       hav_spectrum_band_label(r->spec, i), u[i], w[i]);
	}
	if (!r->flags) {
		printf("  validity       all %.3f s valid\n", r->ex.included_s);
	} else {
		printf("  validity       %.3f s excluded from the dose:", r->ex.excluded_s);
		for (int k = 0; k < HAV_FLAG_COUNT; k++)
			if (r->flags & (1u << k))
				printf(" %s %.3f s", hav_validity_flag_name(k), r->flag_s[k]);
		printf("\n");
	}
	free(u);
	free(w);
	return 0;
}
