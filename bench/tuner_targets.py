#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# The tuner's targets (issues 5 and 18) over the JSON of `havsim score --json`: used by
# bench/bench_tuner.sh (one run: the table and every target) and bench/bench_tuner_seeds.sh
# (many seeds: one line each). A target that the score measures to be out of reach of ANY
# tuner (the least |T| any pressure gives, t_pass_floor_db, or the Wh ratio of the best
# pressure chosen anew in every 10-ms block with transients ignored, pass_ahw_floor, is itself
# above it) counts INFEASIBLE with that floor, not missed; the adaptive tuner must then stay
# within 1 dB / 10 % of the oracle there instead.
# Every miss is printed; the exit status follows the house rule for benchmarks (a target
# missed *badly*, not a shared machine's slight miss): each target has a second, looser limit
# (`bad`: twice the target's margin for the penalties and ratios, 1.5 x the counts, any
# octave lock), and a miss past it is BADLY MISSED and sets exit 1.
#   tuner_targets.py SCORE.json            the table and the targets; exit 1 on a bad miss
#   tuner_targets.py --line-header         the header of those lines
#   tuner_targets.py --line LABEL SCORE.json   one line: met/infeasible/missed, the misses,
#                                          the figures that decide them; exit 1 on a bad miss
import json
import sys

COLS = [("penalty_db_mean", "pen_mean", "%8.3f"), ("penalty_db_p95", "pen_p95", "%8.3f"),
        ("settle_3db_s", "set3_s", "%7.2f"), ("settle_1db_s", "set1_s", "%7.2f"),
        ("ahw", "ahw", "%7.3f"), ("valve_actions_per_min", "valve/min", "%9.0f"),
        ("valve_actions_per_min_ss", "v/min_ss", "%8.0f"),
        ("ripple_pa", "ripple", "%7.2f"), ("ripple_line_pa", "rip_lin", "%7.2f"),
        ("t_pass_max_db", "Tpass_dB", "%8.2f"),
        ("pass_ahw_ratio", "pass", "%6.3f")]

# valve wear (issue 18): command changes per minute at steady state (the second half of the
# steady run, after the map is learned) and over the whole of wander-fast
VALVE_STEADY_MAX = 60.0
VALVE_WANDER_FAST_MAX = 600.0


