#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Day rollover at local midnight: a time zone chosen so that midnight comes 4 s after the start;
# the dose restarts at zero and the exposure's `day` moves on; the journal keeps the new day.
# The operator's partial does the same: the new day's starts at zero, the old day's instance is
# unregistered (a late joiner sees only today's), the assignment carries over.
. "$(dirname "$0")/havd_common.bash"

# local time = UTC + delta, with delta making it 23:59:56 now (POSIX TZ: "NAME-hh:mm:ss" is east)
now=$(date -u +%s)
delta=$(( (86400 - 4 - now % 86400) % 86400 ))
export TZ=$(printf 'HAV-%02d:%02d:%02d' $((delta / 3600)) $((delta / 60 % 60)) $((delta % 60)))
echo "TZ=$TZ: local time now $(date +%T)"
start_havd --sim --device-id roll-1
x=$("$HAV_BIN/havctl" echo exposure --device roll-1 --json --count 1 --timeout 5)
d1=$(jget "$x" 'o["day"]')
"$HAV_BIN/havctl" assign roll-1 night >/dev/null || fail "assign"
for _ in $(seq 80); do grep -q "day rollover" "$T/havd.log" && break; sleep 0.1; done
grep -q "day rollover" "$T/havd.log" || fail "no rollover"
sleep 0.5
y=$("$HAV_BIN/havctl" echo exposure --device roll-1 --json --count 1 --timeout 5)
d2=$(jget "$y" 'o["day"]')
t2=$(jget "$y" 'o["exposure_time_s"]')
echo "before: day $d1; after: day $d2, $t2 s counted"
[ "$d1" != "$d2" ] || fail "day did not change"
"$PYTHON" -c 'import sys; sys.exit(0 if float(sys.argv[1]) < 1.5 else 1)' "$t2" || fail "dose not reset: $t2 s"
sleep 1 # one partial period
"$HAV_BIN/havctl" echo partial --device roll-1 --json --timeout 1 >"$T/partials.json"
e=$("$HAV_BIN/havctl" echo exposure --device roll-1 --json --count 1 --timeout 5)
"$PYTHON" - "$T/partials.json" "$d1" "$d2" "$(jget "$e" 'o["exposure_time_s"]')" <<'PY' ||
	fail "partials across the rollover: $(cat "$T/partials.json")"
import json, sys
ps = [json.loads(l) for l in open(sys.argv[1])]
d1, d2 = sys.argv[2], sys.argv[3]
assert not [p for p in ps if p["day"] == d1], "yesterday's partial still delivered"
night = [p for p in ps if p["day"] == d2 and p["operator_id"] == "night"]
assert night, "no partial of the new day for the assigned operator"
# the new day's partial counts the new day only: never more than the new day's dose so far
assert night[-1]["trigger_time_s"] <= float(sys.argv[4]) + 0.2, (night[-1], sys.argv[4])
PY
grep -q "day rollover: [0-9]* partial exposures\? of the day before closed" "$T/havd.log" ||
	fail "no rollover line for the partials"
stop_havd
# the restart (same day) continues the new day's dose, not the old one
start_havd --sim --device-id roll-1
for _ in $(seq 40); do grep -q "roll-1: restored today's dose" "$T/havd.log" && break; sleep 0.05; done
z=$("$HAV_BIN/havctl" echo exposure --device roll-1 --json --count 1 --timeout 5)
echo "after restart: day $(jget "$z" 'o["day"]'), $(jget "$z" 'o["exposure_time_s"]') s"
[ "$(jget "$z" 'o["day"]')" = "$d2" ] || fail "restart day"
# the new day's dose at the stop plus the little the restart ran: not the old day's on top
"$PYTHON" -c 'import sys; sys.exit(0 if float(sys.argv[1]) < float(sys.argv[2]) + 3 else 1)' \
	"$(jget "$z" 'o["exposure_time_s"]')" "$(jget "$e" 'o["exposure_time_s"]')" ||
	fail "old day's dose came back"
stop_havd
echo ok
