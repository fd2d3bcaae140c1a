#! /usr/bin/env python3
"""Downward Lab experiment: `gasp plan` with every search over a benchmark suite.

A run per (problem, search): `gasp plan --stats-json` under gasp's own --time-limit and
--max-memory, then `gasp validate` of its plan; gasp_parser.py reads both into Lab's
properties, and the report step writes an AbsoluteReport (HTML). The suite is the config
below: droneworld problems that the `generate` step makes with `gasp generate`, and
problems of the IPC corpus. The learned searches (policy, gbfs-gnn) use the checkpoints
compiled into gasp, so they run on the droneworld problems only.

    python benches/lab/gasp_exp.py --all    # compile generate build start parse fetch report...
    python benches/lab/gasp_exp.py --env tetralith compile generate build
    python benches/lab/gasp_exp.py --env tetralith start parse fetch report

`python` is one with Lab installed (`pip install lab`). The experiment is written to
benches/lab/data/gasp_exp (gitignored), the results to
benches/lab/data/gasp_exp-eval/gasp_exp.html. See README.md.
"""

import os
import re
import subprocess
from pathlib import Path

from downward.reports.absolute import AbsoluteReport
from lab.environments import (
    ArrheniusEnvironment,
    BaselSlurmEnvironment,
    LocalEnvironment,
    SlurmEnvironment,
    TetralithEnvironment,
)
from lab.experiment import ARGPARSER, Experiment
from lab.reports import Attribute, arithmetic_mean, geometric_mean

from gasp_parser import PLAN, STATS, make_parser

REPO = Path(__file__).resolve().parents[2]
GASP = REPO / "target" / "release" / "gasp"
CORPUS = Path(
    os.environ.get("GASP_PDDL_CORPUS", REPO.parent / "shared" / "pddl" / "ipc")
)

SEARCHES = ["bfs", "astar-hmax", "gbfs-hadd", "gbfs-ff", "policy", "gbfs-gnn"]
LEARNED = {"policy", "gbfs-gnn"}
CLASSICAL = [s for s in SEARCHES if s not in LEARNED]
# (domain, width, targets, seeds); targets only for droneworld_scan.
DRONE = [
    ("droneworld_simple", 25, None, [1, 2]),
    ("droneworld_scan", 15, 2, [1, 2]),
]
# Problems of the IPC corpus, relative to CORPUS; each directory has a domain.pddl.
IPC = ["blocks/probBLOCKS-9-2.pddl", "logistics00/probLOGISTICS-4-0.pddl"]
TIME_LIMIT = 10  # seconds, gasp plan --time-limit
MEMORY_LIMIT = 2048  # MiB, gasp plan --max-memory
# Lab's own limits, a backstop above gasp's: CPU seconds and address space (MiB).
LAB_TIME_LIMIT = TIME_LIMIT + 30
LAB_MEMORY_LIMIT = 2 * MEMORY_LIMIT + 2048


class SlurmCluster(SlurmEnvironment):
    """Another Slurm cluster: set these for it (see lab.environments.SlurmEnvironment)."""

    DEFAULT_PARTITION = "normal"
    DEFAULT_QOS = "normal"
    DEFAULT_MEMORY_PER_CPU = f"{LAB_MEMORY_LIMIT // 1024 + 1}G"
    DEFAULT_TIME_LIMIT_PER_TASK = "24:00:00"
    MAX_TASKS = 1000


ENVIRONMENTS = {
    "local": LocalEnvironment,
    "slurm": SlurmCluster,
    "tetralith": TetralithEnvironment,
    "basel": BaselSlurmEnvironment,
    "arrhenius": ArrheniusEnvironment,
}
ARGPARSER.add_argument(
    "--env",
    choices=ENVIRONMENTS,
    default="local",
    help="where the runs go: this machine (default) or a Slurm cluster",
)
ARGPARSER.add_argument(
    "--processes",
    type=int,
    help="parallel runs of the local environment (default: #CPUs)",
)
ARGS = ARGPARSER.parse_args()
if ARGS.env == "local":
    ENV = LocalEnvironment(processes=ARGS.processes)
else:
    ENV = ENVIRONMENTS[ARGS.env]()

ATTRIBUTES = [
    Attribute("coverage", absolute=True, min_wins=False),
    Attribute("valid", absolute=True, min_wins=False),
    "error",
    Attribute("expanded", function=geometric_mean),
    Attribute("generated", function=geometric_mean),
    Attribute("evaluated", function=geometric_mean),
    Attribute("plan_length", function=arithmetic_mean),
    Attribute("plan_length_found", function=arithmetic_mean),
    Attribute("gnn_evaluations", absolute=True, function=geometric_mean),
    Attribute("parse_s", function=geometric_mean, digits=4),
    Attribute("ground_s", function=geometric_mean, digits=4),
    Attribute("search_s", function=geometric_mean, digits=4),
    Attribute("shorten_s", function=geometric_mean, digits=4),
    Attribute("gnn_s", absolute=True, function=geometric_mean, digits=4),
    Attribute("wall_s", function=geometric_mean, digits=4),
    Attribute("peak_rss_mb", function=geometric_mean, digits=1),
    "engine",
]


