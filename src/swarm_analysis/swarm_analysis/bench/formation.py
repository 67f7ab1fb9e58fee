"""Ablation of the formation controller: what the delayed consensus and the leader reference buy.

    ./scripts/swarm bench formation [--seeds 10] [--duration 300] [--settle 30] [--workers 2] [--out results/bench]
        [--safety-filter on|off] [--controllers on,leader-only,off] [--links nominal,...]

Grid (every cell flies paper scenario 1's nine UAVs, Table 3 line abreast, the straight baseline
plan, identical in every cell, so that only the formation controller differs):

* controller — ``on``: the flown default (reference ``leader``, coupling k1, k2 of
  config/formation.yaml); ``leader-only``: the leader reference, no neighbour coupling (k1 = k2 =
  0); ``off``: every UAV tracks its own planned slot, nothing exchanged is used (reference
  ``slot``, k1 = k2 = 0: independent trackers);
* disturbance — ``calm`` (config/scenario1.yaml), ``wind`` (scenario_wind.yaml: steady cross-wind
  and turbulence), ``degraded`` (scenario_degraded.yaml: one edge UAV capped below cruise),
  ``slowed leader`` (scenario_slowed_leader.yaml);
* link — ``nominal`` (τ of config/formation.yaml), ``20 % loss``, ``τ = 0.5 τ*`` and ``τ = 1.2 τ*``
  with τ* the delay margin of the flown controller (uav_agent.delay_margin.leader_follower_margin
  with the ``on`` gains).

``--safety-filter on`` flies every cell with the agents' safety filter (uav_agent.safety_filter, the
node's defaults; default off: the controller alone); ``--controllers`` and ``--links`` select part
of the grid (e.g. the filter's formation cost: ``--controllers on --links nominal``, on vs off).

Each cell is flown with ``--seeds`` seeds (the agents' loss/jitter seed and the world's
turbulence seed). Cells without any randomness (no turbulence, no loss) are flown once: every
seed would give the same numbers; the table marks them ``det.``. Runs go through
swarm_analysis.closed_loop.fly_formation (the agents' and the world's cores in lockstep, in one
process per run, ``--workers`` in parallel) for ``--duration`` simulated seconds; the formation
errors count from ``--settle`` s on (the initial transient from the start states is common to all).

Per cell: median over the seeds of the neighbour-relative and leader-relative formation RMS and
max errors (swarm_bringup.run_metrics), the minimum separation over all runs, arrivals and
collisions; and the two-sided Wilcoxon rank-sum p of ``on`` against ``off`` for the RMS errors.
Prints the table (markdown) and writes ``<out>/bench_formation.json`` and ``<out>/formation.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

import numpy as np

from swarm_analysis.closed_loop import FlightSettings, fly_formation
from swarm_analysis.provenance import code_state
from swarm_analysis.statistics import ranksum_p
from swarm_bringup import CONFIG_DIR
from swarm_bringup.cli_args import non_negative_float, positive_float, positive_int
from swarm_planner.process_tuning import compute_pool
from uav_agent.agent_core import LinkSettings
from uav_agent.delay_margin import leader_follower_margin
from uav_agent.formation_config import ConfigError, FormationConfig, load_config
from world_sim.scenario import ScenarioError, load_scenario

CONTROLLERS = ("on", "leader-only", "off")
DISTURBANCES = {"calm": "scenario1.yaml", "wind": "scenario_wind.yaml", "degraded": "scenario_degraded.yaml",
                "slowed leader": "scenario_slowed_leader.yaml"}
LINKS = ("nominal", "20 % loss", "τ = 0.5 τ*", "τ = 1.2 τ*")
METRICS = ("neighbour_relative_rms_m", "neighbour_relative_max_m", "leader_relative_rms_m", "leader_relative_max_m")


def controller_config(config: FormationConfig, controller: str) -> FormationConfig:
    """The formation config of one ablation controller (module docstring)."""
    if controller == "on":
        return config
    gains = dataclasses.replace(config.formation_gains, k1=0.0, k2=0.0)
    return dataclasses.replace(config, formation_gains=gains, reference="leader" if controller == "leader-only"
                               else "slot")


def link_settings(config: FormationConfig, link: str, tau_star: float) -> LinkSettings:
    """The agents' link settings of one ablation link condition."""
    tau = {"τ = 0.5 τ*": 0.5 * tau_star, "τ = 1.2 τ*": 1.2 * tau_star}.get(link, config.tau)
    return LinkSettings(tau=tau, loss_probability=0.2 if link == "20 % loss" else 0.0)


