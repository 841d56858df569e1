#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havreplay --to-daemon, the reference producer: a twin recording streamed into a real havd
# (shared memory) gives, over loopback DDS, the dose the offline report of the same file gives
# (within 0.5 %); no frame dropped; pacing holds; --loop repeats; a havd that stops consuming
# ends in "not all consumed" and exit 1; errors exit 1 or 2.
. "$(dirname "$0")/havd_common.bash"
R="$HAV_BIN/havreplay"

"$HAV_BIN/havsim" run --scenario steady --seed 4 --duration 8 --out "$T/rec.wav" > /dev/null
offline=$("$R" --json "$T/rec.wav") || fail "offline replay failed"
start_havd
# DESIGN.md's form: --to-daemon SOCKET FILE
out=$("$R" --to-daemon "$HAV_RUNTIME_DIR/producer.sock" --device-id rig-3 --speed 4 --json \
	"$T/rec.wav" 2> "$T/progress") ||
	fail "stream failed: $out $(cat "$T/progress")"
echo "stream: $out"
[ "$(jget "$out" 'o["dropped"]')" = 0 ] || fail "frames dropped"
[ "$(jget "$out" 'o["frames"]')" = 80000 ] || fail "not every frame sent"
el=$(jget "$out" 'o["elapsed_s"]')
close_to "$el" 2.0 0.25 || fail "speed 4 took $el s for 8 s of recording (expected ~2 s)"
grep -q "rig-3: .* s of 8.0 s sent, .*x real time, 0 dropped" "$T/progress" || fail "no progress line: $(cat "$T/progress")"
live=$("$HAV_BIN/havctl" echo exposure --device rig-3 --json --count 1 --timeout 5) ||
	fail "no exposure sample"
echo "havd:    $live"
echo "offline: $offline"
for k in ahv a8 points; do
	close_to "$(jget "$live" "o['$k']")" "$(jget "$offline" "o['$k']")" 0.005 ||
		fail "$k differs by more than 0.5 %"
done
for ax in x y z; do
	close_to "$(jget "$live" "o['ahw']['$ax']")" "$(jget "$offline" "o['ahw']['$ax']")" 0.005 ||
		fail "ahw.$ax differs by more than 0.5 %"
done
close_to "$(jget "$live" 'o["exposure_time_s"]')" 8.0 0.001 || fail "exposure_time_s"

# --loop keeps streaming past the end until interrupted, then drains and exits 0
"$R" --to-daemon --device-id loop-1 --speed 0 --loop "$T/rec.wav" > "$T/loop.out" 2>/dev/null &
LP=$!
sleep 2
kill -INT "$LP"
wait "$LP" || fail "--loop exited $?"
frames=$(sed -n 's/.*: \([0-9]*\) frames.*/\1/p' "$T/loop.out")
[ "${frames:-0}" -gt 80000 ] || fail "--loop sent ${frames:-0} frames, not more than one pass: $(cat "$T/loop.out")"
stop_havd

# short spans: 0.01 s at 1 kHz, written 1000 frames at a time (the test producer), so that
# havd reads up to 1024 frames (102 spans) at once; every span must count (exposure time and
# span index of the whole file)
"$PYTHON" - "$T/k1.csv" <<'PY'
import math, sys
with open(sys.argv[1], "w") as f:
    f.write("t,x,y,z\n")
    for i in range(5000):
        t = i / 1000.0
        f.write("%.3f,%.5f,%.5f,%.5f\n" % (t, 5 * math.sin(2 * math.pi * 40 * t), 0.1, 0.2))
PY
printf '[pipeline]\nspan_s = 0.01\n' > "$T/short.conf"
start_havd --config "$T/short.conf"
"$FEED" --device k1 --file "$T/k1.csv" --chunk 1000 --speed 4 > /dev/null 2>&1 || fail "short-span stream"
sleep 0.5
live=$("$HAV_BIN/havctl" echo exposure --device k1 --json --count 1 --timeout 5) || fail "no k1 exposure"
close_to "$(jget "$live" 'o["exposure_time_s"]')" 5.0 0.001 || fail "spans lost: $live"
[ "$(jget "$live" 'o["span_index"]')" = 499 ] || fail "span index: $live"
stop_havd

# a havd that stops taking frames (SIGSTOP): at the end havreplay waits 10 s for the ring to
# drain, then its line ends "not all consumed", stderr says how much is left, and it exits 1
# (the dose havd publishes lacks those frames)
start_havd
"$R" --to-daemon --device-id stall-1 --speed 1 --loop "$T/rec.wav" > "$T/stall.out" 2> "$T/stall.err" &
SP=$!
for _ in $(seq 60); do grep -q "stall-1: " "$T/stall.err" && break; sleep 0.05; done
grep -q "stall-1: " "$T/stall.err" || fail "no progress line from the stalled stream: $(cat "$T/stall.err")"
kill -STOP "$DPID"
sleep 0.3
kill -INT "$SP"
t0=$(date +%s%N)
rc=0; wait "$SP" || rc=$?
ms=$((($(date +%s%N) - t0) / 1000000))
kill -CONT "$DPID"
echo "stalled havd: exit $rc after $ms ms: $(cat "$T/stall.out") / $(tail -n 1 "$T/stall.err")"
[ "$rc" = 1 ] || fail "not all consumed must exit 1, got $rc"
grep -q ", not all consumed$" "$T/stall.out" || fail "no 'not all consumed': $(cat "$T/stall.out")"
grep -qE "^havreplay: havd did not consume the last [0-9]+ frames \([0-9.]+ s\) within 10 s$" "$T/stall.err" ||
	fail "no reason on stderr: $(cat "$T/stall.err")"
[ "$ms" -ge 9500 ] && [ "$ms" -le 15000 ] || fail "the drain should wait about 10 s, took $ms ms"
stop_havd

# errors: no havd -> 1; bad options -> 2
set +e
"$R" --to-daemon --device-id x "$T/rec.wav" > /dev/null 2> "$T/err"; rc=$?
set -e
[ "$rc" = 1 ] && grep -q "is havd running" "$T/err" || fail "no havd: exit $rc, $(cat "$T/err")"
set +e
"$R" --to-daemon --device-id 'bad id!' "$T/rec.wav" > /dev/null 2>&1; rc1=$?
"$R" --to-daemon --speed -1 "$T/rec.wav" > /dev/null 2>&1; rc2=$?
"$R" --loop "$T/rec.wav" > /dev/null 2>&1; rc3=$?
set -e
[ "$rc1$rc2$rc3" = 222 ] || fail "bad options: exits $rc1 $rc2 $rc3 (expected 2 2 2)"
# a hostile device id: refused before any connection, one line, the id escaped
set +e
"$R" --to-daemon --device-id $'a\nforged \xc3\xa9' "$T/rec.wav" > /dev/null 2> "$T/err"; rc=$?
set -e
[ "$rc" = 2 ] && [ "$(wc -l < "$T/err")" = 1 ] &&
	grep -qxF 'havreplay: --device-id: "a\nforged \xc3\xa9" is not 1..63 chars of [A-Za-z0-9._-]' "$T/err" ||
	fail "hostile --device-id: exit $rc, $(cat -A "$T/err")"
echo ok
