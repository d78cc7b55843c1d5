#!/usr/bin/env bash
# A/B of two (or more) subcull binaries on the default render, culling off and on,
# interleaved: A none, A lut, B none, B lut, ... for ROUNDS rounds. Prints, per binary,
# medians (and ranges) of the process CPU time (user + sys: on a shared machine it
# moves by about 3% between runs, where device time moves by 20%), the render's device
# time and the tracing stages' time, and culling over the baseline. Also checks that
# every image is byte-identical to the first binary's baseline.
#   tools/ab-render.sh ROUNDS BINARY_A BINARY_B [BINARY ...]
# Binaries are paths to `subcull` builds (copy one aside before changing the code).
set -euo pipefail
rounds="${1:?usage: tools/ab-render.sh ROUNDS BINARY_A BINARY_B [BINARY ...]}"
shift
[ "$#" -ge 2 ] || { echo "tools/ab-render.sh: give at least two binaries" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for ((r = 1; r <= rounds; ++r)); do
  i=0
  for bin in "$@"; do
    for cull in none lut; do
      /usr/bin/time -f "%U %S" -o "$work/time" "$bin" render --cull "$cull" -o "$work/$i-$cull.exr" \
        --stats "$work/$i-$cull.json" >/dev/null 2>&1
      python3 - "$work" "$i" "$cull" >>"$work/rows" <<'PY'
import json, sys
work, i, cull = sys.argv[1:]
user, system = map(float, open(f"{work}/time").read().split())
d = json.load(open(f"{work}/{i}-{cull}.json"))
stages = d["timings"]["stages"]
tracing = sum(stages[k]["ms"] for k in ("extend_primary", "extend_secondary", "connect")) / 1000
print(i, cull, user + system, d["timings"]["device_seconds"], tracing, d["counters"]["total"]["box_tests"])
PY
      cmp -s "$work/0-none.exr" "$work/$i-$cull.exr" || echo "WARNING: $bin --cull $cull: the image differs"
    done
    i=$((i + 1))
  done
done
python3 - "$work/rows" "$@" <<'PY'
import collections, statistics, sys
rows, names = sys.argv[1], sys.argv[2:]
d = collections.defaultdict(list)
for line in open(rows):
    i, cull, cpu, device, tracing, box = line.split()
    d[(int(i), cull)].append((float(cpu), float(device), float(tracing), int(box)))
def med(v): return statistics.median(v)
print("| binary | CPU s none | CPU s lut | rel. | device s none | device s lut | rel. | tracing s none | baseline M box tests/s in tracing |")
print("|---|---|---|---|---|---|---|---|---|")
for i, name in enumerate(names):
    n, l = d[(i, "none")], d[(i, "lut")]
    cn, cl = [x[0] for x in n], [x[0] for x in l]
    dn, dl = [x[1] for x in n], [x[1] for x in l]
    tn = [x[2] for x in n]
    print(f"| {name} | {med(cn):.2f} ({min(cn):.2f}-{max(cn):.2f}) | {med(cl):.2f} ({min(cl):.2f}-{max(cl):.2f}) | "
          f"{med(cl) / med(cn):.3f} | {med(dn):.3f} | {med(dl):.3f} | {med(dl) / med(dn):.3f} | {med(tn):.3f} | "
          f"{n[0][3] / med(tn) / 1e6:.1f} |")
PY
