"""Generated N-UAV scenarios, solvable by construction: valid scenario YAML with a feasible witness.

    ./scripts/swarm scenario --uavs N --seed S [--pattern line|crossing|converging|swap] [--size KM]
                             [--obstacles K] [--moving M] --out FILE

Metres (``length_unit: m``), every random choice from ``--seed``. The route length is
L = 0.9 · ``--size`` km; every UAV departs at t = 0 at the cruise speed (50 m/s): a plan cannot delay
a departure, so any stagger is in the geometry. Starts sit on the ground; the goals share one
altitude, GOAL_CLEARANCE (800 m) above the highest terrain under them. The world is ``--size`` km
or more on a side and grows to fit the UAVs, with 5 km (``BORDER``) beyond the outermost ends
(line, converging, swap: in y; x spans [0, size] with the starts or goals at x = 0 and x = L).
The patterns (``scenario_patterns``):

+------------+------------------------------------------------+--------------------+-------------+--------------------+
| pattern    | geometry (L = 0.9 · --size)                    | spacing            | bands       | timing             |
+============+================================================+====================+=============+====================+
| line       | line abreast along y at x = 0, the leader 0 in | 1 km               | one         | parallel lanes     |
|            | the middle, followers alternating left and     |                    |             |                    |
|            | right (paper Table 3); goals at x = L in the   |                    |             |                    |
|            | same order                                     |                    |             |                    |
+------------+------------------------------------------------+--------------------+-------------+--------------------+
| crossing   | two fans through the centre C: group A (even   | radii 1 km; A and  | A low, B    | the k-th of a      |
|            | ids) starts west of C, B (odd ids) east; each  | B lines cross at ≥ | 700 m       | group passes C k · |
|            | goal is its start reflected through C, so      | 20°; every start ≥ | higher      | 20 s after its     |
|            | every route passes C. The k-th UAV of a group  | 1 km from every    |             | first; A and B are |
|            | starts at radius r_k = L/2 + k km, A at the    | other start and    |             | apart by their     |
|            | angle a_k above the west axis, B at a_k above  | goal; an outer UAV |             | bands within 2.05  |
|            | the east axis: a_0 = 10°, a_k+1 = a_k +        | passes an inner    |             | km of C            |
|            | asin(0.7 km / r_k)                             | one's goal ≥ 0.7   |             |                    |
|            |                                                | km aside           |             |                    |
+------------+------------------------------------------------+--------------------+-------------+--------------------+
| converging | starts in a line abreast at x = 0, goals in a  | starts 2 km, goals | one         | neighbours         |
|            | line abreast at x = L, in the order of line    | 1 km               |             | converge from 2 km |
|            | (the routes do not cross)                      |                    |             | to 1 km            |
+------------+------------------------------------------------+--------------------+-------------+--------------------+
| swap       | pairs (2p, 2p + 1) on two lanes, the leader's  | lanes 250 m (<     | 2p low, 2p  | head-on: a pair    |
|            | pair in the middle: 2p flies x = 0 → L on the  | d_safe), pairs 2   | + 1 700 m   | meets at mid-route |
|            | lower lane, 2p + 1 x = L → 0 on the upper one  | km                 | higher      |                    |
+------------+------------------------------------------------+--------------------+-------------+--------------------+

An odd N leaves the last pair of ``swap`` with one UAV; ``crossing`` puts the extra UAV in A.
The crossing fans are mirror images 20° apart rather than interleaved, so that no start lies
near a goal of the other group at any N; ``--size`` below what the bands need (crossing about
22 km, swap 19 km; the message says) or crossing fans wider than 80° are refused.

**Witness** (``scenario_patterns.WitnessGeometry``): one path per UAV, straight in xy, legs of at
most 2 km, flown at the cruise speed from t = 0 (``TimedPath.from_waypoints``). It climbs at up to
0.8 × the climb limit (8°) from its start to its band, cruises, and approaches the goal altitude
over its *budget* (line, converging: half its route less 0.5 km; crossing: its radius less the
2.05 km around C; swap: half the route less 0.7 km), the band held in between. The lowest band
is the highest altitude up to 1500 m from which every band (700 m apart: d_safe + the planner's
margin + 100 m) is reached within the budget, and at least 400 m.

**Terrain**: one Gaussian peak per 64 km² of the world (at least two), heights 200–1200 m, widths
1.5–4 km, each redrawn (up to ``REDRAWS`` times, then left out) while the witness, sampled twice
as densely as the cost model, would pass lower than the terrain clearance + 10 m outside the
take-off zones or below the ground inside them, or climb or approach more steeply than 8°.
**Obstacles**: ``--obstacles K`` static cylinders (radius 300–900 m, 1.5–3 km high) in the box of
the routes' middle halves widened by 5 km, at least their radius + 1.5 km from every start and
goal; ``--moving M`` moving obstacles (radius 300–800 m, 30–70 m/s) that appear at a random time
within the flight on one edge of the world (y) and cross it. Each is redrawn while the witness
passes closer than d_safe + the planner's margin + 50 m (moving: 100 m).

**Check**: every UAV's witness against every other UAV's with the cost model, the planner's
``safety_margin`` added to the UAV and obstacle distances (``check_witness``); the scenario is
written only with a feasible witness, next to it as ``<stem>.witness.json`` (waypoints and times
per UAV id, the command). Safety, cost and constraint values are the paper scenarios' (in
metres), the maximum altitude 500 m above the highest goal or band; the file is checked with the
scenario loader before it is written. Two cost-model settings keep the paper's behaviour at scale:
f_LE in km (``cost.length_unit: km``: with f_LE in m a 500 m detour would cost 50 times Eq. 7's
collision penalty, and the planner flew through mountains and UAVs rather than around them), and
``terrain.cutoff_sigmas: 6`` (a peak is 0 beyond 6 sigmas, < 2e-5 m for 1200 m; a path is then
judged against the peaks near it only).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, cast

import numpy as np
import yaml
from numpy.typing import NDArray

from swarm_analysis.scenario_patterns import (
    PATTERNS,
    WitnessGeometry,
    WitnessSamples,
    band_altitudes,
    lateral_order,
    layout,
    minimum_size_km,
)
from swarm_planner.mission import MissionContext, PathCost, TimedPath, evaluate_paths
from swarm_planner.plan_jobs import with_margin
from swarm_planner.planner_parameters import PARAMETERS as PLANNER_PARAMETERS
from world_sim.obstacles import DynamicObstacles, StaticObstacles
from world_sim.scenario import Scenario, ScenarioError, parse_scenario

__all__ = ["GeneratedScenario", "check_witness", "generate_scenario", "lateral_order", "main", "scenario_yaml"]

MARGIN = 1000.0  # m of flying range around the world
GOAL_CLEARANCE = 800.0  # m of the goals above the highest terrain under them
CRUISE = 50.0  # m/s
DEFAULT_SIZE_KM = 30.0  # route length / 0.9 (x extent of the line), the paper scenarios'
KM = 1000.0
ROUTE_FRACTION = 0.9  # route length / --size
SAFETY = {"obstacle_distance": 300.0, "uav_distance": 500.0, "terrain_clearance": 50.0, "takeoff_radius": 1000.0}
MAX_CLIMB_DEG, CLIMB_FRACTION = 10.0, 0.8  # the scenario's climb limit; the witness climbs at 0.8 of it
CUTOFF_SIGMAS = 6.0  # terrain.cutoff_sigmas of every generated scenario
SAMPLES_PER_LEG = 20  # the cost model's (the generator's own checks sample twice as densely)
TERRAIN_SLACK, OBSTACLE_SLACK, MOVING_SLACK = 10.0, 50.0, 100.0  # m beyond the limits, in the generator's checks
REDRAWS = 100  # draws per peak at most
SAFETY_MARGIN = cast(float, PLANNER_PARAMETERS["safety_margin"].default)  # m, the planner node's


@dataclass(frozen=True)
class GeneratedScenario:
    """The scenario mapping (YAML-ready) and its witness: per UAV (by row) waypoints (P_i, 3) and times (P_i,)."""

    scenario: dict[str, Any]
    witness: tuple[TimedPath, ...]
    costs: tuple[PathCost, ...]  # the witness's cost-model check, per UAV

    def witness_json(self, command: str) -> str:
        uavs = {str(uav["id"]): {"waypoints": path.waypoints.tolist(), "times": path.times.tolist()}
                for uav, path in zip(self.scenario["uavs"], self.witness, strict=True)}
        lowest = {key: min(getattr(cost, key) for cost in self.costs)
                  for key in ("min_uav_separation", "min_terrain_clearance", "min_obstacle_clearance")}
        summary = {key: value if math.isfinite(value) else None for key, value in lowest.items()}  # None: none near
        return json.dumps({"command": command, "scenario": self.scenario["name"], "cruise_speed": CRUISE,
                           "safety_margin": SAFETY_MARGIN, "check": summary, "uavs": uavs}) + "\n"


def _round(value: float) -> float:
    return round(float(value), 1)


def _ceil(values: NDArray | float) -> NDArray:
    """Up to the next 0.1 m (what the file says is on or above what the terrain says)."""
    return np.ceil(np.asarray(values) * 10.0) / 10.0


def _peak(height: float, centre: NDArray, sigma: NDArray, points: NDArray) -> NDArray:
    """One Gaussian peak (Eq. 2) at points (..., 2)."""
    return height * np.exp(-0.5 * (((points[..., 0] - centre[0]) / sigma[0]) ** 2
                                   + ((points[..., 1] - centre[1]) / sigma[1]) ** 2))


Peak = tuple[float, NDArray, NDArray]  # height, centre (2,), sigma (2,)


def _terrain(rng: np.random.Generator, world: NDArray, geometry: WitnessGeometry, samples: WitnessSamples,
             starts: NDArray, goals: NDArray, slope: float) -> tuple[list[Peak], NDArray, float]:
    """Peaks (height, centre, sigma) the witness clears, drawn in order; the start altitudes and the goal altitude."""
    n_peaks = max(2, round(float(np.prod(np.diff(world, axis=1))) / (64 * KM * KM)))
    ground = [np.zeros(samples.xy.shape[:2]), np.zeros(len(starts)), np.zeros(len(goals))]
    peaks: list[Peak] = []
    for _ in range(n_peaks):
        for _ in range(REDRAWS):
            height = _round(rng.uniform(200.0, 1200.0))
            centre = np.round(world[:, 0] + rng.uniform(0.0, 1.0, 2) * np.diff(world, axis=1)[:, 0], 1)
            sigma = np.round(rng.uniform(1500.0, 4000.0, 2), 1)
            trial = [g + _peak(height, centre, sigma, p)
                     for g, p in zip(ground, (samples.xy, starts, goals), strict=True)]
            start_z, goal_z = _ceil(trial[1]), float(_ceil(trial[2].max() + GOAL_CLEARANCE))
            if not geometry.slopes_ok(start_z, goal_z, slope):
                continue
            clearance = samples.along(geometry.altitudes(start_z, goal_z)) - trial[0]
            low = SAFETY["terrain_clearance"] + TERRAIN_SLACK
            if np.all(np.where(samples.in_zone, clearance >= -0.5, clearance >= low)):
                ground = trial
                peaks.append((height, centre, sigma))
                break
    return peaks, _ceil(ground[1]), float(_ceil(ground[2].max() + GOAL_CLEARANCE))


def _cylinders(rng: np.random.Generator, count: int, box: NDArray, ends: NDArray, points: NDArray) -> list[dict]:
    """Static cylinders at least their radius + 1.5 km from every start and goal, clear of the witness's points."""
    cylinders: list[dict[str, Any]] = []
    for _ in range(1000 * (count + 1)):
        if len(cylinders) == count:
            break
        centre = np.round(box[:, 0] + rng.uniform(0.0, 1.0, 2) * np.diff(box, axis=1)[:, 0], 1)
        radius, height = _round(rng.uniform(300.0, 900.0)), _round(rng.uniform(1500.0, 3000.0))
        clearance = StaticObstacles(centre[None], np.array([radius]), np.array([height])).clearance(points)
        if (np.min(np.linalg.norm(ends - centre, axis=1)) >= radius + 1500.0
                and clearance.min() >= SAFETY["obstacle_distance"] + SAFETY_MARGIN + OBSTACLE_SLACK):
            cylinders.append({"position": centre.tolist(), "radius": radius, "height": height})
    if len(cylinders) < count:
        raise ValueError(f"--obstacles {count}: no room for that many cylinders clear of the witness")
    return cylinders


