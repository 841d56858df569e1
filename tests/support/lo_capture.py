#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Capture the loopback traffic (AF_PACKET on lo, every protocol) and search it, for
# tests/integ/security_capture.sh: what a bystander on the host would see of DDS.
#   lo_capture.py capture OUT SECONDS    write every frame seen on lo for SECONDS (exit 77
#                                        with "SKIP:" when raw sockets are not permitted)
#   lo_capture.py find CAPTURE TEXT [VALUE]
#                                        print "TEXT: found|absent" and, with VALUE (a %.9g
#                                        double as havctl --json prints it), "VALUE:
#                                        found|absent" for its 8 little-endian bytes
import socket
import struct
import sys
import time


def capture(out, seconds):
    try:
        s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0003))
        s.bind(("lo", 0))
    except (PermissionError, OSError) as e:
        print(f"SKIP: no raw socket on lo: {e}")
        sys.exit(77)
    s.settimeout(0.2)
    end = time.monotonic() + seconds
    n = 0
    with open(out, "wb") as f:
        while time.monotonic() < end:
            try:
                frame = s.recv(70000)
            except socket.timeout:
                continue
            f.write(struct.pack("<I", len(frame)) + frame)
            n += 1
            f.flush()
    print(f"lo_capture: {n} frames")


def double_found(data, text):
    """Whether some 8 bytes of data are a double that prints as text with %.9g."""
    v = float(text)
    # %.9g fixes the value to ~30 bits: the high four bytes of the double are one of a few
    # patterns; search those, then check the whole double at each hit.
    hi = set()
    for u in (v * (1 - 1e-8), v, v * (1 + 1e-8)):
        hi.add(struct.pack("<d", u)[4:])
    for h in hi:
        at = data.find(h, 4)
        while at >= 0:
            (u,) = struct.unpack_from("<d", data, at - 4)
            if "%.9g" % u == text:
                return True
            at = data.find(h, at + 1)
    return False


def find(path, text, value=None):
    with open(path, "rb") as f:
        data = f.read()
    print(f"{text}: {'found' if text.encode() in data else 'absent'}")
    if value is not None:
        print(f"{value}: {'found' if double_found(data, value) else 'absent'}")


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "capture":
        capture(sys.argv[2], float(sys.argv[3]))
    elif len(sys.argv) in (4, 5) and sys.argv[1] == "find":
        find(*sys.argv[2:])
    else:
        sys.exit(__doc__ or "usage: lo_capture.py capture OUT SECONDS | find CAPTURE TEXT [VALUE]")
