#!/usr/bin/env bash
# Submits a sweep to Slurm as a job array of N shards plus a merge job that runs once every
# shard has succeeded (afterok) and writes the canonical OUT.h5: the basin maps (slipsweep run)
# or, with --fixedpoints, the stability atlas (slipsweep fixedpoints), or, with --boundaries, the
# stability boundaries (slipsweep boundaries: one row of the sweep per chunk).
set -euo pipefail
prog=submit.sh
here=$(cd "$(dirname "$0")" && pwd)
. "$here/lib.sh"

usage() {
  cat <<USAGE
usage: submit.sh SWEEP.json --shards N [options] [-- SBATCH_OPTION...]
  --shards N           number of shards = array tasks (0 .. N-1)
  --partition P        Slurm partition (default: the cluster's default)
  --time T             time limit of each task and of the merge job (sbatch --time)
  --cpus-per-task C    cores per task = slipsweep --threads (default 1)
  --output OUT.h5      merged result (default: the sweep's "output", or its atlas file with
                       --fixedpoints); shards are OUT.shard-I-of-N.h5
  --fixedpoints        compute the stability atlas (slipsweep fixedpoints --shard) instead of the
                       basin maps; the default output is the sweep's output with _fixedpoints before .h5
  --boundaries         compute the stability boundaries (slipsweep boundaries --shard); the default
                       output is the sweep's output with _boundaries before .h5
  --slipsweep PATH     the binary (default: slipsweep on PATH, else build/slipsweep)
  --only LIST          submit only these tasks, e.g. 2 or 1,3 or 0-2 (a resubmission), and a new merge job
  --max-running K      at most K tasks at a time (sbatch --array=...%K)
  --logs DIR           job logs (default: OUT's directory/slurm-logs)
  --dry-run            print the sbatch commands instead of running them
  options after -- go to both sbatch calls (e.g. -- --account=A --mem=4G)
USAGE
}

sweep="" shards="" partition="" time_limit="" cpus=1 out="" bin="" only="" max_running="" logs="" dry=0 atlas=0 bounds=0
extra=()
while (($#)); do
  case $1 in
    -h|--help) usage; exit 0 ;;
    --shards) need_value "$1" $#; shards=$2; shift 2 ;;
    --partition) need_value "$1" $#; partition=$2; shift 2 ;;
    --time) need_value "$1" $#; time_limit=$2; shift 2 ;;
    --cpus-per-task) need_value "$1" $#; cpus=$2; shift 2 ;;
    --output|-o) need_value "$1" $#; out=$2; shift 2 ;;
    --slipsweep) need_value "$1" $#; bin=$2; shift 2 ;;
    --only) need_value "$1" $#; only=$2; shift 2 ;;
    --max-running) need_value "$1" $#; max_running=$2; shift 2 ;;
    --logs) need_value "$1" $#; logs=$2; shift 2 ;;
    --dry-run) dry=1; shift ;;
    --fixedpoints) atlas=1; shift ;;
    --boundaries) bounds=1; shift ;;
    --) shift; extra=("$@"); break ;;
    --*=*) die "write '${1%%=*} ${1#*=}' (a space, not '='), see submit.sh --help" ;;
    -*) die "unknown option $1 (see submit.sh --help)" ;;
    *) [ -z "$sweep" ] || die "unexpected argument '$1' (the sweep is already '$sweep')"; sweep=$1; shift ;;
  esac
done
[ -n "$sweep" ] || die "no sweep given; usage: submit.sh SWEEP.json --shards N [options]"
[ -n "$shards" ] || die "--shards N is required"
positive_int --shards "$shards"
positive_int --cpus-per-task "$cpus"
[ -z "$max_running" ] || positive_int --max-running "$max_running"
[ -f "$sweep" ] || die "sweep file $sweep: no such file"
((atlas && bounds)) && die "give --fixedpoints or --boundaries, not both"

