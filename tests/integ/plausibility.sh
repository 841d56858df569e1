#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# One rule for sample plausibility (issue 12, defect 10): a recording with samples of 2e6 and
# 3e38 m/s^2 (finite floats beyond HAV_VALIDITY_ABS_MAX, 1e6) gives offline (havreplay) and
# streamed into havd (the test producer) the same flags, nonfinite and settling, and the same
# dose to 1e-6 (bit for bit in the pipeline; the JSON prints 9 digits). Before, havreplay took
# them for data (dc_shift, a_hv 1.43465; 3e38 gave a_hv 1.1e38) and havd for NaN.
. "$(dirname "$0")/havd_common.bash"

# 4 s at 10 kHz, six channels; implausible samples on handle x, y, z and on body z
"$PYTHON" - "$T/rec.csv" <<'PY'
import math, sys
bad = {12345: (0, "2e6"), 23457: (1, "-2e6"), 30001: (2, "3e38"), 30002: (5, "-3e38")}
with open(sys.argv[1], "w") as f:
    f.write("t,x,y,z,body_x,body_y,body_z\n")
    for i in range(40000):
        t = i / 10000.0
        s = 8 * math.sin(2 * math.pi * 63 * t) + 3 * math.sin(2 * math.pi * 250 * t)
        v = ["%.6f" % x for x in (s, 0.5 * s, 0.25 * s, 3 * s, s, s)]
        if i in bad:
            v[bad[i][0]] = bad[i][1]
        f.write("%.6f,%s\n" % (t, ",".join(v)))
PY
offline=$("$HAV_BIN/havreplay" --json "$T/rec.csv") || fail "havreplay failed"
echo "offline: $offline"
[ "$(jget "$offline" '",".join(o["flags"])')" = "nonfinite,settling" ] || fail "offline flags"
# three 0.1-s spans hold an implausible handle sample, each followed by 0.2 s of settling
close_to "$(jget "$offline" 'o["included_s"]')" 3.1 1e-9 || fail "offline included_s"
# the sines' a_hw (x: 8 and 3 m/s^2 peak, weighted at 63 and 250 Hz) stays where it is
close_to "$(jget "$offline" 'o["ahv"]')" 1.675 0.01 || fail "offline a_hv"

start_havd
out=$("$FEED" --device plaus-1 --file "$T/rec.csv" --speed 4) || fail "havfeed failed: $out"
echo "producer: $out"
[ "$(jget "$out" 'o["dropped"]')" = 0 ] || fail "frames dropped"
for _ in $(seq 40); do grep -q "(plaus-1) detached" "$T/havd.log" && break; sleep 0.05; done
live=$("$HAV_BIN/havctl" echo exposure --device plaus-1 --json --count 1 --timeout 5) ||
	fail "no exposure sample"
echo "havd:    $live"
[ "$(jget "$live" 'o["span_index"]')" = 39 ] || fail "not the last span: $live"
# havd's exposure time is the time counted; the offline report's, the recording's length
close_to "$(jget "$live" 'o["exposure_time_s"]')" "$(jget "$offline" 'o["included_s"]')" 1e-9 ||
	fail "exposure_time_s: havd vs offline included_s"
counted=$("$HAV_BIN/havreplay" --json --exposure-time 3.1s "$T/rec.csv") || fail "havreplay 3.1s"
for k in ahv a8 points; do
	a=$(jget "$live" "o['$k']"); b=$(jget "$counted" "o['$k']")
	close_to "$a" "$b" 1e-6 || fail "$k: havd $a vs offline $b"
done
for ax in x y z; do
	a=$(jget "$live" "o['ahw']['$ax']"); b=$(jget "$offline" "o['ahw']['$ax']")
	close_to "$a" "$b" 1e-6 || fail "ahw.$ax: havd $a vs offline $b"
done
# the same bits; havctl names bit 5 "guard" where havreplay (dsp/validity) says "settling"
seen=$(jget "$live" '",".join(o["flags_seen"])')
[ "$seen" = "nonfinite,guard" ] || [ "$seen" = "nonfinite,settling" ] || fail "havd's flags seen are not nonfinite and settling: $seen"
stop_havd
echo ok
