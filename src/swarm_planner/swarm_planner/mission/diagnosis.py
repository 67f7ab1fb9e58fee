"""Why a path is infeasible: every violated constraint, on which leg, by how much.

:func:`diagnose` re-checks one path with the cost model's own primitives (costs.py, constraints.py)
and lists its violations, worst first. Kinds, with what ``leg`` and ``amount`` mean (legs count from
0 at the start; ``leg = -1``: the UAV parked at its goal after arrival):

| kind | check | leg | amount |
|---|---|---|---|
| ``terrain`` | Eq. (5): a sample below its required clearance | the leg | m below it |
| ``leg_length`` | Eq. (8) | the leg | m outside [l_min, l_max] |
| ``turn`` | Eq. (9), at the waypoint that starts the leg | the leg after the turn | deg over the limit |
| ``climb`` | Eq. (10) | the leg | deg over the limit |
| ``altitude`` | Eq. (11), at the waypoint that starts the leg | the leg | m above A_max |
| ``obstacle`` | Eq. (7), a static cylinder (``other`` = its index) | the leg | m inside d_safe |
| ``moving_obstacle`` | Eq. (7), a dynamic obstacle (``other`` = its index) | the leg | m inside d_safe |
| ``separation`` | Eq. (7), another UAV (``other`` = its id) at the same time | the leg, or -1 | m inside d_safe |

Range (Eq. 1) needs no entry: the encoding keeps every waypoint inside the flying range. The
distances are the cost model's certified lower bounds, so a path with no violation here is the
feasible one of :func:`~swarm_planner.mission.evaluation.evaluate_paths`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swarm_planner.mission.constraints import climb_angles, turn_angles
from swarm_planner.mission.costs import (
    certified_distance,
    pair_separations,
    parked_separations,
    relative_step,
    takeoff_zone,
    terrain_shortfall,
)
from swarm_planner.mission.evaluation import MissionContext, PathCost
from swarm_planner.mission.timing import leg_lengths, sample_legs, sample_times

KINDS = ("terrain", "leg_length", "turn", "climb", "altitude", "obstacle", "moving_obstacle", "separation")
UNITS = {"turn": "deg", "climb": "deg"}  # every other kind: m


@dataclass(frozen=True)
class Violation:
    """One violated constraint of a path (see the module docstring's table)."""

    kind: str
    leg: int
    amount: float  # m, or deg for turn and climb
    other: int = -1  # the other UAV's id (separation) or the obstacle's index; -1 otherwise

    @property
    def unit(self) -> str:
        return UNITS.get(self.kind, "m")

    def describe(self) -> str:
        """One line, e.g. ``separation with UAV 4 on leg 2: 120.5 m inside``."""
        where = "at its goal after arrival" if self.leg < 0 else f"on leg {self.leg}"
        subject = {"separation": f"separation with UAV {self.other}", "obstacle": f"obstacle {self.other}",
                   "moving_obstacle": f"moving obstacle {self.other}"}.get(self.kind, self.kind)
        how = {"terrain": "below the clearance", "leg_length": "outside the limits", "altitude": "above the ceiling",
               "climb": "over the limit", "turn": "over the limit"}.get(self.kind, "inside d_safe")
        return f"{subject} {where}: {self.amount:.1f} {self.unit} {how}"

    def as_dict(self) -> dict[str, str | int | float]:
        return {"kind": self.kind, "leg": self.leg, "amount": self.amount, "unit": self.unit, "other": self.other}


def _legs_over(values: NDArray[np.float64], limit: float) -> list[tuple[int, float]]:
    return [(int(leg), float(values[leg] - limit)) for leg in np.flatnonzero(values > limit)]


def _constraint_violations(path: NDArray[np.float64], context: MissionContext) -> list[Violation]:
    limits = context.constraints
    lengths = leg_lengths(path)
    short, long = limits.leg_length_min - lengths, lengths - limits.leg_length_max
    found = [Violation("leg_length", int(leg), float(max(short[leg], long[leg])))
             for leg in np.flatnonzero((short > 0) | (long > 0))]
    found += [Violation("turn", leg + 1, np.degrees(excess))
              for leg, excess in _legs_over(turn_angles(path), limits.max_turn_angle)]
    found += [Violation("climb", leg, np.degrees(excess))
              for leg, excess in _legs_over(climb_angles(path), limits.max_climb_angle)]
    found += [Violation("altitude", leg + 1, excess) for leg, excess in _legs_over(path[1:-1, 2], limits.max_altitude)]
    return found


def _obstacle_violations(kind: str, distance: NDArray[np.float64], limit: float) -> list[Violation]:
    """distance (L, S, C): per (leg, centre) the deepest intrusion."""
    depth = limit - distance.min(axis=1)  # (L, C)
    return [Violation(kind, int(leg), float(depth[leg, centre]), int(centre))
            for leg, centre in zip(*np.nonzero(depth > 0), strict=True)]


def diagnose(path: ArrayLike, context: MissionContext, other_ids: ArrayLike | None = None) -> tuple[Violation, ...]:
    """The violations of one path (P, 3) in ``context``, worst first within each kind (module docstring).

    ``other_ids``: the UAV id of each of ``context.others`` (default: ``context.other_ids``).
    """
    paths = np.asarray(path, dtype=float)[None]
    count = context.cost.samples_per_leg
    samples = sample_legs(paths, count)
    times = sample_times(paths, count, context.cruise_speed, context.start_time, context.departure_delay)
    safety = context.safety
    depth = terrain_shortfall(context.terrain.clearance(samples), takeoff_zone(paths, samples, safety), safety)[0]
    found = [Violation("terrain", int(leg), float(depth[leg].max())) for leg in np.flatnonzero((depth > 0).any(axis=1))]
    found += _constraint_violations(paths[0], context)
    spacing = (leg_lengths(paths) / (count - 1))[:, :, None, None]
    found += _obstacle_violations("obstacle", certified_distance(context.static_obstacles.clearance(samples),
                                                                 spacing)[0], safety.obstacle)
    dynamic = context.dynamic_obstacles
    truth = context.dynamic_truth
    axes = dynamic.positions_at(times, include_maneuvers=truth)
    found += _obstacle_violations("moving_obstacle", certified_distance(
        dynamic.clearance(samples, times, include_maneuvers=truth), relative_step(samples[..., None, :2] - axes))[0],
        safety.obstacle)
    ids = np.asarray(context.other_ids if other_ids is None else other_ids, dtype=np.int64)
    rows, _, certified = pair_separations(samples, times, context.other_paths, safety.uav)
    intrusion = safety.uav - certified.min(axis=-1)  # (M, L)
    found += [Violation("separation", int(leg), float(intrusion[pair, leg]), int(ids[rows[pair]]))
              for pair, leg in zip(*np.nonzero(intrusion > 0), strict=True)]
    rows, _, parked = parked_separations(paths, times, context.other_paths, safety.uav)
    found += [Violation("separation", -1, float(safety.uav - parked[pair]), int(ids[rows[pair]]))
              for pair in np.flatnonzero(parked < safety.uav)]
    return tuple(sorted(found, key=lambda v: (KINDS.index(v.kind), -v.amount)))


def describe_infeasible(costs: Sequence[tuple[int, PathCost]], limit: int = 10) -> list[str]:
    """One line per infeasible (UAV id, cost) with its worst three violations, at most ``limit`` lines
    (then one line counting the rest): what the planner node logs about a plan."""
    lines = [f"UAV {uav_id} infeasible: " + "; ".join(v.describe() for v in cost.violations[:3])
             for uav_id, cost in costs if not cost.feasible]
    return lines[:limit] + ([f"... and {len(lines) - limit} more infeasible UAVs"] if len(lines) > limit else [])
