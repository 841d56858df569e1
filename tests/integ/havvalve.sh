#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havvalve through fixture sysfs trees (--sysfs-root, the test seam): an IIO DAC fed by a real
# DDS publisher (tests/integ/setpub.c: out-of-range, non-finite and stale set-points) and a
# PWM channel fed by a real havd --sim. Set-points become the right raw values (a value written
# from outside is written over); clamped or
# ignored with one log line; the timeout safes the valve; SIGTERM, SIGQUIT, SIGUSR1 and a real-time signal leave the safe
# state, SIGHUP leaves it following with one line, a closed stderr does not kill it; a hostile
# mode is one escaped line; a safe level beyond the DAC's codes is refused, a map beyond them
# warned, the log gives the voltage of the code written; --check-config reads the DAC and says
# the same without writing (a DAC not there: not checked; one that cannot be read: exit 1; a raw
# file nobody may write: warned);
# bad configuration exits 2 naming the file, line and key.
. "$(dirname "$0")/havd_common.bash"
V="$HAV_BIN/havvalve"
PUB=$PWD/$BUILD/tests/setpub
[ -x "$V" ] && [ -x "$PUB" ] || fail "havvalve or setpub not built"
VPID=""
vfail() {
	echo "--- havvalve log"; cat "$T/valve.log" 2>/dev/null
	fail "$@"
}

# --- usage and configuration errors: exit 2, one line naming the file, line and key
"$V" --help | grep -q "usage: havvalve" || fail "--help"
set +e
"$V" --frobnicate 2>"$T/err"; rc=$?
set -e
[ "$rc" = 2 ] || fail "unknown option: exit $rc"
bad_config() { # EXPECTED-MESSAGE, config text on stdin
	cat >"$T/bad.conf"
	set +e
	"$V" --config "$T/bad.conf" --check-config >/dev/null 2>"$T/err"; local rc=$?
	set -e
	[ "$rc" = 2 ] || fail "bad config (want '$1'): exit $rc: $(cat "$T/err")"
	grep -qF -- "$1" "$T/err" || fail "bad config: want '$1', got: $(cat "$T/err")"
	[ "$(wc -l <"$T/err")" = 1 ] || fail "more than one line: $(cat "$T/err")"
}
printf '[valve]\ntimeout_s = fast\n' | bad_config "bad.conf:2: [valve] timeout_s"
printf '[valve]\n\ntimeout_s = 0.01\n' | bad_config "bad.conf:3: [valve] timeout_s"
printf '[output]\nbackend = can\n' | bad_config 'bad.conf:2: [output] backend: "can" is unknown (expected iio, pwm)'
printf '[map]\nspeed = 3\n' | bad_config "bad.conf:2: [map] speed: unknown key"
printf '[valve]\nsafe_pressure_pa = 50000\n' | bad_config "safe_pressure_pa 50000 is outside"
printf '[valve]\ndevice_id = a/b\n' | bad_config '[valve] device_id: "a/b" is not'
printf '[map]\nkind = table\ntable = 0:0, 500:1, 400:2\n' | bad_config "[map] table: point 3: 400 Pa does not increase"
printf '[map]\nkind = table\ntable = 0:0 500\n' | bad_config "[map] table: point 2"
printf '[output]\nbackend = pwm\n[map]\noutput_max = 10\n' | bad_config "a PWM output is a duty fraction"
printf 'this is not ini\n' | bad_config "bad.conf:1: not an INI line"
# the stiff state's output cut by the output limits is another pressure: refused
printf '[valve]\nsafe_pressure_pa = 40000\n[map]\noutput_max = 5\n' |
	bad_config "[valve] safe_pressure_pa 40000 Pa is 8.88889 on the map, beyond [map] output_min..output_max 0..5: the stiff state would get 5, another pressure"
printf '[map]\noutput_min = 5\noutput_max = 1\n' | bad_config "[map] output_min 5 is not below output_max 1"
# a key given twice: the second would have overridden the safe pressure a reader checked
printf '[valve]\nsafe_pressure_pa = 40000\np_max_pa = 45000\nsafe_pressure_pa = 0\n' |
	bad_config "bad.conf:4: [valve] safe_pressure_pa: given again (first at line 2)"
# a table written with kind left linear ran the default line
printf '[map]\ntable = 0:0, 45000:5\n' | bad_config "[map] table: given with kind = linear"
# a table that turns back sends two pressures one output
printf '[map]\nkind = table\ntable = 0:0, 680:3, 20000:2, 45000:9\n' |
	bad_config "[map] table: point 3: output 2 turns back (the outputs rise from point 1 to 2)"
# the stiff state beyond a table's last point would get that point's output
printf '[map]\nkind = table\ntable = 0:0, 680:0.3, 30000:6\n' |
	bad_config "[valve] safe_pressure_pa 40000 Pa lies beyond [map] table's points 0..30000 Pa: the stiff state would get the output of 30000 Pa"
# a topic prefix from the environment that is not one: an error, not the production topics
set +e
HAV_TOPIC_PREFIX='bad-prefix' "$V" --check-config >/dev/null 2>"$T/err"; rc=$?
set -e
[ "$rc" = 2 ] && grep -qF '$HAV_TOPIC_PREFIX: "bad-prefix" is not' "$T/err" ||
	fail "a bad \$HAV_TOPIC_PREFIX: exit $rc: $(cat "$T/err")"
