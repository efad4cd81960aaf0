#!/usr/bin/env bash
# The Debian package: `cpack -G DEB` from the build folder, unpacked with
# `dpkg-deb -x` into a scratch root (no root rights, no system change), its
# control file checked, and `posemap demo` run from the unpacked tree.
set -euo pipefail
build=$(cd "${1:?usage: deb_package.sh BUILD_DIR}" && pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/posemap-deb.XXXXXX")
trap 'rm -rf "$work"' EXIT
(cd "$work" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/out" >/dev/null)
deb=$(ls "$work"/out/*.deb)
test -f "$deb"
dpkg-deb -f "$deb" Package Version Depends | tee "$work/control"
grep -q '^Package: posemap$' "$work/control"
grep -q 'libopenblas' "$work/control"
dpkg-deb -x "$deb" "$work/root"
test -x "$work/root/usr/bin/posemap"
test -f "$work/root/usr/share/posemap/samples/walk.bvh"
test -f "$work/root/usr/include/posemap/gp/sgplvm.h"
test -f "$(find "$work/root/usr/lib" -name posemapConfig.cmake | head -1)"
# The unpacked program runs the main job on its own samples.
"$work/root/usr/bin/posemap" demo -o "$work/demo" --iterations 100 --quiet >/dev/null
test -s "$work/demo/report.html"
echo "deb package: ok ($(basename "$deb"), $(du -h "$deb" | cut -f1))"
