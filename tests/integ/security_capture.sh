#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Nothing in clear on the wire: the loopback traffic of a secured run (havd --sim publishing
# for a device id the test chose, a supervisor reading the exposure) holds neither that id
# nor the A(8) value the supervisor received; the same check on a plain run finds both (so
# the check can fail). Captured with an AF_PACKET socket on lo (tests/support/lo_capture.py);
# SKIP where raw sockets are not permitted.
. "$(dirname "$0")/havd_common.bash"
. "$(dirname "$0")/security_common.bash"
CAP="$PYTHON tests/support/lo_capture.py"
rc=0
$CAP capture "$T/probe" 0.1 >"$T/probe.log" || rc=$?
[ "$rc" = 77 ] && { cat "$T/probe.log"; exit 77; }
[ "$rc" = 0 ] || fail "capture: $(cat "$T/probe.log")"
make_sites

# run WHO HAVD-ID: capture while havd publishes for a fresh device id DEV and WHO reads it;
# A8: the last A(8) WHO received, as havctl --json prints it
run() {
	local cpid
	DEV="cap$1$RANDOM$RANDOM"
	$CAP capture "$T/$1.cap" 6 >"$T/$1.caplog" &
	cpid=$!
	sleep 0.3
	as "$2" start_havd --sim --device-id "$DEV"
	as "$1" "$HAV_BIN/havctl" --device "$DEV" echo exposure --json --count 8 --timeout 5 \
		>"$T/$1.json" || fail "$1: no exposure samples"
	stop_havd >/dev/null
	wait "$cpid" || fail "capture: $(cat "$T/$1.caplog")"
	A8=$(tail -n 1 "$T/$1.json" | sed -n 's/.*"a8":\([^,}]*\).*/\1/p')
	[ -n "$A8" ] || fail "no a8 in $(tail -n 1 "$T/$1.json")"
}

run plain plain
pdev=$DEV pa8=$A8
found=$($CAP find "$T/plain.cap" "$pdev" "$pa8")
echo "plain run: $(tr '\n' ' ' <<<"$found")"
grep -q "^$pdev: found" <<<"$found" || fail "plain run: the device id is not in the capture"
grep -q "^$pa8: found" <<<"$found" || fail "plain run: the A(8) is not in the capture"

run ops havd1
sdev=$DEV sa8=$A8
found=$($CAP find "$T/ops.cap" "$sdev" "$sa8")
echo "secured run: $(tr '\n' ' ' <<<"$found")"
grep -q "^$sdev: absent" <<<"$found" || fail "secured run: the device id is in clear"
grep -q "^$sa8: absent" <<<"$found" || fail "secured run: the A(8) is in clear"
[ "$(stat -c %s "$T/ops.cap")" -gt 20000 ] || fail "secured run: hardly any traffic captured"
echo "security_capture: all ok"
