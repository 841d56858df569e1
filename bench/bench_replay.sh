#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Replay throughput: havreplay on a 10-minute 6-channel 10 kHz float WAV against the scipy
# baseline (bench/replay_baseline.py) measured in the same run; best of 5 each. Target: >= 4x
# the baseline as the issue defines it (read, sosfilt of the Wh sections on every channel,
# a_hw); the stricter ratio against weighting only the three handle channels is printed too.
# Also prints CSV throughput (1 minute of the same signal). Exit 1 below target.
set -eu
BUILD=${BUILD:-build}
PY=${PYTHON:-/usr/bin/python3}
R="$BUILD/bin/havreplay"
T=$(mktemp -d /tmp/havbench.XXXXXX)
trap 'rm -rf "$T"' EXIT
TARGET=4.0

$PY tests/support/gen_recording.py --seed 5 --duration 600 --level 3 --out "$T/b.wav"
$PY tests/support/gen_recording.py --seed 5 --duration 60 --level 3 --out "$T/b.csv"
"$BUILD/bench/wh_sos" 10000 > "$T/sos.txt"

best() { # command... -> best wall seconds of 5 ($EPOCHREALTIME: no process in the timed span)
	local b=1e9 t0 t1
	for _ in 1 2 3 4 5; do
		t0=$EPOCHREALTIME; "$@" > "$T/out.json"; t1=$EPOCHREALTIME
		b=$(awk -v a="$t0" -v z="$t1" -v b="$b" 'BEGIN { d = z - a; print (d < b) ? d : b }')
	done
	echo "$b"
}
ours=$(best "$R" --json "$T/b.wav")
cp "$T/out.json" "$T/ours.json"
csv=$(best "$R" --json "$T/b.csv")
$PY bench/replay_baseline.py "$T/b.wav" "$T/sos.txt" 5 > "$T/base.json"

$PY - "$T/ours.json" "$T/base.json" "$ours" "$csv" "$TARGET" <<'PYEOF'
import json, sys
o, b = (json.load(open(p)) for p in sys.argv[1:3])
ours, csv, target = float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
n = b["frames"] * b["channels"]
for v in ("all", "handle"):   # same filter, same answer
    for i, a in enumerate("xyz"):
        assert abs(o["ahw"][a] / b[v]["ahw"][i] - 1) < 1e-5, (v, a, o["ahw"][a], b[v]["ahw"][i])
ra, rh = b["all"]["seconds"] / ours, b["handle"]["seconds"] / ours
print(f"replay WAV  600 s x 6 ch @ 10 kHz: havreplay {ours:.3f} s = {n/ours/1e6:.0f} M axis-samples/s")
print(f"  scipy, sosfilt on every channel : {b['all']['seconds']:.3f} s -> ratio {ra:.2f}x (target >= {target:.1f}x)")
print(f"  scipy, sosfilt on the 3 handle axes only: {b['handle']['seconds']:.3f} s -> ratio {rh:.2f}x")
print(f"replay CSV   60 s x 6 ch @ 10 kHz: havreplay {csv:.3f} s = {60*10000*6/csv/1e6:.1f} M axis-samples/s")
sys.exit(0 if ra >= target else 1)
PYEOF
