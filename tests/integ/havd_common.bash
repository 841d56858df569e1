# SPDX-License-Identifier: MIT
# Sourced by tests/integ/havd_*.sh: loopback DDS with a unique tag, temporary dirs, havd control.
set -eu
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
HAV_BIN=${HAV_BIN:-$PWD/$BUILD/bin}
PYTHON=${PYTHON:-python3}
FEED=$PWD/$BUILD/tests/havfeed
# Never run DDS with default Cyclone settings: loopback only, a tag unique to this script run.
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/dds/loopback.xml}
export HAV_DDS_TAG="${HAV_DDS_TAG:-integ-$$-$(date +%s%N)}-$(basename "$0" .sh)-$$"
T=$(mktemp -d /tmp/havd-integ.XXXXXX)
export HAV_RUNTIME_DIR=$T/run HAV_STATE_DIR=$T/state
unset HAV_CONFIG NOTIFY_SOCKET WATCHDOG_USEC WATCHDOG_PID
DPID=""
# Under set -e a failing kill (the job already gone) or wait (a killed job's status) would end
# the trap before the rm: every failing run used to leave its $T behind.
hav_cleanup() {
	[ -z "$DPID" ] || kill -9 "$DPID" 2>/dev/null || true
	jobs -p | xargs -r kill -9 2>/dev/null || true
	wait 2>/dev/null || true
	rm -rf "$T"
}
trap hav_cleanup EXIT

# To stderr: a fail inside $(...) (a helper whose output is captured) must still be seen,
# not end the script silently through set -e.
fail() {
	{
		echo "FAIL: $*"
		echo "--- havd log"; tail -n 40 "$T/havd.log" 2>/dev/null
	} >&2
	exit 1
}

# start_havd ARGS...: run havd in the background, wait for its producer socket and first status.
start_havd() {
	"$HAV_BIN/havd" --state-dir "$HAV_STATE_DIR" --runtime-dir "$HAV_RUNTIME_DIR" "$@" \
		>>"$T/havd.log" 2>&1 &
	DPID=$!
	for _ in $(seq 100); do
		[ -S "$HAV_RUNTIME_DIR/producer.sock" ] && return 0
		kill -0 "$DPID" 2>/dev/null || fail "havd exited at start"
		sleep 0.05
	done
	fail "havd did not create its socket"
}

# stop_havd: SIGTERM, must exit 0 within 2 s.
stop_havd() {
	local t0 rc=0
	t0=$(date +%s%N)
	kill -TERM "$DPID"
	wait "$DPID" || rc=$?
	DPID=""
	[ "$rc" -eq 0 ] || fail "havd exited $rc on SIGTERM"
	local ms=$((($(date +%s%N) - t0) / 1000000))
	[ "$ms" -le 2000 ] || fail "SIGTERM took $ms ms"
	echo "havd stopped in $ms ms"
}

# jget JSON-LINE EXPR: evaluate a python expression on the object `o`.
jget() {
	"$PYTHON" -c 'import json,sys; o=json.loads(sys.argv[1]); print(eval(sys.argv[2]))' "$1" "$2"
}

# close_to A B REL: |A/B - 1| <= REL
close_to() {
	"$PYTHON" -c 'import sys,math; a,b,r=map(float,sys.argv[1:4]); sys.exit(0 if math.isfinite(a) and abs(a-b)<=r*abs(b) else 1)' "$1" "$2" "$3"
}

# havweb_port LOG [PID [SCHEME [ADDR]]]: the port a havweb started with --listen ADDR:0 says it
# serves on (its log line), within 10 s; fails when the havweb PID has exited meanwhile
havweb_port() {
	local log=$1 pid=${2:-} scheme=${3:-http} addr=${4:-127.0.0.1} p=""
	for _ in $(seq 200); do
		p=$(sed -n "s|^havweb: serving $scheme://${addr//./\\.}:\([0-9]*\)/ .*|\1|p" "$log")
		[ -n "$p" ] && break
		[ -z "$pid" ] || kill -0 "$pid" 2>/dev/null || fail "havweb exited: $(cat "$log")"
		sleep 0.05
	done
	[ -n "$p" ] || fail "havweb did not say where it serves: $(cat "$log")"
	echo "$p"
}
