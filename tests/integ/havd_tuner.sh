#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havd --sim closes the tuner's loop on the twin: through the drill's start-up the set-point is
# idle/switched_off (stiff), then TRACKING with the measured |T(f_op)| in the notch (< 0.6, and
# about the rigid handle's 1, < 1.05, if switched on while collaring); manual commands; the
# learned state
# is saved at SIGTERM, loaded at the next start, and a torn or corrupt state file is ignored;
# the [absorber] plant's working axis chooses the channels tracked.
. "$(dirname "$0")/havd_common.bash"

mono() { "$PYTHON" -c 'import time; print(time.monotonic_ns())'; }

cat >"$T/havd.conf" <<CONF
[daemon]
device_id = tunedrill
[sim]
; 2 s idle, 3 s ramp through f_MT, 5 s collaring at 23 Hz, 1 s to 33 Hz (scenarios/startup.ini)
scenario = startup
perturb = 0.1
seed = 3
CONF
t0=$(mono)
start_havd --config "$T/havd.conf" --sim
# every set-point for 20 s (published on each state change and pressure step, else at 1 Hz):
# the switch-on comes at about 11 s, so 20 s leave 8 s of tracking to judge
"$HAV_BIN/havctl" echo setpoint --device tunedrill --json --stamp --count 100000 --timeout 20 \
	>"$T/sp.jsonl" || true
grep -q "tunedrill: no learned tuner state yet" "$T/havd.log" || fail "no 'no state' line"
# The pressure must stay within the actuator's limits [p_min, p_max] = [0, 45 kPa].
"$PYTHON" - "$T/sp.jsonl" "$t0" <<'PY' || fail "closed loop"
import json, math, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
t0 = int(sys.argv[2])
for r in rows:
    r["t"] = (r["rx_mono_ns"] - t0) * 1e-9
modes = [r["mode"] for r in rows]
assert rows, "no set-points"
assert all(0.0 <= r["pressure_pa"] <= 45000.0 for r in rows), "pressure out of limits"
assert "tracking" in modes, "never tracking: %s" % sorted(set(modes))
first = next(r for r in rows if r["mode"] == "tracking")
on = next(i for i, m in enumerate(modes) if m in ("tracking", "hold"))  # the switch-on
before = modes[:on]
# start-up protection: stiff (idle / switched off at 40 kPa) while the drill passes f_MT
# (~19 Hz on the tuned branch, during the 2..5 s ramp); on only from ~1.15 f_MT
assert before and set(before) <= {"idle", "switched_off"}, before
assert all(r["pressure_pa"] >= 39000 for r in rows[:on]), "not stiff before switch-on"
# (the ramp reaches 1.15 f_MT ~ 22.7 Hz at ~4.1 s; the tracker and the 0.2 s confirmation
# follow it)
assert rows[on]["t"] > 4.5, "switched on during the ramp at %.1f s" % rows[on]["t"]
assert rows[on]["f_op_hz"] >= 21.0, "switched on at f_op %.2f Hz" % rows[on]["f_op_hz"]
# the outcome, measured by the daemon's own estimator (|T| body -> handle at f_op, coherent
# estimates only, gamma^2 >= 0.8): tracking at 33 Hz (after 12 s) sits in the notch, far below
# the rigid handle's 1; switched on while collaring at 23 Hz (5.5..10 s), about 1 (0.92-1.0
# measured), below the ~1.12 of the stiff state there
def coherent(rs):
    return [r["transmissibility"] for r in rs if r.get("coherence") is not None and
            r["coherence"] >= 0.8 and r["transmissibility"] is not None and
            math.isfinite(r["transmissibility"])]
late = [r for r in rows if r["t"] >= 12.0 and r["mode"] in ("tracking", "hold")]
assert len(late) >= 5, "too few set-points after 12 s: %d" % len(late)
tuned = coherent(late)
assert tuned, "no coherent |T| after 12 s"
t_tuned = sum(tuned) / len(tuned)
assert t_tuned < 0.6, "|T| %.3f while tracking at 33 Hz" % t_tuned
collar = coherent([r for r in rows if 5.5 <= r["t"] <= 10.0 and r["mode"] in ("tracking", "hold")])
t_collar = sum(collar) / len(collar) if collar else float("nan")
if rows[on]["t"] < 9.0:  # switched on while collaring: judged there, on real estimates
    assert len(collar) >= 2, "switched on at %.2f s but %d coherent estimates while collaring" % (
        rows[on]["t"], len(collar))
    assert t_collar < 1.05, "|T| %.3f tuned while collaring" % t_collar
