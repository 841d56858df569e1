#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs every libFuzzer harness built by `make fuzz-build` ($FUZZ_BUILD/fuzzbin/fuzz_<name>):
# first over its seeds (tests/fuzz/corpus/<name>/, or $FUZZ_SEEDS/<name>/) and what earlier runs kept
# ($FUZZ_BUILD/corpus/<name>/), then mutating for --seconds S. One line per harness with its
# executions and coverage; a crash, a leak, a timeout or a sanitizer report keeps the input in
# $FUZZ_BUILD/crashes/<name>/, names it, and makes the exit status 1.
#   tests/fuzz/run.sh [--seconds S] [--scratch] [NAME...]
#   --scratch  new inputs go to a temporary folder, not $FUZZ_BUILD/corpus (make check)
# A harness may have tests/fuzz/fuzz_<name>.options: more libFuzzer flags, one line.
set -u
cd "$(dirname "$0")/../.."
FUZZ_BUILD=${FUZZ_BUILD:-build/fuzz}
# the seeds in the tree (another folder: fuzz_smoke.sh's canary)
FUZZ_SEEDS=${FUZZ_SEEDS:-tests/fuzz/corpus}
secs=60 scratch=0 only=()
while [ $# -gt 0 ]; do
	case $1 in
	--seconds) secs=$2; shift 2 ;;
	--scratch) scratch=1; shift ;;
	-*) echo "run.sh: unknown option $1" >&2; exit 2 ;;
	*) only+=("$1"); shift ;;
	esac
done
case $secs in '' | *[!0-9]*) echo "run.sh: --seconds: \"$secs\" is not a whole number" >&2; exit 2 ;; esac
bins=()
if [ ${#only[@]} -gt 0 ]; then
	for n in "${only[@]}"; do bins+=("$FUZZ_BUILD/fuzzbin/fuzz_${n#fuzz_}"); done
else
	for b in "$FUZZ_BUILD"/fuzzbin/fuzz_*; do [ -x "$b" ] && bins+=("$b"); done
fi
[ ${#bins[@]} -gt 0 ] || { echo "run.sh: no harness in $FUZZ_BUILD/fuzzbin (make fuzz-build)" >&2; exit 2; }
log=$(mktemp -d /tmp/havfuzz.XXXXXX)
tmpcorp=""
[ "$scratch" -eq 0 ] || tmpcorp=$(mktemp -d /tmp/havfuzz-corpus.XXXXXX)
trap '[ -z "$tmpcorp" ] || rm -rf "$tmpcorp"' EXIT
# sanitizer reports end the run as crashes; LeakSanitizer is on (libFuzzer's -detect_leaks)
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# a harness that makes a DDS participant (fuzz_command) uses the loopback-only configuration
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/dds/loopback.xml}
export HAV_DDS_TAG=${HAV_DDS_TAG:-fuzz-$$-$(date +%s%N)}
failed=0 total_execs=0
for b in "${bins[@]}"; do
	[ -x "$b" ] || { echo "run.sh: $b: not built" >&2; failed=1; continue; }
	name=${b##*/fuzz_}
	seeds=$FUZZ_SEEDS/$name
	work=${tmpcorp:-$FUZZ_BUILD/corpus}/$name
	crashes=$FUZZ_BUILD/crashes/$name
	mkdir -p "$work" "$crashes"
	[ -d "$seeds" ] || echo "run.sh: $name has no seeds in $seeds" >&2
	opts=""
	[ -f "tests/fuzz/fuzz_$name.options" ] && opts=$(head -n 1 "tests/fuzz/fuzz_$name.options")
	before=$(ls "$crashes" | wc -l)
	t0=$(date +%s)
	# the first folder receives the new inputs; the seeds are only read
	# shellcheck disable=SC2086
	"$b" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
		-artifact_prefix="$crashes/" $opts "$work" $([ -d "$seeds" ] && echo "$seeds") \
		>"$log/$name.log" 2>&1
	rc=$?
	t=$(($(date +%s) - t0))
	execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log/$name.log" | tail -n 1)
	last=$(grep -a -E '^#[0-9]+' "$log/$name.log" | tail -n 1)
	cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
	ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
	corp=$(sed -n 's/.* corp: \([0-9]*\).*/\1/p' <<<"$last")
	seeds_n=$( [ -d "$seeds" ] && ls "$seeds" | wc -l || echo 0)
	total_execs=$((total_execs + ${execs:-0}))
	printf '%-18s %9s execs in %3d s (%s/s), cov %s, ft %s, corpus %s (%s seeds)\n' \
		"$name" "${execs:-?}" "$t" "$(( ${execs:-0} / (t > 0 ? t : 1) ))" "${cov:-?}" \
		"${ft:-?}" "${corp:-?}" "$seeds_n"
	new=$(ls -t "$crashes" | head -n $(( $(ls "$crashes" | wc -l) - before )) 2>/dev/null)
	if [ "$rc" -ne 0 ] || [ -n "$new" ]; then
		failed=1
		echo "  FAILED (exit $rc): $(grep -a -m 1 -E 'ERROR: |runtime error|fuzz property failed|SUMMARY' "$log/$name.log")"
		for c in $new; do echo "  crash input: $crashes/$c  (reproduce: $b $crashes/$c)"; done
		echo "  log: $log/$name.log"
	fi
done
echo "fuzz: ${#bins[@]} harnesses, $total_execs executions, $([ "$failed" -eq 0 ] && echo "no crash" || echo "FAILED")"
[ "$failed" -eq 0 ] && rm -rf "$log"
exit "$failed"
