"""Sweeps in shares (``swarm_analysis.sweep``): which share a process runs (``--shard I/N|env``: Slurm
array and Kubernetes Indexed Job variables), the shares' ROS_DOMAIN_IDs, and ``--merge``, which joins
the shares' sweep.json into one sweep's report (docs/sweeps-at-scale.md)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from typing import Any

from swarm_analysis.sweep_report import analysed, write_reports

MAX_DOMAIN_ID = 101  # the highest ROS_DOMAIN_ID that is safe on Linux (ephemeral port range)


def shard_argument(text: str) -> tuple[int, int] | str:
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


def domain_ids(args: argparse.Namespace) -> list[int]:
    """The job slots' ROS_DOMAIN_IDs: base + slot, shifted by I x jobs for share I (shares on one host differ
    while N x jobs <= 102 - base), wrapped into base..MAX_DOMAIN_ID."""
    shift = 0 if args.shard is None else args.shard[0] * args.jobs
    span = MAX_DOMAIN_ID - args.domain_base + 1
    return [args.domain_base + (shift + slot) % span for slot in range(args.jobs)]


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
    args.out.mkdir(parents=True, exist_ok=True)
    report = analysed({
        **{key: first[key] for key in ("algorithms", "seeds", "first_seed", "settings", "code")},
        "jobs": sum(r["jobs"] for r in reports), "interrupted": any(r["interrupted"] for r in reports),
        "wall_time_s": sum(r["wall_time_s"] for r in reports), "merged_from": [str(f) for f in args.merge],
        "shard": None, "runs": [run for report in reports for run in report["runs"]]})
    records = report["runs"]
    figures = write_reports(report, args.out)
    print(f"swarm sweep --merge: {len(records)} runs from {len(reports)} shares; wrote {args.out / 'sweep.json'}, "
          f"{args.out / 'sweep.md'} and {len(figures)} box plots")
    return 0
