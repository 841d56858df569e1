// SPDX-License-Identifier: MIT
// fdatasync and fsync for the tests: the kernel's, or a wait while the test stalls them (a
// disk that takes its time, on demand). See diskstall.h.
#include <pthread.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "diskstall.h"

static pthread_mutex_t mx = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t cv = PTHREAD_COND_INITIALIZER;
static int stall, waiting; /* waiting: the calls in a stall now */

static void disk_wait(int bit)
{
	pthread_mutex_lock(&mx);
	if (stall & bit) {
		waiting++;
		pthread_cond_broadcast(&cv);
		while (stall & bit)
			pthread_cond_wait(&cv, &mx);
		waiting--;
	}
	pthread_mutex_unlock(&mx);
}

int fdatasync(int fd)
{
	disk_wait(HAV_TEST_STALL_FDATASYNC);
	return (int)syscall(SYS_fdatasync, fd);
}

int fsync(int fd)
{
	disk_wait(HAV_TEST_STALL_FSYNC);
	return (int)syscall(SYS_fsync, fd);
}

void hav_test_disk_stall(int bits)
{
	pthread_mutex_lock(&mx);
	stall = bits;
	pthread_cond_broadcast(&cv);
	pthread_mutex_unlock(&mx);
}

void hav_test_disk_until_waiting(void)
{
	pthread_mutex_lock(&mx);
	while (!waiting)
		pthread_cond_wait(&cv, &mx);
	pthread_mutex_unlock(&mx);
}

int hav_test_disk_waiting(void)
{
	pthread_mutex_lock(&mx);
	int w = waiting > 0;
	pthread_mutex_unlock(&mx);
	return w;
}