# the target: the least |T(f_op)|, with the rubber's damping f_I ~0.85-0.9 f_op
det = [r["target_f_i_hz"] / r["f_op_hz"] for r in late]
assert all(math.isfinite(e) and 0.7 <= e <= 0.95 for e in det), det
assert all(0 < r["pressure_pa"] < 2000 for r in late), "tuned pressure off the softening branch"
tr = [r for r in late if r["mode"] == "tracking"]
assert tr and max(r["confidence"] for r in tr) > 0, "no confidence while tracking"
print("switch-on (%s) %.2f s at f_op %.2f Hz, tracking %.2f s after start; after 12 s: %d "
      "set-points, target f_I / f_op %.3f..%.3f, pressure %.0f..%.0f Pa, measured |T| %.3f; "
      "tuned while collaring |T| %.3f (%d estimates), modes %s" % (
          rows[on]["mode"], rows[on]["t"], rows[on]["f_op_hz"], first["t"], len(late),
          min(det), max(det), min(r["pressure_pa"] for r in late),
          max(r["pressure_pa"] for r in late), t_tuned, t_collar, len(collar),
          sorted(set(r["mode"] for r in late))))
PY
grep -q "tunedrill: tuner tracking" "$T/havd.log" || fail "no tracking log line"

# manual override: shows in the next set-point; back to adaptive resumes the tuner
"$HAV_BIN/havctl" --device tunedrill set mode manual || fail "set mode manual"
"$HAV_BIN/havctl" --device tunedrill set pressure 500 || fail "set pressure"
sleep 0.3
sp=$("$HAV_BIN/havctl" echo setpoint --device tunedrill --json --count 1 --timeout 5)
echo "manual: $sp"
[ "$(jget "$sp" 'o["mode"]')" = manual ] || fail "mode after set mode manual: $sp"
close_to "$(jget "$sp" 'o["pressure_pa"]')" 500 0 || fail "manual pressure: $sp"
[ "$(jget "$sp" 'o["target_f_i_hz"]')" = None ] || fail "a target while manual: $sp"
# beyond p_max: clamped (havctl sees the held pressure differ and exits 1)
rc=0; "$HAV_BIN/havctl" --device tunedrill set pressure 1e6 --timeout 2 2>"$T/err" || rc=$?
[ "$rc" = 1 ] && grep -q "held at 45000 Pa" "$T/err" || fail "set pressure 1e6: exit $rc $(cat "$T/err")"
sp=$("$HAV_BIN/havctl" echo setpoint --device tunedrill --json --count 1 --timeout 5)
close_to "$(jget "$sp" 'o["pressure_pa"]')" 45000 0 || fail "not clamped to p_max: $sp"
"$HAV_BIN/havctl" --device tunedrill set mode off || fail "set mode off"
sleep 0.3
sp=$("$HAV_BIN/havctl" echo setpoint --device tunedrill --json --count 1 --timeout 5)
[ "$(jget "$sp" 'o["mode"]')" = off ] || fail "mode off: $sp"
close_to "$(jget "$sp" 'o["pressure_pa"]')" 40000 0 || fail "off is the stiff state: $sp"
"$HAV_BIN/havctl" --device tunedrill set mode adaptive || fail "set mode adaptive"
sleep 0.3
sp=$("$HAV_BIN/havctl" echo setpoint --device tunedrill --json --count 1 --timeout 5)
case "$(jget "$sp" 'o["mode"]')" in switched_off|hold|tracking) ;; *) fail "adaptive: $sp" ;; esac
stop_havd
state=$HAV_STATE_DIR/tuner-tunedrill.state
[ -s "$state" ] || fail "no tuner state file"
[ ! -e "$HAV_STATE_DIR/.tuner-tunedrill.state.tmp" ] || fail "temporary file left"

# restart with the same state directory: the learned state is loaded
start_havd --config "$T/havd.conf" --sim
"$HAV_BIN/havctl" echo exposure --device tunedrill --json --count 1 --timeout 5 >/dev/null ||
	fail "no exposure after restart"