def targets_of(d):
    """[(name, value, required, ok, floor)] and the scenarios where the passive target is
    not applicable"""
    S = d["scenarios"]
    A = lambda s, k: S[s]["adaptive"][k]
    O = lambda s, k: S[s]["oracle"][k]
    targets, skipped = [], []

    def need(name, value, ok, req, floor=None, bad=None):
        """floor: (the measured best any tuner can do, the target's limit, what the floor
        is); a floor above the limit makes a missed target infeasible. bad: the value is past
        the looser limit (a bad miss); None: any miss is bad"""
        targets.append((name, value, req, bool(ok), floor, (not ok) if bad is None else bool(bad)))

    if "steady" in S:
        need("steady (+-7 % k drift): mean above oracle", A("steady", "penalty_db_mean"),
             A("steady", "penalty_db_mean") <= 0.3, "<= 0.3 dB",
             bad=A("steady", "penalty_db_mean") > 0.6)
    if "step" in S:
        need("step: settle below 3 dB", A("step", "settle_3db_s"),
             A("step", "settle_3db_s") < 0.25, "< 0.25 s",
             bad=A("step", "settle_3db_s") >= 0.5)
        need("step: settle below 1 dB", A("step", "settle_1db_s"),
             A("step", "settle_1db_s") < 0.5, "< 0.5 s",
             bad=A("step", "settle_1db_s") >= 1.0)
    if "wander-slow" in S:
        need("wander-slow: mean", A("wander-slow", "penalty_db_mean"),
             A("wander-slow", "penalty_db_mean") <= 0.3, "<= 0.3 dB",
             bad=A("wander-slow", "penalty_db_mean") > 0.6)
        need("wander-slow: p95", A("wander-slow", "penalty_db_p95"),
             A("wander-slow", "penalty_db_p95") <= 1.0, "<= 1 dB",
             bad=A("wander-slow", "penalty_db_p95") > 2.0)
    if "wander-fast" in S:
        need("wander-fast: mean", A("wander-fast", "penalty_db_mean"),
             A("wander-fast", "penalty_db_mean") <= 1.5, "<= 1.5 dB",
             bad=A("wander-fast", "penalty_db_mean") > 3.0)
        need("wander-fast: p95", A("wander-fast", "penalty_db_p95"),
             A("wander-fast", "penalty_db_p95") <= 4.5, "<= 4.5 dB",
             bad=A("wander-fast", "penalty_db_p95") > 9.0)
    for s in S:
        r = A(s, "ahw") / O(s, "ahw")
        need("%s: a_hw / oracle" % s, r, r <= 1.05, "<= 1.05", bad=r > 1.10)
    # below passive wherever f_op leaves passive's notch (steps, wander, start-up, steady's
    # drifting notch), i.e. wherever the oracle shows a fixed pressure losing > 2 %
    for s in ("steady", "step", "wander-slow", "wander-fast", "startup"):
        if s in S:
            r = A(s, "ahw") / S[s]["passive"]["ahw"]
            if O(s, "ahw") / S[s]["passive"]["ahw"] < 0.98:
                need("%s: a_hw / passive" % s, r, r < 1.0, "< 1", bad=r >= 1.05)
            else:
                skipped.append(s)
    if "startup" in S:
        v, fl = A("startup", "pass_ahw_ratio"), O("startup", "pass_ahw_floor")
        need("startup: Wh handle/body while passing f_MT", v, v is not None and v <= 1.0,
             "<= 1 (rigid handle; oracle %.3f)" % O("startup", "pass_ahw_ratio"),
             None if fl is None else
             (fl, 1.0, "the best pressure of every 10-ms block (transients ignored) gets "
              "%.3f" % fl))
        v, fl = A("startup", "t_pass_max_db"), A("startup", "t_pass_floor_db")
        need("startup: max |T(f_op)| while passing f_MT", v, v is not None and v <= 0.0,
             "<= 0 dB (oracle %.2f dB)" % O("startup", "t_pass_max_db"),
             None if fl is None or v is None else
             (fl, 0.0, "the least |T| any pressure gives is %.3f dB (%.2f dB above it)"
              % (fl, v - fl)))
        v = A("startup", "pass_ahw_ratio") / O("startup", "pass_ahw_ratio")
        need("startup: ... Wh ratio / the oracle's", v, v <= 1.1, "<= 1.1 (where infeasible)",
             bad=v > 1.2)
        v = A("startup", "t_pass_max_db") - O("startup", "t_pass_max_db")
        need("startup: ... max |T| above the oracle's", v, v <= 1.0,
             "<= 1 dB (where infeasible)", bad=v > 2.0)
    if "startup" in S and "stiff" in S["startup"]:
        # issue 18: against the stiff state held through the start-up, and against the
        # lag-aware oracle (the better Wh window of its two plans)
        v, st = A("startup", "pass_ahw_ratio"), S["startup"]["stiff"]["pass_ahw_ratio"]
        need("startup: Wh window / the stiff state's", v / st, v <= st, "<= 1 (stiff %.3f)" % st,
             bad=v > 1.1 * st)
        lag = min(S["startup"][t]["pass_ahw_ratio"] for t in ("planned", "planned-wh")
                  if t in S["startup"])
        need("startup: Wh window / the lag-aware oracle's", v / lag, v <= 1.05 * lag,
             "<= 1.05 (lag-aware %.3f)" % lag, bad=v > 1.10 * lag)
    locks = sum(A(s, "octave_locks") for s in S)
    need("no octave locks (blocks, all scenarios)", locks, locks == 0, "0")
    if "steady" in S:
        # ripple: about the command's own 1-s median (a held command's one-way whole moves
        # are valve actions, counted below, not ripple; docs/tuner.md, valve wear)
        need("steady: pressure ripple (about the 1-s median)", A("steady", "ripple_pa"),
             A("steady", "ripple_pa") < 5.0, "< 5 Pa", bad=A("steady", "ripple_pa") >= 7.5)
        v = A("steady", "valve_actions_per_min_ss")
        need("steady: valve actions/min (steady state)", v, v <= VALVE_STEADY_MAX,
             "<= %g" % VALVE_STEADY_MAX, bad=v > 1.5 * VALVE_STEADY_MAX)
    if "wander-fast" in S:
        v = A("wander-fast", "valve_actions_per_min")
        need("wander-fast: valve actions/min", v, v <= VALVE_WANDER_FAST_MAX,
             "<= %g" % VALVE_WANDER_FAST_MAX, bad=v > 1.5 * VALVE_WANDER_FAST_MAX)
    return targets, skipped


def status(t):
    name, v, req, ok, fl, bad = t
    if ok:
        return "ok"
    if fl is not None and fl[0] > fl[1]:
        return "INFEASIBLE: " + fl[2]
    return "BADLY MISSED" if bad else "MISSED"


def missed(st):
    return st in ("MISSED", "BADLY MISSED")


