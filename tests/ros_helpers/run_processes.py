"""The processes of a run for tests that start them one by one: from the one run description.

``describe(scenario, out, *run_options)`` is what ``swarm run SCENARIO --out OUT OPTIONS`` would
start (swarm_bringup.run_setup.plan_run); ``command``/``environment`` give a process's argv and
environment as the launcher spawns it, so a test that kills or signals single processes still
starts exactly the processes of a real run.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from swarm_bringup.launcher import build_parser
from swarm_bringup.run_description import ProcessSpec, RunDescription
from swarm_bringup.run_setup import plan_run
from world_sim.scenario import load_scenario


def describe(scenario: Path, out: Path, *options: str) -> RunDescription:
    """The run description of ``swarm run SCENARIO --out OUT OPTIONS``."""
    args = build_parser().parse_args(["run", str(scenario), "--out", str(out), *options])
    return plan_run(load_scenario(args.scenario), args)


def specs(description: RunDescription, *, monitor: bool = True) -> dict[str, ProcessSpec]:
    """Every process of the run by name (the run monitor as its own process, as under ``ros2 launch``)."""
    every = [*description.processes, *([description.monitor] if monitor else [])]
    return {spec.name: spec for spec in every}


def command(spec: ProcessSpec) -> list[str]:
    return spec.command(sys.executable)


def environment(spec: ProcessSpec, base: dict[str, str] | None = None) -> dict[str, str]:
    return {**(os.environ if base is None else base), **spec.env}
