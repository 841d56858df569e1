#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Producer -> havd -> DDS subscriber: the published dose equals the offline replay within 0.5 %.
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
out=$("$FEED" --device drill-7 --file "$T/rec.csv" --speed 4) || fail "havfeed failed: $out"
echo "producer: $out"
[ "$(jget "$out" 'o["dropped"]')" = 0 ] || fail "frames dropped"
live=$("$HAV_BIN/havctl" echo exposure --device drill-7 --json --count 1 --timeout 5) || fail "no exposure sample"
echo "havd:    $live"
for k in ahv a8 points; do
	a=$(jget "$live" "o['$k']"); b=$(jget "$offline" "o['$k']")
	close_to "$a" "$b" 0.005 || fail "$k: havd $a vs offline $b (more than 0.5 %)"
done
for ax in x y z; do
	a=$(jget "$live" "o['ahw']['$ax']"); b=$(jget "$offline" "o['ahw']['$ax']")
	close_to "$a" "$b" 0.005 || fail "ahw.$ax: havd $a vs offline $b"
done
close_to "$(jget "$live" 'o["exposure_time_s"]')" 4.0 0.001 || fail "exposure_time_s"
grep -q "producer pid .* (drill-7) detached after 40000 frames" "$T/havd.log" || fail "no detach line"
st=$("$HAV_BIN/havctl" status --json --timeout 5)
echo "status: $st"
[ "$(jget "$st" 'o["drops"]')" = 0 ] || fail "status reports drops"
stop_havd
echo ok
