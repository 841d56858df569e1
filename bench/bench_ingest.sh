#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havd under load (#12 "Load"): 32 and 64 producers at 10 kHz x 6 channels, paced in real time,
# all connecting at once. For each run: frames dropped (producers' rings and havd's result
# ring), RT overruns, producers that failed to attach, and the end-to-end latency (the last
# sample of a span -> its exposure sample at a DDS subscriber). The baseline is a run of one
# producer in this same run on this same machine: latency figures are printed as ratios to it.
# Latency is printed over every span and from 2 s into each stream on (after the start-up
# burst, when all the pipelines are being built while the rings fill).
# Targets: 0 drops and p99 <= block + 1 ms at 32 streams (from 2 s on; every span is printed
# too), 0 drops at 64. Exit 1 when a target is badly missed: any drop or failed attach at 32,
# p99 from 2 s on more than 3 ms past the block at 32, more than 0.1 % of the frames dropped
# or a failed attach at 64.
# The subscriber is the measuring instrument: it runs at SCHED_FIFO 1 where chrt may (root or
# CAP_SYS_NICE), as havd's own threads do, so that the 32-64 producer processes the bench puts
# on the same 2 cores do not starve it (a dashboard sits on another host, or is not competing
# with 64 producers). Measured so on 2026-12-24, 32 streams, p99 from 2 s on: 3.3 ms with the
# subscriber at normal priority, of which 1.3 ms to havd's dds_write and 3.1 ms from there to
# the receipt; 0.79 ms with it at SCHED_FIFO. Each latency is printed split at the sample's
# source timestamp (havd's dds_write, havctl echo --stamp's src_mono_ns) into havd's part and
# the delivery; HAV_BENCH_SUB_RT=0 runs the subscriber at normal priority.
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
HAV_BIN=${HAV_BIN:-$PWD/$BUILD/bin}
PYTHON=${PYTHON:-python3}
FEED=$PWD/$BUILD/tests/havfeed
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/dds/loopback.xml}
export HAV_DDS_TAG="${HAV_DDS_TAG:-bench-$$-$(date +%s%N)}-ingest"
T=$(mktemp -d /tmp/havd-bench-ingest.XXXXXX)
export HAV_RUNTIME_DIR=$T/run HAV_STATE_DIR=$T/state
DPID=""
trap '[ -n "$DPID" ] && kill -9 $DPID 2>/dev/null; jobs -p | xargs -r kill -9 2>/dev/null; wait 2>/dev/null; rm -rf "$T"' EXIT
SECS=${HAV_BENCH_SECONDS:-10}
RUNS=${HAV_BENCH_INGEST_RUNS:-"1 32 64"}
SPAN=0.1
SUB_RT=""
if [ "${HAV_BENCH_SUB_RT:-1}" != 0 ] && chrt -f 1 true 2>/dev/null; then
	SUB_RT="chrt -f 1"
fi

# run N: N producers for SECS s against a fresh havd; prints one JSON line of its figures
run() {
	local n=$1 d="$T/n$1"
	mkdir -p "$d"
	rm -rf "$HAV_RUNTIME_DIR" "$HAV_STATE_DIR"
	printf "[daemon]\nsim = off\n[ingest]\nmax_producers = 64\n[pipeline]\nspan_s = %s\n[rt]\nperiod_ms = 1\n" \
		"$SPAN" >"$d/havd.conf"
	"$HAV_BIN/havd" --config "$d/havd.conf" >"$d/havd.log" 2>&1 &
	DPID=$!
	for _ in $(seq 100); do [ -S "$HAV_RUNTIME_DIR/producer.sock" ] && break; sleep 0.05; done
	$SUB_RT "$HAV_BIN/havctl" echo exposure --json --stamp --timeout $((SECS + 6)) >"$d/rx.jsonl" 2>"$d/rx.err" &
	local sub=$! pids="" i
	sleep 1
	for i in $(seq "$n"); do
		"$FEED" --device load-$i --seconds "$SECS" --fs 10000 --sine 10:$((40 + i)) >"$d/f$i.json" 2>&1 &
		pids="$pids $!"
	done
	local failed=0
	for p in $pids; do wait "$p" || failed=$((failed + 1)); done
	sleep 1.5
	"$HAV_BIN/havctl" status --json --timeout 5 >"$d/status.json" 2>/dev/null || echo '{}' >"$d/status.json"
	kill -TERM "$DPID"; wait "$DPID"; DPID=""
	wait "$sub" 2>/dev/null
	"$PYTHON" - "$d" "$n" "$failed" "$SECS" <<'PY'
import glob, json, math, sys
d, n, failed, secs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
frames = drops = 0
for f in glob.glob(d + "/f*.json"):
    try:
        o = json.loads(open(f).read().splitlines()[-1])
        frames += o["frames"]; drops += o["dropped"]
    except (ValueError, IndexError, KeyError):
        pass
st = json.loads(open(d + "/status.json").read() or "{}")
lat, steady, pub, dlv = [], [], [], []
for line in open(d + "/rx.jsonl"):
    try:
        o = json.loads(line)
    except ValueError:
        continue
    if o["device_id"].startswith("load-") and o["sample_t_ns"] > 0 and o["span_index"] > 0:
        lat.append((o["rx_mono_ns"] - o["sample_t_ns"]) / 1e3)
        # from 2 s into a stream on: the start-up burst (64 pipelines built one after
        # another while the rings fill) is over
        if o["span_index"] >= 20:
            steady.append(lat[-1])
            if o.get("src_mono_ns", 0) > 0:
                pub.append((o["src_mono_ns"] - o["sample_t_ns"]) / 1e3)
                dlv.append((o["rx_mono_ns"] - o["src_mono_ns"]) / 1e3)
lat.sort()
steady.sort()
pub.sort()
dlv.sort()
def pq(v, q):
    return v[min(len(v) - 1, int(math.ceil(q * len(v))) - 1)] if v else float("nan")
pct = lambda q: pq(lat, q)
spans = n * int(secs / 0.1)
print(json.dumps({"n": n, "failed": failed, "frames": frames, "producer_drops": drops,
                  # the status's drops are the producers' full rings plus havd's result ring
                  "havd_drops": st.get("drops", drops) - drops, "overruns": st.get("overruns", -1),
                  "rt_mode": st.get("rt_mode", "?"), "samples": len(lat), "spans": spans,
                  "p50_us": pct(0.5), "p99_us": pct(0.99), "max_us": lat[-1] if lat else float("nan"),
                  "steady_samples": len(steady), "p50_steady_us": pq(steady, 0.5),
                  "p99_steady_us": pq(steady, 0.99),
                  "p50_pub_us": pq(pub, 0.5), "p99_pub_us": pq(pub, 0.99),
                  "p50_dlv_us": pq(dlv, 0.5), "p99_dlv_us": pq(dlv, 0.99)}))
PY
}

