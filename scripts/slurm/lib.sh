# Shared by submit.sh and status.sh (sourced; runs on the submitting machine, not in jobs).

# die MESSAGE: one line on stderr, exit 2 (bad input).
die() { echo "$prog: $*" >&2; exit 2; }

# need_value OPTION ARGC: the option has a value after it.
need_value() { (($2 >= 2)) || die "$1 needs a value"; }

# positive_int NAME VALUE
positive_int() { [[ $2 =~ ^[1-9][0-9]*$ ]] || die "$1 must be a positive integer, not '$2'"; }

# find_slipsweep [PATH]: the binary as an absolute path (PATH, else slipsweep on PATH, else
# this repository's build/slipsweep).
find_slipsweep() {
  local bin=$1 here
  here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
  if [ -z "$bin" ]; then
    bin=$(command -v slipsweep || true)
    [ -n "$bin" ] || bin="$here/../../build/slipsweep"
    [ -x "$bin" ] || die "no slipsweep binary: not on PATH nor in $(cd "$here/../.." && pwd)/build/; give --slipsweep PATH"
  fi
  [ -f "$bin" ] && [ -x "$bin" ] || die "--slipsweep $bin: not an executable file"
  echo "$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
}

# absolute PATH: PATH made absolute against the current directory (need not exist).
absolute() { case $1 in /*) echo "$1" ;; *) echo "$PWD/$1" ;; esac; }

# sweep_output SLIPSWEEP SWEEP: validates the sweep (exit 2 with slipsweep's message if it is
# bad) and prints its output path as slipsweep resolves it.
sweep_output() {
  local report out
  report=$("$1" validate --no-estimate "$2" 2>&1) || { echo "$prog: $report" >&2; exit 2; }
  out=$(sed -n 's/^  output: \(.*\), about .*/\1/p' <<<"$report")
  [ -n "$out" ] || die "could not read the output path from 'slipsweep validate $2'; give --output OUT.h5"
  echo "$out"
}

# atlas_output OUT: the default stability atlas file of a sweep whose output is OUT (the rule
# of slipsweep fixedpoints: _fixedpoints before .h5).
atlas_output() { case $1 in *.h5) echo "${1%.h5}_fixedpoints.h5" ;; *) echo "$1_fixedpoints.h5" ;; esac; }

# boundaries_output OUT: the default stability boundaries file (slipsweep boundaries: _boundaries
# before .h5).
boundaries_output() { case $1 in *.h5) echo "${1%.h5}_boundaries.h5" ;; *) echo "$1_boundaries.h5" ;; esac; }

# shard_path OUT I N: the file shard I of N writes (the same rule as slipsweep run --shard).
shard_path() { echo "${1%.h5}.shard-$2-of-$3.h5"; }
