#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Day rollover at local midnight: a time zone chosen so that midnight comes 4 s after the start;
# the dose restarts at zero and the exposure's `day` moves on; the journal keeps the new day.
. "$(dirname "$0")/havd_common.bash"

# local time = UTC + delta, with delta making it 23:59:56 now (POSIX TZ: "NAME-hh:mm:ss" is east)
now=$(date -u +%s)
delta=$(( (86400 - 4 - now % 86400) % 86400 ))
export TZ=$(printf 'HAV-%02d:%02d:%02d' $((delta / 3600)) $((delta / 60 % 60)) $((delta % 60)))
echo "TZ=$TZ: local time now $(date +%T)"
start_havd --sim --device-id roll-1
x=$("$HAV_BIN/havctl" echo exposure --device roll-1 --json --count 1 --timeout 5)
d1=$(jget "$x" 'o["day"]')
for _ in $(seq 80); do grep -q "day rollover" "$T/havd.log" && break; sleep 0.1; done
grep -q "day rollover" "$T/havd.log" || fail "no rollover"
sleep 0.5
y=$("$HAV_BIN/havctl" echo exposure --device roll-1 --json --count 1 --timeout 5)
d2=$(jget "$y" 'o["day"]')
t2=$(jget "$y" 'o["exposure_time_s"]')
echo "before: day $d1; after: day $d2, $t2 s counted"
[ "$d1" != "$d2" ] || fail "day did not change"
"$PYTHON" -c 'import sys; sys.exit(0 if float(sys.argv[1]) < 1.5 else 1)' "$t2" || fail "dose not reset: $t2 s"
stop_havd
# the restart (same day) continues the new day's dose, not the old one
start_havd --sim --device-id roll-1
for _ in $(seq 40); do grep -q "roll-1: restored today's dose" "$T/havd.log" && break; sleep 0.05; done
z=$("$HAV_BIN/havctl" echo exposure --device roll-1 --json --count 1 --timeout 5)
echo "after restart: day $(jget "$z" 'o["day"]'), $(jget "$z" 'o["exposure_time_s"]') s"
[ "$(jget "$z" 'o["day"]')" = "$d2" ] || fail "restart day"
"$PYTHON" -c 'import sys; sys.exit(0 if float(sys.argv[1]) < 4 else 1)' "$(jget "$z" 'o["exposure_time_s"]')" || fail "old day's dose came back"
stop_havd
echo ok
