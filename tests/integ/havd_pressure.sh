#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The shared-memory ABI's optional absorber pressure (HAV_SHM_FRAME_PRESSURE) reaches a stream
# device's tuner: a pressure stuck at the stiff 40 kPa while the tuner commands a few hundred
# Pa in tracking is an actuator fault (set-point mode `fault`, latched) that an operator's
# command clears; a pressure havd cannot trust is ignored and counted, and the stream goes on.
. "$(dirname "$0")/havd_common.bash"

"$HAV_BIN/havsim" run --scenario steady --duration 20 --tuner stiff --out "$T/rec.wav" >/dev/null ||
	fail "havsim run"
"$HAV_BIN/havsim" run --scenario steady --duration 10 --tuner stiff --out "$T/rec10.wav" >/dev/null ||
	fail "havsim run"
"$HAV_BIN/havsim" run --scenario steady --duration 3 --tuner stiff --out "$T/rec3.wav" >/dev/null ||
	fail "havsim run"
printf '[daemon]\nsim = off\n[absorber]\nplant = steady\n' >"$T/stream.conf"
start_havd --config "$T/stream.conf"

# now_ms: CLOCK_REALTIME in ms (intervals only)
now_ms() { echo $(($(date +%s%N) / 1000000)); }

# wait_mode DEVICE MODE TRIES: poll set-points until one has MODE; leaves it in $sp
wait_mode() {
	sp=""
	for _ in $(seq "$3"); do
		sp=$("$HAV_BIN/havctl" echo setpoint --device "$1" --json --count 1 --timeout 1 \
			2>/dev/null) || true
		[ -n "$sp" ] && [ "$(jget "$sp" 'o["mode"]')" = "$2" ] && return 0
		sleep 0.1
	done
	return 1
}

# 1. stuck at 40 kPa: tracking commands ~300 Pa, the measured pressure does not follow: FAULT
t0=$(now_ms)
"$FEED" --device stuck-1 --file "$T/rec.wav" --pressure 40000 >"$T/feed1.json" 2>&1 &
FP=$!
wait_mode stuck-1 tracking 80 || fail "stuck-1 never tracking: $sp"
t_track=$(now_ms)
echo "tracking after $((t_track - t0)) ms: $sp"
"$PYTHON" -c 'import json,sys; o = json.loads(sys.argv[1]); sys.exit(0 if o["pressure_pa"] < 2000 else 1)' \
	"$sp" || fail "tracking does not command a soft pressure: $sp"
wait_mode stuck-1 fault 80 || fail "stuck actuator not detected: $sp"
t_fault=$(now_ms)
echo "fault $((t_fault - t_track)) ms after tracking: $sp"
[ $((t_fault - t_track)) -le 5000 ] || fail "fault took $((t_fault - t_track)) ms"
# latched: still FAULT 2 s later (a sensor fault would have cleared after 1 s)
sleep 2
sp=$("$HAV_BIN/havctl" echo setpoint --device stuck-1 --json --count 1 --timeout 2) ||
	fail "no set-point"
[ "$(jget "$sp" 'o["mode"]')" = fault ] || fail "actuator fault not latched: $sp"
# the operator acknowledges it: FAULT ends once the (tuner's) faults have been clear for
# fault_clear_s (1 s), then the supervisor runs again; the pressure is still stuck, so the
# watch trips again act_fault_s after the tuner commands a soft pressure again
"$HAV_BIN/havctl" --device stuck-1 set mode adaptive || fail "set mode adaptive"
t_cmd=$(now_ms)
sp=""
for _ in $(seq 40); do
	sp=$("$HAV_BIN/havctl" echo setpoint --device stuck-1 --json --count 1 --timeout 1 \
		2>/dev/null) || true
	[ -n "$sp" ] && [ "$(jget "$sp" 'o["mode"]')" != fault ] && break
	sleep 0.05
done
t_clear=$(now_ms)
echo "not fault $((t_clear - t_cmd)) ms after the operator's command: $sp"
[ "$(jget "$sp" 'o["mode"]')" != fault ] || fail "operator command did not clear the fault: $sp"
[ $((t_clear - t_cmd)) -le 2500 ] || fail "the fault cleared $((t_clear - t_cmd)) ms after the command"
wait_mode stuck-1 fault 80 || fail "still stuck, but no fault again: $sp"
echo "fault again $(($(now_ms) - t_clear)) ms later"
kill "$FP" 2>/dev/null; wait "$FP" 2>/dev/null || true
sleep 0.3

# 2. the same stream without a pressure: the tuner models it, no fault
"$FEED" --device free-1 --file "$T/rec10.wav" >"$T/feed2.json" 2>&1 &
FP=$!
wait_mode free-1 tracking 80 || fail "free-1 never tracking: $sp"
sleep 1
"$HAV_BIN/havctl" echo setpoint --device free-1 --json --count 5 --timeout 6 >"$T/free.json" ||
	fail "no set-points for free-1"
"$PYTHON" -c 'import json,sys; sys.exit(any(json.loads(l)["mode"] == "fault" for l in open(sys.argv[1])))' \
	"$T/free.json" || fail "fault without a pressure: $(cat "$T/free.json")"
kill "$FP" 2>/dev/null; wait "$FP" 2>/dev/null || true
sleep 0.3

# 3. a pressure beyond 10 MPa is not trusted: ignored (the tuner models it) and counted in
# bad_frames, one per frame; the stream is not disconnected and its dose is whole
b0=$(jget "$("$HAV_BIN/havctl" status --json --timeout 5)" 'o["bad_frames"]')
"$FEED" --device wild-1 --file "$T/rec3.wav" --pressure 2e7 >"$T/feed3.json" 2>&1 ||
	fail "havfeed with a wild pressure: $(cat "$T/feed3.json")"
cat "$T/feed3.json"
grep -q "(wild-1) disconnected" "$T/havd.log" && fail "a wild pressure disconnected the stream"
x=$("$HAV_BIN/havctl" echo exposure --device wild-1 --json --count 1 --timeout 5)
close_to "$(jget "$x" 'o["exposure_time_s"]')" 3.0 0.001 || fail "wild-1 dose incomplete: $x"
# the status is published once a second: wait (up to 5 s) for one made after the stream ended
for _ in $(seq 10); do
	st=$("$HAV_BIN/havctl" status --json --timeout 5)
	b1=$(jget "$st" 'o["bad_frames"]')
	[ $((b1 - b0)) -ge 30000 ] && break
	sleep 0.5
done
echo "bad_frames $b0 -> $b1"
[ $((b1 - b0)) -eq 30000 ] || fail "30000 wild pressures, bad_frames $b0 -> $b1"
[ "$(jget "$st" 'o["rejected"]')" = 0 ] || fail "rejected: $st"
kill -0 "$DPID" || fail "havd died"
stop_havd
echo ok
