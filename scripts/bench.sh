#!/usr/bin/env bash
# Builds protofind and runs the benchmarks, printing their figures. Not part of the test run.
#   scripts/bench.sh [OUT_DIR]     (default: build/bench)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PROTOFIND_BUILD_DIR:-$root/build}
out=${1:-$build/bench}
# Open3D is only for the side-by-side ICP timing; the bench target links it when present.
if ! dpkg-query -W -f='${Status}' libopen3d-dev 2>/dev/null | grep -q "install ok installed"; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends libopen3d-dev >/dev/null || \
    echo "note: libopen3d-dev could not be installed; the ICP comparison is skipped" >&2
  [ -f "$build/CMakeCache.txt" ] && cmake "$build" >/dev/null
fi
"$root/scripts/build.sh" >/dev/null
mkdir -p "$out"

echo "== D2 shape distribution, 16k triangles (bar: 100 ms)"
"$build/offline/bench_d2" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true

echo
echo "== inlier selection on a generated database, 78 queries (bar: precision >= 0.90, recall >= 0.80)"
"$build/offline/protofind" --log-level warn make-database --out "$out/database" --seed 1 >/dev/null
"$build/offline/protofind" --log-level warn bench-selection --database "$out/database" --queries 78 \
  --json "$out/bench_selection.json" | tail -8

echo
echo "== alignment and morphing (bars: recovery >= 95%, 10k x 10k in < 0.5 s on 2 cores, 2x Open3D)"
"$build/offline/bench_align" 200

echo
echo "== edge views (bars: 500 views/s/core at 640x480; Table IV builds in < 5 s on 2 cores)"
"$build/offline/bench_views" 2>&1 | grep -v "\[info\]"
