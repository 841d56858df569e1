// SPDX-License-Identifier: MIT
// havfeed: test producer for havd's integration tests and bench (synthetic or file, or garbage).
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "havtune/producer.h"
#include "recording.h"
#include "wh_filter.h"

static void usage(FILE *f)
{
	fprintf(f,
		"usage: havfeed [options]\n"
		"Streams frames into havd through the producer library (tests and bench only).\n"
		"  --device ID       device id (default feed-0)\n"
		"  --fs HZ           sample rate (default 10000)\n"
		"  --seconds S       stream duration, s (default 5)\n"
		"  --speed X         pace: X times real time; 0 = as fast as the ring allows (default 1)\n"
		"  --sine AMP:F      x axis sine, peak AMP m/s^2 at F Hz (default 10:80); y,z get half\n"
		"  --file FILE       stream a recording instead (--channels as in havreplay)\n"
		"  --range R         declared full scale, m/s^2 (default 0 = unknown)\n"
		"  --pressure PA     every frame carries this measured absorber pressure, Pa\n"
		"                    (HAV_SHM_FRAME_PRESSURE; any finite number, so that havd's check\n"
		"                    of it can be tested too; default: no pressure)\n"
		"  --chunk N         frames per write (default fs/1000)\n"
		"  --broken CH       every sample of channel CH (x ... body_z) is NaN: an axis\n"
		"                    broken for good\n"
		"  --socket PATH     producer socket (default $HAV_RUNTIME_DIR/producer.sock)\n"
		"  --expect          print the expected a_hv of the sine (analog Wh) and exit\n"
		"  --garbage KIND    break the protocol after --garbage-after S: index (wild write\n"
		"                    index), seq (bad frame seq), time (a frame stamped 1 s before\n"
		"                    the previous one), future (a frame stamped with CLOCK_REALTIME)\n"
		"  --garbage-after S when to break it, s (default 0.5)\n"
		"  --crash-after S   _exit(3) after S seconds without detaching\n"
		"  --hold S          stay attached S seconds after the last frame\n");
}

