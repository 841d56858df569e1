#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Integration test of `havsim score --json` (reduced set) and `havsim run --tuner adaptive|oracle`.
. "$(dirname "$0")/havsim_common.bash"

expect_rc 0 score --help
expect_rc 2 score --scenarios steady,nope
expect_rc 2 score --fs 100
expect_rc 2 score --frobnicate
expect_rc 2 score --valve-band 0.5
expect_rc 2 score --valve-band -0.01
expect_rc 2 run --scenario steady --out "$tmp/x.csv" --valve-band many
grep -q -- "--valve-band" "$tmp/stderr" && ok "bad --valve-band named" || fail "valve-band message: $(cat "$tmp/stderr")"
expect_rc 2 run --scenario steady --out "$tmp/x.csv" --tuner magic
expect_rc 2 score --noise-seed -1
grep -q -- "--noise-seed" "$tmp/stderr" && ok "bad --noise-seed named" || fail "noise-seed message: $(cat "$tmp/stderr")"
for v in 0.005 2; do
	expect_rc 2 run --scenario steady --out "$tmp/x.csv" --tuner-span $v
	grep -q -- "--tuner-span: $v is neither 0 nor 0.01 to 1 s" "$tmp/stderr" \
		&& ok "bad --tuner-span $v named" || fail "tuner-span message: $(cat "$tmp/stderr")"
done
expect_rc 2 score --tuner-span 0.005

# --noise-seed: the plant from --seed, the noise from --noise-seed (its default: --seed's)
for a in "4" "4 --noise-seed 4" "4 --noise-seed 5" "5"; do
	# shellcheck disable=SC2086 # the words are the options
	"$SIM" score --json --scenarios steady --fs 5000 --duration-scale 0.2 --seed $a \
		>"$tmp/ns-${a// /_}.json" || fail "score --seed $a"
done
"$PY" -c 'import json,sys
r=[json.load(open(f)) for f in sys.argv[1:]]
a=[x["scenarios"]["steady"]["adaptive"]["ahw"] for x in r]
sys.exit(0 if a[0] == a[1] and r[1]["noise_seed"] == 4 and "noise_seed" not in r[0]
	 and len({a[1], a[2], a[3]}) == 3 else 1)' "$tmp/ns-4.json" "$tmp/ns-4_--noise-seed_4.json" \
	"$tmp/ns-4_--noise-seed_5.json" "$tmp/ns-5.json" \
	&& ok "--noise-seed: its default is --seed's; another draws other noise on the plant" \
	|| fail "--noise-seed"

# reduced set: steady (with the +-7 % stiffness drift) and the two frequency steps
start=$(date +%s)
"$SIM" score --json --scenarios steady,step >"$tmp/out.json" \
	|| fail "score --json"
echo "score (reduced) took $(( $(date +%s) - start )) s"
keys="'penalty_db_mean','penalty_db_p95','settle_3db_s','settle_1db_s','ahw','valve_actions_per_min','ripple_pa'"
check_json "score keys" "set(d['scenarios']) == {'steady','step'} and all(set(d['scenarios'][s]) == {'off','passive','adaptive','oracle'} and all(all(k in d['scenarios'][s][t] for k in ($keys)) for t in d['scenarios'][s]) for s in d['scenarios'])"
check_json "oracle is its own reference" "all(abs(d['scenarios'][s]['oracle']['penalty_db_mean']) < 0.1 for s in d['scenarios'])"
a="d['scenarios']['steady']['adaptive']"
check_json "steady: adaptive <= 0.3 dB above the oracle" "$a['penalty_db_mean'] <= 0.3"
check_json "steady: ripple < 5 Pa" "$a['ripple_pa'] < 5"
check_json "steady: no octave locks" "$a['octave_locks'] == 0"
check_json "steady: a_hw within 5 % of the oracle, below off" "$a['ahw'] <= 1.05 * d['scenarios']['steady']['oracle']['ahw'] and $a['ahw'] < d['scenarios']['steady']['off']['ahw']"
# off is the rigid handle: |T| = 1 everywhere, so its penalty is the oracle's notch depth
check_json "off: the rigid handle (0 dB), the oracle's notch > 3 dB below it" "d['scenarios']['steady']['off']['penalty_db_mean'] > 3 and d['scenarios']['steady']['off']['ahw'] > 1.5 * $a['ahw']"
s="d['scenarios']['step']['adaptive']"
check_json "step: < 3 dB within 0.25 s, < 1 dB within 0.5 s" "$s['settle_3db_s'] < 0.25 and $s['settle_1db_s'] < 0.5"
check_json "step: a_hw below passive" "$s['ahw'] < d['scenarios']['step']['passive']['ahw']"
# valve wear (issue 18): <= 60 command changes a minute at steady state with the default dead
# band; without it (--valve-band 0) the valve moves several times as often
check_json "steady: <= 60 valve actions/min at steady state" "$a['valve_actions_per_min_ss'] <= 60"
cp "$tmp/out.json" "$tmp/band.json"
"$SIM" score --json --scenarios steady --valve-band 0 >"$tmp/out.json" || fail "score --valve-band 0"
"$PY" -c 'import json,sys; a=json.load(open(sys.argv[1])); b=json.load(open(sys.argv[2]))
x=a["scenarios"]["steady"]["adaptive"]["valve_actions_per_min_ss"]; y=b["scenarios"]["steady"]["adaptive"]["valve_actions_per_min_ss"]
print("steady valve actions/min (second half): band 0 %.0f, default %.0f" % (y, x)); sys.exit(0 if b["valve_band"] == 0 and y > 3 * x else 1)' "$tmp/band.json" "$tmp/out.json" \
	&& ok "--valve-band 0: more valve activity" || fail "--valve-band 0 activity"