# another's text is quoted escaped: a control byte of a value, a newline of an option
printf '[output]\nbackend = x\033y\n' | bad_config '[output] backend: "x\x1by" is unknown'
printf '[output]\nsysfs_root = /tmp/\033x\n' | bad_config '[output] sysfs_root: "/tmp/\x1bx" holds a control'
set +e
"$V" --device-id $'a\n<0>havvalve: forged' --check-config 2>"$T/err"; rc=$?
set -e
[ "$rc" = 2 ] && [ "$(wc -l <"$T/err")" = 1 ] && grep -qF 'device_id: "a\n<0>havvalve: forged" is not' "$T/err" ||
	fail "--device-id with a newline: exit $rc: $(cat "$T/err")"

# --- IIO: a 12-bit DAC found by name, per-channel scale and offset over the shared scale
R=$T/sys-iio
D=$R/sys/bus/iio/devices/iio:device3
mkdir -p "$D" "$R/sys/bus/iio/devices/iio:device0"
echo other >"$R/sys/bus/iio/devices/iio:device0/name"
echo dac5686 >"$D/name"
echo 0 >"$D/out_voltage1_raw"
echo 2.44140625 >"$D/out_voltage_scale"
echo 1.220703125 >"$D/out_voltage1_scale"
echo 8 >"$D/out_voltage1_offset"
echo 1 >"$D/out_voltage1_powerdown"
cat >"$T/iio.conf" <<CONF
[valve]
device_id = rig-1
timeout_s = 2
safe_state = stiff
safe_pressure_pa = 40000
p_min_pa = 0
p_max_pa = 45000
[output]
backend = iio
iio_device = dac5686
iio_channel = 1
raw_min = 0
raw_max = 4095
[map]
kind = linear
gain = 0.000111111111111
offset = 0
output_min = 0
output_max = 5
CONF
# missing device: exit 1 naming it
set +e
"$V" --config "$T/iio.conf" --sysfs-root "$T/nothing" 2>"$T/err"; rc=$?
set -e
[ "$rc" = 1 ] && grep -q "output: .*nothing/sys/bus/iio/devices" "$T/err" || fail "no device: exit $rc $(cat "$T/err")"

# raw = round(mV / scale - offset), clamped to 0..4095 (sysfs-bus-iio: mV = (raw + offset) scale)
raw_of() { "$PYTHON" -c 'import sys; p=min(max(float(sys.argv[1]),0),45000); v=min(max(p*0.000111111111111,0),5); print(min(max(round(v*1000/1.220703125-8),0),4095))' "$1"; }
# wait_value FILE VALUE [MS]: the file holds VALUE within MS milliseconds (1500)
# (the topic keeps the last sample only: each set-point is sent after the previous one showed)
wait_value() {
	local end=$(($(date +%s%N) + ${3:-1500} * 1000000))
	while [ "$(date +%s%N)" -lt "$end" ]; do
		[ "$(cat "$1")" = "$2" ] && return 0
		sleep 0.02
	done
	return 1
}
# logged LINE: havvalve logged it, within 2 s (it writes the output before the line)
logged() {
	for _ in $(seq 100); do
		grep -qF -- "$1" "$T/valve.log" && return 0
		sleep 0.02
	done
	vfail "no log line '$1'"
}
# stop_safe SIG FILE VALUE: SIG ends havvalve ($VPID) with exit 0 and FILE holding VALUE
stop_safe() {
	kill -s "$1" "$VPID"
	local rc=0
	wait "$VPID" || rc=$?
	VPID=""
	[ "$rc" = 0 ] || vfail "exit $rc on SIG$1"
	[ "$(cat "$2")" = "$3" ] || vfail "SIG$1 did not leave the safe state: $(cat "$2") != $3"
}
# publisher DEVICE: setpub for DEVICE (PPID_) reading the set-points written to fd 3, started
publisher() {
	rm -f "$T/pub"
	mkfifo "$T/pub"
	"$PUB" "$1" <"$T/pub" &
	PPID_=$!
	exec 3>"$T/pub"
	echo wait >&3
}
HAV_SYSFS_ROOT=$R "$V" --config "$T/iio.conf" 2>>"$T/valve.log" &
VPID=$!
safe=$(raw_of 40000)
wait_value "$D/out_voltage1_raw" "$safe" || vfail "not safe at start: $(cat "$D/out_voltage1_raw") != $safe"
logged "rig-1: safe (stiff 40000 Pa): start: no set-point yet"
# offset 8: code 0 is 9.8 mV, so the map's 0 V is out of reach (0..88 Pa give 88 Pa): warned
logged "rig-1: $T/iio.conf: [map] the map's outputs 0..5 V reach beyond [output] raw_min..raw_max 0..4095 of iio:device3/out_voltage1_raw (0.009766..5.009 V at 1.2207 mV per code, offset 8)"
[ "$(cat "$D/out_voltage1_powerdown")" = 0 ] || vfail "powerdown not cleared"
publisher rig-1
echo "1000 tracking" >&3
wait_value "$D/out_voltage1_raw" "$(raw_of 1000)" || vfail "1000 Pa: raw $(cat "$D/out_voltage1_raw") != $(raw_of 1000)"
logged "rig-1: following: set-point received (mode tracking): 1000 Pa"
echo "60000" >&3
wait_value "$D/out_voltage1_raw" "$(raw_of 45000)" || vfail "60000 Pa not clamped to 45000: $(cat "$D/out_voltage1_raw")"
logged "set-point 60000 Pa clamped to 45000 Pa"
echo "nan" >&3
sleep 0.3
[ "$(cat "$D/out_voltage1_raw")" = "$(raw_of 45000)" ] || vfail "NaN moved the output"
logged "set-point ignored: pressure nan Pa is not finite"
echo "2000" >&3
wait_value "$D/out_voltage1_raw" "$(raw_of 2000)" || vfail "2000 Pa after NaN"
echo "-inf" >&3
sleep 0.3
echo "age 30 3000" >&3
sleep 0.3
[ "$(cat "$D/out_voltage1_raw")" = "$(raw_of 2000)" ] || vfail "-inf or a stale set-point moved the output"
logged "set-point ignored: pressure -inf Pa is not finite"
logged "set-point ignored: stale (written 30.0 s ago, timeout 2 s)"
t_last=$(date +%s%N) # before the last set-point is sent: havvalve receives it later
echo "-5" >&3
wait_value "$D/out_voltage1_raw" "$(raw_of 0)" || vfail "-5 Pa not clamped to 0"
logged "set-point -5 Pa clamped to 0 Pa"
# silence (the writer stays): safe after the 2-s timeout, not before (timed from before the
# -5 Pa was sent, so at least 2 s whatever the machine's load)
sleep 1.5
[ "$(cat "$D/out_voltage1_raw")" = "$(raw_of 0)" ] || vfail "safed before the timeout"
wait_value "$D/out_voltage1_raw" "$safe" 1500 || vfail "not safe after the timeout"
ms=$((($(date +%s%N) - t_last) / 1000000))
[ "$ms" -ge 2000 ] && [ "$ms" -le 2700 ] || vfail "safe after $ms ms (timeout 2 s)"
logged "rig-1: safe (stiff 40000 Pa): no valid set-point for 2.0 s (timeout 2 s)"
echo "1500" >&3
wait_value "$D/out_voltage1_raw" "$(raw_of 1500)" || vfail "not following again"
[ "$(grep -c "following: set-point received" "$T/valve.log")" = 2 ] || vfail "no second following line"
# another hand writes the DAC (or it resets): written over within a second or so, one warning
# (written whole, as sysfs does: a truncated file read back in between would be an empty one)
echo 999 >"$T/raw.tmp" && mv "$T/raw.tmp" "$D/out_voltage1_raw"
wait_value "$D/out_voltage1_raw" "$(raw_of 1500)" 2500 || vfail "an outside write not undone"
logged "rig-1: $D/out_voltage1_raw held \"999\", not the $(raw_of 1500) written: written again"
# SIGTERM while following: the safe state, exit 0
stop_safe TERM "$D/out_voltage1_raw" "$safe"
# the voltage of the code written, (3633 + 8) x 1.220703125 mV, not the 4.444 V asked for
logged "rig-1: exit (SIGTERM): left safe (stiff 40000 Pa) -> 4.445 V, raw $safe"
exec 3>&-
wait "$PPID_" || true
# one line per transition: start, following, safe, following, exit (+ the writer-gone notice)
n=$(grep -cE "rig-1: (safe|following|exit)" "$T/valve.log")
[ "$n" = 5 ] || vfail "$n transition lines, expected 5"
echo "iio: raw $(raw_of 1000) at 1000 Pa, $(raw_of 45000) clamped, safe $safe after $ms ms"

