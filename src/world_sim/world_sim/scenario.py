"""Scenario files: load, validate and convert to SI (metres, seconds, radians).

A scenario YAML describes the world (flying range, terrain peaks with an optional
``cutoff_sigmas``, obstacles; a dynamic obstacle may
have a ``maneuver: {time, velocity}``, its true velocity change that the planner does not predict,
with time >= its start_time), the UAVs (ids, starts, goals), the safety distances, the cost
parameters of paper §2.3 and the constraint limits of §2.4. Every length and position in a file is
in the file's ``length_unit`` (``km`` for the paper's tables, or ``m``); speeds are in
``length_unit`` per second; angles in degrees. An optional ``disturbances`` key adds wind (steady +
turbulence) and per-UAV speed limits (world_sim.disturbances; absent = calm air). Every error names
the file, the key and the violated rule (ScenarioError); CLIs turn it into exit code 2. See
config/scenario1.yaml for the documented format and the chosen values, docs/disturbances.md for
the disturbances.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Set
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from world_sim.disturbances import Disturbances, SpeedLimit, Wind
from world_sim.obstacles import DynamicObstacles, StaticObstacles
from world_sim.terrain import GaussianTerrain

UNIT_SCALE = {"m": 1.0, "km": 1000.0}
GROUND_TOLERANCE_M = 1.0  # a start/goal may sit up to this far below the terrain surface (on the ground)


class ScenarioError(ValueError):
    """A scenario file breaks a rule; the message names file, key and rule."""

    def __init__(self, source: str, key: str, rule: str) -> None:
        super().__init__(f"{source}: {key}: {rule}")
        self.source, self.key, self.rule = source, key, rule


@dataclass(frozen=True)
class SafetyDistances:
    """Minimum distances (m) used by the collision cost, the planner's report and the monitor."""

    obstacle: float  # d_safe to static/dynamic obstacles
    uav: float  # d_safe between UAVs
    terrain: float  # minimum vertical clearance over the terrain
    takeoff_radius: float  # around starts/goals the terrain clearance rule does not apply


@dataclass(frozen=True)
class CostParameters:
    """Parameters of the paper's cost terms (Eqs. 4-7)."""

    terrain_q: float  # Q of Eq. (5), m
    terrain_penalty: float  # epsilon of Eq. (5), for a path through the terrain
    collision_penalty: float  # P_co of Eq. (7), per violation
    constraint_penalty: float  # added per violated constraint instance (Eqs. 8-11)
    samples_per_leg: int  # points sampled on every leg for clearance checks
    length_unit: float  # m; f_LE is expressed in this unit (``cost.length_unit``, default the file's
    #                     length_unit) to keep the paper's balance between f_LE (km in the paper) and
    #                     the unitless f_TR, f_CO; a file in m keeps it with ``cost: {length_unit: km}``


@dataclass(frozen=True)
class ConstraintLimits:
    """Limits of Eqs. (8)-(11), SI units."""

    leg_length_min: float  # m
    leg_length_max: float  # m
    max_turn_angle: float  # rad, psi_max
    max_climb_angle: float  # rad, theta_max (climb and dive)
    max_altitude: float  # m, A_max


@dataclass(frozen=True)
class Scenario:
    """A validated scenario in SI units."""

    name: str
    source: str
    flying_range: NDArray[np.float64]  # (3, 2): [[x_min, x_max], [y_min, y_max], [z_min, z_max]]
    terrain: GaussianTerrain
    uav_ids: NDArray[np.int64]  # (N,), planning priority order (leader first)
    starts: NDArray[np.float64]  # (N, 3)
    goals: NDArray[np.float64]  # (N, 3)
    static_obstacles: StaticObstacles
    dynamic_obstacles: DynamicObstacles
    obstacle_measurement_period: float  # s, how often the world reports dynamic obstacles
    safety: SafetyDistances
    cost: CostParameters
    constraints: ConstraintLimits
    cruise_speed: float  # m/s, nominal speed of the planned paths' time parameterization
    disturbances: Disturbances = field(default_factory=Disturbances)  # calm unless the file has the key

    @property
    def n_uavs(self) -> int:
        return len(self.uav_ids)

    def index_of(self, uav_id: int) -> int:
        """Row of a UAV id in starts/goals; KeyError for an unknown id."""
        matches = np.flatnonzero(self.uav_ids == uav_id)
        if len(matches) == 0:
            raise KeyError(f"unknown uav id {uav_id}")
        return int(matches[0])