# start-up: off is the rigid handle exactly (|T| 0 dB, Wh handle = Wh body); the floors are
# floors (no tuner of the actuator's states below them) and above the rigid handle's
"$SIM" score --json --scenarios startup --fs 5000 >"$tmp/su.json" || fail "score startup"
cp "$tmp/su.json" "$tmp/out.json"
u="d['scenarios']['startup']"
check_json "startup: off is the rigid handle" "$u['off']['t_pass_max_db'] == 0 and abs($u['off']['pass_ahw_ratio'] - 1) < 1e-9"
check_json "startup: no tuner below the |T| floor, which is above 0 dB" "all($u[t]['t_pass_max_db'] >= $u[t]['t_pass_floor_db'] - 1e-9 and $u[t]['t_pass_floor_db'] > 0.3 for t in ('passive','adaptive','oracle'))"
check_json "startup: no tuner below the Wh floor, which is above 1" "1.0 < $u['oracle']['pass_ahw_floor'] and all($u[t]['pass_ahw_ratio'] >= $u['oracle']['pass_ahw_floor'] - 1e-9 for t in ('passive','adaptive','oracle'))"
# the lag-aware oracle (issue 18): its DP floor of the switch-on peak lies between the
# lag-free floor and the stiff state's own peak (holding the switch-off state is one of the
# trajectories it searches; 0.05 dB: the grid's interpolation); its plan, run on the twin,
# reaches that floor within 0.3 dB (the twin's dynamics against the DP's quasi-static |T|); no
# other tuner's peak is below it; the least-energy plan's Wh window beats the lag-blind oracle's
check_json "startup: stiff and both plans scored" "all(t in $u for t in ('stiff','planned','planned-wh'))"
check_json "startup: lag floor between the lag-free floor and stiff's peak" "$u['adaptive']['t_pass_floor_db'] <= $u['planned']['t_pass_lag_floor_db'] <= $u['stiff']['t_pass_max_db'] + 0.05"
check_json "startup: the plan reaches its floor on the twin" "abs($u['planned']['t_pass_max_db'] - $u['planned']['t_pass_lag_floor_db']) < 0.3"
check_json "startup: no tuner below the lag floor" "all($u[t]['t_pass_max_db'] >= $u['planned']['t_pass_lag_floor_db'] - 0.3 for t in ('adaptive','oracle','planned-wh','stiff'))"
check_json "startup: planned-wh's Wh window below the oracle's" "$u['planned-wh']['pass_ahw_ratio'] < $u['oracle']['pass_ahw_ratio']"
"$SIM" run --scenario startup --duration 12 --fs 5000 --tuner planned-wh --out "$tmp/p.wav" \
	--json >"$tmp/out.json" || fail "run --tuner planned-wh"
check_json "run planned-wh json" "d['tuner'] == 'planned-wh' and d['score']['pass_ahw_ratio'] < 1.25"

# run with the adaptive and the oracle tuners: recording, track, score figures
"$SIM" run --scenario step --duration 12 --fs 5000 --perturb 0.2 --tuner adaptive \
	--out "$tmp/a.wav" --json >"$tmp/out.json" || fail "run --tuner adaptive"
check_json "run adaptive json" "d['tuner'] == 'adaptive' and d['frames'] == 60000 and 'score' in d and d['score']['penalty_db_p95'] < 3 and d['score']['fault_frac'] == 0"
[ -s "$tmp/a.wav.fop.csv" ] && ok "adaptive track written" || fail "adaptive track"
"$SIM" run --scenario steady --duration 3 --fs 5000 --tuner oracle --out "$tmp/o.csv" \
	--json >"$tmp/out.json" || fail "run --tuner oracle"
