// SPDX-License-Identifier: MIT
// havweb's history: a person's days from havfleet's record store (read only), as the JSON of
// /api/history and the CSV of /api/history.csv (havfleet history --csv's columns, every text
// field that a spreadsheet would run as a formula led by a quote).
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "havweb.h"
#include "json.h"
#include "records.h"
#include "report.h"

struct web_history {
	pthread_mutex_t mu;  /* the history's connection: records.c is used from one thread */
	char path[PATH_MAX];
	hav_records *r;      /* opened at the first request, again after a failure */
	/* the reports' own connection and mutex: a report verifies the whole store (seconds on
	 * a store of years), so it never holds the history's mutex, and one is drawn at a time
	 * (another asked meanwhile is told to come back: web_history_pdf's -EBUSY) */
	pthread_mutex_t rmu;
	hav_records *rr;
};

web_history *web_history_create(const char *path)
{
	web_history *h = calloc(1, sizeof *h);

	if (!h)
		return NULL;
	pthread_mutex_init(&h->mu, NULL);
	pthread_mutex_init(&h->rmu, NULL);
	snprintf(h->path, sizeof h->path, "%s", path ? path : "");
	return h;
}

void web_history_destroy(web_history *h)
{
	if (!h)
		return;
	hav_records_close(h->r);
	hav_records_close(h->rr);
	pthread_mutex_destroy(&h->mu);
	pthread_mutex_destroy(&h->rmu);
	free(h);
}

int web_history_args(const char *op, const char *from, const char *to, char *err, size_t errlen)
{
	if (!op || !hav_operator_id_valid(op)) {
		snprintf(err, errlen, "operator: not " HAV_OPERATOR_ID_RULE);
		return -EINVAL;
	}
	if ((from && !hav_records_day_valid(from)) || (to && !hav_records_day_valid(to))) {
		snprintf(err, errlen, "%s: not a day YYYY-MM-DD",
			 from && !hav_records_day_valid(from) ? "from" : "to");
		return -EINVAL;
	}
	if (from && to && strcmp(from, to) > 0) {
		snprintf(err, errlen, "from: after to");
		return -EINVAL;
	}
	return 0;
}

/* A connection to the store (*r: h->r under h->mu, h->rr under h->rmu), opened when it is
 * not. A store havfleet has not made yet is -ENOENT now and may be there at the next request. */
static int store_of(const web_history *h, hav_records **r, char *err, size_t errlen)
{
	if (*r)
		return 0;
	if (!*h->path) {
		snprintf(err, errlen, "no record store: [store] path = none");
		return -ENOENT;
	}
	*r = hav_records_open(h->path, HAV_RECORDS_READONLY, err, errlen);
	if (!*r) {
		if (errno != ENOENT)
			return -EIO; /* its words (the path) for the log: do_history */
		/* not the store's path: anyone reads the history (an audit) */
		snprintf(err, errlen, "no record store yet (havfleet has not made it)");
		return -ENOENT;
	}
	return 0;
}

static int store(web_history *h, char *err, size_t errlen)
{
	return store_of(h, &h->r, err, errlen);
}

/* After a failed query the connection is closed: the next request opens the file anew (one
 * replaced under havweb, say). */
static int failed_of(hav_records **r, int rc)
{
	hav_records_close(*r);
	*r = NULL;
	return rc == -ENOENT ? -EIO : rc;
}

static int failed(web_history *h, int rc)
{
	return failed_of(&h->r, rc);
}

/* At a request's end: a store of an older schema was read into memory to be migrated there (the
 * file untouched): a snapshot, not kept for the next request, which reads the file again (once
 * havfleet has migrated it, a connection to the file that is kept) */
static void request_done(hav_records **r)
{
	if (hav_records_is_copy(*r)) {
		hav_records_close(*r);
		*r = NULL;
	}
}

