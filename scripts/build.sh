#!/usr/bin/env bash
# Installs missing Debian packages, configures (Release) and builds protofind.
#   PROTOFIND_BUILD_DIR  build folder (default: build/ in the checkout)
#   PROTOFIND_JOBS       parallel compile jobs (default: number of cores)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PROTOFIND_BUILD_DIR:-$root/build}
jobs=${PROTOFIND_JOBS:-$(nproc)}

"$root/scripts/deps.sh"

generator=()
if [ ! -f "$build/CMakeCache.txt" ] && command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "$jobs"
