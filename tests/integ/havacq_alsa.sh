#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havacq's ALSA backend through alsa-lib itself: the test's ALSA configuration (the system's
# alsa.conf plus its own file, ALSA_CONFIG_PATH) defines a capture PCM that is alsa-lib's file
# plugin reading a prepared raw file (infile) over the havtick PCM (tests/integ/alsa_havtick.c,
# paced like a sound card, overrunning like one). A real havd receives the stream:
# - its dose of the device equals havreplay's of the same samples (1e-6 relative);
# - a stalled reader (SIGSTOP past the buffer) is a real xrun: counted, one log line, the next
#   frame GAP, streaming goes on;
# - a PCM that does not exist exits 1 with one clear line; a bad option exits 2;
# - --check-calibration reads a 159.2 Hz exciter through the same PCM.
. "$(dirname "$0")/havd_common.bash"
A="$HAV_BIN/havacq"
TICK=$PWD/$BUILD/tests/alsa/libasound_module_pcm_havtick.so
[ -f "$TICK" ] || fail "$TICK not built (make)"
SYS=/usr/share/alsa/alsa.conf
[ -f "$SYS" ] || { echo "SKIP: no $SYS (alsa-lib's configuration)"; exit 77; }

# 3 s of three sines (S32_LE, 3 channels, 48 kHz) then 1 s of silence, in which the Wh
# filters ring down; the same samples as a WAV for havreplay. $1 = file stem, $2 = exciter
# gain (0: the vibration), $3 = seconds.
gen() {
	"$PYTHON" - "$T/$1" "$2" "$3" <<'PY'
import array, math, sys, wave
stem, gain, secs = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
fs = 48000
a = array.array('i')
for i in range(int(fs * secs)):
    t = i / fs
    if gain > 0:  # a reference exciter on z: 159.2 Hz, 10 m/s^2 r.m.s. x gain at scale 50
        v = (0.0, 0.0, gain * 10 * math.sqrt(2) / 50 * math.sin(2 * math.pi * 159.2 * t))
    elif t < secs - 1:
        v = (0.3 * math.sin(2 * math.pi * 80 * t), 0.2 * math.sin(2 * math.pi * 125 * t),
             0.1 * math.sin(2 * math.pi * 31.5 * t) + 0.05 * math.sin(2 * math.pi * 400 * t))
    else:
        v = (0.0, 0.0, 0.0)
    a.extend(int(round(x * 2147483647)) for x in v)
raw = a.tobytes()
open(stem + ".raw", "wb").write(raw)
w = wave.open(stem + ".wav", "wb")
w.setnchannels(3); w.setsampwidth(4); w.setframerate(fs); w.writeframes(raw); w.close()
PY
}
gen vib 0 4
gen cal 1.03 8
gen cal12 1.12 4

cat >"$T/asound.conf" <<EOF
pcm_type.havtick { lib "$TICK" }
pcm.vib { type file slave.pcm { type havtick } file "/dev/null" infile "$T/vib.raw" format raw }
pcm.cal { type file slave.pcm { type havtick } file "/dev/null" infile "$T/cal.raw" format raw }
pcm.cal12 { type file slave.pcm { type havtick } file "/dev/null" infile "$T/cal12.raw" format raw }
EOF
export ALSA_CONFIG_PATH=$SYS:$T/asound.conf

start_havd
# the dose: the 4 s of the file and a little silence after it
"$A" --device-id acq-a --pcm vib --scale 50 --json >"$T/a.json" 2>"$T/a.log" &
AP=$!
sleep 5
kill -TERM "$AP"
wait "$AP" || fail "havacq exited $? on SIGTERM: $(cat "$T/a.log")"
out=$(cat "$T/a.json")
echo "havacq: $out"
grep -q 'attached to havd' "$T/a.log" || fail "no attach line: $(cat "$T/a.log")"
[ "$(jget "$out" 'o["exit"]')" = 0 ] || fail "exit field"
[ "$(jget "$out" 'o["overruns"]')" = 0 ] || fail "overruns in a steady capture: $(cat "$T/a.log")"
[ "$(jget "$out" 'o["dropped"]')" = 0 ] || fail "frames dropped"
frames=$(jget "$out" 'o["frames"]')
[ "$frames" -ge 192000 ] || fail "only $frames frames of the file's 192000"
# paced like a sound card: 5 s of capture is about 5 s of frames (start-up aside)
close_to "$frames" 240000 0.1 || fail "$frames frames in 5 s at 48 kHz"
live=$("$HAV_BIN/havctl" echo exposure --device acq-a --json --count 1 --timeout 5) ||
	fail "no exposure sample for acq-a"
