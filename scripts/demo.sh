#!/usr/bin/env bash
# The main job on the built-in default: a generated kitchen model database, the query "mug",
# fetch the first 12 results, select the inliers, and write the contact sheet.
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
echo "== outputs"
echo "  database:      $out/database (truth in truth.json)"
echo "  fetched:       $out/fetched/manifest.json"
echo "  selection:     $out/selection.json"
echo "  contact sheet: $out/contact_sheet.png"
echo "  (morphing, view packs and matching come with the next stages)"
