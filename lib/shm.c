// SPDX-License-Identifier: MIT
// The shared-memory ABI's rules for a stream's settings (see havtune/shm_abi.h), checked once
// for both sides: the producer library before it attaches, havd on the header it receives.
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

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

/* enum hav_shm_mounting's names: config files, logs and records spell them so */
static const char *const mounting_names[HAV_SHM_MOUNTINGS] = {
	[HAV_SHM_MOUNT_UNKNOWN] = "unknown", [HAV_SHM_MOUNT_ADAPTOR] = "adaptor",
	[HAV_SHM_MOUNT_CLAMP] = "clamp",     [HAV_SHM_MOUNT_STUD] = "stud",
	[HAV_SHM_MOUNT_ADHESIVE] = "adhesive", [HAV_SHM_MOUNT_MAGNET] = "magnet",
};

HAV_API const char *hav_shm_mounting_name(uint32_t mounting)
{
	return mounting < HAV_SHM_MOUNTINGS ? mounting_names[mounting] : NULL;
}

HAV_API int hav_shm_mounting_from_name(const char *name)
{
	for (int i = 0; name && i < HAV_SHM_MOUNTINGS; i++)
		if (strcmp(name, mounting_names[i]) == 0)
			return i;
	return -1;
}

HAV_API int hav_shm_instrument_check(const char *model, size_t cap, const float sensitivity_mv[3],
				     uint32_t mounting, char *err, size_t errlen)
{
	static const char axis[3] = {'x', 'y', 'z'};

	if (!model || !sensitivity_mv) {
		snprintf(err, errlen, "%s: missing", !model ? "sensor_model" : "sensitivity_mv");
		return -EINVAL;
	}
	/* the field is another process's: nothing past cap is read, and "" is unknown */
	if (!memchr(model, 0, cap) ||
	    (model[0] && !hav_model_valid(model, HAV_SHM_SENSOR_MODEL_MAX - 1))) {
		char esc[HAV_DEVICE_ID_ESCAPED_SIZE];
		/* a length, not an error: this size holds the escape of any ABI field */
		(void)hav_device_id_escape(esc, sizeof esc, model, cap);
		if (!memchr(model, 0, cap))
			snprintf(err, errlen, "sensor_model: \"%s\" is not NUL-terminated within "
				 "%zu bytes", esc, cap);
		else
			snprintf(err, errlen, "sensor_model: \"%s\" is not 1 to %d " HAV_MODEL_RULE,
				 esc, HAV_SHM_SENSOR_MODEL_MAX - 1);
		return -EINVAL;
	}
	for (int i = 0; i < 3; i++) {
		float s = sensitivity_mv[i];
		if (s != 0.0f && !(isfinite(s) && s >= HAV_SHM_SENSITIVITY_MIN &&
				   s <= HAV_SHM_SENSITIVITY_MAX)) {
			snprintf(err, errlen, "sensitivity_mv %c: %g is out of range (expected 0 or "
				 "%g to %g mV per m/s^2)", axis[i], (double)s,
				 (double)HAV_SHM_SENSITIVITY_MIN, (double)HAV_SHM_SENSITIVITY_MAX);
			return -EINVAL;
		}
	}
	if (mounting >= HAV_SHM_MOUNTINGS) {
		snprintf(err, errlen, "mounting: %u is not a mounting (expected 0 to %d: unknown, "
			 "adaptor, clamp, stud, adhesive, magnet)", mounting, HAV_SHM_MOUNTINGS - 1);
		return -EINVAL;
	}
	return 0;
}
