#!/usr/bin/env bash
# Installs everything posemap's build, tests and studio need on Debian 12.
# Safe to run again: it only installs what is missing.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
pkgs=(build-essential cmake ninja-build clang lld libclang-rt-14-dev pkg-config
      libeigen3-dev libcli11-dev nlohmann-json3-dev libcpp-httplib-dev libboost1.74-dev libfmt-dev
      libstb-dev libopenblas-dev libgtest-dev libgmock-dev googletest libbenchmark-dev
      chromium pybind11-dev python3-pybind11 python3-dev python3-numpy python3-pytest python3-matplotlib)
# Node.js and npm: the machine may already have them from outside Debian (a
# newer Node); Debian's npm then conflicts with it, so only install what is absent.
command -v node >/dev/null 2>&1 || pkgs+=(nodejs)
command -v npm >/dev/null 2>&1 || pkgs+=(npm)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi
if [ -f "$here/web/package-lock.json" ] && [ ! -d "$here/web/node_modules" ]; then
  echo "install-deps: npm ci in web/"
  (cd "$here/web" && npm ci --no-audit --no-fund --loglevel=error)
fi
echo "install-deps: ok"