line=$(grep "tunedrill: learned tuner state loaded" "$T/havd.log") || fail "state not loaded"
echo "$line"
n=$(sed -n 's/.*loaded (\([0-9]*\) measurements learned.*/\1/p' <<<"$line")
[ "${n:-0}" -gt 0 ] || fail "nothing learned in the saved state: $line"
stop_havd

# a corrupt state file (one flipped byte), then a torn one: ignored with a warning, havd runs
cp "$state" "$T/good.state"
printf '\x5a' | dd of="$state" bs=1 seek=200 conv=notrunc status=none
: >"$T/havd.log"
start_havd --config "$T/havd.conf" --sim
"$HAV_BIN/havctl" echo exposure --device tunedrill --json --count 2 --timeout 5 >/dev/null ||
	fail "no exposure with a corrupt state file"
grep -q "tunedrill: learned tuner state ignored: .*CRC mismatch (corrupt): starting from the nominal map" \
	"$T/havd.log" || fail "no warning for the corrupt file"
grep -q "state loaded" "$T/havd.log" && fail "a corrupt state was loaded"
stop_havd
head -c 150 "$T/good.state" >"$state"
: >"$T/havd.log"
start_havd --config "$T/havd.conf" --sim
"$HAV_BIN/havctl" echo exposure --device tunedrill --json --count 2 --timeout 5 >/dev/null ||
	fail "no exposure with a torn state file"
grep -q "tunedrill: learned tuner state ignored: .*torn: 150 bytes" "$T/havd.log" ||
	fail "no warning for the torn file"
stop_havd
# the file is whole again after a clean stop
start_havd --config "$T/havd.conf" --sim
sleep 0.5
stop_havd
grep -q "learned tuner state ignored" <(tail -n 6 "$T/havd.log") && fail "state not rewritten"
grep "HAVTSF01" -q "$state" || fail "state file not rewritten"
# a stream device gets a tuner on the [absorber] plant's nominal absorber; its state is saved
# when the stream detaches (the RT thread's final hand-over)
"$HAV_BIN/havsim" run --scenario steady --duration 5 --tuner stiff --out "$T/rec.wav" >/dev/null ||
	fail "havsim run"
printf '[daemon]\ndevice_id = tunedrill\nsim = off\n[absorber]\nplant = steady\n' >"$T/stream.conf"
: >"$T/havd.log"
start_havd --config "$T/stream.conf"
"$FEED" --device rig-1 --file "$T/rec.wav" --seconds 5 >"$T/feed.json" 2>&1 &
FP=$!
sp=""
for _ in $(seq 40); do
	sp=$("$HAV_BIN/havctl" echo setpoint --device rig-1 --json --count 1 --timeout 1 2>/dev/null) || true
	[ -n "$sp" ] && [ "$(jget "$sp" 'o["mode"]')" = tracking ] && break
	sleep 0.2
done
echo "stream: $sp"
[ "$(jget "$sp" 'o["mode"]')" = tracking ] || fail "stream device not tracking: $sp"
# (a recording does not follow the commands: only the target is judged, the least-|T| one)
"$PYTHON" -c 'import json,sys; o = json.loads(sys.argv[1]); r = o["target_f_i_hz"] / o["f_op_hz"]
sys.exit(0 if 0.8 <= r <= 0.95 else 1)' "$sp" || fail "stream target: $sp"
wait "$FP" || fail "havfeed: $(cat "$T/feed.json")"
sleep 0.5
[ -s "$HAV_STATE_DIR/tuner-rig-1.state" ] || fail "no state file for the stream after its detach"
stop_havd
grep -q "rig-1: no learned tuner state yet" "$T/havd.log" || fail "stream tuner not made"

# the absorber's working axis ([twin] working_axis of the [absorber] plant) is the axis havd
# tracks and reads T on: a drill mounted along x with nothing on z is tracked with
# working_axis = x, and never switched on with the default z; a stream without body x (the
# absorber's axis) has no transmissibility and its device no tuner (not one reading T across
# two axes, which would switch on open-loop and hold)
sed -e '/^working_axis/d' tests/support/steady-x.ini >"$T/steady-xz.ini"
"$HAV_BIN/havsim" run --scenario tests/support/steady-x.ini --duration 5 --tuner stiff \
	--out "$T/rec-x.wav" >/dev/null || fail "havsim run (x)"
