#!/usr/bin/env bash
# The main job on the built-in default: a generated kitchen model database, the query "mug",
# fetch the first 12 results, select the inliers, write the contact sheet, align and morph the
# best ranked inliers and write the side-by-side, then build the view pack of inliers and morphs
# for a table the robot looks at, render a stereo scene of the best mug on that table and match
# the pack on it.
#   scripts/demo.sh [OUTPUT_DIR] [QUERY]    (defaults: demo-output, mug)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PROTOFIND_BUILD_DIR:-$root/build}
out=${1:-$root/demo-output}
query=${2:-mug}

"$root/scripts/build.sh" >/dev/null
pf="$build/offline/protofind"
mkdir -p "$out"

echo "== 1. generated model database"
"$pf" --log-level warn make-database --out "$out/database" --seed 1
echo
echo "== 2. search '$query', fetch the first 12"
"$pf" --log-level warn fetch-models --query "$query" --source "$out/database" --out "$out/fetched" --count 12 \
  --cache-dir "$out/cache"
echo
echo "== 3. select the inliers (D2 + k-means)"
"$pf" --log-level warn select-models --models "$out/fetched" --out "$out/selection.json" --picture "$out/contact_sheet.png"
python3 - "$out/selection.json" <<'PY' 2>/dev/null || true
import json, sys
sel = json.load(open(sys.argv[1]))
for m in sorted(sel["models"], key=lambda m: m["rank"]):
    print(f'  {m["rank"]:2}. {"INLIER " if m["inlier"] else "outlier"}  cluster {m["cluster"]}  {m["name"]}')
PY
echo
echo "== 4. align and morph inlier pairs (volumetric ICP, eps 0.25 / 0.5 / 0.75)"
pairs=$(python3 - "$out/selection.json" <<'PY'
import json, sys
ranks = sorted(m["rank"] for m in json.load(open(sys.argv[1]))["models"] if m["inlier"])
print(",".join(f"{a}-{b}" for a, b in zip(ranks[:3], ranks[1:4])))
PY
)
"$pf" --log-level info morph-models --selection "$out/selection.json" --out "$out/morphs" --pairs "$pairs" \
  --eps 0.25 --eps 0.5 --eps 0.75 --picture "$out/morphs.png" 2>&1 | grep -E "\->|manifest|morphs:" | sed 's/^\[[^]]*\] \[info\] /  /'
echo
echo "== 5. edge views of the inliers and morphs over a table seen from the robot (Embree, TBB)"
cat > "$out/table_world.yaml" <<'YAML'
# The robot's head camera looks at a table; the mug stands somewhere on its top.
camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5, width: 640, height: 480}
camera_position_m: [0, 0, 1.25]
camera_look_at_m: [0.75, 0, 0.75]
places:
  - {name: table, min_m: [0.55, -0.25, 0.75], max_m: [0.95, 0.25, 0.75]}
position_uncertainty_m: 0.03
tilt_uncertainty_deg: 3
object_height_m: 0.1
YAML
"$pf" --log-level warn build-views --models "$out/morphs" --pose-range "$out/table_world.yaml" --out "$out/mug_views.h5" \
  --max-views-per-level 20000 --debug-dir "$out/views_debug" --debug-views 2
"$pf" pack-info "$out/mug_views.h5" | sed 's/^/  /'
"$pf" verify "$out/mug_views.h5" | sed 's/^/  /'
echo
echo "== 6. a stereo scene of the best ranked mug on the table, with ground truth (BOP layout)"
python3 - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
m = json.load(open(out + "/morphs/manifest.json"))
first = next(e for e in m["models"] if e.get("role") == "inlier")
entry = dict(first, file=os.path.join(out, "morphs", first["file"]) if not os.path.isabs(first["file"]) else first["file"])
json.dump({"format": "protofind-models", "format_version": 1, "label": m.get("label", ""), "models": [entry]},
          open(out + "/scene_model.json", "w"))
PY
"$pf" --log-level warn render-scenes --models "$out/scene_model.json" --out "$out/scene" --pose-range "$out/table_world.yaml" \
  --frames 4 --stereo --occlusion 0.2 | sed 's/^/  /'
