#!/usr/bin/env bash
# Whole-process timing of `solve` on problem files: builds the release binary, runs each
# command N times (default 50) after 3 warm-up runs, prints min / median / max wall time.
# Usage: bench/process.sh [-n N] FILE [ARGS...] [-- FILE2 [ARGS...]]...
set -euo pipefail
cd "$(dirname "$0")/.."
n=50
if [ "${1:-}" = "-n" ]; then n=$2; shift 2; fi
cargo build --release --quiet
bin=target/release/solve
run_one() {
  local args=("$@")
  for _ in 1 2 3; do "$bin" "${args[@]}" >/dev/null 2>&1 || true; done
  local times=()
  for _ in $(seq "$n"); do
    local t0 t1
    t0=$(date +%s%N)
    "$bin" "${args[@]}" >/dev/null 2>&1 || true
    t1=$(date +%s%N)
    times+=($(( (t1 - t0) / 1000 )))
  done
  printf '%s\n' "${times[@]}" | sort -n | awk -v name="solve ${args[*]}" '
    { a[NR] = $1 }
    END { printf "%-60s min %7.2f ms  median %7.2f ms  max %7.2f ms  (n=%d)\n", name, a[1]/1000, a[int((NR+1)/2)]/1000, a[NR]/1000, NR }'
}
group=()
for a in "$@"; do
  if [ "$a" = "--" ]; then run_one "${group[@]}"; group=(); else group+=("$a"); fi
done
[ ${#group[@]} -gt 0 ] && run_one "${group[@]}"
