#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# kill -9 and restart keep today's dose (at most 1 s lost); a torn journal tail is dropped.
. "$(dirname "$0")/havd_common.bash"
FEED=$PWD/$BUILD/tests/havfeed

start_havd --sim --device-id keep-1
sleep 3.5
x=$("$HAV_BIN/havctl" echo exposure --device keep-1 --json --count 1 --timeout 5) || fail "no exposure"
t1=$(jget "$x" 'o["exposure_time_s"]')
kill -9 "$DPID"; wait "$DPID" 2>/dev/null || true; DPID=""
echo "before kill -9: $t1 s"
start_havd --sim --device-id keep-1
for _ in $(seq 40); do grep -q "keep-1: restored today's dose" "$T/havd.log" && break; sleep 0.05; done
grep -q "keep-1: restored today's dose" "$T/havd.log" || fail "not restored"
y=$("$HAV_BIN/havctl" echo exposure --device keep-1 --json --count 1 --timeout 5)
t2=$(jget "$y" 'o["exposure_time_s"]')
echo "after restart: $t2 s"
"$PYTHON" -c 'import sys; a,b=float(sys.argv[1]),float(sys.argv[2]); sys.exit(0 if b >= a - 1.0 else 1)' "$t1" "$t2" || fail "lost more than 1 s: $t1 -> $t2"
stop_havd
# A torn write at the end of the journal: detected, dropped with a warning, dose kept.
printf 'HAVJ-torn-record' >>"$HAV_STATE_DIR/dose.journal"
start_havd --sim --device-id keep-1
grep -q "skipped 16 bytes of torn or corrupt data in 1 region" "$T/havd.log" || fail "torn tail not reported"
z=$("$HAV_BIN/havctl" echo exposure --device keep-1 --json --count 1 --timeout 5)
"$PYTHON" -c 'import sys; a,b=float(sys.argv[1]),float(sys.argv[2]); sys.exit(0 if b >= a else 1)' "$t2" "$(jget "$z" 'o["exposure_time_s"]')" || fail "dose lost after torn tail"
stop_havd

# The tool's next stream at another rate: its dose keeps its time and energy (the counts are
# rescaled), through a kill -9 and a restart too. Before, 6 s at 20 kHz read back as 60 s at
# 2 kHz, and 6 s at 2 kHz as 0.6 s at 20 kHz.
printf '[daemon]\nsim = off\n' >"$T/nosim.conf"
start_havd --config "$T/nosim.conf"
"$FEED" --device rate-1 --fs 20000 --seconds 6 --speed 0 --sine 10:80 >/dev/null || fail "havfeed 20 kHz"
for _ in $(seq 100); do grep -q "(rate-1) detached" "$T/havd.log" && break; sleep 0.05; done
sleep 1.5 # the journal's flush
a=$("$HAV_BIN/havctl" echo exposure --device rate-1 --json --count 1 --timeout 5) || fail "rate-1 exposure"
kill -9 "$DPID"; wait "$DPID" 2>/dev/null || true; DPID=""
rm -f "$HAV_RUNTIME_DIR/producer.sock" # the killed havd's: start_havd waits for the new one
start_havd --config "$T/nosim.conf"
"$FEED" --device rate-1 --fs 2000 --seconds 1 --speed 0 --sine 10:80 >"$T/feed2.out" 2>&1 || fail "havfeed 2 kHz: $(cat "$T/feed2.out")"
for _ in $(seq 100); do grep -q "(rate-1) detached" "$T/havd.log" && break; sleep 0.05; done
grep -q "rate-1: restored today's dose (6.0 s counted)" "$T/havd.log" ||
	fail "rate-1 not restored as 6 s: $(grep rate-1 "$T/havd.log")"
b=$("$HAV_BIN/havctl" echo exposure --device rate-1 --json --count 1 --timeout 5) || fail "rate-1 exposure again"
"$PYTHON" - "$a" "$b" <<'PY' || fail "a dose across a rate change: $a -> $b"
import json, sys
a, b = json.loads(sys.argv[1]), json.loads(sys.argv[2])
ta, tb = a["exposure_time_s"], b["exposure_time_s"]
print("20 kHz: %.2f s, A(8) %.5f; then 1 s at 2 kHz: %.2f s, A(8) %.5f" % (ta, a["a8"], tb, b["a8"]))
# the same sine for 1 s more: the time adds up, the A(8) grows by sqrt(7/6) (within the
# weighting's small difference between the two rates)
assert abs(ta - 6.0) < 0.01 and abs(tb - 7.0) < 0.01, (ta, tb)
assert abs(b["a8"] / a["a8"] - (7 / 6) ** 0.5) < 0.02, (a["a8"], b["a8"])
PY
stop_havd
echo ok
