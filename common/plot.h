// SPDX-License-Identifier: MIT
// Plots with cairo: line and bar charts on stacked panels, written as PNG or SVG by extension.
#ifndef HAV_PLOT_H
#define HAV_PLOT_H

#include <stddef.h>

/*
 * Data in, file out: describe the panels with plain arrays, call hav_plot_page (or one of the
 * two ready-made pages at the end), get 0 or a negative errno with a one-line message naming
 * the file in err ("out.svg: ..."). Nothing is kept between calls; the arrays are only read.
 * The format follows the output file's extension, case-insensitive: ".png" or ".svg".
 */

/** Axis scale. A log axis drops values <= 0 (they are not drawn). */
enum hav_plot_scale { HAV_PLOT_LINEAR = 0, HAV_PLOT_LOG };

/** Chart kind. Bars: one group per x value of series[0] (a category), series side by side. */
enum hav_plot_kind { HAV_PLOT_LINES = 0, HAV_PLOT_BARS };

/** How a series of a line chart is drawn. */
enum hav_plot_style {
	HAV_PLOT_LINE = 0, /**< straight segments; a non-finite y or valid[i] == 0 breaks it */
	HAV_PLOT_STEP,     /**< sample-and-hold steps (modes, set-points) */
	HAV_PLOT_POINTS,   /**< a dot per point; points with valid[i] == 0 drawn hollow, grey */
};

/** One data series. */
typedef struct hav_plot_series {
	const char *label;          /**< legend text, or NULL for no legend entry */
	const double *x;            /**< n abscissae (bars: the categories, e.g. band centres) */
	const double *y;            /**< n ordinates; non-finite values are gaps */
	const int *valid;           /**< n flags, or NULL (all valid); see enum hav_plot_style */
	size_t n;                   /**< number of points, >= 1 */
	unsigned color;             /**< 0xRRGGBB, or 0 for the palette colour of its index */
	enum hav_plot_style style;  /**< line charts only */
	double width;               /**< line width, px; 0 = 1.5 */
} hav_plot_series;

/** A horizontal reference line (e.g. EAV) or vertical marker (e.g. f_I) with its label. */
typedef struct hav_plot_mark {
	double at;                  /**< y of a horizontal line, x of a vertical one (axis units) */
	const char *label;          /**< text drawn beside the line, or NULL */
	unsigned color;             /**< 0xRRGGBB, or 0 for dark grey */
	int dashed;                 /**< 1 for a dashed line */
} hav_plot_mark;

/** One panel: axes, series, reference lines and markers. Zero-initialise, then fill. */
typedef struct hav_plot_chart {
	const char *title;          /**< panel title, or NULL */
	const char *xlabel;         /**< x axis label with unit, e.g. "frequency, Hz", or NULL */
	const char *ylabel;         /**< y axis label with unit, or NULL */
	enum hav_plot_kind kind;
	enum hav_plot_scale xscale; /**< ignored for bars (categories are evenly spaced) */
	enum hav_plot_scale yscale;
	double xmin, xmax;          /**< x range; both 0 = from the data (and the markers) */
	double ymin, ymax;          /**< y range; both 0 = from the data (and the lines) */
	const hav_plot_series *series;
	size_t nseries;             /**< >= 1 */
	const hav_plot_mark *hlines;/**< horizontal reference lines, or NULL */
	size_t nhlines;
	const hav_plot_mark *vlines;/**< vertical markers (line charts), or NULL */
	size_t nvlines;
	const char *const *ynames;  /**< names of y = 0, 1, ... (a categorical y axis), or NULL */
	size_t nynames;
	double weight;              /**< share of the page height, relative; 0 = 1 */
	const char *missing;        /**< written in the panel when no series has a point to draw
				     *   (e.g. "no operating frequency detected"), or NULL for
				     *   "nothing to draw: no finite value"; a series of a drawn
				     *   panel with nothing to draw is named in a line at its top */
} hav_plot_chart;

/** Nominal name of a one-third-octave band centre ("31.5" for 31.62 Hz; ISO 266 R10 series
 *  when fc, Hz > 0, is within 3 % of one, else 3 significant digits) into s[0..n-1]. */
void hav_plot_band_label(char *s, size_t n, double fc_hz);

/** Palette colour i (0xRRGGBB): blue, red, green, orange, purple, brown, then again. */
unsigned hav_plot_palette(size_t i);

/**
 * Check an output name before doing the work (for option parsing: exit 2 when it fails).
 * @param path  output file name
 * @return 0 for a ".png" or ".svg" name; -EINVAL with "PATH: unknown extension (expected .png
 *         or .svg)" (or "plot: no output file") in err
 */
int hav_plot_check_path(const char *path, char *err, size_t errlen);

