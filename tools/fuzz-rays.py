#!/usr/bin/env python3
"""Hostile ray files for `subcull trace`: rays of six kinds against a scene (around its
bounds; zero and signed-zero components; directions scaled by 1e-30..1e30; components
set to 0, subnormals, 1e-7 or 1e30; origins far out; tmin and tmax windows), traced on
the CPU and the GPU, with culling off and by table (R = 4 and 6, and with the triangle
masks of the extension). Every run must exit 0
and write the CPU's hits: the same triangle and t within 1e-6 relative on the GPU, and
bit for bit with culling on the CPU. A file the reader refuses fails the run (the
generator writes only valid rays). Far origins (--far, scene sizes times 10^k) are off by
default: from far enough the rounding guards widen every box a ray reaches, a ray
visits every node, and on lavapipe the trace stops with its loop-limit error.

  tools/fuzz-rays.py SCENE [--bin build/release/subcull] [--rays 4000] [--seed 1]
                     [--kinds 0,1,2,3,5] [--far 1e2,1e3] [--out out/fuzz-rays]"""
import argparse
import math
import os
import random
import struct
import subprocess
import sys

FLT_MIN = 1.1754944e-38
RUNS = [("cpu", []), ("cpu-lut4", ["--cull", "lut", "--res", "4"]), ("cpu-lut6", ["--cull", "lut", "--res", "6"]),
        ("cpu-tri4", ["--cull", "lut", "--res", "4", "--triangle-masks"]),
        ("gpu", ["--gpu"]), ("gpu-lut4", ["--gpu", "--cull", "lut", "--res", "4"]),
        ("gpu-lut6", ["--gpu", "--cull", "lut", "--res", "6"]),
        ("gpu-tri6", ["--gpu", "--cull", "lut", "--res", "6", "--triangle-masks"]),
        ("gpu-raw-tri4", ["--gpu", "--cull", "lut", "--res", "4", "--codebook", "none", "--triangle-masks"])]


def scene_bounds(binary, scene):
    out = subprocess.run([binary, "info", scene], capture_output=True, text=True, check=True).stdout
    line = next(l for l in out.splitlines() if l.startswith("bounds"))
    numbers = line.replace("bounds", "").replace("(", "").replace(")", "").replace("..", ",").split(",")
    values = [float(x) for x in numbers]
    return values[:3], values[3:]


def make_rays(rng, lo, hi, count, kinds, fars):
    def point(spread):
        return [lo[i] + (hi[i] - lo[i]) * (0.5 + spread * (rng.random() - 0.5)) for i in range(3)]

    rays = []
    for _ in range(count):
        kind = rng.choice(kinds)
        origin = point(rng.choice([1.0, 3.0, 100.0]))
        target = point(1.0)
        d = [target[i] - origin[i] for i in range(3)]
        if kind == 1:  # zero components of either sign
            d = [rng.choice([0.0, -0.0]) if rng.random() < 0.5 else x for x in d]
        elif kind == 2:  # tiny or huge directions
            scale = rng.choice([1e-30, 1e-20, 1e20, 1e30])
            scale = min(scale, 1e37 / max(max(abs(x) for x in d), 1e-30))  # a large scene's rays stay floats
            d = [x * scale for x in d]
        elif kind == 3:  # extreme components
            extremes = [0.0, -0.0, FLT_MIN / 2, -FLT_MIN / 2, 1e-45, 1e-38, 1e-7, 1e30, -1e30, 1.0]
            d = [rng.choice(extremes) if rng.random() < 0.4 else x for x in d]
        elif kind == 4:  # far origins, aimed back at the scene
            far = rng.choice(fars)
            origin = [x * far for x in origin]
            d = [t - o for t, o in zip(target, origin)]
        if all(abs(x) < FLT_MIN for x in d):  # subnormals read as zero: keep the ray valid
            d[rng.randrange(3)] = rng.choice([1.0, -1.0])
        tmin = rng.choice([0.0, 0.0, 1e-4, 0.5, 1e-30])
        tmax = max(tmin, rng.choice([math.inf, math.inf, 1e30, 1.0, 1e-3, tmin]))  # kind 5 too
        rays.append(struct.pack("<8f", *origin, tmin, *d, tmax))
    return rays


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--bin", default="build/release/subcull")
    ap.add_argument("--rays", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--kinds", default="0,1,2,3,5")
    ap.add_argument("--far", default="1e2,1e3")
    ap.add_argument("--out", default="out/fuzz-rays")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    os.makedirs(args.out, exist_ok=True)
    kinds = [int(k) for k in args.kinds.split(",")]
    fars = [float(f) for f in args.far.split(",")]
    lo, hi = scene_bounds(args.bin, args.scene)
    rays = make_rays(rng, lo, hi, args.rays, kinds, fars)
    ray_file = os.path.join(args.out, "rays.bin")
    open(ray_file, "wb").write(b"".join(rays))

    hits = {}
    failures = 0
    for name, options in RUNS:
        hit_file = os.path.join(args.out, name + ".bin")
        p = subprocess.run([args.bin, "trace", args.scene, "--rays", ray_file, "--hits", hit_file] + options,
                           capture_output=True, text=True)
        if p.returncode != 0:
            failures += 1
            print("%s: exit %d: %s" % (name, p.returncode, p.stderr.strip().splitlines()[-1:]))
            continue
        data = open(hit_file, "rb").read()
        hits[name] = [struct.unpack_from("<fIff", data, 16 * i) for i in range(len(rays))]
    reference = hits.get("cpu")
    if reference is None:
        return 1
    print("%d rays (kinds %s), %d CPU hits" % (len(rays), args.kinds,
                                               sum(h[1] != 0xFFFFFFFF for h in reference)))
    for name, got in hits.items():
        if name == "cpu":
            continue
        bad = []
        for i, (a, b) in enumerate(zip(reference, got)):
            if name.startswith("cpu"):
                same = a == b  # culling never changes a hit, to the bit
            else:
                same = a[1] == b[1] and (a[0] == b[0] or abs(a[0] - b[0]) <= 1e-6 * abs(a[0]))
            if not same:
                bad.append(i)
        print("%-10s %d mismatches" % (name, len(bad)))
        for i in bad[:3]:
            print("  ray %d %s: cpu %s, %s %s" % (i, struct.unpack("<8f", rays[i]), reference[i], name, got[i]))
        failures += bool(bad)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
