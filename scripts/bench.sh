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

echo
echo "== matching beside OpenCV's LINE-2D, ~2,500 views of the mug at 640x480 (bars: 3x LINE-2D's speed on one thread at equal recall; 2 threads 1.7x one)"
cat > "$out/match_range.yaml" <<'YAML'
longitude_min_deg: -15
longitude_max_deg: 15
latitude_min_deg: 30
latitude_max_deg: 40
roll_min_deg: 0
roll_max_deg: 0
distance_min_m: 0.6
distance_max_m: 0.67
camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5, width: 640, height: 480}
YAML
ycb="$root/../shared/data/models/ycb/models/025_mug/textured.obj"
if [[ -f $ycb ]]; then
  python3 - "$ycb" "$out/match_model.json" <<'PY'
import json, sys
json.dump({"format": "protofind-models", "format_version": 1, "label": "mug",
           "models": [{"uid": "025_mug", "name": "025_mug", "file": sys.argv[1], "units": "m", "up_axis": "+z"}]}, open(sys.argv[2], "w"))
PY
else
  echo "note: $ycb absent; a generated mug instead"
  python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
truth = json.load(open(out + "/database/truth.json"))["models"]
m = next(m for m in json.load(open(out + "/database/catalog.json"))["models"] if truth[m["uid"]]["class"] == "mug" and truth[m["uid"]]["role"] == "object")
json.dump({"format": "protofind-models", "format_version": 1, "label": "mug", "models": [dict(m, file="database/" + m["file"])]}, open(out + "/match_model.json", "w"))
PY
fi
rm -rf "$out/match_pack.h5" "$out/match_pack.h5.parts" "$out/match_scenes"
"$build/offline/protofind" --log-level warn build-views --models "$out/match_model.json" --pose-range "$out/match_range.yaml" \
  --out "$out/match_pack.h5" --finest-level 0 --max-views-per-level 50000 >/dev/null
"$build/offline/protofind" --log-level warn render-scenes --models "$out/match_model.json" --pose-range "$out/match_range.yaml" \
  --out "$out/match_scenes" --frames 30 --seed 4 --scale-range 1 1 --clutter 3 >/dev/null
"$build/online/bench_match" "$out/match_pack.h5" "$out/match_scenes"
echo "-- pose accuracy of match-online on the same frames, the true size given (bars: median rotation <= 0.35 deg, translation <= 0.12% of the distance)"
"$build/online/match-online" --log-level warn --packs "$out/match_pack.h5" --calib "$out/match_scenes/calibration/camera.yml" \
  --input "$out/match_scenes/test/000001/rgb" --obj-id 1 > "$out/match_detections.jsonl"
"$build/offline/protofind" --log-level warn eval --gt "$out/match_scenes" --detections "$out/match_detections.jsonl" | grep -E "^(object|all)|translation error|distance error"

echo
echo "== stereo scale and distance at 0.8-1.6 m (bars: median errors <= 1%)"
"$root/scripts/stereo_bench.sh" "$out/stereo" 30 0.06

echo
echo "== detection recall at 0.5-0.9 m, unoccluded and up to 25% hidden (bars: >= 95% and >= 85% at MSPD <= 10 px, <= 1 FP per 100 frames)"
"$root/scripts/recall_bench.sh" "$out/recall" 30