static uint64_t clock_ns(clockid_t id)
{
	struct timespec ts;

	clock_gettime(id, &ts);
	return (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
}

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv)
{
	const char *dev = "feed-0", *sock = NULL, *file = NULL, *garbage = NULL, *channels = NULL;
	double fs = 10000, seconds = 5, speed = 1, amp = 10, f = 80, range = 0, crash = -1, hold = 0;
	double garbage_after = 0.5, pressure = NAN;
	long chunk = 0;
	int expect = 0, broken = -1;
	char err[512];
	hav_recording *rec = NULL;

	enum { OPT_EXPECT = 0x100, OPT_DEVICE, OPT_SOCKET, OPT_FILE, OPT_CHANNELS, OPT_GARBAGE,
	       OPT_CHUNK, OPT_SINE, OPT_BROKEN, OPT_NUM /* the numbers of nums[] follow */ };
	const struct {
		const char *name;
		double lo, hi, *dst;
	} nums[] = {
		{ "garbage-after", 0, 86400, &garbage_after }, { "fs", 1000, 100000, &fs },
		{ "seconds", 0, 86400, &seconds },            { "speed", 0, 1000, &speed },
		{ "pressure", -1e30, 1e30, &pressure },       { "range", 0, 1e6, &range },
		{ "crash-after", 0, 86400, &crash },          { "hold", 0, 86400, &hold },
	};
	enum { NNUM = sizeof nums / sizeof nums[0] };
	static const struct option fixed[] = {
		{ "help", no_argument, NULL, 'h' },
		{ "expect", no_argument, NULL, OPT_EXPECT },
		{ "device", required_argument, NULL, OPT_DEVICE },
		{ "socket", required_argument, NULL, OPT_SOCKET },
		{ "file", required_argument, NULL, OPT_FILE },
		{ "channels", required_argument, NULL, OPT_CHANNELS },
		{ "garbage", required_argument, NULL, OPT_GARBAGE },
		{ "chunk", required_argument, NULL, OPT_CHUNK },
		{ "sine", required_argument, NULL, OPT_SINE },
		{ "broken", required_argument, NULL, OPT_BROKEN },
	};
	enum { NFIXED = sizeof fixed / sizeof fixed[0] };
	struct option opts[NFIXED + NNUM + 1]; /* and the zeros that end it */
	memset(opts, 0, sizeof opts);
	memcpy(opts, fixed, sizeof fixed);
	for (int k = 0; k < NNUM; k++)
		opts[NFIXED + k] = (struct option){ nums[k].name, required_argument, NULL, OPT_NUM + k };
	opterr = 0; /* the messages below name the argument */
	for (int o, at = optind; (o = getopt_long(argc, argv, "+:", opts, NULL)) != -1 ||
				 optind < argc;
	     at = optind) {
		const char *v = optarg;
		char name[32];
		snprintf(name, sizeof name, "%s", at < argc ? argv[at] : "");
		name[strcspn(name, "=")] = '\0';
		int rc = 0;
		if (o == 'h') {
			usage(stdout);
			return 0;
		} else if (o == OPT_EXPECT) {
			expect = 1;
		} else if (o == OPT_DEVICE) {
			dev = v;
		} else if (o == OPT_SOCKET) {
			sock = v;
		} else if (o == OPT_FILE) {
			file = v;
		} else if (o == OPT_CHANNELS) {
			channels = v;
		} else if (o == OPT_GARBAGE) {
			garbage = v;
			if (strcmp(v, "index") && strcmp(v, "seq") && strcmp(v, "time") &&
			    strcmp(v, "future")) {
				fprintf(stderr, "havfeed: --garbage: \"%s\" is not index, seq, time "
						"or future\n", v);
				return 2;
			}
		} else if (o == OPT_BROKEN) {
			if ((broken = hav_channel_from_name(v)) < 0) {
				fprintf(stderr, "havfeed: --broken: \"%s\" is not a channel\n",
					hav_cli_quote(v, err, sizeof err));
				return 2;
			}
		} else if (o == OPT_CHUNK) {
			rc = hav_cli_long(v, name, 1, 65536, &chunk, err, sizeof err);
		} else if (o == OPT_SINE) {
			if (sscanf(v, "%lf:%lf", &amp, &f) != 2 || !(amp >= 0) || !(f > 0)) {
				fprintf(stderr, "havfeed: --sine: \"%s\" is not AMP:F\n", v);
				return 2;
			}
		} else if (o >= OPT_NUM && o < OPT_NUM + NNUM) {
			rc = hav_cli_double(v, name, nums[o - OPT_NUM].lo, nums[o - OPT_NUM].hi,
					    nums[o - OPT_NUM].dst, err, sizeof err);
		} else {
			/* unknown, missing value (':'), or an operand (o == -1) */
			if (o == -1)
				at = optind;
			fprintf(stderr, "havfeed: %s: unknown option%s\n", argv[at],
				at + 1 < argc ? "" : " or missing value");
			return 2;
		}
		if (rc < 0) {
			fprintf(stderr, "havfeed: %s\n", err);
			return 2;
		}
	}
	if (expect) {
		/* a_hv of a sine: x peak amp, y and z amp/2, each amp/sqrt2 |Wh(f)| r.m.s. */
		double w = hav_wh_analog_mag(f), ax = amp / sqrt(2.0) * w;
		printf("%.9g\n", sqrt(ax * ax * (1.0 + 0.25 + 0.25)));
		return 0;
	}
	if (file) {
		hav_recording_opts o = {.fs_hz = 0, .channels = channels, .scale = 0};
		rec = hav_recording_open(file, &o, err, sizeof err);
		if (!rec) {
			fprintf(stderr, "havfeed: %s\n", err);
			return 2;
		}
		fs = hav_recording_info_get(rec)->fs_hz;
	}
	if (!chunk)
		chunk = (long)(fs / 1000.0) > 0 ? (long)(fs / 1000.0) : 1;

	hav_producer_config c;
	hav_producer_config_default(&c, dev, fs);
	c.socket_path = sock;
	c.range = range;
	if (rec) {
		const hav_recording_info *in = hav_recording_info_get(rec);
		c.present = 0;
		for (int k = 0; k < 6; k++)
			if (in->present[k])
				c.present |= 1u << k;
	}
	hav_producer *p = hav_producer_attach(&c, err, sizeof err);
	if (!p) {
		fprintf(stderr, "havfeed: %s\n", err);
		return 1;
	}
	float *buf = calloc((size_t)chunk * 6, sizeof(float));
	float *pbuf = isnan(pressure) ? NULL : malloc((size_t)chunk * sizeof(float));
	if (pbuf)
		for (long k = 0; k < chunk; k++)
			pbuf[k] = (float)pressure;
	uint64_t total = (uint64_t)(seconds * fs), sent = 0, written = 0;
	double t0 = now_s(), dt = 1.0 / fs;
	int rc = 0;

	while (rec || sent < total) {
		size_t n = (size_t)chunk;
		if (!rec && total - sent < n)
			n = (size_t)(total - sent);
		if (rec) {
			ssize_t r = hav_recording_read(rec, buf, n, err, sizeof err);
			if (r < 0) {
				fprintf(stderr, "havfeed: %s\n", err);
				rc = 2;
				break;
			}
			if (r == 0)
				break;
			n = (size_t)r;
		} else {
			for (size_t k = 0; k < n; k++) {
				double t = (double)(sent + k) * dt, s = amp * sin(6.283185307179586 * f * t);
				float *fr = buf + 6 * k;
				fr[0] = (float)s;
				fr[1] = (float)(0.5 * s);
				fr[2] = (float)(0.5 * s);
				fr[3] = (float)(3 * s);
				fr[4] = (float)(1.5 * s);
				fr[5] = (float)(1.5 * s);
			}
		}
		if (broken >= 0)
			for (size_t k = 0; k < n; k++)
				buf[6 * k + (size_t)broken] = NAN;
		if (speed > 0) {
			double due = t0 + (double)(sent + n) * dt / speed, w = due - now_s();
			if (w > 0)
				usleep((useconds_t)(w * 1e6));
		}
		if (garbage && now_s() - t0 > garbage_after) {
			hav_shm_prod *pr = (hav_shm_prod *)((char *)hav_producer_shm(p, NULL) +
							    HAV_SHM_PROD_OFFSET);
			hav_shm_frame *ring = (hav_shm_frame *)((char *)hav_producer_shm(p, NULL) +
								HAV_SHM_RING_OFFSET);
			if (!strcmp(garbage, "index")) {
				atomic_store(&pr->write_idx, UINT64_C(1) << 60);
			} else if (!strcmp(garbage, "time") || !strcmp(garbage, "future")) {
				/* through the library, as a producer with a broken clock would: the
				 * frames so far carry CLOCK_MONOTONIC at their write */
				uint64_t t = !strcmp(garbage, "time")
						     ? clock_ns(CLOCK_MONOTONIC) - UINT64_C(1000000000)
						     : clock_ns(CLOCK_REALTIME);
				if (hav_producer_write(p, buf, &t, 1, 0) != 1)
					fprintf(stderr, "havfeed: the bad frame did not fit\n");
			} else {
				uint64_t w = atomic_load(&pr->write_idx);
				uint32_t cap = ((hav_shm_header *)hav_producer_shm(p, NULL))->capacity;
				ring[w & (cap - 1)].seq = 12345678;
				atomic_store(&pr->write_idx, w + 1);
			}
			fprintf(stderr, "havfeed: wrote garbage (%s)\n", garbage);
			sleep(2);
			rc = hav_producer_alive(p) ? 1 : 0; /* havd must have hung up on us */
			printf("{\"garbage\":\"%s\",\"disconnected\":%s,\"frames_before\":%llu}\n",
			       garbage, rc ? "false" : "true", (unsigned long long)written);
			hav_producer_detach(p);
			free(buf);
			free(pbuf);
			hav_recording_close(rec);
			return rc;
		}
		if (crash >= 0 && now_s() - t0 > crash) {
			fprintf(stderr, "havfeed: crashing on purpose\n");
			_exit(3);
		}
		const float *src = buf;
		size_t left = n;
		while (left) {
			ssize_t w = hav_producer_write_p(p, src, NULL, pbuf, left, 0);
			if (w < 0) {
				fprintf(stderr, "havfeed: write: %s\n", strerror((int)-w));
				rc = 1;
				goto done;
			}
			written += (uint64_t)w;
			if (speed > 0)
				break; /* paced: what did not fit is dropped (and counted) */
			src += 6 * (size_t)w;
			left -= (size_t)w;
			if (left)
				usleep(200);
		}
		sent += n;
	}
	if (hav_producer_drain(p, 10.0) < 0) {
		fprintf(stderr, "havfeed: havd did not consume everything\n");
		rc = 1;
	}
	if (hold > 0)
		usleep((useconds_t)(hold * 1e6));
done:
	printf("{\"device_id\":\"%s\",\"frames\":%llu,\"written\":%llu,\"dropped\":%llu,"
	       "\"seconds\":%.3f}\n", dev, (unsigned long long)sent, (unsigned long long)written,
	       (unsigned long long)hav_producer_dropped(p), now_s() - t0);
	hav_producer_detach(p);
	free(buf);
	free(pbuf);
	hav_recording_close(rec);
	return rc;
}
