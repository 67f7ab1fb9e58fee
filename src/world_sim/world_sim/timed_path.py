"""One UAV's timed path: waypoints with passing times, as the planner plans it and the agent flies it.

A :class:`TimedPath` is P >= 2 waypoints (P, 3) in m (world ENU) with non-decreasing times (P,)
in s on the swarm's common time base, built as ``TimedPath(waypoints, times, blend_time=0.0)`` or
from a constant speed (:meth:`TimedPath.from_waypoints`: a point at arc length s along the path
is passed at t = t0 + s / v). It is read in two ways:

* :meth:`~TimedPath.position_at` / :meth:`~TimedPath.coordinates_at`: the planned motion,
  piecewise linear in time, at the start before departure and at the goal after arrival (that is
  where another UAV must not pass). The planner's cost model checks lower-priority UAVs against it
  (swarm_planner.mission).
* :meth:`~TimedPath.reference`: the flown reference (uav_agent): linear legs in time with optional
  parabolic blends of ``blend_time`` at the interior poses (C¹; the blended reference cuts the
  corner), extrapolated linearly outside the poses. It needs strictly increasing times
  (:attr:`~TimedPath.flyable`).

Pure numpy. The one timed-path type of the workspace (world_sim is the package that both the
planner and the agent may import).
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class Reference:
    """Reference position (m), velocity (m/s) and acceleration (m/s²), each (..., 3)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def leg_lengths(paths: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lengths (m) of the legs of paths (..., P, 3); shape (..., P - 1)."""
    return np.linalg.norm(np.diff(paths, axis=-2), axis=-1)


DELAY_SPEED = 0.7  # x speed: a departure delay is flown at this fraction of the speed (the world's UAV: 22-60 m/s)
_SLOWDOWN = 1.0 / DELAY_SPEED - 1.0  # s of delay per s flown at the speed: what flying slow absorbs


def waypoint_times(paths: NDArray[np.float64], speed: float, start_time: float = 0.0,
                   departure_delay: ArrayLike = 0.0) -> NDArray[np.float64]:
    """Passing time (s) of every point of paths (..., P, 3) at constant ``speed``; shape (..., P).

    A ``departure_delay`` d (s; scalar or per path (...,)) is flown, not waited (a fixed wing cannot
    stop): from the start at DELAY_SPEED x ``speed`` until d is made up, then at ``speed``; a point at
    arc length s is passed min(d, s (1 / (DELAY_SPEED v) - 1 / v)) later, the speed changing at
    waypoints only (the leg where d is made up is flown between the two speeds).
    """
    lengths = leg_lengths(paths)
    travelled = np.concatenate([np.zeros((*lengths.shape[:-1], 1)), np.cumsum(lengths, axis=-1)], axis=-1)
    absorbed = np.minimum(np.asarray(departure_delay, dtype=float)[..., None], travelled * _SLOWDOWN / speed)
    return start_time + travelled / speed + absorbed


def max_departure_delay(paths: NDArray[np.float64], speed: float) -> NDArray[np.float64]:
    """The longest departure delay (s) of paths (..., P, 3) flown at ``speed`` (:func:`waypoint_times`); (...,)."""
    return leg_lengths(paths).sum(axis=-1) * _SLOWDOWN / speed


class TimedPath:
    """One UAV's path (P, 3) with passing times (P,): planned motion and flown reference (module docstring)."""

    def __init__(self, waypoints: ArrayLike, times: ArrayLike, blend_time: float = 0.0) -> None:
        w = np.asarray(waypoints, dtype=float)
        tt = np.asarray(times, dtype=float).reshape(-1)
        if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2 or tt.shape != (w.shape[0],):
            raise ValueError(f"waypoints (M, 3) and times (M,) with M ≥ 2 required, got {w.shape}, {tt.shape}")
        if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(w))):
            raise ValueError("times/waypoints: must be finite")
        dt = np.diff(tt)
        if np.any(dt < 0):
            raise ValueError("times: must be non-decreasing")
        if not (np.isfinite(blend_time) and blend_time >= 0):
            raise ValueError(f"blend_time: must be ≥ 0, got {blend_time}")
        self.waypoints, self.times, self.blend_time = w, tt, float(blend_time)
        self._time_list = tt.tolist()
        self.arrival_time = self._time_list[-1]  # s, the last pose's time (a float)
        self.flyable = bool(np.all(dt > 0))  # strictly increasing times: a reference can be flown
        self._last_query: tuple[float, Reference] | None = None  # (t, reference): see _reference_at
        if self.flyable:
            self._vel = np.diff(w, axis=0) / dt[:, None]
            half = np.minimum(0.5 * dt[:-1], 0.5 * dt[1:])
            self._delta = np.r_[0.0, np.minimum(0.5 * self.blend_time, half), 0.0]  # per pose; ends unblended

    @classmethod
    def from_waypoints(cls, waypoints: ArrayLike, speed: float, start_time: float = 0.0,
                       blend_time: float = 0.0, departure_delay: float = 0.0) -> TimedPath:
        """Time-parameterize a path (P, 3) flown at the constant ``speed`` (m/s) from ``start_time``, after
        a ``departure_delay`` (s) flown as :func:`waypoint_times` says."""
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed: must be > 0, got {speed}")
        waypoints = np.asarray(waypoints, dtype=float)
        return cls(waypoints, waypoint_times(waypoints, speed, start_time, departure_delay), blend_time)

    # ---- the planned motion
    def coordinates_at(self, times: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """x, y, z (each shaped like times) at times: at the start before departure, at the goal after arrival."""
        times = np.asarray(times, dtype=float)
        return tuple(np.interp(times, self.times, self.waypoints[:, axis]) for axis in range(3))

    def position_at(self, times: ArrayLike) -> NDArray[np.float64]:
        """Position (..., 3) at times (...), see coordinates_at."""
        return np.stack(self.coordinates_at(times), axis=-1)

    # ---- the flown reference
    def _require_flyable(self) -> None:
        if not self.flyable:
            raise ValueError("times: must be strictly increasing for a flown reference")

    def reference(self, t: float | np.ndarray) -> Reference:
        """Reference at time(s) t (any shape S) → arrays (*S, 3); linear extrapolation outside the poses."""
        if isinstance(t, float) or np.ndim(t) == 0:
            return self._reference_at(float(t))
        self._require_flyable()
        t = np.asarray(t, dtype=float)
        tt, w = self.times, self.waypoints
        k = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, tt.size - 2)
        dt_k = (t - tt[k])[..., None]
        pos = w[k] + self._vel[k] * dt_k
        vel = self._vel[k]
        acc = np.zeros_like(pos)
        if tt.size > 2 and self.blend_time > 0:
            i = np.where(np.abs(t - tt[k]) <= np.abs(tt[k + 1] - t), k, k + 1)  # nearest pose
            d = self._delta[i]
            inside = (np.abs(t - tt[i]) < d)[..., None]
            ds = np.where(d > 0, d, 1.0)[..., None]
            a_i = (self._vel[np.minimum(i, tt.size - 2)] - self._vel[i - 1]) / (2 * ds)
            tau = (t - tt[i])[..., None]
            v_in = self._vel[i - 1]
            pos = np.where(inside, w[i] + v_in * tau + 0.5 * a_i * (tau + ds) ** 2, pos)
            vel = np.where(inside, v_in + a_i * (tau + ds), vel)
            acc = np.where(inside, a_i, acc)
        return Reference(pos, vel, acc)

    def _reference_at(self, t: float) -> Reference:
        """:meth:`reference` at one time, the same arithmetic on (3,) rows (an agent's every command).

        The last answer is kept: the agents of one process share a plan's paths, and each UAV's
        reference at t - tau is asked for by its own agent and its neighbours' (the arrays returned
        are shared, read-only by convention)."""
        if self._last_query is not None and self._last_query[0] == t:
            return self._last_query[1]
        self._require_flyable()
        reference = self._evaluate_at(t)
        self._last_query = (t, reference)
        return reference

    def _evaluate_at(self, t: float) -> Reference:
        tt, w, last = self._time_list, self.waypoints, len(self._time_list) - 2
        k = min(max(bisect_right(tt, t) - 1, 0), last)
        pos, vel, acc = w[k] + self._vel[k] * (t - tt[k]), self._vel[k], np.zeros(3)
        if last > 0 and self.blend_time > 0:
            i = k if abs(t - tt[k]) <= abs(tt[k + 1] - t) else k + 1
            d = self._delta[i]
            if abs(t - tt[i]) < d:
                a_i = (self._vel[min(i, last)] - self._vel[i - 1]) / (2 * d)
                tau = t - tt[i]
                v_in = self._vel[i - 1]
                pos, vel, acc = w[i] + v_in * tau + 0.5 * a_i * (tau + d) ** 2, v_in + a_i * (tau + d), a_i
        return Reference(pos, vel.copy(), acc)

    def reanchored(self, t: float, position: ArrayLike, min_lead: float = 1.0) -> TimedPath:
        """Path from ``position`` at time t through the poses later than t + min_lead (s)."""
        self._require_flyable()
        p = np.asarray(position, dtype=float).reshape(3)
        later = self.times > t + min_lead
        if not later.any():
            return TimedPath([p, p + self._vel[-1]], [t, t + 1.0], self.blend_time)
        return TimedPath(np.vstack([p, self.waypoints[later]]), np.r_[t, self.times[later]], self.blend_time)
