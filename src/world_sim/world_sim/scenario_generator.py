"""Generated N-UAV scenarios for experiments and benchmarks, written as documented, valid scenario YAML.

    ./scripts/swarm scenario --uavs N --seed S [--size KM] [--obstacles K] [--moving M] --out FILE

Layout (metres, ``length_unit: m``; everything seeded from ``--seed``):

* A world ``--size`` km long in x (the route, default 30 km as the paper's) and as wide in y, or
  wider: the line of UAVs plus 10 km. The UAVs start in a line abreast along y at x = 0,
  ``SPACING`` (1 km) apart, the leader (id 0) in the
  middle and the followers alternating left and right of it as in the paper's Table 3; their
  goals lie at x = 0.9 · size, in the same line, at ``GOAL_CLEARANCE`` above the highest
  terrain under the line of goals. Starts sit on the ground (z = the terrain height there).
* Terrain: one Gaussian peak per 64 km² (at least two), heights 200–1200 m, widths 1.5–4 km.
* ``--obstacles K`` static cylinders in the middle 50 % of the route, radius 300–900 m, 1.5–3 km
  high, at least their radius + 1.5 km away from every start and goal.
* ``--moving M`` moving obstacles that start on the far side of the route and cross it at
  30–70 m/s, radius 300–800 m, positions measured every 0.5 s.
* Safety, cost and constraint values as the paper scenarios (in metres), the maximum altitude
  500 m above the highest goal, cruise speed 50 m/s.

The file is checked with the scenario loader before it is written (the same rules as every file).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from world_sim.scenario import ScenarioError, parse_scenario
from world_sim.terrain import GaussianTerrain

SPACING = 1000.0  # m between neighbouring starts
MARGIN = 1000.0  # m of flying range around the route
GOAL_CLEARANCE = 800.0  # m of the goals above the highest terrain under them
CRUISE = 50.0  # m/s
DEFAULT_SIZE_KM = 30.0  # route length (x extent), the paper scenarios'
KM = 1000.0


def lateral_order(n_uavs: int) -> list[int]:
    """UAV ids from left to right: the leader 0 in the middle, 1, 3, 5 ... on one side, 2, 4, 6 ... on the other."""
    left = list(range(1, n_uavs, 2))[::-1]
    right = list(range(2, n_uavs, 2))
    return [*left, 0, *right]


def _round(value: float) -> float:
    return round(float(value), 1)


def generate_scenario(n_uavs: int, seed: int, size_km: float | None = None, n_obstacles: int = 0,
                      n_moving: int = 0) -> dict[str, Any]:
    """Scenario mapping (YAML-ready) of ``n_uavs`` UAVs; ValueError naming the argument if impossible."""
    if n_uavs < 1:
        raise ValueError(f"--uavs must be >= 1, got {n_uavs}")
    if n_obstacles < 0 or n_moving < 0:
        raise ValueError("--obstacles and --moving must be >= 0")
    size = DEFAULT_SIZE_KM * KM if size_km is None else size_km * KM
    if not size >= 10 * KM:
        raise ValueError(f"--size must be >= 10 km, got {size / KM:g}")
    width = (n_uavs - 1) * SPACING
    breadth = max(size, width + 10 * KM)  # y extent of the world
    rng = np.random.default_rng(seed)
    n_peaks = max(2, round(size * breadth / (64 * KM * KM)))
    peaks = {"height": rng.uniform(200.0, 1200.0, n_peaks),  # rounded as written, so the file's terrain is this one
             "centre": rng.uniform(0.0, 1.0, (n_peaks, 2)) * [size, breadth],
             "sigma": rng.uniform(1500.0, 4000.0, (n_peaks, 2))}
    peaks = {key: np.round(value, 1) for key, value in peaks.items()}
    terrain = GaussianTerrain(peaks["height"], peaks["centre"], peaks["sigma"])
    y0 = (breadth - width) / 2.0
    lateral = np.empty(n_uavs)  # y of each UAV id, in the order of lateral_order
    lateral[lateral_order(n_uavs)] = y0 + np.arange(n_uavs) * SPACING
    goal_x = 0.9 * size
    goal_z = float(np.max(terrain.height(np.full(n_uavs, goal_x), lateral))) + GOAL_CLEARANCE
    grounds = terrain.height(np.zeros(n_uavs), lateral)
    uavs: list[dict[str, Any]] = [
        {"id": uav_id, "role": "leader" if uav_id == 0 else "follower",
         "start": [0.0, _round(y), _round(math.ceil(ground * 10) / 10)],
         "goal": [_round(goal_x), _round(y), _round(goal_z)]}
        for uav_id, (y, ground) in enumerate(zip(lateral.tolist(), grounds.tolist(), strict=True))]
    ends = np.array([[u[k][0], u[k][1]] for u in uavs for k in ("start", "goal")])
    cylinders: list[dict[str, Any]] = []
    attempts = 0
    while len(cylinders) < n_obstacles:
        attempts += 1
        if attempts > 1000 * (n_obstacles + 1):
            raise ValueError(f"--obstacles {n_obstacles}: no room for that many cylinders in {size / KM:g} km")
        centre = np.array([rng.uniform(0.25, 0.75) * goal_x, rng.uniform(0.0, breadth)])
        radius = rng.uniform(300.0, 900.0)
        if np.min(np.linalg.norm(ends - centre, axis=1)) < radius + 1500.0:
            continue
        cylinders.append({"position": [_round(centre[0]), _round(centre[1])], "radius": _round(radius),
                          "height": _round(rng.uniform(1500.0, 3000.0))})
    moving = []
    for _ in range(n_moving):
        start = np.array([rng.uniform(0.3, 0.7) * goal_x, rng.choice([-1.0, 1.0])])
        start[1] = 0.0 if start[1] < 0 else breadth  # from one edge of the world, across the route
        target = np.array([rng.uniform(0.3, 0.7) * goal_x, breadth - start[1]])
        direction = (target - start) / np.linalg.norm(target - start)
        speed = rng.uniform(30.0, 70.0)
        moving.append({"position": [_round(start[0]), _round(start[1])],
                       "velocity": [_round(direction[0] * speed), _round(direction[1] * speed)],
                       "radius": _round(rng.uniform(300.0, 800.0)), "start_time": 0.0, "measurement_period": 0.5})
    max_altitude = goal_z + 500.0
    top = max(max_altitude, float(np.max(peaks["height"]))) + 1000.0
    scenario: dict[str, Any] = {
        "name": f"generated{n_uavs}-seed{seed}",
        "description": f"{n_uavs} UAVs, seed {seed}, {size / KM:g} km, {n_obstacles} cylinders, {n_moving} moving "
                       "(generated by world_sim.scenario_generator)",
        "length_unit": "m",
        "flying_range": {"x": [-MARGIN, _round(size + MARGIN)], "y": [-MARGIN, _round(breadth + MARGIN)],
                         "z": [0.0, _round(top)]},
        "terrain": {"peaks": [{"height": _round(h), "centre": [_round(c[0]), _round(c[1])],
                               "sigma": [_round(s[0]), _round(s[1])]}
                              for h, c, s in zip(peaks["height"], peaks["centre"], peaks["sigma"], strict=True)]},
        "uavs": uavs,
        "safety": {"obstacle_distance": 300.0, "uav_distance": 500.0, "terrain_clearance": 50.0,
                   "takeoff_radius": 1000.0},
        "cost": {"terrain_q": 1000.0, "terrain_penalty": 50.0, "collision_penalty": 10.0,
                 "constraint_penalty": 10.0, "samples_per_leg": 20},
        "constraints": {"leg_length": [200.0, _round(size)], "max_turn_angle_deg": 60, "max_climb_angle_deg": 10,
                        "max_altitude": _round(max_altitude)},
        "mission": {"cruise_speed": CRUISE},
    }
    if cylinders:
        scenario["static_obstacles"] = cylinders
    if moving:
        scenario["dynamic_obstacles"] = moving
    return scenario


def scenario_yaml(scenario: dict[str, Any], command: str) -> str:
    """The YAML text, headed by the command that made it and the generator's documentation pointer."""
    header = (f"# Generated by: {command}\n# Layout and choices: world_sim/scenario_generator.py (module docstring). "
              "Lengths in m, speeds in m/s.\n")
    return header + yaml.safe_dump(scenario, sort_keys=False, default_flow_style=None, width=110)