# --- signals: HUP (havd's reload) leaves the valve following, with one line; QUIT ends it as
# TERM does (a death by HUP or QUIT left the valve at its set-point, and systemd counts one by
# HUP as clean: no restart)
: >"$T/valve.log"
HAV_SYSFS_ROOT=$R "$V" --config "$T/iio.conf" --device-id rig-3 2>>"$T/valve.log" &
VPID=$!
echo 0 >"$D/out_voltage1_raw"
wait_value "$D/out_voltage1_raw" "$safe" || vfail "rig-3: not safe at start"
publisher rig-3
# a hostile mode (any DDS writer on the domain chooses it): a newline, a line of journald's
# emergency priority after it, ESC; 15 bytes, string<15>
echo '1000 t\n<0>havvalve:\x1b' >&3
wait_value "$D/out_voltage1_raw" "$(raw_of 1000)" || vfail "rig-3: 1000 Pa: raw $(cat "$D/out_voltage1_raw")"
[ "$(grep -cF 'rig-3: following: set-point received (mode t\n<0>havvalve:\x1b): 1000 Pa' "$T/valve.log")" = 1 ] ||
	vfail "the hostile mode is not one escaped line"
! grep -qv '^<[3-7]>havvalve: rig-3: ' "$T/valve.log" || vfail "a line not havvalve's own: $(grep -v '^<[3-7]>havvalve: rig-3: ' "$T/valve.log")"
kill -HUP "$VPID"
sleep 0.3 # well within the 2-s timeout of the 1000 Pa
kill -0 "$VPID" 2>/dev/null || vfail "SIGHUP ended havvalve"
[ "$(cat "$D/out_voltage1_raw")" = "$(raw_of 1000)" ] || vfail "SIGHUP moved the output"
[ "$(grep -c "rig-3: SIGHUP ignored: nothing to reload" "$T/valve.log")" = 1 ] || vfail "not one SIGHUP line"
# (bash starts a background job with QUIT ignored: havvalve's handler must replace that)
kill -QUIT "$VPID"
for _ in $(seq 100); do kill -0 "$VPID" 2>/dev/null || break; sleep 0.02; done
kill -0 "$VPID" 2>/dev/null && vfail "still running 2 s after SIGQUIT"
rc=0; wait "$VPID" || rc=$?
VPID=""
[ "$rc" = 0 ] || vfail "exit $rc on SIGQUIT"
[ "$(cat "$D/out_voltage1_raw")" = "$safe" ] || vfail "SIGQUIT did not leave the safe state"
logged "rig-3: exit (SIGQUIT): left safe (stiff 40000 Pa)"
exec 3>&-
wait "$PPID_" || true
# stderr a pipe whose reader went (journald restarted): the lines are lost, not the valve
rm -f "$T/errpipe"; mkfifo "$T/errpipe"
echo 0 >"$D/out_voltage1_raw"
HAV_SYSFS_ROOT=$R "$V" --config "$T/iio.conf" --device-id rig-4 2>"$T/errpipe" &
VPID=$!
exec 4<"$T/errpipe"
exec 4<&-
wait_value "$D/out_voltage1_raw" "$safe" || vfail "rig-4: not safe at start"
sleep 0.2
kill -TERM "$VPID" 2>/dev/null || true
rc=0; wait "$VPID" || rc=$?
VPID=""
[ "$rc" = 0 ] || fail "exit $rc with stderr a closed pipe (SIGPIPE)"
echo "signals: HUP kept 1000 Pa with one line; QUIT and TERM on a closed pipe left the safe state"

