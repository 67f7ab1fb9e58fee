"""Benchmark graceful degradation: formation error and mission completion vs message loss and delay.

    python -m swarm_analysis.bench.degradation --loss 0.1,0.2,0.3 --extra-delay 0.2 \
        --tau-factors 1.2,2 --lf-tau-factors 1.2 --rtf 20 --out results/bench

Every condition is one full run of paper scenario 1 (9 UAVs, config/formation.yaml, the
configured planner with a fixed seed, so every condition flies the same plan) through
``swarm_bringup.launcher run ... --set agent:NAME:=VALUE``, started as a child process exactly as
``./scripts/swarm run`` does (see swarm_analysis.bench.runtime.run_swarm). The outcome comes from
the launcher's summary.json: goals reached (k/9), collisions, formation RMS and max error (the
agents' |x_m − slot_m| from /uavN/formation_status), minimum UAV separation, and wall time.
A probe subscribed to every /uavN/formation_status also reports how many of its graph
neighbours each follower actually used per command ("links used", 100 % = all neighbours every
time), the injected-loss and stale drop counters and the consensus delay the agents report, which
verifies that each injected setting took effect.

Conditions (agent parameters, uav_agent.agent_node):

* ``loss_probability`` p — each neighbour state is dropped on receive with probability p.
* ``extra_delay`` d — each neighbour state is released to the agent's history only d simulated
  seconds after its stamp. The protocol (Eq. 14) reads neighbour states at t − τ with
  τ = ``communication_delay`` (formation.yaml ``consensus.tau`` = 0.2 s). So d ≤ τ is absorbed (the
  loop delay stays τ); for τ < d ≤ τ + ``max_extrapolation`` (agent parameter, 1 s by default) the
  neighbour's newest sample is dead-reckoned (position + velocity·Δt) over up to d − τ; beyond
  that there is no sample at t − τ and the neighbour drops out of the sum: the coupling is
  switched off and each UAV only tracks its own slot. Injecting ``extra_delay`` beyond the delay
  margin therefore does *not* run the loop beyond its margin (it degrades the coupling instead).
* ``communication_delay`` τ — the delay the protocol itself applies (states at t − τ), i.e. the
  loop delay of the closed loop. This is the parameter varied to go beyond the margin: τ = f·τ*
  with τ* = ``uav_agent.delay_margin.delay_margin`` of config/formation.yaml (the paper's Eq. 16
  loop with the ``consensus`` gains k1, k2, k3; 0.99 s). The agents, however, run the
  leader–follower controller (uav_agent.leader_follower: undelayed PD slot tracking kp, kd plus the
  delayed coupling k1, k2 of ``leader_follower``), whose margin τ*_LF (computed here by
  uav_agent.delay_margin.leader_follower_margin, per Laplacian mode of the graph with the leader's row zeroed) is
  much larger, so τ = f·τ*_LF is the condition that is beyond the margin of the loop that flies.

Prints progress on stderr, the table on stdout; writes ``<out>/bench_degradation.json`` and
``<out>/degradation.md``; each run's logs, summary.json and probe.json stay under
``<out>/degradation/<condition>/``. ``--quick``: baseline, the largest loss, the largest
communication_delay.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarm_analysis.bench.runtime.runs import RunSpec, run_swarm
from swarm_analysis.provenance import code_state
from swarm_bringup import CONFIG_DIR
from swarm_bringup.cli_args import positive_float
from uav_agent.agent_core import LinkSettings
from uav_agent.delay_margin import delay_margin, leader_follower_margin
from uav_agent.formation_config import ConfigError, FormationConfig, load_config


def _float_list(low: float, high: float, what: str) -> Any:
    def parse(text: str) -> list[float]:
        try:
            values = [float(item) for item in text.split(",") if item.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
        bad = [v for v in values if not (math.isfinite(v) and low <= v <= high)]
        if bad:
            raise argparse.ArgumentTypeError(f"{what}: values must be in [{low:g}, {high:g}], got {bad}")
        return values

    return parse


@dataclass
class Condition:
    name: str  # folder name
    label: str  # table text
    settings: list[str] = field(default_factory=list)  # launcher --set values


def build_conditions(args: argparse.Namespace, tau: float, tau_star: float, tau_lf: float,
                     max_extrapolation: float) -> list[Condition]:
    conditions = [Condition("baseline", "baseline (no injection)")]
    conditions += [Condition(f"loss{p:g}", f"loss {100 * p:g} %", [f"agent:loss_probability:={p:g}"])
                   for p in args.loss]
    for d in args.extra_delay:
        if d <= tau:
            note = " (<= tau: absorbed)"
        elif d <= tau + max_extrapolation:
            note = " (> tau: dead-reckoned)"
        else:
            note = " (> tau + max_extrapolation: no coupling)"
        conditions.append(Condition(f"extra{d:g}", f"extra_delay {d:.3g} s{note}", [f"agent:extra_delay:={d:.6g}"]))
    for f in args.tau_factors:
        conditions.append(Condition(f"tau{f:g}x", f"communication_delay {f:g} tau* = {f * tau_star:.3g} s",
                                    [f"agent:communication_delay:={f * tau_star:.6g}"]))
    for f in args.lf_tau_factors:
        if math.isfinite(tau_lf):
            conditions.append(Condition(f"tau{f:g}xLF", f"communication_delay {f:g} tau*_LF = {f * tau_lf:.3g} s",
                                        [f"agent:communication_delay:={f * tau_lf:.6g}"]))
    if args.quick:
        delays = [c for c in conditions if c.name.startswith("tau")]
        losses = [c for c in conditions if c.name.startswith("loss")]
        conditions = [conditions[0], *losses[-1:], *delays[-1:]]
    return conditions


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="swarm bench degradation", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=CONFIG_DIR / "scenario1.yaml", help="scenario (default 1)")
    parser.add_argument("--formation", type=Path, default=CONFIG_DIR / "formation.yaml",
                        help="formation config of the agents (default config/formation.yaml)")
    parser.add_argument("--loss", type=_float_list(0.0, 1.0, "--loss"), default=[0.1, 0.2, 0.3],
                        help="loss probabilities (default 0.1,0.2,0.3)")
    parser.add_argument("--extra-delay", type=_float_list(0.0, 60.0, "--extra-delay"), default=None,
                        help="injected extra delays, s (default: 0.2, 1.2 tau* and 2 tau*)")
    parser.add_argument("--tau-factors", type=_float_list(0.0, 100.0, "--tau-factors"), default=[1.2, 2.0],
                        help="communication_delay as multiples of tau* of formation.yaml (default 1.2,2)")
    parser.add_argument("--lf-tau-factors", type=_float_list(0.0, 100.0, "--lf-tau-factors"), default=[1.2],
                        help="communication_delay as multiples of the leader-follower loop margin (default 1.2)")
    parser.add_argument("--rtf", type=positive_float, default=20.0, help="requested real-time factor (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="planner seed, the same for every condition")
    parser.add_argument("--timeout", type=positive_float, default=None,
                        help="simulated seconds before a run gives up (default: the launcher's)")
    parser.add_argument("--quick", action="store_true",
                        help="3 conditions: baseline, largest loss, largest communication_delay")
    parser.add_argument("--out", type=Path, default=Path("results") / "bench",
                        help="output folder of bench_degradation.json and degradation.md (default results/bench)")
    args = parser.parse_args(argv)
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    for path, what in ((args.scenario, "--scenario"), (args.formation, "--formation")):
        if not path.is_file():
            parser.error(f"{what} {path}: no such file")
    return args


def _status_digest(probe: dict[str, Any] | None, cfg: FormationConfig) -> dict[str, Any]:
    """Links used (mean heard / degree over followers), drop counters and reported delay."""
    status = (probe or {}).get("status", {})
    used, loss, stale, delays = [], 0, 0, set()
    for uav, entry in status.items():
        degree = len(cfg.graph.neighbours(int(uav)))
        if int(uav) != cfg.leader and degree and entry.get("mean_neighbours_heard") is not None:
            used.append(entry["mean_neighbours_heard"] / degree)
        last = entry.get("last") or {}
        loss += int(last.get("dropped_injected_loss", 0))
        stale += int(last.get("dropped_stale", 0))
        if "consensus_delay" in last:
            delays.add(round(float(last["consensus_delay"]), 4))
    return {"links_used": float(np.mean(used)) if used else None, "dropped_injected_loss": loss,
            "dropped_stale": stale, "reported_consensus_delay_s": sorted(delays)}


def row_of(condition: Condition, run: dict[str, Any], cfg: FormationConfig) -> dict[str, Any]:
    s = run.get("summary") or {}
    reached = s.get("goals_reached", {})
    return {
        "condition": condition.label, "name": condition.name, "settings": condition.settings,
        "goals_reached": sum(bool(v) for v in reached.values()), "n_uavs": len(reached) or cfg.graph.n,
        "collided": sum(bool(v) for v in s.get("collided", {}).values()),
        "formation_rms_error_m": s.get("formation_rms_error_m"),
        "formation_max_error_m": s.get("formation_max_error_m"),
        "min_uav_separation_m": s.get("min_uav_separation_m"), "replans": s.get("replans"),
        "sim_time_s": s.get("sim_time_s"), "wall_time_s": s.get("wall_time_s"),
        "achieved_rtf": s.get("real_time_factor"), "total_wall_s": run["total_wall_s"],
        "stop_reason": s.get("stop_reason") or "error", "exit_code": run["launcher_exit_code"],
        "loadavg_before": run.get("loadavg_before"),
        **_status_digest(run.get("probe"), cfg),
    }


def _f(value: float | None, spec: str, scale: float = 1.0) -> str:
    return "n/a" if value is None else format(value * scale, spec)


COLUMNS = ("condition", "goals", "collided", "formation RMS (m)", "max formation error (m)", "min separation (m)",
           "links used", "wall (s)", "total wall (s)", "RTF", "load", "stop")


def _cells(r: dict[str, Any]) -> list[str]:
    return [r["condition"], f"{r['goals_reached']}/{r['n_uavs']}", str(r["collided"]),
            _f(r["formation_rms_error_m"], ".1f"), _f(r["formation_max_error_m"], ".1f"),
            _f(r["min_uav_separation_m"], ".0f"), _f(r["links_used"], ".0f", 100) + (" %" if r["links_used"]
                                                                                    is not None else ""),
            _f(r["wall_time_s"], ".1f"), _f(r["total_wall_s"], ".0f"), _f(r["achieved_rtf"], ".1f"),
            _f(r["loadavg_before"], ".1f"), r["stop_reason"]]


def text_table(rows: list[dict[str, Any]]) -> str:
    cells = [list(COLUMNS)] + [_cells(r) for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(COLUMNS))]
    lines = ["  ".join(c[i].ljust(widths[i]) for i in range(len(COLUMNS))) for c in cells]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)


def markdown(report: dict[str, Any]) -> str:
    m, cfg = report["margins"], report["config"]
    lines = [
        "# Degradation under message loss and delay (scenario 1, 9 UAVs)", "",
        f"One full `launcher run` per condition at requested real-time factor {cfg['rtf']:g}, planner seed "
        f"{cfg['seed']} (the same plan every time); machine: {report['machine']['cpus']} CPUs, load average "
        f"{report['machine']['loadavg_before'][0]:.1f} before / {report['machine']['loadavg_after'][0]:.1f} after; "
        f"code: git {str(report['code']['head'])[:10]} with {len(report['code']['dirty'])} modified/untracked files.",
        "",
        f"- protocol delay tau (formation.yaml `consensus.tau`): {m['tau_s']:g} s",
        f"- tau* (delay_margin of formation.yaml, Eq. 16 loop with the `consensus` gains): {m['tau_star_s']:.3f} s",
        f"- tau*_LF (the deployed leader-follower loop, kp/kd slot tracking + k1/k2 coupling): "
        f"{m['tau_star_lf_s']:.3f} s",
        "- `extra_delay` delays neighbour messages on receive; up to tau it is absorbed, up to tau + "
        f"max_extrapolation ({m['max_extrapolation_s']:g} s) the newest neighbour sample is dead-reckoned to "
        "t - tau, beyond that the neighbour leaves the sum (coupling off, see 'links used') - the loop never "
        "runs with a longer delay. `communication_delay` is the loop delay itself: it is what is varied to go "
        "beyond the margin.",
        "- formation error = |x_m - slot_m| reported by the agents; links used = mean share of graph "
        "neighbours in each follower's command; wall = wall seconds while the clock ran (total: with start-up, "
        "planning and shutdown); RTF = achieved real-time factor; load = 1-min load average before the run.",
        "",
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    lines += ["| " + " | ".join(_cells(r)) + " |" for r in report["table"]]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run every condition, print the table, write bench_degradation.json and degradation.md."""
    args = parse_args(argv)
    try:
        cfg = load_config(args.formation)
    except ConfigError as error:
        print(f"bench_degradation: {error}", file=sys.stderr)
        return 2
    tau_star = delay_margin(cfg.graph.laplacian, cfg.gains, cfg.h).tau
    tau_lf = leader_follower_margin(cfg.graph.laplacian, cfg.formation_gains, cfg.leader).tau
    if args.extra_delay is None:
        args.extra_delay = [0.2] + ([round(f * tau_star, 3) for f in (1.2, 2.0)] if math.isfinite(tau_star) else [])
    max_extrapolation = float(getattr(LinkSettings(), "max_extrapolation", 0.0))
    conditions = build_conditions(args, cfg.tau, tau_star, tau_lf, max_extrapolation)
    began, load_before, code = time.monotonic(), os.getloadavg(), code_state()
    print(f"bench_degradation: {len(conditions)} runs of {args.scenario.name} at RTF {args.rtf:g}; tau = "
          f"{cfg.tau:g} s, tau* = {tau_star:.3f} s, tau*_LF = {tau_lf:.3f} s; ROS_DOMAIN_ID="
          f"{os.environ.get('ROS_DOMAIN_ID', '0')}", file=sys.stderr, flush=True)
    ids = list(range(cfg.graph.n))
    runs, rows = [], []
    for index, condition in enumerate(conditions, 1):
        print(f"  [{index}/{len(conditions)}] {condition.label} {condition.settings} ...", file=sys.stderr, flush=True)
        spec = RunSpec(condition.name, args.scenario, args.formation, cfg.graph.n, rtfs=(args.rtf,),
                       timeout=args.timeout, seed=args.seed, settings=condition.settings,
                       probe_uavs=[0], status_uavs=ids)
        load = os.getloadavg()[0]
        run = run_swarm(spec, args.out / "degradation" / condition.name)
        run["loadavg_before"] = load
        runs.append(run)
        rows.append(row_of(condition, run, cfg))
        r = rows[-1]
        print(f"      -> goals {r['goals_reached']}/{r['n_uavs']}, formation RMS "
              f"{_f(r['formation_rms_error_m'], '.1f')} m, max {_f(r['formation_max_error_m'], '.1f')} m, "
              f"links used {_f(r['links_used'], '.0f', 100)} %, "
              f"delay reported {r['reported_consensus_delay_s']}, {r['stop_reason']} ({r['total_wall_s']:.0f} s)",
              file=sys.stderr, flush=True)
        if "error" in run:
            print(f"      run failed (exit {run['launcher_exit_code']}); launcher log:\n"
                  f"{run['error']['launcher_log_tail']}", file=sys.stderr, flush=True)
    report = {
        "config": {"scenario": str(args.scenario), "formation": str(args.formation), "rtf": args.rtf,
                   "seed": args.seed, "timeout": args.timeout, "quick": args.quick},
        "margins": {"tau_s": cfg.tau, "tau_star_s": tau_star, "tau_star_lf_s": tau_lf,
                    "max_extrapolation_s": max_extrapolation},
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "loadavg_before": load_before, "loadavg_after": os.getloadavg(),
                    "ros_domain_id": os.environ.get("ROS_DOMAIN_ID", "0")},
        "code": code, "table": rows, "runs": runs, "wall_time_s": time.monotonic() - began,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_degradation.json").write_text(json.dumps(report, indent=2) + "\n")
    (args.out / "degradation.md").write_text(markdown(report))
    print(text_table(rows))
    print(f"tau = {cfg.tau:g} s, tau* = {tau_star:.3f} s, tau*_LF = {tau_lf:.3f} s; {os.cpu_count()} CPUs, load "
          f"average {load_before[0]:.2f} -> {report['machine']['loadavg_after'][0]:.2f}; "
          f"total {report['wall_time_s']:.0f} s")
    print(f"wrote {args.out / 'bench_degradation.json'} and {args.out / 'degradation.md'}")
    return 0 if all("error" not in run for run in runs) else 1


if __name__ == "__main__":
    raise SystemExit(main())
