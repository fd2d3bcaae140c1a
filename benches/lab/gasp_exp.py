#! /usr/bin/env python3
"""Downward Lab experiment: `gasp plan` with every search, and Fast Downward's lama-first
and blind A*, over a benchmark suite.

A run per (problem, algorithm): `gasp plan --stats-json` under gasp's own --time-limit and
--max-memory, or Fast Downward under its --overall-time-limit and --overall-memory-limit
of the same values (through fd_run.py), then `gasp validate` of the plan; gasp_parser.py
reads both into Lab's properties, and the report step writes an AbsoluteReport (HTML). The
suite is the config below: droneworld problems that the `generate` step makes with `gasp
generate`, and problems of the IPC corpus. The learned searches (policy, gbfs-gnn) use the
checkpoints compiled into gasp, so they run on the droneworld problems only. Fast Downward
is $GASP_FAST_DOWNWARD, else the up-fast-downward package of this Python; without it the
experiment runs gasp alone.

gasp is not built here: run `cargo build --release` first.

    python benches/lab/gasp_exp.py --all    # generate build start parse fetch report...
    python benches/lab/gasp_exp.py --env tetralith generate build
    python benches/lab/gasp_exp.py --env tetralith start parse fetch report

`python` is one with Lab installed (`pip install lab==8.10 up-fast-downward`). The
experiment is written to benches/lab/data/gasp_exp (gitignored), the results to
benches/lab/data/gasp_exp-eval/gasp_exp.html. See README.md.
"""

import importlib.util
import logging
import math
import os
import re
import subprocess
import sys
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

from gasp_parser import FAST_DOWNWARD, PLAN, STATS, make_parser

REPO = Path(__file__).resolve().parents[2]
GASP = REPO / "target" / "release" / "gasp"
FD_RUN = Path(__file__).resolve().parent / "fd_run.py"
CORPUS = Path(
    os.environ.get("GASP_PDDL_CORPUS", REPO.parent / "shared" / "pddl" / "ipc")
)

SEARCHES = ["bfs", "astar-hmax", "gbfs-hadd", "gbfs-ff", "policy", "gbfs-gnn"]
LEARNED = {"policy", "gbfs-gnn"}
CLASSICAL = [s for s in SEARCHES if s not in LEARNED]
# Fast Downward's configurations: name -> (driver arguments before the domain and problem,
# arguments after them).
FD_CONFIGS = {
    "fd-lama-first": (["--alias", "lama-first"], []),
    "fd-blind": ([], ["--search", "astar(blind())"]),
}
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
# What a Slurm task must reserve (MiB): Lab's memory limit of a run, plus room for Lab's
# driver and the shell around each command. A task reserves memory per CPU times its CPUs.
SLURM_MEMORY = LAB_MEMORY_LIMIT + 1024


class SlurmCluster(SlurmEnvironment):
    """Another Slurm cluster: set these for it (see lab.environments.SlurmEnvironment);
    DEFAULT_MEMORY_PER_CPU is the memory of one core of its nodes."""

    DEFAULT_PARTITION = "normal"
    DEFAULT_QOS = "normal"
    DEFAULT_MEMORY_PER_CPU = "4G"
    DEFAULT_TIME_LIMIT_PER_TASK = "24:00:00"
    MAX_TASKS = 1000


def mebibytes(size):
    """A Slurm memory size ("3872M", "9G") in MiB."""
    match = re.fullmatch(r"(\d+(?:\.\d+)?)([KMGT])", size)
    if match is None:
        sys.exit(f"gasp_exp.py: memory per CPU {size!r} is not a number and K, M, G or T")
    units = {"K": 1 / 1024, "M": 1, "G": 1024, "T": 1 << 20}
    return float(match.group(1)) * units[match.group(2)]


def slurm_environment(cls):
    """`cls` with its memory per CPU (the cluster's per core, Lab's default for it) and as
    many CPUs per task as reserve SLURM_MEMORY."""
    per_cpu = mebibytes(cls.DEFAULT_MEMORY_PER_CPU)
    return cls(cpus_per_task=math.ceil(SLURM_MEMORY / per_cpu))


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
    ENV = slurm_environment(ENVIRONMENTS[ARGS.env])


def find_fast_downward():
    """Fast Downward's driver: $GASP_FAST_DOWNWARD (refused if it is not a file), else
    the fast-downward.py of the up-fast-downward package of this Python, else None."""
    given = os.environ.get("GASP_FAST_DOWNWARD")
    if given:
        if not Path(given).is_file():
            sys.exit(
                f"gasp_exp.py: GASP_FAST_DOWNWARD={given} is not a file: point it at Fast "
                "Downward's fast-downward.py or a driver executable, or unset it"
            )
        return Path(given).resolve()
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is not None and spec.origin is not None:
        driver = Path(spec.origin).parent / "downward" / "fast-downward.py"
        if driver.is_file():
            return driver
    return None