# --- the age of a set-point and a flood of bad ones: one stamped an hour ahead is ignored (it
# would make every sample fresh), one 1.5 s old of a 2-s timeout followed; alternating kinds
# of bad samples are at most one line a kind, the count at the run's end; SIGTSTP does not
# stop havvalve (it could not time out); the exit writes the safe state even over a value
# written from outside since; SIGTRAP ends it through the safe state
: >"$T/valve.log"
echo 0 >"$D/out_voltage1_raw"
HAV_SYSFS_ROOT=$R "$V" --config "$T/iio.conf" --device-id rig-6 2>>"$T/valve.log" &
VPID=$!
wait_value "$D/out_voltage1_raw" "$safe" || vfail "rig-6: not safe at start"
publisher rig-6
echo "age -3600 3000" >&3
sleep 0.4
[ "$(cat "$D/out_voltage1_raw")" = "$safe" ] || vfail "rig-6: a set-point from the future was followed"
logged "rig-6: set-point ignored: written 3600.0 s in the future (its writer's clock is ahead; timeout 2 s)"
echo "age 1.5 1000" >&3
wait_value "$D/out_voltage1_raw" "$(raw_of 1000)" || vfail "rig-6: a 1.5-s old set-point not followed"
kill -TSTP "$VPID"
echo "2000" >&3
wait_value "$D/out_voltage1_raw" "$(raw_of 2000)" || vfail "rig-6: SIGTSTP stopped it"
for _ in 1 2 3 4 5 6; do
	echo "nan" >&3; sleep 0.05
	echo "age 30 3000" >&3; sleep 0.05
done
echo "2500" >&3
wait_value "$D/out_voltage1_raw" "$(raw_of 2500)" || vfail "rig-6: not following after the bad ones"
# (keep-last 1: a sample may be overwritten before havvalve takes it, so at most one a kind)
n_nan=$(grep -c "rig-6: set-point ignored: pressure nan" "$T/valve.log")
n_old=$(grep -c "rig-6: set-point ignored: stale" "$T/valve.log")
[ "$n_nan" -le 1 ] && [ "$n_old" -le 1 ] && [ $((n_nan + n_old)) -ge 1 ] ||
	vfail "rig-6: $n_nan and $n_old lines for 6 non-finite and 6 stale set-points"
grep -qE "rig-6: [0-9]+ set-points in a row were ignored" "$T/valve.log" || vfail "rig-6: no count"
# safe after the timeout, then a hand writes the DAC: the exit writes the safe state over it
wait_value "$D/out_voltage1_raw" "$safe" 3000 || vfail "rig-6: not safe after the timeout"
# powered down from outside: powered up again, one warning
echo 1 >"$T/pd.tmp" && mv "$T/pd.tmp" "$D/out_voltage1_powerdown"
wait_value "$D/out_voltage1_powerdown" 0 2500 || vfail "a DAC powered down from outside left so"
logged "rig-6: $D/out_voltage1_powerdown held \"1\" (powered down), not the $safe written: written again"
# a raw file that cannot be read back (a directory here): a warning, havvalve goes on
mv "$D/out_voltage1_raw" "$T/raw.aside" && mkdir "$D/out_voltage1_raw"
# (the warning's words: the fatal path's line names the file too)
logged "; the output is left as written"
grep -q "rig-6: $D/out_voltage1_raw: cannot read back: .*; the output is left as written" \
	"$T/valve.log" || vfail "the failed read-back not a warning"
sleep 1.2 # a read-back more: still a warning a minute, still running
kill -0 "$VPID" || vfail "a read-back that failed ended havvalve"
rmdir "$D/out_voltage1_raw" && mv "$T/raw.aside" "$D/out_voltage1_raw"
echo 5 >"$T/raw.tmp" && mv "$T/raw.tmp" "$D/out_voltage1_raw"
stop_safe TRAP "$D/out_voltage1_raw" "$safe"
# (a read-back between the two, 1 s apart, would have written it over first: then this run
# did not test the exit's own write)
grep -qF 'held "5"' "$T/valve.log" && echo "note: the read-back came before SIGTRAP this time"
logged "rig-6: exit (SIGTRAP): left safe (stiff 40000 Pa)"
exec 3>&-
wait "$PPID_" || true
echo "age: the future ignored, 1.5 s old followed; a flood at most one line a kind; TSTP ignored, TRAP safe over an outside write"

