#!/usr/bin/env bash
# Builds protofind (installing what is missing) and runs the whole test suite through ctest.
# Benchmarks are separate targets and are not run here (see scripts/bench.sh).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PROTOFIND_BUILD_DIR:-$root/build}

"$root/scripts/build.sh"
cd "$build"
ctest --output-on-failure -j "${PROTOFIND_TEST_JOBS:-2}" --timeout 600
