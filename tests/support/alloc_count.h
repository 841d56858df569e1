// SPDX-License-Identifier: MIT
// Allocation counter for tests (see alloc_count.c).
#ifndef HAV_TEST_ALLOC_COUNT_H
#define HAV_TEST_ALLOC_COUNT_H
/** Number of malloc/calloc/realloc/free calls made by project code on this thread so far. */
long hav_test_alloc_count(void);
#endif
