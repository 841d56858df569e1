// SPDX-License-Identifier: MIT
// libFuzzer harness: havd's configuration file (daemon/config.c, hav_config_load over the
// defaults, as `havd --config` and `--check-config` read it).
#include <errno.h>
#include <math.h>
#include <string.h>

#include "config.h"
#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	char path[64], err[512];
	hav_config c;
	int fd = fz_file(data, size, path, sizeof path);

	if (fd < 0)
		return 0;
	hav_config_default(&c);
	err[0] = 0;
	int rc = hav_config_load(&c, path, err, sizeof err);
	close(fd);
	if (rc) {
		FZ_ASSERT(rc == -EINVAL || rc < 0, "load returned %d", rc);
		/* one line, a CR of the file shown as \x0d (it was echoed raw: test_config) */
		FZ_ASSERT(err[0] && fz_one_line(err, sizeof err), "error not one line: %s", err);
		return 0;
	}
	/* what the table promises of an accepted file (daemon/config.h) */
	FZ_ASSERT(memchr(c.device_id, 0, sizeof c.device_id), "device_id unterminated");
	FZ_ASSERT(memchr(c.state_dir, 0, sizeof c.state_dir), "state_dir unterminated");
	FZ_ASSERT(memchr(c.plant, 0, sizeof c.plant), "plant unterminated");
	FZ_ASSERT(c.rt_period_ms >= 0.2 && c.rt_period_ms <= 20, "rt_period_ms %g", c.rt_period_ms);
	FZ_ASSERT(c.span_s >= 0.01 && c.span_s <= 1, "span_s %g", c.span_s);
	FZ_ASSERT(c.max_producers >= 1 && c.max_producers <= 64, "max_producers %u",
		  c.max_producers);
	FZ_ASSERT(c.sim_fs_hz >= 1000 && c.sim_fs_hz <= 50000, "sim_fs_hz %g", c.sim_fs_hz);
	FZ_ASSERT(isfinite(c.pressure_pa) && c.pressure_pa >= 0 && c.pressure_pa <= 1e7,
		  "pressure_pa %g", c.pressure_pa);
	FZ_ASSERT(c.rollover_min >= 0 && c.rollover_min <= 1439, "rollover_min %d",
		  c.rollover_min);
	FZ_ASSERT(hav_config_mode_ok(c.mode), "mode \"%s\"", c.mode);
	return 0;
}
