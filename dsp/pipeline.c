// SPDX-License-Identifier: MIT
// The measurement pipeline shared by havd and havreplay, processed in fixed spans.
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pipeline.h"
#include "wh_filter.h"

struct hav_pipeline {
	hav_pipeline_config cfg;
	size_t span_len;           /* frames per span */
	float *span;               /* span_len frames of HAV_CH_COUNT floats */
	size_t fill;
	float *tmp;                /* one channel of a span */
	float *aw;                 /* span_len frames of weighted x,y,z */
	hav_wh_filter *wh[3];      /* per handle axis; NULL when the axis is absent */
	hav_validity *valid;
	hav_validity *body_valid;  /* sanitises body channels for the tracker; not the dose */
	hav_exposure *exp;
	hav_spectrum *spec;
	hav_tracker *trk;
	hav_xfer *xf;
	int trk_ch;                /* slot the tracker follows */
	int ref_ch, resp_ch;       /* body and handle slots of the transmissibility (the working
				    * axis's), -1 without one */
	hav_tracker_estimate last;
	uint64_t index;
	uint64_t frames_done;
	double flag_s[HAV_FLAG_COUNT];
	unsigned flags_seen;
};

void hav_pipeline_config_default(hav_pipeline_config *c, double fs_hz)
{
	memset(c, 0, sizeof *c);
	c->fs_hz = fs_hz;
	c->present = (1u << HAV_CH_COUNT) - 1;
	c->span_s = 0.1;
	c->working_axis = 2;
}

void hav_pipeline_xfer_config(hav_xfer_config *xc, double fs_hz)
{
	hav_xfer_config_default(xc, fs_hz);
	xc->stride = HAV_CH_COUNT;
	xc->retune = 0.12;
}

void hav_pipeline_tuner_input(const hav_pipeline_block *b, double *t_center_s, double t_delay_s,
			      double pressure_pa, hav_tuner_input *in)
{
	if (b->n_track)
		*t_center_s = b->track[b->n_track - 1].t_center_s;
	memset(in, 0, sizeof *in);
	in->dt_s = b->span_s;
	in->f_op_hz = b->f_op_valid ? b->f_op_hz : NAN;
	in->f_valid = b->f_op_valid;
	in->f_age_s = b->t_end_s - *t_center_s;
	in->t_f_hz = b->xfer.f_hz;
	in->t_re = b->xfer.re;
	in->t_im = b->xfer.im;
	in->t_coh = b->xfer.coh;
	in->t_valid = b->xfer.valid;
	in->t_delay_s = t_delay_s;
	in->pressure_pa = pressure_pa;
	in->faults = (b->tuner_flags & HAV_PIPELINE_TUNER_FAULT_FLAGS) ? HAV_TUNER_FAULT_SENSOR : 0u;
}

hav_pipeline *hav_pipeline_create(const hav_pipeline_config *c)
{
	hav_pipeline *p;

	if (!c || !isfinite(c->fs_hz) || c->fs_hz < HAV_WH_FS_MIN || !isfinite(c->range) ||
	    c->range < 0 || !(c->present & HAV_MASK_HANDLE) ||
	    (c->present & ~((1u << HAV_CH_COUNT) - 1)) || !(c->span_s >= 0.01 && c->span_s <= 1) ||
	    c->working_axis < 0 || c->working_axis > 2) {
		errno = EINVAL;
		return NULL;
	}
	p = calloc(1, sizeof *p);
	if (!p)
		goto nomem;
	p->cfg = *c;
	p->span_len = (size_t)lround(c->span_s * c->fs_hz);
	p->span = calloc(p->span_len * HAV_CH_COUNT, sizeof(float));
	p->tmp = calloc(p->span_len, sizeof(float));
	p->aw = calloc(p->span_len * 3, sizeof(float));
	if (!p->span || !p->tmp || !p->aw)
		goto nomem;
	for (int a = 0; a < 3; a++)
		if ((c->present & (1u << a)) && !(p->wh[a] = hav_wh_filter_create(c->fs_hz)))
			goto nomem;
	p->valid = hav_validity_create(c->fs_hz, HAV_CH_COUNT, c->range);
	p->exp = hav_exposure_create(c->fs_hz);
	if (!p->valid || !p->exp)
		goto nomem;
	p->trk_ch = p->ref_ch = p->resp_ch = -1;
	if (c->spectrum) {
		hav_spectrum_config sc;
		hav_spectrum_config_default(&sc, c->fs_hz, 3);
		sc.stride = HAV_CH_COUNT;
		sc.avg_tau_s = c->spectrum_tau_s;
		sc.wisdom_path = c->wisdom_path;
		if (!(p->spec = hav_spectrum_create(&sc)))
			goto fail;
	}
	if (c->track) {
		/* PHYSICS.md §5: the drill body's working axis carries the percussion cleanly. The
		 * tracker takes the first present of the body's working axis, its other axes, then
		 * the handle's in the same order; the transmissibility is the absorber's, the
		 * working axis's body -> handle, and only when both are present. */
		for (int i = 0; i < 6 && p->trk_ch < 0; i++) {
			int ch = (i < 3 ? HAV_CH_BODY_X : HAV_CH_X) + (c->working_axis + i) % 3;
			if (c->present & (1u << ch))
				p->trk_ch = ch;
		}
		int ref = HAV_CH_BODY_X + c->working_axis, resp = HAV_CH_X + c->working_axis;
		if ((c->present & (1u << ref)) && (c->present & (1u << resp))) {
			p->ref_ch = ref;
			p->resp_ch = resp;
		}
		hav_tracker_config tc;
		hav_tracker_config_default(&tc, c->fs_hz);
		tc.stride = HAV_CH_COUNT;
		tc.wisdom_path = c->wisdom_path;
		if (!(p->trk = hav_tracker_create(&tc)))
			goto fail;
		if ((c->present & HAV_MASK_BODY) &&
		    !(p->body_valid = hav_validity_create(c->fs_hz, HAV_CH_COUNT, c->range)))
			goto fail;
		if (p->resp_ch >= 0) {
			hav_xfer_config xc;
			hav_pipeline_xfer_config(&xc, c->fs_hz);
			if (!(p->xf = hav_xfer_create(&xc)))
				goto fail;
		}
		hav_tracker_last(p->trk, &p->last);
	}
	return p;
fail:
	{
		int e = errno;
		hav_pipeline_destroy(p);
		errno = e;
		return NULL;
	}
nomem:
	hav_pipeline_destroy(p);
	errno = ENOMEM;
	return NULL;
}

