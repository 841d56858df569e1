// SPDX-License-Identifier: MIT
// Latest-state block writer (see state.h and hav_state_abi.h).
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "state.h"
#include "statefile.h"

struct hav_state {
	char path[300];
	hav_state_shm *m;
};

hav_state *hav_state_open(const char *dir, char *err, size_t errlen)
{
	hav_state *s = calloc(1, sizeof *s);
	struct timespec ts;
	char tmp[320];
	int fd, e;

	if (!s) {
		snprintf(err, errlen, "out of memory");
		return NULL;
	}
	snprintf(s->path, sizeof s->path, "%.250s/%s", dir, HAV_STATE_FILE);
	snprintf(tmp, sizeof tmp, "%s.tmp", s->path);
	/* Built under a temporary name and renamed: a reader never maps a half-made header.
	 * Whatever had the temporary's name (a FIFO, a link to another file) is replaced, never
	 * opened. */
	fd = hav_statefile_create(tmp, O_RDWR, 0644, NULL, 0);
	if (fd < 0) {
		errno = -fd;
		goto fail;
	}
	if (ftruncate(fd, (off_t)sizeof(hav_state_shm)) < 0)
		goto fail;
	s->m = mmap(NULL, sizeof(hav_state_shm), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
	if (s->m == MAP_FAILED) {
		s->m = NULL;
		goto fail;
	}
	close(fd); /* unchecked: the mapping holds the file; the fd adds nothing */
	fd = -1;
	clock_gettime(CLOCK_MONOTONIC, &ts); /* cannot fail: a valid clock and pointer */
	s->m->version = HAV_STATE_VERSION;
	s->m->entry_size = sizeof(hav_state_entry);
	s->m->n_entries = HAV_STATE_DEVICES;
	s->m->daemon_start_ns = (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
	atomic_thread_fence(memory_order_release);
	s->m->magic = HAV_STATE_MAGIC;
	if (rename(tmp, s->path) < 0)
		goto fail;
	return s;

fail:
	/* unwinding: the first failure is the one reported; these cannot add to it */
	e = errno;
	snprintf(err, errlen, "%s: %s", s->path, strerror(e));
	if (fd >= 0)
		close(fd);
	if (s->m)
		munmap(s->m, sizeof(hav_state_shm));
	unlink(tmp);
	free(s);
	errno = e;
	return NULL;
}

const hav_state_shm *hav_state_map(const hav_state *s)
{
	return s ? s->m : NULL;
}

int hav_state_update(hav_state *s, const hav_state_values *v)
{
	uint32_t n, i;
	hav_state_entry *e;

	if (!s || !v || !v->device_id[0])
		return -EINVAL;
	n = atomic_load_explicit(&s->m->n_used, memory_order_relaxed);
	for (i = 0; i < n; i++)
		if (!strncmp(s->m->e[i].v.device_id, v->device_id, sizeof v->device_id))
			break;
	if (i == n) {
		if (n == HAV_STATE_DEVICES)
			return -ENOSPC;
		atomic_store_explicit(&s->m->n_used, n + 1, memory_order_release);
	}
	e = &s->m->e[i];
	/* seqlock write: odd, data, even (release orders the data before the even value) */
	atomic_store_explicit(&e->seq, atomic_load_explicit(&e->seq, memory_order_relaxed) + 1,
			      memory_order_relaxed);
	atomic_thread_fence(memory_order_release);
	memcpy(&e->v, v, sizeof *v);
	e->used = 1;
	atomic_store_explicit(&e->seq, atomic_load_explicit(&e->seq, memory_order_relaxed) + 1,
			      memory_order_release);
	return 0;
}

void hav_state_close(hav_state *s)
{
	if (!s)
		return;
	/* unchecked: at exit; a state file left behind is replaced by the next start */
	munmap(s->m, sizeof(hav_state_shm));
	unlink(s->path);
	free(s);
}
