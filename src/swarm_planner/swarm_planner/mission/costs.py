"""The cost terms of paper §2.3 (Eqs. 4-7), vectorized over a batch of paths (n, P, 3).

Inputs are the paths and their leg samples (n, L, S, 3) with passing times (n, L, S) (see
timing.py); no loop runs over paths or samples. Choices where the paper is silent:

- f_LE (Eq. 4) is expressed in the scenario's length unit (``CostParameters.length_unit``, km for
  the paper's scenarios) so that it keeps the paper's balance with the unitless f_TR and f_CO.
- f_TR (Eqs. 5-6): R is the vertical clearance z - terrain(x, y) of every leg sample (the paper
  says "the vertical distance ... directly beneath"), clipped at 0; avg R is their mean. The path
  goes "through the mountains" (f_TR = epsilon) when a sample outside the take-off/landing zones
  is closer than ``safety.terrain`` to the ground (0 would be the literal "inside"), or when a
  sample inside a zone is more than GROUND_TOLERANCE_M below the surface: starts sit on the
  ground at z = 0, where the summed Gaussians are a few mm above 0. A zone is everything within
  ``safety.takeoff_radius`` (horizontally) of the path's first or last point. Q / avg R is capped
  at epsilon, so a path through the terrain is never cheaper than a clear one.
- f_CO (Eq. 7): one violation is one (leg, collision centre) pair with at least one sample of the
  leg closer than d_safe to that centre, not one per sample. Collision centres are the static
  cylinders (signed distance to the solid < safety.obstacle), the dynamic obstacles at the
  sample's time (signed horizontal distance to the moving cylinder < safety.obstacle) and every
  higher-priority UAV at the same time (distance < safety.uav). A higher-priority UAV still flying
  past this UAV's goal after this UAV has arrived there (exact distance to the rest of its path)
  counts as one more violation.
- The distance "at a sample" is certified for the continuous leg: the optimizer otherwise slips
  between samples (measured on scenario 2 with 20 samples per leg: 33 of 72 sample-feasible paths
  came up to 57 m inside d_safe between samples). With h the largest displacement between two
  consecutive samples relative to the collision centre (leg length / (S - 1) for static
  obstacles, the relative motion for moving ones), a sampled distance d stands for
  sqrt(d^2 - h^2/4) (d - h/2 when d < h/2), a lower bound of the true closest approach for any
  obstacle shape when the relative motion between two samples is linear (always for static
  obstacles and the constant-velocity prediction; approximately when the other UAV turns between
  two samples). So a leg violates d_safe when a sample is closer than sqrt(d_safe^2 + h^2/4), and
  the reported minimum clearances/separations are these lower bounds.
- Broad phase (:func:`near_pairs`): a path is compared only with the other UAVs whose space-time
  boxes come within d_safe + the sampling step of it; the pairs left out are certified clear, so
  the violation counts (and the fitness) are those of the all-pairs check, bit for bit, and the
  plan time grows with the UAVs that come near, not with N. The reported minimum separation is
  over the UAVs kept (inf when none comes that near).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from swarm_planner.mission.timing import PathBundle, leg_lengths
from world_sim.obstacles import DynamicObstacles, StaticObstacles
from world_sim.scenario import GROUND_TOLERANCE_M, CostParameters, SafetyDistances
from world_sim.terrain import GaussianTerrain


def flight_length_cost(paths: NDArray[np.float64], length_unit: float) -> tuple[NDArray, NDArray]:
    """Eq. (4): flight length cost f_LE (in length_unit) and the length in metres; both (n,)."""
    length = leg_lengths(paths).sum(axis=-1)
    return length / length_unit, length


@dataclass(frozen=True)
class TerrainTerm:
    """f_TR of a batch and what it was derived from; arrays (n,)."""

    cost: NDArray[np.float64]  # f_TR
    through_terrain: NDArray[np.bool_]  # epsilon applied
    min_clearance: NDArray[np.float64]  # m, over samples outside the take-off/landing zones (inf if none)
    depth: NDArray[np.float64]  # m, of the deepest sample below its required clearance (0: clear)


def terrain_cost(paths: NDArray[np.float64], samples: NDArray[np.float64], terrain: GaussianTerrain,
                 safety: SafetyDistances, cost: CostParameters) -> TerrainTerm:
    """Eqs. (5)-(6): mountain terrain cost f_TR = Q / avg R, or epsilon through the mountains."""
    clearance = terrain.clearance(samples)  # (n, L, S)
    in_zone = takeoff_zone(paths, samples, safety)
    depth = terrain_shortfall(clearance, in_zone, safety).max(axis=(1, 2), initial=-np.inf)  # (n,)
    through = depth > 0
    avg_r = np.maximum(clearance, 0.0).mean(axis=(1, 2))
    floor = cost.terrain_q / cost.terrain_penalty if cost.terrain_penalty > 0 else np.finfo(float).tiny
    f_tr = np.where(through, cost.terrain_penalty, cost.terrain_q / np.maximum(avg_r, floor))
    min_clearance = np.where(in_zone, np.inf, clearance).min(axis=(1, 2))
    return TerrainTerm(f_tr, through, min_clearance, np.maximum(depth, 0.0))


def takeoff_zone(paths: NDArray[np.float64], samples: NDArray[np.float64],
                 safety: SafetyDistances) -> NDArray[np.bool_]:
    """Samples (n, L, S) within ``safety.takeoff_radius`` (horizontally) of their path's first or last point."""
    radius2 = safety.takeoff_radius**2
    return cast(NDArray[np.bool_], (_squared_distance(samples[..., :2], paths[:, None, None, 0, :2]) <= radius2) | (
        _squared_distance(samples[..., :2], paths[:, None, None, -1, :2]) <= radius2))


