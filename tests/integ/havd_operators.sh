#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Operator sessions end to end: recordings streamed into a real havd by havreplay --operator
# (shared memory) give partial exposures per (device, operator, day) equal to the offline
# report of the same files (1e-6), havfleet joins them into each person's day (ISO 5349-1
# eq. 3), havctl assign overrides the producer's operator until release, the partials survive
# kill -9, a hostile sessions.state is set aside, and bad ids exit 2 with one line.
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=ops_
R=$HAV_BIN/havreplay
CTL=$HAV_BIN/havctl

expect2() { # expect2 WHAT PATTERN CMD...
	local what=$1 pat=$2 rc=0
	shift 2
	"$@" >"$T/out" 2>"$T/err" || rc=$?
	[ "$rc" = 2 ] || fail "$what: exit $rc, expected 2 ($(cat "$T/err"))"
	[ "$(wc -l <"$T/err")" = 1 ] || fail "$what: not one line: $(cat "$T/err")"
	grep -q -- "$pat" "$T/err" || fail "$what: \"$pat\" not in: $(cat "$T/err")"
}
expect2 "bad --operator" 'operator: "a b" is not' "$R" --to-daemon --operator 'a b' x.wav
expect2 "reserved --operator" 'not "unassigned"' "$R" --to-daemon --operator unassigned x.wav
expect2 "--operator alone" "needs --to-daemon" "$R" --operator alice x.wav
expect2 "assign bad operator" 'OPERATOR "x\\ny"' "$CTL" assign rig-3 $'x\ny'
expect2 "assign bad device" 'DEVICE "r/3"' "$CTL" assign r/3 alice
expect2 "assign no operator" "expected DEVICE OPERATOR" "$CTL" assign rig-3
expect2 "release extra" "expected DEVICE" "$CTL" release rig-3 bob
# files, not <(...): havd reads a regular file only (a pipe is refused, havd_config.sh)
printf '[operators]\ndeclared = rig-3\n' >"$T/declared.conf"
expect2 "bad declared" "declared: entry 1" "$HAV_BIN/havd" --check-config \
	--config "$T/declared.conf"
printf '[operators]\nmodels = rig-3=A|B\n' >"$T/models.conf"
expect2 "bad model" "models: entry 1: \"A|B\" is not 1..63 chars of" "$HAV_BIN/havd" \
	--check-config --config "$T/models.conf"

"$HAV_BIN/havsim" run --scenario steady --seed 4 --duration 8 --out "$T/a.wav" >/dev/null
"$HAV_BIN/havsim" run --scenario steady --seed 5 --duration 6 --out "$T/b.wav" >/dev/null
off_a=$("$R" --json "$T/a.wav") || fail "offline a"
off_b=$("$R" --json "$T/b.wav") || fail "offline b"

printf '[daemon]\nsim = off\n[operators]\ntrigger = always\ndeclared = rig-3=10\nmodels = rig-3 = Atlas Copco RH 572E, rig-4=TE 1000 (AVR)\n' >"$T/havd.conf"
start_havd --config "$T/havd.conf"
printf '[dds]\ntopic_prefix = ops_\n' >"$T/fleet.conf"
"$HAV_BIN/havfleet" --config "$T/fleet.conf" --duration 120 2>"$T/fleet.log" &
FP=$!

stream() { # stream FILE DEVICE [OPERATOR]
	"$R" --to-daemon --device-id "$2" ${3:+--operator "$3"} --speed 0 "$1" >/dev/null \
		2>>"$T/stream.log" || fail "stream $2 failed: $(tail -2 "$T/stream.log")"
}
# alice uses rig-3 then rig-4; bob uses rig-5; nobody named on rig-7
stream "$T/a.wav" rig-3 alice
stream "$T/b.wav" rig-4 alice
stream "$T/b.wav" rig-5 bob
stream "$T/a.wav" rig-7

