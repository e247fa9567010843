#!/usr/bin/python3
"""PyWavelets reference for tests/analysis_wavelet_test.cpp.

Usage: /usr/bin/python3 tests/analysis_pywt_reference.py CASES_IN RESULTS_OUT

CASES_IN holds, per case, a line "case WAVELET MODE LEVELS N" followed by one line of N samples.
RESULTS_OUT gets, per case, the line "case K" and then
  "coef I v..."  for I = 0..L: pywt.wavedec's list [cA_L, cD_L, ..., cD_1];
  "mra I v..."   for I = 0..L: pywt.waverec of coefficient I alone (all others zero), trimmed to
                 N samples, i.e. A_L for I = 0 and D_{L-I+1} otherwise;
every value written with repr() (17 significant digits, exact for doubles). Exits non-zero on any
error so the C++ test fails rather than skips.
"""
import sys

import numpy as np
import pywt


def main(path_in, path_out):
    with open(path_in) as f:
        lines = [ln for ln in f.read().splitlines() if ln.strip()]
    out = []
    for k in range(0, len(lines), 2):
        tag, wavelet, mode, levels, n = lines[k].split()
        assert tag == "case"
        x = np.array([float(v) for v in lines[k + 1].split()])
        assert x.size == int(n)
        coeffs = pywt.wavedec(x, wavelet, mode=mode, level=int(levels))
        out.append("case %d" % (k // 2))
        for i, c in enumerate(coeffs):
            out.append("coef %d %s" % (i, " ".join(repr(float(v)) for v in c)))
        for i in range(len(coeffs)):
            alone = [c if j == i else np.zeros_like(c) for j, c in enumerate(coeffs)]
            rec = pywt.waverec(alone, wavelet, mode=mode)[: x.size]
            out.append("mra %d %s" % (i, " ".join(repr(float(v)) for v in rec)))
    with open(path_out, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
