#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Producer -> havd -> DDS subscriber: the published dose equals the offline replay within 0.5 %.
# The subscriber joins late, as a dashboard started after the shift does: it is started 2 s
# after the streams have ended (havd publishes nothing more for them), and the exposure topic's
# QoS (transient-local, keep-last 1 per device) must hand it each device's final dose, once.
. "$(dirname "$0")/havd_common.bash"

# A 4-s, 10-kHz six-channel recording: a 63-Hz handle sine plus a 250-Hz component, in CSV.
"$PYTHON" - "$T/rec.csv" <<'PY'
import math, sys
with open(sys.argv[1], "w") as f:
    f.write("t,x,y,z,body_x,body_y,body_z\n")
    for i in range(40000):
        t = i / 10000.0
        s = 8 * math.sin(2 * math.pi * 63 * t) + 3 * math.sin(2 * math.pi * 250 * t)
        f.write("%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n" % (t, s, 0.5 * s, 0.25 * s, 3 * s, s, s))
PY
offline=$("$HAV_BIN/havreplay" --json "$T/rec.csv") || fail "havreplay failed"
echo "offline: $offline"

start_havd
# a second device first (2 s of an 80-Hz sine), then the recording as drill-7
out8=$("$FEED" --device drill-8 --seconds 2 --speed 4 --sine 10:80) || fail "havfeed drill-8: $out8"
out=$("$FEED" --device drill-7 --file "$T/rec.csv" --speed 4) || fail "havfeed failed: $out"
echo "producer: $out"
[ "$(jget "$out" 'o["dropped"]')" = 0 ] || fail "frames dropped"
for _ in $(seq 40); do grep -q "(drill-7) detached" "$T/havd.log" && break; sleep 0.05; done
grep -q "producer pid .* (drill-8) detached after 20000 frames" "$T/havd.log" || fail "drill-8 not detached"
grep -q "producer pid .* (drill-7) detached after 40000 frames" "$T/havd.log" || fail "no detach line"
# both streams are over and their last spans published (the publisher polls every 20 ms)
sleep 2
# the late joiner: a new participant, every exposure sample it is given within 3 s
all=$("$HAV_BIN/havctl" echo exposure --json --timeout 3) || fail "late joiner: havctl failed"
echo "late joiner got $(wc -l <<<"$all") samples (the daemon's own simulated device among them)"
"$PYTHON" - "$all" <<'PY' || fail "late joiner: not one final sample per ended stream:
$all"
import json, sys
rows = [json.loads(l) for l in sys.argv[1].splitlines() if l]
for dev in ("drill-7", "drill-8"):
    n = sum(r["device_id"] == dev for r in rows)
    # what a late joiner is replayed is the writer's transient-local history, per instance:
    # Cyclone keeps it by the durability_service history (default keep-last 1), not by the
    # HISTORY QoS (a writer with KEEP_LAST 4 still replays 1 sample per device)
    assert n == 1, "%s: %d samples (transient-local, keep-last 1 per device gives 1)" % (dev, n)
PY
live=$(grep '"device_id":"drill-7"' <<<"$all")
l8=$(grep '"device_id":"drill-8"' <<<"$all")
echo "havd:    $live"
echo "drill-8: $l8"
# the final span of each (0.1-s spans: 20 and 40 of them)
[ "$(jget "$l8" 'o["span_index"]')" = 19 ] || fail "drill-8: not its last span: $l8"
[ "$(jget "$live" 'o["span_index"]')" = 39 ] || fail "drill-7: not its last span: $live"
close_to "$(jget "$l8" 'o["exposure_time_s"]')" 2.0 0.001 || fail "drill-8: not its final dose: $l8"
close_to "$(jget "$l8" 'o["ahv"]')" "$("$FEED" --expect --sine 10:80)" 0.01 || fail "drill-8 a_hv: $l8"
for k in ahv a8 points; do
	a=$(jget "$live" "o['$k']"); b=$(jget "$offline" "o['$k']")
	close_to "$a" "$b" 0.005 || fail "$k: havd $a vs offline $b (more than 0.5 %)"
done
for ax in x y z; do
	a=$(jget "$live" "o['ahw']['$ax']"); b=$(jget "$offline" "o['ahw']['$ax']")
	close_to "$a" "$b" 0.005 || fail "ahw.$ax: havd $a vs offline $b"
done
close_to "$(jget "$live" 'o["exposure_time_s"]')" 4.0 0.001 || fail "exposure_time_s"
st=$("$HAV_BIN/havctl" status --json --timeout 5)
echo "status: $st"
[ "$(jget "$st" 'o["drops"]')" = 0 ] || fail "status reports drops"
stop_havd
echo ok
