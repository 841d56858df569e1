#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# A Linux IIO accelerometer for havacq's tests: a sysfs tree as the kernel lays it out
# (Documentation/ABI/testing/sysfs-bus-iio) and a FIFO as its character device, fed by this
# script acting as the driver: it waits for buffer/enable, lays the scan out from the enabled
# scan elements as iio_compute_scan_bytes does, and writes scans paced in real time with
# CLOCK_MONOTONIC timestamps. It also writes the accelerations it sent (m/s^2, as havacq
# computes them in float) as a CSV for havreplay.
#
#   iio_fixture.py make ROOT DEVDIR [--type be:s12/16>>4] [--scale S] [--offset O] ...
#   iio_fixture.py feed ROOT DEVDIR --seconds S [--csv OUT] [--remove-at S --back-after S]
#       (after a removal the accelerations go on in OUT.2) [--skip-at S]
import argparse, math, os, shutil, struct, sys, time

NODE = "iio:device0"
AXES = ("x", "y", "z")


def write(path, text):
    with open(path, "w") as f:
        f.write(text + "\n")


def read(path):
    with open(path) as f:
        return f.read().strip()


def make(a):
    d = os.path.join(a.root, NODE)
    os.makedirs(os.path.join(d, "scan_elements"), exist_ok=True)
    os.makedirs(os.path.join(d, "buffer"), exist_ok=True)
    os.makedirs(os.path.join(d, "trigger"), exist_ok=True)
    os.makedirs(a.devdir, exist_ok=True)
    write(os.path.join(d, "name"), a.name)
    write(os.path.join(d, "sampling_frequency"), a.fs)
    write(os.path.join(d, "in_accel_scale"), a.scale)
    if a.offset is not None:
        write(os.path.join(d, "in_accel_offset"), a.offset)
    write(os.path.join(d, "current_timestamp_clock"), "realtime")
    for f, v in (("length", "0"), ("enable", "0"), ("watermark", "1")):
        write(os.path.join(d, "buffer", f), v)
    write(os.path.join(d, "trigger", "current_trigger"), "")
    s = os.path.join(d, "scan_elements")
    for i, ax in enumerate(AXES):
        b = os.path.join(s, "in_accel_%s" % ax)
        write(b + "_en", "0")
        write(b + "_index", str(i))
        write(b + "_type", a.type_y if ax == "y" and a.type_y else a.type)
    if a.timestamp:
        write(os.path.join(s, "in_timestamp_en"), "0")
        write(os.path.join(s, "in_timestamp_index"), "3")
        write(os.path.join(s, "in_timestamp_type"), "le:s64/64>>0")
    fifo = os.path.join(a.devdir, NODE)
    if not os.path.exists(fifo):
        os.mkfifo(fifo)


def parse_type(t):
    # "be:s12/16>>4"
    end, rest = t.split(":")
    sign, rest = rest[0], rest[1:]
    bits, rest = rest.split("/")
    storage, shift = rest.split(">>")
    return end == "be", sign == "s", int(bits), int(storage), int(shift)


def layout(d):
    # the enabled elements in index order, each aligned to its own size (the kernel's rule)
    s = os.path.join(d, "scan_elements")
    el = []
    for f in os.listdir(s):
        if f.endswith("_en") and read(os.path.join(s, f)) == "1":
            base = f[:-3]
            el.append((int(read(os.path.join(s, base + "_index"))), base,
                       parse_type(read(os.path.join(s, base + "_type")))))
    el.sort()
    off, largest, out = 0, 1, []
    for idx, base, t in el:
        n = t[3] // 8
        off = (off + n - 1) // n * n
        out.append((base, t, off))
        off += n
        largest = max(largest, n)
    return out, (off + largest - 1) // largest * largest


