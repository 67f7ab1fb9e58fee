"""Static cylinders (paper Table 4) and moving obstacles (Table 5), with vectorized clearances.

Choices where the paper is silent:
- A static obstacle is a solid vertical cylinder standing on z = 0; Table 4's z is its height.
- A dynamic obstacle is a vertical cylinder of unbounded height whose axis moves at constant
  velocity from ``position`` at ``start_time``; it is not present before ``start_time``.
- Its true motion may include one maneuver (a velocity change at a given time), unknown to the
  planner, which predicts constant velocity; replanning re-predicts from an observation.
Clearance is the Euclidean distance from a point to the solid (0 on the surface); points inside
get minus their depth below the nearest surface, so "clearance < d_safe" is the violation test.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class StaticObstacles:
    """S vertical cylinders: axis centres (S, 2) m, radii (S,) m, heights (S,) m."""

    centres: NDArray[np.float64]
    radii: NDArray[np.float64]
    heights: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "centres", np.asarray(self.centres, dtype=float).reshape(-1, 2))
        object.__setattr__(self, "radii", np.asarray(self.radii, dtype=float).reshape(-1))
        object.__setattr__(self, "heights", np.asarray(self.heights, dtype=float).reshape(-1))
        if not (len(self.centres) == len(self.radii) == len(self.heights)):
            raise ValueError("static obstacles: centres, radii and heights must have equal length")

    @classmethod
    def empty(cls) -> StaticObstacles:
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0))

    def __len__(self) -> int:
        return len(self.radii)

    def clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance from points (..., 3) to every cylinder; shape (..., S)."""
        points = np.asarray(points, dtype=float)
        dx = points[..., 0, None] - self.centres[:, 0]
        dy = points[..., 1, None] - self.centres[:, 1]
        radial = np.sqrt(dx * dx + dy * dy) - self.radii  # to the mantle (negative inside)
        above = points[..., 2, None] - self.heights  # to the top (negative below)
        # distance to the solid outside it, minus the depth below the nearest surface inside
        return np.hypot(np.maximum(radial, 0.0), np.maximum(above, 0.0)) + np.minimum(np.maximum(radial, above), 0.0)


@dataclass(frozen=True)
class DynamicObstacles:
    """M moving vertical cylinders: initial axis (M, 2) m, velocity (M, 2) m/s, radii (M,) m.

    ``maneuver_times`` (M,) s (inf = never) and ``maneuver_velocities`` (M, 2) m/s describe the true
    motion: at its maneuver time an obstacle switches to the maneuver velocity. The planner does not
    know it: it predicts with ``positions_at(times)`` (constant velocity), the world simulator
    follows ``positions_at(times, include_maneuvers=True)``.
    """

    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    radii: NDArray[np.float64]
    start_times: NDArray[np.float64]
    maneuver_times: NDArray[np.float64] | None = None
    maneuver_velocities: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "positions", np.asarray(self.positions, dtype=float).reshape(-1, 2))
        object.__setattr__(self, "velocities", np.asarray(self.velocities, dtype=float).reshape(-1, 2))
        object.__setattr__(self, "radii", np.asarray(self.radii, dtype=float).reshape(-1))
        object.__setattr__(self, "start_times", np.asarray(self.start_times, dtype=float).reshape(-1))
        count = len(self.radii)
        maneuver_times = np.full(count, np.inf) if self.maneuver_times is None else self.maneuver_times
        maneuver_velocities = self.velocities if self.maneuver_velocities is None else self.maneuver_velocities
        maneuver_times = np.asarray(maneuver_times, dtype=float).reshape(-1)
        maneuver_velocities = np.asarray(maneuver_velocities, dtype=float).reshape(-1, 2)
        object.__setattr__(self, "maneuver_times", maneuver_times)
        object.__setattr__(self, "maneuver_velocities", maneuver_velocities)
        if not (len(self.positions) == len(self.velocities) == len(self.start_times) == count
                == len(maneuver_times) == len(maneuver_velocities)):
            raise ValueError("dynamic obstacles: positions, velocities, radii, start_times and maneuvers "
                             "must match")
        if np.any(maneuver_times < self.start_times):
            raise ValueError("dynamic obstacles: a maneuver time must not precede the start time")

    @classmethod
    def empty(cls) -> DynamicObstacles:
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0))

    @classmethod
    def from_observation(cls, positions: ArrayLike, velocities: ArrayLike, radii: ArrayLike,
                         time: float) -> DynamicObstacles:
        """Constant-velocity prediction from positions (M, 2) and velocities (M, 2) observed at ``time``.

        The predicted obstacles are present from ``time`` on (planning never looks earlier).
        """
        radii = np.asarray(radii, dtype=float).reshape(-1)
        return cls(np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float), radii,
                   np.full(len(radii), float(time)))

    def __len__(self) -> int:
        return len(self.radii)

    def positions_at(self, times: ArrayLike, include_maneuvers: bool = False) -> NDArray[np.float64]:
        """Axis positions at times (...,); shape (..., M, 2). Constant velocity unless include_maneuvers."""
        times = np.asarray(times, dtype=float)[..., None]
        positions = self.positions + (times - self.start_times)[..., None] * self.velocities
        if include_maneuvers:
            assert self.maneuver_times is not None and self.maneuver_velocities is not None  # __post_init__
            after = np.maximum(times - self.maneuver_times, 0.0)  # 0 before the maneuver (and for inf)
            positions = positions + after[..., None] * (self.maneuver_velocities - self.velocities)
        return positions

    def velocities_at(self, times: ArrayLike, include_maneuvers: bool = False) -> NDArray[np.float64]:
        """Axis velocities at times (...,); shape (..., M, 2). Constant unless include_maneuvers."""
        times = np.asarray(times, dtype=float)[..., None]
        assert self.maneuver_times is not None and self.maneuver_velocities is not None  # __post_init__
        turned = include_maneuvers & (times >= self.maneuver_times)
        return np.where(turned[..., None], self.maneuver_velocities, self.velocities)

    def predicted(self, time: float) -> DynamicObstacles:
        """What a planner observing the true motion at ``time`` predicts: constant velocity from then on.

        Obstacles that have not started yet keep their nominal description.
        """
        present = self.start_times <= time
        observed = DynamicObstacles.from_observation(self.positions_at(time, include_maneuvers=True),
                                                     self.velocities_at(time, include_maneuvers=True),
                                                     self.radii, time)
        return DynamicObstacles(
            np.where(present[:, None], observed.positions, self.positions),
            np.where(present[:, None], observed.velocities, self.velocities),
            self.radii,
            np.where(present, observed.start_times, self.start_times),
        )

    def clearance(self, points: ArrayLike, times: ArrayLike, include_maneuvers: bool = False
                  ) -> NDArray[np.float64]:
        """Signed horizontal distance from points (..., 3) at times (...) to each obstacle; (..., M).

        Before an obstacle's start time it is absent and its clearance is +inf.
        """
        points = np.asarray(points, dtype=float)
        times = np.asarray(times, dtype=float)
        axes = self.positions_at(times, include_maneuvers)
        offsets = points[..., None, :2] - axes
        distance = np.hypot(offsets[..., 0], offsets[..., 1]) - self.radii
        return np.where(times[..., None] >= self.start_times, distance, np.inf)
