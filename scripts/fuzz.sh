#!/usr/bin/env bash
# Runs one libFuzzer target for a number of executions or seconds, from a fixed
# seed, over its seed corpus (read only: new inputs go to a scratch folder),
# and reports executions and crashes. A crash keeps its input under
# build-fuzz-artifacts/ and fails; copy it to fuzz/regressions/<target>/ once
# fixed, so `make test` replays it for good.
#   scripts/fuzz.sh [--runs N | --seconds S] [--seed K] TARGET CORPUS_DIR...
set -euo pipefail
runs=-1 seconds=0 seed=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --runs) runs=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    *) break ;;
  esac
done
target=$1; shift
name=$(basename "$target")
scratch=$(mktemp -d)
artifacts="${FUZZ_ARTIFACTS:-$(pwd)/fuzz-artifacts}/$name/"
mkdir -p "$artifacts"
trap 'rm -rf "$scratch"' EXIT
args=(-seed="$seed" -artifact_prefix="$artifacts" -print_final_stats=1 -max_len=8192
      -timeout=10 -rss_limit_mb=4096)
if [[ $runs -ge 0 ]]; then args+=(-runs="$runs"); fi
if [[ $seconds -gt 0 ]]; then args+=(-max_total_time="$seconds"); fi
dirs=()
for d in "$@"; do [[ -d "$d" ]] && dirs+=("$d"); done
log="$scratch/log"
set +e
"$target" "${args[@]}" "$scratch" "${dirs[@]}" >"$log" 2>&1
rc=$?
set -e
execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
secs=$(grep -o 'Done [0-9]* runs in [0-9]* second' "$log" | grep -o 'in [0-9]*' | grep -o '[0-9]*' | tail -1)
corpus=$(ls "$scratch" | wc -l)
if [[ $rc -ne 0 ]]; then
  tail -40 "$log" >&2
  echo "$name: CRASH after ${execs:-?} executions; input kept in $artifacts" >&2
  exit 1
fi
echo "$name: ${execs:-?} executions in ${secs:-?} s, 0 crashes, $corpus new corpus inputs (seed $seed)"
