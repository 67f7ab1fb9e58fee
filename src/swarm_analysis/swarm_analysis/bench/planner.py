"""Benchmark the swarm planner: time of one 9-UAV plan and of one vectorized fitness evaluation.

    python -m swarm_analysis.bench.planner --scenarios config/scenario1.yaml,config/scenario2.yaml \
        --methods pso,vppso,fovppso --seeds 3 --out results/bench

What is measured, and how:

* Plan time — one call of ``swarm_planner.mission.plan_swarm(scenario, method=..., seed=...)`` with
  the default budget of plan_swarm (DEFAULT_WAYPOINTS free waypoints, DEFAULT_PARTICLES particles,
  DEFAULT_ITERATIONS iterations per UAV; the planner node's config/swarm_params.yaml may use a
  different iteration budget), for every scenario × method × seed 0..seeds-1, in-process and
  sequentially. Wall time (time.perf_counter) and the process CPU time (time.process_time, all
  threads) around the call are recorded, so a busy machine shows up as wall ≫ CPU. The seconds
  per UAV, total fitness (Eq. 3) and feasibility of each plan are kept too.
* One fitness evaluation — ``evaluate_paths(coder.decode(X), context)`` for a whole swarm X of
  ``--particles`` random decision vectors (default 40, inside the optimizer's bounds), timed over
  ``--repeats`` calls (median and min), for the first UAV in priority order (terrain and
  obstacles only) and for the last (plus the timed paths of all others as moving obstacles, the
  most expensive case). The same particles evaluated one at a time (``--particles`` calls of one
  row) give the cost of a non-vectorized objective for comparison.
* One call per iteration — during one short plan (scenario 1, FO-VPPSO, ``--count-iters``
  iterations) the planner's ``evaluate_paths`` is wrapped by a counter (in this process only),
  which reports how many calls each optimizer iteration makes and how many rows each call has.

Prints progress on stderr, a table on stdout, and writes ``<out>/bench_planner.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from swarm_analysis.provenance import code_state
from swarm_bringup import CONFIG_DIR
from swarm_bringup.cli_args import positive_int
from swarm_planner.mission import planning
from swarm_planner.mission.encoding import ENCODINGS
from swarm_planner.mission.evaluation import MissionContext, evaluate_paths
from swarm_planner.mission.planning import DEFAULT_ITERATIONS, DEFAULT_PARTICLES, DEFAULT_WAYPOINTS, plan_swarm
from swarm_planner.optim import METHODS
from world_sim.scenario import ScenarioError, load_scenario

DEFAULT_SCENARIOS = (CONFIG_DIR / "scenario1.yaml", CONFIG_DIR / "scenario2.yaml")
PLAN_METHODS = ("pso", "vppso", "fovppso")




def _particles(text: str) -> int:
    value = positive_int(text)
    if value < 2:
        raise argparse.ArgumentTypeError(f"must be >= 2, got {value}")
    return value


def _methods(text: str) -> list[str]:
    items = [item.strip() for item in text.split(",") if item.strip()]
    unknown = [item for item in items if item not in PLAN_METHODS or item not in METHODS]
    if not items or unknown:
        raise argparse.ArgumentTypeError(f"unknown {unknown or text!r}; choose from {','.join(PLAN_METHODS)}")
    return list(dict.fromkeys(items))


def _scenarios(text: str) -> list[Path]:
    paths = [Path(item.strip()) for item in text.split(",") if item.strip()]
    missing = [str(p) for p in paths if not p.is_file()]
    if not paths or missing:
        raise argparse.ArgumentTypeError(f"no such scenario file: {', '.join(missing) or text!r}")
    return paths


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options; invalid values print the usage and exit with status 2."""
    parser = argparse.ArgumentParser(prog="swarm bench planner", description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=_scenarios, default=list(DEFAULT_SCENARIOS),
                        help="comma-separated scenario YAML files (default config/scenario1.yaml,scenario2.yaml)")
    parser.add_argument("--methods", type=_methods, default=list(PLAN_METHODS),
                        help="comma-separated optimizers (default pso,vppso,fovppso)")
    parser.add_argument("--seeds", type=positive_int, default=3, help="plans per scenario and method, "
                        "seeds 0..N-1 (default 3)")
    parser.add_argument("--particles", type=_particles, default=DEFAULT_PARTICLES,
                        help=f"swarm size of the fitness-evaluation timing (default {DEFAULT_PARTICLES})")
    parser.add_argument("--repeats", type=positive_int, default=50,
                        help="repetitions of the fitness-evaluation timing (default 50)")
    parser.add_argument("--count-iters", type=positive_int, default=5,
                        help="iterations of the plan whose evaluate_paths calls are counted (default 5)")
    parser.add_argument("--quick", action="store_true", help="one seed, scenario 1 only, 10 timing repeats")
    parser.add_argument("--out", type=Path, default=Path("results") / "bench",
                        help="output folder of bench_planner.json (default results/bench)")
    args = parser.parse_args(argv)
    if args.quick:
        args.seeds, args.scenarios, args.repeats = 1, args.scenarios[:1], min(args.repeats, 10)
    return args