static void tool_json(hav_json *j, const struct hav_records_tool *t)
{
	hav_json_obj(j, NULL);
	hav_json_str(j, "device", t->p.device_id);
	hav_json_str(j, "model", t->p.tool_model);
	hav_json_str(j, "sensor", t->p.sensor_model);
	hav_json_num(j, "ahv", t->p.ahv);
	hav_json_num(j, "trigger_time_s", t->p.trigger_s);
	hav_json_num(j, "a8", t->p.a8);
	hav_json_num(j, "points", t->p.points);
	hav_json_int(j, "amendment", t->amendment);
	hav_json_bool(j, "sealed", t->seal.seq != 0);
	hav_json_end(j);
}

static void day_json(hav_json *j, const hav_records_day *d)
{
	hav_json_obj(j, NULL);
	hav_json_str(j, "day", d->day);
	hav_json_num(j, "a8", d->a8);
	hav_json_num(j, "points", d->points);
	hav_json_str(j, "status", d->status);
	hav_json_int(j, "amendment", d->amendment);
	hav_json_bool(j, "sealed", d->seal.seq != 0);
	if (d->seal.seq)
		hav_json_int(j, "seal_seq", d->seal.seq);
	else
		hav_json_null(j, "seal_seq");
	hav_json_int(j, "tools_total", (long long)(d->n_tools + d->n_more));
	hav_json_arr(j, "tools");
	for (size_t i = 0; i < d->n_tools; i++)
		tool_json(j, &d->tools[i]);
	hav_json_end(j);
	hav_json_end(j);
}

int web_history_json(web_history *h, const char *op, const char *from, const char *to,
		     FILE *out, char *err, size_t errlen)
{
	char (*list)[32] = NULL;
	hav_records_day *d = NULL;
	long n = 0, total;
	size_t shown = 0;
	int rc;
	hav_json j;

	pthread_mutex_lock(&h->mu);
	if ((rc = store(h, err, errlen)) < 0)
		goto out;
	/* the days (32 bytes each) counted and listed, then the newest WEB_HISTORY_DAYS loaded
	 * one at a time into one day (the report's loader, records.h) */
	if ((total = hav_records_days(h->r, op, from, to, NULL, 0, err, errlen)) < 0) {
		rc = failed(h, (int)total);
		goto out;
	}
	if (!(list = calloc(total ? (size_t)total : 1, sizeof *list)) ||
	    !(d = malloc(sizeof *d))) {
		snprintf(err, errlen, "no memory");
		rc = -ENOMEM;
		goto out;
	}
	if ((n = hav_records_days(h->r, op, from, to, list, (size_t)total, err, errlen)) < 0) {
		rc = failed(h, (int)n);
		goto out;
	}
	if (n > total)  /* havfleet added a day between the two queries: shown next time */
		n = total;
	hav_json_init(&j, out);
	hav_json_obj(&j, NULL);
	hav_json_str(&j, "operator", op);
	hav_json_str(&j, "from", from);
	hav_json_str(&j, "to", to);
	hav_json_num(&j, "eav", 2.5);
	hav_json_num(&j, "elv", 5.0);
	hav_json_arr(&j, "days");
	/* newest first */
	for (long i = n - 1; i >= 0 && shown < WEB_HISTORY_DAYS; i--) {
		rc = hav_records_day_load(h->r, op, list[i], d, err, errlen);
		if (rc < 0) {
			rc = failed(h, rc);
			goto out;
		}
		if (rc == 0)
			continue;   /* gone between the list and the load: not shown */
		day_json(&j, d);
		shown++;
	}
	rc = 0;
	hav_json_end(&j);
	hav_json_int(&j, "not_shown", n - (long)shown);
	hav_json_int(&j, "max", WEB_HISTORY_DAYS);
	hav_json_end(&j);
out:
	request_done(&h->r);
	pthread_mutex_unlock(&h->mu);
	free(d);
	free(list);
	return rc;
}

