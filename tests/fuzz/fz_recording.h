// SPDX-License-Identifier: MIT
// The recording reader under libFuzzer (fuzz_recording_csv.c, fuzz_recording_audio.c): open
// the input as havreplay does, read every frame, and feed the frames to the shared pipeline.
#ifndef HAV_FZ_RECORDING_H
#define HAV_FZ_RECORDING_H

#include <math.h>
#include <string.h>

#include "fuzz.h"
#include "pipeline.h"
#include "recording.h"

#define FZ_CHUNK     333       /* an odd read size, as the programs' are not aligned to rows */
#define FZ_MAX_FRAMES 200000   /* keeps one input's run short */

static hav_pipeline *fz_pipe;

/* One pipeline for every input (planning FFTW per input would dominate): 10 kHz, spans of
 * 0.01 s so that short inputs reach the exposure, with the tracker and the transmissibility. */
static inline void fz_recording_init(void)
{
	hav_pipeline_config c;
	hav_pipeline_config_default(&c, 10000);
	c.span_s = 0.01;
	c.track = 1;
	fz_pipe = hav_pipeline_create(&c);
	FZ_ASSERT(fz_pipe, "pipeline: cannot create");
}

/* Open as havreplay would: as given, then with the option the reader asked for. */
static inline hav_recording *fz_open(const char *path, char *err, size_t errlen)
{
	hav_recording_opts o;
	hav_recording *r;

	memset(&o, 0, sizeof o);
	if ((r = hav_recording_open(path, &o, err, errlen)))
		return r;
	FZ_ASSERT(fz_one_line(err, errlen), "open error not one line");
	if (strstr(err, "missing sample rate"))
		o.fs_hz = 10000;
	else if (strstr(err, "needs --scale"))
		o.scale = 1000;
	else
		return NULL;
	r = hav_recording_open(path, &o, err, errlen);
	FZ_ASSERT(r || fz_one_line(err, errlen), "open error not one line");
	return r;
}

/* Properties: every sample the CSV reader returns is finite (issue 12, defect 9: a value
 * beyond a float is an input error); from any source, the pipeline's dose stays finite
 * whatever the samples (defect 10: the plausibility rule). The two harnesses differ only in
 * their seeds; a mutated input may cross from one format to the other. */
static inline int fz_recording_run(const uint8_t *data, size_t size)
{
	static float fr[FZ_CHUNK * HAV_CH_COUNT];
	static hav_pipeline_block b[8];
	char path[64], err[512];
	int fd = fz_file(data, size, path, sizeof path);
	size_t total = 0;
	ssize_t n;

	if (fd < 0)
		return 0;
	err[0] = 0;
	hav_recording *r = fz_open(path, err, sizeof err);
	if (!r) {
		close(fd);
		return 0;
	}
	const hav_recording_info *in = hav_recording_info_get(r);
	FZ_ASSERT(in->fs_hz > 0 && isfinite(in->fs_hz), "fs %g", in->fs_hz);
	FZ_ASSERT(in->n_present >= 1 && in->n_present <= HAV_CH_COUNT, "%d channels",
		  in->n_present);
	int csv = in->format && !strcmp(in->format, "csv");
	hav_pipeline_reset(fz_pipe);
	while (total < FZ_MAX_FRAMES && (n = hav_recording_read(r, fr, FZ_CHUNK, err,
								    sizeof err)) > 0) {
		FZ_ASSERT((size_t)n <= FZ_CHUNK, "read %zd frames of %d", n, FZ_CHUNK);
		for (size_t i = 0; csv && i < (size_t)n * HAV_CH_COUNT; i++)
			FZ_ASSERT(isfinite(fr[i]), "CSV sample %zu is %g", total + i / HAV_CH_COUNT,
				  (double)fr[i]);
		size_t nb = hav_pipeline_execute(fz_pipe, fr, (size_t)n, b, 8);
		for (size_t k = 0; k < nb; k++)
			FZ_ASSERT(isfinite(b[k].exposure.ahv) && isfinite(b[k].span_ahv),
				  "a_hv %g, span %g", b[k].exposure.ahv, b[k].span_ahv);
		total += (size_t)n;
	}
	if (n < 0)
		FZ_ASSERT(fz_one_line(err, sizeof err), "read error not one line");
	hav_recording_close(r);
	close(fd);
	return 0;
}

#endif
