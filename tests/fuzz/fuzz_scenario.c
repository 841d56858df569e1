// SPDX-License-Identifier: MIT
// libFuzzer harness: scenario INI files (common/scenario.c) as havsim and havd --sim load them;
// an accepted scenario must build the twin source it describes and drive it to finite output.
#include <errno.h>
#include <math.h>
#include <string.h>

#include "fuzz.h"
#include "scenario.h"
#include "twin.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static float fr[512 * 6];
	char path[64], err[512];
	hav_scenario s;
	int fd = fz_file(data, size, path, sizeof path);

	if (fd < 0)
		return 0;
	err[0] = 0;
	int rc = hav_scenario_load(path, &s, err, sizeof err);
	close(fd);
	FZ_ASSERT(rc == 0 || rc == -EINVAL || rc == -ENOENT, "load returned %d", rc);
	if (rc) {
		FZ_ASSERT(err[0] && fz_one_line(err, sizeof err), "error not one line: %s", err);
		return 0;
	}
	FZ_ASSERT(s.duration_s > 0 && isfinite(s.duration_s), "duration %g", s.duration_s);
	/* as havd --sim does: its rate and seed, the twin's sensor adds the noise */
	hav_scenario_set_rate(&s, 10000, 1);
	s.drill.noise_rms = 0.0;
	(void)hav_scenario_pressure_for(&s, s.drill.f_op_hz); /* NaN is its answer to a bad plant */
	hav_twin_params tp = s.twin;
	tp.excitation_hz = s.drill.f_op_hz;
	hav_twin_source *src = hav_twin_source_create(&s.drill, &tp);
	if (!src) /* a scenario may be well formed and still describe no buildable absorber */
		return 0;
	hav_twin_source_execute(src, fr, NULL, 512);
	for (size_t i = 0; i < sizeof fr / sizeof fr[0]; i++)
		FZ_ASSERT(isfinite(fr[i]), "twin output %zu is %g", i, (double)fr[i]);
	hav_twin_source_destroy(src);
	return 0;
}