FAST_DOWNWARD_DRIVER = find_fast_downward()
if FAST_DOWNWARD_DRIVER is None:
    logging.warning(
        "Fast Downward not found ($GASP_FAST_DOWNWARD is not set and %s has no "
        "up-fast-downward package): the experiment runs GASP's algorithms only",
        sys.executable,
    )
    FD_ALGORITHMS = []
else:
    FD_ALGORITHMS = list(FD_CONFIGS)

# gasp's phases (parse_s, ground_s, shorten_s) and the network's effort (gnn_*) are
# absolute, over every run that has them: Fast Downward's runs have none, and Lab compares
# the other attributes over the problems where every algorithm has a value.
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
    Attribute("parse_s", absolute=True, function=geometric_mean, digits=4),
    Attribute("ground_s", absolute=True, function=geometric_mean, digits=4),
    Attribute("search_s", function=geometric_mean, digits=4),
    Attribute("shorten_s", absolute=True, function=geometric_mean, digits=4),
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


def require_gasp():
    if not GASP.is_file():
        sys.exit(
            f"gasp_exp.py: {GASP} does not exist: build it with `cargo build --release`"
        )


def build():
    require_gasp()
    exp.build()


def generate():
    require_gasp()
    for domain, path, width, targets, seed in drone_problems():
        path.parent.mkdir(parents=True, exist_ok=True)
        cmd = [GASP, "generate", "--domain", domain]
        cmd += ["--width", str(width), "--seed", str(seed)]
        if targets:
            cmd += ["--targets", str(targets)]
        subprocess.run(cmd + ["-o", path], check=True)


def plan_command(algorithm, domain_alias):
    """The `plan` command of a run: gasp plan, or Fast Downward through fd_run.py."""
    if algorithm in FD_CONFIGS:
        before, after = FD_CONFIGS[algorithm]
        return (
            [sys.executable, "{fd_run}", str(FAST_DOWNWARD_DRIVER)]
            + ["--overall-time-limit", f"{TIME_LIMIT}s"]
            + ["--overall-memory-limit", f"{MEMORY_LIMIT}M", "--plan-file", PLAN]
            + before
            + [f"{{{domain_alias}}}", "{problem}"]
            + after
        )
    return (
        f"{{gasp}} plan {{{domain_alias}}} {{problem}} --search {algorithm} -o {PLAN}"
        f" --stats-json {STATS} --time-limit {TIME_LIMIT} --max-memory {MEMORY_LIMIT}"
    ).split()


def add_runs(domain, domain_alias, problem, algorithms, **props):
    for algorithm in algorithms:
        run = exp.add_run()
        run.add_resource("problem", problem)
        validate = f"{{gasp}} validate {{{domain_alias}}} {{problem}} {PLAN}"
        limits = {"time_limit": LAB_TIME_LIMIT, "memory_limit": LAB_MEMORY_LIMIT}
        run.add_command("plan", TO_LOG + plan_command(algorithm, domain_alias), **limits)
        run.add_command("validate", IF_PLAN + validate.split(), **limits)
        run.set_property("domain", domain)
        run.set_property("problem", problem.name)
        run.set_property("algorithm", algorithm)
        run.set_property("planner", FAST_DOWNWARD if algorithm in FD_CONFIGS else "gasp")
        run.set_property("time_limit", TIME_LIMIT)
        run.set_property("memory_limit", MEMORY_LIMIT)
        for key, value in props.items():
            run.set_property(key, value)
        run.set_property("id", [algorithm, domain, problem.name])


exp.add_resource("gasp", GASP)
if FAST_DOWNWARD_DRIVER is not None:
    exp.add_resource("fd_run", FD_RUN)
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
        domain,
        f"domain_{domain}",
        path,
        SEARCHES + FD_ALGORITHMS,
        width=width,
        seed=seed,
        **extra,
    )
for rel in IPC:
    problem = CORPUS / rel
    domain = problem.parent.name
    domain_alias = "ipc_" + re.sub(r"\W", "_", domain)
    if domain_alias not in exp.env_vars_relative:
        exp.add_resource(
            domain_alias, problem.parent / "domain.pddl", f"ipc/{domain}/domain.pddl"
        )
    add_runs(domain, domain_alias, problem, CLASSICAL + FD_ALGORITHMS)

exp.add_parser(make_parser())
exp.add_step("generate", generate)
exp.add_step("build", build)
exp.add_step("start", exp.start_runs)
exp.add_step("parse", exp.parse)
exp.add_fetcher(name="fetch", merge=False)
exp.add_report(
    GaspReport(attributes=ATTRIBUTES, filter_algorithm=SEARCHES + list(FD_CONFIGS)),
    name="report",
    outfile=f"{exp.name}.html",
)
exp.add_report(
    GaspReport(
        attributes=[a for a in ATTRIBUTES if not str(a).startswith("gnn_")],
        filter_algorithm=CLASSICAL + list(FD_CONFIGS),
    ),
    name="report-classical",
    outfile=f"{exp.name}-classical.html",
)

exp.run_steps()
