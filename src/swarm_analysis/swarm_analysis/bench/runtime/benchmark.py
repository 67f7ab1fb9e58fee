"""The runtime benchmark's command line: cases, runs, the table and bench_runtime.json."""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

from swarm_analysis.bench.plan_scale import calibration
from swarm_analysis.bench.runtime.cases import (
    DEFAULT_CASES,
    LIGHT_PLANNER,
    MAX_EXPECTED_RTF,
    QUICK_CASES,
    Case,
    parse_cases,
    rtf_label,
    write_swarm_files,
)
from swarm_analysis.bench.runtime.launch import launch_main
from swarm_analysis.bench.runtime.probe import probe_main
from swarm_analysis.bench.runtime.runs import RunSpec, run_swarm
from swarm_analysis.provenance import code_state
from swarm_bringup import CONFIG_DIR
from swarm_bringup.cli_args import positive_float, positive_int
from swarm_planner.mission import PLANNERS

# ---- the benchmark ------------------------------------------------------------------------------

def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="swarm bench runtime", description=__doc__.splitlines()[0],
                                     epilog="`swarm bench runtime probe --help`: the latency probe on its own")
    parser.add_argument("--cases", type=parse_cases, default=None,
                        help=f"comma-separated N:K:RTF[/RTF...][:TICK] (UAVs, agents per process, requested "
                             f"real-time factors, world tick s); default {DEFAULT_CASES} ({QUICK_CASES} with --quick)")
    parser.add_argument("--window", type=positive_float, default=None,
                        help="wall seconds of simulated flight per RTF (default 20; 10 with --quick)")
    parser.add_argument("--settle", type=float, default=2.0,
                        help="seconds skipped at the start of each window (default 2)")
    parser.add_argument("--algorithm", choices=PLANNERS, default=None,
                        help="planner algorithm for every case (default: the configured one for N=9, pso otherwise)")
    parser.add_argument("--probe-uavs", type=positive_int, default=3,
                        help="UAVs whose latency is probed: first, middle, last ... (default 3)")
    parser.add_argument("--sample-period", type=positive_float, default=0.5, help="CPU sampling period, s")
    parser.add_argument("--startup-timeout", type=positive_float, default=None,
                        help="wall s the run monitor waits for the plan and clock (default 120; 400 for N >= 50)")
    parser.add_argument("--discovery-server", action="store_true",
                        help="every process a client of a Fast DDS Discovery Server (default: simple discovery)")
    parser.add_argument("--stepping", choices=("lockstep", "free"), default="lockstep",
                        help="world stepping of every case (default lockstep; free needs a finite RTF)")
    parser.add_argument("--agent-topics", choices=("swarm", "uav"), default="swarm",
                        help="topics of grouped agents (launcher --agent-topics; default swarm)")
    parser.add_argument("--safety-filter", choices=("on", "off"), default="on",
                        help="the agents' safety filter (launcher --safety-filter; default on)")
    parser.add_argument("--allow-infeasible", action="store_true",
                        help="fly plans with infeasible UAVs (launcher --allow-infeasible)")
    parser.add_argument("--quick", action="store_true", help=f"cases {QUICK_CASES}, 10 s windows")
    parser.add_argument("--out", type=Path, default=Path("results") / "bench",
                        help="output folder of bench_runtime.json (default results/bench)")
    args = parser.parse_args(argv)
    if args.cases is None:
        args.cases = parse_cases(QUICK_CASES if args.quick else DEFAULT_CASES)
    if args.window is None:
        args.window = 10.0 if args.quick else 20.0
    if args.stepping == "free" and any(rtf == 0.0 for case in args.cases for rtf in case.rtfs):
        parser.error("--stepping free: every RTF must be a number > 0 (max is lockstep only)")
    if not (math.isfinite(args.settle) and 0 <= args.settle < args.window):
        parser.error(f"--settle must be in [0, --window), got {args.settle}")
    return args


