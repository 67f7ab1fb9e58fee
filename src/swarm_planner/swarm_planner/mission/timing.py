"""Path geometry and the time parameterization of planned paths.

A path is a polyline of P = K + 2 points (start, K free waypoints, goal) flown at the nominal
``cruise_speed`` v from ``start_time`` t0: a point at arc length s along the path is passed at
t = t0 + s / v. Before t0 a UAV is at its start, after arrival it stays at its goal (that is where
another UAV must not pass). Every leg is sampled at ``samples_per_leg`` points evenly spaced
from its first to its last point (both included, so junction points appear in two legs); the
samples carry their passing times. These samples are what the clearance and separation checks of
the cost model look at; another UAV's position at a sample's time is interpolated exactly on its
timed path (piecewise linear in time). The timed path itself (``TimedPath``, ``waypoint_times``,
``leg_lengths``) is world_sim.timed_path, the one type the planner and the agent share; it is
re-exported here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from world_sim.timed_path import TimedPath, leg_lengths, waypoint_times

__all__ = ["PathBundle", "TimedPath", "leg_lengths", "sample_legs", "sample_times", "waypoint_times"]


def sample_legs(paths: NDArray[np.float64], samples_per_leg: int) -> NDArray[np.float64]:
    """Points along every leg of paths (..., P, 3); shape (..., P - 1, samples_per_leg, 3)."""
    fractions = np.linspace(0.0, 1.0, samples_per_leg)[:, None]
    starts, ends = paths[..., :-1, None, :], paths[..., 1:, None, :]
    return starts + fractions * (ends - starts)


def sample_times(paths: NDArray[np.float64], samples_per_leg: int, speed: float,
                 start_time: float = 0.0) -> NDArray[np.float64]:
    """Passing time (s) of the points of sample_legs; shape (..., P - 1, samples_per_leg)."""
    times = waypoint_times(paths, speed, start_time)
    fractions = np.linspace(0.0, 1.0, samples_per_leg)
    return times[..., :-1, None] + fractions * (times[..., 1:, None] - times[..., :-1, None])


class PathBundle:
    """Timed paths of K UAVs queried together, as stacked (K, ...) arrays.

    What the lower-priority UAV is checked against: the cost model then works on one (K, n, L, S)
    array per quantity instead of a dozen small operations per other UAV. Positions come from one
    ``np.interp`` per path and axis (measured faster than a batched interval search for K = 8 to
    99 paths), so they are bit for bit TimedPath.coordinates_at's.
    """

    def __init__(self, paths: Sequence[TimedPath]) -> None:
        self.paths = tuple(paths)
        self.size = len(self.paths)
        points = max((len(path.times) for path in self.paths), default=2)
        self.legs = np.array([len(path.times) - 1 for path in self.paths], dtype=np.int64)  # (K,)
        self.times, self.waypoints = np.zeros((self.size, points)), np.zeros((self.size, points, 3))
        for row, path in enumerate(self.paths):  # padded with the goal, where a UAV stays after arrival
            count = len(path.times)
            self.times[row, :count], self.times[row, count:] = path.times, path.times[-1]
            self.waypoints[row, :count], self.waypoints[row, count:] = path.waypoints, path.waypoints[-1]
        self._chunks: dict[int, list[PathBundle]] = {}

    def __len__(self) -> int:
        return self.size

    def chunks(self, size: int) -> list[PathBundle]:
        """Consecutive sub-bundles of at most ``size`` paths (bounds the memory of a query); built once per size."""
        if size not in self._chunks:
            self._chunks[size] = [self] if 0 < self.size <= size else [
                PathBundle(self.paths[first:first + size]) for first in range(0, self.size, size)]
        return self._chunks[size]

    def coordinates_at(self, times: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """x, y, z (K, *times.shape) of every path at times, as TimedPath.coordinates_at per path."""
        times = np.asarray(times, dtype=float)
        coordinates = np.empty((3, self.size, *times.shape))
        for row, path in enumerate(self.paths):  # one np.interp per path and axis, each over all the times
            coordinates[:, row] = path.coordinates_at(times)
        return tuple(coordinates)

    def distance_after(self, points: ArrayLike, times: ArrayLike) -> NDArray[np.float64]:
        """Exact distance (K, n) from points (n, 3) to the part of each path flown after times (n,).

        inf where that UAV has arrived by then. Used for a UAV parked at its goal.
        """
        points, times = np.asarray(points, dtype=float), np.asarray(times, dtype=float)
        first, last = self.waypoints[:, None, :-1], self.waypoints[:, None, 1:]  # legs (K, 1, L, 3)
        begin, end = self.times[:, None, :-1], self.times[:, None, 1:]
        duration = np.where(end > begin, end - begin, 1.0)
        flown = np.clip((times[None, :, None] - begin) / duration, 0.0, 1.0)[..., None]  # (K, n, L, 1)
        start = first + flown * (last - first)  # where each leg's remaining part begins (K, n, L, 3)
        remaining = last - start
        offset = points[None, :, None] - start
        along = (offset * remaining).sum(axis=-1) / np.maximum((remaining * remaining).sum(axis=-1),
                                                               np.finfo(float).tiny)
        closest = start + np.clip(along, 0.0, 1.0)[..., None] * remaining
        distance = np.linalg.norm(points[None, :, None] - closest, axis=-1)
        counted = (end > times[None, :, None]) & (np.arange(end.shape[-1]) < self.legs[:, None, None])
        return np.where(counted, distance, np.inf).min(axis=2, initial=np.inf)
