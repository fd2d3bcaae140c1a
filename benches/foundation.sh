#!/usr/bin/env bash
# Figures of the foundation issue: whole-process `gasp plan --search gbfs-ff` on generated
# droneworld problems (median of 5 runs per problem, over 5 seeds), and exhaustive
# breadth-first throughput. Prints one JSON line per measurement.
#
# Usage: benches/foundation.sh   (builds the release binary first)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
gasp=target/release/gasp
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

whole_process() { # domain-file domain-arg width targets seed
  local problem="$work/p.pddl"
  "$gasp" generate --domain "$2" --width "$3" --targets "$4" --seed "$5" -o "$problem"
  local times=()
  for _ in 1 2 3 4 5; do
    local t0 t1
    t0=$(date +%s.%N)
    "$gasp" plan "$1" "$problem" --search gbfs-ff -o "$work/plan" --stats-json "$work/stats.json" 2>/dev/null
    t1=$(date +%s.%N)
    times+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')")
  done
  local med
  med=$(printf '%s\n' "${times[@]}" | median)
  "$gasp" validate "$1" "$problem" "$work/plan" >/dev/null
  printf '{"bench":"plan-whole-process","domain":"%s","width":%s,"targets":%s,"seed":%s,"median_s":%.3f,"plan_length":%s,"expanded":%s}\n' \
    "$2" "$3" "$4" "$5" "$med" \
    "$(grep -o '"plan_length": [0-9]*' "$work/stats.json" | grep -o '[0-9]*$')" \
    "$(grep -o '"expanded": [0-9]*' "$work/stats.json" | grep -o '[0-9]*$')"
}

for seed in 1 2 3 4 5; do
  whole_process domains/droneworld_simple.pddl droneworld_simple 100 0 "$seed"
done
for seed in 1 2 3 4 5; do
  whole_process domains/droneworld_scan.pddl droneworld_scan 50 3 "$seed"
done
for seed in 1 2 3; do
  "$gasp" generate --domain droneworld_scan --width 50 --targets 3 --seed "$seed" -o "$work/bfs.pddl"
  "$gasp" bench search domains/droneworld_scan.pddl "$work/bfs.pddl" --search bfs --exhaust
done