def _moving(rng: np.random.Generator, count: int, world: NDArray, box: NDArray, points: NDArray,
            times: NDArray) -> list[dict]:
    """Moving obstacles crossing the world in y from a random time within the flight, clear of the witness."""
    moving: list[dict[str, Any]] = []
    for _ in range(1000 * (count + 1)):
        if len(moving) == count:
            break
        edge = int(rng.integers(2))
        start = np.round([rng.uniform(*box[0]), world[1, edge]], 1)
        target = np.array([rng.uniform(*box[0]), world[1, 1 - edge]])
        velocity = np.round((target - start) / np.linalg.norm(target - start) * rng.uniform(30.0, 70.0), 1)
        radius, start_time = _round(rng.uniform(300.0, 800.0)), _round(rng.uniform(0.0, times.max()))
        obstacle = DynamicObstacles(start[None], velocity[None], np.array([radius]), np.array([start_time]))
        if obstacle.clearance(points, times).min() >= SAFETY["obstacle_distance"] + SAFETY_MARGIN + MOVING_SLACK:
            moving.append({"position": start.tolist(), "velocity": velocity.tolist(), "radius": radius,
                           "start_time": start_time, "measurement_period": 0.5})
    if len(moving) < count:
        raise ValueError(f"--moving {count}: no moving obstacles found that the witness passes clear of")
    return moving


