// SPDX-License-Identifier: MIT
// libFuzzer harness: the dose journal as havd recovers it at start (daemon/journal.c). The
// input is dose.journal as found in the state directory (seeds: journals written by the
// journal itself, then torn, flipped or appended to). Whatever the file, the journal opens or
// refuses with one line; and a dose put and flushed after the open is found again, exactly,
// by the next open: nothing journaled since is lost to what was there before.
// HAV_FUZZ_WRITE_SEEDS=DIR: write the seed corpus into DIR and exit.
#include <errno.h>
#include <math.h>

#include "fz_statedir.h"
#include "journal.h"
#include "log.h"

#define FZ_DAY 20261223

static hav_exposure_state fz_state(double v)
{
	hav_exposure_state s;
	memset(&s, 0, sizeof s);
	for (int i = 0; i < 3; i++)
		s.sum_sq[i] = v * (i + 1);
	s.n_included = (uint64_t)(v * 1000);
	s.run_ahv_max = v;
	return s;
}

static size_t fz_slurp(const char *path, uint8_t *b, size_t cap)
{
	FILE *f = fopen(path, "rb");
	size_t n = f ? fread(b, 1, cap, f) : 0;
	if (f)
		fclose(f);
	return n;
}

static void fz_write_seeds(const char *dir)
{
	static uint8_t b[1 << 16];
	char path[512], err[512];
	FILE *f;
	size_t n;

	hav_journal *j = hav_journal_open(fz_dir, err, sizeof err);
	FZ_ASSERT(j, "%s", err);
	for (int d = 0; d < 5; d++) {
		char id[16];
		snprintf(id, sizeof id, "dev-%d", d);
		for (int k = 0; k < 3; k++) {
			hav_exposure_state s = fz_state(d + 0.25 * k);
			FZ_ASSERT(!hav_journal_put(j, id, FZ_DAY - (d == 4), &s, 0.0), "put");
			FZ_ASSERT(!hav_journal_flush(j), "flush");
		}
	}
	hav_journal_close(j);
	snprintf(path, sizeof path, "%s/dose.journal", fz_dir);
	n = fz_slurp(path, b, sizeof b);
	FZ_ASSERT(n > 0, "%s: empty", path);
	static const struct { const char *name; size_t cut, flip; } v[] = {
		{"five_devices", 0, 0}, {"torn", 7, 0}, {"flipped_first", 0, 20},
		{"flipped_last", 0, 1}, {"empty", (size_t)-1, 0},
	};
	for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
		size_t len = v[i].cut == (size_t)-1 ? 0 : n - v[i].cut;
		uint8_t save = 0;
		size_t at = v[i].flip == 1 ? n - 30 : v[i].flip;
		if (v[i].flip) {
			save = b[at];
			b[at] ^= 0x08;
		}
		snprintf(path, sizeof path, "%s/%s", dir, v[i].name);
		f = fopen(path, "wb");
		FZ_ASSERT(f, "%s: cannot write", path);
		fwrite(b, 1, len, f);
		fclose(f);
		if (v[i].flip)
			b[at] = save;
	}
	exit(0);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
	const char *dir = getenv("HAV_FUZZ_WRITE_SEEDS");

	(void)argc;
	(void)argv;
	fz_statedir_make();
	/* the journal's warnings (a dropped tail) are formatted here, only not printed */
	hav_log_level = HAV_LOG_ERR;
	if (dir && *dir)
		fz_write_seeds(dir);
	return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static const char *const ids[] = {"dev-0", "dev-3", "fz-new", "*", ""};
	char err[512];
	hav_exposure_state got, put = fz_state(3.5);

	if (size > (1u << 20) || fz_statedir_put("dose.journal", data, size) < 0)
		return 0;
	err[0] = 0;
	hav_journal *j = hav_journal_open(fz_dir, err, sizeof err);
	if (!j) {
		FZ_ASSERT(err[0] && fz_one_line(err, sizeof err), "refusal not one line: %s", err);
		return 0;
	}
	for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++) {
		int rc = hav_journal_lookup(j, ids[i], FZ_DAY, &got);
		FZ_ASSERT(rc == 0 || rc == -ENOENT || rc == -EINVAL, "lookup %s: %d", ids[i], rc);
	}
	int rc = hav_journal_put(j, "fz-new", FZ_DAY, &put, 0.0);
	FZ_ASSERT(rc == 0 || rc == -ENOSPC, "put: %d", rc);
	FZ_ASSERT(hav_journal_flush(j) == 0, "flush");
	hav_journal_close(j);
	j = hav_journal_open(fz_dir, err, sizeof err);
	FZ_ASSERT(j, "reopen after a clean close: %s", err);
	FZ_ASSERT(hav_journal_dropped_bytes(j) == 0, "a clean close left %llu bytes to drop",
		  (unsigned long long)hav_journal_dropped_bytes(j));
	if (rc == 0) {
		FZ_ASSERT(hav_journal_lookup(j, "fz-new", FZ_DAY, &got) == 0, "the dose put is lost");
		FZ_ASSERT(!memcmp(&got, &put, sizeof got), "the dose put came back changed");
	}
	hav_journal_close(j);
	return 0;
}
