#!/usr/bin/env bash
# The fixed scene set: 30 frames of the YCB mug (when ../shared/data is there) and a generated
# mug among clutter, once mono with occluders of up to 40% and once as stereo pairs; BOP layout.
#   scripts/scenes.sh [OUT_DIR]    (default: scenes-output)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PROTOFIND_BUILD_DIR:-$root/build}
out=${1:-$root/scenes-output}
"$root/scripts/build.sh" >/dev/null
pf="$build/offline/protofind"
mkdir -p "$out/models"
"$pf" --log-level warn make-database --out "$out/database" --seed 5 --instances-per-class 4 --outliers-per-kind 0 >/dev/null
# The first true mug of the database, in a manifest that carries its unit and axis hints.
generated=$(python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
truth = json.load(open(out + "/database/truth.json"))["models"]
for m in json.load(open(out + "/database/catalog.json"))["models"]:
    if truth[m["uid"]]["class"] == "mug" and truth[m["uid"]]["role"] == "object":
        entry = dict(m, file="database/" + m["file"])
        json.dump({"format": "protofind-models", "format_version": 1, "label": "mug", "models": [entry]},
                  open(out + "/generated_mug.json", "w"))
        print(out + "/generated_mug.json")
        break
PY
)
models=()
ycb="$root/../shared/data/models/ycb/models/025_mug/textured.obj"
[[ -f $ycb ]] && models+=("$ycb") || echo "note: $ycb absent; the generated mug only"
[[ -n $generated ]] && models+=("$generated")
[[ ${#models[@]} -gt 0 ]] || { echo "scenes.sh: no model to render" >&2; exit 3; }
start=$(date +%s)
"$pf" --log-level warn render-scenes --models "${models[@]}" --out "$out/mono" --frames 30 --seed 1 --occlusion 0.4
"$pf" --log-level warn render-scenes --models "${models[@]}" --out "$out/stereo" --frames 30 --seed 2 --stereo
echo "scene sets: $out/mono, $out/stereo ($(( $(date +%s) - start )) s)"