def spec_for(case: Case, args: argparse.Namespace, folder: Path) -> RunSpec:
    if case.n_uavs == 9:
        scenario, formation, algorithm = CONFIG_DIR / "scenario1.yaml", CONFIG_DIR / "formation.yaml", args.algorithm
        settings = []
    else:
        scenario, formation = write_swarm_files(case.n_uavs, folder)
        algorithm, settings = args.algorithm or "pso", list(LIGHT_PLANNER)
    if case.tick_period is not None:
        settings.append(f"world_sim:tick_period:={case.tick_period:g}")
    count = min(args.probe_uavs, case.n_uavs)
    probe = sorted({round(i * (case.n_uavs - 1) / max(count - 1, 1)) for i in range(count)})
    startup = args.startup_timeout or (400.0 if case.n_uavs >= 50 else None)
    # the simulated-time timeout only backs up the wall windows (which end the run)
    timeout = 2.0 * args.window * sum(rtf or MAX_EXPECTED_RTF for rtf in case.rtfs) + 60.0
    return RunSpec(case.name, scenario, formation, case.n_uavs, case.agents_per_process, case.rtfs,
                   window=args.window, timeout=timeout, algorithm=algorithm, settings=settings, probe_uavs=probe,
                   startup_timeout=startup, discovery_server=args.discovery_server, stepping=args.stepping,
                   agent_topics=args.agent_topics, safety_filter=args.safety_filter,
                   allow_infeasible=args.allow_infeasible)


def _fmt(value: float | None, spec: str, scale: float = 1.0) -> str:
    return "n/a" if value is None else format(value * scale if scale != 1.0 else value, spec)


def rows_of(case: Case, run: dict[str, Any]) -> list[dict[str, Any]]:
    summary = run.get("summary") or {}
    stop = "error" if "error" in run else ("window end" if run.get("stopped_by_bench") else summary.get("stop_reason"))
    rows = []
    for report in run.get("windows") or [{"rtf_requested": r} for r in case.rtfs]:
        cpu, latency = report.get("cpu") or {}, report.get("latency") or {}
        roles = cpu.get("core_share_by_role", {})
        agents_cpu = sum(p["window_cpu_s"] for p in cpu.get("processes", []) if p["role"] == "agent")
        sim = report.get("sim_s")
        rows.append({
            "case": case.name, "n_uavs": case.n_uavs, "agents_per_process": case.agents_per_process,
            "tick_period": case.tick_period, "agent_processes": cpu.get("agent_processes"),
            "requested_rtf": report["rtf_requested"], "achieved_rtf": report.get("rtf_achieved"),
            "window_s": report.get("window_s"), "sim_s": sim, "startup_wall_s": run.get("startup_wall_s"),
            "agent_core_share_mean": cpu.get("agent_core_share_mean"),
            "agent_core_share_max": cpu.get("agent_core_share_max"),
            "agent_cpu_ms_per_sim_s": (1e3 * agents_cpu / case.n_uavs / sim) if sim else None,
            "world_core_share": roles.get("world_sim"), "planner_core_share": roles.get("planner"),
            "launcher_core_share": roles.get("launcher"), "total_core_share": cpu.get("core_share_total"),
            "machine_busy_cores": cpu.get("machine_busy_cores"), "others_busy_cores": cpu.get("others_busy_cores"),
            "latency_median_ms": latency.get("median_ms"), "latency_p95_ms": latency.get("p95_ms"),
            "latency_max_ms": latency.get("max_ms"), "latency_samples": latency.get("n", 0),
            "run_rtf_summary": summary.get("real_time_factor"), "stop": stop,
        })
    return rows