offline=$("$HAV_BIN/havreplay" --json --scale 50 --range 50 "$T/vib.wav") || fail "havreplay failed"
echo "havd:      $live"
echo "havreplay: $offline"
# the dose: the same r.m.s. per axis over the same counted time (havd's stream ran on past
# the file in silence, which both exclude as underload with the same declared range)
for k in "['ahw']['x']" "['ahw']['y']" "['ahw']['z']" "['ahv']"; do
	a=$(jget "$live" "o$k") b=$(jget "$offline" "o$k")
	close_to "$a" "$b" 1e-6 || fail "$k: havd $a, havreplay $b (more than 1e-6 apart)"
done
close_to "$(jget "$live" 'o["exposure_time_s"]')" "$(jget "$offline" 'o["included_s"]')" 1e-9 ||
	fail "counted time: havd $(jget "$live" 'o["exposure_time_s"]') s, havreplay $(jget "$offline" 'o["included_s"]') s"

# the handle sensor from [sensor] and the [alsa] sensitivities (V per m/s^2) of the channels
# mapped to x, y, z reaches havd's attach line, in mV per m/s^2 (x,z,y: y's is the third)
cat >"$T/sensor.conf" <<EOF
[device]
id = acq-n
channels = x,z,y
[alsa]
pcm = vib
full_scale_v = 0.5
sensitivity = 0.0102, 0.0098, 0.01
[sensor]
model = PCB 356A45
mounting = adaptor
EOF
"$A" --config "$T/sensor.conf" >/dev/null 2>"$T/n.log" &
NP=$!
for _ in $(seq 40); do grep -q 'attached: device acq-n' "$T/havd.log" && break; sleep 0.1; done
kill -TERM "$NP"
wait "$NP" || fail "havacq exited $? on SIGTERM: $(cat "$T/n.log")"
grep -q 'attached: device acq-n, .*, sensor PCB 356A45 (10.2/10/9.8 mV per m/s^2, mounting adaptor)' \
	"$T/havd.log" || fail "havd's attach line names no sensor: $(grep 'device acq-n' "$T/havd.log")"
grep -q 'sensor PCB 356A45, mounting adaptor' "$T/n.log" || fail "havacq's attach line: $(cat "$T/n.log")"
# a hostile [sensor] model: exit 2, one line naming the file, the line and the key
printf '[device]\nid = acq-n\n[alsa]\nscale = 50\n[sensor]\nmodel = x"; rm -rf\n' >"$T/bads.conf"
set +e
"$A" --config "$T/bads.conf" >/dev/null 2>"$T/bads.log"; rc=$?
set -e
[ "$rc" = 2 ] && [ "$(wc -l <"$T/bads.log")" = 1 ] &&
	grep -q 'bads.conf:6: \[sensor\] model: ' "$T/bads.log" || fail "bad model: exit $rc: $(cat "$T/bads.log")"

# an xrun: the reader stopped for 1.5 s, three times the 0.5 s buffer
"$A" --device-id acq-x --pcm vib --scale 50 --json >"$T/x.json" 2>"$T/x.log" &
XP=$!
sleep 1
kill -STOP "$XP"
sleep 1.5
kill -CONT "$XP"
sleep 1
kill -TERM "$XP"
wait "$XP" || fail "havacq exited $? after an xrun: $(cat "$T/x.log")"
out=$(cat "$T/x.json")
echo "xrun: $out"
[ "$(jget "$out" 'o["overruns"]')" -ge 1 ] || fail "no xrun counted: $(cat "$T/x.log")"
[ "$(jget "$out" 'o["gaps"]')" -ge 1 ] || fail "no frame marked GAP"
[ "$(grep -c 'overrun (xrun) after' "$T/x.log")" = "$(jget "$out" 'o["overruns"]')" ] ||
	fail "not one log line per xrun: $(cat "$T/x.log")"
# capture went on after the xrun: more than the 1 s before the stall
[ "$(jget "$out" 'o["frames"]')" -gt 60000 ] || fail "the capture did not go on after the xrun"

# the calibration check through the PCM: the exciter read 3 % high passes
cal=$("$A" --device-id acq-c --pcm cal --scale 50 --check-calibration --axis z --seconds 4 \
	--state-dir "$T/cal" --json 2>"$T/c.log") || fail "calibration check failed: $(cat "$T/c.log") $cal"
echo "$cal"
j=$(tail -n 1 <<<"$cal")
close_to "$(jget "$j" 'o["deviation_pct"]')" 3.0 0.01 || fail "deviation $(jget "$j" 'o["deviation_pct"]') %"
grep -q '"pass":true' "$T/cal/calibration-acq-c.jsonl" || fail "check not recorded"
# 12 % high fails (exit 1) and is recorded as failed too
set +e
"$A" --device-id acq-c --pcm cal12 --scale 50 --check-calibration --axis z --seconds 2 \
	--state-dir "$T/cal" >"$T/c12.out" 2>&1; rc=$?
