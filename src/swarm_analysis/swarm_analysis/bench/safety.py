"""The safety filter's figures (issue #25): the encounter ranges its safe set implies, and its cost per call.

    ./scripts/swarm bench safety [--out results/safety/ranges.json]

Ranges: for each encounter (two level UAVs in a flat world far from any wall) the smallest distance
at which both UAVs are still inside the safe set (uav_agent.safety_filter: the barrier the filter
reports for a zero command is >= 0), by bisection, for a cooperating pair (the turning-circle pair
barrier) and a non-cooperating one (constant-velocity prediction), at state ages 0, 0.5 and 2 s.
Cost: the median wall time of one ``SafetyFilter.filter`` call with nothing in reach, with one
cooperating UAV head-on at 2.5 km (in reach, not binding) and at 1 km (binding: the command is
changed), beside the machine calibration of bench.plan_scale.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from swarm_analysis.bench.plan_scale import calibration
from swarm_analysis.provenance import code_state
from uav_agent.safety_filter import Hazards, SafetyFilter, SafetySettings, Traffic
from world_sim.dynamics import FixedWingModel, FixedWingParams
from world_sim.scenario import Scenario, parse_scenario

AGES = (0.0, 0.5, 2.0)  # s, the other UAV's state age
DIAGONAL = (1 / math.sqrt(2), -1 / math.sqrt(2), 0.0)
ENCOUNTERS = (  # name, direction from UAV 0 to UAV 1, velocities (m/s)
    ("head-on, 50 + 50 m/s", (1.0, 0.0, 0.0), ((50, 0, 0), (-50, 0, 0))),
    ("head-on, 60 + 60 m/s", (1.0, 0.0, 0.0), ((60, 0, 0), (-60, 0, 0))),
    ("crossing at 90°, 50 + 50 m/s, equal time to the crossing", DIAGONAL, ((50, 0, 0), (0, 50, 0))),
    ("overtaking, 60 m/s behind 25 m/s", (1.0, 0.0, 0.0), ((60, 0, 0), (25, 0, 0))),
    ("abeam on parallel tracks, 50 m/s", (0.0, 1.0, 0.0), ((50, 0, 0), (50, 0, 0))),
)
CENTRE = np.array([20000.0, 20000.0, 1000.0])


def flat_world() -> Scenario:
    """40 x 40 km, flat, the paper's limits (500 m between UAVs), two UAVs whose ends are far away."""
    return parse_scenario({
        "name": "flat", "length_unit": "km",
        "flying_range": {"x": [0.0, 40.0], "y": [0.0, 40.0], "z": [0.0, 4.0]},
        "terrain": {"peaks": [{"height": 0.001, "centre": [0, 0], "sigma": [1, 1]}]},
        "uavs": [{"id": i, "role": "leader" if i == 0 else "follower", "start": [0.5 + i, 0.5, 0],
                  "goal": [39.5 - i, 0.5, 1.0]} for i in (0, 1)],
        "safety": {"obstacle_distance": 0.3, "uav_distance": 0.5, "terrain_clearance": 0.05, "takeoff_radius": 0.2},
        "cost": {"terrain_q": 1.0, "terrain_penalty": 50.0, "collision_penalty": 100.0, "constraint_penalty": 10.0,
                 "samples_per_leg": 20},
        "constraints": {"leg_length": [0.1, 40.0], "max_turn_angle_deg": 60, "max_climb_angle_deg": 30,
                        "max_altitude": 3.5},
        "mission": {"cruise_speed": 0.05},
    })


def pair_barrier(filters: list[SafetyFilter], positions: np.ndarray, velocities: np.ndarray, age: float,
                 cooperating: bool) -> float:
    """The smaller of the two UAVs' barriers (m) for a zero command."""
    barriers = []
    for i, flt in enumerate(filters):
        other = 1 - i
        traffic = Traffic(positions[other][None], velocities[other][None], np.array([age]), (other,),
                          np.array([cooperating]))
        barriers.append(flt.filter(positions[i], velocities[i], np.zeros(3), traffic).barrier)
    return min(barriers)


def boundary(filters: list[SafetyFilter], direction: tuple, speeds: tuple, age: float, cooperating: bool) -> float:
    """The smallest range (m, ±1) with both barriers >= 0 (bisection over 0-6 km)."""
    low, high = 0.0, 6000.0
    velocities = np.array(speeds, dtype=float)
    while high - low > 1.0:
        middle = 0.5 * (low + high)
        positions = np.stack([CENTRE, CENTRE + middle * np.array(direction)])
        if pair_barrier(filters, positions, velocities, age, cooperating) < 0:
            low = middle
        else:
            high = middle
    return high


def call_time(flt: SafetyFilter, traffic: Traffic | None, repeats: int = 300) -> float:
    """Median ms of one filter call of UAV 0 at the centre heading east with ``traffic``."""
    samples = []
    for _ in range(repeats):
        began = time.perf_counter()
        flt.filter(CENTRE, np.array([50.0, 0.0, 0.0]), np.zeros(3), traffic)
        samples.append(time.perf_counter() - began)
    return float(np.median(samples) * 1e3)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="swarm bench safety", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/safety/ranges.json"), help="JSON to write")
    args = parser.parse_args(argv)
    scenario = flat_world()
    model = FixedWingModel(FixedWingParams(climb_min=-10.0, climb_max=10.0, cruise_speed=scenario.cruise_speed))
    filters = [SafetyFilter(Hazards.of(scenario, i), model, SafetySettings(), 0.1, i) for i in (0, 1)]
    calibrations = [calibration()]
    rows: list[dict[str, Any]] = []
    for cooperating in (True, False):
        print(f"\n| encounter ({'cooperating' if cooperating else 'non-cooperating'}) | "
              + " | ".join(f"age {age:g} s" for age in AGES) + " |")
        print("|---|" + "---|" * len(AGES))
        for name, direction, speeds in ENCOUNTERS:
            ranges = [boundary(filters, direction, speeds, age, cooperating) for age in AGES]
            rows.append({"encounter": name, "cooperating": cooperating, "ages_s": list(AGES), "range_m": ranges})
            print(f"| {name} | " + " | ".join(f"{r:.0f} m" for r in ranges) + " |", flush=True)
    def head_on(gap: float) -> Traffic:
        return Traffic((CENTRE + np.array([gap, 0.0, 0.0]))[None], np.array([[-50.0, 0.0, 0.0]]), np.zeros(1), (1,),
                       np.ones(1, bool))

    cost = {"nothing_in_reach_ms": call_time(filters[0], None),
            "one_cooperating_uav_far_ms": call_time(filters[0], head_on(2500.0)),
            "one_cooperating_uav_binding_ms": call_time(filters[0], head_on(1000.0))}
    calibrations.append(calibration())
    print(f"\nfilter call: {cost['nothing_in_reach_ms']:.2f} ms with nothing in reach, "
          f"{cost['one_cooperating_uav_far_ms']:.2f} ms with one cooperating UAV head-on at 2.5 km, "
          f"{cost['one_cooperating_uav_binding_ms']:.2f} ms at 1 km (the command changed); "
          f"calibration {min(calibrations) * 1e3:.0f}-{max(calibrations) * 1e3:.0f} ms")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"ranges": rows, "cost": cost, "calibration_s": calibrations,
                                    "code": code_state()}, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0
