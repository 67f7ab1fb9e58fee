"""Closed-loop Monte Carlo through the running system: ``./scripts/swarm sweep``.

    ./scripts/swarm sweep --scenario config/scenario2.yaml [MORE.yaml ...] --algorithms pso,vppso,fovppso \\
        --seeds 30 [--condition NAME:ARGS ...] [--jobs 2] [--first-seed 0] [--timeout SIM_S] [--rtf max|N] \\
        [--control-period S] [--agents-per-process K] [--safety-filter on|off] [--allow-infeasible] \\
        [--set NODE:NAME:=VALUE ...] [--shard I/N|env] [--resume] --out DIR
    ./scripts/swarm sweep --merge SHARD_DIR... --out DIR

Axes: the scenarios (one or more files), the conditions (``--condition NAME:ARGS``: run options
added to every run of it, checked against ``run``'s parser, e.g. ``filter-off:--safety-filter off``
or ``loss20:--set agent:loss_probability:=0.2``), the algorithms and the seeds. Every (scenario,
condition, algorithm, seed) is one lockstep ``swarm_bringup.launcher run`` (planner, agents, world,
replanning; the planner seed is the run's seed), ``--jobs`` at a time, each on its own
ROS_DOMAIN_ID (``--domain-base`` + job slot, printed), with ``--agents-per-process`` agent
nodes per process (default 25: scenario 2's 9 agents in one process fly it ~2.4x faster on 2 cores
than 9 processes; a lockstep run's outcome does not depend on the layout). Each run keeps its
folder ``DIR/runs/[<scenario>-][<condition>-]<algorithm>-seed<k>/`` (summary.json, logs; the
prefixes where the sweep has several scenarios or conditions). Per cell (scenario, condition) and
algorithm the sweep reports the
success rate (every UAV at its goal, no collision), collisions, the distributions of the minimum
separation and clearances, formation RMS error, flown length, replans and planning wall time
(from the planner's log), with the two-sided Wilcoxon rank-sum p of FO-VPPSO against every other
algorithm per metric; writes ``sweep.json``, ``sweep.md`` and one box plot per metric. A run that
did not produce a summary (crash, start-up failure, interrupt) is listed with its reason and left
out of the statistics, never dropped silently. A run whose plan the world refused (infeasible
UAVs without ``--allow-infeasible``: launcher exit 3, nothing flew) is its own outcome: counted per
algorithm as refused, out of the flight statistics. Per run the safety block of summary.json
gives the breaches of every limit and the safety filter's fallbacks (``--safety-filter off``: the
ablation). Rates carry 95 % Wilson intervals, medians percentile-bootstrap intervals, every p its Holm
correction over the table's comparisons and the Vargha-Delaney A12; the conditions are compared
with the first paired by seed (signed rank; swarm_analysis.sweep_report).

Shards: ``--shard I/N`` (or ``--shard env``: Slurm array or Kubernetes Indexed Job variables) runs
every N-th run of the sweep's order from the I-th into its own --out, on ROS_DOMAIN_IDs shifted by
I x jobs (shares on one host do not meet); ``--merge DIR... --out DIR`` joins the shares' sweep.json
into the report of one sweep, refusing shares of other settings, another commit, or a share missing
or twice (docs/sweeps-at-scale.md has the Slurm and Kubernetes recipes).

Ctrl-C stops the runs in flight (they are listed as interrupted) and writes the reports of the
finished ones; exit 130. Bad arguments: exit 2.
A finished run also writes ``run.json`` (its launcher settings, domain id, exit code, git state);
``--resume`` reads such runs back instead of running them again when their settings are the
same, so a long sweep can be run in several sittings into one DIR (the reports then cover all).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from queue import Queue
from typing import Any

from tqdm import tqdm

from swarm_analysis.provenance import code_state
from swarm_analysis.sweep_report import METRICS, analysed, scenario_labels, write_reports
from swarm_analysis.sweep_shards import MAX_DOMAIN_ID, domain_ids, merge, shard_argument, shard_from_environment
from swarm_bringup.cli_args import non_negative_int, positive_float, positive_int, speed_factor
from swarm_planner.mission import PLANNERS
from world_sim.scenario import ScenarioError, load_scenario

AGENTS_PER_PROCESS = 25  # scenario 2 alone on 2 cores: 12.2x with its 9 agents in one process, 5.0x with 9
EXIT_REFUSED = 3  # swarm_bringup.launcher: the world refused the plan
PLAN_LINE = re.compile(r"\]: plan \d+ \(.*?\): .*?, ([0-9.]+) s wall")


CONDITION = re.compile(r"^[a-z0-9][a-z0-9_-]*$")


@dataclass(frozen=True)
class RunJob:
    """One run: its planner and seed, the scenario (its label) and the condition (its name; "" for the one
    default condition)."""

    algorithm: str
    seed: int
    scenario: str = ""
    condition: str = ""

    @property
    def name(self) -> str:
        """Its folder: <algorithm>-seed<k>, prefixed by the scenario and the condition where the sweep has several."""
        prefix = [part for part in (self.scenario, self.condition) if part]
        return "-".join([*prefix, f"{self.algorithm}-seed{self.seed}"])


def _algorithms(text: str) -> list[str]:
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in PLANNERS]
    if not names or unknown or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"expected distinct names out of {', '.join(PLANNERS)}, got {text!r}")
    return names


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="swarm sweep", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, nargs="+", help="scenario YAML file(s): each a cell of the sweep "
                        "(required unless --merge)")
    parser.add_argument("--condition", type=_condition, action="append", default=[], metavar="NAME:ARGS",
                        help="a condition: run options added to every run of it (e.g. 'filter-off:--safety-filter off',"
                             " 'loss20:--set agent:loss_probability:=0.2'); repeatable, each a cell; the first is the "
                             "reference of the paired comparison (default: one condition, the runs as given)")
    parser.add_argument("--algorithms", type=_algorithms, default=["pso", "vppso", "fovppso"],
                        help="comma-separated planners (default pso,vppso,fovppso)")
    parser.add_argument("--seeds", type=positive_int, help="runs per algorithm (required unless --merge)")
    parser.add_argument("--first-seed", type=non_negative_int, default=0, help="seed of the first run (default 0)")
    parser.add_argument("--jobs", type=positive_int, default=1, help="runs at a time (default 1)")
    parser.add_argument("--domain-base", type=non_negative_int, default=80,
                        help="ROS_DOMAIN_ID of job slot 0; slot j uses base + j (default 80)")
    parser.add_argument("--timeout", type=positive_float, default=None, help="simulated s per run (launcher default)")
    parser.add_argument("--rtf", type=speed_factor, default=None, metavar="N|max", help="speed cap (default max)")
    parser.add_argument("--control-period", type=positive_float, default=None, help="lockstep control period, s")
    parser.add_argument("--agents-per-process", type=positive_int, default=AGENTS_PER_PROCESS, metavar="K",
                        help=f"agent nodes per process (default {AGENTS_PER_PROCESS})")
    parser.add_argument("--safety-filter", choices=("on", "off"), default=None,
                        help="the agents' safety filter (as for run; default: run's, on)")
    parser.add_argument("--allow-infeasible", action="store_true",
                        help="fly plans with infeasible UAVs (as for run); default: such a run is refused")
    parser.add_argument("--set", action="append", default=[], metavar="NODE:NAME:=VALUE",
                        help="extra ROS parameter for every run (as for run)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--shard", type=shard_argument, default=None, metavar="I/N|env",
                        help="run only share I (0..N-1) of the runs, every N-th in the sweep's order; 'env': I and N "
                             "from SLURM_ARRAY_TASK_ID (- SLURM_ARRAY_TASK_MIN) and SLURM_ARRAY_TASK_COUNT, or "
                             "Kubernetes' JOB_COMPLETION_INDEX and SWARM_SHARD_COUNT")
    parser.add_argument("--merge", type=Path, nargs="+", default=None, metavar="DIR",
                        help="join the sweep.json of these shard folders (same settings and commit, every share "
                             "once) into --out, as one sweep; runs nothing")
    parser.add_argument("--resume", action="store_true",
                        help="read back the runs DIR already holds, finished with the same settings, instead of "
                             "running them again (a long sweep in several sittings)")
    args = parser.parse_args(argv)
    if args.merge is None:
        check_args(parser, args)
    return args


def check_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """The checks across options (parser.error: exit 2 with a message)."""
    for flag in ("scenario", "seeds"):
        if getattr(args, flag) is None:
            parser.error(f"--{flag} is required (unless --merge)")
    if args.domain_base + args.jobs - 1 > MAX_DOMAIN_ID:
        parser.error(f"--domain-base {args.domain_base} + --jobs {args.jobs} exceeds ROS_DOMAIN_ID {MAX_DOMAIN_ID}")
    if args.shard == "env":
        try:
            args.shard = shard_from_environment(os.environ)
        except ValueError as error:
            parser.error(f"--shard env: {error}")
    try:
        for scenario in args.scenario:
            load_scenario(scenario)
    except ScenarioError as error:
        parser.error(str(error))
    labels = scenario_labels(args.scenario)
    if len(set(labels)) != len(labels):
        parser.error(f"--scenario: the files must have distinct names, got {', '.join(labels)}")
    names = [name for name, _ in args.condition]
    if len(set(names)) != len(names):
        parser.error(f"--condition: the names must be distinct, got {', '.join(names)}")


def _condition(text: str) -> tuple[str, list[str]]:
    """NAME:ARGS, the run options checked against ``run``'s own parser."""
    from swarm_bringup.run_options import add_run_arguments

    name, _, options = text.partition(":")
    if not CONDITION.match(name):
        raise argparse.ArgumentTypeError(f"expected NAME:ARGS with NAME of a-z, 0-9, '-', '_', got {text!r}")
    words = shlex.split(options)
    run_parser = argparse.ArgumentParser(prog="run", add_help=False, exit_on_error=False)
    add_run_arguments(run_parser)
    try:
        _, unknown = run_parser.parse_known_args(words)
    except argparse.ArgumentError as error:
        raise argparse.ArgumentTypeError(f"condition {name}: {error}") from None
    if unknown:
        raise argparse.ArgumentTypeError(f"condition {name}: not options of run: {' '.join(unknown)}")
    return name, words