set -e
[ "$rc" = 1 ] || fail "+12 %: exit $rc (expected 1): $(cat "$T/c12.out")"
grep -q 'deviation +12.00 % .*: FAIL' "$T/c12.out" || fail "+12 %: $(cat "$T/c12.out")"
[ "$(grep -c '"pass":false' "$T/cal/calibration-acq-c.jsonl")" = 1 ] || fail "+12 % not recorded"

# The latest check on record goes out with the stream (hav_producer_attach_cal): havd
# publishes it with the device's exposure and partials, and havfleet raises the device's
# "calibration" alert (+12 % against its 5 % tolerance); a check is required within 24 h, and
# one is on record, so no "calibration_missing". Then a record that cannot be trusted (a
# line of another device appended): one warning, the stream goes out with no check, and
# havfleet raises calibration_missing for that device.
printf '[fleet]\ncalibration_max_age_h = 24\n[store]\nenabled = true\npath = %s\n' "$T/rec.db" \
	>"$T/fleet.conf"
"$HAV_BIN/havfleet" --config "$T/fleet.conf" --duration 90 2>"$T/fleet.log" &
FP=$!
t_check=$(jget "$(tail -n 1 "$T/cal/calibration-acq-c.jsonl")" 'o["unix_s"]')
"$A" --device-id acq-c --pcm vib --scale 50 --state-dir "$T/cal" --sensor-model "PCB 356A45" \
	--mounting stud >/dev/null 2>"$T/cs.log" &
CP=$!
x=$("$HAV_BIN/havctl" echo exposure --device acq-c --json --count 1 --timeout 10) ||
	fail "no exposure of acq-c: $(cat "$T/cs.log")"
close_to "$(jget "$x" 'o["calibration_deviation_pct"]')" 12.0 0.01 ||
	fail "exposure: calibration_deviation_pct $(jget "$x" 'o["calibration_deviation_pct"]')"
[ "$(jget "$x" 'o["calibration_time_s"]')" = "$t_check" ] || fail "exposure: calibration_time_s"
grep -q 'calibration checked .*, deviation +12.00 %' "$T/cs.log" || fail "attach line: $(cat "$T/cs.log")"
grep -q 'attached: device acq-c, .*, calibration checked .* (deviation 12.00 %)' "$T/havd.log" ||
	fail "havd's attach line names no calibration"
alerts() { # alerts: havfleet's alerts as JSON lines, once KIND/DEVICE shows (10 s at most)
	for _ in $(seq 20); do
		"$HAV_BIN/havctl" echo alert --json --timeout 1 >"$T/alerts.json" 2>/dev/null || true
		grep -q "\"alert_id\":\"$1/$2/" "$T/alerts.json" && return 0
		sleep 0.5
	done
	fail "no $1 alert of $2: $(cat "$T/alerts.json") $(cat "$T/fleet.log")"
}
alerts calibration acq-c
a=$(grep '"alert_id":"calibration/acq-c/' "$T/alerts.json")
[ "$(jget "$a" 'o["state"]')" = raised ] || fail "calibration alert not raised: $a"
close_to "$(jget "$a" 'o["value"]')" 12.0 0.01 || fail "alert value: $a"
grep -q '"alert_id":"calibration_missing/acq-c/' "$T/alerts.json" &&
	fail "calibration_missing although a check is on record"
p=$("$HAV_BIN/havctl" echo partial --device acq-c --json --timeout 2 | tail -n 1)
[ "$(jget "$p" 'o["calibration_time_s"]')" = "$t_check" ] || fail "partial: calibration_time_s: $p"
[ "$(jget "$p" 'o["sensor_model"]')" = "PCB 356A45" ] || fail "partial: sensor_model: $p"
[ "$(jget "$p" 'o["mounting"]')" = stud ] || fail "partial: mounting: $p"
kill -TERM "$CP"
wait "$CP" || fail "havacq exited $? on SIGTERM: $(cat "$T/cs.log")"
cp "$T/cal/calibration-acq-c.jsonl" "$T/cal/calibration-acq-d.jsonl"
"$A" --device-id acq-d --pcm vib --scale 50 --state-dir "$T/cal" >/dev/null 2>"$T/cd.log" &
CP=$!
alerts calibration_missing acq-d
grep -q 'calibration record: .*calibration-acq-d.jsonl:2: not a calibration record of acq-d: the stream goes out with no check on record' \
	"$T/cd.log" || fail "untrusted record: $(cat "$T/cd.log")"
