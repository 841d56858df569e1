#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havfleet over loopback DDS: people's days from partials of several tools equal ISO 5349-1's
# eq. 3 on the same values; two instances (one started late, one killed with -9 and restarted)
# publish the same days and alerts; each threshold alert is raised once; an acknowledgement
# reaches every instance; bad options and config exit 2 with one line.
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=flt_
FF=$PWD/$BUILD/tests/fleetfeed
FLEET=$HAV_BIN/havfleet

# --- usage and config errors: exit 2, one line naming the file, line and key ---
expect2() { # expect2 WHAT PATTERN ARGS...
	local what=$1 pat=$2 rc=0
	shift 2
	"$FLEET" "$@" >"$T/out" 2>"$T/err" || rc=$?
	[ "$rc" = 2 ] || fail "$what: exit $rc, expected 2"
	[ "$(wc -l <"$T/err")" = 1 ] || fail "$what: not one line: $(cat "$T/err")"
	grep -q -- "$pat" "$T/err" || fail "$what: \"$pat\" not in: $(cat "$T/err")"
}
expect2 "unknown option" "bogus" --bogus
expect2 "bad prefix" "prefix" --prefix 'a b'
expect2 "bad duration" "duration" --duration -1
printf '[fleet]\nkeep_days = 3\napproach_fraction = 2\n' >"$T/bad.conf"
expect2 "out of range" "bad.conf:3: approach_fraction" --config "$T/bad.conf"
printf '[fleet]\nkeep_dayz = 3\n' >"$T/bad2.conf"
expect2 "unknown key" "bad2.conf:2: .*keep_dayz.*unknown key" --config "$T/bad2.conf"
printf 'junk\n' >"$T/bad3.conf"
expect2 "not INI" "bad3.conf:1: not an INI line" --config "$T/bad3.conf"
expect2 "missing file" "nope.conf: cannot open" --config "$T/nope.conf"
# a line longer than the INI reader takes is refused, not read cut (common/inifile.c)
"$PYTHON" -c 'print("[fleet]\nkeep_days = " + "1" * 300)' >"$T/long.conf"
expect2 "long line" "long.conf:2: line longer than 198 characters" --config "$T/long.conf"
# --check-config: the config's values, and every key is in havfleet.conf(5)
printf '[fleet]\napproach_fraction = 0.7\n[dds]\ntopic_prefix = site1_\n' >"$T/ok.conf"
"$FLEET" --config "$T/ok.conf" --check-config >"$T/keys" || fail "--check-config"
grep -qx 'fleet.approach_fraction = 0.7' "$T/keys" || fail "approach_fraction: $(cat "$T/keys")"
grep -qx 'dds.topic_prefix = site1_' "$T/keys" || fail "topic_prefix: $(cat "$T/keys")"
[ "$(wc -l <"$T/keys")" -ge 8 ] || fail "--check-config lists $(wc -l <"$T/keys") keys"
while read -r k _ v; do
	key=${k#*.}
	grep -q "^\.B ${key//_/\\\\_}\$\|^\.B $key\$" man/havfleet.conf.5 ||
		fail "havfleet.conf(5) does not document $k"
done < <("$FLEET" --check-config)

# --- the join ---
# op-1: 4 m/s^2 on drill-a for 2 h, then 6 m/s^2 on drill-b for up to 1 h (crosses the EAV);
# op-2: 3 m/s^2 on drill-a for 20 min; time nobody held drill-b.
"$FF" listen operator 30 >"$T/ops.json" 2>"$T/lo.log" &
LO=$!
"$FF" listen alert 30 >"$T/alerts.json" 2>"$T/la.log" &
LA=$!
"$FLEET" --duration 30 2>"$T/fleetA.log" &
FA=$!
sleep 1
{
	echo "drill-a op-1 2026-12-17 4.0 3600 0 0 1"
	echo "sleep 0.3"
	echo "drill-a op-1 2026-12-17 4.0 7200 0 0 0"
	echo "drill-a op-2 2026-12-17 3.0 1200 0 0 1"
	# below the held one (a partial never goes back: forged, replayed): refused, an ALERT
	# line; the latest sample is the right one again for the instances that join later
	echo "sleep 0.3"
	echo "drill-a op-2 2026-12-17 3.0 300 0 0 1"
	echo "sleep 0.3"
	echo "drill-a op-2 2026-12-17 3.0 1200 0 0 1"
	echo "drill-b unassigned 2026-12-17 5.0 600 0 0 0"
	# a day far in the future (a wrong clock, a forged sample): refused, one line
	echo "drill-z op-9 2099-01-01 4.0 600 0 0 1"
	for m in 10 20 30 40 50 60; do
		echo "sleep 0.2"
		echo "drill-b op-1 2026-12-17 6.0 $((m * 60)) 0 0 1"
	done
} | "$FF" pub 25 2>"$T/pub.log" &
PUB=$!
sleep 3
# B starts late: it sees only the latest partials (transient-local)
"$FLEET" --duration 25 2>"$T/fleetB.log" &
FB=$!
sleep 2
"$FF" ack eav/op-1/2026-12-17 supervisor-7 || fail "ack"
sleep 1
kill -9 "$FA"
wait "$FA" 2>/dev/null || true
"$FLEET" --duration 20 2>"$T/fleetA2.log" &
FA2=$!
sleep 4
kill -TERM "$FB" "$FA2"
wait "$FB" || fail "havfleet B exit $?"
wait "$FA2" || fail "havfleet A (restarted) exit $?"
kill "$LO" "$LA" "$PUB" 2>/dev/null || true
wait 2>/dev/null || true
grep -q "partial drill-z/op-9/2099-01-01 refused: its day is after tomorrow" "$T/fleetA.log" ||
	fail "a partial of 2099 was not refused: $(cat "$T/fleetA.log")"
grep -q '"operator_id": *"op-9"' "$T/ops.json" && fail "a partial of 2099 made a person's day"
grep -q "ALERT partial drill-a/op-2/2026-12-17 refused: its trigger time or A(8) is below the one held" \
	"$T/fleetA.log" || fail "a partial below the held one was not refused: $(cat "$T/fleetA.log")"

"$PYTHON" - "$T/ops.json" "$T/alerts.json" <<'PY' || fail "the join (logs: $(tail -n 5 "$T"/fleet*.log))"
import json, math, sys
T0 = 28800.0
ops = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
als = [json.loads(l) for l in open(sys.argv[2]) if l.strip()]
def a8(ahv, t): return ahv * math.sqrt(t / T0)
want = {"op-1": math.sqrt(a8(4, 7200)**2 + a8(6, 3600)**2), "op-2": a8(3, 1200)}
final = {}
for o in ops:
    final[(o["writer"], o["operator_id"])] = o
writers = sorted({w for w, _ in final})
assert len(writers) == 3, f"expected 3 havfleet writers (A, B, A restarted), saw {writers}"
assert not any(o["operator_id"] == "unassigned" for o in ops), "unassigned time made a person"
for (w, op), o in final.items():
    # ISO 5349-1 eq. 3 on the same values: rounding only
    assert abs(o["a8"] - want[op]) <= 1e-12 * want[op], (w, op, o["a8"], want[op])
    pts = 100 * (want[op] / 2.5) ** 2
    assert abs(o["points"] - pts) <= 1e-9 * pts, (w, op, o["points"], pts)
    assert o["status"] == ("above_eav" if want[op] >= 2.5 else "below_eav"), o
for op in want:
    for w in writers:
        assert (w, op) in final, f"writer {w} never published {op}"
o1 = final[(writers[0], "op-1")]
assert [t["device_id"] for t in o1["tools"]] == ["drill-a", "drill-b"], o1["tools"]
# op-1 holds drill-b at 6 m/s^2: ELV in 8 h (25 - A8^2) / 36
tl = T0 * (25 - want["op-1"]**2) / 36
assert abs(o1["time_to_elv_s"] - tl) <= 1e-9 * tl, (o1["time_to_elv_s"], tl)
# alerts: the final state of each alert is the same for every writer that published it
last = {}
for a in als:
    last[(a["writer"], a["alert_id"])] = a
ids = sorted({i for _, i in last})
assert ids == ["approaching_eav/op-1/2026-12-17", "eav/op-1/2026-12-17"], ids
for i in ids:
    states = {w: (a["state"], a["raised_ns"], a["ack_by"], a["value"]) for (w, j), a in last.items() if j == i}
    assert len(set(states.values())) == 1, (i, states)
    assert len(states) == 3, (i, states)
eav = [a for a in als if a["alert_id"] == "eav/op-1/2026-12-17"]
# raised once: a threshold alert is never cleared, and every writer ends on the earliest raise
# any of them saw (a late or restarted instance adopts it)
assert not any(a["state"] == "cleared" for a in als if not a["alert_id"].startswith(("fault", "excluded", "overload"))), "a threshold alert was cleared"
earliest = min(a["raised_ns"] for a in eav)
assert all(a["raised_ns"] == earliest for (w, j), a in last.items() if j == eav[0]["alert_id"]), "writers end on different raise times"
awriters = sorted({w for w, _ in last})
assert len(awriters) == 3, f"expected 3 alert writers, saw {awriters}"
fin = last[(awriters[0], "eav/op-1/2026-12-17")]
assert fin["state"] == "acknowledged" and fin["ack_by"] == "supervisor-7", fin
assert fin["value"] >= 2.5
print("people's days:", {k: round(v, 6) for k, v in want.items()}, "writers:", len(writers),
      "alerts:", ids)
PY
grep -q "alert eav/op-1/2026-12-17 raised" "$T/fleetA.log" || fail "A did not raise the EAV alert"
echo "havfleet: ok"
