#!/usr/bin/env bash
# Batch benchmarks of issue 16, whole process, measured with /usr/bin/time -v:
#   1. `solve --check` over 1 000 and 10 000 problem files (the shipped files copied
#      over and over): wall time, CPU time, peak memory (maximum resident set size),
#      each with the names on the command line and with the same names in a list
#      (`--files-from LIST`);
#   2. the per-file fixed cost: 1 000 and 10 000 copies of one light file (LIGHT),
#      names on the command line and in a list;
#   3. `solve grade` of 500 students × 7 exercises (each student's answers are the
#      problems' own [expect] blocks; every 5th student misses one exercise).
# Prints the load average before and after each run: the machine may be shared.
# Usage: bench/batch.sh [--jobs N] (default: the number of cores). Files go to a
# temporary folder that is removed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
if [ "${1:-}" = "--jobs" ]; then jobs=$2; shift 2; fi
cargo build --release --quiet
bin=$PWD/target/release/solve
tmp=$(mktemp -d "${TMPDIR:-/tmp}/solve-bench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
shipped=(problems/*.toml)

measure() { # name, command...
  local name=$1; shift
  local before after
  before=$(cut -d' ' -f1 /proc/loadavg)
  /usr/bin/time -v "$@" >/dev/null 2>"$tmp/time.txt" || true
  after=$(cut -d' ' -f1 /proc/loadavg)
  awk -v name="$name" -v before="$before" -v after="$after" -F': ' '
    /Elapsed \(wall clock\)/ { n = split($2, t, ":"); wall = (n == 3 ? t[1]*3600 + t[2]*60 + t[3] : t[1]*60 + t[2]) }
    /User time/ { user = $2 } /System time/ { sys = $2 }
    /Maximum resident set size/ { rss = $2 / 1024 }
    END { printf "%-56s wall %6.2f s  cpu %6.2f s  peak %6.1f MiB  load %s -> %s\n", name, wall, user + sys, rss, before, after }' "$tmp/time.txt"
}

copies() { # n, folder: n problem files copied from the shipped ones
  mkdir -p "$2"
  local i=0
  while [ "$i" -lt "$1" ]; do
    for f in "${shipped[@]}"; do
      [ "$i" -lt "$1" ] || break
      cp "$f" "$2/$(basename "$f" .toml)_$i.toml"
      i=$((i + 1))
    done
  done
}

light=problems/feb2023_ex1.toml
same() { # n, folder: n copies of the light file
  mkdir -p "$2"
  local i
  for i in $(seq "$1"); do cp "$light" "$2/light_$i.toml"; done
}

echo "cores: $(nproc), --jobs $jobs"
for n in 1000 10000; do
  copies "$n" "$tmp/check$n"
  printf '%s\n' "$tmp/check$n"/*.toml >"$tmp/list$n.txt"
  measure "solve --check, $n files" "$bin" --check --jobs "$jobs" "$tmp/check$n"/*.toml
  measure "solve --check --files-from, $n files" "$bin" --check --jobs "$jobs" --files-from "$tmp/list$n.txt"
done
for n in 1000 10000; do
  same "$n" "$tmp/light$n"
  printf '%s\n' "$tmp/light$n"/*.toml >"$tmp/light$n.txt"
  measure "solve --check, $n x $(basename "$light")" "$bin" --check --jobs "$jobs" "$tmp/light$n"/*.toml
  measure "solve --check --files-from, $n x $(basename "$light")" "$bin" --check --jobs "$jobs" --files-from "$tmp/light$n.txt"
done

exercises=(apr2016_ex1 apr2019_ex1_a feb2023_ex1 jul2020_ex1 jul2024_ex2 jun2021_ex1 sep2016_ex1)
problems=()
for e in "${exercises[@]}"; do problems+=("problems/$e.toml"); done
for s in $(seq -w 1 500); do
  mkdir -p "$tmp/answers/s$s"
  for k in "${!exercises[@]}"; do
    e=${exercises[$k]}
    if [ $((10#$s % 5)) -eq 0 ] && [ "$k" -eq $((10#$s % 7)) ]; then continue; fi
    sed -n '/^\[expect/,$p' "problems/$e.toml" >"$tmp/answers/s$s/$e.toml"
  done
done
measure "solve grade, 500 students x 7 exercises" "$bin" grade "${problems[@]}" --jobs "$jobs" --answers "$tmp/answers"
