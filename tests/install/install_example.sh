#!/usr/bin/env bash
# `cmake --install` into a scratch prefix, then build the out-of-tree example
# (examples/train_matrix) against it with find_package(posemap), and run it on
# a small matrix: the objective must fall and the rows come back closely.
set -euo pipefail
build=${1:?usage: install_example.sh BUILD_DIR SOURCE_DIR}
src=${2:?usage: install_example.sh BUILD_DIR SOURCE_DIR}
work=$(mktemp -d "${TMPDIR:-/tmp}/posemap-install.XXXXXX")
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
test -x "$work/prefix/bin/posemap"
test -f "$work/prefix/share/posemap/samples/walk.bvh"
test -f "$work/prefix/include/posemap/gp/sgplvm.h"
# The installed program finds its samples without the source tree.
"$work/prefix/bin/posemap" --help >/dev/null
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
cmake -S "$src/examples/train_matrix" -B "$work/example" "${gen[@]}" \
  -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/example" >/dev/null
# 60 rows on a 1-D curve embedded in 6-D, with a little deterministic noise.
awk 'BEGIN { for (i = 0; i < 60; i++) { t = i / 59 * 6.283;
  printf "%.6f %.6f %.6f %.6f %.6f %.6f\n", sin(t), cos(t), sin(2*t), 0.5*cos(2*t), t/6, 0.01*((i*37)%11-5) } }' \
  > "$work/data.txt"
out=$("$work/example/train_matrix" "$work/data.txt" 100)
echo "$out"
awk '/^objective/ { if (!($4 < $2)) { print "objective did not fall"; exit 1 } }
     /^reconstruction rms/ { if (!($3 < 0.1 * $6)) { print "reconstruction too poor"; exit 1 } }' <<<"$out"
grep -q '^rows 60 columns 6$' <<<"$out"
echo "install example: ok"
