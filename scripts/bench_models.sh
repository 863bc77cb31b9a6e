#!/usr/bin/env bash
# The models the benchmarks use, as model manifests: for each class named (default: mug), the
# first true instance of a generated database (OUT_DIR/generated_<class>.json, spaces as _; its
# units and up axis taken from the database's truth, as the benchmarks give the true size), and
# for the mug also the YCB mug (OUT_DIR/ycb_mug.json) when ../shared/data is there.
# Prints the manifests made, one per line.
#   scripts/bench_models.sh OUT_DIR [CLASS...]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PROTOFIND_BUILD_DIR:-$root/build}
out=$1
shift
classes=("$@")
[[ ${#classes[@]} -gt 0 ]] || classes=(mug)
mkdir -p "$out"
[[ -f $out/database/catalog.json ]] ||
  "$build/offline/protofind" --log-level warn make-database --out "$out/database" --seed 5 --instances-per-class 4 --outliers-per-kind 0 >/dev/null
python3 - "$out" "${classes[@]}" <<'PY'
import json, sys
out, classes = sys.argv[1], sys.argv[2:]
truth = json.load(open(out + "/database/truth.json"))["models"]
catalog = json.load(open(out + "/database/catalog.json"))["models"]
for cls in classes:
    found = [m for m in catalog if truth[m["uid"]]["class"] == cls and truth[m["uid"]]["role"] == "object"]
    if not found:
        sys.exit("bench_models.sh: no generated model of class '%s'" % cls)
    t = truth[found[0]["uid"]]
    units = {1.0: "m", 0.01: "cm", 0.001: "mm", 0.0254: "in"}[t["metres_per_unit"]]
    entry = dict(found[0], file="database/" + found[0]["file"], units=units, up_axis=t["up_axis"])
    path = "%s/generated_%s.json" % (out, cls.replace(" ", "_"))
    json.dump({"format": "protofind-models", "format_version": 1, "label": cls, "models": [entry]}, open(path, "w"))
    print(path)
PY
ycb="$root/../shared/data/models/ycb/models/025_mug/textured.obj"
[[ " ${classes[*]} " == *" mug "* ]] || exit 0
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
