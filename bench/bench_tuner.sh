#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Tuner score (issue 5): `havsim score --json` over the standard scenarios x tuners {off,
# passive, adaptive, oracle}; prints the figures and every target of the issue, measured vs
# required, and exits 1 when the adaptive tuner misses one. Extra seeds: BENCH_TUNER_SEEDS="2 3"
# scores those too (each must meet the targets); BENCH_TUNER_ARGS adds havsim score options
# (e.g. "--detune 0.92"). The run time is printed (well under 60 s).
set -u
BUILD=${BUILD:-build}
PY=${PYTHON:-/usr/bin/python3}
SIM="${HAV_BIN:-$BUILD/bin}/havsim"
T=$(mktemp -d /tmp/havbench-tuner.XXXXXX)
trap 'rm -rf "$T"' EXIT
[ -x "$SIM" ] || { echo "bench_tuner: $SIM not built"; exit 1; }

rc=0
for seed in default ${BENCH_TUNER_SEEDS:-}; do
	args=()
	[ "$seed" = default ] || args=(--seed "$seed")
	# shellcheck disable=SC2206
	args+=(${BENCH_TUNER_ARGS:-})
	t0=$EPOCHREALTIME
	if ! "$SIM" score --json "${args[@]}" >"$T/score.json"; then
		echo "bench_tuner: havsim score failed"
		exit 1
	fi
	t1=$EPOCHREALTIME
	echo "-- seed $seed: score took $(awk -v a="$t0" -v z="$t1" 'BEGIN { printf "%.1f", z - a }') s"
	"$PY" - "$T/score.json" <<'PY' || rc=1
import json, math, sys

d = json.load(open(sys.argv[1]))
S = d["scenarios"]
cols = [("penalty_db_mean", "pen_mean", "%8.3f"), ("penalty_db_p95", "pen_p95", "%8.3f"),
        ("settle_3db_s", "set3_s", "%7.2f"), ("settle_1db_s", "set1_s", "%7.2f"),
        ("ahw", "ahw", "%7.3f"), ("valve_actions_per_min", "valve/min", "%9.0f"),
        ("ripple_pa", "ripple", "%7.2f"), ("pass_ahw_ratio", "pass", "%6.3f")]
print("fs %g Hz, perturb %g" % (d["fs_hz"], d["perturb"]))
print("%-12s %-9s " % ("scenario", "tuner") + " ".join("%*s" % (len(f % 0), h) for _, h, f in cols))
for s, tt in S.items():
    for t, m in tt.items():
        row = []
        for k, _, f in cols:
            v = m.get(k)
            row.append(f % v if v is not None else "%*s" % (len(f % 0), "-"))
        print("%-12s %-9s " % (s, t) + " ".join(row))

A = lambda s, k: S[s]["adaptive"][k]
targets = []
def need(name, value, ok, req):
    targets.append((name, value, req, bool(ok)))
need("steady (+-7 % k drift): mean above oracle", A("steady", "penalty_db_mean"),
     A("steady", "penalty_db_mean") <= 0.3, "<= 0.3 dB")
need("step: settle below 3 dB", A("step", "settle_3db_s"), A("step", "settle_3db_s") < 0.25, "< 0.25 s")
need("step: settle below 1 dB", A("step", "settle_1db_s"), A("step", "settle_1db_s") < 0.5, "< 0.5 s")
need("wander-slow: mean", A("wander-slow", "penalty_db_mean"), A("wander-slow", "penalty_db_mean") <= 0.3, "<= 0.3 dB")
need("wander-slow: p95", A("wander-slow", "penalty_db_p95"), A("wander-slow", "penalty_db_p95") <= 1.0, "<= 1 dB")
need("wander-fast: mean", A("wander-fast", "penalty_db_mean"), A("wander-fast", "penalty_db_mean") <= 1.5, "<= 1.5 dB")
need("wander-fast: p95", A("wander-fast", "penalty_db_p95"), A("wander-fast", "penalty_db_p95") <= 4.5, "<= 4.5 dB")
for s in S:
    r = A(s, "ahw") / S[s]["oracle"]["ahw"]
    need("%s: a_hw / oracle" % s, r, r <= 1.05, "<= 1.05")
# f_op leaves the passive notch: steps, wander, start-up, and steady's drifting notch
for s in ("steady", "step", "wander-slow", "wander-fast", "startup"):
    if s in S:
        r = A(s, "ahw") / S[s]["passive"]["ahw"]
        need("%s: a_hw / passive" % s, r, r < 1.0, "< 1")
if "startup" in S:
    v = A("startup", "pass_ahw_ratio")
    need("startup: Wh handle/body while passing f_MT", v, v is not None and v <= 1.0,
         "<= 1 (rigid handle; the oracle gets %.3f)" % S["startup"]["oracle"]["pass_ahw_ratio"])
    v = A("startup", "t_pass_max_db")
    need("startup: max |T(f_op)| while passing f_MT", v, v is not None and v <= 0.0,
         "<= 0 dB (oracle %.2f dB)" % S["startup"]["oracle"]["t_pass_max_db"])
locks = sum(A(s, "octave_locks") for s in S)
need("no octave locks (blocks, all scenarios)", locks, locks == 0, "0")
gross = sum(A(s, "f_op_gross_errors") for s in S)
need("steady: pressure ripple", A("steady", "ripple_pa"), A("steady", "ripple_pa") < 5.0, "< 5 Pa")
print()
print("%-46s %10s  %-34s %s" % ("target (adaptive tuner)", "measured", "required", ""))
miss = 0
for name, v, req, ok in targets:
    vs = "%10.3f" % v if isinstance(v, float) else "%10s" % v
    print("%-46s %s  %-34s %s" % (name, vs, req, "ok" if ok else "MISSED"))
    miss += not ok
print("(information: %d blocks with the tracker's f_op off the truth by > 30 %%, none of them an "
      "octave; e.g. the start-up ramp below the 20 Hz search range)" % gross)
print("(frozen when gamma^2 < 0.8, and no actuation outside limits for garbage inputs: "
      "tests/test_tuner.c)")
print("%d of %d targets met" % (len(targets) - miss, len(targets)))
sys.exit(1 if miss else 0)
PY
done
exit $rc
