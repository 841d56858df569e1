#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Reference for tests/test_wh_filter.c: the exact analog Wh (ISO 8041-1 parameters) applied to
# saw-tooth bursts at 500 rad/s, by a long zero-padded FFT (the response of H(j2 pi f) to the
# band-limited signal the samples describe; 2^21 points leave the wrapped tail < 1e-12).
# Output rows: fs_hz, cycles, amplitude, window_s, weighted r.m.s. over [0, window_s).
# Run: /usr/bin/python3 tests/ref/wh_bursts.py > tests/ref/wh_bursts.csv
import numpy as np

f1, f2, f3, f4, q1, q2, q4 = 10**0.8, 10**3.1, 100/(2*np.pi), 100/(2*np.pi), 1/np.sqrt(2), 1/np.sqrt(2), 0.64

def H(f):
    s = 2j*np.pi*f
    w1, w2, w3, w4 = (2*np.pi*x for x in (f1, f2, f3, f4))
    return (s*s/(s*s + w1*s/q1 + w1*w1)) * (w2*w2/(s*s + w2*s/q2 + w2*w2)) * \
           ((1 + s/w3)/(1 + s/(q4*w4) + (s/w4)**2))

def burst(fs, cycles, amp):
    # must match burst() in tests/test_wh_filter.c
    f = 500/(2*np.pi)
    n = int(np.floor(cycles*fs/f))
    i = np.arange(n)
    ph = f*i/fs + 0.5
    return amp*(2*(ph - np.floor(ph)) - 1)

print("fs_hz,cycles,amplitude,window_s,rms")
for fs in (5000.0, 7161.458, 10000.0, 48000.0):
    for cycles in (1, 2, 4, 8, 16):
        amp = 10.0
        x = burst(fs, cycles, amp)
        N = 1 << 21
        X = np.fft.rfft(x, N)
        fr = np.fft.rfftfreq(N, 1/fs)
        y = np.fft.irfft(X*H(fr), N)
        for win in (0.25, 1.0):
            m = int(round(win*fs))
            print(f"{fs:.6f},{cycles},{amp},{win},{np.sqrt(np.mean(y[:m]**2)):.12g}")
