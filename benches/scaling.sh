#!/usr/bin/env bash
# Whether the network itself scales (issue 21): `gasp eval` of the drone models on unseen
# problems far larger than their training ones, every plan validated, then per problem set
# and planner one JSON line: problems solved, total plan length over the total optimal
# length (breadth-first search's) of the problems both solved, the median expanded states
# over the optimal length, the mean wall time of the solved, and for each learned planner
# the median ratio of the untrained network's expansions to the trained one's on the
# problems both solved (untrained_over_trained).
#
# Usage: benches/scaling.sh [SIMPLE_MODEL] [SCAN_MODEL] [N]
#   the models default to the shipped ones; N problems a size (default 4); SETS (env) a
#   space-separated subset of: simple scan scan100 scan8 simple300 (default all).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
gasp=$PWD/target/release/gasp
simple=${1:-models/droneworld_simple/model}
scan=${2:-models/droneworld_scan/model}
n=${3:-4}
sets=${SETS:-simple scan scan100 scan8 simple300}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

summarize() {
  python3 - "$1" "$2" <<'EOF'
import csv, json, statistics, sys
label, path = sys.argv[1], sys.argv[2]
runs = list(csv.DictReader(open(path)))
optimal = {r['problem']: int(r['plan_length']) for r in runs
           if r['planner'] == 'bfs' and r['solved'] == 'true'}
by = {}
for r in runs:
    by.setdefault(r['planner'], []).append(r)
solved_of = lambda p: {r['problem']: r for r in by.get(p, []) if r['solved'] == 'true'}
for planner, rs in by.items():
    solved = solved_of(planner)
    both = [p for p in solved if p in optimal]
    length = sum(int(solved[p]['plan_length']) for p in both)
    best = sum(optimal[p] for p in both)
    per = [int(solved[p]['expanded']) / max(optimal[p], 1) for p in both if solved[p]['expanded']]
    line = {'set': label, 'planner': planner, 'problems': len(rs), 'solved': len(solved),
            'length_over_optimal': round(length / best, 4) if best else None,
            'median_expanded_over_optimal': round(statistics.median(per), 3) if per else None,
            'mean_wall_s': round(statistics.mean(float(r['wall_s']) for r in solved.values()), 3)
            if solved else None}
    if not planner.endswith('-untrained') and planner + '-untrained' in by:
        other = solved_of(planner + '-untrained')
        ratios = [int(other[p]['expanded']) / max(int(solved[p]['expanded']), 1)
                  for p in solved if p in other and other[p]['expanded'] and solved[p]['expanded']]
        line['untrained_over_trained'] = round(statistics.median(ratios), 2) if ratios else None
    print(json.dumps(line))
EOF
}

for set in $sets; do
  case $set in
    simple) args=(--domain droneworld_simple --widths 100,200 --model "$simple" --run-time-limit 60) ;;
    scan) args=(--domain droneworld_scan --widths 50 --targets 1..3 --model "$scan" --run-time-limit 60) ;;
    scan100) args=(--domain droneworld_scan --widths 100 --targets 3 --model "$scan" --run-time-limit 60) ;;
    scan8) args=(--domain droneworld_scan --widths 100 --targets 8 --model "$scan" --run-time-limit 120) ;;
    simple300) args=(--domain droneworld_simple --widths 300 --model "$simple" --run-time-limit 60) ;;
    *) echo "unknown set $set" >&2; exit 2 ;;
  esac
  "$gasp" eval "${args[@]}" --n "$n" --out "$work/$set" >&2
  summarize "$set" "$work/$set/runs.csv"
done
