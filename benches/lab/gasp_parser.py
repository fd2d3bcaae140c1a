"""Lab parser for a run of the experiment: `gasp plan` or Fast Downward, then `gasp
validate`.

Properties: for gasp, every key of `gasp plan --stats-json` that has a value (solved,
status, search, engine, expanded, generated, evaluated, states, plan_length,
plan_length_found, parse_s, ground_s, search_s, shorten_s, wall_s, peak_rss_mb,
gnn_evaluations, gnn_s, model, ...; domain and problem become pddl_domain and
pddl_problem); for Fast Downward the same names from its log and exit code (solved,
status, expanded, generated, evaluated, states, plan_length, plan_length_found, which is
the plan length, search_s) and from
fd_run.py's line (wall_s, peak_rss_mb). The effort and times of a run that did not solve
are left out. Then, for both: `valid` (1 if `gasp validate` accepted the plan, 0 if it
refused it; absent without a plan), `coverage` (1 if solved with a valid plan), `error`
(the status, or for gasp the limit that stopped it before it wrote statistics) and the
exit codes of both commands.

The parsing is pure functions of the files' text, tested without Lab by
test_gasp_parser.py; `make_parser` hands them to Lab.
"""

import json
import re

STATS = "stats.json"
PLAN = "plan.txt"
# The `planner` property of Fast Downward's runs (gasp's are "gasp").
FAST_DOWNWARD = "fast-downward"
# Effort and times of solved runs only: Lab's reports compare them over the problems that
# every search solved.
SOLVED_ONLY = {"expanded", "generated", "evaluated", "states", "search_s", "shorten_s"}
SOLVED_ONLY |= {"wall_s", "gnn_evaluations", "gnn_s"}
# Lab's own domain and problem are the suite's names; gasp's are the PDDL names.
RENAMED = {"domain": "pddl_domain", "problem": "pddl_problem"}

# How gasp reports a limit that stopped it before it wrote statistics: the line it prints,
# after "error: ". Exit code 2, or 1 when the allocator's ceiling or the watchdog stops a
# search.
GASP_LIMITS = [
    # The watchdog, in a phase that does not poll the deadline (src/limits.rs):
    #   "time limit of 0.1 s reached while parsing"
    # a phase that polled it (Exhausted::Time in src/error.rs):
    #   "time limit reached while working"
    # grounding (runtime/src/task/ground.rs):
    #   "grounding stopped: time limit reached after ..."
    ("time-limit", re.compile(r"(grounding stopped: )?time limit (of \S+ s )?reached\b")),
    # The allocator's ceiling (src/limits.rs):
    #   "memory limit of 64.0 MiB (--max-memory) reached while shortening the plan: ..."
    # grounding (Exhausted::Memory in runtime/src/budget; a phase that polled the memory
    # says the same with "while ..." instead of "grounding stopped"):
    #   "grounding stopped: memory limit of 200 MiB reached (162 MiB in use, ...) after ..."
    (
        "memory-limit",
        re.compile(
            r"(grounding stopped: )?memory limit of \S+ \S+ (\(--max-memory\) )?reached\b"
        ),
    ),
    # A refusal by size estimate, before the work: parsing (src/files.rs), the policy's
    # network (src/error.rs):
    #   "FILE: parsing ... more than the memory limit of 64.0 MiB leaves (--max-memory)"
    #   "... more than the memory limit of 0.0625 GiB allows (--max-memory)"
    (
        "memory-limit",
        re.compile(
            r".* more than the memory limit of \S+ \S+ (leaves|allows) \(--max-memory\)$"
        ),
    ),
]

# Fast Downward's exit codes (driver/returncodes.py) as statuses; any other is unexplained.
FD_STATUS = {
    0: "solved",
    10: "unsolvable",
    11: "unsolvable",
    12: "unsolved-incomplete",
    20: "memory-limit",
    21: "time-limit",
    22: "memory-limit",
    23: "time-limit",
    # The translator ended by SIGXCPU at the driver's --overall-time-limit (256 - 24).
    232: "time-limit",
}
FD_COUNTS = {
    "plan_length": r"Plan length: (\d+) step\(s\)\.",
    "expanded": r"Expanded (\d+) state\(s\)\.",
    "generated": r"Generated (\d+) state\(s\)\.",
    "evaluated": r"Evaluated (\d+) state\(s\)\.",
    "states": r"Number of registered states: (\d+)",
}
FD_RUN = re.compile(
    r"^fd_run: wall-clock time ([\d.]+) s, peak resident memory (\d+) KiB$", re.M
)