def _timed(call: Any) -> tuple[Any, float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    result = call()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def time_plans(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every scenario × method × seed: wall and CPU seconds of one plan_swarm call, with its outcome."""
    runs = []
    total = len(args.scenarios) * len(args.methods) * args.seeds
    for path in args.scenarios:
        scenario = load_scenario(path)
        for method in args.methods:
            for seed in range(args.seeds):
                plan, wall, cpu = _timed(lambda s=scenario, m=method, k=seed: plan_swarm(s, method=m, seed=k))
                runs.append({
                    "scenario": scenario.name, "method": method, "seed": seed, "n_uavs": scenario.n_uavs,
                    "wall_s": wall, "cpu_s": cpu, "per_uav_wall_s": [u.wall_time for u in plan.uavs],
                    "total_fitness": plan.total_fitness, "feasible": plan.feasible,
                    "nfev": int(sum(u.nfev for u in plan.uavs)), "nit": int(sum(u.nit for u in plan.uavs)),
                })
                print(f"  [{len(runs)}/{total}] {scenario.name} {method:<8} seed {seed}: {wall:6.2f} s wall, "
                      f"{cpu:6.2f} s CPU, F = {plan.total_fitness:.4g}, feasible {plan.feasible}",
                      file=sys.stderr, flush=True)
    return runs


def plan_table(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean/std/min/max of wall and CPU seconds per scenario and method."""
    rows = []
    for key in dict.fromkeys((r["scenario"], r["method"]) for r in runs):
        group = [r for r in runs if (r["scenario"], r["method"]) == key]
        wall = np.array([r["wall_s"] for r in group])
        cpu = np.array([r["cpu_s"] for r in group])
        rows.append({
            "scenario": key[0], "method": key[1], "runs": len(group),
            "wall_mean_s": float(wall.mean()), "wall_std_s": float(wall.std(ddof=1)) if len(wall) > 1 else 0.0,
            "wall_min_s": float(wall.min()), "wall_max_s": float(wall.max()), "cpu_mean_s": float(cpu.mean()),
            "fitness_mean": float(np.mean([r["total_fitness"] for r in group])),
            "feasible": f"{sum(r['feasible'] for r in group)}/{len(group)}",
        })
    return rows


def _median_call(call: Any, repeats: int) -> tuple[float, float]:
    call()  # warm-up (first-touch allocations, lazy imports)
    samples = []
    for _ in range(repeats):
        began = time.perf_counter()
        call()
        samples.append(time.perf_counter() - began)
    return statistics.median(samples), min(samples)


def time_fitness(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Seconds of one vectorized evaluation of a whole swarm vs one row at a time, per scenario."""
    rows = []
    for path in args.scenarios:
        scenario = load_scenario(path)
        base = MissionContext.from_scenario(scenario)
        coders = [ENCODINGS["line"](scenario.starts[i], scenario.goals[i], DEFAULT_WAYPOINTS, scenario.flying_range)
                  for i in range(scenario.n_uavs)]
        others = [base.timed(coder.straight()) for coder in coders[:-1]]
        for label, coder, context in (("first UAV (no others)", coders[0], base),
                                      (f"last UAV (+{len(others)} moving others)", coders[-1],
                                       base.with_others(others))):
            bounds = coder.bounds
            rng = np.random.default_rng(0)
            x = bounds[:, 0] + rng.random((args.particles, len(bounds))) * (bounds[:, 1] - bounds[:, 0])
            paths = coder.decode(x)
            vector, vector_min = _median_call(lambda p=paths, c=context: evaluate_paths(p, c), args.repeats)
            single, single_min = _median_call(
                lambda p=paths, c=context: [evaluate_paths(p[i:i + 1], c) for i in range(len(p))],
                max(1, args.repeats // 5))
            rows.append({
                "scenario": scenario.name, "case": label, "particles": args.particles,
                "dimension": len(bounds), "vectorized_call_s": vector, "vectorized_call_min_s": vector_min,
                "per_particle_s": vector / args.particles, "one_row_calls_s": single,
                "one_row_calls_min_s": single_min, "speed_up": single / vector,
            })
            print(f"  fitness {scenario.name} {label}: one call of {args.particles} rows {vector * 1e3:.2f} ms, "
                  f"{args.particles} one-row calls {single * 1e3:.1f} ms", file=sys.stderr, flush=True)
    return rows


def count_calls(args: argparse.Namespace) -> dict[str, Any]:
    """evaluate_paths calls per optimizer iteration (and rows per call) during one short plan."""
    scenario = load_scenario(args.scenarios[0])
    calls: Counter[int] = Counter()
    original = planning.evaluate_paths

    def counting(paths: Any, context: MissionContext) -> Any:
        calls[len(paths)] += 1
        return original(paths, context)

    planning.evaluate_paths = counting
    try:
        plan = plan_swarm(scenario, method="fovppso", seed=0, max_iter=args.count_iters)
    finally:
        planning.evaluate_paths = original
    iterations = int(sum(u.nit for u in plan.uavs))
    # minimize evaluates the initial swarm, then the swarm once per iteration: nfev / particles swarms
    evaluations = int(sum(u.nfev for u in plan.uavs)) // DEFAULT_PARTICLES
    full = calls.get(DEFAULT_PARTICLES, 0)
    result = {
        "scenario": scenario.name, "method": "fovppso", "max_iter": args.count_iters, "n_uavs": scenario.n_uavs,
        "particles": DEFAULT_PARTICLES, "iterations": iterations, "nfev": int(sum(u.nfev for u in plan.uavs)),
        "calls_by_rows": {str(k): v for k, v in sorted(calls.items())},
        "swarm_evaluations": evaluations, "full_swarm_calls": full,
        "full_swarm_calls_per_evaluation": full / evaluations,
    }
    print(f"  counted: {evaluations} swarm evaluations ({iterations} iterations) -> {full} calls of "
          f"{DEFAULT_PARTICLES} rows; all calls by rows {dict(sorted(calls.items()))}", file=sys.stderr, flush=True)
    return result


def text_report(report: dict[str, Any]) -> str:
    lines = [f"plan time, one {report['plans'][0]['n_uavs'] if report['plans'] else '?'}-UAV plan "
             f"(K={DEFAULT_WAYPOINTS}, {DEFAULT_PARTICLES} particles, {DEFAULT_ITERATIONS} iterations per UAV)"]
    header = (f"{'scenario':<11}{'method':<9}{'runs':>5}{'wall mean':>11}{'std':>7}{'min':>8}{'max':>8}"
              f"{'CPU mean':>10}{'F mean':>9}  feasible")
    lines += [header, "-" * len(header)]
    for r in report["plan_table"]:
        lines.append(f"{r['scenario']:<11}{r['method']:<9}{r['runs']:>5}{r['wall_mean_s']:>10.2f}s{r['wall_std_s']:>6.2f}s"
                     f"{r['wall_min_s']:>7.2f}s{r['wall_max_s']:>7.2f}s{r['cpu_mean_s']:>9.2f}s"
                     f"{r['fitness_mean']:>9.3f}  {r['feasible']}")
    lines += ["", "one fitness evaluation of a whole swarm (evaluate_paths, median)"]
    header = f"{'scenario':<11}{'case':<30}{'rows':>5}{'1 call':>10}{'per row':>10}{'rows one by one':>17}{'gain':>7}"
    lines += [header, "-" * len(header)]
    for r in report["fitness"]:
        lines.append(f"{r['scenario']:<11}{r['case']:<30}{r['particles']:>5}{r['vectorized_call_s'] * 1e3:>8.2f}ms"
                     f"{r['per_particle_s'] * 1e6:>8.0f}us{r['one_row_calls_s'] * 1e3:>15.1f}ms{r['speed_up']:>6.1f}x")
    c = report["calls"]
    lines += ["", f"calls per iteration ({c['scenario']}, {c['method']}, {c['max_iter']} iterations x "
              f"{c['n_uavs']} UAVs):"
              f" {c['full_swarm_calls']} calls of {c['particles']} rows for {c['swarm_evaluations']} swarm evaluations "
              f"({c['iterations']} iterations + initial swarms; "
              f"{c['full_swarm_calls_per_evaluation']:.2f} call per swarm evaluation); "
              f"all calls by rows {c['calls_by_rows']}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the planner benchmark, print the tables, write <out>/bench_planner.json; return 0."""
    args = parse_args(argv)
    try:
        scenarios = [load_scenario(p) for p in args.scenarios]
    except ScenarioError as error:
        print(f"bench_planner: {error}", file=sys.stderr)
        return 2
    began, code = time.perf_counter(), code_state()
    print(f"bench_planner: {', '.join(s.name for s in scenarios)} x {','.join(args.methods)} x {args.seeds} seeds "
          f"(defaults: K={DEFAULT_WAYPOINTS}, {DEFAULT_PARTICLES} particles, {DEFAULT_ITERATIONS} iterations/UAV)",
          file=sys.stderr, flush=True)
    load_before = os.getloadavg()
    fitness = time_fitness(args)
    calls = count_calls(args)
    runs = time_plans(args)
    report = {
        "config": {"scenarios": [str(p) for p in args.scenarios], "methods": args.methods, "seeds": args.seeds,
                   "n_waypoints": DEFAULT_WAYPOINTS, "n_particles": DEFAULT_PARTICLES,
                   "max_iter": DEFAULT_ITERATIONS, "fitness_particles": args.particles, "repeats": args.repeats},
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "numpy": np.__version__, "loadavg_before": load_before, "loadavg_after": os.getloadavg()},
        "code": code, "plan_table": plan_table(runs), "plans": runs, "fitness": fitness, "calls": calls,
        "wall_time_s": time.perf_counter() - began,
    }
    print(text_report(report))
    print(f"load average before/after: {load_before[0]:.2f} / {report['machine']['loadavg_after'][0]:.2f} "
          f"on {os.cpu_count()} CPUs; total {report['wall_time_s']:.1f} s")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_planner.json").write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out / 'bench_planner.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
