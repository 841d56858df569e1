#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havacq's IIO backend through the kernel's sysfs/chardev protocol: tests/support/iio_fixture.py
# builds an iio:device0 tree (HAV_IIO_SYSFS) and a FIFO as /dev/iio:device0 (HAV_IIO_DEVDIR) and
# acts as the driver (waits for buffer/enable, lays the scan out from the enabled elements,
# writes paced scans with CLOCK_MONOTONIC timestamps). A real havd receives the stream:
# - big endian be:s12/16>>4 with the timestamp channel, and little endian le:s20/32>>4 with an
#   offset, no timestamp and axis y disabled: havd's a_hw equal havreplay's of the
#   accelerations sent (1e-6 relative);
# - the device removed mid-stream (directory and node gone): detach, retry, reattach under the
#   same id, havd's dose of the day kept;
# - an overflow (timestamps jump): counted, one line, GAP;
# - bad descriptions exit 2 with one line naming the file.
. "$(dirname "$0")/havd_common.bash"
A="$HAV_BIN/havacq"
FX="$PYTHON tests/support/iio_fixture.py"
export HAV_IIO_SYSFS=$T/sys HAV_IIO_DEVDIR=$T/dev

# run_case ID SECONDS FEED-ARGS... -- HAVACQ-ARGS...: feed and capture; havacq stopped after
# the feed ends (its node then has no writer: a device gone)
run_case() {
	local id=$1 secs=$2 fargs=() aargs=()
	shift 2
	while [ "$1" != -- ]; do fargs+=("$1"); shift; done
	shift
	aargs=("$@")
	$FX feed "$T/sys" "$T/dev" --seconds "$secs" --csv "$T/$id.csv" "${fargs[@]}" \
		2>"$T/$id.feed" &
	local fp=$!
	"$A" --backend iio --iio adxl372 --device-id "$id" --json "${aargs[@]}" \
		>"$T/$id.json" 2>"$T/$id.log" &
	local ap=$!
	wait "$fp" || fail "$id: the fixture failed: $(cat "$T/$id.feed") $(cat "$T/$id.log")"
	sleep 0.5
	kill -TERM "$ap"
	wait "$ap" || fail "$id: havacq exited $?: $(cat "$T/$id.log")"
	echo "$id: $(cat "$T/$id.json")"
}

# same_dose ID FS RANGE: havd's exposure of ID against havreplay of ID.csv
same_dose() {
	local live offline a b
	live=$("$HAV_BIN/havctl" echo exposure --device "$1" --json --count 1 --timeout 5) ||
		fail "$1: no exposure sample"
	offline=$("$HAV_BIN/havreplay" --json --fs "$2" --range "$3" "$T/$1.csv") ||
		fail "$1: havreplay failed"
	echo "$1 havd:      $live"
	echo "$1 havreplay: $offline"
	for k in $(head -n 1 "$T/$1.csv" | tr , ' '); do
		a=$(jget "$live" "o['ahw']['$k']") b=$(jget "$offline" "o['ahw']['$k']")
		close_to "$a" "$b" 1e-6 || fail "$1: ahw.$k: havd $a, havreplay $b (more than 1e-6 apart)"
	done
	a=$(jget "$live" 'o["exposure_time_s"]') b=$(jget "$offline" 'o["included_s"]')
	close_to "$a" "$b" 1e-9 || fail "$1: counted time: havd $a s, havreplay $b s"
}

start_havd

# 1. adxl372-like: be:s12/16>>4, 0.958 m/s^2 per LSB, timestamp channel, 1600 Hz
$FX make "$T/sys" "$T/dev" --timestamp --fs 1600 --scale 0.958
run_case be 3 -- --operator badge-0042 --sensor-model "ADXL372 (eval)" --mounting stud
o=$(cat "$T/be.json")
[ "$(jget "$o" 'o["frames"]')" = 4800 ] || fail "be: not every scan read"
[ "$(jget "$o" 'o["overruns"]')$(jget "$o" 'o["dropped"]')" = 00 ] || fail "be: overruns or drops"
grep -q '3 channels + timestamp, 16-byte scans, 1600 Hz' "$T/be.log" || fail "be: $(cat "$T/be.log")"
[ "$(cat "$T/sys/iio:device0/scan_elements/in_timestamp_en")" = 1 ] || fail "timestamp not enabled"
[ "$(cat "$T/sys/iio:device0/current_timestamp_clock")" = monotonic ] || fail "clock not monotonic"
[ "$(cat "$T/sys/iio:device0/buffer/enable")" = 0 ] || fail "buffer left enabled after the stop"
same_dose be 1600 1961
# the operator named with --operator holds the tool in havd (its partial)
p=$("$HAV_BIN/havctl" echo partial --device be --json --timeout 2 | tail -n 1)
[ "$(jget "$p" 'o["operator_id"]')" = badge-0042 ] || fail "be: --operator not in havd's partial: $p"
# the sensor reaches havd's attach line; a digital sensor has no sensitivity (0: unknown)
grep -q 'attached: device be, .*, sensor ADXL372 (eval) (0/0/0 mV per m/s^2, mounting stud)' \
	"$T/havd.log" || fail "be: havd's attach line names no sensor: $(grep 'device be' "$T/havd.log")"
grep -q 'sensor ADXL372 (eval), mounting stud' "$T/be.log" || fail "be: $(cat "$T/be.log")"

# 2. adxl355-like: le:s20/32>>4 with an offset, no timestamp, y disabled, 4000 Hz
rm -rf "$T/sys" "$T/dev"
$FX make "$T/sys" "$T/dev" --fs 4000 --type 'le:s20/32>>4' --scale 0.0002 --offset -5
run_case le 3 -- --channels x,-,z
o=$(cat "$T/le.json")
[ "$(jget "$o" 'o["frames"]')" = 12000 ] || fail "le: not every scan read"
grep -q '3 channels, 8-byte scans, 4000 Hz' "$T/le.log" || fail "le: $(cat "$T/le.log")"
[ "$(cat "$T/sys/iio:device0/scan_elements/in_accel_y_en")" = 0 ] || fail "y not disabled"
same_dose le 4000 104.8576

