#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Integration test of havsim: JSON keys and thesis values of sweep/design, run outputs, exit codes.
. "$(dirname "$0")/havsim_common.bash"

for c in "" sweep design run; do
	expect_rc 0 $c --help
done

# thesis design, damping given (section 4.6-4.7): f_I ~30, f_MT ~22, T_min ~0.3
"$SIM" sweep --json --c1 195 --c3 202 >"$tmp/out.json" || fail "sweep --json"
check_json "sweep keys" "all(k in d for k in ('f_i_hz','f_mt_hz','t_min','f_t_min_hz','m2_kg','meq1_kg','meq3_kg','area_ratio','points','damping'))"
check_json "sweep damping given" "d['damping'] == 'given' and d['c1_n_s_m'] == 195 and d['c3_n_s_m'] == 202"
check_json "design f_I ~30 Hz" "abs(d['f_i_hz'] - 30) < 0.5"
check_json "design f_MT ~22 Hz" "abs(d['f_mt_hz'] - 22) < 0.5"
check_json "design T_min ~0.3" "0.25 < d['t_min'] < 0.35 and d['f_i_hz'] < d['f_t_min_hz'] < 35"
check_json "area ratio 20.25" "abs(d['area_ratio'] - 20.25) < 1e-9"
check_json "points" "len(d['points']) == 191 and all(set(p) >= {'f_hz','mag','phase_deg'} for p in d['points']) and min(p['mag'] for p in d['points']) >= d['t_min'] - 1e-9"
check_json "T(5 Hz) ~ 1" "abs(d['points'][0]['mag'] - 1) < 0.05"

"$SIM" sweep --json >"$tmp/out.json" || fail "sweep default"
check_json "default damping modelled" "d['damping'] == 'modelled' and d['c1_n_s_m'] > 0 and d['amplitude_m'] == 0.0005"

"$SIM" sweep --json --density 1043 --port-diameter 0.0125 --stiffness 270e3 >"$tmp/out.json" || fail "sweep 12.5"
check_json "12.5 mm port: 3.84 g, R 51.84, f_I 26 Hz" "abs(d['m2_kg'] - 3.84e-3) < 0.02e-3 and abs(d['area_ratio'] - 51.84) < 1e-6 and abs(d['f_i_hz'] - 26) < 0.26"

"$SIM" sweep --json --c1 195 --c3 202 --type A >"$tmp/a.json" || fail "type A"
"$PY" - "$tmp/a.json" "$tmp/out.json" <<'EOF' && ok "type A" || fail "type A: same f_I, lower f_MT than B"
import json, subprocess, sys, os
a = json.load(open(sys.argv[1]))
b = json.loads(subprocess.check_output([os.environ.get("HAV_BIN", "build/bin") + "/havsim", "sweep", "--json", "--c1", "195", "--c3", "202"]))
assert abs(a["f_i_hz"] - b["f_i_hz"]) < 1e-9 and a["f_mt_hz"] < b["f_mt_hz"]
EOF

"$SIM" sweep --json --pressure 680 >"$tmp/out.json" || fail "sweep --pressure"
check_json "680 Pa moves f_I down by 34->26" "abs(d['f_i_hz'] / 29.7071967 - 26/34) < 1e-3 and d['pressure_pa'] == 680"

"$SIM" sweep --json --stiffness ring --diaphragm-stiffness 50e3 >"$tmp/out.json" || fail "ring"
check_json "ring stiffness" "d['stiffness'] == 'ring' and 170e3 < d['k_n_m'] < 190e3"

# design: thesis section 4.5 automated
"$SIM" design --json --target-hz 30 --max-housing-diameter 0.09 --k-min 100e3 --k-max 150e3 >"$tmp/out.json" || fail "design"
check_json "design keys" "all(k in d for k in ('port_diameter_m','port_length_m','housing_diameter_m','fluid','f_i_hz','f_mt_hz','t_at_target','stiffness_n_m'))"
check_json "design meets constraints" "abs(d['f_i_hz'] - 30) < 1e-6 and d['housing_diameter_m'] <= 0.09 + 1e-12 and 100e3 <= d['stiffness_n_m'] <= 150e3 and d['port_diameter_m'] < d['housing_diameter_m'] and 0 < d['t_at_target'] < 0.5 and d['f_mt_hz'] < 30"
# with the thesis's own stiffness and port length the search lands on its design (section 4.5:
# "the inside diameter of the housing cannot be more than 0,09 m. The corresponding value for
# the port diameter is 0,02 m")
"$SIM" design --json --target-hz 30 --k-min 125e3 --k-max 131e3 --min-port-length 0.03 --max-port-length 0.03 --fluids water >"$tmp/out.json" || fail "design thesis"
check_json "design reproduces Dp 20 mm, D1 90 mm" "abs(d['port_diameter_m'] - 0.020) < 1e-9 and abs(d['housing_diameter_m'] - 0.090) < 1e-9 and d['fluid'] == 'water'"
"$SIM" design --target-hz 30 --k-min 1e7 --k-max 2e7 >/dev/null 2>&1
[ $? -eq 1 ] && ok "infeasible design -> 1" || fail "infeasible design should exit 1"

