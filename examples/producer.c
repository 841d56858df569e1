// SPDX-License-Identifier: MIT
// Example producer: streams a synthetic drill signal into havd through libhavtune.
//
//   cc producer.c $(pkg-config --cflags --libs havtune) -lm -o producer
//   ./producer [DEVICE [SECONDS]]      (havd's socket: $HAV_RUNTIME_DIR/producer.sock)
//
// An acquisition driver has this shape: attach once, write blocks of frames as the sensor
// delivers them (never blocking: a full ring drops and counts), drain, detach. A driver also
// re-attaches when a write returns -EPIPE (havd restarted).
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <havtune/ids.h>
#include <havtune/producer.h>

#define FS_HZ 10000.0
#define BLOCK 100 /* frames per write: 10 ms */

int main(int argc, char **argv)
{
	const char *device = argc > 1 ? argv[1] : "example-1";
	double seconds = argc > 2 ? atof(argv[2]) : 2.0;
	float frames[BLOCK * HAV_SHM_SLOTS];
	hav_producer_config c;
	hav_producer *p;
	char err[128];
	long total, sent = 0;

	if (!hav_device_id_valid(device) || !(seconds > 0.0 && seconds <= 3600.0)) {
		fprintf(stderr, "usage: producer [DEVICE (" HAV_DEVICE_ID_RULE ") [SECONDS (0..3600]]]\n");
		return 2;
	}
	hav_producer_config_default(&c, device, FS_HZ);
	c.range = 2000.0; /* the sensor's full scale, m/s^2: enables havd's overload check */
	/* the handle sensor, for the exposure records (optional: hav_producer_attach has none);
	 * sensitivities from its calibration sheet, mV per m/s^2, 0 where not known */
	hav_producer_instrument ins = {.sensor_model = "PCB 356A45",
				       .sensitivity_mv = {10.2, 10.4, 10.1},
				       .mounting = HAV_SHM_MOUNT_ADAPTOR};
	if (!(p = hav_producer_attach_instr(&c, NULL, NULL, &ins, err, sizeof err))) {
		fprintf(stderr, "producer: %s\n", err);
		return 1;
	}
	total = lround(seconds * FS_HZ);
	while (sent < total) {
		/* 10 m/s^2 peak at 31.5 Hz on the handle's z axis, 3x that on the body */
		for (int k = 0; k < BLOCK; k++) {
			double t = (double)(sent + k) / FS_HZ, s = 10.0 * sin(2.0 * M_PI * 31.5 * t);
			float *f = frames + k * HAV_SHM_SLOTS;
			memset(f, 0, HAV_SHM_SLOTS * sizeof *f);
			f[HAV_SHM_SLOT_Z] = (float)s;
			f[HAV_SHM_SLOT_BODY_Z] = (float)(3.0 * s);
		}
		ssize_t r = hav_producer_write(p, frames, NULL, BLOCK, 0);
		if (r < 0) {
			fprintf(stderr, "producer: write: %s\n", strerror((int)-r));
			hav_producer_detach(p);
			return 1;
		}
		sent += BLOCK;
		/* at the sensor's pace: a real driver blocks on its device instead */
		nanosleep(&(struct timespec){0, (long)(1e9 * BLOCK / FS_HZ)}, NULL);
	}
	if (hav_producer_drain(p, 5.0) < 0)
		fprintf(stderr, "producer: havd did not take every frame\n");
	printf("producer: %s: %ld frames, %llu dropped\n", device, sent,
	       (unsigned long long)hav_producer_dropped(p));
	return hav_producer_detach(p) < 0 ? 1 : 0;
}
