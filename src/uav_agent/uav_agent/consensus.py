"""Delayed second-order formation consensus (paper §3, Eqs. 13–17).

Agents are double integrators ẋ_m = v_m, v̇_m = u_m (Eq. 13) with the protocol (Eq. 14)

    u_m(t) = Σ_n a_mn [k1 (x_n(t−τ) − x_m(t−τ) + r_mn) + k2 (v_n(t−τ) − v_m(t−τ) + ṙ_mn)]
             + k3 h_m (v_ref,m − v_m(t)).

Conventions and ambiguity choices:

* **Sign of r_mn.** ``r_mn`` is the desired value of ``x_m − x_n`` (Eq. 17): the bracket of Eq. (14)
  vanishes exactly when ``x_m − x_n = r_mn``, so Eq. (14) as printed is consistent with Eq. (17).
  Offsets are passed as an (n, n, d) array ``R[m, n] = r_mn``; :func:`offsets_from_slots` builds it
  from formation slots p (``r_mn = p_m − p_n``). Only entries with ``a_mn > 0`` are used.
* **Eq. (15).** Its ``k_j`` is read as ``k1``. Its ``diag(A R)`` must pair row m of A with row m of R,
  i.e. ``b_m = Σ_n a_mn r_mn`` (= diag(A Rᵀ) per axis); with this reading Eqs. (14), (15) and (16)
  coincide for any R. Matrix form (Eq. 15/16), per axis:
  ``U = −k1 (L X(t−τ) − b) − k2 L V(t−τ) − k3 H (V(t) − v_s 1)``.
* **Delays.** As in Eq. (14), both the neighbour's and the agent's own position/velocity in the
  coupling terms are taken at t − τ (a uniform delay); the k3 term uses the current own velocity.
* **Reference velocity.** ``v_s`` is generalised to a per-agent ``v_ref,m`` and the velocity coupling
  to ``v_n − v_m + ṙ_mn`` so that time-varying formations (``r_mn(t)``) have the right equilibrium.
  With a constant v_s (``v_ref,m = v_s``) and constant offsets (``ṙ_mn = 0``) this is exactly Eq. (14).
* Units SI: positions m, velocities m/s, k1 s⁻², k2 and k3 s⁻¹, τ s; h_m ∈ [0, 1] dimensionless.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConsensusGains:
    """Gains of Eq. (14): k1 [s⁻²] (position), k2 [s⁻¹] (velocity), k3 [s⁻¹] (reference velocity)."""

    k1: float
    k2: float
    k3: float

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "k3"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name}: must be a finite number ≥ 0, got {value!r}")


# --- state history ------------------------------------------------------------------------------


class StateHistory:
    """Bounded, time-sorted buffer of one agent's (t, position, velocity) samples.

    Samples may arrive out of order; they are inserted in time order and a sample with an already
    stored stamp replaces it. When full, the oldest sample is dropped (a new sample older than all
    stored ones is then rejected). :meth:`query` interpolates linearly between samples; before the
    first sample it returns None; after the last it dead-reckons (position + velocity·Δt, velocity
    held) for at most ``max_extrapolation`` seconds, then returns None (stale).
    """

    def __init__(self, capacity: int = 64, dim: int = 3, max_extrapolation: float = 0.0) -> None:
        if capacity < 2:
            raise ValueError(f"capacity: must be ≥ 2, got {capacity}")
        if not np.isfinite(max_extrapolation) or max_extrapolation < 0:
            raise ValueError(f"max_extrapolation: must be finite and ≥ 0, got {max_extrapolation}")
        self.capacity = int(capacity)
        self.dim = int(dim)
        self.max_extrapolation = float(max_extrapolation)
        # the samples are rows [start, start + count) of buffers twice the capacity: dropping the oldest
        # moves ``start``, and the rows are moved back to 0 only when the window reaches the end; a
        # state row is (position, velocity), so that one interpolation covers both
        self._t = np.empty(2 * self.capacity)
        self._states = np.empty((2 * self.capacity, 2 * self.dim))
        self._start = 0
        self._count = 0

    def __len__(self) -> int:
        return self._count

    @property
    def t_first(self) -> float | None:
        """Oldest stored stamp (s) or None when empty."""
        return float(self._t[self._start]) if self._count else None

    @property
    def t_last(self) -> float | None:
        """Newest stored stamp (s) or None when empty."""
        return float(self._t[self._start + self._count - 1]) if self._count else None

    def clear(self) -> None:
        """Forget all samples."""
        self._start = self._count = 0

    def _make_room(self) -> None:
        """Move the window to row 0 when its next row would be past the buffers' end."""
        s, c = self._start, self._count
        if s + c == self._t.shape[0]:
            self._t[:c], self._states[:c] = self._t[s:s + c], self._states[s:s + c]
            self._start = 0

    def add(self, t: float, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Insert a sample; returns False when it was rejected (full buffer, older than all)."""
        x = np.asarray(position, dtype=float).reshape(-1)
        v = np.asarray(velocity, dtype=float).reshape(-1)
        if x.shape != (self.dim,) or v.shape != (self.dim,):
            raise ValueError(f"position/velocity: must have {self.dim} components")
        if not (math.isfinite(t) and all(map(math.isfinite, x.tolist())) and all(map(math.isfinite, v.tolist()))):
            raise ValueError("sample: t, position and velocity must be finite")
        s, c, d = self._start, self._count, self.dim
        if c == 0 or t > self._t[s + c - 1]:  # in time order: appended
            i = c
        else:
            i = int(np.searchsorted(self._t[s:s + c], t))
            if self._t[s + i] == t:
                self._states[s + i, :d], self._states[s + i, d:] = x, v
                return True
        if c == self.capacity:
            if i == 0:
                return False
            self._start, self._count, i = s + 1, c - 1, i - 1  # drop the oldest sample
        self._make_room()
        s, c = self._start, self._count
        if i < c:  # shift the later samples one row up
            self._t[s + i + 1:s + c + 1] = self._t[s + i:s + c].copy()
            self._states[s + i + 1:s + c + 1] = self._states[s + i:s + c].copy()
        self._t[s + i] = t
        self._states[s + i, :d], self._states[s + i, d:] = x, v
        self._count = c + 1
        return True

    def query(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(position, velocity) at time t (linear interpolation), or None if unavailable."""
        s, c, d = self._start, self._count, self.dim
        if c == 0 or t < self._t[s]:
            return None
        last = s + c - 1
        if t >= self._t[last]:
            dt = t - self._t[last]
            if dt > self.max_extrapolation:
                return None
            row = self._states[last]
            return row[:d] + dt * row[d:], row[d:].copy()
        j = s + int(np.searchsorted(self._t[s:s + c], t, side="right")) - 1
        w = (t - self._t[j]) / (self._t[j + 1] - self._t[j])
        row = (1 - w) * self._states[j] + w * self._states[j + 1]
        return row[:d], row[d:]


class NeighbourHistories:
    """One :class:`StateHistory` per neighbour id, queried together at a (delayed) time."""

    def __init__(
        self, neighbour_ids: Iterable[int], capacity: int = 64, dim: int = 3, max_extrapolation: float = 0.0
    ) -> None:
        self.dim = int(dim)
        self._hist = {int(i): StateHistory(capacity, dim, max_extrapolation) for i in neighbour_ids}

    def __contains__(self, agent_id: object) -> bool:
        return agent_id in self._hist

    def __getitem__(self, agent_id: int) -> StateHistory:
        return self._hist[agent_id]

    @property
    def ids(self) -> list[int]:
        """Neighbour ids, ascending."""
        return sorted(self._hist)

    def add(self, agent_id: int, t: float, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Store a neighbour sample (KeyError for an id that is not a neighbour)."""
        if agent_id not in self._hist:
            raise KeyError(f"agent {agent_id} is not a neighbour (known: {self.ids})")
        return self._hist[agent_id].add(t, position, velocity)

    def delayed_states(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ids (k,), positions (k, d), velocities (k, d)) of the neighbours available at time t."""
        ids, xs, vs = [], [], []
        for i in self.ids:
            sample = self._hist[i].query(t)
            if sample is not None:
                ids.append(i)
                xs.append(sample[0])
                vs.append(sample[1])
        return (
            np.asarray(ids, dtype=int),
            np.asarray(xs, dtype=float).reshape(-1, self.dim),
            np.asarray(vs, dtype=float).reshape(-1, self.dim),
        )


# --- protocol ------------------------------------------------------------------------------------


def offsets_from_slots(slots: np.ndarray) -> np.ndarray:
    """(n, n, d) ``R[m, n] = p_m − p_n`` from (n, d) formation slots (desired x_m − x_n)."""
    p = np.asarray(slots, dtype=float)
    return p[:, None, :] - p[None, :, :]


def consensus_accel(
    positions_delayed: np.ndarray,
    velocities_delayed: np.ndarray,
    velocities: np.ndarray,
    adjacency: np.ndarray,
    gains: ConsensusGains,
    h: float | np.ndarray,
    v_ref: np.ndarray,
    offsets: np.ndarray | None = None,
    offset_rates: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. (14): delayed consensus protocol, all agents at once.

    positions_delayed, velocities_delayed: (n, d) states at t − τ; velocities: (n, d) at t;
    adjacency: (n, n) a_mn; h: scalar or (n,); v_ref: (d,) or (n, d); offsets/offset_rates:
    (n, n, d) r_mn and ṙ_mn (None = 0). Returns (n, d) accelerations u_m.
    """
    x = np.asarray(positions_delayed, dtype=float)
    vd = np.asarray(velocities_delayed, dtype=float)
    v = np.asarray(velocities, dtype=float)
    a = np.asarray(adjacency, dtype=float)
    deg = a.sum(axis=1)[:, None]
    rel_x = a @ x - deg * x
    rel_v = a @ vd - deg * vd
    if offsets is not None:
        rel_x = rel_x + np.einsum("mn,mnd->md", a, offsets)
    if offset_rates is not None:
        rel_v = rel_v + np.einsum("mn,mnd->md", a, offset_rates)
    h_col = np.broadcast_to(np.asarray(h, dtype=float), (x.shape[0],))[:, None]
    return gains.k1 * rel_x + gains.k2 * rel_v + gains.k3 * h_col * (np.asarray(v_ref, dtype=float) - v)


def agent_consensus_accel(
    own_position_delayed: np.ndarray,
    own_velocity_delayed: np.ndarray,
    own_velocity: np.ndarray,
    neighbour_positions: np.ndarray,
    neighbour_velocities: np.ndarray,
    weights: np.ndarray,
    offsets: np.ndarray,
    gains: ConsensusGains,
    h: float,
    v_ref: np.ndarray,
    offset_rates: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. (14) for one agent m over the neighbours it has heard (absent ones drop out of the sum).

    own_*: (d,); neighbour_positions/velocities: (k, d) at t − τ; weights: (k,) a_mn;
    offsets/offset_rates: (k, d) r_mn / ṙ_mn (desired x_m − x_n and its rate); v_ref: (d,).
    Returns the (d,) acceleration u_m. With k = 0 only the k3 term remains.
    """
    xm = np.asarray(own_position_delayed, dtype=float)
    vm = np.asarray(own_velocity_delayed, dtype=float)
    w = np.asarray(weights, dtype=float).reshape(-1, 1)
    xn = np.asarray(neighbour_positions, dtype=float).reshape(w.shape[0], xm.shape[0])
    vn = np.asarray(neighbour_velocities, dtype=float).reshape(xn.shape)
    r = np.asarray(offsets, dtype=float).reshape(xn.shape)
    dv = vn - vm
    if offset_rates is not None:
        dv = dv + np.asarray(offset_rates, dtype=float).reshape(xn.shape)
    coupling = (w * (gains.k1 * (xn - xm + r) + gains.k2 * dv)).sum(axis=0)
    return coupling + gains.k3 * h * (np.asarray(v_ref, dtype=float) - np.asarray(own_velocity, dtype=float))


# --- closed loop (Eqs. 15–16) --------------------------------------------------------------------


@dataclass(frozen=True)
class ClosedLoopResult:
    """Trajectory of the Eq. (16) closed loop: t (T,), positions and velocities (T, n, d)."""

    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray


def simulate_closed_loop(
    adjacency: np.ndarray,
    gains: ConsensusGains,
    h: float | np.ndarray,
    v_s: np.ndarray,
    tau: float,
    x0: np.ndarray,
    v0: np.ndarray,
    t_final: float,
    dt: float,
    offsets: np.ndarray | None = None,
) -> ClosedLoopResult:
    """Eq. (16): closed-loop state equation Ẋ = V, V̇ = U (Eq. 15), integrated as a DDE.

    Fixed-step RK4; the delayed states at the stage times are linearly interpolated in the stored
    trajectory. Pre-history (t < 0): straight flight x(θ) = x0 + θ v0, v(θ) = v0. Requires
    ``tau == 0`` or ``tau ≥ dt``. x0, v0: (n, d); v_s: (d,) or (n, d); offsets: (n, n, d) r_mn.
    """
    if not (np.isfinite(tau) and tau >= 0):
        raise ValueError(f"tau: must be finite and ≥ 0, got {tau}")
    if not (dt > 0 and t_final > 0):
        raise ValueError("dt and t_final must be > 0")
    if 0 < tau < dt:
        raise ValueError(f"tau = {tau} s is below the step dt = {dt} s; use a smaller dt")
    a = np.asarray(adjacency, dtype=float)
    x0 = np.asarray(x0, dtype=float)
    v0 = np.asarray(v0, dtype=float)
    lap = np.diag(a.sum(axis=1)) - a
    b = np.zeros_like(x0) if offsets is None else np.einsum("mn,mnd->md", a, offsets)
    h_col = np.broadcast_to(np.asarray(h, dtype=float), (x0.shape[0],))[:, None]
    vs = np.asarray(v_s, dtype=float)
    steps = round(t_final / dt)
    xs = np.empty((steps + 1, *x0.shape))
    vs_traj = np.empty_like(xs)
    xs[0], vs_traj[0] = x0, v0
    lag = tau / dt

    def delayed(k: int, c: float) -> tuple[np.ndarray, np.ndarray]:
        pos = k + c - lag  # fractional grid index of t_k + c·dt − τ (≤ k when τ ≥ dt)
        if pos < 0:
            return x0 + pos * dt * v0, v0
        j = min(int(np.floor(pos)), k - 1) if k > 0 else 0
        w = pos - j
        if w == 0.0:
            return xs[j], vs_traj[j]
        return (1 - w) * xs[j] + w * xs[j + 1], (1 - w) * vs_traj[j] + w * vs_traj[j + 1]

    def rhs(x: np.ndarray, v: np.ndarray, k: int, c: float) -> tuple[np.ndarray, np.ndarray]:
        xd, vd = (x, v) if tau == 0 else delayed(k, c)
        u = -gains.k1 * (lap @ xd - b) - gains.k2 * (lap @ vd) - gains.k3 * h_col * (v - vs)
        return v, u

    for k in range(steps):
        x, v = xs[k], vs_traj[k]
        k1x, k1v = rhs(x, v, k, 0.0)
        k2x, k2v = rhs(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v, k, 0.5)
        k3x, k3v = rhs(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v, k, 0.5)
        k4x, k4v = rhs(x + dt * k3x, v + dt * k3v, k, 1.0)
        xs[k + 1] = x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        vs_traj[k + 1] = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return ClosedLoopResult(np.arange(steps + 1) * dt, xs, vs_traj)


def formation_error(positions: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Eq. (17) residual: max over pairs (m, n) of |x_m − x_n − r_mn| (m); positions (..., n, d), R (n, n, d)."""
    x = np.asarray(positions, dtype=float)
    err = x[..., :, None, :] - x[..., None, :, :] - offsets
    return np.linalg.norm(err, axis=-1).max(axis=(-2, -1))


def velocity_disagreement(velocities: np.ndarray) -> np.ndarray:
    """max over agents of |v_m − mean(v)| (m/s); velocities (..., n, d)."""
    v = np.asarray(velocities, dtype=float)
    return np.linalg.norm(v - v.mean(axis=-2, keepdims=True), axis=-1).max(axis=-1)
