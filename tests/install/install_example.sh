#!/usr/bin/env bash
# `cmake --install` into a scratch prefix, then build the out-of-tree example
# (examples/train_matrix) against it with find_package(posemap), and run it on
# a small matrix: the objective must fall and the rows come back closely.
set -euo pipefail
build=${1:?usage: install_example.sh BUILD_DIR SOURCE_DIR}
src=${2:?usage: install_example.sh BUILD_DIR SOURCE_DIR}
work=$(mktemp -d "${TMPDIR:-/tmp}/posemap-install.XXXXXX")
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/installed" >/dev/null
# Relocatable: the tree is moved after installing, and everything below uses
# it where it now is (no path from the build machine in the package).
mv "$work/installed" "$work/prefix"
if grep -rq --include='*.cmake' --include='*.pc' -- "$work/installed\|$build" "$work/prefix"; then
  echo "the installed package names the build or install path"; exit 1
fi
# posemap's warnings-as-errors are its own, not its consumers'.
if grep -rq --include='*.cmake' --include='*.pc' -- "-Werror" "$work/prefix"; then echo "the package forces -Werror on consumers"; exit 1; fi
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
# The same program through pkg-config (posemap.pc, relative to the moved tree).
pcdir=$(dirname "$(find "$work/prefix" -name posemap.pc | head -1)")
test -n "$pcdir"
PKG_CONFIG_PATH="$pcdir" pkg-config --exists posemap
c++ -std=c++20 -O1 "$src/examples/train_matrix/main.cpp" -o "$work/train_matrix_pc" \
  $(PKG_CONFIG_PATH="$pcdir" pkg-config --cflags --libs posemap)
"$work/train_matrix_pc" "$work/data.txt" 20 | grep -q '^rows 60 columns 6$'

echo "install example: ok"