def sweep_jobs(args: argparse.Namespace) -> list[RunJob]:
    """The runs of this sweep (or of its share): seed by seed, so that a stopped sweep stays balanced;
    share I of N takes every N-th from the I-th."""
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    scenarios = scenario_labels(args.scenario) if len(args.scenario) > 1 else [""]
    conditions = [name for name, _ in args.condition] or [""]
    jobs = [RunJob(a, seed, scenario, condition) for seed in seeds for scenario in scenarios
            for condition in conditions for a in args.algorithms]
    return jobs if args.shard is None else jobs[args.shard[0]::args.shard[1]]


def sweep_settings(args: argparse.Namespace) -> dict[str, Any]:
    """What makes two shares parts of the same sweep (their runs' launcher settings but the algorithm and seed)."""
    launcher = run_settings(RunJob("ALGORITHM", -1), args)
    return {"scenarios": [str(s) for s in args.scenario], "conditions": [[n, w] for n, w in args.condition],
            "algorithms": args.algorithms, "seeds": args.seeds, "first_seed": args.first_seed, "launcher": launcher}


def launcher_command(job: RunJob, args: argparse.Namespace, out: Path) -> list[str]:
    scenario = args.scenario[scenario_labels(args.scenario).index(job.scenario)] if job.scenario else args.scenario[0]
    command = [sys.executable, "-m", "swarm_bringup.launcher", "run", str(scenario), "--algorithm",
               job.algorithm, "--seed", str(job.seed), "--agents-per-process", str(args.agents_per_process),
               "--out", str(out)]
    for flag, value in (("--timeout", args.timeout), ("--control-period", args.control_period)):
        if value is not None:
            command += [flag, f"{value:g}"]
    if args.rtf is not None:
        command += ["--rtf", "max" if args.rtf == 0 else f"{args.rtf:g}"]
    if args.safety_filter is not None:
        command += ["--safety-filter", args.safety_filter]
    if args.allow_infeasible:
        command.append("--allow-infeasible")
    for setting in args.set:
        command += ["--set", setting]
    return command + dict(args.condition).get(job.condition, [])


