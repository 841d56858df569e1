// SPDX-License-Identifier: MIT
// libFuzzer harness: the shared-memory ABI's stream rules (hav_shm_stream_check, lib/shm.c),
// which the producer library applies before it attaches and havd to every header it receives.
// Input: fs_hz, range (doubles), present, capacity (uint32), then the device id's bytes.
#include <errno.h>
#include <math.h>
#include <string.h>

#include <havtune/ids.h>
#include <havtune/shm_abi.h>

#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	char id[HAV_SHM_DEVICE_MAX + 16], err[256];
	double fs, range;
	uint32_t present, cap;

	if (size < 24)
		return 0;
	memcpy(&fs, data, 8);
	memcpy(&range, data + 8, 8);
	memcpy(&present, data + 16, 4);
	memcpy(&cap, data + 20, 4);
	size_t n = size - 24 < sizeof id - 1 ? size - 24 : sizeof id - 1;
	memcpy(id, data + 24, n);
	id[n] = 0;
	err[0] = 0;
	int rc = hav_shm_stream_check(id, fs, range, present, cap, err, sizeof err);
	if (rc) {
		FZ_ASSERT(rc == -EINVAL, "returned %d", rc);
		FZ_ASSERT(err[0] && memchr(err, 0, sizeof err), "no reason given");
		return 0;
	}
	/* an accepted stream is what shm_abi.h says a stream is */
	FZ_ASSERT(hav_device_id_valid(id), "device id \"%s\"", id);
	FZ_ASSERT(strlen(id) >= 1 && strlen(id) < HAV_SHM_DEVICE_MAX, "id length %zu", strlen(id));
	FZ_ASSERT(fs >= HAV_SHM_FS_MIN && fs <= HAV_SHM_FS_MAX, "fs %g", fs);
	FZ_ASSERT(range >= 0 && range <= HAV_SHM_RANGE_MAX, "range %g", range);
	FZ_ASSERT(present && !(present & ~0x3fu), "present %#x", present);
	FZ_ASSERT(cap >= HAV_SHM_CAP_MIN && cap <= HAV_SHM_CAP_MAX && !(cap & (cap - 1)),
		  "capacity %u", cap);
	return 0;
}
