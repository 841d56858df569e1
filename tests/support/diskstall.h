// SPDX-License-Identifier: MIT
// A disk that waits when a test says so (see diskstall.c).
#ifndef HAV_TEST_DISKSTALL_H
#define HAV_TEST_DISKSTALL_H

/* The test binaries' fdatasync and fsync are tests/support/diskstall.c's (the project's
 * objects in libhavd.a bind to them): they pass through to the kernel, except while the
 * call's bit is set, when they say they are waiting and wait to be let go. */
enum { HAV_TEST_STALL_FDATASYNC = 1, HAV_TEST_STALL_FSYNC = 2 };

/** Stall the calls of these bits from now on (0: let every waiting call go). */
void hav_test_disk_stall(int bits);

/** Wait until a call is waiting in a stall. */
void hav_test_disk_until_waiting(void);

/** 1 while a call is waiting in a stall. */
int hav_test_disk_waiting(void);

#endif
