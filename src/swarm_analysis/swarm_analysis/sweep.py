"""Closed-loop Monte Carlo through the running system: ``./scripts/swarm sweep``.

    ./scripts/swarm sweep --scenario config/scenario2.yaml --algorithms pso,vppso,fovppso --seeds 30 \\
        [--jobs 2] [--first-seed 0] [--timeout SIM_S] [--rtf max|N] [--control-period S] \\
        [--agents-per-process K] [--safety-filter on|off] [--allow-infeasible] [--set NODE:NAME:=VALUE ...] \
        [--shard I/N|env] [--resume] --out DIR
    ./scripts/swarm sweep --merge SHARD_DIR... --out DIR

Every (algorithm, seed) is one lockstep ``swarm_bringup.launcher run`` (planner, agents, world,
replanning; the planner seed is the run's seed), ``--jobs`` at a time, each on its own
ROS_DOMAIN_ID (``--domain-base`` + job slot, printed), with ``--agents-per-process`` agent
nodes per process (default 25: scenario 2's 9 agents in one process fly it ~2.4x faster on 2 cores
than 9 processes; a lockstep run's outcome does not depend on the layout). Each run keeps its
folder ``DIR/runs/<algorithm>-seed<k>/`` (summary.json, logs). Per algorithm the sweep reports the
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
correction over the table's comparisons and the Vargha-Delaney A12 (swarm_analysis.statistics).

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
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from queue import Queue
from typing import Any

import numpy as np
from tqdm import tqdm

from swarm_analysis.provenance import code_state
from swarm_analysis.statistics import a12, holm, median_interval, ranksum_p, statistics, wilson_interval
from swarm_bringup.cli_args import non_negative_int, positive_float, positive_int, speed_factor
from swarm_planner.mission import PLANNERS
from world_sim.scenario import ScenarioError, load_scenario

REFERENCE = "fovppso"
AGENTS_PER_PROCESS = 25  # scenario 2 alone on 2 cores: 12.2x with its 9 agents in one process, 5.0x with 9
MAX_DOMAIN_ID = 101  # the highest ROS_DOMAIN_ID that is safe on Linux (ephemeral port range)
# metric: (summary key or derived name, label, unit); all compared with the rank-sum test
METRICS = {
    "min_uav_separation_m": ("min UAV separation", "m"),
    "min_terrain_clearance_m": ("min terrain clearance", "m"),
    "min_obstacle_clearance_m": ("min obstacle clearance", "m"),
    "formation_rms_error_m": ("formation RMS error", "m"),
    "total_flown_length_km": ("flown length", "km"),
    "replans": ("replans", ""),
    "collisions": ("collided UAVs", ""),
    "planning_wall_s": ("planning wall time", "s"),
    "limit_breaches": ("breaches of a safety limit", ""),
    "filter_fallbacks": ("safety filter fallbacks", ""),
}
EXIT_REFUSED = 3  # swarm_bringup.launcher: the world refused the plan
PLAN_LINE = re.compile(r"\]: plan \d+ \(.*?\): .*?, ([0-9.]+) s wall")


@dataclass(frozen=True)
class RunJob:
    algorithm: str
    seed: int

    @property
    def name(self) -> str:
        return f"{self.algorithm}-seed{self.seed}"


def _algorithms(text: str) -> list[str]:
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in PLANNERS]
    if not names or unknown or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"expected distinct names out of {', '.join(PLANNERS)}, got {text!r}")
    return names


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="swarm sweep", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, help="scenario YAML (required unless --merge)")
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
    parser.add_argument("--shard", type=_shard, default=None, metavar="I/N|env",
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
    if args.merge is not None:
        return args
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
        load_scenario(args.scenario)
    except ScenarioError as error:
        parser.error(str(error))
    return args


def _shard(text: str) -> tuple[int, int] | str:
    if text == "env":
        return text
    index, _, count = text.partition("/")
    try:
        shard = int(index), int(count)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected I/N or env, got {text!r}") from None
    if not (shard[1] >= 1 and 0 <= shard[0] < shard[1]):
        raise argparse.ArgumentTypeError(f"expected 0 <= I < N, got {text!r}")
    return shard


def shard_from_environment(env: Mapping[str, str]) -> tuple[int, int]:
    """(I, N) from a Slurm array job (SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN, SLURM_ARRAY_TASK_COUNT) or a
    Kubernetes Indexed Job (JOB_COMPLETION_INDEX, and SWARM_SHARD_COUNT: its completions)."""
    if "SLURM_ARRAY_TASK_ID" in env:
        names = ("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT")
        offset = env.get("SLURM_ARRAY_TASK_MIN", "0")
    elif "JOB_COMPLETION_INDEX" in env:
        names, offset = ("JOB_COMPLETION_INDEX", "SWARM_SHARD_COUNT"), "0"
    else:
        raise ValueError("neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set")
    try:
        index, count = int(env[names[0]]) - int(offset), int(env[names[1]])
    except (KeyError, ValueError):
        raise ValueError(f"{names[0]} and {names[1]} must be set to integers") from None
    if not 0 <= index < count:
        raise ValueError(f"{names[0]} gives share {index}, outside 0..{count - 1}")
    return index, count


def sweep_jobs(args: argparse.Namespace) -> list[RunJob]:
    """The runs of this sweep (or of its share): seed by seed, so that a stopped sweep stays balanced;
    share I of N takes every N-th from the I-th."""
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    jobs = [RunJob(a, seed) for seed in seeds for a in args.algorithms]
    return jobs if args.shard is None else jobs[args.shard[0]::args.shard[1]]


def domain_ids(args: argparse.Namespace) -> list[int]:
    """The job slots' ROS_DOMAIN_IDs: base + slot, shifted by I x jobs for share I (shares on one host differ
    while N x jobs <= 102 - base), wrapped into base..MAX_DOMAIN_ID."""
    shift = 0 if args.shard is None else args.shard[0] * args.jobs
    span = MAX_DOMAIN_ID - args.domain_base + 1
    return [args.domain_base + (shift + slot) % span for slot in range(args.jobs)]


def sweep_settings(args: argparse.Namespace) -> dict[str, Any]:
    """What makes two shares parts of the same sweep (their runs' launcher settings but the algorithm and seed)."""
    launcher = run_settings(RunJob("ALGORITHM", -1), args)
    return {"scenario": str(args.scenario), "algorithms": args.algorithms, "seeds": args.seeds,
            "first_seed": args.first_seed, "launcher": launcher}


def launcher_command(job: RunJob, args: argparse.Namespace, out: Path) -> list[str]:
    command = [sys.executable, "-m", "swarm_bringup.launcher", "run", str(args.scenario), "--algorithm",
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
    return command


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
    record: dict[str, Any] = {"algorithm": job.algorithm, "seed": job.seed, "folder": str(out)}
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


def _rate(count: int, trials: int) -> dict[str, Any]:
    """A rate with its 95 % Wilson interval (statistics.wilson_interval)."""
    low, high = wilson_interval(count, trials)
    return {"count": count, "trials": trials, "rate": count / trials if trials else None, "interval": [low, high]}


def summarise(records: list[dict[str, Any]], algorithms: list[str]) -> dict[str, Any]:
    """Per algorithm: success and breach rates with Wilson intervals, metric distributions with bootstrap
    intervals of the median; per metric against FO-VPPSO the rank-sum p, its Holm correction over the
    table's comparisons and the Vargha-Delaney A12 (statistics.py)."""
    done = {a: [r for r in records if r["algorithm"] == a and "failed" not in r and not r.get("refused")]
            for a in algorithms}
    result: dict[str, Any] = {}
    for algorithm, runs in done.items():
        breached = [r["limit_breaches"] > 0 for r in runs if r.get("limit_breaches") is not None]
        entry: dict[str, Any] = {"runs": len(runs), "failed": sum(1 for r in records if r["algorithm"] == algorithm
                                                                  and "failed" in r),
                                 "refused": sum(1 for r in records if r["algorithm"] == algorithm and r.get("refused")),
                                 "success_rate": float(np.mean([r["success"] for r in runs])) if runs else None,
                                 "success": _rate(sum(bool(r["success"]) for r in runs), len(runs)),
                                 "runs_below_a_limit": _rate(sum(breached), len(breached)),
                                 "metrics": {}}
        for metric in METRICS:
            values = np.array([r[metric] for r in runs if r.get(metric) is not None], dtype=float)
            entry["metrics"][metric] = statistics(values) | {"n": int(values.size),
                                                             "median_interval": list(median_interval(values))} \
                if values.size else {"n": 0}
        result[algorithm] = entry
    if REFERENCE in done:
        compared = [(a, m) for a in algorithms if a != REFERENCE for m in (*METRICS, "success")]
        tests = {}
        for algorithm, metric in compared:
            ref = np.array([r[metric] for r in done[REFERENCE] if r.get(metric) is not None], dtype=float)
            other = np.array([r[metric] for r in done[algorithm] if r.get(metric) is not None], dtype=float)
            tests[algorithm, metric] = (ranksum_p(ref, other)[0], a12(ref, other)) if ref.size and other.size \
                else (None, None)
        corrected = holm([math.nan if tests[key][0] is None else tests[key][0] for key in compared])
        for algorithm in {a for a, _ in compared}:
            keys = [key for key in compared if key[0] == algorithm]
            result[algorithm]["ranksum_p_vs_fovppso"] = {m: tests[a, m][0] for a, m in keys}
            result[algorithm]["holm_p_vs_fovppso"] = {
                m: None if tests[a, m][0] is None else float(corrected[compared.index((a, m))]) for a, m in keys}
            result[algorithm]["a12_fovppso_vs"] = {m: tests[a, m][1] for a, m in keys}
    return result


def _cell(stats: dict[str, Any]) -> str:
    if not stats.get("n"):
        return "n/a"
    low, high = stats["median_interval"]
    return f"{stats['median']:.4g} ({low:.4g}–{high:.4g}) [{stats['best']:.4g}, {stats['worst']:.4g}]"


def _rate_cell(rate: dict[str, Any]) -> str:
    if not rate["trials"]:
        return "n/a"
    low, high = rate["interval"]
    bound = f"≤ {100 * high:.2g} %" if rate["count"] == 0 else f"{100 * low:.2g}–{100 * high:.2g} %"
    return f"{rate['count']}/{rate['trials']} ({bound})"


def sweep_markdown(stats: dict[str, Any], records: list[dict[str, Any]], args: argparse.Namespace) -> str:
    algorithms = list(stats)
    lines = [f"# Closed-loop sweep: {args.scenario.name}, {args.seeds} seeds from {args.first_seed}", "",
             "Rates: count/runs (95 % Wilson interval; a zero count: its upper bound). Metrics: median (95 % "
             "percentile-bootstrap interval) [min, max] over the finished runs. p: two-sided Wilcoxon rank-sum of "
             "FO-VPPSO vs the algorithm, Holm-corrected over the table's comparisons; A12: Vargha-Delaney "
             "P(FO-VPPSO's value > the other's) (0.5: no effect).", "", "| metric | " + " | ".join(algorithms) + " |",
             "|---|" + "---|" * len(algorithms)]
    lines.append("| runs flown (failed) | " + " | ".join(
        f"{stats[a]['runs']} ({stats[a]['failed']})" for a in algorithms) + " |")
    lines.append("| plans refused (infeasible) | " + " | ".join(str(stats[a]["refused"]) for a in algorithms) + " |")
    lines.append("| success | " + " | ".join(_rate_cell(stats[a]["success"]) for a in algorithms) + " |")
    lines.append("| runs below a safety limit | " + " | ".join(
        _rate_cell(stats[a]["runs_below_a_limit"]) for a in algorithms) + " |")
    for metric, (label, unit) in METRICS.items():
        lines.append(f"| {label}{f' ({unit})' if unit else ''} | " + " | ".join(
            _cell(stats[a]["metrics"][metric]) for a in algorithms) + " |")
    others = [a for a in algorithms if "ranksum_p_vs_fovppso" in stats[a]]
    if others:
        lines += ["", "| FO-VPPSO vs: p, Holm p, A12 | " + " | ".join(others) + " |", "|---|" + "---|" * len(others)]
        for metric in (*METRICS, "success"):
            label = METRICS[metric][0] if metric in METRICS else "success"
            lines.append(f"| {label} | " + " | ".join(
                "n/a" if stats[a]["ranksum_p_vs_fovppso"][metric] is None
                else f"{stats[a]['ranksum_p_vs_fovppso'][metric]:.3g}, {stats[a]['holm_p_vs_fovppso'][metric]:.3g}, "
                     f"{stats[a]['a12_fovppso_vs'][metric]:.2f}" for a in others) + " |")
    failed = [r for r in records if "failed" in r]
    if failed:
        lines += ["", "Failed runs:"] + [f"- {r['algorithm']} seed {r['seed']}: {r['failed']}" for r in failed]
    return "\n".join(lines) + "\n"


def write_box_plots(records: list[dict[str, Any]], algorithms: list[str], out: Path) -> list[Path]:
    from matplotlib.figure import Figure

    from swarm_analysis.figures import save_figure

    paths = []
    for metric, (label, unit) in METRICS.items():
        groups = [[r[metric] for r in records if r["algorithm"] == a and "failed" not in r
                   and r.get(metric) is not None] for a in algorithms]
        if not any(groups):
            continue
        fig = Figure(figsize=(5, 3.5))
        axis = fig.add_subplot()
        axis.boxplot([g if g else [np.nan] for g in groups], tick_labels=algorithms)
        axis.set_ylabel(f"{label} ({unit})" if unit else label)
        axis.set_title(label)
        paths.append(save_figure(fig, out / f"box_{metric}.png"))
    return paths


def write_reports(report: dict[str, Any], args: argparse.Namespace) -> list[Path]:
    """sweep.json, sweep.md and the box plots of ``report`` into --out."""
    (args.out / "sweep.json").write_text(json.dumps(report, indent=2) + "\n")
    markdown = sweep_markdown(report["statistics"], report["runs"], args)
    (args.out / "sweep.md").write_text(markdown)
    print(markdown)
    return write_box_plots(report["runs"], args.algorithms, args.out)


def merge(args: argparse.Namespace) -> int:
    """--merge: the shares' sweep.json joined into one sweep (exit 2, nothing written, if they do not fit)."""
    reports = []
    for folder in args.merge:
        try:
            reports.append(json.loads((folder / "sweep.json").read_text()))
        except (OSError, ValueError) as error:
            print(f"swarm sweep --merge: {folder / 'sweep.json'}: {error}", file=sys.stderr)
            return 2
    first = reports[0]
    def commit(report: dict[str, Any]) -> Any:
        return (report.get("code") or {}).get("head")

    problems = [f"{folder}: {what} differs from {args.merge[0]}'s ({shown(first)} there, {shown(report)} here)"
                for folder, report in zip(args.merge, reports, strict=True)
                for what, shown in (("settings", lambda r: r.get("settings")), ("commit", commit))
                if shown(report) != shown(first)]
    shares = sorted(tuple(r.get("shard") or (0, 1)) for r in reports)
    count = shares[0][1]
    if shares != [(i, count) for i in range(count)]:
        problems.append(f"the shares are {shares}, not each of 0..{count - 1} of {count} once")
    if problems:
        print("swarm sweep --merge: refused:\n  " + "\n  ".join(problems), file=sys.stderr)
        return 2
    settings = first["settings"]
    args.scenario, args.algorithms = Path(settings["scenario"]), settings["algorithms"]
    args.seeds, args.first_seed = settings["seeds"], settings["first_seed"]
    records = sorted((run for report in reports for run in report["runs"]),
                     key=lambda r: (args.algorithms.index(r["algorithm"]), r["seed"]))
    args.out.mkdir(parents=True, exist_ok=True)
    report = {**{key: first[key] for key in ("scenario", "algorithms", "seeds", "first_seed", "settings", "code")},
              "jobs": sum(r["jobs"] for r in reports), "interrupted": any(r["interrupted"] for r in reports),
              "wall_time_s": sum(r["wall_time_s"] for r in reports), "merged_from": [str(f) for f in args.merge],
              "shard": None, "statistics": summarise(records, args.algorithms), "runs": records}
    figures = write_reports(report, args)
    print(f"swarm sweep --merge: {len(records)} runs from {len(reports)} shares; wrote {args.out / 'sweep.json'}, "
          f"{args.out / 'sweep.md'} and {len(figures)} box plots")
    return 0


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
    print(f"swarm sweep: {len(jobs)} runs{share} of {args.scenario} ({', '.join(args.algorithms)} x {args.seeds} "
          f"seeds), {args.jobs} at a time on ROS_DOMAIN_ID {', '.join(map(str, domain_ids(args)))}",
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
    records.sort(key=lambda r: (args.algorithms.index(r["algorithm"]), r["seed"]))
    report = {"scenario": str(args.scenario), "algorithms": args.algorithms, "seeds": args.seeds,
              "first_seed": args.first_seed, "settings": sweep_settings(args), "code": code_state(),
              "shard": list(args.shard) if args.shard else None, "jobs": args.jobs, "interrupted": stop.is_set(),
              "wall_time_s": time.monotonic() - began, "statistics": summarise(records, args.algorithms),
              "runs": records}
    figures = write_reports(report, args)
    resumed = sum(bool(r.get("resumed")) for r in records)
    print(f"swarm sweep: {len(records)} runs ({resumed} read back) in {report['wall_time_s']:.0f} s; "
          f"wrote {args.out / 'sweep.json'}, {args.out / 'sweep.md'} and {len(figures)} box plots")
    return 130 if stop.is_set() else 0


if __name__ == "__main__":
    sys.exit(main())
