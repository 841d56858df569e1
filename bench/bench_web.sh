#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havweb's fleet page at rate (issue #17): 50 devices' Exposure and Status at 10 Hz each
# (fleetfeed devices, loopback DDS) into havweb, the fleet page in headless chromium; the
# frame intervals (requestAnimationFrame) and long tasks measured in the page, against the same
# page with the same 50 rows idle, measured in the same run. Targets: the frame p99 under load
# <= 1.5 x the idle page's, no long task, every row updated in place. Exit 1 when badly
# missed: p99 > 3 x idle's, rows re-rendered, or no update reaching the rows.
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
HAV_BIN=${HAV_BIN:-$PWD/$BUILD/bin}
PYTHON=${PYTHON:-/usr/bin/python3}
FF=$PWD/$BUILD/tests/fleetfeed
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/dds/loopback.xml}
export HAV_DDS_TAG="${HAV_DDS_TAG:-bench-$$-$(date +%s%N)}-web"
export HAV_TOPIC_PREFIX=bweb_
T=$(mktemp -d /tmp/hav-bench-web.XXXXXX)
trap 'jobs -p | xargs -r kill -9 2>/dev/null; wait 2>/dev/null; rm -rf "$T"' EXIT
NDEV=${HAV_BENCH_WEB_DEVICES:-50}
HZ=${HAV_BENCH_WEB_HZ:-10}
SECS=${HAV_BENCH_WEB_SECONDS:-10}
for p in chromium chromedriver; do
	command -v "$p" >/dev/null || { echo "bench_web: $p is not installed: skipped"; exit 0; }
done
"$PYTHON" -c 'import selenium' 2>/dev/null || { echo "bench_web: no python3-selenium: skipped"; exit 0; }

"$HAV_BIN/havweb" --listen 127.0.0.1:0 --duration $((SECS * 2 + 60)) 2>"$T/web.log" &
port=""
for _ in $(seq 200); do
	port=$(sed -n 's|^havweb: serving http://127\.0\.0\.1:\([0-9]*\)/ .*|\1|p' "$T/web.log")
	[ -n "$port" ] && break
	sleep 0.05
done
[ -n "$port" ] || { echo "havweb did not start: $(cat "$T/web.log")"; exit 1; }
# the rows first (a second at rate), then idle while the page's baseline is measured
"$FF" devices "$NDEV" "$HZ" 1 2>"$T/feed0.log" || { echo "fleetfeed: $(cat "$T/feed0.log")"; exit 1; }

"$PYTHON" - "$port" "$T" "$FF" "$NDEV" "$HZ" "$SECS" <<'PY'
import json, os, subprocess, sys, time, urllib.request
sys.path.insert(0, os.path.join(os.getcwd(), "tests", "integ"))
from havweb_chrome import chrome, measure_fleet
port, tmp, ff, ndev, hz, secs = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
base = "http://127.0.0.1:%s" % port
d = chrome(tmp)
feed = None
try:
    d.get(base + "/")
    end = time.monotonic() + 10
    while time.monotonic() < end and len(d.find_elements("css selector", "#fleet tbody tr")) < ndev:
        time.sleep(0.1)
    rows = len(d.find_elements("css selector", "#fleet tbody tr"))
    if rows < ndev:
        print("the fleet page has %d rows, not %d" % (rows, ndev)); sys.exit(1)
    time.sleep(1)
    idle = measure_fleet(d, secs / 2)
    feed = subprocess.Popen([ff, "devices", str(ndev), str(hz), str(secs + 4)],
                            stderr=open(os.path.join(tmp, "feed.log"), "w"))
    time.sleep(1.5)
    load = measure_fleet(d, secs)
finally:
    if feed:
        feed.kill()
        feed.wait()
    d.quit()
for name, m in (("idle page (%d rows, no update)" % idle["rows"], idle),
                ("%d devices at %g Hz" % (ndev, hz), load)):
    print("%s: %d frames in %.0f s, frame interval p50 %.1f ms  p99 %.1f ms  max %.1f ms; "
          "%d long tasks (%.0f ms); cells written %.0f/s; rows added %d, removed %d"
          % (name, m["n_frames"], m["secs"], m["p50"], m["p99"], m["max"], len(m["longtasks"]),
             sum(m["longtasks"]), m["cells"] / m["secs"], m["rows_in"], m["rows_out"]))
ratio = load["p99"] / idle["p99"]
print("frame p99 under load = %.2f x the idle page's (%.1f / %.1f ms)" % (ratio, load["p99"], idle["p99"]))
print("rows kept (the same element): %d of %d; rows whose A(8) changed: %d"
      % (load["same"], load["rows"], load["changed"]))
print("frame target (p99 <= 1.5 x idle): %s" % ("met" if ratio <= 1.5 else "missed"))
print("long task target (none): %s" % ("met" if not load["longtasks"] else "missed"))
bad = []
if ratio > 3: bad.append("frame p99 %.1f x the idle page's" % ratio)
if load["same"] != load["rows"] or load["rows_in"] or load["rows_out"]:
    bad.append("rows re-rendered (%d of %d kept, %d added, %d removed)"
               % (load["same"], load["rows"], load["rows_in"], load["rows_out"]))
if load["changed"] < load["rows"]: bad.append("only %d of %d rows updated" % (load["changed"], load["rows"]))
for b in bad: print("BADLY MISSED: " + b)
sys.exit(1 if bad else 0)
PY