def planning_wall_time(planner_log: Path) -> float | None:
    """Sum of the planner's wall times over the run's plans (its log lines), or None."""
    try:
        times = [float(m.group(1)) for m in PLAN_LINE.finditer(planner_log.read_text(errors="replace"))]
    except OSError:
        return None
    return float(sum(times)) if times else None


def run_settings(job: RunJob, args: argparse.Namespace) -> list[str]:
    """What makes a run the same run: its launcher arguments without the interpreter and the output folder."""
    return launcher_command(job, args, Path("DIR"))[1:]


def run_one(job: RunJob, args: argparse.Namespace, domains: Queue, stop: threading.Event) -> dict[str, Any]:
    """One run on a free domain id (or, with --resume, the same run found finished); its record
    (metrics, or the reason it failed)."""
    out = args.out / "runs" / job.name
    record: dict[str, Any] = {"algorithm": job.algorithm, "seed": job.seed, "folder": str(out),
                              "scenario": job.scenario or scenario_labels(args.scenario)[0],
                              "condition": job.condition or "as given"}
    finished = out / "run.json"
    if args.resume and finished.is_file() and (out / "summary.json").is_file():
        earlier = json.loads(finished.read_text())
        if earlier.get("settings") == run_settings(job, args):
            return _with_metrics(record | {"domain_id": earlier["domain_id"], "exit_code": earlier["exit_code"],
                                           "resumed": True}, out)
    if stop.is_set():
        return record | {"failed": "not started (interrupted)"}
    out.mkdir(parents=True, exist_ok=True)
    for stale in (out / "summary.json", finished):
        stale.unlink(missing_ok=True)
    domain = domains.get()
    try:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
        with (out / "launcher.log").open("w") as log:
            process = subprocess.Popen(launcher_command(job, args, out), stdout=log, stderr=subprocess.STDOUT,
                                       stdin=subprocess.DEVNULL, env=env, start_new_session=True)
            while process.poll() is None:
                if stop.wait(0.5) and process.poll() is None:
                    process.send_signal(signal.SIGINT)
                    process.wait()
        record |= {"domain_id": domain, "exit_code": process.returncode}
    finally:
        domains.put(domain)
    if stop.is_set() or process.returncode == 130:
        return record | {"failed": "interrupted"}
    if process.returncode == EXIT_REFUSED:
        return record | {"refused": True}
    if process.returncode not in (0, 1) or not (out / "summary.json").exists():
        tail = (out / "launcher.log").read_text(errors="replace").splitlines()[-5:]
        return record | {"failed": f"launcher exit {process.returncode}: " + " | ".join(tail)}
    finished.write_text(json.dumps({"settings": run_settings(job, args), "domain_id": domain,
                                    "exit_code": process.returncode, "code": code_state()}, indent=2) + "\n")
    return _with_metrics(record, out)


