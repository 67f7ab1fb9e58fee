"""The generated scenarios' patterns and their witness geometry (``swarm_analysis.scenario_generator``).

A :class:`Layout` is where the UAVs start and land (xy), their cruise band, their *budget* (how far
from its start a UAV must have reached its band, and from how far before its goal it may leave it)
and the world around them; the table of the patterns is in the generator's docstring.
:class:`WitnessGeometry` is the horizontal part of the witness, which the terrain does not change:
one straight line per UAV with its waypoints as one flat array, and the altitude profile (climb,
cruise, approach) that the start and goal altitudes complete. Pure numpy, metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

PATTERNS = ("line", "crossing", "converging", "swap")
SPACING = 1000.0  # m between neighbouring starts (line), goals (line, converging), radii (crossing)
BORDER = 5000.0  # m of world beyond the outermost starts and goals (line, converging, swap: in y)
CLEAR = 700.0  # m the witness keeps between UAVs: d_safe 500 + the planner's margin 100 + 100
LANE = 250.0  # m between the two lanes of a swap pair (< d_safe)
PAIR_SPACING = 2000.0  # m between swap pairs
CONVERGE = 2.0  # converging: start spacing / goal spacing
FAN_GAP = math.radians(10.0)  # crossing: the fans start this far above the axis through C
CRUISE_ALTITUDE = 1500.0  # m, the lowest band at most (above the 1200 m peaks)
MIN_CRUISE = 400.0  # m, the lowest band at least
LEG_MAX = 2000.0  # m, the witness's longest leg (horizontal)
SAMPLES = 2 * 19 + 1  # points per witness leg in the generator's checks: twice as dense as the cost model's 20


def lateral_order(n_uavs: int) -> list[int]:
    """UAV ids from left to right: the leader 0 in the middle, 1, 3, 5 ... on one side, 2, 4, 6 ... on the other."""
    left = list(range(1, n_uavs, 2))[::-1]
    right = list(range(2, n_uavs, 2))
    return [*left, 0, *right]


@dataclass(frozen=True)
class Layout:
    """Starts and goals (N, 2), cruise bands (N,), budgets (N,) m and the world [[x0, x1], [y0, y1]] m."""

    starts: NDArray[np.float64]
    goals: NDArray[np.float64]
    band: NDArray[np.int64]
    budget: NDArray[np.float64]
    world: NDArray[np.float64]


def _abreast(n: int, spacing: float) -> NDArray[np.float64]:
    """Lateral offsets (N,) of a line abreast about 0, by UAV id, in lateral_order."""
    offsets = np.empty(n)
    offsets[lateral_order(n)] = (np.arange(n) - (n - 1) / 2.0) * spacing
    return offsets


def _parallel(starts_y: NDArray, goals_y: NDArray, route: float, size: float, band: NDArray,
              budget: NDArray | float) -> Layout:
    """Starts at x = 0, goals at x = route, the world [0, size] long and wide enough for BORDER in y."""
    low, high = min(starts_y.min(), goals_y.min()), max(starts_y.max(), goals_y.max())
    breadth = max(size, high - low + 2 * BORDER)
    shift = (breadth - (high - low)) / 2.0 - low
    n = len(starts_y)
    budgets = np.broadcast_to(np.asarray(budget, dtype=float), (n,)).copy()
    return Layout(np.column_stack([np.zeros(n), starts_y + shift]),
                  np.column_stack([np.full(n, route), goals_y + shift]), band, budgets,
                  np.array([[0.0, size], [0.0, breadth]]))


def layout(pattern: str, n: int, route: float, size: float) -> Layout:
    """The pattern's layout of n UAVs with route length ``route`` (m) in a world at least ``size`` (m) wide."""
    ids = np.arange(n)
    if pattern == "line":
        y = _abreast(n, SPACING)
        return _parallel(y, y, route, size, np.zeros(n, dtype=np.int64), (route - SPACING) / 2.0)
    if pattern == "converging":
        y = _abreast(n, SPACING)
        lengths = np.hypot(route, (CONVERGE - 1.0) * y)
        return _parallel(CONVERGE * y, y, route, size, np.zeros(n, dtype=np.int64), (lengths - SPACING) / 2.0)
    if pattern == "swap":
        lane = _abreast((n + 1) // 2, PAIR_SPACING)[ids // 2] + LANE * (ids % 2)
        layout_ = _parallel(lane, lane, route, size, ids % 2, route / 2.0 - CLEAR)
        odd = ids % 2 == 1  # 2p + 1 flies the other way, on the upper lane
        layout_.starts[odd, 0], layout_.goals[odd, 0] = route, 0.0
        return layout_
    if pattern == "crossing":
        return _crossing(n, route, size)
    raise ValueError(f"--pattern must be one of {', '.join(PATTERNS)}, got {pattern!r}")


def _crossing(n: int, route: float, size: float) -> Layout:
    """Group A (even ids) west of C, B (odd ids) east, each goal the start reflected through C (module table)."""
    ids = np.arange(n)
    k = ids // 2  # rank within the group: radius and angle
    radii = route / 2.0 + np.arange((n + 1) // 2) * SPACING
    angles = FAN_GAP + np.concatenate([[0.0], np.cumsum(np.arcsin(CLEAR / radii[:-1]))])
    if angles[-1] > math.pi / 2 - FAN_GAP:
        raise ValueError(f"--uavs {n}: the crossing fans would overlap at --size {size / 1000:g} km; "
                         "use a larger --size or fewer UAVs")
    west = np.where(ids % 2 == 0, -1.0, 1.0)  # A starts west of C, B east
    offsets = radii[k, None] * np.column_stack([west * np.cos(angles[k]), np.sin(angles[k])])
    half = np.maximum(size / 2.0, np.abs(offsets).max(axis=0) + BORDER)
    conflict = CLEAR / math.sin(2 * FAN_GAP)  # m around C inside which an A and a B line come closer than CLEAR
    return Layout(half + offsets, half - offsets, ids % 2, radii[k] - conflict,
                  np.column_stack([np.zeros(2), 2 * half]))


def band_altitudes(plan: Layout, climb_slope: float) -> NDArray[np.float64] | None:
    """Cruise altitude (N,) m of every UAV: the lowest band as high as CRUISE_ALTITUDE, bands CLEAR apart, every
    band reached (at ``climb_slope`` from z = 0) within the budget; None if the lowest band is below MIN_CRUISE."""
    lowest = min(CRUISE_ALTITUDE, float(np.min(climb_slope * plan.budget - plan.band * CLEAR)))
    return None if lowest < MIN_CRUISE else lowest + plan.band * CLEAR


def minimum_size_km(pattern: str, n: int, climb_slope: float, route_fraction: float) -> int | None:
    """The smallest whole --size (km, up to 1000) whose layout has band altitudes."""
    for size_km in range(10, 1001):
        size = size_km * 1000.0
        try:
            if band_altitudes(layout(pattern, n, route_fraction * size, size), climb_slope) is not None:
                return size_km
        except ValueError:  # the crossing fans overlap
            continue
    return None


@dataclass(frozen=True)
class WitnessGeometry:
    """The witness's horizontal geometry: Q waypoints of N straight paths as one flat array.

    Each path climbs from its start to its band altitude over ``climb`` m (horizontal), cruises,
    and approaches its goal over the last ``approach`` m; each of the three parts is split into
    equal legs of at most LEG_MAX.
    """

    owner: NDArray[np.int64]  # (Q,) UAV index of each waypoint, paths one after the other
    distance: NDArray[np.float64]  # (Q,) m, horizontal distance from the path's start
    xy: NDArray[np.float64]  # (Q, 2)
    climb: NDArray[np.float64]  # (N,) m
    approach: NDArray[np.float64]  # (N,) m
    length: NDArray[np.float64]  # (N,) m, horizontal route length
    altitude: NDArray[np.float64]  # (N,) m, band altitude

    @classmethod
    def build(cls, plan: Layout, altitude: NDArray, climb_slope: float) -> WitnessGeometry:
        length = np.linalg.norm(plan.goals - plan.starts, axis=1)
        climb, approach = altitude / climb_slope, plan.budget
        parts = np.column_stack([climb, length - climb - approach, approach])  # (N, 3)
        legs = np.maximum(np.ceil(parts / LEG_MAX), 1).astype(np.int64)
        points = legs.copy()
        points[:, 2] += 1  # the goal closes the last part
        counts = points.ravel()
        first = np.column_stack([np.zeros(len(length)), climb, length - approach]).ravel()
        step = (parts / legs).ravel()
        index = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        distance = np.repeat(first, counts) + index * np.repeat(step, counts)
        owner = np.repeat(np.arange(len(length)), points.sum(axis=1))
        xy = plan.starts[owner] + (distance / length[owner])[:, None] * (plan.goals - plan.starts)[owner]
        geometry = cls(owner, distance, xy, climb, approach, length, altitude)
        first, last = geometry.ends
        xy[first], xy[last] = plan.starts, plan.goals  # exactly the scenario's
        return geometry

    @property
    def legs(self) -> NDArray[np.int64]:
        """Index of the first waypoint of every leg (L,)."""
        return np.flatnonzero(self.owner[:-1] == self.owner[1:])

    @property
    def ends(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Index of every path's first and last waypoint, (N,) each."""
        cuts = np.flatnonzero(np.diff(self.owner)) + 1
        return np.r_[0, cuts], np.r_[cuts - 1, len(self.owner) - 1]

    def altitudes(self, start_z: NDArray, goal_z: float) -> NDArray[np.float64]:
        """Waypoint altitudes (Q,): from ``start_z`` (N,) up to the band, the band, then to ``goal_z``."""
        d, h, owner = self.distance, self.altitude[self.owner], self.owner
        rise = start_z[owner] + (h - start_z[owner]) * np.minimum(d / self.climb[owner], 1.0)
        into_approach = np.maximum(d - (self.length - self.approach)[owner], 0.0) / self.approach[owner]
        z = np.where(into_approach > 0, h + (goal_z - h) * into_approach, rise)
        first, last = self.ends
        z[first], z[last] = start_z, goal_z  # exactly the scenario's
        return z

    def slopes_ok(self, start_z: NDArray, goal_z: float, climb_slope: float) -> bool:
        """Climb and approach no steeper than ``climb_slope``."""
        return bool(np.all(np.abs(self.altitude - start_z) <= climb_slope * self.climb + 1e-9)
                    and np.all(np.abs(goal_z - self.altitude) <= climb_slope * self.approach + 1e-9))

    def split(self, z: NDArray) -> list[NDArray[np.float64]]:
        """Per-UAV waypoints (P_i, 3) from the waypoint altitudes (Q,)."""
        return np.split(np.column_stack([self.xy, z]), self.ends[0][1:])


class WitnessSamples:
    """The witness's legs sampled at SAMPLES points each (a cost model's 20 among them); the take-off zones."""

    def __init__(self, geometry: WitnessGeometry, starts: NDArray, goals: NDArray, takeoff_radius: float,
                 speed: float) -> None:
        self.geometry, self.legs, self.speed = geometry, geometry.legs, speed
        self.fraction = np.linspace(0.0, 1.0, SAMPLES)
        self.xy = self.along(geometry.xy)  # (L, S, 2)
        owner = geometry.owner[self.legs, None]
        radius2 = takeoff_radius**2
        self.in_zone = ((((self.xy - starts[owner]) ** 2).sum(-1) <= radius2)
                        | (((self.xy - goals[owner]) ** 2).sum(-1) <= radius2))  # (L, S)

    def along(self, values: NDArray) -> NDArray:
        """Waypoint values (Q, ...) interpolated at the samples: (L, S, ...)."""
        first, last = values[self.legs][:, None], values[self.legs + 1][:, None]
        return first + self.fraction.reshape((1, -1) + (1,) * (values.ndim - 1)) * (last - first)

    def points(self, z: NDArray) -> tuple[NDArray, NDArray]:
        """Sample points (L, S, 3) and times (L, S) (``speed`` from t = 0) for waypoint altitudes z (Q,)."""
        owner = self.geometry.owner
        legs = np.r_[0.0, np.linalg.norm(np.diff(np.column_stack([self.geometry.xy, z]), axis=0), axis=1)]
        legs[np.r_[False, np.diff(owner) != 0]] = 0.0  # a path's start is no leg
        travelled = np.cumsum(legs)
        travelled -= np.repeat(travelled[self.geometry.ends[0]], np.bincount(owner))
        return np.concatenate([self.xy, self.along(z)[..., None]], axis=-1), self.along(travelled / self.speed)
