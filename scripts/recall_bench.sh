#!/usr/bin/env bash
# Detection recall of match-online (issue 6's figure): generated kitchen models (by default a
# mug, a teapot and a pitcher) and the YCB mug (when ../shared/data is there) at their true size on a table at 0.5-0.9 m among clutter (monocular:
# the size is given), once unoccluded and once with an occluder hiding up to 25% of the target;
# match-online with its defaults, with the depth of an RGB-D camera (--depth: the renderer's with
# noise, depth_sensor/) and with --no-up-turns, judged by eval at MSPD <= 10 px, with the false
# positives per 100 frames; then each pack on another label's frames (its target absent), with
# and without the depth.
#   scripts/recall_bench.sh [OUT_DIR] [FRAMES] [CLASS...]   (defaults: recall-bench-output 30 mug teapot pitcher)
#   PROTOFIND_RECALL_SEED  the scenes' seed (default 7; the 90-frame sets of the issue notes: 11;
#                          the matcher's settings were tuned on those two: for figures it has not
#                          seen, another seed, as session 19's 300-frame sets of seeds 23 and 31)
#   PROTOFIND_RECALL_OCCLUSIONS  the occluder's largest shares, one set each (default "0 0.25")
#   PROTOFIND_RECALL_DEFAULTS_ONLY=1  match-online with its defaults only (not also --depth and --no-up-turns)
#   PROTOFIND_RECALL_DEPTH_NOISE  render-scenes --depth-noise for the RGB-D depth (default 0.003: 1.5 mm at 0.7 m)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PROTOFIND_BUILD_DIR:-$root/build}
out=${1:-$root/recall-bench-output}
frames=${2:-30}
shift $(( $# > 2 ? 2 : $# ))
classes=("$@")
[[ ${#classes[@]} -gt 0 ]] || classes=(mug teapot pitcher)
"$root/scripts/build.sh" >/dev/null
pf="$build/offline/protofind"
mo="$build/online/match-online"
occlusions=${PROTOFIND_RECALL_OCCLUSIONS:-0 0.25}
mkdir -p "$out"
"$root/scripts/pose_range.sh" 0.5 0.9 > "$out/range.yaml"
mapfile -t models < <("$root/scripts/bench_models.sh" "$out" "${classes[@]}")
# match_set PACK SET_DIR FLAGS OUT: match-online on a set's frames with a variant's flags ("",
# --depth: the sensor's depth, 16-bit PNGs in units of scene_camera.json's depth_scale, 0.1 mm;
# --no-up-turns), the detections into OUT.
match_set() {
  local args=$3
  [[ $3 == --depth ]] && args="--depth $2/test/000001/depth_sensor --depth-scale 0.1"
  "$mo" --log-level warn --packs "$1" --calib "$2/calibration/camera.yml" --input "$2/test/000001/rgb" --obj-id 1 $args > "$4"
}
for model in "${models[@]}"; do
  name=$(basename "$model" .json)
  dir="$out/$name"
  "$pf" --log-level warn build-views --models "$model" --pose-range "$out/range.yaml" --out "$dir/pack.h5" --max-views-per-level 20000 >/dev/null
  for occlusion in $occlusions; do
    set_dir="$dir/occlusion_$occlusion"
    "$pf" --log-level warn render-scenes --models "$model" --pose-range "$out/range.yaml" --out "$set_dir" --frames "$frames" --seed "${PROTOFIND_RECALL_SEED:-7}" \
      --clutter 3 --occlusion "$occlusion" --scale-range 1 1 --depth-noise "${PROTOFIND_RECALL_DEPTH_NOISE:-0.003}" >/dev/null
    echo "== $name: $frames frames at 0.5-0.9 m, occluder hiding up to $occlusion of the target"
    variants=("" "--depth" "--no-up-turns")
    [[ ${PROTOFIND_RECALL_DEFAULTS_ONLY:-0} == 1 ]] && variants=("")
    for flags in "${variants[@]}"; do
      match_set "$dir/pack.h5" "$set_dir" "$flags" "$set_dir/det$flags.jsonl"
      echo "match-online ${flags:-(defaults)}:"
      "$pf" --log-level warn eval --gt "$set_dir" --detections "$set_dir/det$flags.jsonl" | grep -E "^(all|object)|recall at (MSPD|VSD)|time per"
    done
  done
done
# The target absent: each pack on the frames of the next model of another label (the last
# occluder share), where its own object is not, so that every detection is a false positive
# (clutter, or the other object taken for this one).
label_of() { grep -o '"label": *"[^"]*"' "$1" | head -1 | sed -E 's/.*"([^"]*)"$/\1/'; }
occlusion=${occlusions##* }
for i in "${!models[@]}"; do
  name=$(basename "${models[$i]}" .json)
  other=""
  for (( j = 1; j < ${#models[@]}; ++j )); do
    candidate=${models[$(( (i + j) % ${#models[@]} ))]}
    if [[ $(label_of "$candidate") != "$(label_of "${models[$i]}")" ]]; then
      other=$(basename "$candidate" .json)
      break
    fi
  done
  [[ -n $other ]] || continue
  set_dir="$out/$other/occlusion_$occlusion"
  echo "== $name's pack on $other's $frames frames (no $(label_of "${models[$i]}") there): every detection a false positive"
  variants=("" "--depth")
  [[ ${PROTOFIND_RECALL_DEFAULTS_ONLY:-0} == 1 ]] && variants=("")
  for flags in "${variants[@]}"; do
    det="$out/$name/absent_on_$other$flags.jsonl"
    match_set "$out/$name/pack.h5" "$set_dir" "$flags" "$det"
    echo "match-online ${flags:-(defaults)}: $(grep -c '"type":"detection"' "$det" || true) detections"
  done
done
