// SPDX-License-Identifier: MIT
// The shared-memory ABI's rules for a stream's settings (see havtune/shm_abi.h), checked once
// for both sides: the producer library before it attaches, havd on the header it receives.
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include <havtune/ids.h>
#include <havtune/shm_abi.h>

HAV_API int hav_shm_stream_check(const char *device_id, double fs_hz, double range,
				 uint32_t present, uint32_t capacity, char *err, size_t errlen)
{
	if (!hav_device_id_valid(device_id)) {
		/* escaped: the message goes to a terminal or havd's log, the id is hostile */
		char esc[HAV_DEVICE_ID_ESCAPED_SIZE];
		hav_device_id_escape(esc, sizeof esc, device_id, SIZE_MAX);
		snprintf(err, errlen, "device_id: \"%s\" is not " HAV_DEVICE_ID_RULE, esc);
		return -EINVAL;
	}
	if (!(fs_hz >= HAV_SHM_FS_MIN && fs_hz <= HAV_SHM_FS_MAX)) {
		snprintf(err, errlen, "fs_hz: %g is out of range (expected %g to %g)", fs_hz,
			 HAV_SHM_FS_MIN, HAV_SHM_FS_MAX);
		return -EINVAL;
	}
	if (!(range >= 0.0 && range <= HAV_SHM_RANGE_MAX)) {
		snprintf(err, errlen, "range: %g is out of range (expected 0 to %g)", range,
			 HAV_SHM_RANGE_MAX);
		return -EINVAL;
	}
	if (present == 0 || (present & ~(HAV_SHM_PRESENT_HANDLE | HAV_SHM_PRESENT_BODY))) {
		snprintf(err, errlen, "present: 0x%x is not a mask of 1..6 slots (1..0x3f)", present);
		return -EINVAL;
	}
	if (capacity < HAV_SHM_CAP_MIN || capacity > HAV_SHM_CAP_MAX ||
	    (capacity & (capacity - 1))) {
		snprintf(err, errlen, "capacity: %u is not a power of two in %u..%u", capacity,
			 HAV_SHM_CAP_MIN, HAV_SHM_CAP_MAX);
		return -EINVAL;
	}
	return 0;
}

HAV_API int hav_shm_calib_check(uint32_t time_s, float deviation_pct, int64_t now_s, char *err,
				size_t errlen)
{
	if (time_s == 0) {
		if (deviation_pct != 0.0f) {
			snprintf(err, errlen, "calib_deviation_pct: %g without a check (expected 0 "
				 "when calib_time_s is 0)", (double)deviation_pct);
			return -EINVAL;
		}
		return 0;
	}
	if ((int64_t)time_s > now_s + HAV_SHM_CALIB_AHEAD_S) {
		snprintf(err, errlen, "calib_time_s: %u is %lld s after this clock (expected at "
			 "most %d)", time_s, (long long)((int64_t)time_s - now_s), HAV_SHM_CALIB_AHEAD_S);
		return -EINVAL;
	}
	if (!(isfinite(deviation_pct) && deviation_pct >= HAV_SHM_CALIB_DEV_MIN &&
	      deviation_pct <= HAV_SHM_CALIB_DEV_MAX)) {
		snprintf(err, errlen, "calib_deviation_pct: %g is out of range (expected %g to %g)",
			 (double)deviation_pct, (double)HAV_SHM_CALIB_DEV_MIN,
			 (double)HAV_SHM_CALIB_DEV_MAX);
		return -EINVAL;
	}
	return 0;
}
