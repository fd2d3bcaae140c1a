#!/usr/bin/env bash
# The paper's Table 1, measured: one forward + backward pass of the PPO loss on a batch of 200
# generated droneworld_simple states at hidden 512, sparse and full graphs, in chunks of at
# most 16384 edges, one process per configuration (`gasp bench memory`, one JSON line each),
# then the forward latency of one 100x100 state at hidden 64 (`gasp bench forward`).
#
# Usage: benches/memory.sh [WIDTH...]   (default widths: sparse 5 10 15 20 30 50, full 5 10 15 20)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
gasp=target/release/gasp
sparse=${SPARSE:-"5 10 15 20 30 50"}
full=${FULL:-"5 10 15 20"}
for w in $sparse; do
  "$gasp" bench memory --mode sparse --width "$w" --batch 200 --hidden 512 --chunk-edges 16384 --repeats 1 || true
done
for w in $full; do
  "$gasp" bench memory --mode full --width "$w" --batch 200 --hidden 512 --chunk-edges 16384 --repeats 1 || true
done
"$gasp" bench forward --width 100 --hidden 64
