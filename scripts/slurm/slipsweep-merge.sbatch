#!/usr/bin/env bash
#SBATCH --job-name=slipsweep-merge
#SBATCH --cpus-per-task=1
# Merges the N shards of a sweep into the canonical OUT.h5 (submitted by submit.sh with
# --dependency=afterok on the array, so it runs only once every task has succeeded).
#
#   sbatch slipsweep-merge.sbatch [--fixedpoints|--boundaries] SLIPSWEEP SWEEP.json OUT.h5 N
#
# The result is byte-identical to `slipsweep run SWEEP.json -o OUT.h5` (with --fixedpoints:
# `slipsweep fixedpoints SWEEP.json -o OUT.h5`, with --boundaries: `slipsweep boundaries SWEEP.json
# -o OUT.h5`) on one machine. The shard files are kept;
# delete them once OUT.h5 is there.
set -euo pipefail

kind=()
if [ "${1:-}" = --fixedpoints ] || [ "${1:-}" = --boundaries ]; then
  kind=("$1")
  shift
fi
if (($# != 4)); then
  echo "slipsweep-merge: usage: sbatch $0 [--fixedpoints|--boundaries] SLIPSWEEP SWEEP.json OUT.h5 N" >&2
  exit 2
fi
bin=$1 sweep=$2 out=$3 n=$4

missing=()
for ((i = 0; i < n; i++)); do
  [ -f "${out%.h5}.shard-$i-of-$n.h5" ] || missing+=("$i")
done
if ((${#missing[@]})); then
  list=$(IFS=,; echo "${missing[*]}")
  echo "slipsweep-merge: shard(s) $list of $n not complete (no ${out%.h5}.shard-I-of-$n.h5); resubmit them with: submit.sh $sweep --shards $n --output $out --only $list${kind:+ ${kind[*]}}" >&2
  exit 1
fi
echo "slipsweep-merge: merging $n shards into $out on $(hostname)"
exec "$bin" merge --sweep "$sweep" --shards "$n" "${kind[@]}" -o "$out"