echo
echo "== 7. match-online: the view pack on the scene's stereo pairs (metric scale from the right image)"
# Up to three places per model: every model of the query votes for each place it finds, not only
# its best one (a mug-like cylinder of the clutter can be one model's best).
"$build/online/match-online" --log-level warn --packs "$out/mug_views.h5" --calib "$out/scene/calibration/intrinsics.yml" \
  --stereo-calib "$out/scene/calibration/extrinsics.yml" --right "$out/scene/test/000001/rgb_right" \
  --input "$out/scene/test/000001/rgb" --num-matches 3 --obj-id 1 --bop "$out/detections.csv" --overlay "$out/overlay" > "$out/detections.jsonl"
python3 - "$out" <<'PY'
import json, math, sys
out = sys.argv[1]
dets, frames = {}, []
for line in open(out + "/detections.jsonl"):
    d = json.loads(line)
    if d.get("type") == "detection":
        dets.setdefault(d["frame"], []).append(d)
    elif d.get("type") == "frame":
        frames.append(d)
    elif d.get("type") == "summary":
        summary = d
gt = json.load(open(out + "/scene/test/000001/scene_gt.json"))
info = json.load(open(out + "/scene/models/models_info.json"))
true_scale = next(iter(info.values())).get("model_scale", 1.0)
scene_model = json.load(open(out + "/scene_model.json"))["models"][0]["name"]
cams = json.load(open(out + "/scene/test/000001/scene_camera.json"))
own = open(out + "/detections_scene_model.jsonl", "w")
def pixel(K, t):  # where a camera-frame point lands in the image
    return (K[0] * t[0] / t[2] + K[2], K[4] * t[1] / t[2] + K[5])
at_place, distance_errors = 0, []
for f in frames:
    t = gt[str(f["im_id"])][0]["cam_t_m2c"]
    print(f'  frame {f["im_id"]}: {f["detections"]} detections, {f["time_s"]*1000:.0f} ms; truth: the mug {math.dist(t, (0, 0, 0))/1000:.3f} m away, '
          f'true size {true_scale:.3f} x its model')
    for h in f["hypotheses"][:2]:
        # The hypothesis' strongest member, found among the frame's detections by model and score
        # (a model may have detections at several places).
        top = max(h["models"], key=lambda m: m["score"])
        best = next(d for d in dets.get(f["frame"], []) if d["model"] == top["model"] and d["score"] == top["score"])
        scale = f'scale {best["stereo"]["scale"]:.3f} +- {best["stereo"]["scale_sigma"]:.3f} ({best["stereo"]["method"]})' if best.get("stereo") else "no stereo scale"
        print(f'    object {h["rank"]}: "{h["label"]}" belief {h["belief"]:.2f}, {h["distance_m"]:.3f} m away (stereo), at ({best["x_px"]:.0f}, {best["y_px"]:.0f}) px, '
              f'supported by {len(h["models"])} model(s); best: {best["model"]}, {scale}')
    # The frame's chosen object (its strongest hypothesis) against the truth: the same place
    # (the true object origin inside its box in the image) and how far off its stereo distance is.
    if f["hypotheses"]:
        h = f["hypotheses"][0]
        K = cams[str(f["im_id"])]["cam_K"]
        t_m = [x / 1000 for x in t]
        u, v = pixel(K, t_m)
        x, y, w, hh = h["box"]
        if x <= u <= x + w and y <= v <= y + hh:
            at_place += 1
            distance_errors.append(abs(h["distance_m"] / math.dist(t_m, (0, 0, 0)) - 1))
    # The scene model's best detection of the frame (one per frame, as the scene holds one mug).
    mine = [d for d in dets.get(f["frame"], []) if d["model"] == scene_model]
    if mine:
        own.write(json.dumps(max(mine, key=lambda d: d["score"])) + "\n")
print(f'  {summary["frames"]} frames, {summary["detections"]} detections, {summary["wall_time_per_frame_s"]*1000:.0f} ms per frame '
      f'({summary["frames_in_flight"]} matched at a time, {summary["time_per_frame_s"]*1000:.0f} ms each)')
