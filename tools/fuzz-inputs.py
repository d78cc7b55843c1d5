#!/usr/bin/env python3
"""Mutation fuzzing of subcull's inputs: scene files (glTF, GLB, OBJ + MTL, TressFX) and the
scene manifest. Each case is a mutated copy of a seed (truncated, bytes set or flipped,
numbers replaced by nan / inf / 1e39 / 4294967295 / ..., 32-bit words overwritten with NaN,
inf or 0xFFFFFFFF, spans duplicated or deleted, an OBJ's vertices scaled by 10^-45..10^45); the seeds are shared scenes and a small OBJ
written here. A case passes when subcull either takes the file (exit 0, no error) or
refuses it with exit 2 and exactly one error line that names the file: the rule of
README's "Bad input". With --deep P, a fraction P of the files that load also go through
`subcull stats` and a small `subcull render` with culling, which must succeed or fail with
one such line (exit 1 or 2). Failing cases are kept in OUT/bad-N/ with what went wrong.

  tools/fuzz-inputs.py [--bin build/asan/subcull] [--cases 2000] [--seed 1] [--deep 0.1]
                       [--shared ../shared/scenes] [--out out/fuzz]

Use an ASan build (cmake --preset asan; ASAN_OPTIONS=detect_leaks=0) to catch memory errors
that do not crash. Not part of the tests: it needs the shared scenes and takes minutes."""
import argparse
import os
import random
import re
import shutil
import subprocess
import sys

OBJ_SEED = b"""mtllib m.mtl
o quad
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vn 0 0 1
vt 0 0
vt 1 0
vt 1 1
usemtl red
f 1/1/1 2/2/1 3/3/1
f 1//1 3//1 4//1
f -4 -3 -1
"""
MTL_SEED = b"newmtl red\nKd 0.8 0.1 0.1\nKe 0 0 0\nNs 10\nillum 2\n"
NUMBERS = [b"nan", b"-nan", b"inf", b"1e39", b"-1e39", b"4294967295", b"-1", b"0", b"-0",
           b"2147483648", b"99999999999999999999", b"1e-45"]
JSON_VALUES = [b"nan", b"1e39", b"-1", b"0", b"4294967296", b"null", b"true", b'"x"', b"[]",
               b"{}", b'"../x"', b"-0.0", b"1e-40"]
WORDS = [b"\xff\xff\xff\xff", b"\x00\x00\xc0\x7f", b"\x00\x00\x80\x7f", b"\x00\x00\x00\x80",
         b"\x00\x00\x00\x00", b"\xff\xff\xff\x7f"]
NUMBER_TOKEN = re.compile(rb"-?\d+(\.\d+)?([eE][-+]?\d+)?")


def mutate(rng, data, json_values=False):
    """One random mutation of `data`; returns (bytes, its name)."""
    d = bytearray(data)
    if not d:
        return b"", "empty"
    kind = rng.randrange(8)
    if kind == 7 and (data.startswith(b"v ") or b"\nv " in data):
        # An OBJ in other units: every vertex times 10^k, within and beyond the range of
        # magnitudes the tracer takes (README, Units).
        k = rng.randint(-45, 45)

        def scaled(line):
            words = line.split()
            if not line.startswith(b"v ") or len(words) < 4:
                return line
            return b" ".join([words[0]] + [repr(float(x) * 10.0 ** k).encode() for x in words[1:4]])
        try:
            return b"\n".join(scaled(l) for l in data.split(b"\n")), "scale"
        except ValueError:
            pass  # a vertex that is not a number: another mutation
    if kind == 0:
        return bytes(d[:rng.randrange(len(d))]), "truncate"
    if kind == 1:
        for _ in range(rng.randint(1, 8)):
            d[rng.randrange(len(d))] = rng.randrange(256)
        return bytes(d), "bytes"
    if kind == 2:
        for _ in range(rng.randint(1, 4)):
            d[rng.randrange(len(d))] ^= 1 << rng.randrange(8)
        return bytes(d), "flip"
    if kind == 3:
        tokens = list(NUMBER_TOKEN.finditer(data[:200000]))
        if tokens:
            out = bytes(d)
            picked = rng.sample(tokens, min(len(tokens), rng.randint(1, 3)))
            for m in sorted(picked, key=lambda m: -m.start()):  # back to front: offsets hold
                out = out[:m.start()] + rng.choice(JSON_VALUES if json_values else NUMBERS) + out[m.end():]
            return out, "number"
    if kind == 4 and len(d) >= 4:
        i = rng.randrange(len(d) - 3)
        if rng.random() < 0.7:
            i &= ~3  # most binary fields are 4-byte aligned
        d[i:i + 4] = rng.choice(WORDS)
        return bytes(d), "word"
    a = rng.randrange(len(d))
    b = min(len(d), a + rng.randint(1, 64))
    if kind == 5:
        return bytes(d[:b] + d[a:b] + d[b:]), "duplicate"
    return bytes(d[:a] + d[b:]), "delete"