# the oracle holds the true plant's least |T(33 Hz)|: undamped f_I ~0.85-0.9 x 33 Hz
check_json "run oracle json" "d['tuner'] == 'oracle' and 0.8 * 33 <= d['f_i_hz_end'] <= 0.95 * 33"

# a valve that sticks at 6 s (actuator stuck = 6): harmless while the command stays, FAULT
# (the safe pressure) once f_op steps at 8 s and the measured pressure does not follow
printf '[scenario]\nname = stuck\n[run]\nduration = 12\n[drill]\nf_op = 33\njitter = 0.02\nsteps = 8:1.08\n[plant]\nstiffness = 168e3\n[actuator]\nstuck = 6\n' >"$tmp/stuck.ini"
"$SIM" run --scenario "$tmp/stuck.ini" --fs 5000 --tuner adaptive --out "$tmp/s.wav" \
	--json >"$tmp/out.json" || fail "run stuck"
check_json "stuck valve: FAULT after the step, for the rest of the run" "0.15 < d['score']['fault_frac'] < 0.35"
"$PY" -c 'import csv,sys; r=list(csv.reader(open(sys.argv[1]))); p=float(r[-1][3]); sys.exit(0 if abs(p - float(r[701][3])) < 1e-6 else 1)' "$tmp/s.wav.fop.csv" && ok "stuck valve: the effective pressure froze" || fail "stuck valve pressure"

# --tuner-span: the adaptive tuner as havd runs it, through havd's pipeline once per 0.1-s
# span: it still settles after the steps, and its command (the trace's 5th column; the dead
# band off, so that it moves often) changes only in the block after a span's end (t = k 0.1 s)
"$SIM" score --json --scenarios step --fs 5000 --duration-scale 0.5 --tuner-span 0.1 \
	>"$tmp/out.json" || fail "score --tuner-span 0.1"
check_json "--tuner-span 0.1: in the JSON; the step settled below 1 dB within 0.5 s" "d['tuner_span'] == 0.1 and d['scenarios']['step']['adaptive']['settle_1db_s'] < 0.5"
rm -f "$tmp/trace.csv"
HAVSIM_TRACE="$tmp/trace.csv" "$SIM" score --json --scenarios step --fs 5000 \
	--duration-scale 0.5 --tuner-span 0.1 --valve-band 0 >/dev/null || fail "score --tuner-span 0.1 --valve-band 0"
"$PY" -c 'import csv,sys
r=[x for x in csv.reader(open(sys.argv[1])) if x and x[0][0] in "0123456789"]
t=[float(x[0]) for x in r]; c=[float(x[4]) for x in r]
ch=[t[i] for i in range(1, len(r)) if c[i] != c[i - 1]]
off=[x for x in ch if abs(x / 0.1 - round(x / 0.1)) > 1e-6]
print("--tuner-span 0.1: %d command changes in %d blocks, %d off a span end%s" % (len(ch), len(r), len(off), (" (first at %.3f s)" % off[0]) if off else ""))
sys.exit(0 if len(ch) > 50 and not off else 1)' "$tmp/trace.csv" \
	&& ok "--tuner-span 0.1: the command moves only at the spans' ends" || fail "--tuner-span command cadence"

# --warm: the adaptive tuner starts from the state a first, unscored session on the same
# plant left (as havd loads it at an attach): a learned map, so a lower mean penalty on steady
# and step; every other tuner's figures are the cold run's to the digit
"$SIM" score --json --scenarios steady,step --fs 5000 --duration-scale 0.5 >"$tmp/cold.json" \
	|| fail "score cold"
"$SIM" score --json --scenarios steady,step --fs 5000 --duration-scale 0.5 --warm \
	>"$tmp/warm.json" || fail "score --warm"
"$PY" -c 'import json,sys; c=json.load(open(sys.argv[1])); w=json.load(open(sys.argv[2]))
S=("steady","step")
p=[(c["scenarios"][s]["adaptive"]["penalty_db_mean"], w["scenarios"][s]["adaptive"]["penalty_db_mean"]) for s in S]
print("adaptive mean penalty cold / warm: " + ", ".join("%s %.4f / %.4f dB" % (s, a, b) for s, (a, b) in zip(S, p)))
same=all(c["scenarios"][s][t] == w["scenarios"][s][t] for s in S for t in c["scenarios"][s] if t != "adaptive")
sys.exit(0 if w.get("warm") == 1 and "warm" not in c and same and all(b < a for a, b in p) else 1)' \
	"$tmp/cold.json" "$tmp/warm.json" \
	&& ok "--warm: the adaptive tuner from a learned state, the other tuners unchanged" \
	|| fail "--warm"

echo "havsim score integration: $fails failure(s)"
[ "$fails" -eq 0 ]
