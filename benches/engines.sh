#!/usr/bin/env bash
# Breadth-first throughput of GASP's engines side by side with Fast Downward's astar(blind())
# (issue 11): droneworld_scan 100x100 with 4 targets and the larger corpus problems. Per
# problem and engine one JSON line with expansions per second, the state's bytes and the
# ratio to Fast Downward, then a table. Fast Downward runs only when `fast-downward` is on
# PATH (pip install up-fast-downward); its rate is expansions over its search time, read
# from its last progress line (its search is stopped by the time limit on large tasks).
# GASP's searches stop at the goal or after as many expansions as Fast Downward's made (at
# most EXPANSIONS), so that both rates are over searches of the same size: a breadth-first
# search's rate falls as its tables outgrow the caches. `gasp bench search` exits 1 for an
# unsolved search, which is expected here.
#
# Usage: benches/engines.sh [EXPANSIONS] [FD_SECONDS]   (defaults 500000 and 20)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
gasp=$PWD/target/release/gasp
n=${1:-500000}
fd_seconds=${2:-20}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
corpus=../shared/pddl/ipc

"$gasp" generate --domain droneworld_scan --width 100 --targets 4 --seed 1 -o "$work/scan100.pddl"
"$gasp" generate --domain droneworld_simple --width 100 --seed 1 -o "$work/simple100.pddl"
problems=(
  "domains/droneworld_scan.pddl $work/scan100.pddl"
  "domains/droneworld_simple.pddl $work/simple100.pddl"
  "$corpus/logistics00/domain.pddl $corpus/logistics00/probLOGISTICS-12-0.pddl"
  "$corpus/rovers/domain.pddl $corpus/rovers/p21.pddl"
  "$corpus/satellite/domain.pddl $corpus/satellite/p27-HC-pfile7.pddl"
  "$corpus/tpp/domain.pddl $corpus/tpp/p23.pddl"
  "$corpus/gripper/domain.pddl $corpus/gripper/prob15.pddl"
  "$corpus/blocks/domain.pddl $corpus/blocks/probBLOCKS-13-0.pddl"
  "$corpus/driverlog/domain.pddl $corpus/driverlog/p15.pddl"
  "$corpus/visitall-opt11-strips/domain.pddl $corpus/visitall-opt11-strips/problem09-full.pddl"
  "$corpus/storage/domain.pddl $corpus/storage/p23.pddl"
)

field() { grep -o "\"$1\":[^,}]*" | head -1 | cut -d: -f2 | tr -d '"'; }

fast_downward() { # domain problem -> "expanded seconds"
  local domain problem
  domain=$(realpath "$1")
  problem=$(realpath "$2")
  (cd "$work" && timeout $((fd_seconds * 3 + 120)) fast-downward --search-time-limit "${fd_seconds}s" \
    "$domain" "$problem" --search "astar(blind())" 2>&1 || true) >"$work/fd.log"
  if grep -q '^Expanded [0-9]* state' "$work/fd.log"; then
    echo "$(grep -o '^Expanded [0-9]*' "$work/fd.log" | tail -1 | cut -d' ' -f2)" \
      "$(grep -o '^Search time: [0-9.]*' "$work/fd.log" | tail -1 | cut -d' ' -f3)"
  else
    grep -o '^\[t=[0-9.]*s, [0-9]* KB\] f = [0-9]*, [0-9]* evaluated, [0-9]* expanded' "$work/fd.log" |
      tail -1 | sed -E 's/^\[t=([0-9.]*)s.* ([0-9]*) expanded$/\2 \1/' | awk '{print $1, $2}'
  fi
}

rows=()
for entry in "${problems[@]}"; do
  read -r domain problem <<<"$entry"
  case $problem in
  "$work"/*) name=$(basename "$problem" .pddl) ;;
  *) name=$(basename "$(dirname "$problem")")/$(basename "$problem" .pddl) ;;
  esac
  fd_rate=""
  if command -v fast-downward >/dev/null 2>&1; then
    read -r fd_expanded fd_s <<<"$(fast_downward "$domain" "$problem")"
    if [ -n "${fd_expanded:-}" ] && [ -n "${fd_s:-}" ]; then
      fd_rate=$(awk -v e="$fd_expanded" -v s="$fd_s" 'BEGIN { if (s > 0) printf "%.0f", e / s }')
      printf '{"bench":"engines","problem":"%s","engine":"fast-downward astar(blind())","expanded":%s,"search_s":%s,"expansions_per_sec":%s}\n' \
        "$name" "$fd_expanded" "$fd_s" "$fd_rate"
      rows+=("$name|fast-downward|$fd_expanded|$fd_rate|-|1.00")
    fi
  fi
  limit=$n
  if [ -n "$fd_rate" ] && [ "$fd_expanded" -lt "$n" ]; then
    limit=$fd_expanded
  fi
  for engine in compiled interpreted unpacked; do
    line=$("$gasp" bench search "$domain" "$problem" --search bfs --max-expansions "$limit" \
      --engine "$engine" 2>/dev/null || true)
    if [ -z "$line" ]; then
      continue
    fi
    rate=$(field expansions_per_sec <<<"$line")
    expanded=$(field expanded <<<"$line")
    bytes=$(field state_bytes <<<"$line")
    ratio=$(awk -v r="$rate" -v f="$fd_rate" 'BEGIN { if (f > 0) printf "%.2f", r / f; else print "-" }')
    printf '{"bench":"engines","problem":"%s","engine":"%s","expanded":%s,"expansions_per_sec":%.0f,"state_bytes":%s,"vs_fast_downward":"%s","peak_rss_mb":%s}\n' \
      "$name" "$engine" "$expanded" "$rate" "$bytes" "$ratio" "$(field peak_rss_mb <<<"$line")"
    rows+=("$name|$engine|$expanded|$(printf '%.0f' "$rate")|$bytes|$ratio")
  done
done

echo
printf '%-44s %-14s %10s %12s %8s %8s\n' problem engine expanded "exp/s" "bytes" "vs FD"
for row in "${rows[@]}"; do
  IFS='|' read -r a b c d e f <<<"$row"
  printf '%-44s %-14s %10s %12s %8s %8s\n' "$a" "$b" "$c" "$d" "$e" "$f"
done
echo "load: $(uptime | sed 's/.*load average: //')"
