"""Offline planning campaign: every algorithm x every seed on one scenario, with statistics and figures.

    python -m swarm_analysis.campaign_table6 --scenario config/scenario1.yaml --algorithms pso,vppso,fovppso \
        --seeds 30 --out results/campaign_s1 [--iterations N --particles N --waypoints K --encoding E]

Seeds are 0 .. seeds-1; run (algorithm, seed) plans the whole swarm with plan_swarm (wall and
process CPU time are both recorded: on a loaded machine the wall time is noisy). Writes to
--out: summary.json (per-algorithm mean/std/median/min/max of each metric over the seeds,
paired Wilcoxon signed-rank p-values and % improvement of FO-VPPSO against every other
algorithm, the straight-line lower bound of the total flight length), runs.json (every run's
plan), table6.md (the paper-style comparison beside the paper's Table 6) and PNG figures.
Bad arguments or a bad scenario print one message and exit with code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from matplotlib.figure import Figure
from scipy.stats import wilcoxon

from swarm_analysis import figures
from swarm_bringup.cli_args import integer_at_least, non_negative_float
from swarm_planner.mission import (
    DEFAULT_ITERATIONS,
    DEFAULT_PARTICLES,
    DEFAULT_REPAIR_BUDGET,
    DEFAULT_WAYPOINTS,
    SwarmPlan,
    plan_swarm,
)
from swarm_planner.mission.encoding import ENCODINGS
from swarm_planner.optim import METHOD_NAMES, METHODS, parse_options
from world_sim.scenario import Scenario, ScenarioError, load_scenario

REFERENCE = "fovppso"
# metric -> (label, True if lower is better)
METRICS: dict[str, tuple[str, bool]] = {
    "total_length_km": ("Total flight length (km)", True),
    "terrain_cost": ("Mountain terrain cost (sum f_TR)", True),
    "collision_cost": ("Collision cost (sum f_CO)", True),
    "constraint_penalty": ("Constraint penalty", True),
    "total_fitness": ("Total fitness F (Eq. 3)", True),
    "feasible": ("Feasible fraction", False),
    "feasible_uavs": ("Feasible UAVs", False),
    "repair_evaluations": ("Repair evaluations", True),
    "wall_time_s": ("Planning wall time (s)", True),
    "cpu_time_s": ("Planning CPU time (s)", True),
}
# Paper Table 6, copied: row -> (total flight length km, mountain terrain cost, collision cost,
# FO-VPPSO improvement vs PSO, vs VPPSO).
PAPER_TABLE6 = [
    ("Minimum flight length", "213.1238 km", "8.8504", "0.9253", "29.05%", "2.26%"),
    ("Mountain terrain cost", "154.6367 km", "7.5153", "0.5971", "16.46%", "1.60%"),
    ("Collision avoidance cost", "151.152 km", "7.3954", "0.4082", "55.88%", "31.63%"),
]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"campaign: error: {message}\n")


def _algorithms(text: str) -> list[str]:
    names = [name.strip().lower() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in METHODS]
    if not names or unknown:
        raise argparse.ArgumentTypeError(f"unknown algorithm(s) {unknown or [text]}; choose from "
                                         f"{','.join(METHODS)}")
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"duplicate algorithm in {text!r}")
    return names


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m swarm_analysis.campaign_table6",
                     description="Plan a scenario with several algorithms and seeds; statistics and figures.")
    parser.add_argument("--scenario", required=True, help="scenario YAML file")
    parser.add_argument("--algorithms", type=_algorithms, default=["pso", "vppso", "fovppso"],
                        help=f"comma-separated algorithms of {','.join(METHODS)} (default: pso,vppso,fovppso)")
    parser.add_argument("--seeds", type=integer_at_least(1), default=30, help="number of seeds 0..N-1 (default 30)")
    parser.add_argument("--out", required=True, type=Path, help="output directory (created)")
    parser.add_argument("--iterations", type=integer_at_least(1), default=DEFAULT_ITERATIONS,
                        help=f"optimizer iterations per UAV (default {DEFAULT_ITERATIONS})")
    parser.add_argument("--particles", type=integer_at_least(2), default=DEFAULT_PARTICLES,
                        help=f"particles per UAV (default {DEFAULT_PARTICLES})")
    parser.add_argument("--waypoints", type=integer_at_least(1), default=DEFAULT_WAYPOINTS,
                        help=f"free waypoints per path (default {DEFAULT_WAYPOINTS})")
    parser.add_argument("--repair-budget", type=non_negative_float, default=DEFAULT_REPAIR_BUDGET, metavar="X",
                        help="repair evaluations at most, as a multiple of the priority pass's (default "
                             f"{DEFAULT_REPAIR_BUDGET:g}; 0: the priority pass alone, as before issue #24)")
    parser.add_argument("--encoding", choices=sorted(ENCODINGS), default="line",
                        help="decision-vector encoding of the waypoints (default line)")
    parser.add_argument("--options", action="append", default=[], type=_method_options, metavar="METHOD:K=V,...",
                        help="optimizer settings of one algorithm, e.g. fovppso:inertia=scaled,beta_rule=shortfall "
                             "(repeatable)")
    return parser


def _method_options(text: str) -> tuple[str, dict]:
    method, sep, settings = text.partition(":")
    try:
        if not sep:
            raise ValueError("expected METHOD:key=value,...")
        return method, parse_options(method, settings)
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"{text!r}: {error}") from None


def straight_line_bound(scenario: Scenario) -> float:
    """Lower bound (m) of the swarm's total flight length: sum of straight start-goal distances."""
    return float(np.linalg.norm(scenario.goals - scenario.starts, axis=1).sum())


