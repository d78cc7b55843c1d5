#!/usr/bin/env python3
"""Summarizes the `subcull stats --json` files of tools/bench-cpu.sh (out/bench/*.json)
as two Markdown tables (R = 4 and R = 6): relative (box + triangle) / box / triangle
tests per configuration and scene, in % of each scene's baseline.
  tools/stats_summary.py [FOLDER] [SET]   SET: total (default), primary, diffuse or aimed"""
import json
import os
import sys

folder = sys.argv[1] if len(sys.argv) > 1 else "out/bench"
ray_set = sys.argv[2] if len(sys.argv) > 2 else "total"
order = ["testhair1_ribbons", "ponytail_ribbons", "cocoa_temple", "cornfield_crossing", "scene",
         "ravenbridge_mansion", "oacmpdm1", "stanford-bunny", "armadillo_armadillo", "bunny_bunny_hr"]
kinds = ["exact raw dda", "exact raw lut", "approx1 raw lut", "approx2 raw lut", "approx3 raw lut",
         "exact cb-freq lut", "exact cb-opt lut", "approx1 cb-opt lut"]


def rel(c, b, key):
    return 100.0 * c[ray_set][key] / b[ray_set][key]


for res in (4, 6):
    print(f"\n### R = {res}: relative (box + triangle) / box / triangle tests, % of the baseline\n")
    print("| scene | tris | base box/ray | base tri/ray | " + " | ".join(kinds) + " |")
    print("|---|---|---|---|" + "---|" * len(kinds))
    for name in order:
        path = os.path.join(folder, name + ".json")
        if not os.path.exists(path):
            continue
        j = json.load(open(path))
        b = j["baseline"]
        configs = {c["name"]: c for c in j["configurations"]}
        rays = b[ray_set]["rays"]
        row = [os.path.basename(j["scene"]), str(j["triangles"]),
               "%.1f" % (b[ray_set]["box_tests"] / rays), "%.1f" % (b[ray_set]["tri_tests"] / rays)]
        for k in kinds:
            c = configs[f"R{res} {k}"]
            row.append("%.1f / %.1f / %.1f" % (rel(c, b, "intersections"), rel(c, b, "box_tests"),
                                               rel(c, b, "tri_tests")))
        print("| " + " | ".join(row) + " |")
