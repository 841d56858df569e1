// SPDX-License-Identifier: MIT
// Allocation counter for tests: the test binaries link with -Wl,--wrap=malloc,... so every
// allocation made by project code goes through here; tests read the count around a hot path.
#include <stddef.h>
#include "alloc_count.h"

void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t m);
void *__real_realloc(void *p, size_t n);
void __real_free(void *p);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t n, size_t m);
void *__wrap_realloc(void *p, size_t n);
void __wrap_free(void *p);

static _Thread_local long allocs;

long hav_test_alloc_count(void) { return allocs; }

void *__wrap_malloc(size_t n) { allocs++; return __real_malloc(n); }
void *__wrap_calloc(size_t n, size_t m) { allocs++; return __real_calloc(n, m); }
void *__wrap_realloc(void *p, size_t n) { allocs++; return __real_realloc(p, n); }
void __wrap_free(void *p) { if (p) allocs++; __real_free(p); }
