// SPDX-License-Identifier: MIT
// Removing a test's temporary directory (see rmtree.h).
#define _XOPEN_SOURCE 700 /* nftw */
#include <ftw.h>
#include <stdio.h>
#include <sys/stat.h>

#include "rmtree.h"

static int rm_one(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
	(void)st;
	(void)flag;
	(void)ftw;
	(void)remove(path); /* best effort */
	return 0;
}

void hav_test_rmtree(const char *dir)
{
	chmod(dir, 0700); /* a test may have taken its write permission */
	nftw(dir, rm_one, 16, FTW_DEPTH | FTW_PHYS);
}
