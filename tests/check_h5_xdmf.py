#!/usr/bin/python3
"""Opens an HDF5 result with h5py and parses its XDMF file; checks that every dataset the XDMF
references exists with the stated dimensions. Exit 0 on success, 1 with a message otherwise.
Usage: check_h5_xdmf.py RESULT.h5 RESULT.xmf"""
import os
import sys
import xml.etree.ElementTree as ET

import h5py


def main(h5_path, xmf_path):
    with h5py.File(h5_path, "r") as f:
        root = ET.parse(xmf_path).getroot()
        items = [d for d in root.iter("DataItem") if d.get("Format") == "HDF"]
        if not items:
            print("no HDF data items in", xmf_path)
            return 1
        for item in items:
            file_part, dataset = item.text.strip().split(":", 1)
            if os.path.basename(h5_path) != file_part:
                print("XDMF points at", file_part, "not", os.path.basename(h5_path))
                return 1
            dims = tuple(int(v) for v in item.get("Dimensions").split())
            if dataset not in f:
                print("missing dataset", dataset)
                return 1
            if f[dataset].shape != dims:
                print("dataset", dataset, "has shape", f[dataset].shape, "not", dims)
                return 1
        print("ok:", len(items), "datasets referenced; root attributes:", sorted(f.attrs.keys()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
