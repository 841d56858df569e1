// SPDX-License-Identifier: MIT
// Recordings: CSV (header row, named columns) and every format libsndfile reads or writes.
#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sndfile.h>

#include "cli.h"
#include "recording.h"

#define CSV_PEEK_ROWS 1024   /* rows read ahead at open to learn fs from the t column */
#define CSV_MAX_COLS  16
#define SCALE_TAG     "hav-scale="

static const char *const chan_names[HAV_CH_COUNT] = {
	"x", "y", "z", "body_x", "body_y", "body_z",
};

const char *hav_channel_name(int ch)
{
	return ch >= 0 && ch < HAV_CH_COUNT ? chan_names[ch] : "?";
}

int hav_channel_from_name(const char *name)
{
	for (int c = 0; c < HAV_CH_COUNT; c++)
		if (!strcmp(name, chan_names[c]))
			return c;
	return -1;
}

int hav_axis_from_name(const char *name)
{
	int ch = hav_channel_from_name(name); /* the handle's slots are named by the axis alone */

	return ch >= HAV_CH_X && ch <= HAV_CH_Z ? ch - HAV_CH_X : -1;
}

int hav_channel_map_parse(const char *list, int *map, int max, char *err, size_t errlen)
{
	return hav_channel_map_parse_p(list, map, max, 0, err, errlen);
}

int hav_channel_map_parse_p(const char *list, int *map, int max, int allow_pressure, char *err,
			    size_t errlen)
{
	char buf[256], *save = NULL, *tok;
	int n = 0, seen = 0;

	if (!list || strlen(list) >= sizeof buf) {
		snprintf(err, errlen, "--channels: missing or too long (expected e.g. x,y,z)");
		return -EINVAL;
	}
	strcpy(buf, list);
	for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		int c = -1;
		while (isspace((unsigned char)*tok))
			tok++;
		if (strcmp(tok, "-") && strcmp(tok, "skip")) {
			c = allow_pressure && !strcmp(tok, "pressure") ? HAV_CH_PRESSURE
								       : hav_channel_from_name(tok);
			if (c < 0) {
				char q[72];
				snprintf(err, errlen, "--channels: unknown channel \"%s\" (expected "
					 "x,y,z,body_x,body_y,body_z%s or -)", hav_cli_quote(tok, q, sizeof q),
					 allow_pressure ? ",pressure" : "");
				return -EINVAL;
			}
			if (seen & (1 << c)) {
				snprintf(err, errlen, "--channels: \"%s\" given twice", chan_names[c]);
				return -EINVAL;
			}
			seen |= 1 << c;
		}
		if (n >= max) {
			snprintf(err, errlen, "--channels: more than %d channels", max);
			return -EINVAL;
		}
		map[n++] = c;
	}
	if (!(seen & ((1 << HAV_CH_COUNT) - 1))) {
		snprintf(err, errlen, "--channels: no acceleration channel named (expected e.g. "
			 "x,y,z)");
		return -EINVAL;
	}
	return n;
}

struct hav_recording {
	const char *path;
	hav_recording_info info;
	/* CSV */
	FILE *f;
	char *line;
	size_t line_cap;
	long lineno;
	int ncols;
	int col_slot[CSV_MAX_COLS]; /* slot per column, -1 for t */
	int t_col;
	double t0, t_prev, dt;
	long long row;              /* data rows consumed */
	float *peek;                /* rows read ahead at open */
	size_t peek_n, peek_pos;
	/* libsndfile */
	SNDFILE *sf;
	int sf_map[64];
	int sf_channels;
	float *sf_buf;
	size_t sf_buf_frames;
	double scale;
};

static int is_textual(const unsigned char *b, size_t n)
{
	if (n == 0)
		return 1;
	for (size_t i = 0; i < n; i++)
		if (b[i] == 0 || (b[i] < 0x20 && b[i] != '\n' && b[i] != '\r' && b[i] != '\t'))
			return 0;
	return 1;
}

/* Next non-empty, non-comment line with its terminator stripped; 0 at end, <0 on error. */
static int csv_next_line(hav_recording *r)
{
	ssize_t len;
	while ((len = getline(&r->line, &r->line_cap, r->f)) >= 0) {
		r->lineno++;
		while (len > 0 && (r->line[len - 1] == '\n' || r->line[len - 1] == '\r'))
			r->line[--len] = 0;
		char *p = r->line;
		while (isspace((unsigned char)*p))
			p++;
		if (*p && *p != '#')
			return 1;
	}
	return ferror(r->f) ? -EIO : 0;
}

