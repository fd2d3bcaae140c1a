"""Lab parser for a `gasp plan` run: the stats JSON, the validation and the limits.

Properties: every key of `gasp plan --stats-json` that has a value (solved, status, search,
engine, expanded, generated, evaluated, states, plan_length, plan_length_found, parse_s,
ground_s, search_s, shorten_s, wall_s, peak_rss_mb, gnn_evaluations, gnn_s, model, ...;
domain and problem become pddl_domain and pddl_problem; the effort and times of a run
that did not solve are left out),
plus `valid` (1 if `gasp validate` accepted the plan, 0 if it refused it; absent without a
plan), `coverage` (1 if solved with a valid plan), `error` (gasp's status, or the limit
that stopped it before it wrote statistics) and the exit codes of both commands.
"""

import json
import re

from lab.parser import Parser

STATS = "stats.json"
PLAN = "plan.txt"
# Effort and times of solved runs only: Lab's reports compare them over the problems that
# every search solved.
SOLVED_ONLY = {"expanded", "generated", "evaluated", "states", "search_s", "shorten_s"}
SOLVED_ONLY |= {"wall_s", "gnn_evaluations", "gnn_s"}
# Lab's own domain and problem are the suite's names; gasp's are the PDDL names.
RENAMED = {"domain": "pddl_domain", "problem": "pddl_problem"}


def _exit_codes(content, props):
    for name in ("plan", "validate"):
        match = re.search(rf"^.*{name} exit code: (-?\d+)$", content, re.M)
        if match:
            props[f"{name}_exit_code"] = int(match.group(1))


def _stats(content, props):
    if not content:
        return
    for key, value in json.loads(content).items():
        if value is not None:
            props[RENAMED.get(key, key)] = value


def _outcome(content, props):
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
    if "status" in props:
        props["error"] = props["status"]
    elif "time limit reached" in content:
        props["error"] = "time-limit"
    elif "memory limit reached" in content:
        props["error"] = "memory-limit"
    else:
        props["error"] = "no-stats"
        props.add_unexplained_error(f"gasp plan wrote no {STATS}")


def make_parser():
    parser = Parser()
    parser.add_function(_exit_codes, file="driver.log")
    parser.add_function(_stats, file=STATS)
    parser.add_function(_outcome, file="run.log")
    return parser
