#!/usr/bin/python3
"""Compares two riser result files bit for bit: every dataset and every attribute, except the
wall-clock ones (root attribute wall_time_s, group /timings). Exit 0 when identical, 1 with the
first difference otherwise. Usage: compare_h5.py A.h5 B.h5"""
import sys

import h5py
import numpy as np

SKIP_ATTRS = {("/", "wall_time_s")}
SKIP_GROUPS = ("/timings",)


def collect(f):
    items = {}

    def visit(name, obj):
        path = "/" + name
        if path.startswith(SKIP_GROUPS):
            return
        if isinstance(obj, h5py.Dataset):
            items[("data", path)] = obj[()]
        for k, v in obj.attrs.items():
            items[("attr", path, k)] = v

    for k, v in f.attrs.items():
        if ("/", k) not in SKIP_ATTRS:
            items[("attr", "/", k)] = v
    f.visititems(visit)
    return items


def same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind == "f":
        return a.tobytes() == b.tobytes()
    return bool(np.all(a == b))


def main(argv):
    with h5py.File(argv[1], "r") as fa, h5py.File(argv[2], "r") as fb:
        a, b = collect(fa), collect(fb)
    if a.keys() != b.keys():
        diff = sorted(set(a.keys()) ^ set(b.keys()))[:5]
        print("different entries:", diff)
        return 1
    for key in sorted(a.keys()):
        if not same(a[key], b[key]):
            print("differs:", key)
            return 1
    print("identical:", len(a), "entries")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
