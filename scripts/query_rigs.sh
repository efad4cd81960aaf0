#!/usr/bin/env bash
# The paper's two queries, {L1,L1,L1,L2,L2} and {L4,L2,L2,L5,L3}, with the
# default query settings on the built-in samples and on one model per shared
# rig (../shared/mocap), each with a standing or walking base frame.
# Usage: scripts/query_rigs.sh [POSEMAP] [OUT_DIR] [NORMALIZE] [THRESHOLD]
# Models are trained once into OUT_DIR (300 SCG iterations, the default
# encoding) and reused on later runs.  Prints: rig, base, cells of each query
# (and, when empty, the nearest matches' level distance) and how many of the
# captured poses (reconstructed training frames) have the asked levels, and
# how many grid cells pass the threshold.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
P=${1:-$here/build/posemap}
out=${2:-/tmp/posemap-query-rigs}
norm=${3:-balanced}
threshold=${4:-}  # empty: the default
M=$here/../shared/mocap
mkdir -p "$out"
train() {  # NAME ARGS...
  local name=$1; shift
  [ -f "$out/$name.json" ] || "$P" train "$@" --iterations 300 -o "$out/$name.json" >/dev/null
}
[ -d "$out/samples" ] || "$P" samples -o "$out/samples" >/dev/null
train samples "$out/samples/walk.bvh" "$out/samples/jump_down.bvh" "$out/samples/climb_ladder.bvh"
train cmu_mb "$M/cmu_mb/01_14.bvh" --every 8
train cmu_max "$M/cmu_max/131_01.bvh" "$M/cmu_max/131_03.bvh" --every 8
train bandai "$M/bandai/dataset-1_walk_normal_001.bvh" "$M/bandai/dataset-1_kick_normal_001.bvh" \
  "$M/bandai/dataset-1_punch_normal_001.bvh" --every 2
train cmu_daz "$M/cmu_daz/02_03.bvh" "$M/cmu_daz/salsa_10.bvh" --every 8
train sprint "$M/misc/sprint.bvh" --every 3
base() {  # cmu_mb's row 0 is its T-pose, so a standing frame later
  case $1 in
    samples) echo frame:walk:0 ;; cmu_mb) echo frame:01_14:20 ;; cmu_max) echo frame:131_01:2 ;;
    bandai) echo frame:dataset-1_walk_normal_001:0 ;; cmu_daz) echo frame:salsa_10:0 ;; sprint) echo frame:sprint:0 ;;
  esac
}
cells() {  # MODEL BASE LABELS
  "$P" query "$1" --base "$2" --labels "$3" --normalize "$norm" ${threshold:+--threshold "$threshold"} --json |
    node -e 'let s="";process.stdin.on("data",d=>s+=d).on("end",()=>{const j=JSON.parse(s);
      const c=`, captured ${j.captured_matches}, of ${j.confident_cells}`;
      console.log(j.cells>0?`${j.cells} cells${c}`:`empty (nearest ${j.nearest_distance} off${c})`)})'
}
printf '%-8s %-34s %-40s %s\n' rig base '{L1,L1,L1,L2,L2}' '{L4,L2,L2,L5,L3}'
for r in samples cmu_mb cmu_max bandai cmu_daz sprint; do
  b=$(base $r)
  printf '%-8s %-34s %-40s %s\n' "$r" "$b" "$(cells "$out/$r.json" "$b" L1,L1,L1,L2,L2)" "$(cells "$out/$r.json" "$b" L4,L2,L2,L5,L3)"
done
