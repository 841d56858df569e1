#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havreplay end to end on real files: formats agree, a_hw matches an independent frequency-
# domain reference, the report's formulas hold, and every kind of bad input exits 2 with one
# line naming the file (and line and column) while printing nothing on stdout.
set -eu
HAV_BIN=${HAV_BIN:-build/bin}
PY=${PYTHON:-/usr/bin/python3}
T=$(mktemp -d /tmp/havreplay.XXXXXX)
trap 'rm -rf "$T"' EXIT
R="$HAV_BIN/havreplay"
gen="$PY tests/support/gen_recording.py"
fail() { echo "FAIL: $*" >&2; exit 1; }
jget() { $PY -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

$gen --seed 21 --duration 20 --level 3 --out "$T/rec.wav"
$gen --seed 21 --duration 20 --level 3 --out "$T/rec.csv"
$gen --seed 21 --duration 20 --level 3 --axes z,x --out "$T/zx.csv"

# 1. WAV and CSV of the same signal agree; JSON has the DESIGN.md keys
"$R" --json "$T/rec.wav" > "$T/wav.json"
"$R" --json "$T/rec.csv" > "$T/csv.json"
$PY - "$T/wav.json" "$T/csv.json" <<'PYEOF'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for k in ("fs_hz", "duration_s", "exposure_time_s", "ahw", "ahv", "a8", "points",
          "time_to_eav_s", "time_to_elv_s", "dy_years", "flags", "f_op_hz"):
    assert k in a, k
assert a["fs_hz"] == 10000 and abs(a["duration_s"] - 20) < 1e-9, a
for ax in "xyz":
    assert abs(a["ahw"][ax] / b["ahw"][ax] - 1) < 1e-5, (ax, a["ahw"][ax], b["ahw"][ax])
assert a["flags"] == [] and a["f_op_hz"] is None
assert 15 < a["ahv"] < 36, a["ahv"]   # the generator at --level 3 sits in the field range
PYEOF

# 2. a_hw against the independent frequency-domain reference (linear integration over the
#    whole recording; the start-up transient of a causal filter is < 0.1 % of 20 s)
$PY tests/support/ref_ahw.py "$T/rec.wav" > "$T/ref.json"
$PY - "$T/wav.json" "$T/ref.json" <<'PYEOF'
import json, sys
a, r = (json.load(open(p)) for p in sys.argv[1:3])
for ax in "xyz":
    e = a["ahw"][ax] / r[ax] - 1
    print(f"a_hw {ax}: havreplay {a['ahw'][ax]:.5f}, analog reference {r[ax]:.5f}, {100*e:+.3f} %")
    assert abs(e) < 0.01, ax
PYEOF

# 3. formulas of the report: A(8) with --exposure-time, points, times, Dy
"$R" --json --exposure-time 2.5h "$T/rec.wav" > "$T/e.json"
$PY - "$T/e.json" <<'PYEOF'
import json, sys, math
d = json.load(open(sys.argv[1]))
ahv = math.sqrt(sum(d["ahw"][a]**2 for a in "xyz"))
assert abs(d["ahv"] - ahv) < 1e-6 * ahv
assert d["exposure_time_s"] == 9000
a8 = ahv * math.sqrt(9000 / 28800)
assert abs(d["a8"] - a8) < 1e-6 * a8
assert abs(d["points"] - 100 * (a8 / 2.5)**2) < 1e-6 * d["points"]
assert abs(d["time_to_eav_s"] - 28800 * (2.5 / ahv)**2) < 1e-3
assert abs(d["time_to_elv_s"] - 28800 * (5 / ahv)**2) < 1e-3
assert abs(d["dy_years"] - 31.8 * a8**-1.06) < 1e-6
assert d["status"] == ("above_elv" if a8 > 5 else "above_eav" if a8 > 2.5 else "below_eav")
PYEOF
for spec in 90m:5400 3600s:3600 3600:3600; do
	"$R" --json --exposure-time "${spec%%:*}" "$T/rec.wav" | grep -q "\"exposure_time_s\":${spec##*:}," || fail "--exposure-time ${spec%%:*}"
done

# 4. a column subset in any order; channel maps; integer PCM with --scale; FLAC
"$R" --json "$T/zx.csv" > "$T/zx.json"
$PY -c "
import json; a=json.load(open('$T/zx.json')); w=json.load(open('$T/wav.json'))
assert a['ahw']['y']==0 and abs(a['ahw']['z']/w['ahw']['z']-1)<1e-5 and abs(a['ahw']['x']/w['ahw']['x']-1)<1e-5, a"
"$R" --json --channels z,y,x,body_x,body_y,body_z "$T/rec.wav" > "$T/map.json"
$PY -c "
import json; a=json.load(open('$T/map.json')); w=json.load(open('$T/wav.json'))
assert abs(a['ahw']['z']/w['ahw']['x']-1)<1e-9 and abs(a['ahw']['x']/w['ahw']['z']-1)<1e-9, a"
$PY - "$T" <<'PYEOF'
import sys, numpy as np
from scipy.io import wavfile
fs, x = wavfile.read(sys.argv[1] + "/rec.wav")
full = float(np.ceil(1.25 * np.abs(x).max()))     # m/s^2 at digital full scale
q = np.clip(np.round(x / full * 32767), -32768, 32767).astype(np.int16)
wavfile.write(sys.argv[1] + "/int16.wav", fs, q)
open(sys.argv[1] + "/full", "w").write(str(full))
PYEOF
"$R" --json --scale "$(cat "$T/full")" "$T/int16.wav" > "$T/i16.json"
$PY -c "
import json; a=json.load(open('$T/i16.json')); w=json.load(open('$T/wav.json'))
assert abs(a['ahw']['z']/w['ahw']['z']-1)<0.002, (a['ahw'], w['ahw'])"
# FLAC (libsndfile, no outside tool): havsim writes the same twin recording as float WAV and as
# 24-bit FLAC (full scale 1000 m/s^2, clipped); havreplay reads both to the same a_hw within
# 0.1 % (the clipped percussion peaks account for ~0.03 %)
"$HAV_BIN/havsim" run --scenario steady --seed 3 --duration 4 --out "$T/tw.wav" > /dev/null
"$HAV_BIN/havsim" run --scenario steady --seed 3 --duration 4 --out "$T/tw.flac" > /dev/null
"$R" --json "$T/tw.wav" > "$T/tw_wav.json"
"$R" --json "$T/tw.flac" > "$T/tw_flac.json"
$PY -c "
import json; a=json.load(open('$T/tw_flac.json')); w=json.load(open('$T/tw_wav.json'))
assert a['format'].startswith('FLAC') and a['duration_s']==w['duration_s']==4, a
assert all(w['ahw'][k] > 0 and abs(a['ahw'][k]/w['ahw'][k]-1)<1e-3 for k in 'xyz'), (a['ahw'], w['ahw'])"
"$R" --json --fs 10000 "$T/rec.wav" > /dev/null

# 5. validity through the tool: a declared range below the peak flags overload, reports the
#    excluded time, and keeps the included dose
"$R" --json --range 40 "$T/rec.wav" > "$T/ov.json"
$PY -c "
import json; a=json.load(open('$T/ov.json'))
assert 'overload' in a['flags'] and a['excluded_s']>0 and a['flag_durations_s']['overload']>0, a
assert abs(a['included_s']+a['excluded_s']-a['duration_s'])<1e-9, a"
"$R" --range 40 "$T/rec.wav" | grep -q "excluded from the dose: overload" || fail "summary lacks the exclusion"

# 6. --bands and --track on a twin recording whose true f_op is known (havsim's .fop.csv):
#    the median track equals the true median within 0.1 Hz; the weighted bands' quadrature sum
#    is a_hv within 3 %; DESIGN.md keys present
"$HAV_BIN/havsim" run --scenario steady --seed 3 --duration 12 --out "$T/sim.wav" > /dev/null
"$R" --json --bands --track "$T/sim.wav" > "$T/bt.json"
$PY - "$T/bt.json" "$T/sim.wav.fop.csv" <<'PYEOF'
import json, sys, math, statistics
d = json.load(open(sys.argv[1]))
rows = [l.split(",") for l in open(sys.argv[2]).read().split("\n")[1:] if l]
truth = statistics.median(float(r[1]) for r in rows if float(r[0]) > 1.0)
assert d["f_op_hz"] is not None and abs(d["f_op_hz"] - truth) < 0.1, (d["f_op_hz"], truth)
tr = d["track"]
assert len(tr) >= 20 * 11 and all(set(x) == {"t_s", "f_op_hz", "valid"} for x in tr)
assert sum(x["valid"] for x in tr) > 0.9 * len(tr)
assert all(x["f_op_hz"] is None for x in tr if not x["valid"])
b = d["bands"]
assert [x["fc_hz"] for x in b][:3] == [6.3, 8, 10] and b[-1]["fc_hz"] == 1250, [x["fc_hz"] for x in b]
assert all(set(("fc_hz", "unweighted", "weighted")) <= set(x) for x in b)
e = math.sqrt(sum(x["weighted"]**2 for x in b))
assert abs(e / d["ahv"] - 1) < 0.03, (e, d["ahv"])
assert d["transmissibility"]["valid"] and 0 < d["transmissibility"]["mag"] < 2
print(f"track: f_op {d['f_op_hz']:.3f} Hz vs true {truth:.3f} Hz; bands {e:.3f} vs a_hv {d['ahv']:.3f}")
PYEOF
"$R" --bands --track "$T/sim.wav" | grep -q "1/3 octave" || fail "summary lacks the band table"
"$R" --json "$T/sim.wav" | grep -q '"f_op_hz":null' || fail "f_op_hz must be null without --track"
# shorter than one spectrum segment (3.3 s at 10 kHz): a report without bands, and it says so
$gen --seed 2 --duration 2 --out "$T/short.wav"
"$R" --json --bands "$T/short.wav" > "$T/short.json" 2> "$T/short.err" || fail "short --bands failed"
grep -q "short.wav: shorter than one spectrum segment (3.3 s): no bands" "$T/short.err" ||
	fail "no note for the short recording: $(cat "$T/short.err")"
grep -q '"bands":\[\]' "$T/short.json" || fail "short recording: bands should be empty"

# 7. --plot draws a PNG (signature and IHDR size) or an SVG; a bad extension exits 2 first
"$R" --plot "$T/p.png" --exposure-time 2.5h "$T/sim.wav" > /dev/null
"$R" --plot "$T/p.svg" "$T/sim.wav" > /dev/null
$PY - "$T/p.png" "$T/p.svg" <<'PYEOF'
import struct, sys
b = open(sys.argv[1], "rb").read()
assert b[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
w, h = struct.unpack(">II", b[16:24])
assert w >= 800 and h >= 600, (w, h)
import xml.dom.minidom
d = xml.dom.minidom.parse(sys.argv[2])
assert d.documentElement.tagName == "svg" and len(d.getElementsByTagName("path")) > 50
PYEOF
# a steady tone: no operating frequency to track, the track panel says so and the page is
# written (it used to exit 2: "panel 3: nothing to draw")
$PY - "$T/tone.csv" <<'PYEOF'
import math, sys
with open(sys.argv[1], "w") as f:
    f.write("t,x,y,z\n")
    for i in range(50000):
        s = 5 * math.sin(2 * math.pi * 80 * i / 10000)
        f.write("%.6f,%.6f,%.6f,%.6f\n" % (i / 10000, s, 0.5 * s, 0.2 * s))
PYEOF
"$R" --plot "$T/tone.png" "$T/tone.csv" > /dev/null 2> "$T/tone.err" ||
	fail "--plot of a steady tone: $(cat "$T/tone.err")"
[ ! -s "$T/tone.err" ] || fail "--plot of a steady tone said: $(cat "$T/tone.err")"
head -c 8 "$T/tone.png" | od -An -c | grep -q "P   N   G" || fail "tone.png is not a PNG"

# --working-axis: a drill mounted along x with nothing on z (tests/support/steady-x.ini) is
# tracked on body x and its T read there; by default (z) nothing is found
"$HAV_BIN/havsim" run --scenario tests/support/steady-x.ini --duration 3 --tuner stiff \
	--out "$T/x.wav" > /dev/null
"$R" --json --track "$T/x.wav" > "$T/xz.json"
"$R" --json --track --working-axis x "$T/x.wav" > "$T/xx.json"
# without body x: tracked on body y, and no T (not body y -> handle x)
"$R" --json --track --working-axis x --channels x,y,z,-,body_y,body_z "$T/x.wav" > "$T/xy.json"
"$R" --track --working-axis x "$T/x.wav" | grep -q "(body_x -> handle x)" ||
	fail "the summary does not name the axis of T"
$PY - "$T/xz.json" "$T/xx.json" "$T/xy.json" <<'PYEOF' || fail "--working-axis"
import json, sys
z, x, y = (json.load(open(f)) for f in sys.argv[1:4])
assert z["track_axis"] == "body_z" and z["f_op_hz"] is None, z["track_axis"]
assert not z["transmissibility"]["valid"], z["transmissibility"]
assert x["track_axis"] == "body_x" and abs(x["f_op_hz"] - 33) < 0.5, (x["track_axis"], x["f_op_hz"])
assert x["transmissibility"]["valid"] and x["transmissibility"]["axis"] == "x", x["transmissibility"]
assert y["track_axis"] == "body_y" and abs(y["f_op_hz"] - 33) < 0.5, (y["track_axis"], y["f_op_hz"])
assert not y["transmissibility"]["valid"] and y["transmissibility"]["axis"] == "-", y["transmissibility"]
assert all(y["transmissibility"][k] is None for k in ("f_hz", "mag", "phase_deg", "coherence")), \
    y["transmissibility"]
print("working axis x: f_op %.2f Hz on body_x, |T| %.3f; z: no f_op" %
      (x["f_op_hz"], x["transmissibility"]["mag"]))
PYEOF

# 8. bad input: exit 2, one line on stderr naming the place, nothing on stdout
bad() { # expected-stderr-regex file [options...]
	local want=$1; shift
	set +e; "$R" "$@" > "$T/out" 2> "$T/err"; rc=$?; set -e
	[ "$rc" -eq 2 ] || fail "exit $rc (expected 2) for: $* ($(cat "$T/err"))"
	[ ! -s "$T/out" ] || fail "partial report on stdout for: $*"
	[ "$(wc -l < "$T/err")" -eq 1 ] || fail "not one line for: $*: $(cat "$T/err")"
	grep -Eq -e "$want" "$T/err" || fail "message for $* was: $(cat "$T/err") (wanted /$want/)"
}
mk() { printf "$2" > "$T/$1"; }
bad "nope.csv: cannot open" "$T/nope.csv"
mk empty.csv ""
bad "empty.csv: empty file" "$T/empty.csv"
head -c 3000 /dev/urandom > "$T/garbage.bin"; printf '\0' >> "$T/garbage.bin"
bad "garbage.bin: unknown format" "$T/garbage.bin"
mk cols.csv "t,x,y,z\n0,1,2,3\n0.001,1,2\n"
bad "cols.csv:3: 3 fields, expected 4" "$T/cols.csv"
mk num.csv "t,x,y,z\n0,1,2,3\n0.001,1,2.3.4,3\n"
bad 'num.csv:3: column "y": "2.3.4" is not a number' "$T/num.csv"
mk name.csv "t,x,why,z\n0,1,2,3\n"
bad 'name.csv:1: column "why": unknown column name' "$T/name.csv"
mk mono.csv "t,x\n0,1\n0.001,1\n0.002,1\n0.0015,1\n"
bad 'mono.csv:5: column "t": 0.0015 does not increase' "$T/mono.csv"
mk irr.csv "t,x\n0,1\n0.001,1\n0.002,1\n0.0035,1\n"
bad 'irr.csv:5: column "t": step .* differs' "$T/irr.csv"
mk nofs.csv "x,y,z\n1,2,3\n4,5,6\n"
bad "nofs.csv: missing sample rate" "$T/nofs.csv"
mk nan.csv "t,x\n0,1\n0.001,nan\n"
bad 'nan.csv:3: column "x": "nan" is not finite' "$T/nan.csv"
mk huge.csv "t,x\n0,1\n0.001,1e39\n"
bad 'huge.csv:3: column "x": "1e39" is out of range' "$T/huge.csv"
mk hdr.csv "t\n0\n0.001\n"
bad "hdr.csv:1: no acceleration column" "$T/hdr.csv"
mk rows.csv "t,x,y,z\n"
bad "rows.csv:1: no data rows" "$T/rows.csv"
mk slow.csv "t,x\n0,1\n0.002,1\n0.004,1\n"
bad "slow.csv: sample rate 500 Hz is too low" "$T/slow.csv"
bad "^havreplay: --fs: \"abc\" is not a finite number" --fs abc "$T/rec.wav"
bad "^havreplay: --exposure-time: \"2x\" is not a duration" --exposure-time 2x "$T/rec.wav"
bad "^havreplay: --range: .* out of range" --range -5 "$T/rec.wav"
bad "int16.wav: integer PCM needs --scale" "$T/int16.wav"
bad "rec.wav: --channels names 3 channels, the file has 6" --channels x,y,z "$T/rec.wav"
bad "--channels: unknown channel \"q\"" --channels x,q,z,body_x,body_y,body_z "$T/rec.wav"
bad "rec.csv: --fs 5000 disagrees with the t column" --fs 5000 "$T/rec.csv"
bad "x.pdf: unknown extension" --plot "$T/x.pdf" "$T/rec.wav"
bad '^havreplay: --exposure-time: "0s" is not a positive duration' --exposure-time 0s "$T/rec.wav"
bad "expected one FILE" 
bad "x.pdf: unknown extension" --plot "$T/x.pdf" "$T/rec.wav"
bad '^havreplay: --exposure-time: "0s" is not a positive duration' --exposure-time 0s "$T/rec.wav"
bad "expected one FILE" "$T/rec.wav" "$T/rec.csv"
bad '^havreplay: --working-axis: "w" is not x, y or z$' --track --working-axis w "$T/rec.wav"
bad '^havreplay: --working-axis needs --track or --plot$' --working-axis x "$T/rec.wav"
bad '^havreplay: --working-axis: "z\\x0ax" is not x, y or z$' --track --working-axis "$(printf 'z\nx')" "$T/rec.wav"
bad 'is not for --to-daemon' --to-daemon --working-axis x "$T/rec.wav"
"$R" --help | grep -q -- "--exposure-time" || fail "--help"
echo "havreplay integration: ok"