def error_lines(stderr):
    text = stderr.decode("utf-8", "replace")
    return [l for l in text.splitlines() if l.strip() and not l.startswith("warning")]


def run(cmd, timeout=120):
    try:
        p = subprocess.run(cmd, capture_output=True, timeout=timeout)
        return p.returncode, error_lines(p.stderr)
    except subprocess.TimeoutExpired:
        return "timeout", []


def verdict(rc, lines, name, refusal_codes):
    """None when the outcome keeps the rule, else what broke it."""
    if rc == 0:  # status lines ("rendered ...") may go to stderr; errors may not
        errors = [l for l in lines if "error" in l.lower()]
        return "exit 0 with errors: %r" % errors[:3] if errors else None
    if rc not in refusal_codes:
        return "exit %s: %r" % (rc, lines[-3:])
    if len(lines) != 1 or name not in lines[0]:
        return "exit %s without one line naming %s: %r" % (rc, name, lines[:4])
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="build/asan/subcull")
    ap.add_argument("--cases", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--deep", type=float, default=0.0)
    ap.add_argument("--shared", default="../shared/scenes")
    ap.add_argument("--out", default="out/fuzz")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    shared = args.shared
    manifest = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenes", "manifest.json")

    def read(path):
        return open(path, "rb").read()

    # (extension, seed bytes, side files {name: bytes}); a missing shared scene is skipped.
    seeds = [("obj", OBJ_SEED, {"m.mtl": MTL_SEED}), ("json", read(manifest), {})]
    for ext, path, side in [
            ("gltf", "tree_sketchfab_smallpine/scene.gltf", {"scene.bin": "tree_sketchfab_smallpine/scene.bin"}),
            ("glb", "arch_openarena_oacmpdm1_crypt/oacmpdm1.glb", {}),
            ("tfx", "hair_tressfx_ponytail/tail.tfx", {})]:
        try:
            seeds.append((ext, read(os.path.join(shared, path)),
                          {n: read(os.path.join(shared, p)) for n, p in side.items()}))
        except OSError as e:
            print("skipping seed %s: %s" % (path, e), file=sys.stderr)

    case_dir = os.path.join(args.out, "case")
    outcomes = {}
    failures = 0
    for n in range(args.cases):
        ext, data, side = seeds[n % len(seeds)]
        shutil.rmtree(case_dir, ignore_errors=True)
        os.makedirs(case_dir)
        for name, content in side.items():
            if rng.random() < 0.3:
                content, _ = mutate(rng, content)
            open(os.path.join(case_dir, name), "wb").write(content)
        case, how = mutate(rng, data, json_values=ext == "json")
        if rng.random() < 0.3:
            case, how2 = mutate(rng, case, json_values=ext == "json")
            how += "+" + how2
        name = "case." + ext
        path = os.path.join(case_dir, name)
        open(path, "wb").write(case)

        if ext == "json":
            # The manifest: bench reads it whole before it looks for the scene.
            rc, lines = run([args.bin, "bench", path, "--scenes", "no-such-scene", "--no-gpu",
                             "--no-embree", "--no-plots", "--out", os.path.join(case_dir, "bench")])
            problem = verdict(rc, lines, name, (2,))
            if not problem and rc == 0:
                problem = "a manifest without the scene was accepted"
        else:
            rc, lines = run([args.bin, "info", path])
            problem = verdict(rc, lines, name, (2,))
            if not problem and rc == 0 and rng.random() < args.deep:
                for cmd in ([args.bin, "stats", path, "--size", "24x24", "--res", "4"],
                            [args.bin, "render", path, "--size", "24x16", "--spp", "1", "--cull", "lut",
                             "-o", os.path.join(case_dir, "render.exr")]):
                    deep_rc, deep_lines = run(cmd)
                    problem = verdict(deep_rc, deep_lines, name, (1, 2))
                    if problem or deep_rc != 0:
                        break
        key = "%s exit %s" % (ext, rc)
        outcomes[key] = outcomes.get(key, 0) + 1
        if problem:
            failures += 1
            kept = os.path.join(args.out, "bad-%d" % n)
            shutil.rmtree(kept, ignore_errors=True)
            shutil.copytree(case_dir, kept)
            open(os.path.join(kept, "problem.txt"), "w").write("%s (%s): %s\n" % (name, how, problem))
            print("case %d, %s (%s): %s" % (n, name, how, problem), flush=True)
    print("%d cases, %d broke the rule; outcomes: %s" % (
        args.cases, failures, ", ".join("%s: %d" % kv for kv in sorted(outcomes.items()))))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
