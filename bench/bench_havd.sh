#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havd end to end: latency (sample written -> exposure sample received by a DDS subscriber)
# against a ddsperf ping-pong on the same loopback configuration measured in this run; CPU per
# 10 kHz six-channel stream; RSS. Exit 1 when a target is badly missed.
# The subscriber is the measuring instrument and runs at SCHED_FIFO 1 where chrt may, as in
# bench_ingest.sh (HAV_BENCH_SUB_RT=0: normal priority). Traced on 2026-12-24 with it at normal
# priority: the 8 streams' last spans, which end together, arrived 3-4 ms late (the p99 of the
# run's ~950 samples is its 10th worst, so those 8 decided it), all of it after havd's
# dds_write (sample -> publication 0.1-0.3 ms, each write <= 40 us) while the 8 producer
# processes exit on the same 2 cores. Each latency is printed split at the sample's source
# timestamp (havd's dds_write, havctl echo --stamp's src_mono_ns).
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
HAV_BIN=${HAV_BIN:-$PWD/$BUILD/bin}
PYTHON=${PYTHON:-python3}
FEED=$PWD/$BUILD/tests/havfeed
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/dds/loopback.xml}
export HAV_DDS_TAG="${HAV_DDS_TAG:-bench-$$-$(date +%s%N)}-havd"
T=$(mktemp -d /tmp/havd-bench.XXXXXX)
export HAV_RUNTIME_DIR=$T/run HAV_STATE_DIR=$T/state
DPID=""
trap '[ -n "$DPID" ] && kill -9 $DPID 2>/dev/null; jobs -p | xargs -r kill -9 2>/dev/null; wait 2>/dev/null; rm -rf "$T"' EXIT
NPROD=${HAV_BENCH_PRODUCERS:-8}
SECS=${HAV_BENCH_SECONDS:-12}
SPAN=0.1
SUB_RT=""
if [ "${HAV_BENCH_SUB_RT:-1}" != 0 ] && chrt -f 1 true 2>/dev/null; then
	SUB_RT="chrt -f 1"
fi

# 1. DDS baseline: ddsperf ping-pong at 100 Hz on the same configuration.
if command -v ddsperf >/dev/null; then
	timeout 12 ddsperf -D 7 pong >"$T/pong.log" 2>&1 &
	timeout 12 ddsperf -D 5 ping 100Hz >"$T/ping.log" 2>&1
	base=$(grep ' size ' "$T/ping.log" | tail -n 1)
	b50=$(sed -n 's/.* 50% \([0-9.]*\)us.*/\1/p' <<<"$base")
	b99=$(sed -n 's/.* 99% \([0-9.]*\)us.*/\1/p' <<<"$base")
	bmax=$(sed -n 's/.* max \([0-9.]*\)us.*/\1/p' <<<"$base")
	echo "ddsperf ping-pong (100 Hz, loopback): p50 ${b50:-?} us  p99 ${b99:-?} us  max ${bmax:-?} us"
else
	b50=""; echo "ddsperf not installed: no DDS baseline"
fi

# 2. havd idle (no simulation): its own CPU floor.
printf "[daemon]\nsim = off\n[pipeline]\nspan_s = %s\n[rt]\nperiod_ms = %s\n" "$SPAN" "${HAV_BENCH_PERIOD_MS:-1}" >"$T/bench.conf"
"$HAV_BIN/havd" --config "$T/bench.conf" >"$T/havd.log" 2>&1 &
DPID=$!
for _ in $(seq 100); do [ -S "$HAV_RUNTIME_DIR/producer.sock" ] && break; sleep 0.05; done
cpu() { awk '{print $14 + $15}' "/proc/$DPID/stat"; }
hz=$(getconf CLK_TCK)
sleep 1
c0=$(cpu); sleep 3; c1=$(cpu)
idle=$("$PYTHON" -c "print(($c1 - $c0) / $hz / 3 * 100)")

# 3. NPROD producers at 10 kHz x 6 channels, paced; a subscriber stamps every exposure sample.
echo "subscriber: $([ -n "$SUB_RT" ] && echo "SCHED_FIFO 1 (chrt)" || echo "normal priority")"
$SUB_RT "$HAV_BIN/havctl" echo exposure --json --stamp --timeout $((SECS + 4)) >"$T/rx.jsonl" 2>"$T/rx.err" &
sub=$!
sleep 1
for i in $(seq "$NPROD"); do
	"$FEED" --device bench-$i --seconds "$SECS" --fs 10000 --sine 10:80 >"$T/f$i.json" 2>&1 &
