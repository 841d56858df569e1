#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Seeded synthetic rock-drill recordings for the demo, the integration tests and the benchmark:
# an impact train at f_op with 2 % cycle jitter exciting decaying resonances (body), the
# handle a softened copy of it, sensor noise. Writes float WAV (6 channels) or CSV.
import argparse, sys
import numpy as np
from scipy.signal import oaconvolve

def synth(fs, dur, seed, fop=33.0, level=1.0):
    rng = np.random.default_rng(seed)
    n = int(round(fs * dur))
    t = np.arange(n) / fs
    imp = np.zeros(n)
    tk = 0.05
    while tk < dur:
        k = int(tk * fs)
        if k < n:
            imp[k] += 1.0 + 0.1 * rng.standard_normal()
        tk += (1.0 / fop) * (1 + 0.02 * rng.standard_normal())
    out = np.zeros((n, 6))
    # decaying modes: (frequency Hz, damping ratio, gain) per axis of the body
    modes = [(fop, 0.3, 30.0), (2 * fop, 0.2, 12.0), (180.0, 0.05, 40.0), (820.0, 0.03, 60.0),
             (2100.0, 0.02, 40.0)]
    L = int(0.2 * fs)
    tt = np.arange(L) / fs
    for ax, g_ax in zip((3, 4, 5), (0.35, 0.45, 1.0)):
        h = np.zeros(L)
        for f, z, g in modes:
            if f < 0.45 * fs:
                wd = 2 * np.pi * f * np.sqrt(1 - z * z)
                m = g * np.exp(-z * 2 * np.pi * f * tt) * np.sin(wd * tt + rng.uniform(0, 6.28))
                h += m - m.mean()   # a piezo sensor carries no DC: zero-mean ringing
        out[:, ax] = g_ax * level * oaconvolve(imp, h)[:n]
    # handle: the body through a soft mount (first-order roll-off above ~60 Hz) plus hand motion
    from scipy.signal import lfilter, butter
    b, a = butter(2, 60.0 / (fs / 2))
    for ax in range(3):
        out[:, ax] = 0.8 * lfilter(b, a, out[:, ax + 3]) + 0.15 * out[:, ax + 3]
    out += 0.05 * rng.standard_normal(out.shape)
    return t, out.astype(np.float32)

def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument('--fs', type=float, default=10000)
    p.add_argument('--duration', type=float, default=10)
    p.add_argument('--seed', type=int, default=1)
    p.add_argument('--fop', type=float, default=33.0)
    p.add_argument('--level', type=float, default=1.0)
    p.add_argument('--axes', default='x,y,z,body_x,body_y,body_z')
    p.add_argument('--out', required=True)
    a = p.parse_args()
    t, x = synth(a.fs, a.duration, a.seed, a.fop, a.level)
    names = ['x', 'y', 'z', 'body_x', 'body_y', 'body_z']
    cols = [names.index(c) for c in a.axes.split(',')]
    x = x[:, cols]
    if a.out.endswith('.csv'):
        with open(a.out, 'w') as f:
            f.write('t,' + ','.join(names[c] for c in cols) + '\n')
            np.savetxt(f, np.column_stack([t, x]), fmt='%.9g', delimiter=',')
    else:
        from scipy.io import wavfile
        wavfile.write(a.out, int(a.fs), x)

if __name__ == '__main__':
    main()
