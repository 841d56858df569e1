// SPDX-License-Identifier: MIT
// Example subscriber: reads one device's exposure from havd over DDS, with libhavtune's topics.
//
//   cc subscriber.c $(pkg-config --cflags --libs havtune) -o subscriber
//   ./subscriber DEVICE [TIMEOUT_S]   (CYCLONEDDS_URI and HAV_TOPIC_PREFIX as for havd)
//
// hav_topic_create gives the topic havd publishes (name, type, QoS); a reader with the topic's
// QoS matches it, and, the topic being transient-local, gets the latest dose at once.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <dds/dds.h>
#include <havtune/ids.h>
#include <havtune/topics.h>

int main(int argc, char **argv)
{
	const char *prefix = getenv("HAV_TOPIC_PREFIX");
	double timeout_s = argc > 2 ? atof(argv[2]) : 10.0;
	dds_entity_t pp, tp, rd;
	dds_qos_t *q;
	int rc = 1;

	if (argc < 2 || !hav_device_id_valid(argv[1]) || !(timeout_s > 0.0)) {
		fprintf(stderr, "usage: subscriber DEVICE (" HAV_DEVICE_ID_RULE ") [TIMEOUT_S]\n");
		return 2;
	}
	if (!prefix || !*prefix)
		prefix = HAV_TOPIC_PREFIX_DEFAULT;
	if ((pp = dds_create_participant(DDS_DOMAIN_DEFAULT, NULL, NULL)) < 0) {
		fprintf(stderr, "subscriber: participant: %s\n", dds_strretcode(pp));
		return 1;
	}
	if ((tp = hav_topic_create(pp, HAV_T_EXPOSURE, prefix)) < 0) {
		fprintf(stderr, "subscriber: topic: %s\n", dds_strretcode(tp));
		goto out;
	}
	q = hav_topic_qos(HAV_T_EXPOSURE);
	rd = dds_create_reader(pp, tp, q, NULL);
	dds_delete_qos(q);
	if (rd < 0) {
		fprintf(stderr, "subscriber: reader: %s\n", dds_strretcode(rd));
		goto out;
	}
	for (double waited = 0.0; waited < timeout_s; waited += 0.05) {
		havtune_Exposure s;
		void *ptr = &s;
		dds_sample_info_t info;

		memset(&s, 0, sizeof s);
		while (dds_take(rd, &ptr, &info, 1, 1) == 1) {
			if (!info.valid_data || strcmp(s.device_id, argv[1]))
				continue;
			printf("%s ahv %.9g a8 %.9g points %.9g exposure_time_s %.9g day %s\n",
			       s.device_id, s.ahv, s.a8, s.points, s.exposure_time_s, s.day);
			rc = 0;
			goto out;
		}
		dds_sleepfor(DDS_MSECS(50));
	}
	fprintf(stderr, "subscriber: no exposure of %s within %g s\n", argv[1], timeout_s);
out:
	dds_delete(pp);
	return rc;
}