int web_history_csv(web_history *h, const char *op, const char *from, const char *to,
		    FILE *out, char *err, size_t errlen)
{
	long n = 0;
	int rc;

	/* the rows straight from havfleet history's writer (hav_records_history), whose CSV
	 * leads every formula-like text field by a ' ; at most WEB_HISTORY_DAYS days, as the
	 * JSON shows: the file is made in memory under the mutex */
	pthread_mutex_lock(&h->mu);
	if ((rc = store(h, err, errlen)) == 0 &&
	    (n = hav_records_days(h->r, op, from, to, NULL, 0, err, errlen)) > WEB_HISTORY_DAYS) {
		snprintf(err, errlen, "a CSV here is at most %d days (%ld asked): narrow the range "
			 "(from, to), or use havfleet history --csv", WEB_HISTORY_DAYS, n);
		rc = -EINVAL;
	} else if (rc == 0 && n < 0) {
		rc = failed(h, (int)n);
	}
	if (rc == 0 &&
	    (n = hav_records_history(h->r, op, NULL, from, to, HAV_RECORDS_CSV, out, err, errlen)) < 0)
		rc = failed(h, (int)n);
	request_done(&h->r);
	pthread_mutex_unlock(&h->mu);
	return rc;
}

int web_history_pdf(web_history *h, const char *op, const char *from, const char *to,
		    char **buf, size_t *len, char *err, size_t errlen)
{
	const char *tmp = getenv("TMPDIR");
	char path[PATH_MAX];
	struct stat st;
	FILE *f = NULL;
	long n = 0;
	int fd, rc;

	*buf = NULL;
	*len = 0;
	/* one report at a time, on its own connection (struct web_history): another asked
	 * meanwhile is told so at once, before anything is made for it */
	if (pthread_mutex_trylock(&h->rmu) != 0) {
		snprintf(err, errlen, "a report is being drawn: ask again in a moment");
		return -EBUSY;
	}
	/* the report is drawn into a file of its own (cairo's PDF surface writes a stream),
	 * read back and removed */
	snprintf(path, sizeof path, "%s/havweb-report-XXXXXX.pdf", tmp && *tmp ? tmp : "/tmp");
	if ((fd = mkstemps(path, 4)) < 0) {
		snprintf(err, errlen, "report: a temporary file: %s", strerror(errno));
		pthread_mutex_unlock(&h->rmu);
		return -EIO;
	}
	close(fd);  /* unchecked: nothing written through it; hav_report_write opens it again */
	rc = store_of(h, &h->rr, err, errlen);
	/* a web report is at most WEB_REPORT_DAYS pages: anyone who reads the history may ask
	 * for one (havfleet report makes longer ones) */
	if (rc == 0 && (n = hav_records_days(h->rr, op, from, to, NULL, 0, err, errlen)) >
			       WEB_REPORT_DAYS) {
		snprintf(err, errlen, "a report here is at most %d days (%ld asked): narrow the "
			 "range, or use havfleet report", WEB_REPORT_DAYS, n);
		rc = -EINVAL;
	} else if (rc == 0 && n < 0) {
		rc = failed_of(&h->rr, (int)n);
	}
	if (rc == 0) {
		rc = hav_report_write(h->rr, h->path, op, from, to, NULL, path, err, errlen);
		if (rc < 0 && rc != -ENOENT && rc != -EINVAL)
			rc = failed_of(&h->rr, rc);
	}
	request_done(&h->rr);
	pthread_mutex_unlock(&h->rmu);
	if (rc == 0 && (!(f = fopen(path, "rb")) || fstat(fileno(f), &st) < 0 ||
			!(*buf = malloc((size_t)st.st_size + 1)) ||
			fread(*buf, 1, (size_t)st.st_size, f) != (size_t)st.st_size)) {
		snprintf(err, errlen, "report: reading it back: %s", strerror(errno ? errno : EIO));
		free(*buf);
		*buf = NULL;
		rc = -EIO;
	}
	if (rc == 0)
		*len = (size_t)st.st_size;
	if (f)
		fclose(f);  /* unchecked: read only */
	unlink(path);       /* unchecked: a temporary file; ENOENT after a failed report */
	return rc;
}
