#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The libFuzzer harnesses of tests/fuzz, briefly (make fuzz runs them at length): built with
# clang, ASan and UBSan into build/fuzz, each replays its seed corpus and mutates for
# FUZZ_SMOKE_SECONDS (3 s). Any crash, leak, timeout or sanitizer report fails, naming the
# input kept in build/fuzz/crashes/. SKIP without clang and libFuzzer's runtime, and under
# `make asan` (HAV_SKIP_FUZZ: the harnesses carry the sanitizers themselves).
set -u
cd "$(dirname "$0")/../.."
if [ -n "${HAV_SKIP_FUZZ:-}" ]; then
	echo "SKIP: $HAV_SKIP_FUZZ"
	exit 77
fi
cc=${FUZZ_CC:-clang}
if ! command -v "$cc" > /dev/null; then
	echo "SKIP: no $cc (apt-get install clang libclang-rt-14-dev, or make deps)"
	exit 77
fi
probe=$(mktemp -d /tmp/havfuzz-probe.XXXXXX)
trap 'rm -rf "$probe"' EXIT
printf '#include <stddef.h>\n#include <stdint.h>\nint LLVMFuzzerTestOneInput(const uint8_t *d, size_t n);\nint LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { (void)d; (void)n; return 0; }\n' > "$probe/p.c"
if ! "$cc" -fsanitize=fuzzer,address,undefined "$probe/p.c" -o "$probe/p" 2> "$probe/err"; then
	echo "SKIP: $cc cannot link libFuzzer (libclang-rt-14-dev missing?): $(head -n 1 "$probe/err")"
	exit 77
fi
# The canary: a harness with a heap overflow on the input "FZ", seeded with it. run.sh must
# fail on it and name the crash input, or this smoke test could pass with a broken runner.
mkdir -p "$probe/canary/fuzzbin" "$probe/seeds/canary"
cat > "$probe/canary.c" <<'EOF'
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n);
int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n)
{
	char *p = malloc(2);
	if (n >= 2 && d[0] == 'F' && d[1] == 'Z')
		memcpy(p, d, n + 1);
	free(p);
	return 0;
}
EOF
printf 'FZ' > "$probe/seeds/canary/fz"
"$cc" -g -fsanitize=fuzzer,address,undefined "$probe/canary.c" -o "$probe/canary/fuzzbin/fuzz_canary"
FUZZ_BUILD=$probe/canary FUZZ_SEEDS=$probe/seeds tests/fuzz/run.sh --scratch --seconds 2 canary \
	> "$probe/canary.out" 2>&1
rc=$?
if [ "$rc" -ne 1 ] || ! grep -q 'crash input: ' "$probe/canary.out" ||
	! grep -q 'heap-buffer-overflow' "$probe/canary.out"; then
	echo "FAIL: run.sh did not report the canary's overflow (exit $rc):"
	cat "$probe/canary.out"
	exit 1
fi
rm -rf "$(sed -n 's/^  log: \(.*\)\/canary.log$/\1/p' "$probe/canary.out")"
echo "canary: run.sh reports a crash (exit 1, input named)"
FUZZ_BUILD=${FUZZ_BUILD:-build/fuzz}
# a make of its own: not the variables or jobserver of a make that may be running this
t0=$(date +%s)
if ! env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -j2 --no-print-directory FUZZ_CC="$cc" \
	FUZZ_BUILD="$FUZZ_BUILD" fuzz-build > "$probe/build.log" 2>&1; then
	echo "FAIL: make fuzz-build"
	grep -E 'error|Error' "$probe/build.log" | head -n 20
	exit 1
fi
echo "fuzz harnesses built in $(($(date +%s) - t0)) s"
FUZZ_BUILD=$FUZZ_BUILD tests/fuzz/run.sh --scratch --seconds "${FUZZ_SMOKE_SECONDS:-3}"