def pack(t, raw):
    be, signed, bits, storage, shift = t
    u = (raw & ((1 << bits) - 1)) << shift
    # the bits outside the element: set, as a driver's neighbouring data may leave them
    u |= ((1 << shift) - 1)
    return u.to_bytes(storage // 8, "big" if be else "little")


def f32(x):
    return struct.unpack("f", struct.pack("f", x))[0]


def wait_enable(d, timeout=30.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            if read(os.path.join(d, "buffer", "enable")) == "1":
                return True
        except OSError:
            pass
        time.sleep(0.01)
    return False


def feed(a):
    d = os.path.join(a.root, NODE)
    fs = float(read(os.path.join(d, "sampling_frequency")))
    scale = float(read(os.path.join(d, "in_accel_scale")))
    try:
        offset = float(read(os.path.join(d, "in_accel_offset")))
    except OSError:
        offset = 0.0
    amp = {"x": 40.0, "y": 25.0, "z": 15.0}   # m/s^2 peak
    hz = {"x": 63.0, "y": 80.0, "z": 125.0}
    csv = open(a.csv, "w") if a.csv else None
    k = 0
    total = int(a.seconds * fs)
    removed = False
    while True:
        if not wait_enable(d):
            sys.exit("iio_fixture: buffer/enable never set")
        el, nbytes = layout(d)
        if csv and (k == 0 or removed):
            if removed:
                # the stream after a reattach is a new stream (its filters start afresh)
                csv.close()
                csv = open(a.csv + ".2", "w")
            csv.write(",".join(b[len("in_accel_"):] for b, _, _ in el if b != "in_timestamp") + "\n")
        fifo = open(os.path.join(a.devdir, NODE), "wb", buffering=0)
        t0 = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
        k0 = k
        chunk = max(1, int(fs * 0.01))
        while k < total:
            if a.remove_at and not removed and k >= a.remove_at * fs:
                break
            if a.skip_at and k0 == 0 and int(a.skip_at * fs) <= k < int(a.skip_at * fs) + chunk:
                # scans the reader never gets (a full kernel buffer): the stamps jump
                k += int(0.2 * fs)
                t0 += int(0.2 * 1e9)
                continue
            buf = bytearray()
            for i in range(chunk):
                if k >= total:
                    break
                t = k / fs
                row = []
                scan = bytearray(nbytes)
                for base, ty, off in el:
                    if base == "in_timestamp":
                        ns = t0 + int(round((k - k0) / fs * 1e9))
                        scan[off:off + 8] = ns.to_bytes(8, "little", signed=True)
                        continue
                    ax = base[len("in_accel_"):]
                    quiet = t >= a.seconds - 1.0
                    lim = (1 << (ty[2] - 1)) - 1 if ty[1] else (1 << ty[2]) - 1
                    raw = -int(offset) if quiet else \
                        int(round(amp[ax] * math.sin(2 * math.pi * hz[ax] * t) / scale - offset))
                    raw = max(-lim - 1 if ty[1] else 0, min(lim, raw))
                    scan[off:off + ty[3] // 8] = pack(ty, raw)
                    row.append("%.9g" % f32((raw + offset) * scale))
                buf += scan
                if csv:
                    csv.write(",".join(row) + "\n")
                k += 1
            # paced: never ahead of the sample clock
            due = t0 + int((k - k0) / fs * 1e9)
            lag = (due - time.clock_gettime_ns(time.CLOCK_MONOTONIC)) / 1e9
            if lag > 0:
                time.sleep(lag)
            try:
                fifo.write(buf)
            except BrokenPipeError:
                sys.exit("iio_fixture: the reader went away")
        fifo.close()
        if k >= total:
            break
        # the device goes away (driver unbound): its directory and node vanish, then return
        removed = True
        saved = os.path.join(a.root, "saved")
        shutil.move(d, saved)
        os.unlink(os.path.join(a.devdir, NODE))
        time.sleep(a.back_after)
        write(os.path.join(saved, "buffer", "enable"), "0")
        shutil.move(saved, d)
        os.mkfifo(os.path.join(a.devdir, NODE))
    if csv:
        csv.close()


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("make")
    m.add_argument("root")
    m.add_argument("devdir")
    m.add_argument("--name", default="adxl372")
    m.add_argument("--fs", default="1600")
    m.add_argument("--type", default="be:s12/16>>4")
    m.add_argument("--type-y", default="")
    m.add_argument("--scale", default="0.958")
    m.add_argument("--offset", default=None)
    m.add_argument("--timestamp", action="store_true")
    f = sub.add_parser("feed")
    f.add_argument("root")
    f.add_argument("devdir")
    f.add_argument("--seconds", type=float, required=True)
    f.add_argument("--csv")
    f.add_argument("--remove-at", type=float, default=0.0)
    f.add_argument("--back-after", type=float, default=1.0)
    f.add_argument("--skip-at", type=float, default=0.0)
    a = p.parse_args()
    make(a) if a.cmd == "make" else feed(a)


if __name__ == "__main__":
    main()
