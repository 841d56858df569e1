#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Tuner score (issue 5): `havsim score --json` over the standard scenarios x tuners {off (the
# rigid handle), passive, adaptive, oracle}; prints the figures and every target of the issue,
# measured vs required, and exits 1 when the adaptive tuner misses one. A target that the
# score measures to be out of reach of ANY tuner (the least |T| any pressure gives,
# t_pass_floor_db, or the Wh ratio of the best pressure chosen anew in every 10-ms block with
# transients ignored, pass_ahw_floor, is itself above it) is printed INFEASIBLE with that
# floor and does not set the exit status; the adaptive tuner must then stay within 1 dB /
# 10 % of the oracle there instead. Extra seeds: BENCH_TUNER_SEEDS="2 3" scores those too (each
# must meet the targets); BENCH_TUNER_ARGS adds havsim score options (e.g. "--detune 1").
# The run time is printed (well under 60 s).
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
        ("ripple_pa", "ripple", "%7.2f"), ("t_pass_max_db", "Tpass_dB", "%8.2f"),
        ("pass_ahw_ratio", "pass", "%6.3f")]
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
O = lambda s, k: S[s]["oracle"][k]
targets = []
skipped = []  # a_hw < passive not required: the oracle itself is within 2 % of passive
def need(name, value, ok, req, floor=None):
    """floor: (the measured best any tuner can do, the target's limit, what the floor is);
    a floor above the limit makes a missed target infeasible"""
    targets.append((name, value, req, bool(ok), floor))
need("steady (+-7 % k drift): mean above oracle", A("steady", "penalty_db_mean"),
     A("steady", "penalty_db_mean") <= 0.3, "<= 0.3 dB")
need("step: settle below 3 dB", A("step", "settle_3db_s"), A("step", "settle_3db_s") < 0.25, "< 0.25 s")
need("step: settle below 1 dB", A("step", "settle_1db_s"), A("step", "settle_1db_s") < 0.5, "< 0.5 s")
need("wander-slow: mean", A("wander-slow", "penalty_db_mean"), A("wander-slow", "penalty_db_mean") <= 0.3, "<= 0.3 dB")
need("wander-slow: p95", A("wander-slow", "penalty_db_p95"), A("wander-slow", "penalty_db_p95") <= 1.0, "<= 1 dB")
need("wander-fast: mean", A("wander-fast", "penalty_db_mean"), A("wander-fast", "penalty_db_mean") <= 1.5, "<= 1.5 dB")
need("wander-fast: p95", A("wander-fast", "penalty_db_p95"), A("wander-fast", "penalty_db_p95") <= 4.5, "<= 4.5 dB")
for s in S:
    r = A(s, "ahw") / O(s, "ahw")
    need("%s: a_hw / oracle" % s, r, r <= 1.05, "<= 1.05")
# below passive wherever f_op leaves passive's notch (steps, wander, start-up, steady's
# drifting notch), i.e. wherever the oracle shows a fixed pressure losing > 2 %
for s in ("steady", "step", "wander-slow", "wander-fast", "startup"):
    if s in S:
        r = A(s, "ahw") / S[s]["passive"]["ahw"]
        if O(s, "ahw") / S[s]["passive"]["ahw"] < 0.98:
            need("%s: a_hw / passive" % s, r, r < 1.0, "< 1")
        else:
            skipped.append(s)
if "startup" in S:
    v, fl = A("startup", "pass_ahw_ratio"), O("startup", "pass_ahw_floor")
    need("startup: Wh handle/body while passing f_MT", v, v is not None and v <= 1.0,
         "<= 1 (rigid handle; oracle %.3f)" % O("startup", "pass_ahw_ratio"),
         None if fl is None else
         (fl, 1.0, "the best pressure of every 10-ms block (transients ignored) gets %.3f"
          % fl))
    v, fl = A("startup", "t_pass_max_db"), A("startup", "t_pass_floor_db")
    need("startup: max |T(f_op)| while passing f_MT", v, v is not None and v <= 0.0,
         "<= 0 dB (oracle %.2f dB)" % O("startup", "t_pass_max_db"),
         None if fl is None or v is None else
         (fl, 0.0, "the least |T| any pressure gives is %.3f dB (%.2f dB above it)"
          % (fl, v - fl)))
    v = A("startup", "pass_ahw_ratio") / O("startup", "pass_ahw_ratio")
    need("startup: ... Wh ratio / the oracle's", v, v <= 1.1, "<= 1.1 (where infeasible)")
    v = A("startup", "t_pass_max_db") - O("startup", "t_pass_max_db")
    need("startup: ... max |T| above the oracle's", v, v <= 1.0, "<= 1 dB (where infeasible)")
locks = sum(A(s, "octave_locks") for s in S)
need("no octave locks (blocks, all scenarios)", locks, locks == 0, "0")
gross = sum(A(s, "f_op_gross_errors") for s in S)
need("steady: pressure ripple", A("steady", "ripple_pa"), A("steady", "ripple_pa") < 5.0, "< 5 Pa")
print()
print("%-46s %10s  %-38s %s" % ("target (adaptive tuner)", "measured", "required", ""))
miss = infeasible = 0
for name, v, req, ok, fl in targets:
    vs = "%10.3f" % v if isinstance(v, float) else "%10s" % v
    if ok:
        st = "ok"
    elif fl is not None and fl[0] > fl[1]:
        st = "INFEASIBLE: " + fl[2]
        infeasible += 1
    else:
        st = "MISSED"
        miss += 1
    print("%-46s %s  %-38s %s" % (name, vs, req, st))
print("(information: %d blocks with the tracker's f_op off the truth by > 30 %%, none of them an "
      "octave; e.g. the start-up ramp below the 20 Hz search range)" % gross)
print("(frozen when gamma^2 < 0.8, and no actuation outside limits for garbage inputs: "
      "tests/test_tuner.c)")
if infeasible:
    print("%d target(s) INFEASIBLE for any tuner: every compliant mount transmits |T| > 1 below "
          "its f_MT, so while the drill runs up the least |T| any pressure gives exceeds the "
          "rigid handle's" % infeasible)
if skipped:
    print("(a_hw below passive not required in %s: the oracle itself is within 2 %% of passive "
          "there, f_op stays in passive's notch)" % ", ".join(skipped))
print("%d of %d targets met, %d missed, %d infeasible%s" % (len(targets) - miss - infeasible,
      len(targets), miss, infeasible, ", %d not applicable" % len(skipped) if skipped else ""))
sys.exit(1 if miss else 0)
PY
done
exit $rc
