#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havacq's CPU per stream, ALSA 48 kHz x 3 ch (alsa-lib's file plugin over the paced havtick
# PCM, tests/integ/alsa_havtick.c) and IIO 6.4 kHz x 3 ch (the fixture of havacq_iio.sh), each
# into a real havd, against `havreplay --to-daemon` streaming the same rate and channels at
# real-time pace in the same run. Target < 1 % of a core per stream; exit 1 above 2 %.
# And the latency from a sample's capture time (the frame's t_ns: havacq's sample clock for
# ALSA and IIO, the write for havreplay) to the exposure sample's receipt over DDS
# (havctl echo exposure --stamp: rx_mono_ns - sample_t_ns), each against havreplay's in the
# same run; printed, not a target of its own (exit 1 only when no sample arrives).
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
HAV_BIN=${HAV_BIN:-$PWD/$BUILD/bin}
PYTHON=${PYTHON:-python3}
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/dds/loopback.xml}
export HAV_DDS_TAG="${HAV_DDS_TAG:-bench-$$-$(date +%s%N)}-havacq"
T=$(mktemp -d /tmp/havacq-bench.XXXXXX)
export HAV_RUNTIME_DIR=$T/run HAV_STATE_DIR=$T/state HAV_IIO_SYSFS=$T/sys HAV_IIO_DEVDIR=$T/dev
trap 'jobs -p | xargs -r kill -9 2>/dev/null; wait 2>/dev/null; rm -rf "$T"' EXIT
SECS=${HAV_BENCH_SECONDS:-10}
TICK=$PWD/$BUILD/tests/alsa/libasound_module_pcm_havtick.so
HZ=$(getconf CLK_TCK)

# cpu PID: user + system CPU time of a live process, s
cpu() { awk -v hz="$HZ" '{print ($14 + $15) / hz}' "/proc/$1/stat"; }
# measure NAME PID: CPU % of a core over SECS of a running stream, after 1 s of start-up
measure() {
	local a b
	sleep 1
	a=$(cpu "$2")
	sleep "$SECS"
	b=$(cpu "$2")
	"$PYTHON" -c "print('%.3f' % (($b - $a) / $SECS * 100))"
}

"$HAV_BIN/havd" --state-dir "$HAV_STATE_DIR" --runtime-dir "$HAV_RUNTIME_DIR" >"$T/havd.log" 2>&1 &
for _ in $(seq 100); do [ -S "$HAV_RUNTIME_DIR/producer.sock" ] && break; sleep 0.05; done

# the samples: 48 kHz x 3 ch S32_LE raw for ALSA, the same as a WAV for havreplay;
# 6.4 kHz x 3 ch WAV for havreplay's IIO-rate reference
"$PYTHON" - "$T" "$SECS" <<'PY'
import array, math, sys, wave
d, secs = sys.argv[1], float(sys.argv[2]) + 3
for fs, stem in ((48000, "a48"), (6400, "a6k")):
    a = array.array('i')
    for i in range(int(fs * secs)):
        t = i / fs
        a.extend(int(0.3 * math.sin(2 * math.pi * f * t) * 2147483647) for f in (80, 125, 40))
    if fs == 48000:
        open(d + "/a48.raw", "wb").write(a.tobytes())
    w = wave.open(d + "/" + stem + ".wav", "wb")
    w.setnchannels(3); w.setsampwidth(4); w.setframerate(fs); w.writeframes(a.tobytes()); w.close()
PY
cat >"$T/asound.conf" <<EOF
pcm_type.havtick { lib "$TICK" }
pcm.b48 { type file slave.pcm { type havtick } file "/dev/null" infile "$T/a48.raw" format raw }
EOF
export ALSA_CONFIG_PATH=/usr/share/alsa/alsa.conf:$T/asound.conf

# listen DEV: the device's exposure samples with their receipt time, for the measured window
listen() {
	"$HAV_BIN/havctl" echo exposure --device "$1" --json --stamp --timeout $((SECS + 1)) \
		>"$T/lat-$1.json" 2>/dev/null &
	LPIDS="${LPIDS:-} $!"
}
"$HAV_BIN/havacq" --device-id b-alsa --pcm b48 --scale 50 2>"$T/alsa.log" &
P=$!
listen b-alsa
alsa=$(measure alsa $P)
kill -TERM $P; wait $P 2>/dev/null
"$HAV_BIN/havreplay" --to-daemon --device-id b-r48 --scale 50 "$T/a48.wav" >/dev/null 2>&1 &
P=$!
listen b-r48
r48=$(measure r48 $P)
kill -INT $P; wait $P 2>/dev/null

"$PYTHON" tests/support/iio_fixture.py make "$T/sys" "$T/dev" --timestamp --fs 6400 --scale 0.958
"$PYTHON" tests/support/iio_fixture.py feed "$T/sys" "$T/dev" --seconds $((SECS + 3)) >/dev/null 2>&1 &
"$HAV_BIN/havacq" --device-id b-iio --backend iio --iio adxl372 2>"$T/iio.log" &
P=$!
listen b-iio
iio=$(measure iio $P)
kill -TERM $P; wait $P 2>/dev/null
"$HAV_BIN/havreplay" --to-daemon --device-id b-r6k --scale 50 "$T/a6k.wav" >/dev/null 2>&1 &
P=$!
listen b-r6k
r6k=$(measure r6k $P)
kill -INT $P; wait $P 2>/dev/null
for l in $LPIDS; do wait "$l" 2>/dev/null; done # the listeners' windows end

"$PYTHON" - "$T" <<'PY' || exit 1
import json, sys
d = sys.argv[1]
def lat(dev):
    v = []
    for l in open(f"{d}/lat-{dev}.json"):
        o = json.loads(l)
        if o.get("sample_t_ns"):
            v.append((o["rx_mono_ns"] - o["sample_t_ns"]) / 1e6)
    v.sort()
    return (v[len(v) // 2], v[int(0.99 * (len(v) - 1))], len(v)) if v else None
bad = False
for acq, ref, what in (("b-alsa", "b-r48", "ALSA 48 kHz"), ("b-iio", "b-r6k", "IIO 6.4 kHz")):
    a, r = lat(acq), lat(ref)
    if not a or not r:
        print(f"latency {what}: no exposure samples"); bad = True; continue
    print(f"latency capture -> DDS, {what}: havacq p50 {a[0]:.2f} ms p99 {a[1]:.2f} ms ({a[2]} spans); "
          f"havreplay --to-daemon p50 {r[0]:.2f} ms p99 {r[1]:.2f} ms; p99 ratio {a[1] / r[1]:.2f}")
sys.exit(1 if bad else 0)
PY

echo "havacq ALSA 48 kHz x 3 ch: ${alsa} % of a core (havreplay --to-daemon, same rate: ${r48} %)"
echo "havacq IIO 6.4 kHz x 3 ch: ${iio} % of a core (havreplay --to-daemon, same rate: ${r6k} %)"
echo "target < 1 % per stream"
"$PYTHON" -c "import sys; a, i = float(sys.argv[1]), float(sys.argv[2]); \
print('havacq: target met' if max(a, i) < 1 else 'havacq: target missed'); \
sys.exit(0 if max(a, i) < 2 else 1)" "$alsa" "$iio"
