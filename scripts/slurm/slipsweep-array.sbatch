#!/usr/bin/env bash
#SBATCH --job-name=slipsweep
#SBATCH --cpus-per-task=1
# One shard of a sweep, as one task of a Slurm job array (submitted by submit.sh).
#
#   sbatch --array=0-(N-1) slipsweep-array.sbatch [--fixedpoints|--boundaries] SLIPSWEEP SWEEP.json OUT.h5 [N]
#
# The task runs `slipsweep run` (basin maps), or `slipsweep fixedpoints` (the stability atlas)
# with --fixedpoints, or `slipsweep boundaries` (stability boundaries) with --boundaries; all
# write, resume and merge shards the same way.
# Task I writes OUT.shard-I-of-N.h5 (OUT without its .h5). With N given, the shard is
# --shard I/N with I = SLURM_ARRAY_TASK_ID, so a resubmission of single tasks (--array=2)
# keeps the numbering; without N it is --shard slurm (I and N from the array's task range,
# which must then be 0-(N-1)). A shard already complete is left as it is (exit 0); one left
# as .partial by an interrupted task (time limit, preemption, scancel, node failure) is
# resumed; otherwise the shard is computed from scratch. Threads = --cpus-per-task.
set -euo pipefail

command=run
if [ "${1:-}" = --fixedpoints ] || [ "${1:-}" = --boundaries ]; then
  command=${1#--}
  shift
fi
if (($# < 3 || $# > 4)); then
  echo "slipsweep-array: usage: sbatch --array=0-(N-1) $0 [--fixedpoints|--boundaries] SLIPSWEEP SWEEP.json OUT.h5 [N]" >&2
  exit 2
fi
bin=$1 sweep=$2 out=$3 n=${4:-}
task=${SLURM_ARRAY_TASK_ID:?slipsweep-array: not a job array task (submit with sbatch --array)}
threads=${SLURM_CPUS_PER_TASK:-1}

if [ -n "$n" ]; then
  shard_arg="$task/$n"
else
  shard_arg=slurm
  n=${SLURM_ARRAY_TASK_COUNT:?slipsweep-array: SLURM_ARRAY_TASK_COUNT not set}
fi
shard="${out%.h5}.shard-$task-of-$n.h5"

echo "slipsweep-array: job ${SLURM_ARRAY_JOB_ID:-?}_$task on $(hostname), slipsweep $command shard $task/$n -> $shard, $threads threads"
if [ -f "$shard" ]; then
  echo "slipsweep-array: $shard is already complete; nothing to do"
  exit 0
fi
mode=()
if [ -e "$shard.partial" ]; then
  echo "slipsweep-array: resuming $shard.partial"
  mode=(--resume)
fi
# exec: Slurm's SIGTERM (time limit, scancel) reaches slipsweep, which finishes the chunks in
# flight, keeps the .partial and exits 143; the next submission of this task resumes it.
exec "$bin" "$command" "$sweep" --shard "$shard_arg" -o "$out" --threads "$threads" --quiet "${mode[@]}"
