"""Virtual-leader and per-UAV timed references of the leader–follower formation (paper §4.2).

§4.2's kinematic equations are garbled in the source text (mixed angular/lateral velocities), so
they are not implemented literally. What is implemented is the scheme the section describes: a
*simulated* (virtual) leader flies the planned path, every UAV tracks its own slot reference, and
neighbouring UAVs couple through the delayed consensus term of Eq. (14).

References (all SI, world ENU; heading χ = atan2(v_y, v_x) from +x towards +y):

* :class:`VirtualLeader` — a waypoint path (M, 3) flown at constant speed, parameterised by arc
  length s = V (t − t0). With ``turn_radius > 0`` every corner is replaced by a circular fillet
  tangent to both legs (radius reduced where a leg is too short: the tangent length never exceeds
  half a leg), so the reference is C¹ with bounded acceleration V²/ρ; with 0 it is the plain
  polyline (velocity switches at the waypoints). ``waypoint_index`` is the waypoint being flown
  towards; it switches at the fillet entry (at the waypoint itself for a plain polyline). Beyond
  the last waypoint the reference continues straight along the final leg (``finished``).
  :meth:`VirtualLeader.replace_path` re-anchors: the new path starts at the current (reference)
  position, joins the nearest point of the new polyline and continues along it, so the reference
  position is continuous (velocity direction may change at the switch).
* :func:`slot_references` / :class:`OffsetFormation` — slot m = leader + R(χ) o_m, with body
  offsets o_m = (forward, left, up) rotated by the leader's heading only (not by γ). Default
  :data:`TABLE3_OFFSETS`: the paper's Table 3 line abreast, leader 0 in the middle, UAV 1, 3, 5, 7 at
  +2, +4, +6, +8 km to the left, UAV 2, 4, 6, 8 at the same distances to the right. Slot velocity
  and acceleration use χ̇ = (v_x a_y − v_y a_x)/|v_xy|² and χ̈ = 0 (exact on straight legs and
  on constant-speed horizontal arcs; the slot acceleration jumps at fillet ends).
* :class:`PathFormation` — the per-UAV mode: every UAV has its own planned path with pose times
  (world_sim.timed_path.TimedPath, the planner's type; same time base for all), sampled at the
  common time t; the legs are linear in time with optional parabolic blends of ``blend_time`` at
  the interior poses (C¹; the blended reference cuts the corner). Then the formation offsets
  r_mn(t) = ref_m(t) − ref_n(t) are time-varying.

The controller on these references is uav_agent.formation_controller.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from world_sim.timed_path import Reference, TimedPath

TABLE3_OFFSETS = np.array(
    [[0.0, 0.0, 0.0]] + [[0.0, sign * 2000.0 * k, 0.0] for k in range(1, 5) for sign in (1.0, -1.0)]
)
"""(9, 3) body offsets (forward, left, up) in m: paper Table 3 line abreast with 2 km spacing."""


@dataclass(frozen=True)
class LeaderReference(Reference):
    """Virtual-leader reference plus heading χ (rad), χ̇ (rad/s), progress s (m), waypoint index, finished."""

    heading: np.ndarray
    heading_rate: np.ndarray
    progress: np.ndarray
    waypoint_index: np.ndarray
    finished: np.ndarray


def _waypoints(data: np.ndarray, key: str = "waypoints") -> np.ndarray:
    w = np.asarray(data, dtype=float)
    if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2:
        raise ValueError(f"{key}: must have shape (M, 3) with M ≥ 2, got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{key}: must be finite")
    keep = np.r_[True, np.linalg.norm(np.diff(w, axis=0), axis=1) > 1e-9]
    w = w[keep]
    if w.shape[0] < 2:
        raise ValueError(f"{key}: needs at least two distinct points")
    return w


def _heading_rate(vel: np.ndarray, acc: np.ndarray) -> np.ndarray:
    vh2 = vel[..., 0] ** 2 + vel[..., 1] ** 2
    return (vel[..., 0] * acc[..., 1] - vel[..., 1] * acc[..., 0]) / np.maximum(vh2, 1e-12)


class VirtualLeader:
    """Constant-speed virtual leader on a waypoint path (arc-length parameterised, optional fillets)."""

    def __init__(self, waypoints: np.ndarray, speed: float, t0: float = 0.0, turn_radius: float = 0.0) -> None:
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed: must be > 0, got {speed}")
        if not (np.isfinite(turn_radius) and turn_radius >= 0):
            raise ValueError(f"turn_radius: must be ≥ 0, got {turn_radius}")
        self.speed = float(speed)
        self.turn_radius = float(turn_radius)
        self._set_path(_waypoints(waypoints), float(t0))

    def _set_path(self, w: np.ndarray, t0: float) -> None:
        self.waypoints = w
        self.t0 = t0
        q = np.diff(w, axis=0)
        leg = np.linalg.norm(q, axis=1)
        q = q / leg[:, None]
        n_int = w.shape[0] - 2
        # fillet at each interior waypoint i (1..M−2): turn angle, radius, tangent length
        cosd = np.clip((q[:-1] * q[1:]).sum(axis=1), -1.0, 1.0)
        delta = np.arccos(cosd)
        half_tan = np.tan(0.5 * delta)
        room = 0.5 * np.minimum(leg[:-1], leg[1:])
        turning = (delta > 1e-9) & (delta < np.pi - 1e-6)  # no fillet for straight-on or U-turn corners
        rho = np.where(turning, np.minimum(self.turn_radius, room / np.where(turning, half_tan, 1.0)), 0.0)
        lt = rho * half_tan  # tangent length cut from each adjacent leg
        cut_start = np.r_[0.0, lt]  # cut at the start of leg k
        cut_end = np.r_[lt, 0.0]
        starts, dirs, e1s, rhos, lens, targets = [], [], [], [], [], []
        for k in range(w.shape[0] - 1):
            starts.append(w[k] + cut_start[k] * q[k])
            dirs.append(q[k])
            e1s.append(np.zeros(3))
            rhos.append(np.inf)
            lens.append(leg[k] - cut_start[k] - cut_end[k])
            targets.append(k + 1)
            if k < n_int and rho[k] > 0:
                perp = q[k + 1] - cosd[k] * q[k]
                nhat = perp / np.linalg.norm(perp)
                starts.append(w[k + 1] - lt[k] * q[k])
                dirs.append(q[k])
                e1s.append(-nhat)
                rhos.append(rho[k])
                lens.append(rho[k] * delta[k])
                targets.append(k + 2)  # the switch to the next waypoint happens at the fillet entry
        self._start = np.array(starts)
        self._dir = np.array(dirs)
        self._e1 = np.array(e1s)
        self._rho = np.array(rhos)
        self._len = np.array(lens)
        self._target = np.array(targets)
        self._cum = np.r_[0.0, np.cumsum(self._len)[:-1]]
        self.length = float(self._len.sum())

    def progress(self, t: float | np.ndarray) -> np.ndarray:
        """Arc length s = V (t − t0) (m); negative before t0, beyond ``length`` after the end."""
        return self.speed * (np.asarray(t, dtype=float) - self.t0)

    def reference(self, t: float | np.ndarray) -> LeaderReference:
        """Reference at time(s) t (any shape S): position/velocity/acceleration (*S, 3) and scalars (*S)."""
        s = self.progress(t)
        idx = np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, self._len.size - 1)
        sl = s - self._cum[idx]
        start, d, e1, rho = self._start[idx], self._dir[idx], self._e1[idx], self._rho[idx]
        arc = np.isfinite(rho)
        rs = np.where(arc, rho, 1.0)
        th = (sl / rs)[..., None]
        arc_pos = start - rs[..., None] * e1 + rs[..., None] * (np.cos(th) * e1 + np.sin(th) * d)
        arc_tan = -np.sin(th) * e1 + np.cos(th) * d
        arc_acc = -(np.cos(th) * e1 + np.sin(th) * d) / rs[..., None]
        a3 = arc[..., None]
        pos = np.where(a3, arc_pos, start + sl[..., None] * d)
        vel = self.speed * np.where(a3, arc_tan, d)
        acc = self.speed**2 * np.where(a3, arc_acc, 0.0)
        return LeaderReference(
            position=pos,
            velocity=vel,
            acceleration=acc,
            heading=np.arctan2(vel[..., 1], vel[..., 0]),
            heading_rate=_heading_rate(vel, acc),
            progress=s,
            waypoint_index=np.where(s >= self.length, self.waypoints.shape[0] - 1, self._target[idx]),
            finished=s >= self.length,
        )

    def replace_path(self, new_waypoints: np.ndarray, current_position: np.ndarray | None = None, *, t: float) -> None:
        """Switch to a new path at time t, starting from ``current_position`` (default: the reference at t)."""
        w = _waypoints(new_waypoints, "new_waypoints")
        p = self.reference(t).position if current_position is None else np.asarray(current_position, float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError("current_position: must be a finite (3,) vector")
        a, d = w[:-1], np.diff(w, axis=0)
        u = np.clip(((p - a) * d).sum(axis=1) / (d * d).sum(axis=1), 0.0, 1.0)
        closest = a + u[:, None] * d
        j = int(np.argmin(np.linalg.norm(closest - p, axis=1)))
        pts = np.vstack([p, closest[j], w[j + 1 :]])
        pts = pts[np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9]]
        if pts.shape[0] < 2:  # already at the end of the new path: keep flying along its last leg
            pts = np.vstack([p, p + d[-1] / np.linalg.norm(d[-1])])
        self._set_path(pts, float(t))


def slot_references(leader: Reference, offsets: np.ndarray) -> Reference:
    """Slots leader + R(χ) o_m for body offsets (n, 3) = (forward, left, up); leader arrays (..., 3) → (..., n, 3)."""
    o = np.asarray(offsets, dtype=float)
    vel, acc = np.asarray(leader.velocity), np.asarray(leader.acceleration)
    chi = np.arctan2(vel[..., 1], vel[..., 0])[..., None]
    chi_dot = _heading_rate(vel, acc)[..., None, None]
    c, s = np.cos(chi), np.sin(chi)
    zero = np.zeros_like(c * o[:, 0])
    ow = np.stack([c * o[:, 0] - s * o[:, 1], s * o[:, 0] + c * o[:, 1], zero + o[:, 2]], axis=-1)
    operp = np.stack([-s * o[:, 0] - c * o[:, 1], c * o[:, 0] - s * o[:, 1], zero], axis=-1)
    ow_h = ow * np.array([1.0, 1.0, 0.0])
    return Reference(
        position=np.asarray(leader.position)[..., None, :] + ow,
        velocity=vel[..., None, :] + chi_dot * operp,
        acceleration=acc[..., None, :] - chi_dot**2 * ow_h,
    )


class OffsetFormation:
    """Rigid formation: slot references of n UAVs around a :class:`VirtualLeader` (body offsets (n, 3))."""

    def __init__(self, leader: VirtualLeader, offsets: np.ndarray = TABLE3_OFFSETS) -> None:
        o = np.asarray(offsets, dtype=float)
        if o.ndim != 2 or o.shape[1] != 3 or not np.all(np.isfinite(o)):
            raise ValueError(f"offsets: must be a finite (n, 3) array, got shape {o.shape}")
        self.leader = leader
        self.offsets = o

    @property
    def n(self) -> int:
        """Number of UAVs."""
        return int(self.offsets.shape[0])

    def reference(self, t: float | np.ndarray) -> Reference:
        """Slot references at time(s) t: (..., n, 3)."""
        return slot_references(self.leader.reference(t), self.offsets)


class PathFormation:
    """Per-UAV mode: UAV m tracks its own :class:`TimedPath`, all sampled at the common time t."""

    def __init__(self, paths: Sequence[TimedPath]) -> None:
        if len(paths) < 1:
            raise ValueError("paths: need at least one path")
        self.paths = list(paths)

    @property
    def n(self) -> int:
        """Number of UAVs."""
        return len(self.paths)

    def reference(self, t: float | np.ndarray) -> Reference:
        """References (..., n, 3); offsets r_mn(t) = ref_m(t) − ref_n(t) are time-varying."""
        refs = [p.reference(t) for p in self.paths]
        return Reference(
            np.stack([r.position for r in refs], axis=-2),
            np.stack([r.velocity for r in refs], axis=-2),
            np.stack([r.acceleration for r in refs], axis=-2),
        )

    def replace_path(self, index: int, path: TimedPath, t: float) -> None:
        """Replace UAV ``index``'s path at time t, re-anchored at its current reference (no jump)."""
        current = self.paths[index].reference(t).position
        self.paths[index] = path.reanchored(t, current)

    def replace_paths(self, paths: Sequence[TimedPath], t: float) -> None:
        """Replace all paths at time t (same n), each re-anchored at its current reference."""
        if len(paths) != self.n:
            raise ValueError(f"paths: expected {self.n}, got {len(paths)}")
        for m, path in enumerate(paths):
            self.replace_path(m, path, t)