def check_witness(scenario: Scenario, witness: Sequence[TimedPath], margin: float = SAFETY_MARGIN) -> list[PathCost]:
    """The cost model on every UAV's witness against every other UAV's, with the planner's safety margin."""
    context = MissionContext.from_scenario(with_margin(scenario, margin))
    return [evaluate_paths(path.waypoints[None], context.with_others([*witness[:i], *witness[i + 1:]])).path(0)
            for i, path in enumerate(witness)]


def generate_scenario(n_uavs: int, seed: int, size_km: float | None = None, n_obstacles: int = 0,
                      n_moving: int = 0, pattern: str = "line") -> GeneratedScenario:
    """Scenario mapping of ``n_uavs`` UAVs with a checked feasible witness; ValueError naming the argument."""
    if n_uavs < 1:
        raise ValueError(f"--uavs must be >= 1, got {n_uavs}")
    if n_obstacles < 0 or n_moving < 0:
        raise ValueError("--obstacles and --moving must be >= 0")
    if pattern not in PATTERNS:
        raise ValueError(f"--pattern must be one of {', '.join(PATTERNS)}, got {pattern!r}")
    size = DEFAULT_SIZE_KM * KM if size_km is None else size_km * KM
    if not size >= 10 * KM:
        raise ValueError(f"--size must be >= 10 km, got {size / KM:g}")
    slope = math.tan(math.radians(CLIMB_FRACTION * MAX_CLIMB_DEG))
    plan = layout(pattern, n_uavs, ROUTE_FRACTION * size, size)
    plan = replace(plan, starts=np.round(plan.starts, 1), goals=np.round(plan.goals, 1))  # as written
    starts, goals = plan.starts, plan.goals
    altitude = band_altitudes(plan, slope)
    if altitude is None:
        raise ValueError(f"--size {size / KM:g} km is too short for --pattern {pattern} with {n_uavs} UAVs: the "
                         f"witness cannot climb to its bands in time; the smallest --size that fits is "
                         f"{minimum_size_km(pattern, n_uavs, slope, ROUTE_FRACTION)} km")
    geometry = WitnessGeometry.build(plan, altitude, slope)
    samples = WitnessSamples(geometry, starts, goals, SAFETY["takeoff_radius"], CRUISE)
    rng = np.random.default_rng(seed)
    peaks, start_z, goal_z = _terrain(rng, plan.world, geometry, samples, starts, goals, slope)
    z = geometry.altitudes(start_z, goal_z)
    points, times = samples.points(z)
    middle = np.concatenate([starts + f * (goals - starts) for f in (0.25, 0.75)])
    box = np.clip(np.column_stack([middle.min(axis=0) - 5 * KM, middle.max(axis=0) + 5 * KM]),
                  plan.world[:, :1], plan.world[:, 1:])
    cylinders = _cylinders(rng, n_obstacles, box, np.vstack([starts, goals]), points)
    moving = _moving(rng, n_moving, plan.world, box, points, times)
    max_altitude = max(goal_z, float(geometry.altitude.max())) + 500.0
    top = max(max_altitude, max((height for height, _, _ in peaks), default=0.0)) + 1000.0
    scenario: dict[str, Any] = {
        "name": f"generated{n_uavs}-{pattern}-seed{seed}",
        "description": f"{n_uavs} UAVs, {pattern}, seed {seed}, {size / KM:g} km, {n_obstacles} cylinders, "
                       f"{n_moving} moving (generated by swarm_analysis.scenario_generator)",
        "length_unit": "m",
        "flying_range": {"x": [_round(plan.world[0, 0] - MARGIN), _round(plan.world[0, 1] + MARGIN)],
                         "y": [_round(plan.world[1, 0] - MARGIN), _round(plan.world[1, 1] + MARGIN)],
                         "z": [0.0, _round(top)]},
        "terrain": {"peaks": [{"height": h, "centre": c.tolist(), "sigma": s.tolist()} for h, c, s in peaks],
                    "cutoff_sigmas": CUTOFF_SIGMAS},
        "uavs": [{"id": i, "role": "leader" if i == 0 else "follower",
                  "start": [*starts[i].tolist(), float(start_z[i])], "goal": [*goals[i].tolist(), goal_z]}
                 for i in range(n_uavs)],
        "safety": dict(SAFETY),
        "cost": {"length_unit": "km", "terrain_q": 1000.0, "terrain_penalty": 50.0, "collision_penalty": 10.0,
                 "constraint_penalty": 10.0, "samples_per_leg": SAMPLES_PER_LEG},
        "constraints": {"leg_length": [200.0, _round(size)], "max_turn_angle_deg": 60,
                        "max_climb_angle_deg": MAX_CLIMB_DEG, "max_altitude": _round(math.ceil(max_altitude))},
        "mission": {"cruise_speed": CRUISE},
    }
    if cylinders:
        scenario["static_obstacles"] = cylinders
    if moving:
        scenario["dynamic_obstacles"] = moving
    loaded = parse_scenario(scenario, scenario["name"])
    witness = tuple(TimedPath.from_waypoints(path, CRUISE) for path in geometry.split(z))
    costs = check_witness(loaded, witness)
    infeasible = [i for i, cost in enumerate(costs) if not cost.feasible]
    if infeasible:
        raise ValueError(f"--pattern {pattern} --uavs {n_uavs} --size {size / KM:g}: the witness of UAV "
                         f"{infeasible[0]} is infeasible ({costs[infeasible[0]]}); no scenario written")
    return GeneratedScenario(scenario, witness, tuple(costs))


