#!/usr/bin/env bash
# Fails when a project include points up the layers (docs/architecture.md):
# every folder may include only itself and the folders listed for it here.
# With --table, prints which folder includes which (counts) instead.
#
#   planner_core   the paper's system: nothing else of the project
#   sim            the simulated world: planner_core
#   vehicle        the Vehicle seam and SimVehicle: planner_core, sim
#   skills         skills, executor, safety: planner_core, vehicle (never sim)
#   server         the agent and its HTTP layer: below it, not bench or app
#   bench          the experiment library: below it, not server or app
#   app            the executable: everything above
#   tests, fuzz    anything
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

declare -A allowed=(
  [planner_core]=""
  [sim]="planner_core"
  [vehicle]="planner_core sim"
  [skills]="planner_core vehicle"
  [server]="planner_core sim vehicle skills"
  [bench]="planner_core sim vehicle skills"
  [app]="planner_core sim vehicle skills server bench"
  [tests]="*"
  [fuzz]="*"
)

table=0
[[ "${1:-}" == "--table" ]] && table=1

# "folder included-folder file:line" for every project include of a source file.
edges=$(git ls-files '*.cpp' '*.hpp' '*.cpp.in' | while read -r f; do
  top=${f%%/*}
  grep -n '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' "$f" | while IFS= read -r line; do
    inc=$(sed -E 's/.*#[[:space:]]*include[[:space:]]*"([^"]+)".*/\1/' <<<"${line#*:}")
    case "$inc" in
      */*) itop=${inc%%/*} ;;
      *) itop=$top ;;  # same folder
    esac
    [[ "$itop" == ".." ]] && itop=$top
    echo "$top $itop $f:${line%%:*}"
  done
done)

if ((table)); then
  awk '$1 != $2 {print $1, $2}' <<<"$edges" | sort | uniq -c |
    awk 'BEGIN {print "| folder | includes | count |"; print "|---|---|---|"}
         {print "| " $2 " | " $3 " | " $1 " |"}'
  exit 0
fi

# Inside planner_core, the paper's pipeline in order: util, geometry <- sensor
# <- perception <- planning <- autopilot.
declare -A core=(
  [util]=""
  [geometry]="util"
  [sensor]="util geometry"
  [perception]="util geometry sensor"
  [planning]="util geometry sensor perception"
  [autopilot]="util geometry sensor perception planning"
)

bad=0
while IFS=: read -r f line; do
  sub=$(cut -d/ -f2 <<<"$f")
  inc=$(sed -E 's/.*#[[:space:]]*include[[:space:]]*"planner_core\/([a-z_]+)\/.*/\1/' <<<"$line")
  [[ "$sub" == "$inc" ]] && continue
  if [[ ! -v "core[$sub]" || " ${core[$sub]} " != *" $inc "* ]]; then
    echo "check-layers: $f: planner_core/$sub includes planner_core/$inc (allowed: ${core[$sub]:-nothing})" >&2
    bad=1
  fi
done < <(git ls-files 'planner_core/*.cpp' 'planner_core/*.hpp' |
         xargs grep -H '^[[:space:]]*#[[:space:]]*include[[:space:]]*"planner_core/' || true)

while read -r from to where; do
  [[ -z "$from" || "$from" == "$to" ]] && continue
  if [[ ! -v "allowed[$from]" ]]; then
    echo "check-layers: $where: folder '$from' has no place in the layers (add it to scripts/check-layers.sh)" >&2
    bad=1
    continue
  fi
  rule=${allowed[$from]}
  [[ "$rule" == "*" ]] && continue
  if [[ " $rule " != *" $to "* ]]; then
    echo "check-layers: $where: $from/ includes $to/ (allowed: ${rule:-nothing})" >&2
    bad=1
  fi
done <<<"$edges"
if ((bad)); then
  echo "check-layers: includes point up the layers; see docs/architecture.md" >&2
  exit 1
fi
echo "check-layers: every include points down the layers"
