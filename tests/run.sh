#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs every Criterion unit-test binary in $BUILD/tests and every integration script in
# tests/integ, and ends with one "check: N passed, N failed, N skipped" line. Exit 1 if anything
# failed. A script that cannot run here (a tool or kernel feature missing) exits 77 and counts as
# skipped, never as passed; so does a Criterion test that calls cr_skip_test.
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
export PYTHON=${PYTHON:-/usr/bin/python3} BUILD
export HAV_BIN="$PWD/$BUILD/bin"
# Loopback-only DDS for anything that starts a participant; a unique tag per run.
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/dds/loopback.xml}
export HAV_DDS_TAG=${HAV_DDS_TAG:-check-$$-$(date +%s%N)}
pass=0 fail=0 skip=0 failed="" skipped=""
log=$(mktemp -d /tmp/havcheck.XXXXXX)
if [ "${1:-}" != "--integ" ]; then
	for t in "$BUILD"/tests/test_*; do
		[ -x "$t" ] || continue
		name=$(basename "$t")
		# One time limit per binary, not Criterion's per-test .timeout: boxfort leaks the
		# timeout request of a test that ends before it (LeakSanitizer in `make asan`).
		timeout 600 "$t" --jobs 2 --verbose >"$log/$name.log" 2>&1; rc=$?
		syn=$(grep -a 'Synthesis' "$log/$name.log" | tail -n 1)
		np=$(sed -n 's/.*Passing: \([0-9]*\).*/\1/p' <<<"$syn"); np=${np:-0}
		nf=$(sed -n 's/.*Failing: \([0-9]*\).*/\1/p' <<<"$syn")
		nc=$(sed -n 's/.*Crashing: \([0-9]*\).*/\1/p' <<<"$syn")
		# no synthesis (the binary did not start, was killed, or died): a failure, counted
		if [ -z "$nf" ] || [ -z "$nc" ]; then nf=1; else nf=$((nf + nc)); fi
		if [ "$rc" -ne 0 ] && [ "$nf" -eq 0 ]; then nf=1; fi
		# Criterion leaves skipped tests out of its synthesis; --verbose lists them
		ns=$(grep -a -c '^\[SKIP\]' "$log/$name.log")
		pass=$((pass + np)); fail=$((fail + nf)); skip=$((skip + ns))
		[ "$ns" -eq 0 ] || skipped="$skipped $name"
		printf '%-28s %s%s\n' "$name" "${syn#*Synthesis: }" "$([ "$ns" -eq 0 ] || echo "| Skipped: $ns")"
		[ "$ns" -eq 0 ] || grep -a '^\[SKIP\]' "$log/$name.log"
		if [ "$nf" -ne 0 ]; then failed="$failed $name"; grep -a -E 'FAIL|Assertion|CRASH|signal|Warning' "$log/$name.log" | head -n 20; fi
	done
fi
if [ "${1:-}" != "--unit" ]; then
	for s in tests/integ/*.sh; do
		[ -f "$s" ] || continue
		name=$(basename "$s" .sh)
		timeout 300 bash "$s" >"$log/$name.log" 2>&1; rc=$?
		if [ "$rc" -eq 0 ]; then
			pass=$((pass + 1)); printf '%-28s ok\n' "$name"
		elif [ "$rc" -eq 77 ]; then
			skip=$((skip + 1)); skipped="$skipped $name"
			printf '%-28s skip: %s\n' "$name" "$(grep -a '^SKIP: ' "$log/$name.log" | tail -n 1 | cut -c 7-)"
		else
			fail=$((fail + 1)); failed="$failed $name"; printf '%-28s FAILED\n' "$name"; tail -n 20 "$log/$name.log"
		fi
	done
fi
[ -z "$failed" ] || echo "failed:$failed (logs in $log)"
[ -z "$skipped" ] || echo "skipped:$skipped"
echo "check: $pass passed, $fail failed, $skip skipped"
[ "$fail" -eq 0 ]
