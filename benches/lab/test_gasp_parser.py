"""Tests of gasp_parser.py's parsing, without Lab: `python3 -m unittest` in benches/lab.

Every log below is what the command in its comment printed (standard output and error, as
they reach run.log), taken verbatim on 2026-12-24 with the gasp of branch h-lab and Fast
Downward of up-fast-downward 1.0.0. GASP is target/release/gasp, DOMAINS the repository's
domains/, IPC ../shared/pddl/ipc; every gasp command also had `-o plan.txt --stats-json
stats.json`, and only the one of SEARCH_MEMORY_STATS wrote statistics. FD is `python
fd_run.py .../up_fast_downward/downward/fast-downward.py`.
"""

import json
import unittest

from gasp_parser import (
    FAST_DOWNWARD,
    exit_codes,
    fast_downward_stats,
    gasp_limit,
    gasp_stats,
    outcome,
)


class Props(dict):
    """Lab's Properties as the parser uses them."""

    def add_unexplained_error(self, message):
        self.setdefault("unexplained_errors", []).append(message)


# (error, log) of every way gasp reports a limit before writing statistics.
GASP_LIMIT_LOGS = {
    # The watchdog while parsing: gasp generate --domain droneworld_simple --width 1200
    # --seed 1 -o big1200.pddl; GASP plan DOMAINS/droneworld_simple.pddl big1200.pddl
    # --time-limit 0.1
    "watchdog": (
        "time-limit",
        "error: time limit of 0.1 s reached while parsing\n",
    ),
    # The deadline polled after the compiled engine's instance: gasp generate --domain
    # droneworld_simple --width 600 --seed 1 -o big600.pddl; GASP plan
    # DOMAINS/droneworld_simple.pddl big600.pddl --time-limit 0.5
    "polled deadline": (
        "time-limit",
        "error: time limit reached while working\n",
    ),
    # Grounding, out of time: benches/limits.sh's wide8.pddl and wide8-p.pddl (one action of
    # 8 parameters over 50 objects); GASP plan wide8.pddl wide8-p.pddl --time-limit 1
    "grounding, time": (
        "time-limit",
        "error: grounding stopped: time limit reached after 2142208 join steps and 2099358 "
        "ground actions; action `spread` has 8 parameter(s) over up to 50 object(s) each, "
        "up to 3.9e13 bindings (about 7.49 PiB as ground actions)\n",
    ),
    # The allocator's ceiling: GASP plan IPC/gripper/domain.pddl IPC/gripper/prob15.pddl
    # --max-memory 64M --time-limit 10
    "allocator": (
        "memory-limit",
        "error: memory limit of 64.0 MiB (--max-memory) reached while shortening the plan: "
        "50.5 MiB in use, 21.0 MiB more requested\n",
    ),
    # Grounding, out of memory: benches/limits.sh's wide5.pddl and wide5-p.pddl (5
    # parameters over 30 objects); GASP plan wide5.pddl wide5-p.pddl --max-memory 200M
    "grounding, memory": (
        "memory-limit",
        "error: grounding stopped: memory limit of 200 MiB reached (162 MiB in use, "
        "243 MiB needed to grow) after 1085440 join steps and 1049256 ground actions; "
        "action `spread` has 5 parameter(s) over up to 30 object(s) each, up to 2.4e7 "
        "bindings (about 3.53 GiB as ground actions)\n",
    ),
    # Parsing refused by its estimate: gasp generate --domain droneworld_scan --width 150
    # --targets 3 --seed 1 -o scan150.pddl; GASP plan DOMAINS/droneworld_scan.pddl
    # scan150.pddl --max-memory 64M
    "parsing refused": (
        "memory-limit",
        "error: scan150.pddl: parsing 3.82 MiB of PDDL needs about 61.2 MiB (16 bytes a "
        "byte), more than the memory limit of 64.0 MiB leaves (--max-memory)\n",
    ),
    # The policy's network refused by its estimate: gasp generate --domain droneworld_scan
    # --width 70 --targets 3 --seed 1 -o scan70.pddl; GASP plan DOMAINS/droneworld_scan.pddl
    # scan70.pddl --search policy --max-memory 64M
    "network refused": (
        "memory-limit",
        "using models/droneworld_scan/model, the checkpoint shipped for the structure of "
        "domain `droneworld_scan`\n"
        "error: on top of the 0.031 GiB in use, evaluating the policy on a state of 4908 "
        "nodes and 19325 edges (its graph, batch and inference workspace, and the search's "
        "room to grow) needs about 0.0578 GiB, more than the memory limit of 0.0625 GiB "
        "allows (--max-memory)\n",
    ),
}

