"""The live status of a run and its warnings, as an operator reads them (pure: no ROS; clock injected).

:class:`RunStatus` takes what the run monitor receives — the UAV states, formation errors, plans,
safety-filter counts — and gives one status line: simulated time, UAVs arrived / total, the
achieved speed (simulated s per wall s), the minimum separation and terrain clearance so far
(every state received, outside the take-off and landing zones as world_sim.safety counts them),
the formation RMS error over the UAVs' latest statuses, replans, and an ETA from the remaining
planned path length at the cruise speed (the UAV furthest from its goal, in wall s at the achieved
speed). The warnings, with UAV ids and simulated time: a breach from /world/events
(world_sim.health.event_warning, which the world also logs), a UAV that collided, holds (its agent
silent or without a plan) or flies again (:meth:`RunStatus.add_states`), a safety-filter fallback
(:meth:`RunStatus.add_safety`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from world_sim import safety
from world_sim.scenario import Scenario
from world_sim.uav_modes import MODE_ARRIVED, MODE_COLLIDED, MODE_HOLDING


def remaining_length(position: NDArray[np.float64], waypoints: NDArray[np.float64]) -> NDArray[np.float64]:
    """Path length (m) left per UAV: from position (N, 3) to the nearest point of its path (N, P, 3), then
    along the path to its end."""
    first, last = waypoints[:, :-1], waypoints[:, 1:]
    leg = last - first
    lengths = np.linalg.norm(leg, axis=-1)  # (N, L)
    along = np.clip(((position[:, None] - first) * leg).sum(axis=-1) / np.maximum(lengths**2, 1e-12), 0.0, 1.0)
    offset = np.linalg.norm(position[:, None] - (first + along[..., None] * leg), axis=-1)
    after = np.cumsum(lengths[:, ::-1], axis=1)[:, ::-1] - lengths  # length of the legs after each leg
    nearest = offset.argmin(axis=1)[:, None]  # the leg of the nearest point (the first of equals)
    return np.take_along_axis(offset + (1.0 - along) * lengths + after, nearest, axis=1)[:, 0]


class RunStatus:
    """What the status line shows (module docstring); ``clock``: wall seconds (injected for tests)."""

    def __init__(self, scenario: Scenario, clock: Callable[[], float] = time.monotonic) -> None:
        self.scenario, self.clock = scenario, clock
        self.index = {int(uav): k for k, uav in enumerate(scenario.uav_ids)}
        n = len(self.index)
        self.time = 0.0
        self.positions = np.full((n, 3), np.nan)
        self.modes = np.zeros(n, dtype=np.uint8)
        self.min_separation = math.inf
        self.min_terrain = math.inf
        self.errors = np.full(n, np.nan)
        self.plans = 0
        self.paths: NDArray[np.float64] | None = None  # (N, P, 3), padded with the goal
        self.fallbacks = np.zeros(n, dtype=np.int64)
        self.first: tuple[float, float] | None = None  # (simulated, wall) s of the first state

    def add_states(self, stamp: float, uav_ids: ArrayLike, positions: ArrayLike, modes: ArrayLike) -> list[str]:
        """States of one stamp; the running minima over every state received. Returns the warnings of the
        UAVs that collided, began to hold or fly again."""
        rows = [self.index.get(int(uav), -1) for uav in np.asarray(uav_ids).reshape(-1)]
        known = np.array([r >= 0 for r in rows], dtype=bool)
        if not known.any():
            return []
        columns = np.array(rows)[known]
        points = np.asarray(positions, dtype=float).reshape(-1, 3)[known]
        before = self.modes.copy()
        self.positions[columns], self.modes[columns] = points, np.asarray(modes).reshape(-1)[known]
        warnings = self._mode_warnings(stamp, before)
        if self.first is None:
            self.first = (stamp, self.clock())
        self.time = max(self.time, stamp)
        counted = ~safety.near_endpoints(self.scenario, self.positions)
        flying = np.isfinite(self.positions[:, 0])
        if (counted & flying).any():
            clearance = safety.terrain_clearance(self.scenario, self.positions[counted & flying])
            self.min_terrain = min(self.min_terrain, float(clearance.min()))
        if flying.sum() > 1:
            gaps = safety.uav_separations(self.positions[flying])
            self.min_separation = min(self.min_separation, float(gaps[np.triu_indices(len(gaps), 1)].min()))
        return warnings

    def _mode_warnings(self, stamp: float, before: NDArray) -> list[str]:
        changed = np.flatnonzero(before != self.modes)
        ids = list(self.index)
        words = {MODE_COLLIDED: "collided", MODE_HOLDING: "holding (its agent silent or without a plan)"}
        lines = [f"t={stamp:.1f} s: UAV {ids[row]} {words[int(self.modes[row])]}" for row in changed
                 if int(self.modes[row]) in words]
        return lines + [f"t={stamp:.1f} s: UAV {ids[row]} flying again" for row in changed
                        if before[row] == MODE_HOLDING and self.modes[row] not in words]

    def add_formation(self, uav_id: int, error: float) -> None:
        if uav_id in self.index and math.isfinite(error):
            self.errors[self.index[uav_id]] = error

    def add_plan(self, uav_ids: Sequence[int], paths: Sequence[NDArray[np.float64]]) -> None:
        """A plan (its UAVs' waypoints): counted, and its paths replace those UAVs' for the ETA."""
        self.plans += 1
        longest = max([len(p) for p in paths] + ([self.paths.shape[1]] if self.paths is not None else []))
        padded = np.repeat(self.scenario.goals[:, None], longest, axis=1).astype(float)
        if self.paths is not None:
            padded[:, :self.paths.shape[1]] = self.paths
            padded[:, self.paths.shape[1]:] = self.paths[:, -1:]
        for uav, path in zip(uav_ids, paths, strict=True):  # once per plan, not per state
            if int(uav) in self.index:
                row = self.index[int(uav)]
                padded[row, :len(path)], padded[row, len(path):] = path, path[-1]
        self.paths = padded

    def add_safety(self, uav_id: int, fallbacks: int, last_fallback: float) -> str | None:
        """A formation status's filter counts; the warning line when its fallbacks grew (else None)."""
        row = self.index.get(uav_id)
        if row is None or fallbacks <= self.fallbacks[row]:
            return None
        new, self.fallbacks[row] = fallbacks - self.fallbacks[row], fallbacks
        return (f"t={last_fallback:.1f} s: UAV {uav_id} safety filter fallback ({new} new, {fallbacks} in all): "
                "no command kept every margin")

    def speed(self) -> float | None:
        """Simulated s per wall s since the first state (None before a second of it)."""
        if self.first is None:
            return None
        wall = self.clock() - self.first[1]
        return (self.time - self.first[0]) / wall if wall > 0 else None

    def eta(self) -> float | None:
        """Wall s until the UAV with the longest remaining planned path arrives at the cruise speed (None: unknown)."""
        speed = self.speed()
        active = (self.modes != MODE_ARRIVED) & (self.modes != MODE_COLLIDED) & np.isfinite(self.positions[:, 0])
        if self.paths is None or not speed or not active.any():
            return None
        left = remaining_length(self.positions[active], self.paths[active]).max()
        return float(left / self.scenario.cruise_speed / speed)

    def line(self) -> str:
        """The status line (no control characters)."""
        arrived = int((self.modes == MODE_ARRIVED).sum())
        collided = int((self.modes == MODE_COLLIDED).sum())
        speed, eta = self.speed(), self.eta()
        errors = self.errors[np.isfinite(self.errors)]
        parts = [f"t={self.time:.1f} s", f"arrived {arrived}/{len(self.index)}"
                 + (f" ({collided} collided)" if collided else ""),
                 "speed " + ("-" if speed is None else f"{speed:.1f}x"),
                 "min sep " + ("-" if math.isinf(self.min_separation) else f"{self.min_separation:.0f} m"),
                 "min terrain " + ("-" if math.isinf(self.min_terrain) else f"{self.min_terrain:.0f} m"),
                 "formation " + (f"{math.sqrt(float(np.mean(errors**2))):.1f} m" if errors.size else "-"),
                 f"replans {max(self.plans - 1, 0)}",
                 "ETA " + ("-" if eta is None else f"{eta:.0f} s")]
        return " | ".join(parts)
