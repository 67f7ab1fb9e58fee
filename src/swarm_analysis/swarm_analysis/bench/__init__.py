"""Benchmark dispatcher: ``./scripts/swarm bench [NAME] [args]`` (``ros2 run swarm_analysis swarm_bench``).

Without NAME (or when the first argument is an option) it runs the paper's Table 1 campaign,
``optimizers``. NAME selects one benchmark module and the remaining arguments go to its ``main(argv)``:

* ``optimizers``  — swarm_analysis.campaign_table1: the Table 1 campaign on F1–F13 (default).
* ``throughput``  — swarm_analysis.bench.throughput: optimizer wall time against a bare numpy PSO loop.
* ``planner``     — swarm_analysis.bench.planner: wall time of one 9-UAV plan, vectorized fitness call.
* ``plan-scale``  — swarm_analysis.bench.plan_scale: feasibility and plan time against N and pattern.
* ``runtime``     — swarm_analysis.bench.runtime: achieved real-time factor, CPU per agent, latency.
* ``degradation`` — swarm_analysis.bench.degradation: formation error / mission vs loss and delay.
* ``formation``   — swarm_analysis.bench.formation: controller ablation under disturbances, loss and delay.
* ``safety``      — swarm_analysis.bench.safety: the safety filter's implied encounter ranges, cost per call.

``NAME --help`` shows that benchmark's options; an unknown
NAME prints the usage on stderr and exits with status 2. The modules are imported lazily, so one benchmark's heavy
imports (rclpy, scipy) are not paid by another.
"""

from __future__ import annotations

import importlib
import sys

BENCHMARKS: dict[str, tuple[str, str]] = {
    "optimizers": ("swarm_analysis.campaign_table1", "paper Table 1 campaign on F1-F13 (the default)"),
    "throughput": ("swarm_analysis.bench.throughput", "optimizer wall time vs a bare numpy PSO loop"),
    "planner": ("swarm_analysis.bench.planner", "wall time of one 9-UAV plan per algorithm and scenario"),
    "plan-scale": ("swarm_analysis.bench.plan_scale", "feasibility and plan time vs N and pattern (generated)"),
    "runtime": ("swarm_analysis.bench.runtime", "real-time factor, CPU per agent, state->command latency"),
    "degradation": ("swarm_analysis.bench.degradation", "formation/mission under message loss and delay"),
    "formation": ("swarm_analysis.bench.formation", "formation controller ablation: consensus on/off/leader-only"),
    "safety": ("swarm_analysis.bench.safety", "safety filter: encounter ranges of its safe set, cost per call"),
}


def usage() -> str:
    lines = ["usage: ./scripts/swarm bench [NAME] [args]   (ros2 run swarm_analysis swarm_bench [NAME] [args])", "",
             "benchmarks (default: optimizers):"]
    lines += [f"  {name:<12} {text}" for name, (_, text) in BENCHMARKS.items()]
    lines += ["", "`./scripts/swarm bench NAME --help` lists the options of one benchmark."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run benchmark ``argv[0]`` (default: optimizers) with the remaining arguments; 2 on an unknown name."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    if not argv or argv[0].startswith("-"):
        argv = ["optimizers", *argv]
    name, rest = argv[0], argv[1:]
    if name not in BENCHMARKS:
        print(f"swarm bench: unknown benchmark {name!r}\n" + usage(), file=sys.stderr)
        return 2
    module = importlib.import_module(BENCHMARKS[name][0])
    try:
        code = module.main(rest)
    except SystemExit as exit_:  # argparse: --help (0) or bad arguments (2)
        code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 2)
    return int(code or 0)