def scenario_yaml(scenario: dict[str, Any], command: str) -> str:
    """The YAML text, headed by the command that made it and the generator's documentation pointer."""
    header = (f"# Generated by: {command}\n# Layout and choices: swarm_analysis/scenario_generator.py (module "
              "docstring); a feasible witness: <this file's stem>.witness.json. Lengths in m, speeds in m/s.\n")
    return header + yaml.safe_dump(scenario, sort_keys=False, default_flow_style=None, width=110)


def witness_path(out: Path) -> Path:
    """``<out stem>.witness.json`` next to the scenario file."""
    return out.with_name(out.stem + ".witness.json")


def main(argv: list[str] | None = None) -> int:
    """Command line: write a generated scenario and its witness; 0, or 2 with a message for bad arguments."""
    parser = argparse.ArgumentParser(prog="./scripts/swarm scenario", description=__doc__.splitlines()[0])
    parser.add_argument("--uavs", type=int, required=True, help="number of UAVs N >= 1")
    parser.add_argument("--seed", type=int, required=True, help="seed of every random choice")
    parser.add_argument("--pattern", choices=PATTERNS, default="line", help="layout (module docstring; default line)")
    parser.add_argument("--size", type=float, default=None,
                        help=f"km: route length / 0.9 and the smallest world extent (default {DEFAULT_SIZE_KM:g})")
    parser.add_argument("--obstacles", type=int, default=0, help="static cylinders K (default 0)")
    parser.add_argument("--moving", type=int, default=0, help="moving obstacles M (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="scenario YAML to write (and <stem>.witness.json)")
    args = parser.parse_args(argv)
    command = "./scripts/swarm scenario " + " ".join(sys.argv[1:] if argv is None else argv)
    try:
        generated = generate_scenario(args.uavs, args.seed, args.size, args.obstacles, args.moving, args.pattern)
        text = scenario_yaml(generated.scenario, command)
        parse_scenario(yaml.safe_load(text), str(args.out))  # the loader's rules, before anything is written
    except (ValueError, ScenarioError) as error:
        parser.error(str(error))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    witness_path(args.out).write_text(generated.witness_json(command))
    print(f"wrote {args.out} and {witness_path(args.out).name}: {generated.scenario['description']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