done
sleep 2
c2=$(cpu); sleep $((SECS - 4)); c3=$(cpu)
rss=$(awk '/VmRSS/ {print $2}' "/proc/$DPID/status")
wait_prod() { for i in $(seq "$NPROD"); do while pgrep -f "device bench-$i " >/dev/null; do sleep 0.2; done; done; }
sleep 3
kill -TERM "$DPID"; wait "$DPID"; DPID=""
wait "$sub" 2>/dev/null
drops=0
for i in $(seq "$NPROD"); do
	d=$("$PYTHON" -c 'import json,sys; print(json.loads(open(sys.argv[1]).read().splitlines()[-1])["dropped"])' "$T/f$i.json" 2>/dev/null || echo 1)
	drops=$((drops + d))
done
"$PYTHON" - "$T/rx.jsonl" "$c2" "$c3" "$hz" "$((SECS - 4))" "$idle" "$NPROD" "$rss" "$SPAN" "${b50:-nan}" "${b99:-nan}" "$drops" <<'PY'
import json, math, sys
rx, c2, c3, hz, win, idle, nprod, rss, span, b50, b99, drops = sys.argv[1:]
c2, c3, hz, win, idle, nprod, span = float(c2), float(c3), float(hz), float(win), float(idle), int(nprod), float(span)
lat, worst, own, dlv = [], [], [], []
for line in open(rx):
    try:
        o = json.loads(line)
    except ValueError:
        continue
    if o["device_id"].startswith("bench-") and o["sample_t_ns"] > 0 and o["span_index"] > 0:
        lat.append((o["rx_mono_ns"] - o["sample_t_ns"]) / 1e3)
        own.append((o["src_mono_ns"] - o["sample_t_ns"]) / 1e3)
        dlv.append((o["rx_mono_ns"] - o["src_mono_ns"]) / 1e3)
        worst.append((lat[-1], o["device_id"], o["span_index"], own[-1], dlv[-1]))
worst.sort(reverse=True)
lat.sort()
own.sort()
dlv.sort()
def pct(q, v=lat):
    return v[min(len(v) - 1, int(math.ceil(q * len(v))) - 1)] if v else float("nan")
p50, p99, mx = pct(0.5), pct(0.99), (lat[-1] if lat else float("nan"))
busy = (c3 - c2) / hz / win * 100
per = (busy - idle) / nprod
print("end-to-end latency, last sample of a span -> exposure received (%d samples, %d streams):" % (len(lat), nprod))
print("  p50 %.0f us  p99 %.0f us  max %.0f us; worst (havd's + the delivery): %s" % (p50, p99, mx, ", ".join("%.0f us (%s span %d: %.0f + %.0f)" % w for w in worst[:3])))
print("  of which sample -> havd's publication p50 %.0f us  p99 %.0f us; publication -> receipt p50 %.0f us  p99 %.0f us" % (pct(0.5, own), pct(0.99, own), pct(0.5, dlv), pct(0.99, dlv)))
print("  from the span's first sample: p99 %.1f ms (target <= block %.0f ms + 1 ms)" % (span * 1e3 + p99 / 1e3, span * 1e3))
try:
    print("  vs ddsperf ping-pong: p50 x%.1f  p99 x%.1f" % (p50 / float(b50), p99 / float(b99)))
except (ValueError, ZeroDivisionError):
    pass
print("CPU: havd idle %.2f %% of a core; with %d streams %.2f %%; per 10 kHz x 6 stream %.2f %% (target < 3 %%)" % (idle, nprod, busy, per))
print("RSS: %.1f MB; producer drops: %s" % (float(rss) / 1024, drops))
bad = []
if not lat:
    bad.append("no exposure samples received")
elif p99 > 3000:
    bad.append("latency p99 %.0f us is more than 3 ms past the block" % p99)
if per > 6:
    bad.append("CPU per stream %.2f %% is more than twice the target" % per)
if int(drops):
    bad.append("%s frames dropped" % drops)
print("latency target (p99 <= block + 1 ms): %s" % ("met" if lat and p99 <= 1000 else "missed"))
print("CPU target (< 3 %% per stream): %s" % ("met" if per < 3 else "missed"))
for b in bad:
    print("BADLY MISSED: " + b)
sys.exit(1 if bad else 0)
PY
