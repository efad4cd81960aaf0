#!/usr/bin/env bash
# The main job on the built-in sample motions, from a fresh Debian 12 machine:
# installs what is missing, builds, and runs `posemap demo` (outputs in demo-out/).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
scripts/install-deps.sh
scripts/build.sh release
build/posemap demo -o demo-out "$@"
