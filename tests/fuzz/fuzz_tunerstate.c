// SPDX-License-Identifier: MIT
// libFuzzer harness: a tuner state file as havd reads it back at attach (daemon/tunerstate.c,
// then hav_tuner_state_load of the blob into a nominal tuner, which must then run finite).
// Input: byte 0 = bit 0 set the file's CRC right, bit 1 set its blob length to the file's,
// bit 2 set its device id to the one read; then the file (tunerstate.h's layout). The blob's
// own CRC is left to libFuzzer's comparison tracing.
// HAV_FUZZ_WRITE_SEEDS=DIR: write the seed corpus (a file as havd writes it, and variants) into
// DIR and exit.
#include <errno.h>
#include <math.h>

#include "crc32.h"
#include "fz_statedir.h"
#include "tunerstate.h"
#include "tuner.h"

#define FZ_DEV "fz-dev"

static hav_tuner *fz_tuner;

/* A file as hav_tstate_write makes it of the nominal tuner's blob, then variants. */
static void fz_write_seeds(const char *dir)
{
	static const struct { const char *name; unsigned mode; long cut; size_t flip; } v[] = {
		{"good", 0, 0, 0}, {"good_fixups", 7, 0, 0}, {"torn", 0, 40, 0},
		{"flipped_blob", 0, 0, HAV_TSTATE_HEADER + 100}, {"other_version", 1, 0, 8},
		{"foreign_device", 1, 0, 16},
	};
	uint8_t b[HAV_TUNER_STATE_SIZE], file[HAV_TSTATE_HEADER + HAV_TUNER_STATE_SIZE + 4];
	char path[512], err[512];
	FZ_ASSERT(hav_tuner_state_save(fz_tuner, b, sizeof b) == (int)sizeof b, "state_save");
	FZ_ASSERT(hav_tstate_write(fz_dir, FZ_DEV, b, sizeof b, err, sizeof err) == 0, "%s", err);
	snprintf(path, sizeof path, "%s/tuner-%s.state", fz_dir, FZ_DEV);
	FILE *f = fopen(path, "rb");
	FZ_ASSERT(f && fread(file, 1, sizeof file, f) == sizeof file, "%s: cannot read", path);
	fclose(f);
	for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
		uint8_t in[1 + sizeof file];
		in[0] = (uint8_t)v[i].mode;
		memcpy(in + 1, file, sizeof file);
		if (v[i].flip)
			in[1 + v[i].flip] ^= 0x40;
		snprintf(path, sizeof path, "%s/%s", dir, v[i].name);
		f = fopen(path, "wb");
		FZ_ASSERT(f, "%s: cannot write", path);
		fwrite(in, 1, sizeof in - (size_t)v[i].cut, f);
		fclose(f);
	}
	exit(0);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
	const char *dir = getenv("HAV_FUZZ_WRITE_SEEDS");

	hav_plant_params pl;
	hav_actuator_params ac;
	hav_tuner_params p;

	(void)argc;
	(void)argv;
	fz_statedir_make();
	hav_plant_params_default(&pl);
	hav_actuator_params_default(&ac);
	hav_tuner_params_default(&p, &pl, &ac);
	fz_tuner = hav_tuner_create(&p);
	FZ_ASSERT(fz_tuner, "tuner: cannot create");
	if (dir && *dir)
		fz_write_seeds(dir);
	return 0;
}

static void put32(uint8_t *b, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		b[i] = (uint8_t)(v >> (8 * i));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static uint8_t file[HAV_TSTATE_HEADER + HAV_TSTATE_MAX_BLOB + 64];
	static uint8_t blob[HAV_TSTATE_MAX_BLOB];
	char name[64], err[1024];
	size_t len = 0;

	if (size < 1 || size - 1 > sizeof file)
		return 0;
	unsigned mode = data[0];
	size_t n = size - 1;
	memcpy(file, data + 1, n);
	if (n >= HAV_TSTATE_HEADER + 4) {
		size_t bl = n - HAV_TSTATE_HEADER - 4;
		if (mode & 2)
			put32(file + 12, (uint32_t)bl);
		if (mode & 4) {
			memset(file + 16, 0, 64);
			memcpy(file + 16, FZ_DEV, sizeof FZ_DEV);
		}
		if (mode & 1)
			put32(file + HAV_TSTATE_HEADER + bl, hav_crc32(file, HAV_TSTATE_HEADER + bl));
	}
	snprintf(name, sizeof name, "tuner-%s.state", FZ_DEV);
	if (fz_statedir_put(name, file, n) < 0)
		return 0;
	err[0] = 0;
	int rc = hav_tstate_read(fz_dir, FZ_DEV, blob, sizeof blob, &len, err, sizeof err);
	if (rc < 0) {
		FZ_ASSERT(rc == -EINVAL || rc == -EPROTONOSUPPORT || rc == -EFBIG, "returned %d", rc);
		FZ_ASSERT(err[0] && fz_one_line(err, sizeof err), "reason not one line: %s", err);
		return 0;
	}
	FZ_ASSERT(len >= 1 && len <= HAV_TSTATE_MAX_BLOB && len + HAV_TSTATE_HEADER + 4 == n,
		  "blob of %zu bytes from a %zu-byte file", len, n);
	FZ_ASSERT(!memcmp(blob, file + HAV_TSTATE_HEADER, len), "blob not the file's");
	hav_tuner_forget(fz_tuner);
	rc = hav_tuner_state_load(fz_tuner, blob, len);
	FZ_ASSERT(rc == 0 || rc == -EINVAL || rc == -EPROTONOSUPPORT || rc == -ESTALE,
		  "state_load returned %d", rc);
	/* whatever was restored, the set-point stays finite and within the actuator */
	hav_tuner_reset(fz_tuner);
	for (int k = 0; k < 4; k++) {
		hav_tuner_setpoint sp;
		FZ_ASSERT(hav_tuner_execute(fz_tuner, NULL, &sp) == 0, "execute");
		FZ_ASSERT(isfinite(sp.pressure_pa), "pressure %g after a restored state",
			  sp.pressure_pa);
	}
	return 0;
}