# --- a DAC name two devices have: refused (exit 1, both named), nothing written
mkdir -p "$R/sys/bus/iio/devices/iio:device5"
echo dac5686 >"$R/sys/bus/iio/devices/iio:device5/name"
echo 77 >"$D/out_voltage1_raw"
set +e
HAV_SYSFS_ROOT=$R timeout 10 "$V" --config "$T/iio.conf" 2>"$T/err"; rc=$?
set -e
[ "$rc" = 1 ] && grep -qF 'more than one IIO device named "dac5686"' "$T/err" ||
	fail "two DACs of one name: exit $rc: $(cat "$T/err")"
[ "$(cat "$D/out_voltage1_raw")" = 77 ] || fail "two DACs of one name: the output written"
set +e
HAV_SYSFS_ROOT=$R timeout 10 "$V" --config "$T/iio.conf" --check-config >/dev/null 2>"$T/err"; rc=$?
set -e
[ "$rc" = 1 ] && grep -qF 'more than one IIO device named "dac5686"' "$T/err" ||
	fail "two DACs of one name, --check-config: exit $rc: $(cat "$T/err")"
rm -r "$R/sys/bus/iio/devices/iio:device5"

# --- the device gone (its raw file no more: unbound): the end, exit 1, the safe state's
# write said to have failed, not a warning a minute with nothing driven
: >"$T/valve.log"
HAV_SYSFS_ROOT=$R "$V" --config "$T/iio.conf" --device-id rig-7 2>>"$T/valve.log" &
VPID=$!
wait_value "$D/out_voltage1_raw" "$safe" || vfail "rig-7: not safe at start"
rm "$D/out_voltage1_raw"
for _ in $(seq 150); do kill -0 "$VPID" 2>/dev/null || break; sleep 0.02; done
kill -0 "$VPID" 2>/dev/null && vfail "rig-7: still running 3 s after its DAC went"
rc=0; wait "$VPID" || rc=$?
VPID=""
[ "$rc" = 1 ] || vfail "rig-7: exit $rc with its DAC gone"
logged "rig-7: $D/out_voltage1_raw: cannot read back: No such file or directory"
logged "rig-7: exit (error): the safe state could not be written: $D/out_voltage1_raw: cannot write"
echo 0 >"$D/out_voltage1_raw"

# --- the DAC's codes: a 12-bit DAC of 1.220703125 mV per code is 0..4.999 V; the default map is
# 0..10 V, so its stiff 40000 Pa (8.889 V) would be 4095 codes, 4.999 V, about 22.5 kPa: refused
# (exit 2, one line, nothing written); a map beyond the codes with a safe level within them is
# warned, and the log says the voltage the code applies
R2=$T/sys-dac
D2=$R2/sys/bus/iio/devices/iio:device0
mkdir -p "$D2"
echo 1234 >"$D2/out_voltage0_raw"
echo 1.220703125 >"$D2/out_voltage0_scale"
dac_refused() { # EXPECTED-MESSAGE, config text on stdin
	cat >"$T/dac.conf"
	set +e
	timeout 10 "$V" --config "$T/dac.conf" --sysfs-root "$R2" 2>"$T/err"; local rc=$?
	set -e
	[ "$rc" = 2 ] || fail "DAC beyond its codes (want '$1'): exit $rc: $(cat "$T/err")"
	grep -qF -- "$1" "$T/err" || fail "DAC: want '$1', got: $(cat "$T/err")"
	[ "$(wc -l <"$T/err")" = 1 ] || fail "more than one line: $(cat "$T/err")"
	[ "$(cat "$D2/out_voltage0_raw")" = 1234 ] || fail "a refused configuration wrote the output"
	# --check-config reads the DAC and refuses the same, with the same line
	check_refused 2 "$1"
}
# check_refused STATUS EXPECTED-MESSAGE: --check-config of $T/dac.conf on the DAC fixture exits
# STATUS with that one line on stderr and writes nothing
check_refused() {
	set +e
	timeout 10 "$V" --config "$T/dac.conf" --sysfs-root "$R2" --check-config >"$T/out" 2>"$T/err"
	rc=$?
	set -e
	[ "$rc" = "$1" ] && [ "$(wc -l <"$T/err")" = 1 ] && grep -qF -- "$2" "$T/err" ||
		fail "--check-config (want exit $1, '$2'): exit $rc: $(cat "$T/err")"
	[ "$(cat "$D2/out_voltage0_raw")" = 1234 ] || fail "--check-config wrote the output"
}
# --check-config on a DAC whose codes hold the safe level: said so; the map beyond them: warned;
# no DAC: not checked (exit 0: a configuration may be checked off the rig); nothing written,
# nothing on stderr
check_output() { # EXPECTED-LINE, config text on stdin
	cat >"$T/dac.conf"
	timeout 10 "$V" --config "$T/dac.conf" --sysfs-root "$R2" --check-config >"$T/out" 2>"$T/err" ||
		fail "--check-config (want '$1'): exit $?: $(cat "$T/err")"
	grep -qxF -- "$1" "$T/out" || fail "--check-config: want '$1', got: $(cat "$T/out")"
	[ ! -s "$T/err" ] || fail "--check-config (want '$1'): stderr: $(cat "$T/err")"
	[ "$(cat "$D2/out_voltage0_raw")" = 1234 ] || fail "--check-config wrote the output"
}
printf '[valve]\ndevice_id = rig-5\nsafe_pressure_pa = 20000\n[map]\noutput_max = 4.9\ngain = 0.000111111111111\n' |
	check_output "output: iio:device0/out_voltage0_raw: the safe level and the map's outputs are codes of it"
