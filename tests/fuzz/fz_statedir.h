// SPDX-License-Identifier: MIT
// A state directory of the fuzz harnesses' own (fuzz_tunerstate.c, fuzz_journal.c): in /dev/shm
// where it exists (its fsync costs nothing), removed at exit.
#ifndef HAV_FZ_STATEDIR_H
#define HAV_FZ_STATEDIR_H

#include <fcntl.h>
#include <string.h>

#include "fuzz.h"

static char fz_dir[128];

static void fz_statedir_remove(void)
{
	char cmd[160];
	if (fz_dir[0] && snprintf(cmd, sizeof cmd, "rm -rf '%s'", fz_dir) < (int)sizeof cmd)
		(void)!system(cmd);
}

static inline void fz_statedir_make(void)
{
	snprintf(fz_dir, sizeof fz_dir, "%s/havfuzz-state.XXXXXX",
		 access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp");
	FZ_ASSERT(mkdtemp(fz_dir), "%s: cannot make", fz_dir);
	atexit(fz_statedir_remove);
}

/* Write the input as DIR/NAME; returns 0 or -1. */
static inline int fz_statedir_put(const char *name, const void *data, size_t size)
{
	char path[256];
	snprintf(path, sizeof path, "%s/%s", fz_dir, name);
	int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
	if (fd < 0)
		return -1;
	ssize_t w = write(fd, data, size);
	close(fd);
	return w == (ssize_t)size ? 0 : -1;
}

#endif
