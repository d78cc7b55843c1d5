#!/usr/bin/env bash
# CPU benchmarks: BVH build figures (`subcull info`) and the relative-intersections
# table (`subcull stats`) for every shared scene, into out/bench/ (out/bench-aimed/ with
# AIMED rays aimed at the surface added to the stats rays). Markdown on stdout.
#   tools/bench-cpu.sh [SHARED_SCENES_DIR] [STATS_SIZE] [AIMED]
set -euo pipefail
cd "$(dirname "$0")/.."
scenes_dir="${1:-../shared/scenes}"
size="${2:-448x448}"
aimed="${3:-0}"
out=out/bench
[ "$aimed" = 0 ] || out=out/bench-aimed
app=${SUBCULL_APP:-build/release/subcull}
[ -x "$app" ] || tools/build.sh subcull >/dev/null
mkdir -p "$out"
scenes=(
  hair_tressfx_testhair1/testhair1_ribbons.glb
  hair_tressfx_ponytail/ponytail_ribbons.glb
  foliage_stk_cocoa_temple/cocoa_temple.glb
  foliage_stk_cornfield_crossing/cornfield_crossing.glb
  tree_sketchfab_smallpine/scene.gltf
  arch_stk_ravenbridge_mansion/ravenbridge_mansion.glb
  arch_openarena_oacmpdm1_crypt/oacmpdm1.glb
  scan_stanford_bunny/stanford-bunny.obj
  scan_odedstein_armadillo_bunny/armadillo_armadillo.obj
  scan_odedstein_armadillo_bunny/bunny_bunny_hr.obj
)
echo "## BVH build ($(nproc) threads, $(date -u +%F))"
echo
echo "| scene | triangles | build s | M triangles/s | SAH cost | depth | MiB |"
echo "|---|---|---|---|---|---|---|"
for s in "${scenes[@]}"; do
  f="$scenes_dir/$s"
  [ -f "$f" ] || { echo "| $s | missing | | | | | |"; continue; }
  # Median of three builds.
  best=$(for i in 1 2 3; do "$app" info "$f" 2>/dev/null | awk '/^build time/{print $3}'; done | sort -n | sed -n 2p)
  "$app" info "$f" 2>/dev/null > "$out/info.txt"
  tris=$(awk '/^triangles/{print $2}' "$out/info.txt")
  sah=$(awk '/^SAH cost/{print $3}' "$out/info.txt")
  depth=$(awk '/^depth/{print $2}' "$out/info.txt")
  mib=$(awk '/^memory/{print $2}' "$out/info.txt")
  rate=$(awk -v t="$tris" -v s="$best" 'BEGIN{printf "%.2f", t/s/1e6}')
  echo "| $(basename "$s") | $tris | $best | $rate | $sah | $depth | $mib |"
done
echo
echo "## Relative intersections (subcull stats --size $size --aimed $aimed --res 4,6)"
for s in "${scenes[@]}"; do
  f="$scenes_dir/$s"
  [ -f "$f" ] || continue
  name=$(basename "${s%.*}")
  echo
  "$app" stats "$f" --size "$size" --aimed "$aimed" --res 4,6 --json "$out/$name.json" 2>/dev/null
done
