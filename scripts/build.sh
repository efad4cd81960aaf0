#!/usr/bin/env bash
# Configures and builds posemap.  Usage: scripts/build.sh [release|asan|tsan|fuzz] [TARGET...]
# release -> build/, asan -> build-asan/ (AddressSanitizer + UBSan), tsan -> build-tsan/
# (ThreadSanitizer, the application layer's tests only), fuzz -> build-fuzz/ (clang, libFuzzer)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
kind=${1:-release}
jobs=${POSEMAP_JOBS:-$(nproc)}
case "$kind" in
  release) dir=build; args=(-DCMAKE_BUILD_TYPE=Release) ;;
  # Line tables only (-g1): enough for the sanitizers' stack traces, and a
  # much lighter build than full debug information.  -O1, not -O2: with
  # ASan + UBSan instrumentation, -O2 made the compile 1.5x slower (leg_ik.cpp
  # 45 s against 31 s) for tests that run only a little faster.
  asan) dir=build-asan; args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
                              -DPOSEMAP_SANITIZE=ON -DPOSEMAP_BENCH=OFF) ;;
  # ThreadSanitizer at -O1 -g1, for the studio server and its training job
  # (the code that runs threads of its own): app_tests only, see below.
  tsan) dir=build-tsan; args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
                              -DPOSEMAP_SANITIZE=thread -DPOSEMAP_BENCH=OFF) ;;
  fuzz) dir=build-fuzz; args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DPOSEMAP_FUZZ=ON -DPOSEMAP_BENCH=OFF
                              -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++) ;;
  *) echo "build.sh: unknown kind '$kind' (release, asan, tsan or fuzz)" >&2; exit 2 ;;
esac
if [ -f "$here/web/package.json" ] && [ -d "$here/web/node_modules" ]; then
  (cd "$here/web" && npm run --silent build)
fi
cmake -S "$here" -B "$here/$dir" -G Ninja "${args[@]}" >/dev/null
shift || true
targets=()
for t in "$@"; do targets+=(--target "$t"); done
# The fuzz build needs only the fuzzer (clang, instrumented); the rest is built by the others.
[ "$kind" = fuzz ] && [ ${#targets[@]} -eq 0 ] && targets=(--target bvh_fuzzer)
# The TSan build needs only the server's tests (scripts/test.sh runs those).
[ "$kind" = tsan ] && [ ${#targets[@]} -eq 0 ] && targets=(--target app_tests)
cmake --build "$here/$dir" -j "$jobs" "${targets[@]}"
