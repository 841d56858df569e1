#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havd on its simulation: publishes exposure/setpoint/status; commands; usage and config errors.
. "$(dirname "$0")/havd_common.bash"

"$HAV_BIN/havd" --help | grep -q -- "--state-dir" || fail "--help"
rc=0; "$HAV_BIN/havd" --bogus 2>"$T/err" || rc=$?
[ "$rc" = 2 ] || fail "bad option exit $rc"
printf '[daemon]\nlog_level = info\n[rt]\nperiod_ms = 500\n' >"$T/bad.conf"
rc=0; "$HAV_BIN/havd" --config "$T/bad.conf" 2>"$T/err" || rc=$?
[ "$rc" = 2 ] || fail "bad config exit $rc"
grep -q "$T/bad.conf:4: period_ms: 500 is out of range" "$T/err" || fail "config message: $(cat "$T/err")"
rc=0; HAV_CONFIG="$T/bad.conf" "$HAV_BIN/havd" --check-config 2>/dev/null || rc=$?
[ "$rc" = 2 ] || fail "HAV_CONFIG not honoured"
rc=0; "$HAV_BIN/havctl" echo nothing 2>/dev/null || rc=$?
[ "$rc" = 2 ] || fail "havctl bad topic exit $rc"

cat >"$T/havd.conf" <<CONF
[daemon]
device_id = simdrill
log_level = info
[sim]
amplitude = 30
[absorber]
mode = adaptive
pressure_pa = 150000
CONF
start_havd --config "$T/havd.conf" --sim
lines=$("$HAV_BIN/havctl" echo exposure --device simdrill --json --count 5 --timeout 10) || fail "no exposure"
last=$(tail -n 1 <<<"$lines")
echo "exposure: $last"
"$PYTHON" -c 'import json,sys,math; o=json.loads(sys.argv[1]); sys.exit(0 if o["ahv"]>1 and math.isfinite(o["a8"]) and o["exposure_time_s"]>0 else 1)' "$last" || fail "implausible exposure"
st=$("$HAV_BIN/havctl" status --json --timeout 5) || fail "no status"
echo "status: $st"
[ "$(jget "$st" 'o["source"]')" = "sim:twin" ] || fail "source"
[ "$(jget "$st" 'o["device_id"]')" = "simdrill" ] || fail "status device"
sp=$("$HAV_BIN/havctl" echo setpoint --device simdrill --json --count 1 --timeout 5) || fail "no setpoint"
# adaptive: the set-point's mode is the tuner's state (havd_tuner.sh follows it to tracking)
case "$(jget "$sp" 'o["mode"]')" in idle|switched_off|hold|tracking) ;; *) fail "initial mode: $sp" ;; esac
# the tracker locks on the twin's percussion frequency (drills run at 25-60 Hz)
sleep 1.5
sp=$("$HAV_BIN/havctl" echo setpoint --device simdrill --json --count 1 --timeout 5)
echo "setpoint: $sp"
"$PYTHON" -c 'import json,sys; o=json.loads(sys.argv[1]); f=o["f_op_hz"]; sys.exit(0 if f is not None and 20 < f < 70 else 1)' "$sp" || fail "no f_op from the tracker: $sp"
"$HAV_BIN/havctl" --device simdrill set pressure 500 || fail "set pressure"
sleep 0.3
sp=$("$HAV_BIN/havctl" echo setpoint --device simdrill --json --count 1 --timeout 5)
echo "setpoint: $sp"
[ "$(jget "$sp" 'o["mode"]')" = manual ] || fail "mode after set pressure: $sp"
close_to "$(jget "$sp" 'o["pressure_pa"]')" 500 0 || fail "pressure: $sp"
# the twin's measured body->handle transmissibility at f_op is published (0 < |T| < 10)
sleep 1
sp=$("$HAV_BIN/havctl" echo setpoint --device simdrill --json --count 1 --timeout 5)
"$PYTHON" -c 'import json,sys; t=json.loads(sys.argv[1])["transmissibility"]; sys.exit(0 if t is not None and 0 < t < 10 else 1)' "$sp" || fail "transmissibility: $sp"
"$HAV_BIN/havctl" --device simdrill set mode passive || fail "set mode"
sleep 0.3
sp=$("$HAV_BIN/havctl" echo setpoint --device simdrill --json --count 1 --timeout 5)
[ "$(jget "$sp" 'o["mode"]')" = passive ] || fail "mode: $sp"
sleep 1
before=$("$HAV_BIN/havctl" echo exposure --device simdrill --json --count 1 --timeout 5)
"$HAV_BIN/havctl" --device simdrill reset-exposure || fail "reset-exposure"
sleep 0.5
after=$("$HAV_BIN/havctl" echo exposure --device simdrill --json --count 1 --timeout 5)
echo "before reset: $(jget "$before" 'o["exposure_time_s"]') s, after: $(jget "$after" 'o["exposure_time_s"]') s"
"$PYTHON" -c 'import json,sys; a=json.loads(sys.argv[1]); b=json.loads(sys.argv[2]); sys.exit(0 if b["exposure_time_s"] < 1.0 < a["exposure_time_s"] else 1)' "$before" "$after" || fail "reset did not reset"
# the latest-state block: magic, first entry = this device (layout of hav_state_abi.h)
"$PYTHON" - "$HAV_RUNTIME_DIR/state.shm" <<'PY' || fail "latest-state block"
import struct, sys
d = open(sys.argv[1], "rb").read()
magic, ver, esize, n, used = struct.unpack_from("<QIIII", d, 0)
assert magic == 0x3130415453564148 and ver == 1 and used >= 1, (hex(magic), ver, used)
seq, inuse = struct.unpack_from("<II", d, 64)
dev = d[72:136].split(b"\0")[0].decode()
ahv, = struct.unpack_from("<d", d, 72 + 64 + 8 + 24)
print("state.shm: entry 0 = %s seq %d ahv %.3f" % (dev, seq, ahv))
assert dev == "simdrill" and inuse == 1 and ahv > 1
PY
# one-third-octave bands 6.3..1250 Hz once the first Welch segment (~3.3 s) is in
sx=$("$HAV_BIN/havctl" echo spectrum --device simdrill --json --count 2 --timeout 5 | tail -n 1)
"$PYTHON" -c 'import json,sys; o=json.loads(sys.argv[1]); b=o["bands"]; sys.exit(0 if len(b) == 24 and b[0]["fc_hz"] == 6.3 and all(x["weighted"] >= 0 for x in b) else 1)' "$sx" || fail "spectrum: $sx"
kill -HUP "$DPID"; sleep 0.3
grep -q "SIGHUP: reloaded" "$T/havd.log" || fail "no reload"
kill -0 "$DPID" || fail "died on SIGHUP"
stop_havd
grep -q "dose journal flushed" "$T/havd.log" || fail "no flush line"
echo ok