# run: recording, f_op track, determinism
"$SIM" run --scenario steady --duration 2 --seed 3 --out "$tmp/a.csv" >/dev/null || fail "run csv"
"$SIM" run --scenario steady --duration 2 --seed 3 --out "$tmp/b.csv" >/dev/null || fail "run csv 2"
"$SIM" run --scenario steady --duration 2 --seed 4 --out "$tmp/c.csv" >/dev/null || fail "run csv 3"
head -n 1 "$tmp/a.csv" | grep -q 'x,y,z,body_x,body_y,body_z' && ok "6-channel header" || fail "header: $(head -n 1 "$tmp/a.csv")"
[ "$(wc -l <"$tmp/a.csv")" -eq 20001 ] && ok "20000 frames" || fail "frames: $(wc -l <"$tmp/a.csv")"
cmp -s "$tmp/a.csv" "$tmp/b.csv" && ok "same seed, same recording" || fail "not deterministic"
cmp -s "$tmp/a.csv" "$tmp/c.csv" && fail "seed has no effect" || ok "seed matters"
"$PY" - "$tmp/a.csv.fop.csv" <<'EOF' && ok "f_op track" || fail "f_op track"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) == 200, len(rows)
assert set(rows[0]) >= {"t_s", "f_op_hz", "pressure_pa", "f_i_hz"}
late = [float(r["f_op_hz"]) for r in rows[50:]]
assert all(31 < f < 35 for f in late), (min(late), max(late))
assert abs(float(rows[-1]["f_i_hz"]) - 33) < 0.2   # passive tuner: nominal f_I on f_op
EOF
"$SIM" run --scenario sweep-25-60 --duration 1 --fs 5000 --tuner off --out "$tmp/d.wav" --json >"$tmp/out.json" || fail "run wav"
check_json "run json" "d['fs_hz'] == 5000 and d['frames'] == 5000 and d['tuner'] == 'off' and d['pressure_pa'] == 0"
"$SIM" run --scenario scenarios/demo.ini --duration 1 --out "$tmp/e.wav" >/dev/null && ok "run by file" || fail "run by file"
if [ -x "$HAV_BIN/havreplay" ]; then
	"$HAV_BIN/havreplay" --json "$tmp/e.wav" >"$tmp/out.json" 2>/dev/null || fail "havreplay of a havsim recording"
	check_json "havreplay reads it" "d['fs_hz'] == 10000 and d['ahv'] > 0"
	# PHYSICS.md section 4: Wh-weighted handle levels of 15-36 m/s^2 without an absorber
	# (switched off = stiff); the passively tuned absorber lowers the working axis
	"$SIM" run --scenario steady --duration 10 --tuner stiff --out "$tmp/stiff.wav" >/dev/null || fail "run stiff"
	"$SIM" run --scenario steady --duration 10 --tuner passive --out "$tmp/pass.wav" >/dev/null || fail "run passive"
	"$HAV_BIN/havreplay" --json "$tmp/stiff.wav" >"$tmp/stiff.json" 2>/dev/null || fail "havreplay stiff"
	"$HAV_BIN/havreplay" --json "$tmp/pass.wav" >"$tmp/out.json" 2>/dev/null || fail "havreplay passive"
	check_json "stiff handle 15-36 m/s^2 weighted" "15 <= json.load(open('$tmp/stiff.json'))['ahv'] <= 36"
	check_json "tuned absorber lowers the working axis" "d['ahw']['z'] < 0.7 * json.load(open('$tmp/stiff.json'))['ahw']['z']"
fi

# bad parameters: exit 2 with one line
expect_rc 2 sweep --handle-mass 0
expect_rc 2 sweep --hand-mass -1
expect_rc 2 sweep --port-length -0.01
expect_rc 2 sweep --port-diameter 0.1
expect_rc 2 sweep --housing-diameter 0
expect_rc 2 sweep --density abc
expect_rc 2 sweep --type C
expect_rc 2 sweep --c1 195
expect_rc 2 sweep --bogus
expect_rc 2 design
expect_rc 2 design --target-hz -3
expect_rc 2 run --scenario steady --out "$tmp/x.csv" --fs 500
expect_rc 2 run --scenario no-such-scenario --out "$tmp/x.csv"
expect_rc 2 run --scenario steady
expect_rc 2 run --scenario steady --out "$tmp/x.csv" --tuner magic
expect_rc 2 run --scenario steady --out "$tmp/x.csv" --duration 0
expect_rc 2 frobnicate
printf '[drill]\nf_op = fast\n' >"$tmp/bad.ini"
expect_rc 2 run --scenario "$tmp/bad.ini" --out "$tmp/x.csv"
grep -q "bad.ini:2: f_op:" "$tmp/stderr" && ok "scenario error names file:line: key" || fail "scenario message: $(cat "$tmp/stderr")"
# other failure: exit 1
expect_rc 1 run --scenario steady --duration 1 --out /nonexistent-dir/x.wav

# --plot: sweep to PNG, run to SVG; a bad name exits 2 before any work
"$SIM" sweep --plot "$tmp/sweep.png" > /dev/null || fails=$((fails + 1))
"$SIM" run --scenario startup --tuner adaptive --duration 6 --out "$tmp/su.wav" \
	--plot "$tmp/run.svg" > /dev/null || fails=$((fails + 1))
/usr/bin/python3 - "$tmp/sweep.png" "$tmp/run.svg" <<'PYEOF' || fails=$((fails + 1))
import struct, sys, xml.dom.minidom
b = open(sys.argv[1], "rb").read()
assert b[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", b[16:24])[0] >= 800
assert xml.dom.minidom.parse(sys.argv[2]).documentElement.tagName == "svg"
PYEOF
expect_rc 2 sweep --plot "$tmp/x.pdf"
expect_rc 2 run --scenario steady --duration 1 --out "$tmp/y.wav" --plot "$tmp/y.gif"

echo "havsim integration: $fails failure(s)"
[ "$fails" -eq 0 ]