const hav_pipeline_config *hav_pipeline_config_get(const hav_pipeline *p)
{
	return &p->cfg;
}

int hav_pipeline_band_limited(const hav_pipeline *p)
{
	for (int a = 0; a < 3; a++)
		if (p->wh[a])
			return hav_wh_filter_band_limited(p->wh[a]);
	return 0;
}

void hav_pipeline_reset(hav_pipeline *p)
{
	for (int a = 0; a < 3; a++)
		hav_wh_filter_reset(p->wh[a]);
	hav_validity_reset(p->valid);
	hav_validity_reset(p->body_valid);
	hav_exposure_reset(p->exp);
	hav_spectrum_reset(p->spec);
	hav_tracker_reset(p->trk);
	hav_xfer_reset(p->xf);
	if (p->trk)
		hav_tracker_last(p->trk, &p->last);
	p->fill = 0;
	p->index = 0;
	p->frames_done = 0;
	memset(p->flag_s, 0, sizeof p->flag_s);
	p->flags_seen = 0;
}

/* The faults of one channel in the span just examined (the body's by the body's validity
 * stage, the handle's by the dose's); 0 for none (-1) */
static unsigned channel_faults(const hav_pipeline *p, int ch)
{
	if (ch < 0)
		return 0;
	return hav_validity_channel_flags(ch >= HAV_CH_BODY_X ? p->body_valid : p->valid, ch);
}