# 3. the device removed at 1.5 s for 1.5 s: detach, reattach under the same id, dose kept
rm -rf "$T/sys" "$T/dev"
$FX make "$T/sys" "$T/dev" --timestamp --fs 1600 --scale 0.958
run_case rm 4 --remove-at 1.5 --back-after 1.5 -- 
o=$(cat "$T/rm.json")
[ "$(jget "$o" 'o["frames"]')" = 6400 ] || fail "rm: not every scan read"
[ "$(jget "$o" 'o["device_losses"]')" -ge 1 ] && [ "$(jget "$o" 'o["attaches"]')" -ge 2 ] ||
	fail "rm: no loss and reattach: $(cat "$T/rm.log")"
grep -q 'device lost: .*the device has gone' "$T/rm.log" && grep -q 'device back' "$T/rm.log" ||
	fail "rm: $(cat "$T/rm.log")"
grep -q 'producer pid .* (rm) detached' "$T/havd.log" || fail "rm: havd saw no detach"
# the day's dose is the sum of the two streams' (a_hw^2 x time counted, per axis)
live=$("$HAV_BIN/havctl" echo exposure --device rm --json --count 1 --timeout 5) || fail "rm: no exposure"
echo "rm havd: $live"
p1=$("$HAV_BIN/havreplay" --json --fs 1600 --range 1961 "$T/rm.csv") || fail "rm: havreplay 1"
p2=$("$HAV_BIN/havreplay" --json --fs 1600 --range 1961 "$T/rm.csv.2") || fail "rm: havreplay 2"
for k in x y z; do
	e=$(jget "$live" "o['ahw']['$k']**2 * o['exposure_time_s']")
	e1=$(jget "$p1" "o['ahw']['$k']**2 * o['included_s']")
	e2=$(jget "$p2" "o['ahw']['$k']**2 * o['included_s']")
	s=$("$PYTHON" -c "print($e1 + $e2)")
	close_to "$e" "$s" 1e-6 || fail "rm: energy of $k: havd $e, the two streams' $e1 + $e2"
done
close_to "$(jget "$live" 'o["exposure_time_s"]')" 3.0 1e-9 || fail "rm: counted time not 1.5 + 1.5 s"

# 4. an overflow: 0.2 s of scans never reach the reader; the timestamps jump
rm -rf "$T/sys" "$T/dev"
$FX make "$T/sys" "$T/dev" --timestamp --fs 1600 --scale 0.958
run_case of 3 --skip-at 1.0 --
o=$(cat "$T/of.json")
[ "$(jget "$o" 'o["overruns"]')" = 1 ] && [ "$(jget "$o" 'o["gaps"]')" = 1 ] ||
	fail "of: overflow not counted as one overrun and one GAP: $o"
[ "$(grep -c 'buffer overflowed after' "$T/of.log")" = 1 ] || fail "of: $(cat "$T/of.log")"
stop_havd

# 5. bad descriptions: exit 2, one line naming the file
bad() {
	local want=$1 rc
	shift
	set +e
	timeout 10 "$A" --backend iio --iio adxl372 --device-id bad "$@" >/dev/null 2>"$T/bad.log"; rc=$?
	set -e
	[ "$rc" = 2 ] || fail "$want: exit $rc (expected 2): $(cat "$T/bad.log")"
	[ "$(wc -l <"$T/bad.log")" = 1 ] && grep -q -- "$want" "$T/bad.log" ||
		fail "expected one line with \"$want\": $(cat "$T/bad.log")"
}
rm -rf "$T/sys" "$T/dev"
$FX make "$T/sys" "$T/dev" --type-y 'be:s12/24>>4'
bad 'in_accel_y_type: "be:s12/24>>4": the storage is not 8, 16, 32 or 64 bits'
$FX make "$T/sys" "$T/dev"
echo 'abc' >"$T/sys/iio:device0/in_accel_scale"
bad 'in_accel_scale: "abc" is not a number'
echo '0.958' >"$T/sys/iio:device0/in_accel_scale"
echo 'x' >"$T/sys/iio:device0/scan_elements/in_accel_z_index"
bad 'in_accel_z_index: "x" is not a scan index'
echo '1' >"$T/sys/iio:device0/scan_elements/in_accel_z_index"
bad 'the same scan index 1'
echo '2' >"$T/sys/iio:device0/scan_elements/in_accel_z_index"
$FX make "$T/sys" "$T/dev" --timestamp
echo 'le:s32/32>>0' >"$T/sys/iio:device0/scan_elements/in_timestamp_type"
bad 'is not a 64-bit timestamp'
echo 'le:s64/64>>0' >"$T/sys/iio:device0/scan_elements/in_timestamp_type"
echo 'fast' >"$T/sys/iio:device0/sampling_frequency"
bad 'sampling_frequency: "fast" is not a number'
echo '1600' >"$T/sys/iio:device0/sampling_frequency"
rm -f "$T/sys/iio:device0"/scan_elements/in_accel_*
bad 'no in_accel_\* scan element'
# a device that is not there: exit 1 (absent, not malformed)
set +e
timeout 10 "$A" --backend iio --iio adxl999 --device-id gone >/dev/null 2>"$T/gone.log"; rc=$?
set -e
[ "$rc" = 1 ] && grep -q 'no device named "adxl999"' "$T/gone.log" || fail "absent: $rc $(cat "$T/gone.log")"
echo ok
