#!/usr/bin/env bash
# The new user's path on every rig of ../shared/mocap, at full rate and with
# every default: train on the rig's folder, draw the maps, ask the paper's two
# queries, synthesise a motion through two captured frames and a query, and
# measure it against the training clips.  Prints one block per rig (times,
# model kind, query answers, the motion's figures beside the captures') and
# leaves every file in OUT_DIR (default /tmp/posemap-rig-check) to look at:
# the maps' overview.png, the synthesis' filmstrip synth.png.
# Usage: scripts/rig_check.sh [POSEMAP] [OUT_DIR] [RIG...]
# (RIG: cmu_mb cmu_max cmu_daz bandai misc; all by default.)  Training runs
# 1000 iterations per rig: the whole script takes about 25 minutes here.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
P=${1:-$here/build/posemap}
out=${2:-/tmp/posemap-rig-check}
shift $(($# > 2 ? 2 : $#))
rigs=("$@")
[ ${#rigs[@]} -gt 0 ] || rigs=(cmu_mb cmu_max cmu_daz bandai misc)
M=$here/../shared/mocap
[ -d "$M" ] || { echo "rig_check: $M is absent (the shared clips); nothing to check" >&2; exit 1; }
# A captured frame near the start of the rig's first and last clip (cmu_mb's
# frame 0 is its T-pose).
first() { ls "$M/$1"/*.bvh | head -1 | xargs basename | sed 's/\.bvh$//'; }
last() { ls "$M/$1"/*.bvh | tail -1 | xargs basename | sed 's/\.bvh$//'; }
secs() { local t0=$1; echo "$(( $(date +%s) - t0 )) s"; }
for r in "${rigs[@]}"; do
  d=$out/$r
  mkdir -p "$d"
  echo "== $r: $(ls "$M/$r"/*.bvh | wc -l) clips"
  t=$(date +%s)
  "$P" train "$M/$r" -o "$d/model.json" --json >"$d/train.json" 2>"$d/train.log"
  grep -m1 "training a" "$d/train.log" | sed 's/^posemap: /  /'
  node -e 'const j=require(process.argv[1]);console.log(`  ${j.iterations} ${j.optimizer} iterations, objective ${j.objective.toFixed(1)} from ${j.initial_objective.toFixed(1)}, ${j.seconds.toFixed(1)} s`)' \
    "$d/train.json"
  echo "  train took $(secs "$t")"
  t=$(date +%s)
  "$P" maps "$d/model.json" --base mean -o "$d/maps" >"$d/maps.log"
  echo "  maps took $(secs "$t"): $d/maps/overview.png"
  for q in L1,L1,L1,L2,L2 L4,L2,L2,L5,L3; do
    "$P" query "$d/model.json" --labels "$q" --json |
      node -e 'let s="";process.stdin.on("data",c=>s+=c).on("end",()=>{const j=JSON.parse(s);
        console.log(`  query ${process.argv[1]}: ${j.cells} cells` + (j.cells ? "" : `, nearest ${j.nearest_distance} levels off`))})' "$q"
  done
  a=$(first "$r") b=$(last "$r")
  "$P" synth "$d/model.json" --key "frame:$a:10" --key query:L4,L2,L2,L5,L3 --key "frame:$b:10" \
    -o "$d/synth.bvh" >"$d/synth.log"
  grep -iE "frames|slowed|lock" "$d/synth.log" | head -3 | sed 's/^/  synth: /'
  "$P" metrics "$d/synth.bvh" $(for f in "$M/$r"/*.bvh; do echo --reference "$f"; done) >"$d/metrics.txt"
  sed 's/^/  /' "$d/metrics.txt"
  "$P" render "$d/synth.bvh" -o "$d/synth.png" >/dev/null
done
