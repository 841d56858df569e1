#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Robustness over plants (issue 18): `havsim score --json --seed N` (the drill, the twin and
# its +-20 % true-vs-nominal perturbation drawn from seed N) for every seed of
# BENCH_TUNER_SEEDS (default 1..32), one line per seed with the targets of
# bench/tuner_targets.py met / infeasible / missed and the missed ones named; exits 1 when
# any seed misses a feasible target badly (past its looser limit; every miss is named, the
# bad ones marked BADLY). Three passes: the adaptive tuner once per 10-ms block (havsim's own
# loop); as havd runs it, through havd's pipeline once per 0.1-s span (--tuner-span 0.1, havd's
# default [pipeline] span_s); and so on a warm start (--warm: from the state an earlier session
# on the same plant left, as havd loads it at an attach). BENCH_TUNER_SPANS lists the passes as
# --tuner-span values (0: per block), ":warm" appended for a warm start [0 0.1 0.1:warm].
# About 7 s a seed and pass on one core, BENCH_JOBS (2) seeds at a time; BENCH_TUNER_ARGS
# adds havsim score options.
set -u
cd "$(dirname "$0")/.." || exit 1
BUILD=${BUILD:-build}
PY=${PYTHON:-/usr/bin/python3}
SIM="${HAV_BIN:-$BUILD/bin}/havsim"
T=$(mktemp -d /tmp/havbench-seeds.XXXXXX)
trap 'rm -rf "$T"' EXIT
[ -x "$SIM" ] || { echo "bench_tuner_seeds: $SIM not built"; exit 1; }
# shellcheck disable=SC2206
extra=(${BENCH_TUNER_ARGS:-})
seeds=${BENCH_TUNER_SEEDS:-$(seq 1 32)}
spans=${BENCH_TUNER_SPANS:-0 0.1 0.1:warm}
jobs=${BENCH_JOBS:-2}
case $jobs in [1-9] | [1-9][0-9]) ;; *) echo "bench_tuner_seeds: BENCH_JOBS=$jobs: not 1 to 99"; exit 1 ;; esac
export SIM T

rc=0
for pass in $spans; do
	span=${pass%:warm} how=()
	[ "$span" != "$pass" ] && how=(--warm)
	if [ "$span" = 0 ]; then
		echo -n "== the adaptive tuner once per 10-ms block (havsim's loop)"
	else
		echo -n "== the adaptive tuner as havd runs it: havd's pipeline, once per $span-s span (--tuner-span $span)"
	fi
	[ ${#how[@]} -gt 0 ] && echo ", on a warm start (--warm: from the state of an earlier session on the plant)" || echo
	t0=$EPOCHREALTIME
	# each seed's score into its own file, $jobs at a time; a failed run leaves a .fail
	# shellcheck disable=SC2016 # the inner shell expands them
	for s in $seeds; do echo "$s"; done |
		xargs -P "$jobs" -I{} sh -c 's=$1 sp=$2; shift 2
			"$SIM" score --json --seed "$s" --tuner-span "$sp" "$@" >"$T/$s.json" ||
				: >"$T/$s.fail"' sh {} "$span" "${how[@]}" "${extra[@]}"
	n=0 bad=""
	"$PY" bench/tuner_targets.py --line-header
	for s in $seeds; do
		n=$((n + 1))
		if [ -e "$T/$s.fail" ]; then
			echo "bench_tuner_seeds: havsim score --seed $s --tuner-span $span ${how[*]} failed"
			rc=1 bad="$bad $s"
			continue
		fi
		"$PY" bench/tuner_targets.py --line "$s" "$T/$s.json" || { rc=1; bad="$bad $s"; }
	done
	rm -f "$T"/*.json "$T"/*.fail
	echo "$n seeds in $(awk -v a="$t0" -v z="$EPOCHREALTIME" 'BEGIN { printf "%.0f", z - a }') s ($jobs at a time): $( [ -z "$bad" ] && echo "no feasible target badly missed on any seed (the misses are named above)" || echo "seeds with a bad miss:$bad")"
done
echo "(ahw/orc: worst a_hw / the oracle's over the scenarios, <= 1.05; su_pass: start-up Wh ratio / the oracle's, <= 1.1; su_lag: the same / the lag-aware oracle's, <= 1.05; lagfl_dB: the lag-aware floor of the switch-on peak; v/min_ss: steady, second half, <= 60; wf_v/min: wander-fast, <= 600)"
exit $rc
