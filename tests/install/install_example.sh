#!/usr/bin/env bash
# `cmake --install` into a scratch prefix, moved after installing; then build
# the out-of-tree examples against it: examples/train_matrix with
# find_package(posemap) and with pkg-config, run on a small matrix (the
# objective must fall and the rows come back closely), and examples/synth_bvh,
# the whole job on the installed sample clips.
set -euo pipefail
build=$(cd "${1:?usage: install_example.sh BUILD_DIR SOURCE_DIR}" && pwd)
src=$(cd "${2:?usage: install_example.sh BUILD_DIR SOURCE_DIR}" && pwd)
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
# Only the public headers: the private ones stay in src/, and every header
# installed finds each posemap header it includes.
test ! -e "$work/prefix/include/posemap/synth/captured_library.h"
test ! -e "$work/prefix/include/posemap/app"
for h in "$work"/prefix/include/posemap/*/*.h; do
  for inc in $(sed -n 's/^#include "\([a-z]*\/[a-z_0-9]*\.h\)".*/\1/p' "$h"); do
    test -f "$work/prefix/include/posemap/$inc" || { echo "$h includes $inc, which is not installed"; exit 1; }
  done
done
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

# The whole job through the library: BVH clips -> model -> maps -> query -> a
# new BVH, which the installed program then reads back.
cmake -S "$src/examples/synth_bvh" -B "$work/synth" "${gen[@]}" \
  -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/synth" >/dev/null
samples="$work/prefix/share/posemap/samples"
out=$("$work/synth/synth_bvh" "$work/synth.bvh" "$samples/walk.bvh" "$samples/jump_down.bvh" \
      "$samples/climb_ladder.bvh" --iterations 200)
echo "$out"
grep -q '^query L1,L1,L1,L2,L2: ' <<<"$out"
grep -q '^wrote .*synth.bvh: [1-9][0-9]* frames$' <<<"$out"
"$work/prefix/bin/posemap" inspect "$work/synth.bvh" | grep -q 'frames'
echo "install example: ok"
