// SPDX-License-Identifier: MIT
// What the libFuzzer harnesses of tests/fuzz share: the input as a file, and a loud failure.
#ifndef HAV_FUZZ_H
#define HAV_FUZZ_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <unistd.h>

/* libFuzzer's entry points (the harness defines the first, and may define the second). */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv);

/* A property of the code under test does not hold: say which, and abort, so that libFuzzer
 * keeps the input as a crash. */
#define FZ_ASSERT(cond, ...)                                                               \
	do {                                                                               \
		if (!(cond)) {                                                             \
			fprintf(stderr, "fuzz property failed: %s: ", #cond);              \
			fprintf(stderr, __VA_ARGS__);                                      \
			fputc('\n', stderr);                                               \
			abort();                                                           \
		}                                                                          \
	} while (0)

/* The input as a file the parsers open by name (they take a path, as the programs do): a
 * memfd, named /proc/self/fd/N in path. Returns the fd (close it after), or -1. */
static inline int fz_file(const uint8_t *data, size_t size, char *path, size_t n)
{
	int fd = memfd_create("fuzz-input", MFD_CLOEXEC);
	size_t off = 0;

	if (fd < 0)
		return -1;
	while (off < size) {
		ssize_t w = write(fd, data + off, size - off);
		if (w <= 0) {
			close(fd);
			return -1;
		}
		off += (size_t)w;
	}
	snprintf(path, n, "/proc/self/fd/%d", fd);
	return fd;
}

/* An error message the programs print as one line: NUL-terminated, no line feed in it, and
 * (cr) no carriage return either, which would send a terminal's cursor back over the line. */
static inline int fz_line(const char *s, size_t cap, int cr)
{
	for (size_t i = 0; i < cap; i++) {
		if (!s[i])
			return 1;
		if (s[i] == '\n' || (cr && s[i] == '\r'))
			return 0;
	}
	return 0;
}

static inline int fz_one_line(const char *s, size_t cap)
{
	return fz_line(s, cap, 1);
}

#endif