static char *trim(char *s)
{
	while (isspace((unsigned char)*s))
		s++;
	char *e = s + strlen(s);
	while (e > s && isspace((unsigned char)e[-1]))
		*--e = 0;
	return s;
}

static const char *col_name(const hav_recording *r, int c)
{
	return c == r->t_col ? "t" : hav_channel_name(r->col_slot[c]);
}

/* Parse the current line into frame (HAV_CH_COUNT floats) and *t. */
static int csv_parse_row(hav_recording *r, float *frame, double *t, char *err, size_t errlen)
{
	char *p = r->line, *field;
	int c = 0;

	for (int k = 0; k < HAV_CH_COUNT; k++)
		frame[k] = 0.0f;
	for (;;) {
		char *comma = strchr(p, ',');
		if (comma)
			*comma = 0;
		field = trim(p);
		if (c < r->ncols) {
			char *end, q[72];
			double v;
			errno = 0;
			v = strtod(field, &end);
			if (!*field || *end) {
				snprintf(err, errlen, "%s:%ld: column \"%s\": \"%s\" is not a number "
					 "(expected a decimal such as -1.25e3)", r->path, r->lineno,
					 col_name(r, c), hav_cli_quote(field, q, sizeof q));
				return -EINVAL;
			}
			if (!isfinite(v) && errno != ERANGE) {
				snprintf(err, errlen, "%s:%ld: column \"%s\": \"%s\" is not finite "
					 "(expected a finite number)", r->path, r->lineno,
					 col_name(r, c), hav_cli_quote(field, q, sizeof q));
				return -EINVAL;
			}
			/* An underflow (ERANGE with a result of 0 or a subnormal) is a value too
			 * small to matter; an overflow, or a sample beyond a float (which would
			 * become infinite in the frame), is an input error like "inf". */
			if (!isfinite(v) || (c != r->t_col && fabs(v) > FLT_MAX)) {
				snprintf(err, errlen, "%s:%ld: column \"%s\": \"%s\" is out of range "
					 "(expected a magnitude up to %s)", r->path, r->lineno,
					 col_name(r, c), hav_cli_quote(field, q, sizeof q),
					 c == r->t_col ? "1.8e308" : "3.4e38");
				return -EINVAL;
			}
			if (c == r->t_col)
				*t = v;
			else
				frame[r->col_slot[c]] = (float)v;
		}
		c++;
		if (!comma)
			break;
		p = comma + 1;
	}
	if (c != r->ncols) {
		snprintf(err, errlen, "%s:%ld: %d fields, expected %d (one per header column)",
			 r->path, r->lineno, c, r->ncols);
		return -EINVAL;
	}
	return 0;
}

/* The t column must increase by a constant step, within 10 % of a step plus twice the
 * resolution q of a time printed with 9 significant digits (as havtune writes it: at
 * t = 8 h, q = 29 us, a third of a 10 kHz step). */
static int csv_check_t(hav_recording *r, double t, char *err, size_t errlen)
{
	if (r->row == 0) {
		r->t0 = t;
	} else {
		double step = t - r->t_prev;
		if (!(step > 0)) {
			snprintf(err, errlen, "%s:%ld: column \"t\": %.9g does not increase (previous "
				 "%.9g; expected strictly increasing times)", r->path, r->lineno, t,
				 r->t_prev);
			return -EINVAL;
		}
		if (r->dt > 0) {
			double q = 1e-9 * fabs(t) + 1e-12;
			if (fabs(step - r->dt) > 0.1 * r->dt + 2.0 * q) {
				snprintf(err, errlen, "%s:%ld: column \"t\": step %.9g s differs from the "
					 "sample period %.9g s (expected a regular t column)", r->path,
					 r->lineno, step, r->dt);
				return -EINVAL;
			}
		}
	}
	r->t_prev = t;
	return 0;
}