printf '[valve]\ndevice_id = rig-5\nsafe_pressure_pa = 20000\n[map]\noutput_max = 4.9\ngain = 0.000111111111111\n' |
	check_output "map: warning: rig-5: $T/dac.conf: [map] output_min..output_max 0..4.9 cut the map (at 45000 Pa its output is 5): a set-point there gets the limit"
printf '[valve]\ndevice_id = rig-5\nsafe_pressure_pa = 20000\n[map]\nkind = table\ntable = 500:0.1, 30000:4\n' |
	check_output "map: warning: rig-5: $T/dac.conf: [map] table's points 500..30000 Pa do not span p_min_pa..p_max_pa 0..45000: a set-point beyond them gets the output of the nearer end"
printf '[valve]\ndevice_id = rig-5\nsafe_pressure_pa = 20000\n' |
	check_output "output: warning: rig-5: $T/dac.conf: [map] the map's outputs 0..10 V reach beyond [output] raw_min..raw_max 0..4095 of iio:device0/out_voltage0_raw (0..4.999 V at 1.2207 mV per code, offset 0): a level beyond is clamped to the nearest code"
printf '[valve]\ndevice_id = rig-5\n[output]\niio_device = nosuchdac\n' |
	check_output "output: not checked: $R2/sys/bus/iio/devices: no IIO device named \"nosuchdac\""
printf '[valve]\ndevice_id = rig-5\n[output]\niio_device = iio:device7\n' |
	check_output "output: not checked: $R2/sys/bus/iio/devices/iio:device7: No such file or directory"
printf '[output]\nbackend = pwm\npwm_chip = 2\n[map]\noutput_max = 1\ngain = 0.0000222222222\n' |
	check_output "output: pwmchip2/pwm0 not opened (opening exports it and writes the period)"
# a DAC that is there but cannot be read is the start's error (exit 1), not "not checked": a
# scale that is no number, a channel it does not have
printf '[valve]\ndevice_id = rig-5\nsafe_pressure_pa = 20000\n' >"$T/dac.conf"
echo abc >"$D2/out_voltage0_scale"
check_refused 1 "havvalve: rig-5: output: $D2/out_voltage0_scale: \"abc\" is not a number"
echo 1.220703125 >"$D2/out_voltage0_scale"
printf '[valve]\ndevice_id = rig-5\nsafe_pressure_pa = 20000\n[output]\niio_channel = 3\n' >"$T/dac.conf"
check_refused 1 "havvalve: rig-5: output: $D2/out_voltage3_raw: No such file or directory"
# a raw file this user may not write: warned, exit 0 (the service's user may); as nobody
if [ "$(id -u)" = 0 ] && command -v setpriv >/dev/null; then
	chmod o+x "$T"
	chmod -R a+rX "$R2"
	printf '[valve]\ndevice_id = rig-5\nsafe_pressure_pa = 20000\n[map]\noutput_max = 4.9\ngain = 0.000111111111111\n' >"$T/dac.conf"
	chmod a+r "$T/dac.conf"
	timeout 10 setpriv --reuid=65534 --regid=65534 --clear-groups "$V" --config "$T/dac.conf" \
		--sysfs-root "$R2" --check-config >"$T/out" 2>"$T/err" ||
		fail "--check-config as nobody: exit $?: $(cat "$T/err")"
	grep -qxF "output: warning: rig-5: $D2/out_voltage0_raw: not writable by this user (Permission denied): the service's user must be able to write it" "$T/out" ||
		fail "--check-config as nobody: no warning: $(cat "$T/out") $(cat "$T/err")"
	grep -qF "output: iio:device0/out_voltage0_raw: the safe level" "$T/out" ||
		fail "--check-config as nobody: the DAC not checked: $(cat "$T/out")"
	# a DAC powered down that this user cannot power up: refused (exit 1), nothing written
	echo 1 >"$D2/out_voltage0_powerdown"
	chmod 644 "$D2/out_voltage0_powerdown"
	chmod 666 "$D2/out_voltage0_raw"
	set +e
	timeout 10 setpriv --reuid=65534 --regid=65534 --clear-groups "$V" --config "$T/dac.conf" \
		--sysfs-root "$R2" 2>"$T/err"; rc=$?
	set -e
	[ "$rc" = 1 ] && grep -qF "$D2/out_voltage0_powerdown: powered down and not writable by this user (Permission denied): the DAC's output would stay off" "$T/err" ||
		fail "a powered-down DAC as nobody: exit $rc: $(cat "$T/err")"
	[ "$(cat "$D2/out_voltage0_raw")" = 1234 ] || fail "a powered-down DAC: the output written"
	# --check-config as another user than the service's: a warning, exit 0
	timeout 10 setpriv --reuid=65534 --regid=65534 --clear-groups "$V" --config "$T/dac.conf" \
		--sysfs-root "$R2" --check-config >"$T/out" 2>"$T/err" ||
		fail "--check-config of a powered-down DAC as nobody: exit $?: $(cat "$T/err")"
	grep -qF "output: warning: rig-5: $D2/out_voltage0_powerdown: powered down and not writable" "$T/out" ||
		fail "--check-config of a powered-down DAC as nobody: no warning: $(cat "$T/out")"
	rm "$D2/out_voltage0_powerdown"
	chmod 644 "$D2/out_voltage0_raw"
	chmod o-x "$T"
fi