# the machine's load: on a shared host the figures say as much about it as about havd
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) CPUs; subscriber: $([ -n "$SUB_RT" ] && echo "SCHED_FIFO 1 (chrt)" || echo "normal priority")"
for n in $RUNS; do
	echo "run: $n producer(s), $SECS s each" >&2
	run "$n" >>"$T/runs.jsonl"
done
"$PYTHON" - "$T/runs.jsonl" "$SPAN" <<'PY'
import json, sys
runs = {}
for line in open(sys.argv[1]):
    o = json.loads(line)
    runs[o["n"]] = o
span_us = float(sys.argv[2]) * 1e6
base = runs.get(1)
bad = []
for n in sorted(runs):
    o = runs[n]
    drops = o["producer_drops"] + max(o["havd_drops"], 0)
    pct_drop = 100.0 * drops / max(o["frames"], 1)
    rel = ""
    if base and n != 1 and base["p99_us"] > 0:
        rel = "  (x%.2f p50, x%.2f p99 of 1 stream)" % (o["p50_us"] / base["p50_us"], o["p99_us"] / base["p99_us"])
    print("%2d streams: %d frames, dropped %d = %.3f %% (producers' rings %d, havd's result ring %d), failed %d, overruns %d, rt %s" %
          (n, o["frames"], drops, pct_drop, o["producer_drops"], o["havd_drops"], o["failed"], o["overruns"], o["rt_mode"]))
    print("            latency last sample -> exposure, every span: p50 %.0f us  p99 %.0f us  max %.0f us; %d of %d spans seen%s" %
          (o["p50_us"], o["p99_us"], o["max_us"], o["samples"], o["spans"], rel))
    rel = ""
    if base and n != 1 and base["p99_steady_us"] > 0:
        rel = "  (x%.2f p50, x%.2f p99 of 1 stream)" % (o["p50_steady_us"] / base["p50_steady_us"],
                                                      o["p99_steady_us"] / base["p99_steady_us"])
    print("            from 2 s into each stream: p50 %.0f us  p99 %.0f us (%d spans)%s" %
          (o["p50_steady_us"], o["p99_steady_us"], o["steady_samples"], rel))
    print("            of which sample -> havd's publication p50 %.0f us  p99 %.0f us; "
          "publication -> receipt p50 %.0f us  p99 %.0f us" %
          (o["p50_pub_us"], o["p99_pub_us"], o["p50_dlv_us"], o["p99_dlv_us"]))
    if n == 32:
        ok = drops == 0 and o["failed"] == 0 and o["p99_steady_us"] <= 1000
        print("            target (0 drops, p99 <= block + 1 ms from 2 s on): %s; every span: %s" %
              ("met" if ok else "missed", "met" if ok and o["p99_us"] <= 1000 else "missed"))
        if drops or o["failed"]:
            bad.append("32 streams: %d frames dropped, %d producers failed" % (drops, o["failed"]))
        if not (o["p99_steady_us"] <= 3000):
            bad.append("32 streams: p99 %.0f us (from 2 s on) is more than 3 ms past the block" %
                       o["p99_steady_us"])
    if n == 64:
        print("            target (0 drops): %s" % ("met" if drops == 0 and o["failed"] == 0 else "missed"))
        if o["failed"] or drops > 0.001 * max(o["frames"], 1):
            bad.append("64 streams: %d frames dropped, %d producers failed" % (drops, o["failed"]))
    if o["samples"] == 0:
        bad.append("%d streams: no exposure samples received" % n)
for b in bad:
    print("BADLY MISSED: " + b)
sys.exit(1 if bad else 0)
PY
