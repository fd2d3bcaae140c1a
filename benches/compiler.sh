#!/usr/bin/env bash
# Figures of the domain-compiler issue: exhaustive breadth-first search with the compiled and
# the interpreted engine on generated droneworld problems and a 10-block blocksworld problem,
# and grounding + instantiation times. One JSON line per measurement (`gasp bench search`).
#
# Usage: benches/compiler.sh   (builds the release binary first)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
gasp=target/release/gasp
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$gasp" generate --domain droneworld_simple --width 100 --seed 1 -o "$work/simple100.pddl"
"$gasp" generate --domain droneworld_scan --width 25 --targets 2 --seed 1 -o "$work/scan25.pddl"
"$gasp" generate --domain droneworld_scan --width 50 --targets 3 --seed 1 -o "$work/scan50.pddl"
"$gasp" generate --domain droneworld_scan --width 100 --targets 4 --seed 1 -o "$work/scan100.pddl"

for engine in compiled interpreted; do
  "$gasp" bench search domains/droneworld_simple.pddl "$work/simple100.pddl" --search bfs --exhaust --engine "$engine"
  "$gasp" bench search domains/droneworld_scan.pddl "$work/scan25.pddl" --search bfs --exhaust --engine "$engine"
  "$gasp" bench search domains/droneworld_scan.pddl "$work/scan50.pddl" --search bfs --exhaust --engine "$engine"
  "$gasp" bench search domains/droneworld_scan.pddl "$work/scan100.pddl" --search bfs --exhaust --engine "$engine"
  # 10 blocks: the reachable space is far too large to exhaust; BFS to the goal.
  "$gasp" bench search domains/blocksworld.pddl benches/data/blocks-10.pddl --search bfs --engine "$engine"
done
