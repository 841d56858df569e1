#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Robustness over plants (issue 18): `havsim score --json --seed N` (the drill, the twin and
# its +-20 % true-vs-nominal perturbation drawn from seed N) for every seed of
# BENCH_TUNER_SEEDS (default 1..32), one line per seed with the targets of
# bench/tuner_targets.py met / infeasible / missed and the missed ones named; exits 1 when
# any seed misses a feasible target badly (past its looser limit; every miss is named, the
# bad ones marked BADLY). About 7 s a seed on one core; BENCH_TUNER_ARGS adds
# havsim score options.
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
PY=${PYTHON:-/usr/bin/python3}
SIM="${HAV_BIN:-$BUILD/bin}/havsim"
T=$(mktemp -d /tmp/havbench-seeds.XXXXXX)
trap 'rm -rf "$T"' EXIT
[ -x "$SIM" ] || { echo "bench_tuner_seeds: $SIM not built"; exit 1; }
# shellcheck disable=SC2206
extra=(${BENCH_TUNER_ARGS:-})
seeds=${BENCH_TUNER_SEEDS:-$(seq 1 32)}

t0=$EPOCHREALTIME
rc=0 n=0 bad=""
"$PY" bench/tuner_targets.py --line-header
for s in $seeds; do
	n=$((n + 1))
	if ! "$SIM" score --json --seed "$s" "${extra[@]}" >"$T/s.json"; then
		echo "bench_tuner_seeds: havsim score --seed $s failed"
		rc=1 bad="$bad $s"
		continue
	fi
	"$PY" bench/tuner_targets.py --line "$s" "$T/s.json" || { rc=1; bad="$bad $s"; }
done
echo "(ahw/orc: worst a_hw / the oracle's over the scenarios, <= 1.05; su_pass: start-up Wh ratio / the oracle's, <= 1.1; su_lag: the same / the lag-aware oracle's, <= 1.05; lagfl_dB: the lag-aware floor of the switch-on peak; v/min_ss: steady, second half, <= 60; wf_v/min: wander-fast, <= 600)"
echo "$n seeds in $(awk -v a="$t0" -v z="$EPOCHREALTIME" 'BEGIN { printf "%.0f", z - a }') s: $( [ -z "$bad" ] && echo "no feasible target badly missed on any seed (the misses are named above)" || echo "seeds with a bad miss:$bad")"
exit $rc
