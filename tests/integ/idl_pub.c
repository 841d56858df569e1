// SPDX-License-Identifier: MIT
// Test peer of tests/integ/idl_appendable.sh: one Exposure sample, written or read with the C
// that idlc made from some version of idl/havtune.idl (the current one, or a copy with a field
// appended to Exposure: built with -DHAV_IDL_EXTRA, the field is `double extra`).
//
// The topic, its name and QoS come from lib/topics.c compiled against that same generated
// C (hav_topic_create, hav_topic_qos), so the peer differs from havd and havctl only in its type.
//
//   idl_pub pub DEVICE HOLD_S     write the sample below for DEVICE, keep the writer HOLD_S s
//   idl_pub sub DEVICE TIMEOUT_S  print DEVICE's first sample as one JSON line; 1 on timeout
// The topic prefix is $HAV_TOPIC_PREFIX, else HAV_TOPIC_PREFIX_DEFAULT.
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <dds/dds.h>

#include <havtune/ids.h>
#include <havtune/topics.h>

/* Values chosen to print exactly in %.9g and to differ from one another. */
static void fill(havtune_Exposure *x, const char *dev)
{
	memset(x, 0, sizeof *x);
	snprintf(x->device_id, sizeof x->device_id, "%s", dev);
	x->ahw.x = 1.5;
	x->ahw.y = 2.25;
	x->ahw.z = 3.125;
	x->ahv = 4.0625;
	x->run_ahv = 0.75;
	x->span_ahv = 0.625;
	x->a8 = 1.0078125;
	x->points = 32.5;
	x->time_to_eav_s = 1234.5;
	x->time_to_elv_s = 4938.25;
	x->exposure_time_s = 3600.5;
	x->excluded_s = 12.25;
	x->flags = 0x5;      /* nonfinite, clipping */
	x->flags_seen = 0x27; /* + overload, settling (bit 5: its name is checked) */
	x->span_index = 123456789;
	x->sample_t_ns = UINT64_C(987654321012);
	snprintf(x->day, sizeof x->day, "2031-02-03");
#ifdef HAV_IDL_EXTRA
	x->extra = 42.5;
#endif
}

static void print_json(const havtune_Exposure *x)
{
	printf("{\"device_id\":\"%s\",\"ahw\":{\"x\":%.9g,\"y\":%.9g,\"z\":%.9g},\"ahv\":%.9g,"
	       "\"run_ahv\":%.9g,\"span_ahv\":%.9g,\"a8\":%.9g,\"points\":%.9g,"
	       "\"time_to_eav_s\":%.9g,\"time_to_elv_s\":%.9g,\"exposure_time_s\":%.9g,"
	       "\"excluded_s\":%.9g,\"flags\":%" PRIu32 ",\"flags_seen\":%" PRIu32 ","
	       "\"span_index\":%" PRIu64 ",\"sample_t_ns\":%" PRIu64 ",\"day\":\"%s\"",
	       x->device_id, x->ahw.x, x->ahw.y, x->ahw.z, x->ahv, x->run_ahv, x->span_ahv, x->a8,
	       x->points, x->time_to_eav_s, x->time_to_elv_s, x->exposure_time_s, x->excluded_s,
	       x->flags, x->flags_seen, x->span_index, x->sample_t_ns, x->day);
#ifdef HAV_IDL_EXTRA
	printf(",\"extra\":%.9g", x->extra);
#endif
	printf("}\n");
	fflush(stdout);
}

static double mono_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int pub(dds_entity_t pp, dds_entity_t tp, const char *dev, double hold_s)
{
	dds_qos_t *q = hav_topic_qos(HAV_T_EXPOSURE);
	dds_entity_t wr = dds_create_writer(pp, tp, q, NULL);
	dds_publication_matched_status_t ms;
	havtune_Exposure x;
	dds_return_t rc;

	dds_delete_qos(q);
	if (wr < 0) {
		fprintf(stderr, "idl_pub: writer: %s\n", dds_strretcode(wr));
		return 1;
	}
	fill(&x, dev);
	if ((rc = dds_write(wr, &x)) < 0) {
		fprintf(stderr, "idl_pub: write: %s\n", dds_strretcode(rc));
		return 1;
	}
	fprintf(stderr, "idl_pub: written %s\n", dev);
	dds_sleepfor((dds_duration_t)(hold_s * 1e9));
	dds_get_publication_matched_status(wr, &ms);
	fprintf(stderr, "idl_pub: readers matched in all %" PRIu32 ", now %" PRIu32 "\n",
		ms.total_count, ms.current_count);
	return 0;
}

static int sub(dds_entity_t pp, dds_entity_t tp, const char *dev, double timeout_s)
{
	dds_qos_t *q = hav_topic_qos(HAV_T_EXPOSURE);
	dds_entity_t rd = dds_create_reader(pp, tp, q, NULL);
	double t_end = mono_s() + timeout_s;

	dds_delete_qos(q);
	if (rd < 0) {
		fprintf(stderr, "idl_pub: reader: %s\n", dds_strretcode(rd));
		return 1;
	}
	while (mono_s() < t_end) {
		havtune_Exposure x;
		void *s[1] = {&x};
		dds_sample_info_t si;

		/* not zeroed: whatever the reader leaves of it must show (0xff bytes: NaN) */
		memset(&x, 0xff, sizeof x);
		while (dds_take(rd, s, &si, 1, 1) > 0)
			if (si.valid_data && !strcmp(x.device_id, dev)) {
				print_json(&x);
				return 0;
			}
		dds_sleepfor(DDS_MSECS(20));
	}
	dds_subscription_matched_status_t ms;
	dds_get_subscription_matched_status(rd, &ms);
	fprintf(stderr, "idl_pub: no sample of %s within %g s (writers matched in all %" PRIu32
		")\n", dev, timeout_s, ms.total_count);
	return 1;
}

int main(int argc, char **argv)
{
	const char *prefix = getenv("HAV_TOPIC_PREFIX");
	dds_entity_t pp, tp;
	int rc;

	if (argc != 4 || (strcmp(argv[1], "pub") && strcmp(argv[1], "sub"))) {
		fprintf(stderr, "usage: idl_pub pub|sub DEVICE SECONDS\n");
		return 2;
	}
	if (!getenv("CYCLONEDDS_URI")) {
		fprintf(stderr, "idl_pub: CYCLONEDDS_URI is not set (never default Cyclone settings)\n");
		return 2;
	}
	if (!prefix)
		prefix = HAV_TOPIC_PREFIX_DEFAULT;
	pp = dds_create_participant(DDS_DOMAIN_DEFAULT, NULL, NULL);
	if (pp < 0) {
		fprintf(stderr, "idl_pub: participant: %s\n", dds_strretcode(pp));
		return 1;
	}
	tp = hav_topic_create(pp, HAV_T_EXPOSURE, prefix);
	if (tp < 0) {
		fprintf(stderr, "idl_pub: topic: %s\n", dds_strretcode(tp));
		dds_delete(pp);
		return 1;
	}
	if (!strcmp(argv[1], "pub"))
		rc = pub(pp, tp, argv[2], atof(argv[3]));
	else
		rc = sub(pp, tp, argv[2], atof(argv[3]));
	dds_delete(pp);
	return rc;
}