def terrain_shortfall(clearance: NDArray[np.float64], in_zone: NDArray[np.bool_],
                      safety: SafetyDistances) -> NDArray[np.float64]:
    """Eq. (5)'s "through the mountains" test per sample, as a depth (m): how far a sample is below the
    clearance it needs (safety.terrain, or -GROUND_TOLERANCE_M inside a take-off/landing zone); > 0 fails."""
    return np.where(in_zone, -GROUND_TOLERANCE_M, safety.terrain) - clearance


def _squared_distance(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Squared Euclidean distance over the last axis (broadcasting), component-wise for speed."""
    difference = a - b
    return cast(NDArray[np.float64], sum(difference[..., axis] ** 2 for axis in range(difference.shape[-1])))


def relative_step(relative: NDArray[np.float64]) -> NDArray[np.float64]:
    """Largest displacement between consecutive samples of a leg: relative (n, L, S, ..., k) -> (n, L, 1, ...)."""
    steps = np.diff(relative, axis=2)
    return np.sqrt(sum(steps[..., axis] ** 2 for axis in range(steps.shape[-1]))).max(axis=2, keepdims=True)


def certified_distance(distance: NDArray[np.float64], spacing: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lower bound of the continuous distance near samples whose relative positions are ``spacing`` apart.

    The closest approach lies within spacing / 2 of a sample; a distance d >= spacing / 2 at that
    sample bounds it by sqrt(d^2 - spacing^2 / 4), a smaller one by d - spacing / 2 (1-Lipschitz).
    """
    half = 0.5 * spacing
    return np.where(distance > half, np.sqrt(np.maximum(distance * distance - half * half, 0.0)), distance - half)


def _violations(distance: NDArray[np.float64], limit: float) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Count (leg, centre) pairs closer than limit and the minimum; distance is (n, L, S, C)."""
    return (distance < limit).any(axis=2).sum(axis=(1, 2)), distance.min(axis=(1, 2, 3), initial=np.inf)


@dataclass(frozen=True)
class CollisionTerm:
    """d_safe violations of a batch by kind and the closest (certified) distances; arrays (n,)."""

    static: NDArray[np.int64]
    dynamic: NDArray[np.int64]
    uav: NDArray[np.int64]
    min_obstacle_clearance: NDArray[np.float64]  # m, to static and dynamic obstacles (inf if none)
    min_uav_separation: NDArray[np.float64]  # m, to the given UAVs at equal time (inf if none)

    @property
    def count(self) -> NDArray[np.int64]:
        return self.static + self.dynamic + self.uav


def collision_violations(paths: NDArray[np.float64], samples: NDArray[np.float64], times: NDArray[np.float64],
                         static: StaticObstacles, dynamic: DynamicObstacles, others: PathBundle,
                         safety: SafetyDistances, *, dynamic_truth: bool = False) -> CollisionTerm:
    """Eq. (7): the d_safe violations counted by f_CO (see the module docstring for one violation).

    ``dynamic_truth`` checks the dynamic obstacles' true motion (maneuvers) instead of the
    constant-velocity prediction the planner works with.
    """
    spacing = (leg_lengths(paths) / (samples.shape[2] - 1))[:, :, None, None]  # (n, L, 1, 1)
    static_count, static_min = _violations(certified_distance(static.clearance(samples), spacing),
                                           safety.obstacle)
    axes = dynamic.positions_at(times, include_maneuvers=dynamic_truth)  # (n, L, S, M, 2)
    dynamic_spacing = relative_step(samples[..., None, :2] - axes)
    dynamic_clearance = dynamic.clearance(samples, times, include_maneuvers=dynamic_truth)  # (n, L, S, M)
    dynamic_count, dynamic_min = _violations(certified_distance(dynamic_clearance, dynamic_spacing),
                                             safety.obstacle)

    uav_count, min_separation = uav_separation(paths, samples, times, others, safety.uav)
    return CollisionTerm(static_count, dynamic_count, uav_count, np.minimum(static_min, dynamic_min),
                         min_separation)


def _box_gap2(lower_a: NDArray, upper_a: NDArray, lower_b: NDArray, upper_b: NDArray) -> NDArray[np.float64]:
    """Squared distance between axis-aligned boxes (..., k) given by their corners (broadcasting)."""
    gap = np.maximum(np.maximum(lower_a - upper_b, lower_b - upper_a), 0.0)
    return cast(NDArray[np.float64], (gap * gap).sum(axis=-1))


def near_pairs(samples: NDArray[np.float64], times: NDArray[np.float64], others: PathBundle,
               limit: float) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Broad phase of the separation check: the (other UAV k, path n) pairs that may come closer than
    ``limit`` (certified) at equal times, sorted by k; every other pair is certified clear.

    A pair is kept when some leg of path n and some space-time box of path k (a leg, or the path
    parked at its start before departure / at its goal after arrival) overlap in time and come within
    limit + h in space, h = the leg's sample spacing + k's top speed x the leg's sample interval
    (>= the relative displacement between two samples). A pair dropped has every sampled distance
    d >= limit + h, so its certified distance sqrt(d^2 - h^2/4) exceeds ``limit``: no violation is lost.
    """
    count = times.shape[-1]
    lower_xyz, upper_xyz = samples.min(axis=2), samples.max(axis=2)  # (n, L, 3)
    span = (count - 1) if count > 1 else 1
    spacing = np.linalg.norm(samples[:, :, -1] - samples[:, :, 0], axis=-1) / span  # (n, L)
    interval = (times[:, :, -1] - times[:, :, 0]) / span
    reach = limit + spacing.max(axis=1)[None] + others.max_speed[:, None] * interval.max(axis=1)[None]  # (K, n)
    close = _box_gap2(lower_xyz.min(axis=1)[None], upper_xyz.max(axis=1)[None], others.lower[:, None],
                      others.upper[:, None]) <= reach * reach  # whole paths, (K, n)
    rows, columns = np.nonzero(close)
    if len(rows) == 0:
        return rows, columns
    lower = np.concatenate([lower_xyz, times[:, :, :1]], axis=-1)[columns][:, :, None]  # (M, L, 1, 4)
    upper = np.concatenate([upper_xyz, times[:, :, -1:]], axis=-1)[columns][:, :, None]
    box_lower, box_upper = others.box_lower[rows][:, None], others.box_upper[rows][:, None]  # (M, 1, B, 4)
    in_time = (lower[..., 3] <= box_upper[..., 3]) & (box_lower[..., 3] <= upper[..., 3])  # (M, L, B)
    leg_reach = limit + spacing[columns] + others.max_speed[rows, None] * interval[columns]  # (M, L)
    near = in_time & (_box_gap2(lower[..., :3], upper[..., :3], box_lower[..., :3], box_upper[..., :3])
                      <= (leg_reach * leg_reach)[..., None])
    keep = near.any(axis=(1, 2))
    return rows[keep], columns[keep]


def uav_separation(paths: NDArray[np.float64], samples: NDArray[np.float64], times: NDArray[np.float64],
                   others: PathBundle, limit: float) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Eq. (7)'s UAV part: (leg, other UAV) pairs closer than ``limit`` (certified, at equal times),
    plus one per other UAV still flying past this UAV's goal after its arrival; and the closest
    certified distance to the UAVs the broad phase (:func:`near_pairs`) keeps (inf if none). (n,) each."""
    n = len(paths)
    count, closest = np.zeros(n, dtype=np.int64), np.full(n, np.inf)
    rows, columns, certified = pair_separations(samples, times, others, limit)
    if len(rows):
        count += np.bincount(columns, (certified < limit).any(axis=-1).sum(axis=-1), minlength=n).astype(np.int64)
        np.minimum.at(closest, columns, certified.min(axis=(1, 2)))
    rows, columns, parked = parked_separations(paths, times, others, limit)
    if len(rows):
        count += np.bincount(columns, parked < limit, minlength=n).astype(np.int64)
        np.minimum.at(closest, columns, parked)
    return count, closest


def pair_separations(samples: NDArray[np.float64], times: NDArray[np.float64], others: PathBundle,
                     limit: float) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """The near (other UAV k, path n) pairs and their certified distances (M, L, S) at equal times."""
    rows, columns = near_pairs(samples, times, others, limit)
    relative = samples[columns].transpose(3, 0, 1, 2) - others.coordinates_of(rows, times[columns])  # (3, M, L, S)
    separation = np.sqrt(sum(component**2 for component in relative))
    step = np.sqrt(sum(np.diff(component, axis=-1) ** 2 for component in relative)).max(axis=-1, keepdims=True)
    return rows, columns, np.maximum(certified_distance(separation, step), 0.0)


def parked_separations(paths: NDArray[np.float64], times: NDArray[np.float64], others: PathBundle,
                       limit: float) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """(k, n) pairs where UAV k may pass within ``limit`` of path n's goal after n has arrived there,
    and the exact distances (M,) from that goal to the rest of k's path."""
    arrival, goal = times[:, -1, -1], paths[:, -1]
    rows, columns = np.nonzero((others.times[:, -1][:, None] > arrival[None])  # k still flying then (K, n)
                               & (_box_gap2(goal[None], goal[None], others.lower[:, None], others.upper[:, None])
                                  < limit * limit))
    return rows, columns, others.distance_after(rows, goal[columns], arrival[columns])


def collision_cost(violations: NDArray[np.int64], cost: CostParameters) -> NDArray[np.float64]:
    """Eq. (7): collision cost f_CO = P_co x number of d_safe violations."""
    return cast(NDArray[np.float64], cost.collision_penalty * violations)
