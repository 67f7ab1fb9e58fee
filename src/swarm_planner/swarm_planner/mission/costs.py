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

BLOCK_SAMPLES = 1 << 16  # (other UAV, sample) pairs per block of the separation check: bounds the temporaries
# (measured: 2^12 to 2^20 within ±10 % on scenario 2 and a 100-UAV swarm; smaller blocks are slower)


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


def terrain_cost(paths: NDArray[np.float64], samples: NDArray[np.float64], terrain: GaussianTerrain,
                 safety: SafetyDistances, cost: CostParameters) -> TerrainTerm:
    """Eqs. (5)-(6): mountain terrain cost f_TR = Q / avg R, or epsilon through the mountains."""
    clearance = terrain.clearance(samples)  # (n, L, S)
    radius2 = safety.takeoff_radius**2
    in_zone = (_squared_distance(samples[..., :2], paths[:, None, None, 0, :2]) <= radius2) | (
        _squared_distance(samples[..., :2], paths[:, None, None, -1, :2]) <= radius2)
    too_low = np.where(in_zone, clearance < -GROUND_TOLERANCE_M, clearance < safety.terrain)
    through = cast(NDArray[np.bool_], too_low.any(axis=(1, 2)))  # (n,): too_low is 3-D
    avg_r = np.maximum(clearance, 0.0).mean(axis=(1, 2))
    floor = cost.terrain_q / cost.terrain_penalty if cost.terrain_penalty > 0 else np.finfo(float).tiny
    f_tr = np.where(through, cost.terrain_penalty, cost.terrain_q / np.maximum(avg_r, floor))
    min_clearance = np.where(in_zone, np.inf, clearance).min(axis=(1, 2))
    return TerrainTerm(f_tr, through, min_clearance)


def _squared_distance(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Squared Euclidean distance over the last axis (broadcasting), component-wise for speed."""
    difference = a - b
    return cast(NDArray[np.float64], sum(difference[..., axis] ** 2 for axis in range(difference.shape[-1])))


def _step(relative: NDArray[np.float64]) -> NDArray[np.float64]:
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
    dynamic_spacing = _step(samples[..., None, :2] - axes)
    dynamic_clearance = dynamic.clearance(samples, times, include_maneuvers=dynamic_truth)  # (n, L, S, M)
    dynamic_count, dynamic_min = _violations(certified_distance(dynamic_clearance, dynamic_spacing),
                                             safety.obstacle)

    uav_count = np.zeros(len(paths), dtype=np.int64)
    min_separation = np.full(len(paths), np.inf)
    block_size = max(1, BLOCK_SAMPLES // samples[..., 0].size)
    for block in others.chunks(block_size):  # component-wise on (K, n, L, S) arrays: the fastest layout
        relative = [samples[..., axis] - coordinate for axis, coordinate in enumerate(block.coordinates_at(times))]
        separation = np.sqrt(sum(component**2 for component in relative))
        step = np.sqrt(sum(np.diff(component, axis=3) ** 2 for component in relative)).max(axis=3, keepdims=True)
        certified = np.maximum(certified_distance(separation, step), 0.0)  # (K, n, L, S)
        flying_count = (certified < safety.uav).any(axis=3).sum(axis=(0, 2))  # (leg, other UAV) pairs
        flying_min = certified.min(axis=(0, 2, 3))
        parked = block.distance_after(paths[:, -1], times[:, -1, -1])  # (K, n): this UAV at its goal, K flying
        uav_count += flying_count + (parked < safety.uav).sum(axis=0)
        min_separation = np.minimum(min_separation, np.minimum(flying_min, parked.min(axis=0)))
    return CollisionTerm(static_count, dynamic_count, uav_count, np.minimum(static_min, dynamic_min),
                         min_separation)


def collision_cost(violations: NDArray[np.int64], cost: CostParameters) -> NDArray[np.float64]:
    """Eq. (7): collision cost f_CO = P_co x number of d_safe violations."""
    return cast(NDArray[np.float64], cost.collision_penalty * violations)
