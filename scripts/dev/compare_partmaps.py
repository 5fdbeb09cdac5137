#!/usr/bin/python3
"""Developer tool: compares two relaxed.json files (xparam.partmap/1) part by part: largest
difference of the relaxed source/target disk positions and of the image points, whether the
image faces agree, and the iteration counts. usage: compare_partmaps.py A.json B.json"""
import json
import sys

import numpy as np


def parts(path):
    with open(path) as f:
        return json.load(f)["parts"]


def arr(p, key):
    return np.asarray(p.get(key, []), dtype=np.float64)


a, b = parts(sys.argv[1]), parts(sys.argv[2])
if len(a) != len(b):
    sys.exit(f"part counts differ: {len(a)} vs {len(b)}")
worst = 0.0
for k, (pa, pb) in enumerate(zip(a, b)):
    row = [f"part {k}"]
    for key in ("uv", "target_uv", "point"):
        if key in pa and key in pb:
            d = float(np.max(np.abs(arr(pa, key) - arr(pb, key)))) if len(pa[key]) else 0.0
            worst = max(worst, d) if key != "point" else worst
            row.append(f"{key} {d:.3g}")
    if "target_face" in pa:
        fa, fb = np.asarray(pa["target_face"]), np.asarray(pb["target_face"])
        row.append(f"faces differ {int(np.sum(fa != fb))}/{len(fa)}")
    sa, sb = pa.get("stats", {}), pb.get("stats", {})
    row.append(f"iterations {sa.get('iterations')}/{sb.get('iterations')}")
    print(", ".join(row))
print(f"largest disk position difference {worst:.3g}")