def _with_metrics(record: dict[str, Any], out: Path) -> dict[str, Any]:
    """The record with the finished run's metrics (its summary.json and planner log)."""
    summary = json.loads((out / "summary.json").read_text())
    collisions = sum(bool(c) for c in summary.get("collided", {}).values())
    safety = summary.get("safety", {})
    breaches = sum(limit.get("breaches", 0) for name, limit in safety.items() if name != "filter")
    return record | {
        "limit_breaches": breaches if safety else None,
        "filter_fallbacks": safety.get("filter", {}).get("fallbacks") if safety else None,
        "success": bool(summary.get("all_goals_reached")) and collisions == 0,
        "collisions": collisions, "stop_reason": summary.get("stop_reason"),
        "planning_wall_s": planning_wall_time(out / "logs" / "planner.log"),
        "real_time_factor": summary.get("real_time_factor"),
        **{key: summary.get(key) for key in METRICS if key in summary},
    }


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.merge is not None:
        return merge(args)
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = sweep_jobs(args)
    domains: Queue = Queue()
    for domain in domain_ids(args):
        domains.put(domain)
    share = "" if args.shard is None else f" (share {args.shard[0]} of {args.shard[1]})"
    cells = f"{len(args.scenario)} scenarios x {max(len(args.condition), 1)} conditions x " \
        if len(jobs) and (len(args.scenario) > 1 or args.condition) else ""
    print(f"swarm sweep: {len(jobs)} runs{share} of {', '.join(map(str, args.scenario))} ({cells}"
          f"{', '.join(args.algorithms)} x {args.seeds} seeds), {args.jobs} at a time on ROS_DOMAIN_ID "
          f"{', '.join(map(str, domain_ids(args)))}",
          file=sys.stderr, flush=True)
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    began = time.monotonic()
    records: list[dict[str, Any]] = []
    try:
        with ThreadPoolExecutor(max_workers=args.jobs) as pool, tqdm(total=len(jobs), desc="sweep", unit="run") as bar:
            futures = [pool.submit(run_one, job, args, domains, stop) for job in jobs]
            for future in as_completed(futures):
                record = future.result()
                records.append(record)
                bar.update()
                if "failed" in record:
                    tqdm.write(f"  {record['algorithm']} seed {record['seed']}: {record['failed']}", file=sys.stderr)
    finally:
        signal.signal(signal.SIGINT, previous)
    report = analysed({"algorithms": args.algorithms, "seeds": args.seeds, "first_seed": args.first_seed,
                       "settings": sweep_settings(args), "code": code_state(),
                       "shard": list(args.shard) if args.shard else None, "jobs": args.jobs,
                       "interrupted": stop.is_set(), "wall_time_s": time.monotonic() - began, "runs": records})
    figures = write_reports(report, args.out)
    resumed = sum(bool(r.get("resumed")) for r in records)
    print(f"swarm sweep: {len(records)} runs ({resumed} read back) in {report['wall_time_s']:.0f} s; "
          f"wrote {args.out / 'sweep.json'}, {args.out / 'sweep.md'} and {len(figures)} box plots")
    return 130 if stop.is_set() else 0


if __name__ == "__main__":
    sys.exit(main())
