#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havfleet at site scale (issue #13): partials of 1000 devices and 300 operators at 10 Hz each
# (10 000 samples/s) published on loopback DDS; the latency from a partial's write to the first
# person's day that shows it, and havfleet's CPU, against a ddsperf baseline measured in the
# same run (ping-pong round trip at 1000 Hz of 256-byte samples, and ddsperf's own CPU relaying
# the same 10 000 samples/s). Targets: p99 <= 50 ms, CPU < 20 % of a core. Exit 1 when badly
# missed: no day reflected, p99 > 100 ms, or CPU > 40 %.
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
HAV_BIN=${HAV_BIN:-$PWD/$BUILD/bin}
PYTHON=${PYTHON:-python3}
FF=$PWD/$BUILD/tests/fleetfeed
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/dds/loopback.xml}
export HAV_DDS_TAG="${HAV_DDS_TAG:-bench-$$-$(date +%s%N)}-fleet"
export HAV_TOPIC_PREFIX=bfl_
T=$(mktemp -d /tmp/hav-bench-fleet.XXXXXX)
trap 'jobs -p | xargs -r kill -9 2>/dev/null; wait 2>/dev/null; rm -rf "$T"' EXIT
NDEV=${HAV_BENCH_FLEET_DEVICES:-1000}
NOP=${HAV_BENCH_FLEET_OPERATORS:-300}
HZ=${HAV_BENCH_FLEET_HZ:-10}
SECS=${HAV_BENCH_FLEET_SECONDS:-10}
TCK=$(getconf CLK_TCK)
cpu_of() { awk '{print $14 + $15}' "/proc/$1/stat"; }

# 1. DDS baselines on the same configuration
b99="" bcpu=""
if command -v ddsperf >/dev/null; then
	timeout 8 ddsperf -D 6 pong >"$T/pong.log" 2>&1 &
	timeout 8 ddsperf -D 5 ping 1000Hz size 256 >"$T/ping.log" 2>&1
	base=$(grep ' size ' "$T/ping.log" | tail -n 1)
	b50=$(sed -n 's/.* 50% \([0-9.]*\)us.*/\1/p' <<<"$base")
	b99=$(sed -n 's/.* 99% \([0-9.]*\)us.*/\1/p' <<<"$base")
	echo "ddsperf ping-pong (1000 Hz, 256 B, loopback): p50 ${b50:-?} us  p99 ${b99:-?} us"
	wait
	# ddsperf relaying the load's rate: a subscriber's CPU for 10 000 samples/s of 256 B
	rate=$((NDEV * HZ))
	ddsperf -D $((SECS + 2)) sub >"$T/sub.log" 2>&1 & # its own PID: no timeout wrapper
	SP=$!
	sleep 1
	c0=$(cpu_of "$SP")
	timeout $((SECS + 2)) ddsperf -D "$SECS" pub "${rate}Hz" size 256 >"$T/pub.log" 2>&1 &
	sleep "$SECS"
	c1=$(cpu_of "$SP" 2>/dev/null || echo "$c0")
	bcpu=$("$PYTHON" -c "print('%.1f' % (100.0 * ($c1 - $c0) / $TCK / $SECS))")
	echo "ddsperf subscriber at $rate samples/s: ${bcpu} % of a core"
	wait 2>/dev/null
else
	echo "ddsperf not installed: no DDS baseline"
fi

# 2. havfleet under the load
"$HAV_BIN/havfleet" --duration $((SECS + 20)) 2>"$T/fleet.log" &
FP=$!
sleep 1
c0=$(cpu_of "$FP")
t0=$(date +%s.%N)
"$FF" load "$NDEV" "$NOP" "$HZ" "$SECS" >"$T/load.json" 2>"$T/load.err" || true
c1=$(cpu_of "$FP")
t1=$(date +%s.%N)
kill "$FP" 2>/dev/null
wait "$FP" 2>/dev/null
cat "$T/load.json"
"$PYTHON" - "$T/load.json" "$c0" "$c1" "$t0" "$t1" "$TCK" "${b99:-nan}" "${bcpu:-nan}" \
	"$NDEV" "$NOP" "$HZ" <<'PY'
import json, math, sys
try:
    r = json.load(open(sys.argv[1]))
except Exception:
    print("no result from the load: havfleet reflected nothing"); sys.exit(1)
c0, c1, t0, t1, tck, b99, bcpu = map(float, sys.argv[2:9])
ndev, nop, hz = sys.argv[9:12]
cpu = 100.0 * (c1 - c0) / tck / (t1 - t0)
print("load: %s devices, %s operators, %s Hz: %d partials sent, %d reflected in people's days"
      % (ndev, nop, hz, r["sent"], r["reflected"]))
print("havfleet latency partial -> person's day: p50 %.1f ms  p99 %.1f ms  max %.1f ms"
      % (r["p50_ms"], r["p99_ms"], r["max_ms"]))
if math.isfinite(b99):
    print("  = %.0f x the ddsperf round trip's p99 (%.2f ms)" % (r["p99_ms"] / (b99 / 1000), b99 / 1000))
print("havfleet CPU: %.1f %% of a core" % cpu, end="")
print(" (= %.1f x ddsperf's subscriber at the same rate, %.1f %%)" % (cpu / bcpu, bcpu)
      if math.isfinite(bcpu) and bcpu > 0 else "")
print("latency target (p99 <= 50 ms): %s" % ("met" if r["p99_ms"] <= 50 else "missed"))
print("CPU target (< 20 %% of a core): %s" % ("met" if cpu < 20 else "missed"))
bad = []
if r["reflected"] == 0: bad.append("no partial reflected")
if not r["p99_ms"] <= 100: bad.append("p99 %.1f ms is more than twice the target" % r["p99_ms"])
if cpu > 40: bad.append("CPU %.1f %% is more than twice the target" % cpu)
for b in bad: print("BADLY MISSED: " + b)
sys.exit(1 if bad else 0)
PY
