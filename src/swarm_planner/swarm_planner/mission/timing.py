"""Path geometry and the time parameterization of planned paths.

A path is a polyline of P = K + 2 points (start, K free waypoints, goal) flown at the nominal
``cruise_speed`` v from ``start_time`` t0: a point at arc length s along the path is passed at
t = t0 + s / v (a departure delay d, the repair's lever, is flown at 0.7 v from the start until it
is made up: world_sim.timed_path.waypoint_times). Before t0 a UAV is at its start, after arrival it stays at its
goal (that is where another UAV must not pass). Every leg is sampled at ``samples_per_leg`` points evenly spaced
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
                 start_time: float = 0.0, departure_delay: float = 0.0) -> NDArray[np.float64]:
    """Passing time (s) of the points of sample_legs; shape (..., P - 1, samples_per_leg)."""
    times = waypoint_times(paths, speed, start_time, departure_delay)
    fractions = np.linspace(0.0, 1.0, samples_per_leg)
    return times[..., :-1, None] + fractions * (times[..., 1:, None] - times[..., :-1, None])


class PathBundle:
    """Timed paths of K UAVs queried together, as stacked (K, ...) arrays, with their space-time boxes.

    What a lower-priority (or repaired) UAV is checked against. Positions come from one ``np.interp``
    per path and axis over all the times asked of that path (bit for bit TimedPath.coordinates_at's).
    For the separation check's broad phase every path carries its spatial bounding box and, per leg,
    a space-time box (x, y, z, t); two more boxes hold it at its start before departure and at its
    goal after arrival, where TimedPath puts it. ``max_speed`` bounds its motion between two times.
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
        self.lower, self.upper = self.waypoints.min(axis=1), self.waypoints.max(axis=1)  # (K, 3) spatial boxes
        stamped = np.concatenate([self.waypoints, self.times[..., None]], axis=-1)  # (K, P, 4)
        first, last = stamped[:, :-1], stamped[:, 1:]
        before = np.concatenate([stamped[:, :1, :3], np.full((self.size, 1, 1), -np.inf)], axis=-1)
        after = np.concatenate([stamped[:, -1:, :3], np.full((self.size, 1, 1), np.inf)], axis=-1)
        self.box_lower = np.concatenate([np.minimum(first, last), before, stamped[:, -1:]], axis=1)  # (K, P + 1, 4)
        self.box_upper = np.concatenate([np.maximum(first, last), stamped[:, :1], after], axis=1)
        durations = np.diff(self.times, axis=1)
        steps = np.linalg.norm(np.diff(self.waypoints, axis=1), axis=-1)
        speeds = np.divide(steps, durations, out=np.zeros_like(steps), where=durations > 0)
        self.max_speed = speeds.max(axis=1, initial=0.0)  # (K,) m/s

    def __len__(self) -> int:
        return self.size

    def coordinates_of(self, rows: NDArray[np.int64], times: NDArray[np.float64]) -> NDArray[np.float64]:
        """x, y, z (3, M, ...) of path rows[m] at times[m] (M, ...); ``rows`` sorted (one np.interp per path)."""
        coordinates = np.empty((3, *times.shape))
        if len(rows) == 0:
            return coordinates
        bounds = np.flatnonzero(np.diff(rows)) + 1
        for first, last in zip(np.r_[0, bounds], np.r_[bounds, len(rows)], strict=True):
            coordinates[:, first:last] = self.paths[rows[first]].coordinates_at(times[first:last])
        return coordinates

    def distance_after(self, rows: ArrayLike, points: ArrayLike, times: ArrayLike) -> NDArray[np.float64]:
        """Exact distance (M,) from points (M, 3) to the part of path rows[m] flown after times (M,).

        inf where that UAV has arrived by then. Used for a UAV parked at its goal.
        """
        rows = np.asarray(rows, dtype=np.int64)
        points, times = np.asarray(points, dtype=float), np.asarray(times, dtype=float)
        first, last = self.waypoints[rows, :-1], self.waypoints[rows, 1:]  # legs (M, L, 3)
        begin, end = self.times[rows, :-1], self.times[rows, 1:]
        duration = np.where(end > begin, end - begin, 1.0)
        flown = np.clip((times[:, None] - begin) / duration, 0.0, 1.0)[..., None]  # (M, L, 1)
        start = first + flown * (last - first)  # where each leg's remaining part begins (M, L, 3)
        remaining = last - start
        offset = points[:, None] - start
        along = (offset * remaining).sum(axis=-1) / np.maximum((remaining * remaining).sum(axis=-1),
                                                               np.finfo(float).tiny)
        closest = start + np.clip(along, 0.0, 1.0)[..., None] * remaining
        distance = np.linalg.norm(points[:, None] - closest, axis=-1)
        counted = (end > times[:, None]) & (np.arange(end.shape[-1]) < self.legs[rows, None])
        return np.where(counted, distance, np.inf).min(axis=1, initial=np.inf)
