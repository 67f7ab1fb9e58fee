"""Decision vectors of the optimizer <-> paths.

A UAV's path is its fixed start, K free 3-D waypoints and its fixed goal (P = K + 2 points). The
decision vector is the K waypoints flattened, x = [x1, y1, z1, ..., xK, yK, zK] (length 3K),
each coordinate bounded by the flying range of Eq. (1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class WaypointEncoding:
    """Fixed start and goal (3,) m, K free waypoints inside flying_range (3, 2) m, and within
    ``corridor`` x the start-goal distance of the straight line's points in x and y (None: anywhere)."""

    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    n_waypoints: int
    flying_range: NDArray[np.float64]
    corridor: float | None = None

    def __post_init__(self) -> None:
        if self.n_waypoints < 1:
            raise ValueError("n_waypoints must be >= 1")
        object.__setattr__(self, "start", np.asarray(self.start, dtype=float).reshape(3))
        object.__setattr__(self, "goal", np.asarray(self.goal, dtype=float).reshape(3))
        object.__setattr__(self, "flying_range", np.asarray(self.flying_range, dtype=float).reshape(3, 2))

    @property
    def dimension(self) -> int:
        return 3 * self.n_waypoints

    @property
    def box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper corner (K, 3) m of each waypoint's search box: Eq. (1)'s flying range,
        narrowed to the corridor around the straight line's evenly spaced points."""
        low = np.broadcast_to(self.flying_range[:, 0], (self.n_waypoints, 3))
        high = np.broadcast_to(self.flying_range[:, 1], (self.n_waypoints, 3))
        if self.corridor is None:
            return low, high
        reach = self.corridor * float(np.linalg.norm(self.goal - self.start)) * np.array([1.0, 1.0, np.inf])
        line = self.straight()[1:-1]
        return np.maximum(low, np.minimum(line - reach, high)), np.minimum(high, np.maximum(line + reach, low))

    @property
    def bounds(self) -> NDArray[np.float64]:
        """Eq. (1): (3K, 2) lower/upper bound of every decision variable."""
        low, high = self.box
        return np.stack([low.reshape(-1), high.reshape(-1)], axis=1)

    def decode(self, x: ArrayLike) -> NDArray[np.float64]:
        """Decision vectors (n, 3K) -> paths (n, K + 2, 3), start and goal included."""
        x = np.asarray(x, dtype=float)
        waypoints = x.reshape(len(x), self.n_waypoints, 3)
        ends = np.broadcast_to(self.start, (len(x), 1, 3)), np.broadcast_to(self.goal, (len(x), 1, 3))
        return np.concatenate([ends[0], waypoints, ends[1]], axis=1)

    def encode(self, paths: ArrayLike) -> NDArray[np.float64]:
        """Paths (n, K + 2, 3) -> decision vectors (n, 3K); the inverse of decode."""
        paths = np.asarray(paths, dtype=float)
        return paths[:, 1:-1].reshape(len(paths), self.dimension)

    def through(self, polyline: ArrayLike) -> NDArray[np.float64]:
        """Path (K + 2, 3) from start to goal with K waypoints evenly spaced (by length) along ``polyline`` (m, 3).

        The polyline's own ends are replaced by the fixed start and goal; with exactly K interior
        points those are kept as they are. Used to warm-start a replan with the UAV's current path.
        """
        points = np.vstack([self.start, np.asarray(polyline, dtype=float).reshape(-1, 3)[1:-1], self.goal])
        if len(points) == self.n_waypoints + 2:
            return points
        travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        marks = np.linspace(0.0, travelled[-1], self.n_waypoints + 2)
        return np.stack([np.interp(marks, travelled, points[:, axis]) for axis in range(3)], axis=1)

    def straight(self) -> NDArray[np.float64]:
        """The straight start-goal line with evenly spaced waypoints, as a path (K + 2, 3)."""
        fractions = np.linspace(0.0, 1.0, self.n_waypoints + 2)[:, None]
        return self.start + fractions * (self.goal - self.start)


@dataclass(frozen=True)
class LineOffsetEncoding(WaypointEncoding):
    """Waypoints as offsets from evenly spaced points of the straight start-goal line, in units of
    the flying range's extent per axis: waypoint_k = line_k + x_k * extent. The bounds keep every
    waypoint inside the flying range, so the search space is the plain one, shifted and scaled;
    only optimizers that are not translation/scale invariant (VPPSO's Eq. 44 relocates around
    gbest by |gbest|^a) search differently: centred on the straight line, in units of order 1.
    """

    @property
    def _line(self) -> NDArray[np.float64]:
        return self.straight()[1:-1]

    @property
    def _extent(self) -> NDArray[np.float64]:
        return self.flying_range[:, 1] - self.flying_range[:, 0]

    @property
    def bounds(self) -> NDArray[np.float64]:
        """Eq. (1) (and the corridor) in offset units: (3K, 2)."""
        low, high = self.box
        low, high = (low - self._line) / self._extent, (high - self._line) / self._extent
        return np.stack([low.reshape(-1), high.reshape(-1)], axis=1)

    def decode(self, x: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x, dtype=float)
        waypoints = self._line + x.reshape(len(x), self.n_waypoints, 3) * self._extent
        return super().decode(waypoints.reshape(len(x), self.dimension))

    def encode(self, paths: ArrayLike) -> NDArray[np.float64]:
        offsets = (np.asarray(paths, dtype=float)[:, 1:-1] - self._line) / self._extent
        return offsets.reshape(len(offsets), self.dimension)


ENCODINGS: dict[str, type[WaypointEncoding]] = {"waypoints": WaypointEncoding, "line": LineOffsetEncoding}