partial() { # partial DEVICE OPERATOR: the device's latest partial of that operator
	local line
	for _ in $(seq 40); do
		line=$("$CTL" echo partial --device "$1" --json --timeout 1 |
			"$PYTHON" -c 'import json,sys
for l in sys.stdin:
    o=json.loads(l)
    if o["operator_id"]==sys.argv[1]: last=l.strip()
print(last) if "last" in dir() else None' "$2")
		[ -n "$line" ] && { echo "$line"; return 0; }
		sleep 0.25
	done
	fail "no partial of $1 held by $2"
}
pa=$(partial rig-3 alice)
echo "partial: $pa"
# the partial over the whole recording (trigger always) is the offline report's exposure
for k in ahv; do
	close_to "$(jget "$pa" "o['$k']")" "$(jget "$off_a" "o['$k']")" 1e-6 ||
		fail "rig-3 partial $k $(jget "$pa" "o['$k']") != offline $(jget "$off_a" "o['$k']")"
done
close_to "$(jget "$pa" 'o["trigger_time_s"]')" 8.0 1e-9 || fail "trigger time"
[ "$(jget "$pa" 'o["trigger"]')" = always ] || fail "trigger name"
close_to "$(jget "$pa" 'o["declared_ahv"]')" 10 0 || fail "declared_ahv"
close_to "$(jget "$pa" 'o["declared_a8"]')" "$("$PYTHON" -c 'print(10*(8/28800)**0.5)')" 1e-8 ||
	fail "declared_a8"
[ "$(jget "$pa" 'o["active"]')" = False ] || fail "rig-3 still active after its stream ended"
# the tool's model from [operators] models; the stream named no sensor (havreplay); the
# trigger time split over the absorber's modes (the recording has body axes: the tuner ran)
[ "$(jget "$pa" 'o["tool_model"]')" = "Atlas Copco RH 572E" ] || fail "rig-3 tool_model"
[ "$(jget "$pa" 'o["sensor_model"]')" = "" ] || fail "rig-3 sensor_model"
[ "$(jget "$pa" 'o["mounting"]')" = unknown ] || fail "rig-3 mounting"
[ "$(jget "$pa" 'o["sensitivity_mv"]["x"]')" = None ] || fail "rig-3 sensitivity"
"$PYTHON" - "$pa" <<'PY' || fail "rig-3 mode_s: $pa"
import json, sys
o = json.loads(sys.argv[1]); m = o["mode_s"]
assert list(m) == ["none", "off", "passive", "manual", "idle", "switched_off", "tracking",
                   "hold", "fault"], m
assert abs(sum(m.values()) - (o["trigger_time_s"] + o["excluded_s"])) < 1e-9, m
assert m["none"] == 0 and m["switched_off"] + m["tracking"] + m["hold"] + m["idle"] > 0, m
print("rig-3 modes:", {k: v for k, v in m.items() if v})
PY
pb=$(partial rig-4 alice)
close_to "$(jget "$pb" 'o["ahv"]')" "$(jget "$off_b" 'o["ahv"]')" 1e-6 || fail "rig-4 ahv"
[ "$(jget "$(partial rig-7 unassigned)" 'o["operator_id"]')" = unassigned ] || fail "rig-7"
[ "$(jget "$(partial rig-5 bob)" 'o["declared_ahv"]')" = None ] || fail "undeclared not null"
[ "$(jget "$pb" 'o["tool_model"]')" = "TE 1000 (AVR)" ] || fail "rig-4 tool_model"
[ "$(jget "$(partial rig-5 bob)" 'o["tool_model"]')" = "" ] || fail "rig-5 has no model"

# alice's day: sqrt(A_3(8)^2 + A_4(8)^2), points add; bob's from rig-5 alone
want=$("$PYTHON" -c 'import json,sys,math
a=json.loads(sys.argv[1]); b=json.loads(sys.argv[2])
a3=a["ahv"]*math.sqrt(8/28800); a4=b["ahv"]*math.sqrt(6/28800)
print(math.sqrt(a3*a3+a4*a4), 100*(a3/2.5)**2+100*(a4/2.5)**2)' "$off_a" "$off_b")
for _ in $(seq 40); do
	"$CTL" operators --json --timeout 1 >"$T/ops.json"
	grep -q '"alice"' "$T/ops.json" && grep -q '"bob"' "$T/ops.json" && break
	sleep 0.25
done
alice=$(grep '"operator_id": *"alice"' "$T/ops.json") || fail "alice not in operators: $(cat "$T/ops.json")"
echo "alice: $alice"
close_to "$(jget "$alice" 'o["a8"]')" "${want% *}" 1e-6 || fail "alice's A(8) is not eq. 3's ${want% *}"
close_to "$(jget "$alice" 'o["points"]')" "${want#* }" 1e-6 || fail "alice's points"
[ "$(jget "$alice" 'sorted(t["device_id"] for t in o["tools"])')" = "['rig-3', 'rig-4']" ] ||
	fail "alice's tools"
grep '"operator_id": *"unassigned"' "$T/ops.json" && fail "time nobody held counted as a person"
"$CTL" operators --timeout 1 | grep -q '^alice .*tools rig-3,rig-4\|^alice .*tools rig-4,rig-3' ||
	fail "operators text: $("$CTL" operators --timeout 1)"

# a command assignment overrides the producer's operator until release
out=$("$CTL" assign rig-6 carol) || fail "assign: $out"
echo "$out" | grep -q "not publishing" || fail "assign of a silent device: $out"
# havctl has the command acknowledged by havd's reader; havd applies it at its next publisher
# tick, and a silent device shows no effect to wait for: the stream starts once havd has said so
logged() { # logged PATTERN: within 10 s in havd's log
	for _ in $(seq 100); do grep -q "$1" "$T/havd.log" && return 0; sleep 0.1; done
	fail "not in havd's log within 10 s: $1"
}
logged 'device rig-6 assigned to operator carol (from "'
stream "$T/b.wav" rig-6 dave
pc=$(partial rig-6 carol)
close_to "$(jget "$pc" 'o["trigger_time_s"]')" 6.0 1e-9 || fail "carol's time on rig-6"
"$CTL" echo partial --device rig-6 --json --timeout 1 | grep -q '"dave"' &&
	fail "the producer's operator counted despite the assignment"
"$CTL" release rig-6 | grep -q "released" || fail "release"
logged 'device rig-6 released (from "'
stream "$T/b.wav" rig-6 dave
partial rig-6 dave >/dev/null

# kill -9: the partials come back from sessions.state, the same values
sleep 1.5 # one flush interval
kill -9 "$DPID"
wait "$DPID" 2>/dev/null || true
before=$pa
start_havd --config "$T/havd.conf"
after=$(partial rig-3 alice)
for k in ahv a8 trigger_time_s points; do
	[ "$(jget "$before" "o['$k']")" = "$(jget "$after" "o['$k']")" ] ||
		fail "after kill -9: $k $(jget "$before" "o['$k']") -> $(jget "$after" "o['$k']")"
done
stop_havd

# a tampered state file: set aside with a warning, havd runs, the device doses untouched
"$PYTHON" - "$HAV_STATE_DIR/sessions.state" <<'PY'
import sys
p = sys.argv[1]
b = bytearray(open(p, "rb").read())
b[-9] ^= 0xff
open(p, "wb").write(b)
PY
start_havd --config "$T/havd.conf"
sleep 0.5
grep -q "sessions.state: CRC mismatch (torn or altered): set aside as sessions.state.bad" \
	"$T/havd.log" || fail "tampered sessions.state not reported"
[ -f "$HAV_STATE_DIR/sessions.state.bad" ] || fail "not set aside"
# the device's dose (the journal) continues: 8 s before, 8 s now; the person's partial starts
# over, the tampered one not trusted
stream "$T/a.wav" rig-3 alice
x=$("$CTL" echo exposure --device rig-3 --json --count 1 --timeout 5) || fail "no rig-3 dose"
close_to "$(jget "$x" 'o["exposure_time_s"]')" 16.0 1e-6 || fail "rig-3 dose not continued"
close_to "$(jget "$(partial rig-3 alice)" 'o["trigger_time_s"]')" 8.0 1e-9 ||
	fail "a tampered partial was trusted"
stop_havd
kill "$FP" 2>/dev/null || true
wait "$FP" 2>/dev/null || true
echo "ok"
