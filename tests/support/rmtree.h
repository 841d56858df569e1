// SPDX-License-Identifier: MIT
// Removing a test's temporary directory (see rmtree.c).
#ifndef HAV_TEST_RMTREE_H
#define HAV_TEST_RMTREE_H

/** Remove dir and everything under it, best effort (a leftover in /tmp fails no test). */
void hav_test_rmtree(const char *dir);

#endif
