"""The runtime benchmark's cases (``N:K:RTF[/RTF...][:TICK]``) and its generated N-UAV swarms (scenario generator)."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

from swarm_analysis.scenario_generator import generate_scenario, scenario_yaml
from swarm_bringup.run_setup import write_derived_formation
from world_sim.scenario import load_scenario

DEFAULT_CASES = "9:1:max,30:10:max,100:25:1/max"
QUICK_CASES = "9:1:max,30:10:max"
GENERATED_SEED, GENERATED_SIZE_KM = 0, 16.0  # the generated swarms: seed and route length (14.4 km to the goals)
# Planner budget of the generated swarms, deliberately below the default planning budget
# (mission.DEFAULT_*, 3 waypoints x 40 x 150): this benchmark measures the runtime, not the planner;
# one free waypoint, 20 particles, 20 iterations per UAV (and the default repair phase) give
# near-straight feasible paths for 100-200 UAVs in seconds (docs/results-planning.md, issue #24).
MAX_EXPECTED_RTF = 50.0  # sizes the simulated-time timeout of an uncapped (max) window
LIGHT_PLANNER = ("planner:n_waypoints:=1", "planner:n_particles:=20", "planner:max_iterations:=20")

def id_list(text: str) -> list[int]:
    try:
        ids = [int(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if any(i < 0 for i in ids) or len(set(ids)) != len(ids):
        raise argparse.ArgumentTypeError(f"ids must be distinct integers >= 0, got {text!r}")
    return ids


@dataclass(frozen=True)
class Case:
    """N UAVs, K agents per process, requested real-time factors (one window each), world tick."""

    n_uavs: int
    agents_per_process: int
    rtfs: tuple[float, ...]
    tick_period: float | None = None  # world_sim wall s per update/publication (None: swarm_params.yaml)

    @property
    def name(self) -> str:
        tick = "" if self.tick_period is None else f"-tick{self.tick_period:g}"
        return f"n{self.n_uavs}-k{self.agents_per_process}-rtf{'+'.join(map(rtf_label, self.rtfs))}{tick}"


def rtf_label(rtf: float) -> str:
    """``max`` for the uncapped lockstep speed (0), else the number."""
    return "max" if rtf == 0 else f"{rtf:g}"


def _positive(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(text)
    return value


def _rtf(text: str) -> float:
    return 0.0 if text == "max" else _positive(text)


def parse_cases(text: str) -> list[Case]:
    """``N:K:RTF[/RTF...][:TICK]`` items, comma-separated (e.g. ``9:1:20,100:25:1/5``)."""
    cases = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        parts = item.split(":")
        if len(parts) not in (3, 4):
            raise argparse.ArgumentTypeError(f"case {item!r}: expected N:K:RTF[/RTF...][:TICK], e.g. 100:25:1/5")
        try:
            n, k = int(parts[0]), int(parts[1])
            rtfs = tuple(_rtf(r) for r in parts[2].split("/"))
            tick = _positive(parts[3]) if len(parts) == 4 else None
        except ValueError:
            raise argparse.ArgumentTypeError(f"case {item!r}: N and K must be integers, RTF and TICK numbers > 0") \
                from None
        if n < 2 or k < 1:
            raise argparse.ArgumentTypeError(f"case {item!r}: need N >= 2 and K >= 1")
        cases.append(Case(n, min(k, n), rtfs, tick))
    if not cases:
        raise argparse.ArgumentTypeError("no case given")
    return cases


# ---- generated N-UAV scenario and its derived formation -------------------------------------------

def write_swarm_files(n: int, folder: Path) -> tuple[Path, Path]:
    """The case's scenario (``./scripts/swarm scenario --uavs n --seed 0 --size 16``) and derived formation."""
    folder.mkdir(parents=True, exist_ok=True)
    scenario_path, formation_path = folder / f"swarm{n}.yaml", folder / f"formation{n}.yaml"
    command = f"./scripts/swarm scenario --uavs {n} --seed {GENERATED_SEED} --size {GENERATED_SIZE_KM:g}"
    scenario_path.write_text(scenario_yaml(generate_scenario(n, GENERATED_SEED, GENERATED_SIZE_KM).scenario, command))
    write_derived_formation(load_scenario(scenario_path), formation_path)  # (RunError: a ValueError)
    return scenario_path, formation_path