static int csv_open(hav_recording *r, const hav_recording_opts *o, char *err, size_t errlen)
{
	int rc = csv_next_line(r);
	int seen = 0;
	char *p, *save = NULL, *tok;

	if (rc < 0) {
		snprintf(err, errlen, "%s: read error: %s", r->path, strerror(-rc));
		return rc;
	}
	if (rc == 0) {
		snprintf(err, errlen, "%s: empty file (expected a header row such as t,x,y,z)",
			 r->path);
		return -EINVAL;
	}
	if (o && o->channels) {
		snprintf(err, errlen, "%s: --channels applies to audio files; a CSV names its "
			 "columns in the header row", r->path);
		return -EINVAL;
	}
	r->t_col = -1;
	p = r->line;
	for (tok = strtok_r(p, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		char *name = trim(tok);
		int slot;
		if (r->ncols >= CSV_MAX_COLS) {
			snprintf(err, errlen, "%s:%ld: more than %d columns", r->path, r->lineno,
				 CSV_MAX_COLS);
			return -EINVAL;
		}
		if (!strcmp(name, "t")) {
			if (r->t_col >= 0) {
				tok = name;
				goto dup;
			}
			r->t_col = r->ncols;
			r->col_slot[r->ncols++] = -1;
			continue;
		}
		slot = hav_channel_from_name(name);
		if (slot < 0) {
			char q[72];
			snprintf(err, errlen, "%s:%ld: column \"%s\": unknown column name (expected "
				 "t,x,y,z,body_x,body_y,body_z)", r->path, r->lineno,
				 hav_cli_quote(name, q, sizeof q));
			return -EINVAL;
		}
		if (seen & (1 << slot)) {
			tok = name;
			goto dup;
		}
		seen |= 1 << slot;
		r->info.present[slot] = 1;
		r->info.n_present++;
		r->col_slot[r->ncols++] = slot;
	}
	if (!seen) {
		snprintf(err, errlen, "%s:%ld: no acceleration column (expected a header row such as "
			 "t,x,y,z)", r->path, r->lineno);
		return -EINVAL;
	}

	/* Read ahead to learn fs from t, so that the caller knows it before processing. */
	r->peek = malloc(sizeof(float) * HAV_CH_COUNT * CSV_PEEK_ROWS);
	if (!r->peek) {
		snprintf(err, errlen, "%s: out of memory", r->path);
		return -ENOMEM;
	}
	double t = 0, t_first = 0;
	while (r->peek_n < CSV_PEEK_ROWS && (rc = csv_next_line(r)) > 0) {
		if ((rc = csv_parse_row(r, r->peek + r->peek_n * HAV_CH_COUNT, &t, err, errlen)))
			return rc;
		if (r->t_col >= 0) {
			if ((rc = csv_check_t(r, t, err, errlen)))
				return rc;
			if (r->row == 0)
				t_first = t;
			if (r->row == 1)
				r->dt = t - t_first;
		}
		r->row++;
		r->peek_n++;
	}
	if (rc < 0) {
		snprintf(err, errlen, "%s: read error: %s", r->path, strerror(-rc));
		return rc;
	}
	if (r->peek_n == 0) {
		snprintf(err, errlen, "%s:%ld: no data rows after the header", r->path, r->lineno);
		return -EINVAL;
	}
	if (r->t_col >= 0 && r->peek_n >= 2) {
		double fs_t = (double)(r->peek_n - 1) / (t - t_first);
		r->dt = 1.0 / fs_t;
		if (o && o->fs_hz > 0 && fabs(o->fs_hz - fs_t) > 0.01 * fs_t) {
			snprintf(err, errlen, "%s: --fs %g disagrees with the t column (%.6g Hz)",
				 r->path, o->fs_hz, fs_t);
			return -EINVAL;
		}
		r->info.fs_hz = o && o->fs_hz > 0 ? o->fs_hz : fs_t;
	} else if (o && o->fs_hz > 0) {
		r->info.fs_hz = o->fs_hz;
	} else {
		snprintf(err, errlen, "%s: missing sample rate: no t column with two or more rows, and "
			 "no --fs", r->path);
		return -EINVAL;
	}
	r->info.frames = -1;
	r->info.format = "csv";
	return 0;
dup: {
	/* the name as trimmed (a second "t" was quoted with the white space around it) */
	char q[72];
	snprintf(err, errlen, "%s:%ld: column \"%s\" appears twice", r->path, r->lineno,
		 hav_cli_quote(tok, q, sizeof q));
	return -EINVAL;
}
}

static double sf_scale_tag(SNDFILE *sf)
{
	const char *c = sf_get_string(sf, SF_STR_COMMENT);
	const char *p = c ? strstr(c, SCALE_TAG) : NULL;
	double v = p ? strtod(p + strlen(SCALE_TAG), NULL) : 0;
	return isfinite(v) && v > 0 ? v : 0;
}

static int sf_open_(hav_recording *r, const hav_recording_opts *o, char *err, size_t errlen)
{
	SF_INFO si;
	int sub, n;

	memset(&si, 0, sizeof si);
	r->sf = sf_open(r->path, SFM_READ, &si);
	if (!r->sf) {
		snprintf(err, errlen, "%s: unknown format (expected CSV with a header row, or audio "
			 "that libsndfile reads: %s)", r->path, sf_strerror(NULL));
		return -EINVAL;
	}
	if (si.channels < 1 || si.channels > 64) {
		snprintf(err, errlen, "%s: %d channels (expected 1 to 64)", r->path, si.channels);
		return -EINVAL;
	}
	r->sf_channels = si.channels;
	if (o && o->channels) {
		n = hav_channel_map_parse(o->channels, r->sf_map, 64, err, errlen);
		if (n < 0)
			return n;
		if (n != si.channels) {
			snprintf(err, errlen, "%s: --channels names %d channels, the file has %d",
				 r->path, n, si.channels);
			return -EINVAL;
		}
	} else if (si.channels == 3 || si.channels == 6) {
		for (int c = 0; c < si.channels; c++)
			r->sf_map[c] = c;
	} else {
		snprintf(err, errlen, "%s: %d channels and no --channels (the default map covers 3 "
			 "channels x,y,z or 6 x,y,z,body_x,body_y,body_z)", r->path, si.channels);
		return -EINVAL;
	}
	for (int c = 0; c < si.channels; c++)
		if (r->sf_map[c] >= 0 && !r->info.present[r->sf_map[c]]) {
			r->info.present[r->sf_map[c]] = 1;
			r->info.n_present++;
		}
	sub = si.format & SF_FORMAT_SUBMASK;
	if (sub == SF_FORMAT_FLOAT || sub == SF_FORMAT_DOUBLE) {
		r->scale = o && o->scale > 0 ? o->scale : 1.0;
	} else {
		double tag = sf_scale_tag(r->sf);
		r->scale = o && o->scale > 0 ? o->scale : tag;
		if (!(r->scale > 0)) {
			snprintf(err, errlen, "%s: integer PCM needs --scale (m/s^2 at digital full "
				 "scale)", r->path);
			return -EINVAL;
		}
	}
	/* The samples are scaled in float: a factor beyond it would make every one infinite. */
	if (!(r->scale <= FLT_MAX)) {
		snprintf(err, errlen, "%s: %s %g is out of range (expected up to 3.4e38)", r->path,
			 o && o->scale > 0 ? "--scale" : "comment \"" SCALE_TAG "\"", r->scale);
		return -EINVAL;
	}
	if (o && o->fs_hz > 0)
		r->info.fs_hz = o->fs_hz;
	else
		r->info.fs_hz = si.samplerate;
	if (!(r->info.fs_hz > 0)) {
		snprintf(err, errlen, "%s: invalid sample rate %d Hz", r->path, si.samplerate);
		return -EINVAL;
	}
	r->info.frames = si.frames;
	{
		SF_FORMAT_INFO fi = { .format = si.format & SF_FORMAT_TYPEMASK };
		r->info.format = sf_command(r->sf, SFC_GET_FORMAT_INFO, &fi, sizeof fi) == 0
					 ? fi.name : "audio";
	}
	r->sf_buf_frames = 4096;
	r->sf_buf = malloc(sizeof(float) * r->sf_buf_frames * (size_t)si.channels);
	if (!r->sf_buf) {
		snprintf(err, errlen, "%s: out of memory", r->path);
		return -ENOMEM;
	}
	return 0;
}

hav_recording *hav_recording_open(const char *path, const hav_recording_opts *opts,
				  char *err, size_t errlen)
{
	unsigned char head[512];
	size_t got;
	int rc;
	hav_recording *r;

	if (!path || !err) {
		errno = EINVAL;
		return NULL;
	}
	r = calloc(1, sizeof *r);
	if (!r) {
		snprintf(err, errlen, "%s: out of memory", path);
		return NULL;
	}
	r->path = path;
	r->f = fopen(path, "rb");
	if (!r->f) {
		snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
		goto fail;
	}
	got = fread(head, 1, sizeof head, r->f);
	if (ferror(r->f)) {
		snprintf(err, errlen, "%s: cannot read: %s", path, strerror(errno));
		goto fail;
	}
	if (opts && opts->fs_hz < 0) {
		snprintf(err, errlen, "--fs: %g is not a sample rate (expected > 0 Hz)", opts->fs_hz);
		goto fail;
	}
	if (is_textual(head, got)) {
		rewind(r->f);
		rc = csv_open(r, opts, err, errlen);
	} else {
		fclose(r->f); /* unchecked: read only; libsndfile opens the path itself */
		r->f = NULL;
		rc = sf_open_(r, opts, err, errlen);
	}
	if (rc)
		goto fail;
	return r;
fail:
	hav_recording_close(r);
	errno = EINVAL;
	return NULL;
}

const hav_recording_info *hav_recording_info_get(const hav_recording *r)
{
	return &r->info;
}

static ssize_t csv_read(hav_recording *r, float *frames, size_t n, char *err, size_t errlen)
{
	size_t k = 0;
	int rc;

	while (k < n && r->peek_pos < r->peek_n) {
		memcpy(frames + k * HAV_CH_COUNT, r->peek + r->peek_pos * HAV_CH_COUNT,
		       sizeof(float) * HAV_CH_COUNT);
		k++;
		r->peek_pos++;
	}
	while (k < n) {
		double t = 0;
		rc = csv_next_line(r);
		if (rc == 0)
			break;
		if (rc < 0) {
			snprintf(err, errlen, "%s: read error: %s", r->path, strerror(-rc));
			return rc;
		}
		if ((rc = csv_parse_row(r, frames + k * HAV_CH_COUNT, &t, err, errlen)))
			return rc;
		if (r->t_col >= 0 && (rc = csv_check_t(r, t, err, errlen)))
			return rc;
		r->row++;
		k++;
	}
	return (ssize_t)k;
}

static ssize_t sf_read_(hav_recording *r, float *frames, size_t n)
{
	size_t k = 0;
	int nc = r->sf_channels;
	float sc = (float)r->scale;
	int identity = nc == HAV_CH_COUNT && sc == 1.0f;

	for (int c = 0; identity && c < nc; c++)
		identity = r->sf_map[c] == c;
	if (identity) {
		sf_count_t got = sf_readf_float(r->sf, frames, (sf_count_t)n);
		return got > 0 ? (ssize_t)got : 0;
	}
	while (k < n) {
		size_t want = n - k < r->sf_buf_frames ? n - k : r->sf_buf_frames;
		sf_count_t got = sf_readf_float(r->sf, r->sf_buf, (sf_count_t)want);
		if (got <= 0)
			break;
		for (sf_count_t i = 0; i < got; i++) {
			float *fr = frames + (k + (size_t)i) * HAV_CH_COUNT;
			const float *in = r->sf_buf + (size_t)i * (size_t)nc;
			for (int c = 0; c < HAV_CH_COUNT; c++)
				fr[c] = 0.0f;
			for (int c = 0; c < nc; c++)
				if (r->sf_map[c] >= 0)
					fr[r->sf_map[c]] = in[c] * sc;
		}
		k += (size_t)got;
	}
	return (ssize_t)k;
}

ssize_t hav_recording_read(hav_recording *r, float *frames, size_t n, char *err, size_t errlen)
{
	if (!r || !frames)
		return -EINVAL;
	return r->sf ? sf_read_(r, frames, n) : csv_read(r, frames, n, err, errlen);
}

void hav_recording_close(hav_recording *r)
{
	if (!r)
		return;
	/* unchecked: a recording read, not written */
	if (r->f)
		fclose(r->f);
	if (r->sf)
		sf_close(r->sf);
	free(r->line);
	free(r->peek);
	free(r->sf_buf);
	free(r);
}

struct hav_recording_writer {
	FILE *f;
	SNDFILE *sf;
	int chans[HAV_CH_COUNT];
	int nch;
	double fs;
	double inv_scale;
	unsigned long long row;
	float buf[4096 * HAV_CH_COUNT];
};

static int major_from_ext(const char *path)
{
	const char *dot = strrchr(path, '.');
	int count = 0;

	if (!dot)
		return 0;
	dot++;
	sf_command(NULL, SFC_GET_FORMAT_MAJOR_COUNT, &count, sizeof count);
	for (int i = 0; i < count; i++) {
		SF_FORMAT_INFO fi = { .format = i };
		sf_command(NULL, SFC_GET_FORMAT_MAJOR, &fi, sizeof fi);
		if (fi.extension && !strcasecmp(fi.extension, dot))
			return fi.format;
	}
	if (!strcasecmp(dot, "aif"))
		return SF_FORMAT_AIFF;
	return 0;
}

hav_recording_writer *hav_recording_writer_open(const char *path, double fs_hz, const int *chans,
						int nch, double scale, char *err, size_t errlen)
{
	hav_recording_writer *w;
	const char *dot;

	if (!path || !chans || nch < 1 || nch > HAV_CH_COUNT || !(fs_hz > 0) || scale < 0) {
		snprintf(err, errlen, "recording writer: bad arguments");
		errno = EINVAL;
		return NULL;
	}
	w = calloc(1, sizeof *w);
	if (!w) {
		snprintf(err, errlen, "%s: out of memory", path);
		return NULL;
	}
	for (int c = 0; c < nch; c++) {
		if (chans[c] < 0 || chans[c] >= HAV_CH_COUNT) {
			snprintf(err, errlen, "recording writer: bad channel slot %d", chans[c]);
			goto fail;
		}
		w->chans[c] = chans[c];
	}
	w->nch = nch;
	w->fs = fs_hz;
	dot = strrchr(path, '.');
	if (dot && !strcasecmp(dot, ".csv")) {
		w->f = fopen(path, "w");
		if (!w->f) {
			snprintf(err, errlen, "%s: cannot create: %s", path, strerror(errno));
			goto fail;
		}
		fputs("t", w->f);
		for (int c = 0; c < nch; c++)
			fprintf(w->f, ",%s", hav_channel_name(chans[c]));
		fputc('\n', w->f);
		return w;
	}
	int major = major_from_ext(path);
	if (!major) {
		snprintf(err, errlen, "%s: unknown output format (expected .csv or an extension "
			 "libsndfile writes, such as .wav or .flac)", path);
		goto fail;
	}
	SF_INFO si = { .samplerate = (int)lrint(fs_hz), .channels = nch };
	if (fabs(si.samplerate - fs_hz) > 1e-9 * fs_hz) {
		snprintf(err, errlen, "%s: %g Hz is not an integer rate (audio formats store whole Hz; "
			 "write .csv instead)", path, fs_hz);
		goto fail;
	}
	si.format = major | SF_FORMAT_FLOAT;
	if (!sf_format_check(&si)) {
		si.format = major | SF_FORMAT_PCM_24;
		w->inv_scale = 1.0 / (scale > 0 ? scale : 1000.0);
	}
	if (!sf_format_check(&si)) {
		snprintf(err, errlen, "%s: libsndfile cannot write %d channels at %d Hz in this "
			 "format", path, nch, si.samplerate);
		goto fail;
	}
	w->sf = sf_open(path, SFM_WRITE, &si);
	if (!w->sf) {
		snprintf(err, errlen, "%s: cannot create: %s", path, sf_strerror(NULL));
		goto fail;
	}
	if (w->inv_scale > 0) {
		char tag[64];
		sf_command(w->sf, SFC_SET_CLIPPING, NULL, SF_TRUE);
		snprintf(tag, sizeof tag, SCALE_TAG "%.9g", 1.0 / w->inv_scale);
		sf_set_string(w->sf, SF_STR_COMMENT, tag);
	} else {
		w->inv_scale = 0;
	}
	return w;
fail:
	free(w);
	errno = EINVAL;
	return NULL;
}

int hav_recording_writer_write(hav_recording_writer *w, const float *frames, size_t n)
{
	if (!w || (!frames && n))
		return -EINVAL;
	if (w->f) {
		for (size_t i = 0; i < n; i++, w->row++) {
			fprintf(w->f, "%.9g", (double)w->row / w->fs);
			for (int c = 0; c < w->nch; c++)
				fprintf(w->f, ",%.7g", (double)frames[i * HAV_CH_COUNT + (size_t)w->chans[c]]);
			fputc('\n', w->f);
		}
		return ferror(w->f) ? -EIO : 0;
	}
	while (n) {
		size_t k = n < 4096 ? n : 4096;
		float g = w->inv_scale > 0 ? (float)w->inv_scale : 1.0f;
		for (size_t i = 0; i < k; i++)
			for (int c = 0; c < w->nch; c++)
				w->buf[i * (size_t)w->nch + (size_t)c] =
					frames[i * HAV_CH_COUNT + (size_t)w->chans[c]] * g;
		if (sf_writef_float(w->sf, w->buf, (sf_count_t)k) != (sf_count_t)k)
			return -EIO;
		frames += k * HAV_CH_COUNT;
		n -= k;
	}
	return 0;
}

int hav_recording_writer_close(hav_recording_writer *w)
{
	int rc = 0;
	if (!w)
		return 0;
	if (w->f && fclose(w->f))
		rc = -EIO;
	if (w->sf && sf_close(w->sf))
		rc = -EIO;
	free(w);
	return rc;
}