def main(argv: list[str] | None = None) -> int:
    """Command line: write a generated scenario; 0, or 2 with a message for bad arguments."""
    parser = argparse.ArgumentParser(prog="./scripts/swarm scenario", description=__doc__.splitlines()[0])
    parser.add_argument("--uavs", type=int, required=True, help="number of UAVs N >= 1")
    parser.add_argument("--seed", type=int, required=True, help="seed of every random choice")
    parser.add_argument("--size", type=float, default=None,
                        help=f"route length = world extent in x, km (default {DEFAULT_SIZE_KM:g}); y fits the line")
    parser.add_argument("--obstacles", type=int, default=0, help="static cylinders K (default 0)")
    parser.add_argument("--moving", type=int, default=0, help="moving obstacles M (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="scenario YAML to write")
    args = parser.parse_args(argv)
    try:
        scenario = generate_scenario(args.uavs, args.seed, args.size, args.obstacles, args.moving)
        text = scenario_yaml(scenario, "./scripts/swarm scenario " + " ".join(sys.argv[1:] if argv is None else argv))
        parse_scenario(yaml.safe_load(text), str(args.out))  # the loader's rules, before anything is written
    except (ValueError, ScenarioError) as error:
        parser.error(str(error))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(f"wrote {args.out}: {scenario['description']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