grep -q "no calibration check on record" "$T/cd.log" || fail "acq-d attach line: $(cat "$T/cd.log")"
kill -TERM "$CP"
wait "$CP" || fail "havacq exited $? on SIGTERM: $(cat "$T/cd.log")"
kill "$FP" 2>/dev/null || true
wait "$FP" 2>/dev/null || true
# the whole chain in havfleet's record: ALSA -> havacq -> shared memory -> havd -> DDS -> the
# store: the sensor and its mounting (--scale: no sensitivity), the calibration check
h=$("$HAV_BIN/havfleet" history --device acq-c --json --db "$T/rec.db" | tail -n 1) ||
	fail "history of acq-c"
echo "record: $h"
[ "$(jget "$h" 'o["sensor_model"]')" = "PCB 356A45" ] || fail "record: sensor_model: $h"
[ "$(jget "$h" 'o["mounting"]')" = stud ] || fail "record: mounting: $h"
[ "$(jget "$h" 'o["sensitivity_mv"]')" = "[None, None, None]" ] || fail "record: sensitivity: $h"
[ "$(jget "$h" 'o["calib_time_s"]')" = "$t_check" ] || fail "record: calibration: $h"
# havd killed and restarted with no stream: the partial comes back from sessions.state with
# the chain that measured it (not "none until the tool streams again")
kill -9 "$DPID"
wait "$DPID" 2>/dev/null || true
start_havd
p=$("$HAV_BIN/havctl" echo partial --device acq-c --json --timeout 5 | tail -n 1)
[ "$(jget "$p" 'o["sensor_model"]')" = "PCB 356A45" ] && [ "$(jget "$p" 'o["mounting"]')" = stud ] &&
	[ "$(jget "$p" 'o["calibration_time_s"]')" = "$t_check" ] ||
	fail "after a restart the partial lost its instrument chain: $p"

# havd restarted under a streaming havacq: the frames meanwhile are counted as lost, havacq
# reattaches by itself (one line each), marks the next frame GAP, and drains on SIGTERM
"$A" --device-id acq-r --pcm vib --scale 50 --json >"$T/r.json" 2>"$T/r.log" &
RP=$!
sleep 1
stop_havd
sleep 1
start_havd
sleep 1.5
kill -TERM "$RP"
wait "$RP" || fail "havacq exited $? across a havd restart: $(cat "$T/r.log")"
out=$(cat "$T/r.json")
echo "restart: $out"
[ "$(jget "$out" 'o["attaches"]')" = 2 ] || fail "not reattached: $(cat "$T/r.log")"
[ "$(jget "$out" 'o["lost"]')" -gt 0 ] && [ "$(jget "$out" 'o["gaps"]')" -ge 1 ] ||
	fail "frames while havd was away not counted as lost, or no GAP: $out"
grep -q 'attached to havd at .* after retrying' "$T/r.log" || fail "no reattach line: $(cat "$T/r.log")"
grep -q 'producer pid .* (acq-r) detached' "$T/havd.log" || fail "the second havd saw no detach"

# havd stalled (SIGSTOP) for 4 s, longer than the 131072-frame ring holds at 48 kHz: the
# capture never waits for it (no xrun), the ring drops and counts, the next frame is GAP
"$A" --device-id acq-s --pcm vib --scale 50 --json >"$T/s.json" 2>"$T/s.log" &
SP=$!
sleep 1
kill -STOP "$DPID"
sleep 4
kill -CONT "$DPID"
sleep 1
kill -TERM "$SP"
wait "$SP" || fail "havacq exited $? after a havd stall: $(cat "$T/s.log")"
out=$(cat "$T/s.json")
echo "stall: $out"
[ "$(jget "$out" 'o["overruns"]')" = 0 ] || fail "the capture waited for a stalled havd (xrun)"
[ "$(jget "$out" 'o["dropped"]')" -gt 0 ] && [ "$(jget "$out" 'o["gaps"]')" -ge 1 ] ||
	fail "a full ring: drops not counted or no GAP: $out"
stop_havd

# errors: a PCM that does not exist exits 1 with one line naming it; bad options exit 2
set +e
"$A" --device-id acq-m --pcm nosuch --scale 50 >/dev/null 2>"$T/m.log"; rc=$?
"$A" --device-id acq-m --pcm vib >/dev/null 2>"$T/b.log"; rc2=$?
"$A" --device-id acq-m --pcm vib --scale 50 --channels x,q >/dev/null 2>"$T/b2.log"; rc3=$?
set -e
[ "$rc" = 1 ] || fail "missing PCM: exit $rc (expected 1): $(cat "$T/m.log")"
[ "$(wc -l <"$T/m.log")" = 1 ] && grep -q 'cannot open capture PCM "nosuch"' "$T/m.log" ||
	fail "missing PCM: $(cat "$T/m.log")"
[ "$rc2$rc3" = 22 ] || fail "bad options: exits $rc2 $rc3 (expected 2 2)"
grep -q 'no scale' "$T/b.log" && grep -q '"q"' "$T/b2.log" || fail "bad option lines: $(cat "$T/b.log" "$T/b2.log")"
echo ok