def run_metrics(plan: SwarmPlan, cpu_time: float) -> dict[str, float]:
    """The campaign's metrics of one swarm plan that took ``cpu_time`` s of CPU."""
    return {
        "total_length_km": plan.total("length") / 1000.0,
        "terrain_cost": plan.total("f_tr"),
        "collision_cost": plan.total("f_co"),
        "constraint_penalty": plan.total("constraint_penalty"),
        "total_fitness": plan.total_fitness,
        "feasible": float(plan.feasible),
        "feasible_uavs": float(sum(uav.feasible for uav in plan.uavs)),
        "repair_evaluations": float(0 if plan.repair is None else plan.repair.evaluations),
        "wall_time_s": plan.wall_time,
        "cpu_time_s": cpu_time,
    }


def paired_wilcoxon(a: Sequence[float], b: Sequence[float]) -> float | None:
    """Two-sided Wilcoxon signed-rank p-value of paired samples; 1 if all differences are 0."""
    differences = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if np.all(differences == 0):
        return 1.0
    if len(differences) < 2:
        return None
    p_value = float(wilcoxon(differences).pvalue)
    return p_value if math.isfinite(p_value) else None


def improvement_percent(reference: float, value: float, lower_is_better: bool) -> float | None:
    """How much better ``value`` is than ``reference``, in % of |reference| (None if reference is 0)."""
    if reference == 0:
        return None
    gain = (reference - value) if lower_is_better else (value - reference)
    return 100.0 * gain / abs(reference)


def summarize(per_seed: dict[str, dict[str, list[float]]]) -> dict[str, Any]:
    """Statistics over seeds per algorithm, and FO-VPPSO against the others (paired by seed)."""
    stats = {
        algorithm: {metric: {"mean": float(np.mean(values)), "std": float(np.std(values)),
                             "median": float(np.median(values)), "min": float(np.min(values)),
                             "max": float(np.max(values))}
                    for metric, values in metrics.items()}
        for algorithm, metrics in per_seed.items()
    }
    comparisons: dict[str, Any] = {}
    if REFERENCE in per_seed:
        for other in per_seed:
            if other == REFERENCE:
                continue
            comparisons[f"{REFERENCE}_vs_{other}"] = {
                metric: {
                    "p_value": paired_wilcoxon(per_seed[REFERENCE][metric], per_seed[other][metric]),
                    "improvement_percent": improvement_percent(stats[other][metric]["mean"],
                                                               stats[REFERENCE][metric]["mean"], lower),
                }
                for metric, (_, lower) in METRICS.items()
            }
    return {"statistics": stats, "comparisons": comparisons}


