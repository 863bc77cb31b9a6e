#!/usr/bin/env bash
# The step after a build_views_task.sh array: join the finished shares into the pack and verify
# it. The pack appears complete under its name or not at all.
#
#   sbatch --dependency=afterok:<array job id> scripts/slurm/merge_views.sh --out packs/mug.h5 [--parts-dir DIR]
#SBATCH --job-name=protofind-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
set -euo pipefail
pf=${PROTOFIND:-protofind}
out=
args=("$@")
while [[ $# -gt 0 ]]; do
  case $1 in
    --out) out=$2; shift 2 ;;
    *) shift ;;
  esac
done
[[ -n $out ]] || { echo "merge_views.sh: --out PACK is required" >&2; exit 2; }
"$pf" merge-packs "${args[@]}"
"$pf" verify "$out"
