// SPDX-License-Identifier: MIT
// Test peer of tests/integ/havvalve.sh: a DDS publisher of set-points that a real havd would
// never send (out of range, non-finite, stale), with the contract's topic and QoS
// (hav_topic_create, hav_topic_qos), so havvalve sees them exactly as it would from havd.
//
//   setpub DEVICE   then lines on standard input:
//     wait              wait (up to 10 s) until a reader has matched
//     P [MODE]          write a set-point of P Pa (a number, nan or inf), mode MODE (tracking;
//                       \n, \t, \\ and \xHH in it stand for their bytes: a hostile mode)
//     age S P [MODE]    the same with a source timestamp S seconds in the past
//     sleep S           sleep S seconds
//   EOF: the writer is deleted (the reader sees it go) and setpub exits 0.
// The topic prefix is $HAV_TOPIC_PREFIX, else HAV_TOPIC_PREFIX_DEFAULT.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <dds/dds.h>

#include <havtune/ids.h>
#include <havtune/topics.h>

static int wait_matched(dds_entity_t wr)
{
	for (int i = 0; i < 1000; i++) {
		dds_publication_matched_status_t st;
		if (dds_get_publication_matched_status(wr, &st) == 0 && st.current_count > 0)
			return 0;
		dds_sleepfor(DDS_MSECS(10));
	}
	return -1;
}

/* MODE's escapes into out (cut to n - 1 bytes, as the IDL's string<15> is). */
static void unescape(char *out, size_t n, const char *s)
{
	size_t k = 0;

	for (; *s && k + 1 < n; s++) {
		unsigned v;
		int used = 0;
		if (*s != '\\' || !s[1]) {
			out[k++] = *s;
		} else if (s[1] == 'x' && sscanf(s + 2, "%2x%n", &v, &used) == 1) {
			out[k++] = (char)v;
			s += 1 + used;
		} else {
			s++;
			out[k++] = *s == 'n' ? '\n' : *s == 't' ? '\t' : *s;
		}
	}
	out[k] = '\0';
}

int main(int argc, char **argv)
{
	const char *prefix = getenv("HAV_TOPIC_PREFIX");
	char line[256], mode[64];
	dds_entity_t pp, tp, wr;
	dds_qos_t *q;

	if (argc != 2 || !hav_device_id_valid(argv[1])) {
		fprintf(stderr, "usage: setpub DEVICE < commands\n");
		return 2;
	}
	if (!prefix)
		prefix = HAV_TOPIC_PREFIX_DEFAULT;
	pp = dds_create_participant(DDS_DOMAIN_DEFAULT, NULL, NULL);
	tp = pp < 0 ? pp : hav_topic_create(pp, HAV_T_SETPOINT, prefix);
	if (tp < 0) {
		fprintf(stderr, "setpub: DDS: %s\n", dds_strretcode(tp));
		return 1;
	}
	q = hav_topic_qos(HAV_T_SETPOINT);
	wr = dds_create_writer(pp, tp, q, NULL);
	dds_delete_qos(q);
	if (wr < 0) {
		fprintf(stderr, "setpub: writer: %s\n", dds_strretcode(wr));
		return 1;
	}
	while (fgets(line, sizeof line, stdin)) {
		havtune_Setpoint sp;
		double p, s;
		int n;

		memset(&sp, 0, sizeof sp);
		snprintf(sp.device_id, sizeof sp.device_id, "%s", argv[1]);
		snprintf(mode, sizeof mode, "tracking");
		if (!strncmp(line, "wait", 4)) {
			if (wait_matched(wr) < 0) {
				fprintf(stderr, "setpub: no reader within 10 s\n");
				return 1;
			}
			continue;
		}
		if (sscanf(line, "sleep %lf", &s) == 1) {
			dds_sleepfor((dds_duration_t)(s * 1e9));
			continue;
		}
		dds_time_t ts = dds_time();
		if (sscanf(line, "age %lf %lf %63s", &s, &p, mode) >= 2)
			ts -= (dds_time_t)(s * 1e9);
		else if ((n = sscanf(line, "%lf %63s", &p, mode)) < 1)
			continue;
		sp.pressure_pa = p;
		unescape(sp.mode, sizeof sp.mode, mode);
		sp.target_f_i_hz = NAN;
		sp.f_op_hz = NAN;
		sp.transmissibility = NAN;
		if (dds_write_ts(wr, &sp, ts) < 0) {
			fprintf(stderr, "setpub: write failed\n");
			return 1;
		}
	}
	dds_delete(pp);
	return 0;
}
