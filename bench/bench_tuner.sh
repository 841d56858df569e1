#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Tuner score (issues 5 and 18): `havsim score --json` over the standard scenarios x tuners
# {off (the rigid handle), passive, adaptive, oracle}; prints the figures and every target,
# measured vs required (bench/tuner_targets.py), and exits 1 when the adaptive tuner misses a
# feasible one badly (past the looser limit tuner_targets.py gives each target; every miss is
# printed). Then the valve-wear trade-off: the same score for each dead band of
# BENCH_TUNER_BANDS (havsim --valve-band; default "0 0.005 0.01 0.015 0.02 0.03") and each hold
# of BENCH_TUNER_HOLDS (havsim --valve-hold; default "0 0.5 1 2"), valve actions per minute
# against the mean penalty; informational (the defaults are the ones scored above). BENCH_TUNER_ARGS adds havsim score options (e.g. "--detune 1"); the plant
# seeds 1-32 are bench/bench_tuner_seeds.sh. The run times are printed.
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
PY=${PYTHON:-/usr/bin/python3}
SIM="${HAV_BIN:-$BUILD/bin}/havsim"
T=$(mktemp -d /tmp/havbench-tuner.XXXXXX)
trap 'rm -rf "$T"' EXIT
[ -x "$SIM" ] || { echo "bench_tuner: $SIM not built"; exit 1; }
# shellcheck disable=SC2206
extra=(${BENCH_TUNER_ARGS:-})

secs() { awk -v a="$1" -v z="$2" 'BEGIN { printf "%.1f", z - a }'; }

t0=$EPOCHREALTIME
"$SIM" score --json "${extra[@]}" >"$T/score.json" || { echo "bench_tuner: havsim score failed"; exit 1; }
echo "-- default seeds: score took $(secs "$t0" "$EPOCHREALTIME") s"
"$PY" bench/tuner_targets.py "$T/score.json"
rc=$?

# one line of a valve-wear trade-off: havsim score with OPTION VALUE
tradeoff_line() {
	"$SIM" score --json "${extra[@]}" "$1" "$2" >"$T/band.json" \
		|| { echo "bench_tuner: havsim score $1 $2 failed"; exit 1; }
	"$PY" - "$2" "$T/band.json" <<'PY'
import json, sys
sys.path.insert(0, "bench")
import tuner_targets as tt
d = json.load(open(sys.argv[2]))
S = d["scenarios"]
A = lambda s: S[s]["adaptive"]
tg, _ = tt.targets_of(d)
st = [tt.status(t) for t in tg]
miss = [t[0].split(":")[0] + ":" + t[0].split(":")[1][:14] for t, s in zip(tg, st) if tt.missed(s)]
allv = sum(A(s)["valve_actions_per_min"] for s in S) / len(S)
allp = sum(A(s)["penalty_db_mean"] for s in S) / len(S)
print("%-6s %10.0f %10.3f %10.0f %10.3f %10.0f %10.3f  %s"
      % (sys.argv[1], A("steady")["valve_actions_per_min_ss"], A("steady")["penalty_db_mean"],
         A("wander-fast")["valve_actions_per_min"], A("wander-fast")["penalty_db_mean"], allv,
         allp, "missed: " + "; ".join(miss) if miss else "all met"))
PY
}
tradeoff_header() {
	printf '%-6s %10s %10s %10s %10s %10s %10s  %s\n' "$1" "st_v/min" "st_pen_dB" "wf_v/min" \
		"wf_pen_dB" "all_v/min" "all_pen" targets
}

echo
echo "-- valve wear: dead band (havsim --valve-band, log frequency) vs valve actions/min and penalty (adaptive)"
t0=$EPOCHREALTIME
tradeoff_header band
for b in ${BENCH_TUNER_BANDS:-0 0.005 0.01 0.015 0.02 0.03}; do
	tradeoff_line --valve-band "$b"
done
echo
echo "-- valve wear: the hold of a same-way move (havsim --valve-hold, s; dead band 0.015)"
tradeoff_header hold_s
for h in ${BENCH_TUNER_HOLDS:-0 0.5 1 2}; do
	tradeoff_line --valve-hold "$h"
done
echo "(st: steady, valve actions over its second half; wf: wander-fast, whole run; all: mean over the scenarios; targets: every target of the table above, infeasible ones aside; trade-off took $(secs "$t0" "$EPOCHREALTIME") s)"
exit $rc
