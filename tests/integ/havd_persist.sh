#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# kill -9 and restart keep today's dose (at most 1 s lost); a torn journal tail is dropped.
. "$(dirname "$0")/havd_common.bash"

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
echo ok
