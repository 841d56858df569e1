#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# DDS Security's cost, secured against plain in the same run (issue #14), on loopback:
#  1. end-to-end latency, a span's last sample written -> its exposure sample received by a
#     DDS subscriber (havd sim off, HAV_BENCH_SEC_PRODUCERS streams at 10 kHz x 6 channels);
#  2. discovery: a new havctl process started -> the first exposure sample received (the topic
#     is transient-local: the sample is there as soon as the handshake and matching are done);
#  3. throughput: exposure samples written unthrottled by one process and delivered to another
#     (build/bench/sec_flood; reliable, keep-last 1 per device, 16 devices).
# Secured runs use identities made here by havpki (havd, viewer); each figure is printed for
# both and as the ratio secured/plain. Targets: latency p99 <= block + 2 ms secured, discovery
# <= 1 s. Exit 1 when badly missed: no samples, secured p99 more than 4 ms past the block,
# secured discovery over 2 s, or a secured throughput below 1/20 of plain.
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
HAV_BIN=${HAV_BIN:-$PWD/$BUILD/bin}
PYTHON=${PYTHON:-python3}
FEED=$PWD/$BUILD/tests/havfeed
FLOOD=$PWD/$BUILD/bench/sec_flood
TAG="${HAV_DDS_TAG:-bench-$$-$(date +%s%N)}-security"
T=$(mktemp -d /tmp/havd-bench.XXXXXX)
DPID=""
trap '[ -n "$DPID" ] && kill -9 $DPID 2>/dev/null; jobs -p | xargs -r kill -9 2>/dev/null; wait 2>/dev/null; rm -rf "$T"' EXIT
NPROD=${HAV_BENCH_SEC_PRODUCERS:-4}
SECS=${HAV_BENCH_SEC_SECONDS:-8}
NDISC=${HAV_BENCH_SEC_DISCOVERIES:-5}
SPAN=0.1
for f in "$FEED" "$FLOOD" "$HAV_BIN/havd" "$HAV_BIN/havctl" "$HAV_BIN/havpki"; do
	[ -x "$f" ] || { echo "$f is not built (make)"; exit 1; }
done

PKI=$T/pki
"$HAV_BIN/havpki" init "$PKI" --site Bench >/dev/null &&
	"$HAV_BIN/havpki" add "$PKI" havd1 --role havd >/dev/null &&
	"$HAV_BIN/havpki" add "$PKI" eye --role viewer >/dev/null || { echo "havpki failed"; exit 1; }
printf "[daemon]\nsim = off\n[pipeline]\nspan_s = %s\n[rt]\nperiod_ms = 1\n" "$SPAN" >"$T/bench.conf"

# run_case NAME DAEMON-URI CLIENT-URI: the three measurements into $T/NAME.*
run_case() {
	local name=$1 duri=$2 curi=$3 t0 t1
	export HAV_DDS_TAG=$TAG-$name HAV_RUNTIME_DIR=$T/$name/run HAV_STATE_DIR=$T/$name/state
	mkdir -p "$HAV_RUNTIME_DIR" "$HAV_STATE_DIR"
	CYCLONEDDS_URI=$duri "$HAV_BIN/havd" --config "$T/bench.conf" >"$T/$name.havd.log" 2>&1 &
	DPID=$!
	for _ in $(seq 200); do [ -S "$HAV_RUNTIME_DIR/producer.sock" ] && break; sleep 0.05; done
	[ -S "$HAV_RUNTIME_DIR/producer.sock" ] || { echo "$name: havd did not start"; tail -n 5 "$T/$name.havd.log"; return 1; }
	CYCLONEDDS_URI=$curi "$HAV_BIN/havctl" echo exposure --json --stamp --timeout $((SECS + 4)) \
		>"$T/$name.rx" 2>"$T/$name.rx.err" &
	local sub=$!
	sleep 1
	for i in $(seq "$NPROD"); do
		"$FEED" --device bench-$i --seconds "$SECS" --fs 10000 --sine 10:80 >"$T/$name.f$i" 2>&1 &
	done
	wait "$sub" 2>/dev/null
	: >"$T/$name.disc"
	for _ in $(seq "$NDISC"); do
		t0=$(date +%s%N)
		CYCLONEDDS_URI=$curi "$HAV_BIN/havctl" --device bench-1 echo exposure --count 1 \
			--timeout 5 >/dev/null 2>&1 && t1=$(date +%s%N) && echo $(((t1 - t0) / 1000)) >>"$T/$name.disc"
	done
	kill -TERM "$DPID"; wait "$DPID"; DPID=""
	CYCLONEDDS_URI=$curi "$FLOOD" sub 3 >"$T/$name.flood" 2>&1 &
	sub=$!
	sleep 0.5
	CYCLONEDDS_URI=$duri "$FLOOD" pub 5 >"$T/$name.flood.pub" 2>&1
	wait "$sub" 2>/dev/null
}