array="0-$((shards - 1))"
if [ -n "$only" ]; then
  [[ $only =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]] || die "--only '$only': expected task numbers like 2 or 1,3 or 0-2"
  for part in ${only//,/ }; do
    lo=${part%-*} hi=${part#*-}
    ((10#$lo <= 10#$hi)) || die "--only '$only': range $part runs backwards"
    ((10#$hi < shards)) || die "--only '$only': task $hi is not below --shards $shards"
  done
  array=$only
fi
[ -z "$max_running" ] || array="$array%$max_running"

bin=$(find_slipsweep "$bin")
sweep=$(absolute "$sweep")
sweep_out=$(sweep_output "$bin" "$sweep")    # validates the sweep first
((atlas)) && sweep_out=$(atlas_output "$sweep_out")
((bounds)) && sweep_out=$(boundaries_output "$sweep_out")
[ -n "$out" ] || out=$sweep_out
kind=()          # the scripts' first argument: what the tasks compute
((atlas)) && kind=(--fixedpoints)
((bounds)) && kind=(--boundaries)
out=$(absolute "$out")
[[ $out == *.h5 ]] || die "--output $out: must end in .h5"
outdir=$(dirname "$out")
if ((!dry)); then
  [ -d "$outdir" ] || mkdir -p "$outdir" 2>/dev/null || { echo "$prog: cannot create the output directory $outdir" >&2; exit 1; }
  [ -w "$outdir" ] || { echo "$prog: output directory $outdir is not writable" >&2; exit 1; }
fi
if [ -e "$out" ]; then
  echo "$prog: $out already exists (the merged result); move it away to compute it again" >&2
  exit 2
fi
[ -n "$logs" ] || logs="$outdir/slurm-logs"
logs=$(absolute "$logs")
((dry)) || mkdir -p "$logs" 2>/dev/null || { echo "$prog: cannot create the log directory $logs" >&2; exit 1; }

name=$(basename "${out%.h5}")
common=(--chdir="$PWD")
[ -z "$partition" ] || common+=(--partition="$partition")
[ -z "$time_limit" ] || common+=(--time="$time_limit")
common+=("${extra[@]}")

array_cmd=(sbatch --parsable --array="$array" --job-name="slipsweep-$name" --cpus-per-task="$cpus"
           --output="$logs/slipsweep-$name-%A_%a.out" "${common[@]}"
           "$here/slipsweep-array.sbatch" "${kind[@]}" "$bin" "$sweep" "$out" "$shards")
merge_cmd=(sbatch --parsable --dependency=afterok:ARRAY_JOB --kill-on-invalid-dep=yes
           --job-name="slipsweep-$name-merge" --cpus-per-task=1
           --output="$logs/slipsweep-$name-merge-%j.out" "${common[@]}"
           "$here/slipsweep-merge.sbatch" "${kind[@]}" "$bin" "$sweep" "$out" "$shards")
if ((dry)); then
  printf '%q ' "${array_cmd[@]}"; echo
  printf '%q ' "${merge_cmd[@]}"; echo
  exit 0
fi

command -v sbatch >/dev/null || { echo "$prog: sbatch not found: run this on a Slurm login node" >&2; exit 1; }
array_job=$("${array_cmd[@]}") || { echo "$prog: sbatch of the array job failed (its message is above)" >&2; exit 1; }
array_job=${array_job%%;*}
merge_cmd=("${merge_cmd[@]/ARRAY_JOB/$array_job}")
merge_job=$("${merge_cmd[@]}") || {
  echo "$prog: array job $array_job is submitted, but the sbatch of the merge job failed (its message is above); merge by hand when the array is done: $bin merge --sweep $sweep --shards $shards ${kind[*]} -o $out" >&2
  exit 1
}
merge_job=${merge_job%%;*}

echo "array job: $array_job (tasks $array of --shards $shards, $cpus threads each) -> $(shard_path "$out" I "$shards")"
echo "merge job: $merge_job (runs after every task succeeded) -> $out"
echo "logs: $logs"
echo "watch: squeue -j $array_job,$merge_job"
echo "shards: $here/status.sh $sweep --shards $shards --output $out${kind:+ ${kind[*]}}"
