#!/usr/bin/env bash
# The greedy policy of a trained model on unseen problems, every plan checked by `gasp
# validate` and compared with breadth-first search's optimal length: one JSON line with the
# success rate, the mean plan length, the mean optimal length of the solved problems and
# their ratio.
#
# Usage: benches/policy.sh MODEL DOMAIN WIDTH [N] [TARGETS] [FIRST_SEED]
#   MODEL   a checkpoint (RUN_DIR/model.safetensors)
#   DOMAIN  droneworld_simple | droneworld_scan
#   N       problems (default 40), seeds FIRST_SEED.. (default 900000; gasp train draws its
#           training problems by hashed seeds and evaluates on seeds >= 2^63, so these are
#           unseen)
#   TARGETS droneworld_scan's targets (default 1), or a range A..B: problem k has
#           A + k mod (B - A + 1)
set -euo pipefail
model=$(realpath "$1")
domain=$2
width=$3
n=${4:-40}
targets=${5:-1}
first=${6:-900000}
cd "$(dirname "$0")/.."
cargo build --release --quiet
gasp=$PWD/target/release/gasp
pddl=$PWD/domains/$domain.pddl
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
solved=0 length=0 optimal=0
for ((k = 0; k < n; k++)); do
  seed=$((first + k))
  p=$work/p$seed.pddl
  extra=()
  if [[ $domain == droneworld_scan ]]; then
    if [[ $targets == *..* ]]; then
      lo=${targets%..*} hi=${targets#*..}
      extra=(--targets $((lo + k % (hi - lo + 1))))
    else
      extra=(--targets "$targets")
    fi
  fi
  "$gasp" generate --domain "$domain" --width "$width" --seed "$seed" "${extra[@]}" -o "$p"
  if "$gasp" plan "$pddl" "$p" --search policy --model "$model" -o "$work/plan" 2>/dev/null \
    && "$gasp" validate "$pddl" "$p" "$work/plan" >/dev/null 2>&1; then
    "$gasp" plan "$pddl" "$p" --search bfs -o "$work/opt" 2>/dev/null
    solved=$((solved + 1))
    length=$((length + $(grep -c '^(' "$work/plan")))
    optimal=$((optimal + $(grep -c '^(' "$work/opt")))
  fi
done
python3 -c "
import json
n, s, l, o = $n, $solved, $length, $optimal
print(json.dumps({'domain': '$domain', 'width': $width, 'targets': '$targets', 'problems': n,
  'solved': s, 'success': s / n, 'mean_plan_length': l / s if s else None,
  'mean_optimal_length': o / s if s else None, 'length_ratio': l / o if o else None}))"