def table(d):
    S = d["scenarios"]
    print("fs %g Hz, perturb %g" % (d["fs_hz"], d["perturb"]))
    print("%-12s %-9s " % ("scenario", "tuner")
          + " ".join("%*s" % (len(f % 0), h) for _, h, f in COLS))
    for s, tt in S.items():
        for t, m in tt.items():
            row = []
            for k, _, f in COLS:
                v = m.get(k)
                row.append(f % v if v is not None else "%*s" % (len(f % 0), "-"))
            print("%-12s %-9s " % (s, t) + " ".join(row))
    targets, skipped = targets_of(d)
    print()
    print("%-46s %10s  %-38s %s" % ("target (adaptive tuner)", "measured", "required", ""))
    miss = infeasible = bad = 0
    for t in targets:
        name, v, req, ok, fl, _ = t
        vs = "%10.3f" % v if isinstance(v, float) else "%10s" % v
        st = status(t)
        miss += missed(st)
        bad += st == "BADLY MISSED"
        infeasible += st.startswith("INFEASIBLE")
        print("%-46s %s  %-38s %s" % (name, vs, req, st))
    su = S.get("startup", {})
    if "planned" in su:
        print("(start-up, switch-on peak: max quasi-static |T(f_op)| while passing f_MT: "
              "adaptive %.2f dB, oracle %.2f dB, stiff %.2f dB; floors: %.2f dB through the "
              "actuator's lag (planned: the lag-aware oracle's DP; on the twin %.2f dB), "
              "%.2f dB without it; Wh window: adaptive %.3f, oracle %.3f, planned %.3f, "
              "planned-wh %.3f, stiff %.3f)"
              % (su["adaptive"]["t_pass_max_db"], su["oracle"]["t_pass_max_db"],
                 su["stiff"]["t_pass_max_db"], su["planned"]["t_pass_lag_floor_db"],
                 su["planned"]["t_pass_max_db"], su["adaptive"]["t_pass_floor_db"],
                 su["adaptive"]["pass_ahw_ratio"], su["oracle"]["pass_ahw_ratio"],
                 su["planned"]["pass_ahw_ratio"], su["planned-wh"]["pass_ahw_ratio"],
                 su["stiff"]["pass_ahw_ratio"]))
    gross = sum(S[s]["adaptive"]["f_op_gross_errors"] for s in S)
    print("(information: %d blocks with the tracker's f_op off the truth by > 30 %%, none of "
          "them an octave; e.g. the start-up ramp below the 20 Hz search range)" % gross)
    print("(frozen when gamma^2 < 0.8, and no actuation outside limits for garbage inputs: "
          "tests/test_tuner.c)")
    if infeasible:
        print("%d target(s) INFEASIBLE for any tuner: every compliant mount transmits |T| > 1 "
              "below its f_MT, so while the drill runs up the least |T| any pressure gives "
              "exceeds the rigid handle's" % infeasible)
    if skipped:
        print("(a_hw below passive not required in %s: the oracle itself is within 2 %% of "
              "passive there, f_op stays in passive's notch)" % ", ".join(skipped))
    print("%d of %d targets met, %d missed (%d badly), %d infeasible%s"
          % (len(targets) - miss - infeasible, len(targets), miss, bad, infeasible,
             ", %d not applicable" % len(skipped) if skipped else ""))
    return 1 if bad else 0


LINE_HDR = ("%-8s %5s %5s %5s %8s %8s %8s %8s %8s %8s  %s"
            % ("seed", "met", "infs", "miss", "ahw/orc", "su_pass", "su_lag", "lagfl_dB",
               "v/min_ss", "wf_v/min", "missed"))


def line(label, d):
    """one line: counts, the worst a_hw / oracle over the scenarios, the start-up Wh ratio /
    the oracle's, the valve activity, and the names of the missed targets"""
    S = d["scenarios"]
    targets, _ = targets_of(d)
    st = [status(t) for t in targets]
    miss = [t[0] + " (%.3g%s)" % (t[1], ", BADLY" if s == "BADLY MISSED" else "")
            for t, s in zip(targets, st) if missed(s)]
    bad = sum(s == "BADLY MISSED" for s in st)
    infs = sum(s.startswith("INFEASIBLE") for s in st)
    worst = max(S[s]["adaptive"]["ahw"] / S[s]["oracle"]["ahw"] for s in S)
    su = (S["startup"]["adaptive"]["pass_ahw_ratio"] / S["startup"]["oracle"]["pass_ahw_ratio"]
          if "startup" in S else float("nan"))
    nan = float("nan")
    su_d = S.get("startup", {})
    lag = (su_d["adaptive"]["pass_ahw_ratio"]
           / min(su_d[t]["pass_ahw_ratio"] for t in ("planned", "planned-wh"))
           if "planned-wh" in su_d else nan)
    lagfl = su_d["planned"]["t_pass_lag_floor_db"] if "planned" in su_d else nan
    vss = S["steady"]["adaptive"]["valve_actions_per_min_ss"] if "steady" in S else nan
    vwf = (S["wander-fast"]["adaptive"]["valve_actions_per_min"] if "wander-fast" in S
           else float("nan"))
    print("%-8s %5d %5d %5d %8.3f %8.3f %8.3f %8.2f %8.0f %8.0f  %s"
          % (label, len(targets) - len(miss) - infs, infs, len(miss), worst, su, lag, lagfl,
             vss, vwf,
             "; ".join(miss) if miss else "-"))
    sys.stdout.flush()
    return 1 if bad else 0


if __name__ == "__main__":
    a = sys.argv[1:]
    if len(a) == 3 and a[0] == "--line":
        sys.exit(line(a[1], json.load(open(a[2]))))
    if a == ["--line-header"]:
        print(LINE_HDR)
        sys.exit(0)
    if len(a) == 1 and not a[0].startswith("-"):
        sys.exit(table(json.load(open(a[0]))))
    sys.stderr.write("usage: tuner_targets.py [--line LABEL] SCORE.json\n")
    sys.exit(2)
