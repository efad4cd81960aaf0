#!/usr/bin/env bash
# Lower layers never include higher ones:
#   base < motion < model, base < gp < model, model < maps < synth < app
# (gp is a plain GP library: it knows nothing of skeletons or motion), and
# maps never reaches the BVH reader (poses from files come through
# model/pose_source.h).
set -u
src=${1:?usage: check_layers.sh SRC_DIR}
bad=0
# forbid LAYER "HIGHER..." : LAYER must not include any of HIGHER's headers.
forbid() {
  local layer=$1
  shift
  [ -d "$src/$layer" ] || return 0
  for higher in "$@"; do
    if grep -rnE "#include \"$higher" "$src/$layer"; then
      echo "layering: $layer includes $higher"
      bad=1
    fi
  done
}
forbid base motion/ gp/ model/ maps/ synth/ app/
forbid motion gp/ model/ maps/ synth/ app/
forbid gp motion/ model/ maps/ synth/ app/
forbid model maps/ synth/ app/
forbid maps synth/ app/ motion/bvh.h
forbid synth app/
[ $bad -eq 0 ] && echo "layering: ok"
exit $bad