printf '[valve]\ndevice_id = rig-5\n' |
	dac_refused "rig-5: $T/dac.conf: [valve] safe_pressure_pa 40000 Pa is 8.889 V on the map, beyond [output] raw_min..raw_max 0..4095 of iio:device0/out_voltage0_raw (0..4.999 V at 1.2207 mV per code, offset 0): the stiff state would get 4.999 V"
printf '[valve]\ndevice_id = rig-5\nsafe_state = vent\n[map]\nvent_output = 7\n' |
	dac_refused "rig-5: $T/dac.conf: [map] vent_output 7 V is beyond [output] raw_min..raw_max 0..4095"
printf '[valve]\ndevice_id = rig-5\nsafe_pressure_pa = 40000\n[output]\nraw_max = 1000\n[map]\noutput_max = 5\ngain = 0.000111111111111\n' |
	dac_refused "[valve] safe_pressure_pa 40000 Pa is 4.444 V on the map, beyond [output] raw_min..raw_max 0..1000"
printf '[valve]\ndevice_id = rig-5\nsafe_pressure_pa = 20000\n' >"$T/dac.conf"
: >"$T/valve.log"
"$V" --config "$T/dac.conf" --sysfs-root "$R2" 2>>"$T/valve.log" &
VPID=$!
# 20000 Pa: 4.444 V, code 3641, 4.445 V
wait_value "$D2/out_voltage0_raw" 3641 || vfail "rig-5: not safe at start: $(cat "$D2/out_voltage0_raw")"
logged "rig-5: $T/dac.conf: [map] the map's outputs 0..10 V reach beyond [output] raw_min..raw_max 0..4095 of iio:device0/out_voltage0_raw (0..4.999 V at 1.2207 mV per code, offset 0): a level beyond is clamped to the nearest code"
logged "rig-5: safe (stiff 20000 Pa): start: no set-point yet: 20000 Pa -> 4.445 V, raw 3641"
publisher rig-5
echo "30000 tracking" >&3
wait_value "$D2/out_voltage0_raw" 4095 || vfail "30000 Pa: raw $(cat "$D2/out_voltage0_raw") != 4095"
logged "rig-5: following: set-point received (mode tracking): 30000 Pa -> 4.999 V (6.667 V asked: beyond the codes), raw 4095"
# SIGUSR1 (whose default ends a process where it is) ends it through the safe state too
stop_safe USR1 "$D2/out_voltage0_raw" 3641
logged "rig-5: exit (SIGUSR1): left safe (stiff 20000 Pa) -> 4.445 V, raw 3641"
exec 3>&-
wait "$PPID_" || true
echo "dac: a stiff state beyond the codes refused, a map beyond them warned, 4.999 V logged for 6.667 V; SIGUSR1 left the safe state"

# --- PWM with a table map and the vent safe state, following a real havd --sim
R=$T/sys-pwm
P=$R/sys/class/pwm/pwmchip0/pwm1
mkdir -p "$P"
echo 0 >"$R/sys/class/pwm/pwmchip0/export"
# left by another user: a long period, 80 % duty, enabled and inversed
echo 1000000 >"$P/period"; echo 800000 >"$P/duty_cycle"; echo 1 >"$P/enable"
echo inversed >"$P/polarity"
cat >"$T/pwm.conf" <<CONF
[valve]
device_id = rig-2
timeout_s = 1
safe_state = vent
[output]
backend = pwm
pwm_chip = 0
pwm_channel = 1
period_ns = 100000
[map]
kind = table
table = 0:0.1, 680:0.2, 45000:0.9
output_min = 0
output_max = 1
vent_output = 0.05
CONF
: >"$T/valve.log"
"$V" --config "$T/pwm.conf" --sysfs-root "$R" 2>>"$T/valve.log" &
VPID=$!
wait_value "$P/duty_cycle" 5000 || vfail "not vented at start: $(cat "$P/duty_cycle")"
[ "$(cat "$P/period")" = 100000 ] && [ "$(cat "$P/enable")" = 1 ] || vfail "period/enable"
[ "$(cat "$P/polarity")" = normal ] || vfail "polarity left $(cat "$P/polarity")"
logged "pwmchip0/pwm1: polarity was \"inversed\": set to normal"
start_havd --sim --device-id rig-2
out=$("$HAV_BIN/havctl" --device rig-2 set mode manual) || vfail "set mode manual: $out"
out=$("$HAV_BIN/havctl" --device rig-2 set pressure 340) || vfail "set pressure: $out"
# 340 Pa: halfway between the table's 0 and 680 Pa points, duty 0.15 of 100 us
wait_value "$P/duty_cycle" 15000 3000 || vfail "340 Pa: duty $(cat "$P/duty_cycle") != 15000"
out=$("$HAV_BIN/havctl" --device rig-2 set pressure 22840) || vfail "set pressure: $out"
# 22840 Pa: halfway between 680 and 45000 Pa, duty 0.55
wait_value "$P/duty_cycle" 55000 3000 || vfail "22840 Pa: duty $(cat "$P/duty_cycle") != 55000"
# the channel disabled from outside: enabled again at the next read-back, one warning
echo 0 >"$T/en.tmp" && mv "$T/en.tmp" "$P/enable"
wait_value "$P/enable" 1 2500 || vfail "a channel disabled from outside left disabled"
logged "rig-2: $P/enable held \"0\", not the 55000 written: written again"
# inversed from outside (enabled: a hand that disabled it for that and enabled it again):
# normal again, the level written again and enabled
echo inversed >"$T/pol.tmp" && mv "$T/pol.tmp" "$P/polarity"
wait_value "$P/polarity" normal 2500 || vfail "a channel inversed from outside left so"
wait_value "$P/enable" 1 1000 || vfail "inversed from outside: left disabled"
# another period from outside: the period back through the safe fraction, the level again
echo 200000 >"$T/per.tmp" && mv "$T/per.tmp" "$P/period"
wait_value "$P/period" 100000 2500 || vfail "a period changed from outside left so"
wait_value "$P/duty_cycle" 55000 1000 && [ "$(cat "$P/enable")" = 1 ] ||
	vfail "after a period from outside: duty $(cat "$P/duty_cycle"), enable $(cat "$P/enable")"
