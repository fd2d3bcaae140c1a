#!/usr/bin/env bash
# The reliability figures: each hostile case of the limits issue run as a user would, with its
# exit code, wall time and peak resident memory (the kernel's, via wait4) against the limit it
# was given, one JSON line each. Every case must end with exit 0, 1 or 2, within its time
# limit plus one second and within its memory limit.
#
# Usage: benches/limits.sh        (BIG=1 also parses a 1.1 GiB problem: 10 s, 1.1 GiB of disk)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
gasp=$PWD/target/release/gasp
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"

# run NAME TIME_LIMIT MEMORY_LIMIT CMD...: one JSON line with the figures of CMD.
run() {
  python3 - "$@" <<'EOF'
import json, os, resource, subprocess, sys, time
name, time_limit, memory_limit, cmd = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
start = time.monotonic()
p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
wall = time.monotonic() - start
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
first = p.stderr.decode("utf-8", "replace").splitlines()
print(json.dumps({
    "case": name, "exit": p.returncode, "wall_s": round(wall, 3),
    "time_limit_s": None if time_limit == "-" else float(time_limit),
    "peak_rss_mb": round(peak, 1),
    "memory_limit_mb": None if memory_limit == "-" else float(memory_limit),
    "stderr_bytes": len(p.stderr), "stderr": first[-1][:160] if first else "",
}))
EOF
}

"$gasp" generate --domain droneworld_simple --width 10 --seed 1 -o small.pddl
simple=$OLDPWD/domains/droneworld_simple.pddl
scan=$OLDPWD/domains/droneworld_scan.pddl
blocks=$OLDPWD/../shared/pddl/ipc/blocks/domain.pddl

wide() { # wide PARAMS OBJECTS: one action over the cross product of OBJECTS^PARAMS
  python3 - "$@" <<'EOF'
import sys
k, n = int(sys.argv[1]), int(sys.argv[2])
v = " ".join(f"?x{i}" for i in range(k))
open(f"wide{k}.pddl", "w").write(
    f"(define (domain wide) (:predicates (p {v}) (q)) "
    f"(:action spread :parameters ({v}) :precondition (q) :effect (p {v})))")
o = " ".join(f"o{i}" for i in range(n))
open(f"wide{k}-p.pddl", "w").write(
    f"(define (problem w) (:domain wide) (:objects {o}) (:init (q)) (:goal (p {' o1' * k})))")
EOF
}
wide 8 50
wide 5 30

python3 - <<'EOF'
import random
random.seed(1)
n = 50
blocks = [f"b{i}" for i in range(n)]
def towers():
    random.shuffle(blocks)
    t = []
    for b in blocks:
        if t and random.random() < 0.7:
            random.choice(t).append(b)
        else:
            t.append([b])
    return t
def atoms(t, clear):
    out = []
    for tw in t:
        out.append(f"(ontable {tw[0]})" if clear else "")
        out += [f"(on {hi} {lo})" for lo, hi in zip(tw, tw[1:])]
        out.append(f"(clear {tw[-1]})" if clear else "")
    return " ".join(a for a in out if a)
init, goal = atoms(towers(), True), atoms(towers(), False)
open("bw50.pddl", "w").write(
    f"(define (problem bw50) (:domain blocks) (:objects {' '.join(sorted(blocks))}) "
    f"(:init {init} (handempty)) (:goal (and {goal})))")
EOF
"$gasp" generate --domain droneworld_scan --width 100 --targets 8 --seed 1 -o scan8.pddl

run "-o /dev/null" - - \
  "$gasp" plan "$simple" small.pddl -o /dev/null
echo "{\"case\": \"/dev/null is a character device\", \"ok\": $(test -c /dev/null && echo true || echo false)}"
run "-o /dev/stdout" - - "$gasp" plan "$simple" small.pddl -o /dev/stdout
echo "{\"case\": \"/dev/stdout is a symbolic link\", \"ok\": $(test -L /dev/stdout && echo true || echo false)}"
run "--stats-json in a missing folder" - - "$gasp" plan "$simple" small.pddl -o plan.txt --stats-json missing/s.json
echo "{\"case\": \"no plan written before the refusal\", \"ok\": $(test -e plan.txt && echo false || echo true)}"
run "-o f --stats-json f" - - "$gasp" plan "$simple" small.pddl -o f --stats-json f
run "--time-limit 1e20" - - "$gasp" plan "$simple" small.pddl --time-limit 1e20
run "plan > /dev/full" - - sh -c "\"$gasp\" plan \"$simple\" small.pddl > /dev/full"
run "ground 8 params over 50 objects, --time-limit 10" 10 - "$gasp" plan wide8.pddl wide8-p.pddl --time-limit 10
run "ground 5 params over 30 objects, --max-memory 2G" - 2048 "$gasp" plan wide5.pddl wide5-p.pddl --max-memory 2G
run "inspect 5 params over 30 objects, --max-memory 2G" - 2048 "$gasp" inspect wide5.pddl wide5-p.pddl --max-memory 2G
run "model init --hidden 65536" - - "$gasp" model init "$simple" -o huge --hidden 65536
run "bench memory --width 3000" - - "$gasp" bench memory --width 3000
run "bench forward --width 3000" - - "$gasp" bench forward --width 3000
run "bench memory --mode full --width 1000 --batch 1" - - "$gasp" bench memory --mode full --width 1000 --batch 1
run "bench memory --threads 100000" - - "$gasp" bench memory --width 5 --batch 4 --hidden 16 --threads 100000
run "blocksworld 50 blocks gbfs-ff, --time-limit 10" 10 - "$gasp" plan "$blocks" bw50.pddl --time-limit 10
run "droneworld_scan 100x100 8 targets bfs, --time-limit 5" 5 - "$gasp" plan "$scan" scan8.pddl --search bfs --time-limit 5
run "droneworld_scan 100x100 8 targets bfs, --max-memory 500M" - 500 "$gasp" plan "$scan" scan8.pddl --search bfs --max-memory 500M
if [ "${BIG:-0}" = 1 ]; then
  "$gasp" generate --domain droneworld_simple --width 3000 --seed 1 -o big.pddl
  run "parse 1.1 GiB problem (default memory limit)" - - "$gasp" plan "$simple" big.pddl
  run "parse 1.1 GiB problem, --time-limit 5 --max-memory 20G" 5 20480 "$gasp" plan "$simple" big.pddl --time-limit 5 --max-memory 20G
fi