def text_table(rows: list[dict[str, Any]]) -> str:
    header = (f"{'UAVs':>5}{'K/proc':>7}{'procs':>6}{'RTF req':>8}{'RTF got':>8}{'sim s':>7}{'start s':>8}"
              f"{'agent CPU %':>13}{'ms/agent/sim-s':>15}{'world %':>8}{'planner %':>10}{'monitor %':>10}{'run %':>7}"
              f"{'others %':>9}{'lat med':>9}{'p95':>7}{'max':>7}{'n':>6}  stop")
    lines = [header, "-" * len(header)]
    for r in rows:
        share = f"{_fmt(r['agent_core_share_mean'], '.1f', 100)}/{_fmt(r['agent_core_share_max'], '.1f', 100)}"
        lines.append(
            f"{r['n_uavs']:>5}{r['agents_per_process']:>7}{_fmt(r['agent_processes'], 'd'):>6}"
            f"{rtf_label(r['requested_rtf']):>8}{_fmt(r['achieved_rtf'], '.2f'):>8}{_fmt(r['sim_s'], '.0f'):>7}"
            f"{_fmt(r['startup_wall_s'], '.0f'):>8}"
            f"{share:>13}{_fmt(r['agent_cpu_ms_per_sim_s'], '.2f'):>15}{_fmt(r['world_core_share'], '.0f', 100):>8}"
            f"{_fmt(r['planner_core_share'], '.0f', 100):>10}"
            f"{_fmt(r['launcher_core_share'], '.0f', 100):>10}{_fmt(r['total_core_share'], '.0f', 100):>7}"
            f"{_fmt(r['others_busy_cores'], '.0f', 100):>9}"
            f"{_fmt(r['latency_median_ms'], '.1f'):>9}{_fmt(r['latency_p95_ms'], '.1f'):>7}"
            f"{_fmt(r['latency_max_ms'], '.0f'):>7}{r['latency_samples']:>6}  {r['stop']}")
    lines.append("CPU shares in % of one core over the window: agent = mean/max per agent, run = all processes of the "
                 "run (+ probe), others = the rest of the machine (/proc/stat); start s = launcher start to the "
                 "first simulated step; lat = state->command latency (ms)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the runtime benchmark (or ``probe``/``launch``); print the table, write <out>/bench_runtime.json."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["probe"]:
        return probe_main(argv[1:])
    if argv[:1] == ["launch"]:
        return launch_main(argv[1:])
    args = parse_args(argv)
    began, code = time.monotonic(), code_state()
    load_before = os.getloadavg()
    calibrations = [calibration()]
    print(f"bench_runtime: {len(args.cases)} runs, {args.window:g} wall s of simulated flight per RTF, on "
          f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}; load average {load_before[0]:.2f} on "
          f"{os.cpu_count()} CPUs", file=sys.stderr, flush=True)
    runs, rows = [], []
    for index, case in enumerate(args.cases, 1):
        folder = args.out / "runtime" / case.name
        spec = spec_for(case, args, folder)
        print(f"  [{index}/{len(args.cases)}] {case.n_uavs} UAVs, {case.agents_per_process} agents/process, "
              f"RTF {'/'.join(map(rtf_label, case.rtfs))}, planner {spec.algorithm or 'configured'} ...",
              file=sys.stderr, flush=True)
        load = os.getloadavg()[0]
        run = run_swarm(spec, folder, sample_period=args.sample_period, settle=args.settle)
        run["loadavg_before"], run["loadavg_after"] = load, os.getloadavg()[0]
        runs.append(run)
        new = rows_of(case, run)
        rows += new
        for r in new:
            print(f"      -> RTF {_fmt(r['achieved_rtf'], '.2f')} of {rtf_label(r['requested_rtf'])}, agent CPU "
                  f"{_fmt(r['agent_core_share_mean'], '.1f', 100)} % of a core, latency median "
                  f"{_fmt(r['latency_median_ms'], '.1f')} ms, start-up {_fmt(r['startup_wall_s'], '.0f')} s, "
                  f"{r['stop']} ({run['total_wall_s']:.0f} s)", file=sys.stderr, flush=True)
        if "error" in run:
            print(f"      run failed (exit {run['launcher_exit_code']}); launcher log:\n"
                  f"{run['error']['launcher_log_tail']}", file=sys.stderr, flush=True)
    report = {
        "config": {"cases": [{**c.__dict__, "name": c.name} for c in args.cases], "window_wall_s": args.window,
                   "settle_s": args.settle, "algorithm": args.algorithm, "stepping": args.stepping,
                   "safety_filter": args.safety_filter, "allow_infeasible": args.allow_infeasible,
                   "probe_uavs": args.probe_uavs,
                   "sample_period_s": args.sample_period, "light_planner": list(LIGHT_PLANNER)},
        "calibration_s": [*calibrations, calibration()],
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "loadavg_before": load_before, "loadavg_after": os.getloadavg(),
                    "ros_domain_id": os.environ.get("ROS_DOMAIN_ID", "0")},
        "code": code, "table": rows, "runs": runs, "wall_time_s": time.monotonic() - began,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_runtime.json").write_text(json.dumps(report, indent=2) + "\n")
    print(text_table(rows))
    print(f"machine: {os.cpu_count()} CPUs, load average before/after {load_before[0]:.2f} / "
          f"{report['machine']['loadavg_after'][0]:.2f}; calibration (bench.plan_scale) "
          + " / ".join(f"{c * 1e3:.0f}" for c in report["calibration_s"]) + f" ms; total {report['wall_time_s']:.0f} s")
    print(f"wrote {args.out / 'bench_runtime.json'}")
    return 0 if all("error" not in run for run in runs) else 1


if __name__ == "__main__":
    raise SystemExit(main())