static void process_span(hav_pipeline *p, size_t n, hav_pipeline_block *out)
{
	const double fs = p->cfg.fs_hz;
	unsigned flags = hav_validity_execute(p->valid, p->span, n,
					      p->cfg.present & HAV_MASK_HANDLE);
	double ms[3];

	if (p->wh[0] && p->wh[1] && p->wh[2]) {
		hav_wh_filter_execute3(p->wh, p->span, HAV_CH_COUNT, p->aw, 3, n);
	} else {
		for (int a = 0; a < 3; a++) {
			for (size_t i = 0; i < n; i++)
				p->tmp[i] = p->span[i * HAV_CH_COUNT + (size_t)a];
			if (p->wh[a])
				hav_wh_filter_execute(p->wh[a], p->tmp, p->tmp, n);
			else
				memset(p->tmp, 0, n * sizeof *p->tmp);
			for (size_t i = 0; i < n; i++)
				p->aw[3 * i + (size_t)a] = p->tmp[i];
		}
	}
	hav_exposure_execute(p->exp, p->aw, n, flags == 0, ms);

	if (p->spec)
		hav_spectrum_execute(p->spec, p->span, n);
	size_t nt = 0;
	unsigned tflags = 0; /* the faults of the channels the tracker and T read */
	if (p->trk) {
		if (p->body_valid)
			(void)hav_validity_execute(p->body_valid, p->span, n,
						   p->cfg.present & HAV_MASK_BODY);
		hav_tracker_estimate *te = out ? out->track : NULL;
		nt = hav_tracker_execute(p->trk, p->span + p->trk_ch, n, te,
					 out ? HAV_PIPELINE_MAX_TRACK : 0);
		hav_tracker_last(p->trk, &p->last);
		/* (T's body channel, when there is a T, is the tracker's: the working axis's) */
		tflags = channel_faults(p, p->trk_ch) | channel_faults(p, p->resp_ch);
		if (p->xf) {
			/* follow the tracker; a fault of the working axis's body or handle channel
			 * (not of another axis: a broken body y must not stop the tuner on z) or a
			 * lost lock freezes the averages */
			hav_xfer_set_frequency(p->xf, p->last.valid && !tflags ? p->last.f_hz : NAN);
			hav_xfer_execute(p->xf, p->span + p->ref_ch, p->span + p->resp_ch, n);
		}
	}

	double span_s = (double)n / fs;
	for (int b = 0; b < HAV_FLAG_COUNT; b++)
		if (flags & (1u << b))
			p->flag_s[b] += span_s;
	p->flags_seen |= flags;
	p->frames_done += n;
	if (out) {
		out->index = p->index;
		out->t_end_s = (double)p->frames_done / fs;
		out->span_s = span_s;
		out->flags = flags;
		out->tuner_flags = tflags;
		for (int a = 0; a < 3; a++)
			out->span_ahw[a] = sqrt(ms[a] / (double)n);
		out->span_ahv = sqrt((ms[0] + ms[1] + ms[2]) / (double)n);
		hav_exposure_get(p->exp, &out->exposure);
		out->n_track = nt;
		out->f_op_valid = p->trk ? p->last.valid : 0;
		out->f_op_hz = out->f_op_valid ? p->last.f_hz : NAN;
		memset(&out->xfer, 0, sizeof out->xfer);
		out->xfer.f_hz = NAN;
		if (p->xf)
			hav_xfer_get(p->xf, 1, &out->xfer);
	}
	p->index++;
}

size_t hav_pipeline_execute(hav_pipeline *p, const float *frames, size_t n,
			    hav_pipeline_block *out, size_t max_out)
{
	size_t written = 0;

	while (n) {
		size_t k = p->span_len - p->fill;
		if (k > n)
			k = n;
		memcpy(p->span + p->fill * HAV_CH_COUNT, frames, k * HAV_CH_COUNT * sizeof(float));
		p->fill += k;
		frames += k * HAV_CH_COUNT;
		n -= k;
		if (p->fill == p->span_len) {
			process_span(p, p->fill, written < max_out ? &out[written] : NULL);
			if (written < max_out)
				written++;
			p->fill = 0;
		}
	}
	return written;
}

size_t hav_pipeline_flush(hav_pipeline *p, hav_pipeline_block *out)
{
	if (!p->fill)
		return 0;
	process_span(p, p->fill, out);
	p->fill = 0;
	return out ? 1 : 0;
}

double hav_pipeline_xfer_delay_s(const hav_pipeline *p)
{
	return p && p->xf ? hav_xfer_delay_s(p->xf) : NAN;
}

void hav_pipeline_restart_xfer(hav_pipeline *p)
{
	if (p)
		hav_xfer_reset(p->xf);
}

const hav_spectrum *hav_pipeline_spectrum(const hav_pipeline *p)
{
	return p->spec;
}

int hav_pipeline_track_channel(const hav_pipeline *p)
{
	return p->trk ? p->trk_ch : -1;
}

int hav_pipeline_xfer_channel(const hav_pipeline *p)
{
	return p->xf ? p->resp_ch : -1;
}

hav_exposure *hav_pipeline_exposure(hav_pipeline *p)
{
	return p->exp;
}

void hav_pipeline_flag_seconds(const hav_pipeline *p, double secs[HAV_FLAG_COUNT])
{
	memcpy(secs, p->flag_s, sizeof p->flag_s);
}

unsigned hav_pipeline_flags_seen(const hav_pipeline *p)
{
	return p->flags_seen;
}

void hav_pipeline_destroy(hav_pipeline *p)
{
	if (!p)
		return;
	for (int a = 0; a < 3; a++)
		hav_wh_filter_destroy(p->wh[a]);
	hav_validity_destroy(p->valid);
	hav_validity_destroy(p->body_valid);
	hav_exposure_destroy(p->exp);
	hav_spectrum_destroy(p->spec);
	hav_tracker_destroy(p->trk);
	hav_xfer_destroy(p->xf);
	free(p->span);
	free(p->tmp);
	free(p->aw);
	free(p);
}
