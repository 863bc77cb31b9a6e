#!/usr/bin/env bash
# One task of a Slurm job array that builds a view pack in shares: task i of N builds share i/N
# of the work units into the parts folder beside the pack; the merge job (merge_views.sh) joins
# them. Submit as it is, or through submit_build_views.sh:
#
#   sbatch --array=0-7 --cpus-per-task=4 scripts/slurm/build_views_task.sh \
#     --models morphs/manifest.json --pose-range table.yaml --out packs/mug.h5 [build-views options]
#
# Threads follow SLURM_CPUS_PER_TASK. At a time limit Slurm sends SIGTERM: protofind finishes
# no more units, keeps the finished ones and exits with 7; resubmitting the same array (or
# `scontrol requeue`) resumes. Exit codes 2 (usage) and 3 (bad input) will not get better by
# running again. Set PROTOFIND to the protofind executable if it is not on PATH.
#SBATCH --job-name=protofind-views
#SBATCH --cpus-per-task=2
#SBATCH --time=04:00:00
#SBATCH --open-mode=append
set -euo pipefail
pf=${PROTOFIND:-protofind}
task=${SLURM_ARRAY_TASK_ID:?"not a job-array task: SLURM_ARRAY_TASK_ID is unset (submit with sbatch --array=0-N)"}
count=${SLURM_ARRAY_TASK_COUNT:-}
if [[ -z $count ]]; then
  # Older Slurm: the array spans MIN..MAX.
  count=$(( ${SLURM_ARRAY_TASK_MAX:?} - ${SLURM_ARRAY_TASK_MIN:-0} + 1 ))
  task=$(( task - ${SLURM_ARRAY_TASK_MIN:-0} ))
fi
threads=${SLURM_CPUS_PER_TASK:-0}
# exec: protofind itself receives Slurm's SIGTERM and its exit code is the task's.
exec "$pf" build-views --shard "$task/$count" --threads "$threads" "$@"
