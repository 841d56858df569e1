#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# The scipy peer of `havreplay` for bench/bench_replay.sh: read the recording, sosfilt the three
# Wh sections (havreplay's own coefficients, passed in) over the channels, compute a_hw. Two
# variants, each best of N wall time with imports excluded (the interpreter's start-up is not
# counted against it): "all" weights every channel (the definition of the baseline);
# "handle" only the three handle channels that havreplay weights (the stricter comparison).
import json, sys, time
import numpy as np
from scipy.io import wavfile
from scipy.signal import sosfilt

path, sos_path, reps = sys.argv[1], sys.argv[2], int(sys.argv[3])
sos = np.loadtxt(sos_path).reshape(3, 6)
out = {}
for name, chans in (("handle", 3), ("all", None)):
    best = None
    for _ in range(reps):
        t0 = time.perf_counter()
        fs, x = wavfile.read(path)
        n = x.shape[1] if chans is None else chans
        ahw = [float(np.sqrt(np.mean(sosfilt(sos, x[:, c].astype(np.float64))**2))) for c in range(n)]
        dt = time.perf_counter() - t0
        best = dt if best is None else min(best, dt)
    out[name] = {"seconds": best, "ahw": ahw[:3]}
out["frames"], out["channels"] = int(x.shape[0]), int(x.shape[1])
print(json.dumps(out))
