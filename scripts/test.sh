#!/usr/bin/env bash
# Command two of the README (and what CI runs): installs the packages, builds and runs the whole
# test suite three times: the default configuration (with the Vulkan tests on lavapipe and the
# validation layers), the CPU-only mode (-DWINGMAN_VULKAN=OFF), then under AddressSanitizer +
# UndefinedBehaviorSanitizer (these two without the benchmarks, which the default one tests; the
# sanitizers skip the tests labelled `long`). Tests that need ../shared/data skip with a message when it is
# absent.
set -euo pipefail
cd "$(dirname "$0")/.."
# ccache: paths relative to the checkout and no working directory in the hash, so that the
# configurations share every object compiled with the same flags (the CPU-only build reuses the
# default build's), and a second clone reuses the first's.
export CCACHE_BASEDIR="${PWD}" CCACHE_NOHASHDIR=1
bash scripts/install_deps.sh
for preset in default cpu-only asan; do
  echo "=== ${preset}: configure, build, test"
  cmake --preset "${preset}" >/dev/null
  cmake --build --preset "${preset}"
  ctest --preset "${preset}"
done
echo "=== all test suites passed"