class GaspReport(AbsoluteReport):
    INFO_ATTRIBUTES = ["time_limit", "memory_limit"]
    ERROR_ATTRIBUTES = [
        "domain",
        "problem",
        "algorithm",
        "unexplained_errors",
        "error",
        "node",
    ]


# gasp's messages go to run.log: Lab takes any output on run.err for an unexplained error.
TO_LOG = ["sh", "-c", 'exec "$@" 2>&1', "gasp"]
IF_PLAN = ["sh", "-c", f'[ -e {PLAN} ] || exit 0; exec "$@" 2>&1', "gasp"]

exp = Experiment(environment=ENV)
PROBLEMS = Path(exp.path + "-problems")


def drone_problems():
    for domain, width, targets, seeds in DRONE:
        for seed in seeds:
            name = f"w{width}" + (f"-t{targets}" if targets else "") + f"-s{seed}.pddl"
            yield domain, PROBLEMS / domain / name, width, targets, seed


def generate():
    for domain, path, width, targets, seed in drone_problems():
        path.parent.mkdir(parents=True, exist_ok=True)
        cmd = [GASP, "generate", "--domain", domain]
        cmd += ["--width", str(width), "--seed", str(seed)]
        if targets:
            cmd += ["--targets", str(targets)]
        subprocess.run(cmd + ["-o", path], check=True)


def add_runs(domain, domain_alias, problem, searches, **props):
    for search in searches:
        run = exp.add_run()
        run.add_resource("problem", problem)
        plan = (
            f"{{gasp}} plan {{{domain_alias}}} {{problem}} --search {search} -o {PLAN}"
            f" --stats-json {STATS} --time-limit {TIME_LIMIT} --max-memory {MEMORY_LIMIT}"
        )
        validate = f"{{gasp}} validate {{{domain_alias}}} {{problem}} {PLAN}"
        limits = {"time_limit": LAB_TIME_LIMIT, "memory_limit": LAB_MEMORY_LIMIT}
        run.add_command("plan", TO_LOG + plan.split(), **limits)
        run.add_command("validate", IF_PLAN + validate.split(), **limits)
        run.set_property("domain", domain)
        run.set_property("problem", problem.name)
        run.set_property("algorithm", search)
        run.set_property("time_limit", TIME_LIMIT)
        run.set_property("memory_limit", MEMORY_LIMIT)
        for key, value in props.items():
            run.set_property(key, value)
        run.set_property("id", [search, domain, problem.name])


exp.add_resource("gasp", GASP)
for domain in sorted({d for d, *_ in DRONE}):
    exp.add_resource(
        f"domain_{domain}",
        REPO / "domains" / f"{domain}.pddl",
        f"domains/{domain}.pddl",
    )
    exp.add_resource("", REPO / "domains" / f"{domain}.toml", f"domains/{domain}.toml")
for domain, path, width, targets, seed in drone_problems():
    extra = {"targets": targets} if targets else {}
    add_runs(
        domain, f"domain_{domain}", path, SEARCHES, width=width, seed=seed, **extra
    )
for rel in IPC:
    problem = CORPUS / rel
    domain = problem.parent.name
    domain_alias = "ipc_" + re.sub(r"\W", "_", domain)
    if domain_alias not in exp.env_vars_relative:
        exp.add_resource(
            domain_alias, problem.parent / "domain.pddl", f"ipc/{domain}/domain.pddl"
        )
    add_runs(domain, domain_alias, problem, CLASSICAL)

exp.add_parser(make_parser())

exp.add_step("compile", subprocess.call, ["cargo", "build", "--release"], cwd=REPO)
exp.add_step("generate", generate)
exp.add_step("build", exp.build)
exp.add_step("start", exp.start_runs)
exp.add_step("parse", exp.parse)
exp.add_fetcher(name="fetch", merge=False)
exp.add_report(
    GaspReport(attributes=ATTRIBUTES, filter_algorithm=SEARCHES),
    name="report",
    outfile=f"{exp.name}.html",
)
exp.add_report(
    GaspReport(
        attributes=[a for a in ATTRIBUTES if not str(a).startswith("gnn_")],
        filter_algorithm=CLASSICAL,
    ),
    name="report-classical",
    outfile=f"{exp.name}-classical.html",
)

exp.run_steps()
