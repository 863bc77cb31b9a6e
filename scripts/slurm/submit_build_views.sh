#!/usr/bin/env bash
# Submits a sharded view-pack build: a job array of N build tasks and, depending on it, the merge
# and verify job. Prints both job ids.
#
#   scripts/slurm/submit_build_views.sh -n 8 [-c CPUS] [-t TIME] [-p PARTITION] -- \
#     --models morphs/manifest.json --pose-range table.yaml --out packs/mug.h5 [build-views options]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
tasks=4 cpus=2 time=04:00:00 partition=
while [[ $# -gt 0 && $1 != -- ]]; do
  case $1 in
    -n) tasks=$2; shift 2 ;;
    -c) cpus=$2; shift 2 ;;
    -t) time=$2; shift 2 ;;
    -p) partition=$2; shift 2 ;;
    *) echo "submit_build_views.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[[ ${1:-} == -- ]] && shift
out= parts=
args=("$@")
while [[ $# -gt 0 ]]; do
  case $1 in
    --out) out=$2; shift 2 ;;
    --parts-dir) parts=$2; shift 2 ;;
    *) shift ;;
  esac
done
[[ -n $out ]] || { echo "submit_build_views.sh: build-views needs --out PACK" >&2; exit 2; }
[[ $tasks -ge 1 ]] || { echo "submit_build_views.sh: -n must be >= 1" >&2; exit 2; }
extra=()
[[ -n $partition ]] && extra+=(--partition "$partition")
array=$(sbatch --parsable "${extra[@]}" --array=0-$((tasks - 1)) --cpus-per-task="$cpus" --time="$time" \
  --export=ALL "$here/build_views_task.sh" "${args[@]}")
merge_args=(--out "$out")
[[ -n $parts ]] && merge_args+=(--parts-dir "$parts")
merge=$(sbatch --parsable "${extra[@]}" --dependency=afterok:"${array%%;*}" --export=ALL "$here/merge_views.sh" "${merge_args[@]}")
echo "array job: $array"
echo "merge job: $merge"