def _format(value: float | None, digits: int = 3) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def table6_markdown(scenario: Scenario, summary: dict[str, Any], settings: dict[str, Any]) -> str:
    """The paper-style comparison table, our statistics beside the paper's Table 6."""
    stats, comparisons = summary["statistics"], summary["comparisons"]
    lines = [
        f"# {scenario.name}: algorithm comparison (paper Table 6 style)",
        "",
        f"{settings['seeds']} seeds (0..{settings['seeds'] - 1}) per algorithm; per UAV {settings['particles']} "
        f"particles x {settings['iterations']} iterations, K = {settings['waypoints']} free waypoints, "
        f"encoding '{settings['encoding']}'. Values: mean ± std (median) over seeds of the swarm totals.",
        "",
        "| Algorithm | " + " | ".join(label for label, _ in METRICS.values()) + " |",
        "|---|" + "---|" * len(METRICS),
    ]
    for algorithm, metrics in stats.items():
        cells = [f"{m['mean']:.3f} ± {m['std']:.3f} ({m['median']:.3f})" for m in metrics.values()]
        lines.append(f"| {METHOD_NAMES[algorithm]} | " + " | ".join(cells) + " |")
    if comparisons:
        lines += ["", "Improvement of FO-VPPSO (% of the other algorithm's mean; positive = FO-VPPSO better) "
                      "and two-sided paired Wilcoxon signed-rank p-value:", "",
                  "| Metric | " + " | ".join(f"vs {METHOD_NAMES[key.split('_vs_')[1]]} (%) | p" for key in comparisons)
                  + " |", "|---|" + "---|---|" * len(comparisons)]
        for metric, (label, _) in METRICS.items():
            cells = [f"{_format(c[metric]['improvement_percent'], 2)} | {_format(c[metric]['p_value'], 4)}"
                     for c in comparisons.values()]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    bound = summary["lower_bound_km"]
    lines += [
        "",
        "## Paper Table 6 (copied)",
        "",
        "| Objective function | Total flight length | Mountain terrain cost | Collision avoidance | "
        "FOVPPSO to PSO | FOVPPSO to VPPSO |",
        "|---|---|---|---|---|---|",
        *[f"| {' | '.join(row)} |" for row in PAPER_TABLE6],
        "",
        f"Note: the straight start-goal distances of this scenario sum to {bound:.1f} km, a lower bound of "
        "any swarm's total flight length. The paper's totals of 151-213 km are below the 248.8 km bound of "
        "its own Table 3 coordinates, so they cannot hold for them; compare the paper's numbers as "
        "trends only. Our terrain and collision costs depend on Q, epsilon, P_co and d_safe, which the "
        "paper does not state (see the scenario YAML).",
        "",
    ]
    return "\n".join(lines)


def _best_seed(plans: dict[int, SwarmPlan]) -> int:
    """Seed of the best plan: feasible first, then lowest total fitness."""
    return min(plans, key=lambda seed: (not plans[seed].feasible, plans[seed].total_fitness))


def write_figures(scenario: Scenario, plans: dict[str, dict[int, SwarmPlan]], out: Path) -> list[str]:
    """Every campaign figure as PNG in ``out``; returns the file names."""
    written: list[str] = []

    def save(fig: Figure, name: str) -> None:
        figures.save_figure(fig, out / name)
        written.append(name)

    horizon = max(plan.times[:, -1].max() for runs in plans.values() for plan in runs.values())
    track_times = np.linspace(0.0, horizon, 200)
    dynamic = scenario.dynamic_obstacles
    tracks = {}
    if len(dynamic):
        tracks = {"dynamic obstacle, predicted (Table 5)": dynamic.positions_at(track_times)[:, 0],
                  "dynamic obstacle, true (maneuver)": dynamic.positions_at(track_times, include_maneuvers=True)[:, 0]}
    betas: dict[str, np.ndarray] = {}
    for algorithm, runs in plans.items():
        seed = _best_seed(runs)
        plan = runs[seed]
        name = METHOD_NAMES[algorithm]
        paths = {uav.uav_id: uav.waypoints for uav in plan.uavs}
        caption = f"{scenario.name}, {name}, seed {seed}: F = {plan.total_fitness:.2f}, " \
                  f"length {plan.total('length') / 1000:.1f} km, {'feasible' if plan.feasible else 'INFEASIBLE'}"
        save(figures.plot_paths_3d(scenario.terrain, scenario.flying_range, paths,
                                   static_obstacles=scenario.static_obstacles, dynamic_tracks=tracks,
                                   title=caption), f"paths_3d_{algorithm}.png")
        for plane in ("xz", "yz"):
            save(figures.plot_projection(paths, plane, terrain=scenario.terrain, flying_range=scenario.flying_range,
                                         title=f"{scenario.name}, {name}, seed {seed}, {plane.upper()} plane"),
                 f"paths_{plane}_{algorithm}.png")
        histories = {uav.uav_id: vars(uav.history) for uav in plan.uavs}
        save(figures.plot_convergence(histories, title=f"{scenario.name}, {name}, seed {seed}: "
                                                       "best path per iteration"), f"convergence_{algorithm}.png")
        if len(dynamic) or len(scenario.static_obstacles):
            save(figures.plot_obstacles(scenario.flying_range, scenario.static_obstacles, tracks,
                                        float(dynamic.radii.max()) if len(dynamic) else 0.0, paths=paths,
                                        terrain=scenario.terrain, title=f"{scenario.name}, {name}, seed {seed}: "
                                                                        "obstacles, dynamic track, paths"),
                 f"obstacles_{algorithm}.png")
        if algorithm == REFERENCE:  # PSO and VPPSO keep β = 1
            for uav in plan.uavs:
                betas[f"{name} UAV {uav.uav_id}"] = uav.history.beta
    if betas:
        save(figures.plot_series(betas, ylabel="fractional order β", title=f"{scenario.name}: β per iteration "
                                                                          "(best seed; PSO and VPPSO: β = 1)"),
             "beta_trace.png")
    mean_fitness = {METHOD_NAMES[algorithm]: np.mean([np.sum([uav.history.fitness for uav in plan.uavs], axis=0)
                                               for plan in runs.values()], axis=0)
                    for algorithm, runs in plans.items()}
    save(figures.plot_series(mean_fitness, ylabel="mean over seeds of sum over UAVs of best fitness",
                             title=f"{scenario.name}: swarm convergence per algorithm", logy=True),
         "convergence_mean.png")
    return written


