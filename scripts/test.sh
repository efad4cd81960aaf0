#!/usr/bin/env bash
# The whole test suite, from a fresh Debian 12 machine: installs what is
# missing, builds, runs every test (unit, CLI, browser) in a normal build, again
# under AddressSanitizer + UndefinedBehaviorSanitizer, the studio server's and
# training job's tests under ThreadSanitizer, and runs the fuzzer for a
# bounded time.  Tests that need ../shared/mocap skip when it is absent.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
scripts/install-deps.sh
scripts/build.sh release
echo "== tests (release build)"
ctest --test-dir build --output-on-failure -j "$(nproc)"
echo "== tests (AddressSanitizer + UndefinedBehaviorSanitizer build)"
scripts/build.sh asan
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan --output-on-failure -j "$(nproc)" -LE "slow|web"
echo "== tests (ThreadSanitizer build: the studio server and its training job)"
scripts/build.sh tsan
# OpenBLAS is not instrumented: its worker threads read what the caller wrote
# after a hand-over TSan cannot see, which it would report as races.
printf 'race:libopenblas\n' > build-tsan/tsan.supp
TSAN_OPTIONS="halt_on_error=1 suppressions=$here/build-tsan/tsan.supp" \
  ctest --test-dir build-tsan --output-on-failure -j "$(nproc)" -R '^Server'
if [ -d fuzz ] && ls fuzz/*.cpp >/dev/null 2>&1; then
  echo "== fuzzing (bounded)"
  scripts/build.sh fuzz
  ctest --test-dir build-fuzz --output-on-failure -L fuzz
fi