def exit_codes(driver_log):
    """The exit codes of the `plan` and `validate` commands, from Lab's driver.log."""
    codes = {}
    for name in ("plan", "validate"):
        match = re.search(rf"^.*{name} exit code: (-?\d+)$", driver_log, re.M)
        if match:
            codes[f"{name}_exit_code"] = int(match.group(1))
    return codes


def gasp_stats(stats_json):
    """The keys of `gasp plan --stats-json` that have a value, gasp's domain and problem
    renamed."""
    if not stats_json:
        return {}
    return {
        RENAMED.get(key, key): value
        for key, value in json.loads(stats_json).items()
        if value is not None
    }


def gasp_limit(run_log):
    """`time-limit` or `memory-limit` if gasp's log says a limit stopped it, else None."""
    for line in run_log.splitlines():
        if line.startswith("error: "):
            for error, pattern in GASP_LIMITS:
                if pattern.match(line[len("error: ") :]):
                    return error
    return None


def fast_downward_stats(run_log, exit_code):
    """A Fast Downward run's properties, named as gasp's: from its log (the last value of
    each count: the search's summary), fd_run.py's line and the exit code (None: not
    known)."""
    stats = {}
    if exit_code is not None:
        stats["status"] = FD_STATUS.get(exit_code, f"exit-{exit_code}")
        stats["solved"] = exit_code == 0
    for key, pattern in FD_COUNTS.items():
        found = re.findall(rf"^\[t=[^\]]*\] {pattern}$", run_log, re.M)
        if found:
            stats[key] = int(found[-1])
    if "plan_length" in stats:
        # Fast Downward's plan is as found: it does not shorten plans.
        stats["plan_length_found"] = stats["plan_length"]
    found = re.findall(r"^\[t=[^\]]*\] Search time: ([\d.]+)s$", run_log, re.M)
    if found:
        stats["search_s"] = float(found[-1])
    match = FD_RUN.search(run_log)
    if match:
        stats["wall_s"] = float(match.group(1))
        stats["peak_rss_mb"] = int(match.group(2)) / 1024
    return stats


def outcome(run_log, props):
    """Sets solved, valid, coverage and error from what the run recorded in `props`;
    `props` is Lab's Properties (a dict with add_unexplained_error)."""
    solved = props.get("solved") is True
    props["solved"] = int(solved)
    if not solved:
        for key in SOLVED_ONLY:
            props.pop(key, None)
    if solved and props.get("validate_exit_code") is not None:
        props["valid"] = int(props["validate_exit_code"] == 0)
        if not props["valid"]:
            props.add_unexplained_error("gasp validate refused the plan")
    elif solved:
        props.add_unexplained_error("solved, but the plan was not validated")
    props["coverage"] = int(solved and props.get("valid") == 1)
    if props.get("planner") == FAST_DOWNWARD:
        props["error"] = props.get("status", "no-exit-code")
        if props["error"] not in FD_STATUS.values():
            props.add_unexplained_error(f"Fast Downward ended with {props['error']}")
    elif "status" in props:
        props["error"] = props["status"]
    else:
        props["error"] = gasp_limit(run_log) or "no-stats"
        if props["error"] == "no-stats":
            props.add_unexplained_error(f"gasp plan wrote no {STATS}")


def _planner(static_properties, props):
    # Experiments built before Fast Downward's runs have gasp's runs only.
    props["planner"] = json.loads(static_properties).get("planner", "gasp")


def _exit_codes(driver_log, props):
    props.update(exit_codes(driver_log))


def _stats(stats_json, props):
    props.update(gasp_stats(stats_json))


def _outcome(run_log, props):
    if props["planner"] == FAST_DOWNWARD:
        props.update(fast_downward_stats(run_log, props.get("plan_exit_code")))
    outcome(run_log, props)


def make_parser():
    # Imported here so that the functions above can be tested without Lab.
    from lab.parser import Parser

    parser = Parser()
    parser.add_function(_planner, file="static-properties")
    parser.add_function(_exit_codes, file="driver.log")
    parser.add_function(_stats, file=STATS)
    parser.add_function(_outcome, file="run.log")
    return parser
