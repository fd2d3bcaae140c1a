#!/usr/bin/env bash
# Figures of the fast-parsing issue: loading generated droneworld_simple problems of 1 MB
# (100x100) and 10 MB (300x300) and preparing them for each engine, one JSON line each
# (`gasp bench load`: the least time of each phase over the repeats, and MB/s). Then the whole
# process of `gasp plan` on the 1 MB problem, with each engine, as a user runs it.
#
# Usage: benches/parse.sh   (builds the release binary first; REPEAT=N repeats, default 10)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
gasp=$PWD/target/release/gasp
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
repeat=${REPEAT:-10}
uptime >&2

for width in 100 300; do
  "$gasp" generate --domain droneworld_simple --width "$width" --seed 1 -o "$work/p$width.pddl"
  "$gasp" bench load domains/droneworld_simple.pddl "$work/p$width.pddl" --repeat "$repeat"
done
for engine in compiled interpreted; do
  "$gasp" bench search domains/droneworld_simple.pddl "$work/p100.pddl" --engine "$engine"
done
