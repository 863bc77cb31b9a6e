#!/usr/bin/env bash
# The two mugs the benchmarks use, as model manifests: the first true mug of a generated database
# (OUT_DIR/generated.json) and the YCB mug (OUT_DIR/ycb_mug.json) when ../shared/data is there.
# Prints the manifests made, one per line.
#   scripts/mug_models.sh OUT_DIR
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PROTOFIND_BUILD_DIR:-$root/build}
out=$1
mkdir -p "$out"
"$build/offline/protofind" --log-level warn make-database --out "$out/database" --seed 5 --instances-per-class 4 --outliers-per-kind 0 >/dev/null
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
truth = json.load(open(out + "/database/truth.json"))["models"]
for m in json.load(open(out + "/database/catalog.json"))["models"]:
    if truth[m["uid"]]["class"] == "mug" and truth[m["uid"]]["role"] == "object":
        entry = dict(m, file="database/" + m["file"])
        json.dump({"format": "protofind-models", "format_version": 1, "label": "mug", "models": [entry]}, open(out + "/generated.json", "w"))
        break
PY
echo "$out/generated.json"
ycb="$root/../shared/data/models/ycb/models/025_mug/textured.obj"
if [[ -f $ycb ]]; then
  python3 - "$ycb" "$out/ycb_mug.json" <<'PY'
import json, sys
json.dump({"format": "protofind-models", "format_version": 1, "label": "mug",
           "models": [{"uid": "025_mug", "name": "025_mug", "file": sys.argv[1], "units": "m", "up_axis": "+z"}]}, open(sys.argv[2], "w"))
PY
  echo "$out/ycb_mug.json"
else
  echo "note: $ycb absent; the generated mug only" >&2
fi
