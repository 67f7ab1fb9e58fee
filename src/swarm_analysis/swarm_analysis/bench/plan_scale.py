"""Planning at scale (issue #24): feasibility and plan time against N and pattern, with and without repair.

    ./scripts/swarm bench plan-scale --cases line:30:30:0,crossing:30:30:0 [--repair-budget X ...] --out F.json

Each case ``pattern:N:size_km:seed`` is generated (swarm_analysis.scenario_generator, with its feasible
witness) and planned once per repair budget with FO-VPPSO at the default planning budget
(mission.DEFAULT_*: 3 waypoints, 40 particles x 150 iterations, 1 attempt) and the planner node's
FO-VPPSO options and 100 m safety margin. Printed and written: feasible UAVs, plan wall and CPU
time, per-UAV time, the repair's evaluations, runs (delay, own, yield) and departure delays, the
infeasible UAVs' first violation, and a machine-speed calibration (a bare numpy PSO loop,
bench.throughput.floor_pso, best of 3) taken before and after every case, so figures of one
sitting compare.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from swarm_analysis.bench.throughput import best_time, floor_pso
from swarm_analysis.provenance import code_state
from swarm_analysis.scenario_generator import PATTERNS, generate_scenario
from swarm_planner.mission import (
    DEFAULT_REPAIR_BUDGET,
    DEFAULT_WAYPOINTS,
    MissionContext,
    SwarmPlan,
    TimedPath,
    evaluate_paths,
    plan_swarm,
    sample_legs,
    sample_times,
)
from swarm_planner.mission.costs import uav_separation
from swarm_planner.mission.encoding import LineOffsetEncoding
from swarm_planner.optim import parse_options
from swarm_planner.plan_jobs import replan_inputs, with_margin
from swarm_planner.planner_parameters import PARAMETERS
from swarm_planner.replan_policy import MIN_REPLAN_LEAD
from world_sim.scenario import Scenario, parse_scenario


def calibration() -> float:
    """s of a fixed numpy PSO loop (30-D, 40 particles, 200 iterations), best of 3."""
    return best_time(lambda: floor_pso(30, 40, 200, 0), 3)


def parse_case(text: str) -> tuple[str, int, float, int]:
    pattern, uavs, size, seed = text.split(":")
    if pattern not in PATTERNS:
        raise argparse.ArgumentTypeError(f"pattern must be one of {', '.join(PATTERNS)}, got {pattern!r}")
    return pattern, int(uavs), float(size), int(seed)


def replan_time(plan: SwarmPlan, original: Scenario, planning: Scenario, count: int, options: Any) -> float:
    """Wall s of the planner node's replan of the ``count`` UAVs in the middle of the swarm (priority order)
    from a quarter of the first arrival time, against every other UAV's path (plan_jobs.replan_inputs)."""
    middle = len(plan.uavs) // 2
    ids = [uav.uav_id for uav in plan.uavs[max(0, middle - count // 2):][:count]]
    start = 0.25 * min(uav.times[-1] for uav in plan.uavs)
    inputs = replan_inputs(plan, ids, start, original, planning, MIN_REPLAN_LEAD)
    assert inputs is not None
    began = time.perf_counter()
    plan_swarm(inputs.scenario, method=plan.method, seed=plan.seed + 1, starts=inputs.starts, start_time=start,
               others=inputs.others, other_ids=inputs.other_ids, initial_paths=inputs.initial_paths,
               max_iter=int(PARAMETERS["replan_iterations"].default),
               attempts=int(PARAMETERS["replan_attempts"].default), options=options)
    return time.perf_counter() - began


def evaluation_profile(scenario: Scenario, repeats: int = 10) -> dict[str, dict[str, float]]:
    """ms of one 40-particle objective evaluation of the middle UAV against every other UAV's straight path,
    and of its terrain and separation parts, for particles near the line (late iterations, offsets 0.01)
    and spread over the world (early, 0.3; in units of the flying range)."""
    rng = np.random.default_rng(0)
    middle = scenario.n_uavs // 2
    coder = LineOffsetEncoding(scenario.starts[middle], scenario.goals[middle], DEFAULT_WAYPOINTS,
                               scenario.flying_range)
    others = [TimedPath.from_waypoints(coder.__class__(start, goal, DEFAULT_WAYPOINTS, scenario.flying_range)
                                       .straight(), scenario.cruise_speed)
              for k, (start, goal) in enumerate(zip(scenario.starts, scenario.goals, strict=True)) if k != middle]
    context = MissionContext.from_scenario(scenario, others=others)
    profile = {}
    for label, spread in (("late", 0.01), ("early", 0.3)):
        offsets = np.clip(rng.normal(0.0, spread, (40, coder.dimension)), coder.bounds[:, 0], coder.bounds[:, 1])
        paths = coder.decode(offsets)
        samples = sample_legs(paths, scenario.cost.samples_per_leg)
        times = sample_times(paths, scenario.cost.samples_per_leg, scenario.cruise_speed)
        parts: dict[str, Callable[[], object]] = {
            "total": partial(evaluate_paths, paths, context),
            "terrain": partial(scenario.terrain.clearance, samples),
            "separation": partial(uav_separation, paths, samples, times, context.other_paths, scenario.safety.uav)}
        profile[label] = {name: 1e3 * best_time(run, repeats) for name, run in parts.items()}
    return profile


def run_case(pattern: str, uavs: int, size: float, seed: int, budget: float, length_unit: str = "km",
             algorithm: str = "fovppso", replan: int = 0, sizes: tuple[int, int, int] | None = None) -> dict[str, Any]:
    """Generate and plan one case with ``algorithm`` (f_LE in ``length_unit``), then time a replan of
    ``replan`` UAVs (0: none); ``sizes``: (waypoints, particles, iterations) instead of the defaults."""
    generated = generate_scenario(uavs, seed, size, pattern=pattern)
    generated.scenario["cost"]["length_unit"] = length_unit
    original = parse_scenario(generated.scenario, "generated")
    scenario = with_margin(original, float(PARAMETERS["safety_margin"].default))
    options = parse_options(algorithm, str(PARAMETERS[f"{algorithm}_options"].default))
    cpu = time.process_time()
    budget_of = {} if sizes is None else dict(zip(("n_waypoints", "n_particles", "max_iter"), sizes, strict=True))
    plan = plan_swarm(scenario, method=algorithm, seed=seed, options=options, repair_budget=budget, **budget_of)
    cpu = time.process_time() - cpu
    infeasible = [uav for uav in plan.uavs if not uav.feasible]
    repaired = plan.repair.evaluations if plan.repair else 0
    return {"algorithm": algorithm, "pattern": pattern, "uavs": uavs, "size_km": size, "seed": seed,
            "repair_budget": budget, "length_cost_unit": length_unit,
            "feasible_uavs": len(plan.uavs) - len(infeasible), "wall_s": plan.wall_time, "cpu_s": cpu,
            "wall_per_uav_s": plan.wall_time / uavs,
            "priority_evaluations": sum(uav.nfev for uav in plan.uavs) - repaired, "repair_evaluations": repaired,
            "infeasible_before_repair": len(plan.repair.infeasible_before) if plan.repair else len(infeasible),
            "departure_delays_s": {str(uav.uav_id): delay for uav, delay in
                                   zip(plan.uavs, plan.repair.departure_delays, strict=True) if delay}
            if plan.repair else {},
            "repair_runs": {reason: sum(step.reason == reason for step in plan.repair.steps)
                            for reason in ("delay", "own", "yield")} if plan.repair else {},
            "first_violations": {str(uav.uav_id): uav.cost.violations[0].describe() for uav in infeasible
                                 if uav.cost.violations},
            "evaluation_ms": evaluation_profile(scenario),
            "replanned_uavs": replan, "replan_wall_s": replan_time(plan, original, scenario, replan, options)
            if replan else None}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="./scripts/swarm bench plan-scale", description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=lambda text: [parse_case(c) for c in text.split(",")], required=True,
                        help="comma-separated pattern:N:size_km:seed")
    parser.add_argument("--repair-budget", type=float, action="append", default=None,
                        help=f"repair budgets to compare (repeatable; default {DEFAULT_REPAIR_BUDGET:g})")
    parser.add_argument("--algorithms", type=lambda text: text.split(","), default=["fovppso"],
                        help="comma-separated optimizers of swarm_planner.optim (default fovppso)")
    parser.add_argument("--replan", type=int, default=0, metavar="K",
                        help="also time a replan of K UAVs in the middle of the swarm (the node's replan budget)")
    parser.add_argument("--budget", type=lambda text: tuple(int(v) for v in text.split("x")), default=None,
                        metavar="KxPxT", help="waypoints x particles x iterations per UAV instead of the default "
                        "planning budget (e.g. 1x20x20: the runtime benchmark's light planner)")
    parser.add_argument("--length-cost-unit", choices=("km", "m"), default="km",
                        help="f_LE's unit (the generator's km; m: as generated scenarios were before issue #24)")
    parser.add_argument("--out", type=Path, required=True, help="JSON file to write")
    args = parser.parse_args(argv)
    budgets = args.repair_budget or [DEFAULT_REPAIR_BUDGET]
    rows = []
    print(f"{'algorithm':<10}{'case':<26}{'repair':>7}{'feasible':>10}{'wall s':>9}{'s/UAV':>8}{'repair ev':>11}"
          f"{'calib ms':>10}")
    for (pattern, uavs, size, seed), algorithm, budget in itertools.product(args.cases, args.algorithms, budgets):
        before = calibration()
        row = run_case(pattern, uavs, size, seed, budget, args.length_cost_unit, algorithm, args.replan,
                       args.budget)
        row["budget"] = args.budget
        row["calibration_s"] = [before, calibration()]
        rows.append(row)
        case = f"{pattern}:{uavs}:{size:g}:{seed}"
        print(f"{algorithm:<10}{case:<26}{budget:>7g}{row['feasible_uavs']:>5}/{uavs:<4}"
              f"{row['wall_s']:>9.1f}{row['wall_per_uav_s']:>8.2f}{row['repair_evaluations']:>11}"
              f"{1e3 * before:>10.0f}" + (f"  replan {row['replan_wall_s']:.1f} s" if args.replan else ""), flush=True)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"code": code_state(), "rows": rows}, indent=2))
    return 0
