#!/usr/bin/env bash
# Stereo scale and distance accuracy (issue 8's figure): a model whose true size differs from the
# file by 0.8-1.25, stereo pairs at 0.8-1.6 m, matched by match-online and judged by eval.
#   scripts/stereo_bench.sh [OUT_DIR] [FRAMES] [BASELINE_M]   (defaults: stereo-bench-output 30 0.06)
# Uses the YCB mug when ../shared/data is there, and a generated mug.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PROTOFIND_BUILD_DIR:-$root/build}
out=${1:-$root/stereo-bench-output}
frames=${2:-30}
baseline=${3:-0.06}
"$root/scripts/build.sh" >/dev/null
pf="$build/offline/protofind"
mo="$build/online/match-online"
mkdir -p "$out"
"$root/scripts/pose_range.sh" 0.8 1.6 > "$out/scenes.yaml"
# The monocular distance is the true one over the scale: the pack covers 0.8/1.25 - 1.6/0.8.
"$root/scripts/pose_range.sh" 0.64 2.0 > "$out/pack.yaml"
mapfile -t models < <("$root/scripts/bench_models.sh" "$out")
for model in "${models[@]}"; do
  name=$(basename "$model" .json)
  dir="$out/$name"
  # Far mugs are 30-60 px: the views must reach level 1 (a budget of 20000 views a level).
  "$pf" --log-level warn build-views --models "$model" --pose-range "$out/pack.yaml" --out "$dir/pack.h5" --max-views-per-level 20000 >/dev/null
  "$pf" --log-level warn render-scenes --models "$model" --pose-range "$out/scenes.yaml" --out "$dir/scenes" --frames "$frames" --seed 3 \
    --stereo --baseline "$baseline" --scale-range 0.8 1.25 --clutter 2 >/dev/null
  "$mo" --log-level warn --packs "$dir/pack.h5" --calib "$dir/scenes/calibration/intrinsics.yml" \
    --stereo-calib "$dir/scenes/calibration/extrinsics.yml" --input "$dir/scenes/test/000001/rgb" \
    --right "$dir/scenes/test/000001/rgb_right" --obj-id 1 --bop "$dir/det.csv" > "$dir/det.jsonl"
  echo "== $name: $frames stereo frames at 0.8-1.6 m, true size 0.8-1.25 of the model, baseline $baseline m"
  "$pf" --log-level warn eval --gt "$dir/scenes" --detections "$dir/det.jsonl" | grep -E "^(all|object)|scale error|distance error|time per"
  python3 - "$dir/det.jsonl" <<'PY'
import json, sys
m = {"edges": 0, "ncc": 0, "none": 0}
for line in open(sys.argv[1]):
    j = json.loads(line)
    if j.get("type") != "detection": continue
    s = j.get("stereo")
    m[s["method"] if s else "none"] += 1
print("stereo method used: %(edges)d edges, %(ncc)d ncc, %(none)d without" % m)
PY
done
