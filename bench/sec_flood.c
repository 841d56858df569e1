// SPDX-License-Identifier: MIT
// Benchmark helper of bench_security.sh: exposure samples written unthrottled by one process
// ("pub", a havd identity) and counted by another ("sub", a viewer), on whatever domain
// CYCLONEDDS_URI configures (plain or secured): the delivered throughput.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ddssec.h"
#include "havtune/havtune.h"
#include "havtune/topics.h"

#define NDEV 16 /* instances written in turn: keep-last 1 per device (the topic's QoS) */

static double now(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Write for secs once a reader matched (up to 10 s); print the count. */
static int flood_pub(dds_entity_t pp, dds_entity_t tp, double secs)
{
	dds_qos_t *q = hav_topic_qos(HAV_T_EXPOSURE);
	dds_entity_t wr = dds_create_writer(pp, tp, q, NULL);
	dds_publication_matched_status_t ms = { 0 };
	havtune_Exposure x;
	unsigned long long n = 0;
	double t0 = now(), t;

	dds_delete_qos(q);
	if (wr < 0) {
		fprintf(stderr, "sec_flood: writer: %s\n", dds_strretcode(wr));
		return 1;
	}
	while (dds_get_publication_matched_status(wr, &ms) == 0 && ms.current_count == 0 &&
	       now() - t0 < 10.0)
		dds_sleepfor(DDS_MSECS(5));
	if (ms.current_count == 0) {
		fprintf(stderr, "sec_flood: no reader matched in 10 s\n");
		return 1;
	}
	memset(&x, 0, sizeof x);
	snprintf(x.day, sizeof x.day, "2026-01-01");
	t0 = now();
	while ((t = now()) - t0 < secs) {
		snprintf(x.device_id, sizeof x.device_id, "flood-%llu", n % NDEV);
		x.span_index = n;
		x.ahv = (double)n;
		if (dds_write(wr, &x) < 0)
			break;
		n++;
	}
	printf("written %llu in %.2f s\n", n, t - t0);
	return 0;
}

/* Count the samples taken in secs from the first one; print count and rate. */
static int flood_sub(dds_entity_t pp, dds_entity_t tp, double secs)
{
	dds_qos_t *q = hav_topic_qos(HAV_T_EXPOSURE);
	dds_entity_t rd = dds_create_reader(pp, tp, q, NULL), ws, rc;
	unsigned long long n = 0;
	double t0 = 0.0, t = 0.0, start = now();

	dds_delete_qos(q);
	if (rd < 0) {
		fprintf(stderr, "sec_flood: reader: %s\n", dds_strretcode(rd));
		return 1;
	}
	ws = dds_create_waitset(pp);
	rc = dds_create_readcondition(rd, DDS_ANY_STATE);
	dds_waitset_attach(ws, rc, 0);
	for (;;) {
		void *buf[64] = { 0 };
		dds_sample_info_t si[64];
		int k;

		dds_waitset_wait(ws, NULL, 0, DDS_MSECS(100));
		k = dds_take(rd, buf, si, 64, 64);
		t = now();
		for (int i = 0; i < k; i++)
			if (si[i].valid_data) {
				if (!n)
					t0 = t;
				n++;
			}
		if (k > 0)
			dds_return_loan(rd, buf, k);
		if (n && t - t0 >= secs)
			break;
		if (!n && t - start > 15.0) {
			fprintf(stderr, "sec_flood: nothing received in 15 s\n");
			return 1;
		}
	}
	printf("received %llu in %.2f s: %.0f samples/s\n", n, t - t0, (double)n / (t - t0));
	return 0;
}

int main(int argc, char **argv)
{
	dds_entity_t pp, tp;
	double secs;
	int rc;

	if (argc != 3 || (strcmp(argv[1], "pub") && strcmp(argv[1], "sub")) ||
	    (secs = atof(argv[2])) <= 0.0 || secs > 600.0) {
		fprintf(stderr, "usage: sec_flood pub|sub SECONDS (0 < SECONDS <= 600)\n");
		return 2;
	}
	if (hav_dds_security_check("sec_flood") < 0)
		return 2;
	pp = hav_dds_participant(-1);
	if (pp < 0) {
		fprintf(stderr, "sec_flood: participant: %s\n", dds_strretcode(pp));
		return 1;
	}
	tp = hav_topic_create(pp, HAV_T_EXPOSURE, getenv("HAV_TOPIC_PREFIX") ? getenv("HAV_TOPIC_PREFIX")
									   : "havtune_");
	if (tp < 0) {
		fprintf(stderr, "sec_flood: topic: %s\n", dds_strretcode(tp));
		dds_delete(pp);
		return 1;
	}
	rc = argv[1][0] == 'p' ? flood_pub(pp, tp, secs) : flood_sub(pp, tp, secs);
	dds_delete(pp);
	return rc;
}