/**
 * Render stacked panels sharing the page width, and write the file.
 * @param path     output file, ".png" or ".svg"
 * @param width    page width, px, 200..8000
 * @param height   page height, px, 100..8000 (shared among the panels by weight)
 * @param title    page title, or NULL
 * @param charts   the panels, top to bottom
 * @param ncharts  1..16
 * @param err      receives "PATH: reason" on failure (may be NULL)
 * A panel with nothing to draw (no finite value, none > 0 on a log axis) is drawn empty with
 * hav_plot_chart.missing written in it: a page shows what it has and says what it lacks.
 * @return 0; -EINVAL for bad arguments (NULL data, zero points, bad sizes, unknown extension);
 *         -errno when the file cannot be written; -ENOMEM
 */
int hav_plot_page(const char *path, double width, double height, const char *title,
		  const hav_plot_chart *charts, size_t ncharts, char *err, size_t errlen);

/* ---- ready-made pages ------------------------------------------------------------------ */

/**
 * What `havreplay --plot` shows. Each of the three panels is drawn when its count is > 0:
 * 1. one-third-octave band r.m.s., unweighted and Wh-weighted side by side (log y);
 * 2. a_hv over time: the running a_hv (e.g. the 1 s vector r.m.s.) and the cumulative
 *    energy-equivalent a_hv since the start, with EAV and ELV drawn as the a_hv that reaches
 *    them in the day's exposure time T: a_hv = 2.5 (resp. 5) m/s^2 * sqrt(8 h / T). The
 *    cumulative line ending above the EAV line means A(8) > 2.5 m/s^2 for that T;
 * 3. the f_op track, valid estimates as dots, invalid ones hollow grey.
 * A panel whose data have nothing to draw (a steady tone: no operating frequency) is drawn
 * with a line saying what is missing.
 */
typedef struct hav_plot_replay {
	const char *title;          /**< page title (e.g. the recording's name), or NULL */
	const double *fc_hz;        /**< band centres, Hz (> 0, ascending) */
	const double *unweighted;   /**< band r.m.s., m/s^2 */
	const double *weighted;     /**< Wh-weighted band r.m.s., m/s^2 */
	size_t n_bands;
	const double *t_s;          /**< time of each a_hv value, s (ascending) */
	const double *ahv;          /**< running a_hv, m/s^2 */
	size_t n_ahv;
	double exposure_time_s;     /**< daily exposure T, s, for the EAV/ELV lines; <= 0 = 8 h */
	const double *track_t_s;    /**< time of each f_op estimate, s */
	const double *f_op_hz;      /**< operating frequency, Hz (NaN when none) */
	const int *valid;           /**< 1 where the estimate is valid, or NULL (all valid) */
	size_t n_track;
} hav_plot_replay;

/**
 * Write the replay page (1 to 3 panels, see hav_plot_replay), 1000 px wide.
 * @return as hav_plot_page; -EINVAL also when every count is 0 or an array of a panel with a
 *         non-zero count is NULL
 */
int hav_plot_replay_page(const char *path, const hav_plot_replay *r, char *err, size_t errlen);

/**
 * What `havsim sweep --plot` and `havsim run --plot` show: |T| (log-log) and phase of the
 * handle transmissibility over frequency with f_I and f_MT marked; with a run (n_run > 0),
 * a panel of pressure over time (kPa) with the mode as steps (when mode is given), and a
 * panel of f_op and f_I over time (when those arrays are given).
 */
typedef struct hav_plot_sweep {
	const char *title;          /**< page title, or NULL */
	const double *f_hz;         /**< frequencies, Hz (> 0, ascending) */
	const double *mag;          /**< |T|, dimensionless (> 0) */
	const double *phase_deg;    /**< phase of T, degrees, or NULL (no phase panel) */
	size_t n;                   /**< points of the sweep; 0 = no sweep panels */
	double f_i_hz;              /**< isolation frequency, Hz; NaN or <= 0: not marked */
	double f_mt_hz;             /**< maximum-transmissibility frequency, Hz; NaN: not marked */
	const double *run_t_s;      /**< time, s */
	const double *pressure_pa;  /**< absorber pressure, Pa */
	const int *mode;            /**< mode index into mode_names per sample, or NULL */
	const char *const *mode_names; /**< e.g. {"off","passive","adaptive","manual"} */
	size_t n_modes;
	const double *run_f_op_hz;  /**< operating frequency over time, Hz, or NULL */
	const double *run_f_i_hz;   /**< isolation frequency over time, Hz, or NULL */
	size_t n_run;               /**< samples of the run; 0 = no run panels */
} hav_plot_sweep;

/**
 * Write the sweep page (see hav_plot_sweep), 1000 px wide.
 * @return as hav_plot_page; -EINVAL also when n and n_run are both 0, a needed array is NULL,
 *         or a mode index is outside 0..n_modes-1
 */
int hav_plot_sweep_page(const char *path, const hav_plot_sweep *s, char *err, size_t errlen);

#endif