# A sensor axis broken for good (every sample NaN) is the tuner's fault only on the working
# axis's body or handle channel: with the handle's y broken the tuner on x still tracks (the
# dose leaves those spans out); with the body's x broken it is `fault` throughout (before,
# any handle channel's fault was the tuner's and the body's working axis's not)
for axis in x z no-body-x broken-y broken-body-x; do
	plant="$PWD/tests/support/steady-x.ini" chans=()
	[ "$axis" = z ] && plant="$T/steady-xz.ini"
	[ "$axis" = no-body-x ] && chans=(--channels x,y,z,-,body_y,body_z)
	[ "$axis" = broken-y ] && chans=(--broken y)
	[ "$axis" = broken-body-x ] && chans=(--broken body_x)
	printf '[daemon]\ndevice_id = tunedrill\nsim = off\n[absorber]\nplant = %s\n' "$plant" \
		>"$T/axis.conf"
	: >"$T/havd.log"
	# each case from the nominal map: the recording does not follow the commands (its
	# absorber stays stiff), so what an earlier case learned of it would keep this one off
	rm -f "$HAV_STATE_DIR/tuner-rig-x.state"
	start_havd --config "$T/axis.conf"
	"$FEED" --device rig-x --file "$T/rec-x.wav" "${chans[@]}" --seconds 5 >"$T/feed.json" 2>&1 &
	FP=$!
	modes="" ex=""
	for i in $(seq 25); do
		sp=$("$HAV_BIN/havctl" echo setpoint --device rig-x --json --count 1 --timeout 1 \
			2>/dev/null) || true
		[ -n "$sp" ] && modes="$modes $(jget "$sp" 'o["mode"]')"
		# the dose's side of a broken handle axis, while it streams
		[ "$i" = 15 ] && ex=$("$HAV_BIN/havctl" echo exposure --device rig-x --json --count 1 \
			--timeout 2 2>/dev/null)
		sleep 0.2
	done
	if [ "$axis" = broken-y ]; then
		# every span left out: the dose's time is what havd restored at its start, no more
		restored=$(sed -n 's/.*rig-x: restored today.s dose (\([0-9.]*\) s counted).*/\1/p' \
			"$T/havd.log")
		"$PYTHON" -c 'import json,sys; o = json.loads(sys.argv[1])
sys.exit(0 if "nonfinite" in o["flags"] and o["excluded_s"] >= 1.0 and
         abs(o["exposure_time_s"] - float(sys.argv[2])) < 0.05 else 1)' "$ex" "${restored:-nan}" ||
			fail "broken-y: the spans not left out of the dose (restored ${restored:-?} s): $ex"
	fi
	wait "$FP" || fail "havfeed ($axis): $(cat "$T/feed.json")"
	stop_havd
	echo "working axis $axis: modes$modes"
	# z: the tuner never on; no-body-x: no tuner, the absorber's configured mode throughout;
	# broken-body-x: the sensor fault throughout
	ok_modes="idle switched_off"
	[ "$axis" = no-body-x ] && ok_modes=adaptive
	[ "$axis" = broken-body-x ] && ok_modes=fault
	case "$axis:$modes" in
	x:*tracking* | broken-y:*tracking*) ;;
	x:* | broken-y:*) fail "$axis: never tracking:$modes" ;;
	*)
		for m in $modes; do
			case " $ok_modes " in *" $m "*) ;;
			*) fail "$axis: $m (expected only $ok_modes):$modes" ;;
			esac
		done
		;;
	esac
	[ -n "$modes" ] || fail "working axis $axis: no set-point"
	if [ "$axis" = no-body-x ]; then
		grep -q "rig-x: no body_x or no handle x (the absorber's working axis): no transmissibility, no tuner" \
			"$T/havd.log" || fail "no 'no tuner' line without body x: $(grep rig-x "$T/havd.log")"
	fi
done

# an unknown scenario is a configuration error (exit 2, naming the key)
printf '[sim]\nscenario = no-such-scenario\n' >"$T/bad.conf"
rc=0; "$HAV_BIN/havd" --config "$T/bad.conf" --check-config 2>"$T/err" || rc=$?
[ "$rc" = 2 ] || fail "unknown scenario exit $rc"
grep -q '\[sim\] scenario: scenario "no-such-scenario" not found' "$T/err" || fail "message: $(cat "$T/err")"
echo ok