median = sorted(distance_errors)[len(distance_errors) // 2] if distance_errors else float("nan")
print(f'  the chosen object (object 1) is the mug in {at_place} of {len(frames)} frames (the true centre inside its box), '
      f'its stereo distance {100 * median:.1f}% off in the median')
print(f'  eval of the scene model\'s own detections ({scene_model}; the other models have frames of their own;')
print(f'  MSPD follows every model point, so a mug found at its place but turned about its up axis, the handle hidden or end-on, counts as wrong;')
print(f'  VSD compares the surface seen):')
PY
"$pf" eval --gt "$out/scene" --detections "$out/detections_scene_model.jsonl" --min-visible 0.1 | sed 's/^/  /' | tail -6 | grep -v "time per frame"
echo
echo "== 8. match-online as an RGB-D camera would run it: the left frames and the scene's depth (--depth)"
# The depth refutes the poses it sees through (a model placed on clutter, a mug turned with its
# handle where the table is seen) and measures each object's size against its model's.
"$build/online/match-online" --log-level warn --packs "$out/mug_views.h5" --calib "$out/scene/calibration/camera.yml" \
  --input "$out/scene/test/000001/rgb" --depth "$out/scene/test/000001/depth" --depth-scale 0.1 --num-matches 3 --obj-id 1 > "$out/detections_depth.jsonl"
python3 - "$out" <<'PY'
import json, math, sys
out = sys.argv[1]
lines = [json.loads(l) for l in open(out + "/detections_depth.jsonl")]
gt = json.load(open(out + "/scene/test/000001/scene_gt.json"))
cams = json.load(open(out + "/scene/test/000001/scene_camera.json"))
true_scale = next(iter(json.load(open(out + "/scene/models/models_info.json")).values())).get("model_scale", 1.0)
scene_model = json.load(open(out + "/scene_model.json"))["models"][0]["name"]
at_place, scales, distance_errors = 0, [], []
for f in (l for l in lines if l["type"] == "frame"):
    t = gt[str(f["im_id"])][0]["cam_t_m2c"]
    K = cams[str(f["im_id"])]["cam_K"]
    u, v = K[0] * t[0] / t[2] + K[2], K[4] * t[1] / t[2] + K[5]
    if f["hypotheses"]:
        x, y, w, h = f["hypotheses"][0]["box"]
        if x <= u <= x + w and y <= v <= y + h:
            at_place += 1
            distance_errors.append(abs(f["hypotheses"][0]["distance_m"] / (math.dist(t, (0, 0, 0)) / 1000) - 1))
        second = f["hypotheses"][1]["belief"] if len(f["hypotheses"]) > 1 else 0
        print(f'  frame {f["im_id"]}: {f["detections"]} detections; object 1 belief {f["hypotheses"][0]["belief"]:.2f}, the next {second:.2f}')
    # The scene model's detection at the mug (its match within 40 px of the true centre), if any.
    mine = [d for d in lines if d["type"] == "detection" and d["frame"] == f["frame"] and d["model"] == scene_model
            and (d["x_px"] - u) ** 2 + (d["y_px"] - v) ** 2 < 40 ** 2]
    if mine:
        scales.append(max(mine, key=lambda d: d["score"])["depth"]["scale"])
summary = next(l for l in lines if l["type"] == "summary")
median = sorted(distance_errors)[len(distance_errors) // 2] if distance_errors else float("nan")
print(f'  the chosen object is the mug in {at_place} of {summary["frames"]} frames, its distance (the depth\'s scale) {100 * median:.1f}% off in the median; '
      f'{summary["wall_time_per_frame_s"]*1000:.0f} ms per frame')
if scales:
    print(f'  the scene model\'s size as the depth measures it, where it found the mug: {", ".join(f"{s:.3f}" for s in scales)} x its model '
          f'(true: {true_scale:.3f})')
PY
echo
echo "== outputs"
echo "  database:      $out/database (truth in truth.json)"
echo "  fetched:       $out/fetched/manifest.json"
echo "  selection:     $out/selection.json"
echo "  contact sheet: $out/contact_sheet.png"
echo "  morphs:        $out/morphs/manifest.json (inliers and morphs, the input of build-views)"
echo "  side-by-side:  $out/morphs.png"
echo "  view pack:     $out/mug_views.h5 (h5dump -H shows its layout)"
echo "  view pictures: $out/views_debug/ (kept edge samples green, hidden ones red)"
echo "  scene:         $out/scene/test/000001/rgb/ (left), rgb_right/ (right), scene_gt.json; calibration in $out/scene/calibration/"
echo "  detections:    $out/detections.jsonl (JSON lines), $out/detections.csv (BOP); with depth: $out/detections_depth.jsonl"
echo "  overlays:      $out/overlay/ (matched model edges over each frame)"
