#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Independent reference for the havreplay integration test: a_hw per handle axis of a
# recording, by applying the analog Wh (H, also imported by other tests) (ISO 8041-1 parameters) in the frequency domain to the
# whole zero-padded recording. Shares no code with havd. Prints JSON {"x":..,"y":..,"z":..}.
import json, sys
import numpy as np
from scipy.io import wavfile

f1, f2, f3, f4, q1, q2, q4 = 10**0.8, 10**3.1, 100/(2*np.pi), 100/(2*np.pi), 1/np.sqrt(2), 1/np.sqrt(2), 0.64
def H(f):
    s = 2j*np.pi*f
    w1, w2, w3, w4 = (2*np.pi*x for x in (f1, f2, f3, f4))
    return (s*s/(s*s + w1*s/q1 + w1*w1)) * (w2*w2/(s*s + w2*s/q2 + w2*w2)) * \
           ((1 + s/w3)/(1 + s/(q4*w4) + (s/w4)**2))

def main(path):
    fs, x = wavfile.read(path)
    x = x.astype(np.float64)
    n = len(x)
    N = 1 << int(np.ceil(np.log2(n + 4*fs)))
    fr = np.fft.rfftfreq(N, 1/fs)
    out = {}
    for c, name in enumerate("xyz"):
        y = np.fft.irfft(np.fft.rfft(x[:, c], N) * H(fr), N)[:n]
        out[name] = float(np.sqrt(np.mean(y**2)))
    print(json.dumps(out))

if __name__ == "__main__":
    main(sys.argv[1])