def fly_cell_run(scenario_path: str, formation_path: str, controller: str, link: str, seed: int,
                 duration: float, settle_time: float, safety_filter: bool = False) -> dict[str, Any]:
    """One run of the grid (a worker task): the run's summary plus its cell and seed."""
    from swarm_planner.mission.planning import plan_swarm

    scenario, config = load_scenario(scenario_path), load_config(formation_path)
    tau_star = leader_follower_margin(config.graph.laplacian, config.formation_gains, config.leader).tau
    plan = plan_swarm(scenario, method="straight")
    paths = {uav.uav_id: (uav.times, uav.waypoints) for uav in plan.uavs}
    began = time.process_time()
    summary = fly_formation(scenario, controller_config(config, controller), paths,
                            link_settings(config, link, tau_star), seed=seed, disturbance_seed=seed,
                            settings=FlightSettings(duration=duration, settle_time=settle_time,
                                                    safety_filter=safety_filter))
    summary.update(controller=controller, link=link, seed=seed, cpu_s=time.process_time() - began)
    return summary


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="swarm bench formation", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=positive_int, default=10, help="seeds per random cell (default 10)")
    parser.add_argument("--duration", type=positive_float, default=300.0,
                        help="simulated s per run (default 300; the slowed-leader window is 60-240 s)")
    parser.add_argument("--settle", type=non_negative_float, default=30.0,
                        help="simulated s before the formation errors count (default 30: the initial transient)")
    parser.add_argument("--formation", type=Path, default=CONFIG_DIR / "formation.yaml")
    parser.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=Path("results/bench"))
    parser.add_argument("--safety-filter", choices=("on", "off"), default="off",
                        help="fly every cell with the agents' safety filter (default off: the controller alone)")
    parser.add_argument("--controllers", type=_subset(CONTROLLERS), default=list(CONTROLLERS),
                        help=f"comma-separated, of {', '.join(CONTROLLERS)} (default all)")
    parser.add_argument("--links", type=_subset(LINKS), default=list(LINKS),
                        help=f"comma-separated, of {', '.join(LINKS)} (default all)")
    return parser.parse_args(argv)


def _subset(choices: tuple[str, ...]) -> Callable[[str], list[str]]:
    def parse(text: str) -> list[str]:
        items = [item.strip() for item in text.split(",") if item.strip()]
        unknown = [item for item in items if item not in choices]
        if unknown or not items:
            raise argparse.ArgumentTypeError(f"expected some of {', '.join(choices)}, got {text!r}")
        return items

    return parse


def grid(args: argparse.Namespace) -> list[tuple[str, str, str, str, int]]:
    """(disturbance, scenario path, controller, link, seed) of every run."""
    runs = []
    for disturbance, file in DISTURBANCES.items():
        path = str(CONFIG_DIR / file)
        turbulent = not load_scenario(path).disturbances.wind.calm
        for controller in args.controllers:
            for link in args.links:
                random = turbulent or link == "20 % loss"
                runs += [(disturbance, path, controller, link, seed) for seed in range(args.seeds if random else 1)]
    return runs


