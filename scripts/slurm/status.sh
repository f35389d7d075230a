#!/usr/bin/env bash
# Status of a sharded sweep: each shard (complete, partial with its progress, or missing), the
# merged file, and the --only list that would resubmit the shards not complete.
set -euo pipefail
prog=status.sh
here=$(cd "$(dirname "$0")" && pwd)
. "$here/lib.sh"

sweep="" shards="" out="" bin="" atlas=0 bounds=0
while (($#)); do
  case $1 in
    -h|--help) echo "usage: status.sh SWEEP.json --shards N [--output OUT.h5] [--fixedpoints|--boundaries] [--slipsweep PATH]"; exit 0 ;;
    --fixedpoints) atlas=1; shift ;;
    --boundaries) bounds=1; shift ;;
    --shards) need_value "$1" $#; shards=$2; shift 2 ;;
    --output|-o) need_value "$1" $#; out=$2; shift 2 ;;
    --slipsweep) need_value "$1" $#; bin=$2; shift 2 ;;
    -*) die "unknown option $1 (see status.sh --help)" ;;
    *) [ -z "$sweep" ] || die "unexpected argument '$1'"; sweep=$1; shift ;;
  esac
done
[ -n "$sweep" ] || die "no sweep given; usage: status.sh SWEEP.json --shards N [--output OUT.h5]"
[ -n "$shards" ] || die "--shards N is required"
positive_int --shards "$shards"
[ -f "$sweep" ] || die "sweep file $sweep: no such file"
bin=$(find_slipsweep "$bin")
if [ -z "$out" ]; then
  out=$(sweep_output "$bin" "$sweep")
  ((atlas)) && out=$(atlas_output "$out")
  ((bounds)) && out=$(boundaries_output "$out")
fi
kind=()
((atlas)) && kind=(--fixedpoints)
((bounds)) && kind=(--boundaries)

todo=()
for ((i = 0; i < shards; i++)); do
  shard=$(shard_path "$out" "$i" "$shards")
  if [ -f "$shard" ] || [ -f "$shard.partial" ]; then
    line=$("$bin" status "$shard" 2>&1) || true
    echo "shard $i: $line"
  else
    echo "shard $i: missing ($shard)"
  fi
  [ -f "$shard" ] || todo+=("$i")
done
if [ -f "$out" ]; then
  echo "merged: $("$bin" status "$out" 2>&1 || true)"
elif ((${#todo[@]})); then
  list=$(IFS=,; echo "${todo[*]}")
  echo "merged: not yet; ${#todo[@]} of $shards shards not complete; resubmit them with: $here/submit.sh $sweep --shards $shards --output $out --only $list${kind:+ ${kind[*]}}"
  exit 1
else
  echo "merged: not yet; all $shards shards complete; merge with: $bin merge --sweep $sweep --shards $shards ${kind[*]}${kind:+ }-o $out"
fi