logged "rig-2: following: set-point received (mode "
# havd gone: vented after the 1-s timeout
stop_havd
wait_value "$P/duty_cycle" 5000 2000 || vfail "not vented after havd stopped"
logged "rig-2: safe (vent): no valid set-point for"
# a real-time signal (default: the end, where the valve is): the safe state, exit 0
stop_safe RTMIN+2 "$P/duty_cycle" 5000
[ "$(cat "$P/enable")" = 1 ] || vfail "SIGRTMIN+2 left the channel disabled"
logged "rig-2: exit (SIGRTMIN+2): left safe (vent) -> 0.05 duty, raw 5000 (pwmchip0/pwm1)"
# a new period goes in through the safe duty of the shorter period, never through another
# level: with the period attribute a symbolic link (never one in sysfs: its write fails,
# O_NOFOLLOW) the safe duty is there before the write that fails, exit 1
P3=$R/sys/class/pwm/pwmchip0/pwm3
mkdir -p "$P3"
echo 1000000 >"$T/period-elsewhere"; ln -s "$T/period-elsewhere" "$P3/period"
# 8 % of the old period, 80 % of the new one: below the new period, so only a pre-write on
# every period change puts the safe duty first
echo 80000 >"$P3/duty_cycle"; echo 1 >"$P3/enable"
# pwm_fails CHANNEL EXPECTED: havvalve on pwm.conf's channel CHANNEL exits 1 with that line
pwm_fails() {
	sed -e "s/^pwm_channel = 1/pwm_channel = $1/" "$T/pwm.conf" >"$T/pwm$1.conf"
	set +e
	timeout 10 "$V" --config "$T/pwm$1.conf" --sysfs-root "$R" 2>"$T/err"
	local rc=$?
	set -e
	[ "$rc" = 1 ] && grep -qF "$2" "$T/err" || fail "pwm$1 (want '$2'): exit $rc: $(cat "$T/err")"
}
pwm_fails 3 "$P3/period: cannot write \"100000\": Too many levels of symbolic links"
[ "$(cat "$P3/duty_cycle")" = 5000 ] || fail "the duty before the period: $(cat "$P3/duty_cycle"), not the safe 5000"
[ "$(cat "$T/period-elsewhere")" = 1000000 ] || fail "a symbolic link's target written"
# the polarity that cannot be set (a link here too): the channel put back as it was, disabled
P4=$R/sys/class/pwm/pwmchip0/pwm4
mkdir -p "$P4"
echo inversed >"$T/polarity-elsewhere"; ln -s "$T/polarity-elsewhere" "$P4/polarity"
echo 100000 >"$P4/period"; echo 0 >"$P4/duty_cycle"; echo 0 >"$P4/enable"
pwm_fails 4 "$P4/polarity: cannot write \"normal\""
[ "$(cat "$P4/enable")" = 0 ] || fail "a polarity that cannot be set: the disabled channel enabled"
# ... and an enabled one enabled again (not left at the driver's level of a disabled one)
P5=$R/sys/class/pwm/pwmchip0/pwm5
mkdir -p "$P5"
ln -s "$T/polarity-elsewhere" "$P5/polarity"
echo 100000 >"$P5/period"; echo 30000 >"$P5/duty_cycle"; echo 1 >"$P5/enable"
pwm_fails 5 "$P5/polarity: cannot write \"normal\""
[ "$(cat "$P5/enable")" = 1 ] || fail "a polarity that cannot be set: the enabled channel left disabled"
# a duty that cannot be written (a link) after the polarity was set: the channel havvalve
# disabled for it enabled again
P7=$R/sys/class/pwm/pwmchip0/pwm7
mkdir -p "$P7"
echo inversed >"$P7/polarity"; echo 100000 >"$P7/period"; echo 1 >"$P7/enable"
echo 30000 >"$T/duty-elsewhere"; ln -s "$T/duty-elsewhere" "$P7/duty_cycle"
pwm_fails 7 "$P7/duty_cycle: cannot write"
[ "$(cat "$P7/enable")" = 1 ] && [ "$(cat "$P7/polarity")" = normal ] ||
	fail "a duty that cannot be written: enable $(cat "$P7/enable"), polarity $(cat "$P7/polarity")"
# a channel just exported (period 0: the kernel refuses any duty then) gets its period first,
# no duty before it (the duty a link here, so that a duty written first would fail first)
P6=$R/sys/class/pwm/pwmchip0/pwm6
mkdir -p "$P6"
echo 0 >"$P6/period"; echo 0 >"$P6/enable"; ln -s "$T/duty-elsewhere" "$P6/duty_cycle"
pwm_fails 6 "$P6/duty_cycle: cannot write"
[ "$(cat "$P6/period")" = 100000 ] || fail "a period of 0: a duty written before the period"
echo "pwm: duty 15000 ns at 340 Pa, 55000 at 22840 Pa, vent 5000 after havd stopped; SIGRTMIN+2 kept it; the safe duty before a new period"
echo "havvalve: ok"