def _json_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def main(argv: list[str] | None = None) -> int:
    """Run the campaign; 0 on success, 2 for bad arguments or a bad scenario."""
    args = build_parser().parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as error:
        print(f"campaign: {error}", file=sys.stderr)
        return 2
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        print(f"campaign: cannot create --out {args.out}: {error.strerror or error}", file=sys.stderr)
        return 2
    settings = {"scenario": scenario.name, "source": scenario.source, "algorithms": args.algorithms,
                "seeds": args.seeds, "iterations": args.iterations, "particles": args.particles,
                "waypoints": args.waypoints, "encoding": args.encoding, "options": dict(args.options)}
    plans: dict[str, dict[int, SwarmPlan]] = {algorithm: {} for algorithm in args.algorithms}
    per_seed: dict[str, dict[str, list[float]]] = {a: {m: [] for m in METRICS} for a in args.algorithms}
    total_runs = len(args.algorithms) * args.seeds
    for algorithm in args.algorithms:
        for seed in range(args.seeds):
            began = time.process_time()
            plan = plan_swarm(scenario, method=algorithm, seed=seed, n_waypoints=args.waypoints,
                              n_particles=args.particles, max_iter=args.iterations, encoding=args.encoding,
                              options=dict(args.options).get(algorithm), repair_budget=args.repair_budget)
            plans[algorithm][seed] = plan
            metrics = run_metrics(plan, time.process_time() - began)
            for metric, value in metrics.items():
                per_seed[algorithm][metric].append(value)
            done = sum(len(runs) for runs in plans.values())
            feasible = sum(uav.feasible for uav in plan.uavs)
            print(f"[{done:>{len(str(total_runs))}}/{total_runs}] {algorithm:<8} seed {seed:>3}: "
                  f"F = {plan.total_fitness:8.3f}  length = {metrics['total_length_km']:7.2f} km  "
                  f"f_TR = {metrics['terrain_cost']:6.3f}  f_CO = {metrics['collision_cost']:5.1f}  "
                  f"feasible UAVs {feasible}/{len(plan.uavs)}  {plan.wall_time:5.1f} s wall "
                  f"{metrics['cpu_time_s']:5.1f} s CPU", flush=True)

    summary = {"settings": settings, "lower_bound_km": straight_line_bound(scenario) / 1000.0,
               **summarize(per_seed),
               "best_seed": {algorithm: _best_seed(runs) for algorithm, runs in plans.items()},
               "per_seed": per_seed}
    (args.out / "summary.json").write_text(json.dumps(_json_ready(summary), indent=2))
    runs = {algorithm: [plan.summary() for plan in runs.values()] for algorithm, runs in plans.items()}
    (args.out / "runs.json").write_text(json.dumps(_json_ready(runs)))
    (args.out / "table6.md").write_text(table6_markdown(scenario, summary, settings))
    written = write_figures(scenario, plans, args.out)
    print(f"campaign: wrote summary.json, runs.json, table6.md and {len(written)} figures to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