# An error that is no limit: GASP plan DOMAINS/droneworld_simple.pddl missing.pddl
MISSING_FILE = "error: missing.pddl: No such file or directory (os error 2)\n"

# A search stopped by the memory limit, with statistics: gasp generate --domain
# droneworld_scan --width 100 --targets 3 --seed 1 -o scan100.pddl; GASP plan
# DOMAINS/droneworld_scan.pddl scan100.pddl --search bfs --max-memory 64M
SEARCH_MEMORY_LOG = (
    "bfs: no plan found: memory limit reached; 261247 expanded, 755676 generated, 0 "
    "evaluated in 0.092 s\n"
)
SEARCH_MEMORY_STATS = json.dumps(
    {
        "domain": "droneworld_scan",
        "engine": "compiled",
        "engine_fallback": None,
        "evaluated": 0,
        "expanded": 261247,
        "generated": 755676,
        "gnn_evaluations": None,
        "gnn_s": None,
        "ground_s": 0.006491762,
        "model": None,
        "packing": None,
        "parse_s": 0.009003779,
        "peak_rss_mb": 32.25390625,
        "plan_length": None,
        "plan_length_found": None,
        "problem": "droneworld-scan-100x100-k3-s1",
        "search": "bfs",
        "search_s": 0.091869021,
        "shorten_s": 1.7e-07,
        "solved": False,
        "state_bytes": 8,
        "states": 262389,
        "status": "memory-limit",
        "wall_s": 0.107656228,
    },
    indent=2,
)

# The end of Fast Downward's logs (the lines before are the translator's, the plan's and the
# search's progress).
# FD --overall-time-limit 10s --overall-memory-limit 2048M --plan-file plan.txt --alias
# lama-first IPC/logistics00/domain.pddl IPC/logistics00/probLOGISTICS-4-0.pddl: exit 0
FD_SOLVED = """\
unload-truck obj11 tru1 apt1 (1)
[t=0.004123s, 10544 KB] Plan length: 21 step(s).
[t=0.004123s, 10544 KB] Plan cost: 21
[t=0.004123s, 10544 KB] Expanded 50 state(s).
[t=0.004123s, 10544 KB] Reopened 0 state(s).
[t=0.004123s, 10544 KB] Evaluated 51 state(s).
[t=0.004123s, 10544 KB] Evaluations: 102
[t=0.004123s, 10544 KB] Generated 358 state(s).
[t=0.004123s, 10544 KB] Dead ends: 0 state(s).
[t=0.004123s, 10544 KB] Number of registered states: 51
[t=0.004123s, 10544 KB] Int hash set load factor: 51/64 = 0.796875
[t=0.004123s, 10544 KB] Int hash set resizes: 6
[t=0.004123s, 10544 KB] Search time: 0.004123s
[t=0.004123s, 10544 KB] Total time: 0.004123s
Solution found.
Peak memory: 10544 KB
Remove intermediate file output.sas
search exit code: 0

INFO     Planner time: 0.08s
fd_run: wall-clock time 0.266703 s, peak resident memory 24916 KiB
"""
# FD --overall-time-limit 2s --overall-memory-limit 2048M --plan-file plan.txt
# IPC/blocks/domain.pddl IPC/blocks/probBLOCKS-9-2.pddl --search "astar(blind())": exit 23
FD_SEARCH_TIME = """\
[t=0.774348s, 43736 KB] f = 20, 852205 evaluated, 483662 expanded
Peak memory: 60124 KB
caught signal 24 -- exiting
Time limit has been reached.
Remove intermediate file output.sas
search exit code: 23

Driver aborting after search
INFO     Planner time: 1.08s
fd_run: wall-clock time 2.345268 s, peak resident memory 57144 KiB
"""
# The same with --overall-time-limit 20s --overall-memory-limit 100M: exit 22
FD_SEARCH_MEMORY = """\
[t=1.457701s, 69872 KB] f = 21, 1470997 evaluated, 852205 expanded
Failed to allocate memory.
Memory limit has been reached.
Remove intermediate file output.sas
search exit code: 22

Driver aborting after search
INFO     Planner time: 1.78s
fd_run: wall-clock time 3.703773 s, peak resident memory 73380 KiB
"""
# The translator out of time (SIGXCPU): FD --overall-time-limit 1s --overall-memory-limit
# 2048M --plan-file plan.txt --alias lama-first wide5.pddl wide5-p.pddl: exit 232
FD_TRANSLATE_TIME = """\
INFO     translator command line string: /tmp/labenv/bin/python -m fast_downward.translate \
../wide5.pddl ../wide5-p.pddl --sas-file output.sas
translate exit code: -24

Driver aborting after translate
INFO     Planner time: 0.01s
fd_run: wall-clock time 0.082815 s, peak resident memory 13660 KiB
"""
# A usage error: the logistics command with --search "astar(nosuch())": exit 33
FD_USAGE = """\
Usage error occurred.
Peak memory: 10412 KB
Remove intermediate file output.sas
search exit code: 33

Driver aborting after search
INFO     Planner time: 0.06s
fd_run: wall-clock time 0.194330 s, peak resident memory 24916 KiB
"""


