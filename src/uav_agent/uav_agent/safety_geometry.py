"""What the safety filter checks against, and the closed-form manoeuvres it checks (uav_agent.safety_filter).

Hazards: one UAV's terrain, cylinders and geofence (the scenario's one model of each); Traffic and
MovingObstacles: the other UAVs and the moving obstacles as the agent knows them; backup_positions:
the backup manoeuvres in closed form; right_circles and PairCircles: the turning-circle pair barrier
between UAVs that fly the filter. Pure (no ROS), vectorized.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from world_sim.dynamics import G
from world_sim.scenario import Scenario


@dataclass(frozen=True)
class Hazards:
    """What one UAV must keep clear of, from its scenario (one terrain, obstacle and fence model)."""

    scenario: Scenario
    takeoff_points: NDArray[np.float64]  # (2, 2) the UAV's own start and goal (terrain rule waived near them)

    @classmethod
    def of(cls, scenario: Scenario, uav_id: int) -> Hazards:
        row = scenario.index_of(uav_id)
        return cls(scenario, np.stack([scenario.starts[row, :2], scenario.goals[row, :2]]))

    def slope_within(self, centre: NDArray, reach: float) -> float:
        """An upper bound of the terrain's slope |∇z| within ``reach`` (horizontal) of ``centre``: per peak
        A e^(-q/2) √q / σ_min with q ≥ (gap / σ_max)², whose maximum over q is e^(-1/2) at q = 1."""
        terrain = self.scenario.terrain
        gaps = np.maximum(np.linalg.norm(terrain.centres - centre[:2], axis=1) - reach, 0.0)
        gaps = gaps / terrain.sigmas.max(axis=1)
        shape = np.where(gaps <= 1.0, math.exp(-0.5), gaps * np.exp(-0.5 * gaps**2))
        return float((terrain.amplitudes / terrain.sigmas.min(axis=1) * shape).sum())

    def static_margins(self, points: NDArray, spacing: NDArray, model_margin: float, slope: float,
                       ramp: float = 0.0) -> NDArray:
        """(..., 3) terrain, cylinder and geofence margins of points (..., 3); ``spacing`` (...) the
        distance to the next sample (half of it is allowed for between samples, with the terrain's
        ``slope`` bound there). The terrain rule is waived near the UAV's start and goal: within
        (1 - ``ramp``) x the take-off radius wholly; over the zone's outer ``ramp`` fraction the required
        clearance (limit + allowances) grows linearly to its full value at the zone's edge, so that the
        barrier is continuous where a climbing UAV leaves the zone (ramp 0: a step at the edge)."""
        scenario, limits = self.scenario, self.scenario.safety
        half = 0.5 * spacing
        required = limits.terrain + model_margin + half * (1 + slope)
        near = np.linalg.norm(points[..., None, :2] - self.takeoff_points, axis=-1).min(axis=-1)
        radius = limits.takeoff_radius
        share = np.clip((near - (1.0 - ramp) * radius) / (ramp * radius), 0.0, 1.0) if ramp > 0 and radius > 0 \
            else (near > radius).astype(float)
        terrain = np.where(share > 0, scenario.terrain.clearance(points) - share * required, np.inf)
        if len(scenario.static_obstacles):
            cylinders = scenario.static_obstacles.clearance(points).min(axis=-1) - limits.obstacle - model_margin - half
        else:
            cylinders = np.full(points.shape[:-1], np.inf)
        box = scenario.flying_range
        walls = np.stack([points[..., 0] - box[0, 0], box[0, 1] - points[..., 0], points[..., 1] - box[1, 0],
                          box[1, 1] - points[..., 1]], axis=-1).min(axis=-1) - half
        fence = np.minimum(walls, scenario.constraints.max_altitude - points[..., 2]) - model_margin
        return np.stack([terrain, cylinders, fence], axis=-1)

    def within_reach(self, position: NDArray, reach: float, low: float, high: float, allowance: float
                     ) -> NDArray[np.bool_]:
        """(3,) whether terrain, cylinders, geofence can bind for trajectories that stay within ``reach``
        (horizontal) of ``position`` between altitudes ``low`` and ``high`` (exact bounds: False = clear)."""
        scenario, limits = self.scenario, self.scenario.safety
        terrain = scenario.terrain
        gaps = np.maximum(np.linalg.norm(terrain.centres - position[:2], axis=1) - reach, 0.0)
        highest = float((terrain.amplitudes * np.exp(-0.5 * (gaps / terrain.sigmas.max(axis=1)) ** 2)).sum())
        near_terrain = low - highest < limits.terrain + allowance
        cylinders = scenario.static_obstacles
        near_cylinder = bool(len(cylinders)) and bool(np.any(
            (np.linalg.norm(cylinders.centres - position[:2], axis=1) - cylinders.radii - reach
             < limits.obstacle + allowance) & (low - cylinders.heights < limits.obstacle + allowance)))
        box = scenario.flying_range
        wall = min(position[0] - box[0, 0], box[0, 1] - position[0], position[1] - box[1, 0], box[1, 1] - position[1])
        near_fence = wall - reach < allowance or scenario.constraints.max_altitude - high < allowance
        return np.array([near_terrain, near_cylinder, near_fence])


@dataclass(frozen=True)
class Traffic:
    """The other UAVs as this agent knows them: last received states, their age, who cooperates."""

    positions: NDArray[np.float64]  # (K, 3) at their stamps
    velocities: NDArray[np.float64]  # (K, 3)
    ages: NDArray[np.float64]  # (K,) s, now − stamp
    ids: tuple[int, ...] = ()
    cooperating: NDArray[np.bool_] | None = None  # (K,) flies under this same filter (None: nobody does)

    @classmethod
    def none(cls) -> Traffic:
        return cls(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))

    @property
    def cooperates(self) -> NDArray[np.bool_]:
        return np.zeros(len(self.ages), bool) if self.cooperating is None else np.asarray(self.cooperating, bool)

    def subset(self, keep: NDArray[np.bool_]) -> Traffic:
        ids = tuple(i for i, k in zip(self.ids, keep, strict=False) if k)
        return Traffic(self.positions[keep], self.velocities[keep], self.ages[keep], ids, self.cooperates[keep])


@dataclass(frozen=True)
class MovingObstacles:
    """Moving cylinders as last observed: axes (M, 2), velocities (M, 2), radii (M,), ages (M,) s."""

    centres: NDArray[np.float64]
    velocities: NDArray[np.float64]
    radii: NDArray[np.float64]
    ages: NDArray[np.float64]

    @classmethod
    def none(cls) -> MovingObstacles:
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0))


def _arc(speed_h: NDArray, heading: NDArray, omega: NDArray, duration: NDArray) -> tuple[NDArray, NDArray]:
    """Horizontal displacement (dx, dy) of a turn at rate omega (≠ 0) for ``duration`` from ``heading``."""
    radius = speed_h / omega
    end = heading + omega * duration
    return radius * (np.sin(end) - np.sin(heading)), -radius * (np.cos(end) - np.cos(heading))


def backup_positions(position: NDArray, velocity: NDArray, turn_rate: NDArray, turn_time: NDArray,
                     climb_rates: NDArray, horizon: float, ceiling: float, envelope_time: float,
                     times: NDArray) -> NDArray:
    """Closed-form positions (R, B, S, 3) of the backups from (R, 3) states at times (S,) s.

    Backup b: a turn at ``turn_rate`` (R, B) rad/s (≠ 0, + left) for ``turn_time`` (R, B) s (inf: a
    circle), then straight on until ``horizon``, then a circle at the same rate; the horizontal
    speed held. Vertical: ḣ(s) = λ_b + (ḣ₀ − λ_b) e^(−s/τ_e) towards ``climb_rates`` (B,) m/s, a
    climb held at the ceiling (or at the current altitude if above it)."""
    speed_h = np.hypot(velocity[:, 0], velocity[:, 1])[:, None, None]
    heading = np.arctan2(velocity[:, 1], velocity[:, 0])[:, None, None]
    omega = turn_rate[:, :, None]
    turning = np.minimum(turn_time, horizon)[:, :, None]
    s = times[None, None, :]
    first = np.minimum(s, turning)
    x1, y1 = _arc(speed_h, heading, omega, first)
    straight = np.clip(s, turning, horizon) - turning
    course = heading + omega * turning
    circle = np.maximum(s - horizon, 0.0)
    x3, y3 = _arc(speed_h, course, omega, circle)
    x = position[:, 0, None, None] + x1 + speed_h * straight * np.cos(course) + x3
    y = position[:, 1, None, None] + y1 + speed_h * straight * np.sin(course) + y3
    climb = climb_rates[None, :, None]
    h0, rate0 = position[:, 2, None, None], velocity[:, 2, None, None]
    h = h0 + climb * s + (rate0 - climb) * envelope_time * (1 - np.exp(-s / envelope_time))
    h = np.where(climb > 0, np.minimum(h, np.maximum(h0, ceiling)), h)
    return np.stack([x, y, h], axis=-1)


def right_circles(positions: NDArray, velocities: NDArray, n_max: float) -> tuple[NDArray, NDArray]:
    """Centres (R, 2) and radii (R,) of the full-rate right turns from states (R, 3): radius V_h² / (n_max g),
    centre p + radius (sin χ, −cos χ) — a UAV circling there keeps its centre fixed."""
    horizontal = velocities[:, :2]
    speed = np.maximum(np.linalg.norm(horizontal, axis=1), 1e-6)
    radii = speed**2 / (n_max * G)
    normal = np.stack([horizontal[:, 1], -horizontal[:, 0]], axis=1) / speed[:, None]
    return positions[:, :2] + radii[:, None] * normal, radii


@dataclass(frozen=True)
class PairCircles:
    """The cooperative pair barrier against the UAVs that fly this same filter (module docstring):
    h_ij = |c_i − c_j| − r_i − r_j − uav_distance − model_margin − 2 |v_j| age_j."""

    centre: NDArray[np.float64]  # (2,) this UAV's right-turn centre
    radius: float
    directions: NDArray[np.float64]  # (K, 2) unit vectors from each other centre to this one
    barrier: NDArray[np.float64]  # (K,) h_ij now

    @classmethod
    def of(cls, position: NDArray, velocity: NDArray, pairs: Traffic, limit: float, n_max: float) -> PairCircles:
        (centre,), (radius,) = right_circles(position[None], velocity[None], n_max)
        others, radii = right_circles(pairs.positions, pairs.velocities, n_max)
        gaps = centre - others
        distances = np.maximum(np.linalg.norm(gaps, axis=1), 1e-6)
        age_margin = 2 * np.linalg.norm(pairs.velocities[:, :2], axis=1) * pairs.ages
        return cls(centre, float(radius), gaps / distances[:, None], distances - radius - radii - limit - age_margin)

    def subset(self, keep: NDArray[np.bool_]) -> PairCircles:
        return PairCircles(self.centre, self.radius, self.directions[keep], self.barrier[keep])

    def own_change(self, positions: NDArray, velocities: NDArray, n_max: float) -> NDArray:
        """(C, K) this UAV's half of the change of each h_ij for next states (C, 3): e_ij · Δc_i − Δr_i."""
        centres, radii = right_circles(positions, velocities, n_max)
        return (centres - self.centre) @ self.directions.T - (radii - self.radius)[:, None]