class _Reader:
    """Typed access to a nested mapping that reports file and dotted key on every error."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, rule: str) -> ScenarioError:
        return ScenarioError(self.source, key, rule)

    def mapping(self, data: Any, key: str, required: set[str], optional: Set[str] = frozenset()) -> dict:
        if not isinstance(data, Mapping):
            raise self.fail(key or "<top>", f"must be a mapping, got {type(data).__name__}")
        unknown = sorted(set(map(str, data)) - required - set(optional))
        if unknown:
            raise self.fail(f"{key}.{unknown[0]}" if key else unknown[0],
                            f"unknown key (allowed: {', '.join(sorted(required | set(optional)))})")
        missing = sorted(required - set(map(str, data)))
        if missing:
            raise self.fail(f"{key}.{missing[0]}" if key else missing[0], "required key is missing")
        return dict(data)

    def number(self, value: Any, key: str, *, positive: bool = False, non_negative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {type(value).__name__}")
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(key, "must be finite")
        if positive and value <= 0:
            raise self.fail(key, f"must be > 0, got {value:g}")
        if non_negative and value < 0:
            raise self.fail(key, f"must be >= 0, got {value:g}")
        return value

    def integer(self, value: Any, key: str, *, minimum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, got {type(value).__name__}")
        if minimum is not None and value < minimum:
            raise self.fail(key, f"must be >= {minimum}, got {value}")
        return int(value)

    def vector(self, value: Any, key: str, length: int) -> NDArray[np.float64]:
        if not isinstance(value, (list, tuple)) or len(value) != length:
            raise self.fail(key, f"must be a list of {length} numbers")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])

    def interval(self, value: Any, key: str) -> NDArray[np.float64]:
        low, high = self.vector(value, key, 2)
        if not low < high:
            raise self.fail(key, f"must be [low, high] with low < high, got [{low:g}, {high:g}]")
        return np.array([low, high])

    def sequence(self, value: Any, key: str, *, allow_empty: bool = True) -> list:
        if not isinstance(value, list):
            raise self.fail(key, f"must be a list, got {type(value).__name__}")
        if not value and not allow_empty:
            raise self.fail(key, "must not be empty")
        return value


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file; raises ScenarioError naming file, key and rule."""
    source = str(path)
    try:
        text = Path(path).read_text()
    except OSError as error:
        raise ScenarioError(source, "<file>", f"cannot be read ({error.strerror or error})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        raise ScenarioError(source, "<syntax>", f"invalid YAML at {where}") from None
    return parse_scenario(data, source)


def parse_scenario(data: Any, source: str = "<scenario>") -> Scenario:
    """Validate an already-parsed scenario mapping (see load_scenario)."""
    read = _Reader(source)
    top = read.mapping(
        data, "",
        required={"name", "length_unit", "flying_range", "terrain", "uavs", "safety", "cost", "constraints",
                  "mission"},
        optional={"static_obstacles", "dynamic_obstacles", "description", "disturbances"},
    )
    if not isinstance(top["name"], str) or not top["name"]:
        raise read.fail("name", "must be a non-empty string")
    unit = top["length_unit"]
    if unit not in UNIT_SCALE:
        raise read.fail("length_unit", f"must be one of {sorted(UNIT_SCALE)}, got {unit!r}")
    scale = UNIT_SCALE[unit]

    box = read.mapping(top["flying_range"], "flying_range", {"x", "y", "z"})
    flying_range = np.stack([read.interval(box[axis], f"flying_range.{axis}") for axis in "xyz"]) * scale

    terrain = _parse_terrain(read, top["terrain"], scale)
    uav_ids, starts, goals = _parse_uavs(read, top["uavs"], scale, flying_range, terrain)
    static = _parse_static(read, top.get("static_obstacles", []), scale)
    dynamic, period = _parse_dynamic(read, top.get("dynamic_obstacles", []), scale)

    safety_data = read.mapping(top["safety"], "safety", {"obstacle_distance", "uav_distance",
                                                          "terrain_clearance", "takeoff_radius"})
    safety = SafetyDistances(
        obstacle=read.number(safety_data["obstacle_distance"], "safety.obstacle_distance", positive=True) * scale,
        uav=read.number(safety_data["uav_distance"], "safety.uav_distance", positive=True) * scale,
        terrain=read.number(safety_data["terrain_clearance"], "safety.terrain_clearance",
                            non_negative=True) * scale,
        takeoff_radius=read.number(safety_data["takeoff_radius"], "safety.takeoff_radius",
                                   non_negative=True) * scale,
    )
    cost_data = read.mapping(top["cost"], "cost", {"terrain_q", "terrain_penalty", "collision_penalty",
                                                    "constraint_penalty", "samples_per_leg"}, {"length_unit"})
    length_cost_unit = cost_data.get("length_unit", unit)
    if length_cost_unit not in UNIT_SCALE:
        raise read.fail("cost.length_unit", f"must be one of {sorted(UNIT_SCALE)}, got {length_cost_unit!r}")
    cost = CostParameters(
        terrain_q=read.number(cost_data["terrain_q"], "cost.terrain_q", positive=True) * scale,
        terrain_penalty=read.number(cost_data["terrain_penalty"], "cost.terrain_penalty", non_negative=True),
        collision_penalty=read.number(cost_data["collision_penalty"], "cost.collision_penalty",
                                      non_negative=True),
        constraint_penalty=read.number(cost_data["constraint_penalty"], "cost.constraint_penalty",
                                       non_negative=True),
        samples_per_leg=read.integer(cost_data["samples_per_leg"], "cost.samples_per_leg", minimum=2),
        length_unit=UNIT_SCALE[length_cost_unit],
    )
    constraints = _parse_constraints(read, top["constraints"], scale)
    mission = read.mapping(top["mission"], "mission", {"cruise_speed"})
    cruise_speed = read.number(mission["cruise_speed"], "mission.cruise_speed", positive=True) * scale
    if constraints.max_altitude > flying_range[2, 1]:
        raise read.fail("constraints.max_altitude", "must not exceed flying_range.z upper bound")
    for point_key, points in (("start", starts), ("goal", goals)):
        too_high = np.flatnonzero(points[:, 2] > constraints.max_altitude)
        if len(too_high):
            raise read.fail(f"uavs[{too_high[0]}].{point_key}", "altitude exceeds constraints.max_altitude")
    disturbances = (_parse_disturbances(read, top["disturbances"], scale, uav_ids, cruise_speed)
                    if "disturbances" in top else Disturbances())
    return Scenario(
        name=top["name"], source=source, flying_range=flying_range, terrain=terrain,
        uav_ids=uav_ids, starts=starts, goals=goals, static_obstacles=static, dynamic_obstacles=dynamic,
        obstacle_measurement_period=period, safety=safety, cost=cost, constraints=constraints,
        cruise_speed=cruise_speed, disturbances=disturbances,
    )


def _parse_terrain(read: _Reader, data: Any, scale: float) -> GaussianTerrain:
    """``terrain: {peaks: [{height, centre, sigma}, ...], cutoff_sigmas: c}``; Eq. (2).

    ``cutoff_sigmas`` (optional, a number > 0, in sigmas, so not scaled by the length unit): peak i
    contributes 0 where ((x-X_i)/sx_i)^2 + ((y-Y_i)/sy_i)^2 > c^2 (world_sim.terrain), which lets a
    large world evaluate only the peaks near a path; absent = every peak everywhere (the paper's).
    """
    terrain = read.mapping(data, "terrain", {"peaks"}, {"cutoff_sigmas"})
    peaks = read.sequence(terrain["peaks"], "terrain.peaks")
    heights, centres, sigmas = [], [], []
    for i, peak in enumerate(peaks):
        key = f"terrain.peaks[{i}]"
        peak = read.mapping(peak, key, {"height", "centre", "sigma"})
        heights.append(read.number(peak["height"], f"{key}.height", non_negative=True))
        centres.append(read.vector(peak["centre"], f"{key}.centre", 2))
        sigma = read.vector(peak["sigma"], f"{key}.sigma", 2)
        if np.any(sigma <= 0):
            raise read.fail(f"{key}.sigma", "widths must be > 0")
        sigmas.append(sigma)
    cutoff = (read.number(terrain["cutoff_sigmas"], "terrain.cutoff_sigmas", positive=True)
              if "cutoff_sigmas" in terrain else None)
    return GaussianTerrain(np.array(heights) * scale, np.reshape(centres, (-1, 2)) * scale,
                           np.reshape(sigmas, (-1, 2)) * scale, cutoff=cutoff)


def _parse_uavs(read: _Reader, data: Any, scale: float, flying_range: NDArray,
                terrain: GaussianTerrain) -> tuple[NDArray, NDArray, NDArray]:
    uavs = read.sequence(data, "uavs", allow_empty=False)
    ids: list[int] = []
    starts: list[NDArray[np.float64]] = []
    goals: list[NDArray[np.float64]] = []
    for i, uav in enumerate(uavs):
        key = f"uavs[{i}]"
        uav = read.mapping(uav, key, {"id", "start", "goal"}, {"role"})
        uav_id = read.integer(uav["id"], f"{key}.id", minimum=0)
        if uav_id in ids:
            raise read.fail(f"{key}.id", f"duplicate UAV id {uav_id}")
        if "role" in uav and uav["role"] not in ("leader", "follower"):
            raise read.fail(f"{key}.role", "must be 'leader' or 'follower'")
        if uav.get("role") == "leader" and i != 0:
            raise read.fail(f"{key}.role", "the leader must be the first UAV (highest planning priority)")
        ids.append(uav_id)
        for point_key in ("start", "goal"):
            point = read.vector(uav[point_key], f"{key}.{point_key}", 3) * scale
            outside = (point < flying_range[:, 0]) | (point > flying_range[:, 1])
            if np.any(outside):
                axis = "xyz"[int(np.argmax(outside))]
                raise read.fail(f"{key}.{point_key}", f"{axis} outside flying_range.{axis}")
            ground = float(terrain.height(point[0], point[1]))
            if point[2] < ground - GROUND_TOLERANCE_M:
                raise read.fail(f"{key}.{point_key}",
                                f"below the terrain (z = {point[2]:.1f} m, ground = {ground:.1f} m)")
            (starts if point_key == "start" else goals).append(point)
    return np.array(ids, dtype=np.int64), np.array(starts), np.array(goals)


def _parse_static(read: _Reader, data: Any, scale: float) -> StaticObstacles:
    items = read.sequence(data, "static_obstacles")
    centres, radii, heights = [], [], []
    for i, item in enumerate(items):
        key = f"static_obstacles[{i}]"
        item = read.mapping(item, key, {"position", "radius", "height"})
        centres.append(read.vector(item["position"], f"{key}.position", 2))
        radii.append(read.number(item["radius"], f"{key}.radius", positive=True))
        heights.append(read.number(item["height"], f"{key}.height", positive=True))
    if not items:
        return StaticObstacles.empty()
    return StaticObstacles(np.array(centres) * scale, np.array(radii) * scale, np.array(heights) * scale)


def _parse_dynamic(read: _Reader, data: Any, scale: float) -> tuple[DynamicObstacles, float]:
    items = read.sequence(data, "dynamic_obstacles")
    positions, velocities, radii, starts, periods = [], [], [], [], []
    maneuver_times, maneuver_velocities = [], []
    for i, item in enumerate(items):
        key = f"dynamic_obstacles[{i}]"
        item = read.mapping(item, key, {"position", "velocity", "radius"},
                            {"start_time", "measurement_period", "maneuver"})
        positions.append(read.vector(item["position"], f"{key}.position", 2))
        velocities.append(read.vector(item["velocity"], f"{key}.velocity", 2))
        radii.append(read.number(item["radius"], f"{key}.radius", positive=True))
        starts.append(read.number(item.get("start_time", 0.0), f"{key}.start_time", non_negative=True))
        periods.append(read.number(item.get("measurement_period", 0.5), f"{key}.measurement_period",
                                   positive=True))
        if "maneuver" in item:
            maneuver = read.mapping(item["maneuver"], f"{key}.maneuver", {"time", "velocity"})
            time = read.number(maneuver["time"], f"{key}.maneuver.time", non_negative=True)
            if time < starts[-1]:
                raise read.fail(f"{key}.maneuver.time", f"must be >= start_time ({starts[-1]:g} s)")
            maneuver_times.append(time)
            maneuver_velocities.append(read.vector(maneuver["velocity"], f"{key}.maneuver.velocity", 2))
        else:
            maneuver_times.append(math.inf)
            maneuver_velocities.append(velocities[-1])
    if not items:
        return DynamicObstacles.empty(), 0.5
    obstacles = DynamicObstacles(np.array(positions) * scale, np.array(velocities) * scale,
                                 np.array(radii) * scale, np.array(starts), np.array(maneuver_times),
                                 np.array(maneuver_velocities) * scale)
    return obstacles, float(min(periods))


def _parse_constraints(read: _Reader, data: Any, scale: float) -> ConstraintLimits:
    data = read.mapping(data, "constraints", {"leg_length", "max_turn_angle_deg", "max_climb_angle_deg",
                                               "max_altitude"})
    low, high = read.interval(data["leg_length"], "constraints.leg_length")
    if low < 0:
        raise read.fail("constraints.leg_length", "minimum must be >= 0")
    turn = read.number(data["max_turn_angle_deg"], "constraints.max_turn_angle_deg", positive=True)
    climb = read.number(data["max_climb_angle_deg"], "constraints.max_climb_angle_deg", positive=True)
    if turn > 180:
        raise read.fail("constraints.max_turn_angle_deg", "must be <= 180")
    if climb >= 90:
        raise read.fail("constraints.max_climb_angle_deg", "must be < 90")
    altitude = read.number(data["max_altitude"], "constraints.max_altitude", positive=True)
    return ConstraintLimits(low * scale, high * scale, math.radians(turn), math.radians(climb), altitude * scale)


def _parse_disturbances(read: _Reader, data: Any, scale: float, uav_ids: NDArray,
                        cruise_speed: float) -> Disturbances:
    data = read.mapping(data, "disturbances", set(), {"wind", "speed_limits"})
    wind = Wind()
    if "wind" in data:
        key = "disturbances.wind"
        item = read.mapping(data["wind"], key, set(), {"steady", "turbulence_std", "length_scale", "seed"})
        steady = read.vector(item.get("steady", [0.0, 0.0, 0.0]), f"{key}.steady", 3) * scale
        std = _turbulence_std(read, item.get("turbulence_std", 0.0), f"{key}.turbulence_std") * scale
        if "length_scale" in item:
            length_scale = read.number(item["length_scale"], f"{key}.length_scale", positive=True) * scale
        elif np.any(std > 0):
            raise read.fail(f"{key}.length_scale", "required key is missing (turbulence_std is not zero)")
        else:
            length_scale = 0.0
        seed = read.integer(item.get("seed", 0), f"{key}.seed", minimum=0)
        wind = Wind(steady=_triple(steady), turbulence_std=_triple(std),
                    length_scale=length_scale, reference_speed=cruise_speed, seed=seed)
    limits = []
    for i, item in enumerate(read.sequence(data.get("speed_limits", []), "disturbances.speed_limits")):
        key = f"disturbances.speed_limits[{i}]"
        item = read.mapping(item, key, {"uav", "start", "max_speed"}, {"end"})
        uav = read.integer(item["uav"], f"{key}.uav")
        if uav not in uav_ids:
            raise read.fail(f"{key}.uav", f"must be one of the scenario's UAV ids {uav_ids.tolist()}, got {uav}")
        start = read.number(item["start"], f"{key}.start", non_negative=True)
        end = read.number(item["end"], f"{key}.end") if "end" in item else math.inf
        if not end > start:
            raise read.fail(f"{key}.end", f"must be > start ({start:g} s), got {end:g}")
        max_speed = read.number(item["max_speed"], f"{key}.max_speed", positive=True) * scale
        limits.append(SpeedLimit(uav_id=uav, start=start, max_speed=max_speed, end=end))
    return Disturbances(wind=wind, speed_limits=tuple(limits))


def _triple(vector: NDArray[np.float64]) -> tuple[float, float, float]:
    """A 3-vector as a tuple of Python floats."""
    x, y, z = map(float, vector)
    return x, y, z


def _turbulence_std(read: _Reader, value: Any, key: str) -> NDArray[np.float64]:
    """σ per axis (x, y, z) from one number or [σ_h, σ_v]."""
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise read.fail(key, "must be one number or a list [horizontal, vertical]")
        horizontal, vertical = read.vector(value, key, 2)
        for index, sigma in enumerate((horizontal, vertical)):
            if sigma < 0:
                raise read.fail(f"{key}[{index}]", f"must be >= 0, got {sigma:g}")
        return np.array([horizontal, horizontal, vertical])
    return np.full(3, read.number(value, key, non_negative=True))
