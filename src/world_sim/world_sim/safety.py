"""Safety measures of UAV positions, shared by the simulator's online monitor and the run/bag
metrics: one implementation of each clearance. Positions (..., N, 3), times (...,).

Terrain clearance is waived within ``takeoff_radius`` (horizontal) of a UAV's start and goal,
where it takes off from / descends to its end point; the dynamic obstacles follow their true
motion (maneuvers included).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from world_sim.scenario import Scenario


def near_endpoints(scenario: Scenario, positions: ArrayLike) -> NDArray[np.bool_]:
    """(..., N): within the take-off radius of the UAV's own start or goal."""
    positions = np.asarray(positions, dtype=float)
    to_start = np.linalg.norm(positions[..., :2] - scenario.starts[:, :2], axis=-1)
    to_goal = np.linalg.norm(positions[..., :2] - scenario.goals[:, :2], axis=-1)
    return np.minimum(to_start, to_goal) <= scenario.safety.takeoff_radius


def terrain_clearance(scenario: Scenario, positions: ArrayLike) -> NDArray[np.float64]:
    """(..., N): height above the terrain (negative below it)."""
    return scenario.terrain.clearance(positions)


def static_clearance(scenario: Scenario, positions: ArrayLike) -> NDArray[np.float64]:
    """(..., N, S): signed distance to every static cylinder."""
    return scenario.static_obstacles.clearance(positions)


def dynamic_clearance(scenario: Scenario, positions: ArrayLike, times: ArrayLike) -> NDArray[np.float64]:
    """(..., N, M): signed horizontal distance to every moving obstacle's true position."""
    positions = np.asarray(positions, dtype=float)
    times = np.broadcast_to(np.asarray(times, dtype=float)[..., None], positions.shape[:-1])
    return scenario.dynamic_obstacles.clearance(positions, times, include_maneuvers=True)


def uav_separations(positions: ArrayLike) -> NDArray[np.float64]:
    """(..., N, N): distances between UAVs, +inf on the diagonal."""
    positions = np.asarray(positions, dtype=float)
    gaps = np.linalg.norm(positions[..., :, None, :] - positions[..., None, :, :], axis=-1)
    count = positions.shape[-2]
    return np.where(np.eye(count, dtype=bool), np.inf, gaps)


def geofence_margin(scenario: Scenario, positions: ArrayLike) -> NDArray[np.float64]:
    """(..., N): signed distance inside the geofence — the flying range's x/y walls and the ceiling
    ``constraints.max_altitude`` (Eqs. 1 and 11); negative outside (the floor is the terrain's)."""
    positions = np.asarray(positions, dtype=float)
    box = scenario.flying_range
    walls = np.stack([positions[..., 0] - box[0, 0], box[0, 1] - positions[..., 0],
                      positions[..., 1] - box[1, 0], box[1, 1] - positions[..., 1],
                      scenario.constraints.max_altitude - positions[..., 2]], axis=-1)
    return walls.min(axis=-1)
