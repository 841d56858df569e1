// SPDX-License-Identifier: MIT
// libFuzzer harness: the recording reader on CSV text (seeds: tests/fuzz/corpus/recording_csv).
#include "fz_recording.h"

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
	(void)argc;
	(void)argv;
	fz_recording_init();
	return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	return fz_recording_run(data, size);
}