run_case plain "file://$PWD/dds/loopback.xml" "file://$PWD/dds/loopback.xml" || exit 1
run_case secured "file://$PKI/havd1/dds.xml" "file://$PKI/eye/dds.xml" || exit 1

"$PYTHON" - "$T" "$SPAN" "$NPROD" <<'PY'
import json, math, re, sys
T, span, nprod = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
def pct(v, q):
    return v[min(len(v) - 1, int(math.ceil(q * len(v))) - 1)] if v else float("nan")
def lat(name):
    v = []
    for line in open(f"{T}/{name}.rx"):
        try:
            o = json.loads(line)
        except ValueError:
            continue
        if o["device_id"].startswith("bench-") and o["sample_t_ns"] > 0 and o["span_index"] > 0:
            v.append((o["rx_mono_ns"] - o["sample_t_ns"]) / 1e3)
    return sorted(v)
def disc(name):
    return sorted(int(x) / 1e3 for x in open(f"{T}/{name}.disc").read().split())
def rate(name):
    m = re.search(r"([0-9]+) samples/s", open(f"{T}/{name}.flood").read())
    return float(m.group(1)) if m else float("nan")
def ratio(a, b):
    return a / b if b and not math.isnan(a) and not math.isnan(b) else float("nan")
L = {n: lat(n) for n in ("plain", "secured")}
D = {n: disc(n) for n in ("plain", "secured")}
R = {n: rate(n) for n in ("plain", "secured")}
print("latency, a span's last sample written -> exposure received (%d streams, 10 kHz x 6):" % nprod)
for n in L:
    print("  %-8s %5d samples  p50 %6.0f us  p99 %6.0f us  max %6.0f us" % (
        n, len(L[n]), pct(L[n], .5), pct(L[n], .99), L[n][-1] if L[n] else float("nan")))
p99 = pct(L["secured"], .99)
print("  secured/plain: p50 x%.2f  p99 x%.2f; secured p99 from the span's first sample %.1f ms "
      "(target <= block %.0f ms + 2 ms)" % (ratio(pct(L["secured"], .5), pct(L["plain"], .5)),
      ratio(p99, pct(L["plain"], .99)), span * 1e3 + p99 / 1e3, span * 1e3))
print("discovery, havctl started -> first exposure sample (%s runs):" % len(D["secured"]))
for n in D:
    print("  %-8s median %6.1f ms  max %6.1f ms" % (n, pct(D[n], .5), D[n][-1] if D[n] else float("nan")))
print("  secured/plain: median x%.1f (target: secured <= 1 s)" % ratio(pct(D["secured"], .5), pct(D["plain"], .5)))
print("throughput, exposure samples delivered between two processes (sec_flood):")
for n in R:
    print("  %-8s %8.0f samples/s" % (n, R[n]))
print("  secured/plain: x%.2f (no target)" % ratio(R["secured"], R["plain"]))
bad = []
for n in L:
    if not L[n]:
        bad.append("%s: no exposure samples received" % n)
    if not D[n]:
        bad.append("%s: no discovery completed" % n)
    if math.isnan(R[n]):
        bad.append("%s: no throughput figure" % n)
if L["secured"] and p99 > 4000:
    bad.append("secured latency p99 %.0f us is more than 4 ms past the block" % p99)
if D["secured"] and pct(D["secured"], .5) > 2000:
    bad.append("secured discovery %.0f ms is over 2 s" % pct(D["secured"], .5))
if ratio(R["secured"], R["plain"]) < 0.05:
    bad.append("secured throughput is below 1/20 of plain")
print("latency target (secured p99 <= block + 2 ms): %s" % ("met" if L["secured"] and p99 <= 2000 else "missed"))
print("discovery target (secured <= 1 s): %s" % ("met" if D["secured"] and pct(D["secured"], .5) <= 1000 else "missed"))
for b in bad:
    print("BADLY MISSED: " + b)
sys.exit(1 if bad else 0)
PY