def summarise(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per cell: medians over seeds, extremes, and on-vs-off rank-sum p of the RMS errors."""
    cells: dict[tuple[str, str, str], list[dict]] = {}
    for run in runs:
        cells.setdefault((run["disturbance"], run["link"], run["controller"]), []).append(run)
    rows = []
    for disturbance in DISTURBANCES:
        for link in LINKS:
            for controller in CONTROLLERS:
                group = cells.get((disturbance, link, controller), [])
                if not group:
                    continue
                row: dict[str, Any] = {"disturbance": disturbance, "link": link, "controller": controller,
                                       "runs": len(group), "deterministic": len(group) == 1}
                for metric in METRICS:
                    values = np.array([r[metric] for r in group if r.get(metric) is not None], dtype=float)
                    row[metric] = float(np.median(values)) if len(values) else None
                row["min_uav_separation_m"] = min(r["min_uav_separation_m"] for r in group)
                row["arrivals"] = f"{sum(r['arrivals'] for r in group)}/{sum(len(r['uav_ids']) for r in group)}"
                row["collisions"] = sum(r["collisions"] for r in group)
                if controller == "on":
                    off = cells.get((disturbance, link, "off"), [])
                    for metric in ("neighbour_relative_rms_m", "leader_relative_rms_m"):
                        if len(group) > 1 and len(off) > 1:
                            p, _ = ranksum_p(np.array([r[metric] for r in group]), np.array([r[metric] for r in off]))
                            row[f"p_{metric}"] = p
                rows.append(row)
    return rows


def _number(value: float | None, digits: int = 1) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def table_markdown(rows: list[dict[str, Any]]) -> str:
    lines = ["| disturbance | link | controller | runs | neighbour-rel. RMS (m) | max (m) | leader-rel. RMS (m) "
             "| max (m) | p on/off (nbr, leader) | min sep. (m) | arrivals | collisions |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        p = (f"{row['p_neighbour_relative_rms_m']:.2g}, {row['p_leader_relative_rms_m']:.2g}"
             if "p_neighbour_relative_rms_m" in row else "")
        lines.append(f"| {row['disturbance']} | {row['link']} | {row['controller']} | "
                     f"{'det.' if row['deterministic'] else row['runs']} | "
                     f"{_number(row['neighbour_relative_rms_m'])} | {_number(row['neighbour_relative_max_m'])} | "
                     f"{_number(row['leader_relative_rms_m'])} | {_number(row['leader_relative_max_m'])} | {p} | "
                     f"{_number(row['min_uav_separation_m'], 0)} | {row['arrivals']} | {row['collisions']} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Fly the grid, print the table, write bench_formation.json and formation.md; 2 on bad input."""
    args = parse_args(argv)
    try:
        config = load_config(args.formation)
        runs = grid(args)
    except (ConfigError, ScenarioError) as error:
        print(f"swarm bench formation: {error}", file=sys.stderr)
        return 2
    tau_star = leader_follower_margin(config.graph.laplacian, config.formation_gains, config.leader).tau
    print(f"swarm bench formation: {len(runs)} runs of {args.duration:g} s, tau = {config.tau:g} s, "
          f"tau*_LF = {tau_star:.3f} s, {args.workers} workers", file=sys.stderr, flush=True)
    began = time.monotonic()
    results = []
    with compute_pool(args.workers) as pool:
        futures = {pool.submit(fly_cell_run, path, str(args.formation), controller, link, seed, args.duration,
                               args.settle, args.safety_filter == "on"):
                   disturbance for disturbance, path, controller, link, seed in runs}
        for done, future in enumerate(as_completed(futures), 1):
            result = future.result()
            result["disturbance"] = futures[future]
            results.append(result)
            print(f"  [{done}/{len(runs)}] {result['disturbance']}, {result['link']}, {result['controller']}, "
                  f"seed {result['seed']}: leader-rel. RMS {_number(result['leader_relative_rms_m'])} m "
                  f"({result['cpu_s']:.0f} s CPU)", file=sys.stderr, flush=True)
    rows = summarise(results)
    table = table_markdown(rows)
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    report = {"command": "./scripts/swarm bench formation " + " ".join(argv or sys.argv[1:]),
              "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
              "code": code_state(), "wall_s": time.monotonic() - began, "tau_star_lf": tau_star,
              "formation": str(args.formation), "duration_s": args.duration, "settle_s": args.settle,
              "safety_filter": args.safety_filter,
              "rows": rows, "runs": results}
    (args.out / "bench_formation.json").write_text(json.dumps(report, indent=2) + "\n")
    (args.out / "formation.md").write_text(table)
    print(f"swarm bench formation: {len(results)} runs in {report['wall_s']:.0f} s; "
          f"{args.out / 'bench_formation.json'}, {args.out / 'formation.md'}", file=sys.stderr)
    return 0