def gasp_run(run_log, stats_json="", driver_log=""):
    props = Props(planner="gasp")
    props.update(exit_codes(driver_log))
    props.update(gasp_stats(stats_json))
    outcome(run_log, props)
    return props


def fd_run(run_log, exit_code, validate_exit_code=None):
    props = Props(planner=FAST_DOWNWARD, plan_exit_code=exit_code)
    if validate_exit_code is not None:
        props["validate_exit_code"] = validate_exit_code
    props.update(fast_downward_stats(run_log, exit_code))
    outcome(run_log, props)
    return props


class GaspLimits(unittest.TestCase):
    def test_every_limit_message_is_an_explained_limit(self):
        for case, (error, log) in GASP_LIMIT_LOGS.items():
            with self.subTest(case):
                self.assertEqual(gasp_limit(log), error)
                props = gasp_run(log)
                self.assertEqual(props["error"], error)
                self.assertEqual((props["solved"], props["coverage"]), (0, 0))
                self.assertNotIn("unexplained_errors", props)

    def test_another_error_without_statistics_is_unexplained(self):
        self.assertIsNone(gasp_limit(MISSING_FILE))
        props = gasp_run(MISSING_FILE)
        self.assertEqual(props["error"], "no-stats")
        self.assertEqual(props["unexplained_errors"], ["gasp plan wrote no stats.json"])

    def test_a_limit_named_in_the_statistics_is_their_status(self):
        driver_log = "2026-12-24 04:31:00,951 INFO     plan exit code: 1\n"
        props = gasp_run(SEARCH_MEMORY_LOG, SEARCH_MEMORY_STATS, driver_log)
        self.assertEqual(props["error"], "memory-limit")
        self.assertEqual(props["plan_exit_code"], 1)
        self.assertEqual(props["pddl_domain"], "droneworld_scan")
        self.assertEqual(props["peak_rss_mb"], 32.25390625)
        for unsolved in ("expanded", "wall_s", "plan_length", "valid"):
            self.assertNotIn(unsolved, props)
        self.assertNotIn("unexplained_errors", props)


class FastDownward(unittest.TestCase):
    def test_a_solved_run_has_gasps_properties(self):
        props = fd_run(FD_SOLVED, 0, validate_exit_code=0)
        expected = {
            "status": "solved",
            "error": "solved",
            "solved": 1,
            "valid": 1,
            "coverage": 1,
            "plan_length": 21,
            "plan_length_found": 21,
            "expanded": 50,
            "evaluated": 51,
            "generated": 358,
            "states": 51,
            "search_s": 0.004123,
            "wall_s": 0.266703,
            "peak_rss_mb": 24916 / 1024,
        }
        self.assertEqual({k: props[k] for k in expected}, expected)
        self.assertNotIn("unexplained_errors", props)

    def test_a_refused_plan_is_unexplained(self):
        props = fd_run(FD_SOLVED, 0, validate_exit_code=1)
        self.assertEqual((props["valid"], props["coverage"]), (0, 0))
        self.assertEqual(props["unexplained_errors"], ["gasp validate refused the plan"])

    def test_limits_are_explained(self):
        for log, code, error in [
            (FD_SEARCH_TIME, 23, "time-limit"),
            (FD_SEARCH_MEMORY, 22, "memory-limit"),
            (FD_TRANSLATE_TIME, 232, "time-limit"),
        ]:
            with self.subTest(code):
                props = fd_run(log, code)
                self.assertEqual((props["error"], props["coverage"]), (error, 0))
                self.assertIn("peak_rss_mb", props)
                self.assertNotIn("wall_s", props)
                self.assertNotIn("unexplained_errors", props)

    def test_another_exit_code_is_unexplained(self):
        props = fd_run(FD_USAGE, 33)
        self.assertEqual(props["error"], "exit-33")
        self.assertEqual(props["unexplained_errors"], ["Fast Downward ended with exit-33"])

    def test_a_run_without_an_exit_code_is_unexplained(self):
        props = fd_run("", None)
        self.assertEqual(props["error"], "no-exit-code")
        self.assertEqual(
            props["unexplained_errors"], ["Fast Downward ended with no-exit-code"]
        )


if __name__ == "__main__":
    unittest.main()
