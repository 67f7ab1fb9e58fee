"""Vehicle models for the world simulator: fixed-wing point mass (paper §4.1) and double integrator.

Frame: world ENU (x east, y north, h = z up), SI units (m, s, rad, N, kg). Both models share one
interface (:class:`VehicleModel`): a state array (n, 6), ``positions``/``velocities`` (n, 3),
``initial_state(positions, velocities)``, ``saturate_accel(state, accel)``,
``step(state, accel_cmd, dt)``, where ``accel_cmd`` (n, 3) is the commanded inertial acceleration
(ẍ, ÿ, ḧ) of Eq. (24), and ``limit_speed(state, max_speed)``, a per-UAV airspeed cap (the
degradations of world_sim.disturbances). :func:`make_model` selects one by name. Everything is
vectorised over UAVs.

Fixed-wing model, state (x, y, h, V, γ, χ), inputs (T, L, φ), Eqs. (18)–(23):
ẋ = V cosγ cosχ, ẏ = V cosγ sinχ, ḣ = V sinγ, V̇ = (T − D)/m − g sinγ (Eq. 21 prints V for V̇),
γ̇ = (L cosφ − m g cosγ)/(m V), χ̇ = L sinφ/(m V cosγ). Drag D = ½ρV²S C_D0 + k L²/(½ρV²S)
(parabolic polar C_D = C_D0 + k C_L², C_L = L/(½ρV²S)). χ is measured from +x towards +y.

Feedback linearisation (Eqs. 24–27). The commanded acceleration u is split along the path frame:
tangential a_t = u·t̂ (= V̇), vertical-normal a_n = u·n̂_γ (= Vγ̇) and lateral a_l = u·n̂_χ
(= V cosγ χ̇), with t̂ = (cγcχ, cγsχ, sγ), n̂_γ = (−sγcχ, −sγsχ, cγ), n̂_χ = (−sχ, cχ, 0). Then
φ = atan2(a_l, a_n + g cosγ), L = m √((a_n + g cosγ)² + a_l²), T = m (a_t + g sinγ) + D — which is
Eqs. (25)–(27) (same numerator/denominator; atan2 and the √ form avoid the division by cos φ).

Saturation (:meth:`FixedWingModel.saturate_accel`), applied to the command before the inversion,
in this order, so that the limits of Eqs. (28)–(30) hold:

1. turn rate, Eq. (29): a_l is clipped to ±n_max g cosγ, i.e. |χ̇| ≤ n_max g / V;
2. climb rate, Eq. (30): with γ_lo/hi = asin(λ_min/max / V), γ̇ is clipped to
   [(γ_lo − γ)/τ_e, (γ_hi − γ)/τ_e] (a first-order envelope with time constant ``envelope_time``
   τ_e), then a_n ≥ −g cosγ (no negative-g push-over, so |φ| < 90°);
3. speed, Eq. (28): a_t is clipped to [(V_min − V)/τ_e, (V_max − V)/τ_e], then to the thrust range
   T ∈ [0, T_max] (thrust wins when they conflict).

:meth:`FixedWingModel.step` holds (T, L, φ) from the saturated command constant over the step
(zero-order hold, as an autopilot would), integrates Eqs. (18)–(23) with RK4 and finally projects the
state onto the envelope: V into [V_min, V_max] and γ into [asin(λ_min/V), asin(λ_max/V)], so
V_min ≤ V ≤ V_max and λ_min ≤ ḣ ≤ λ_max hold exactly after every step, and |χ̇| ≤ n_max g/V holds at
the start of every step. χ is wrapped to (−π, π].

Default parameters: a ~13.5 kg, 0.55 m² small fixed-wing UAV (Aerosonde-like, AR ≈ 15, e ≈ 0.8),
sea-level ρ, cruise 40 m/s (V in [22, 60] m/s), lateral overload n_max = 1 (≈45° bank, 163 m turn
radius at cruise), climb rate in [−8, 6] m/s, T_max = 60 N.

Double integrator (state x, y, z, vx, vy, vz): ẍ = u with |u| ≤ a_max (norm clip) and |v| ≤ v_max
(the velocity is scaled back onto the sphere after the step); exact integration for piecewise
constant u.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, overload

import numpy as np

G = 9.80665  # m/s², standard gravity


@overload
def _check(state: np.ndarray, accel: None = None) -> tuple[np.ndarray, None]: ...
@overload
def _check(state: np.ndarray, accel: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...
def _check(state: np.ndarray, accel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    s = np.asarray(state, dtype=float)
    if s.ndim != 2 or s.shape[1] != 6:
        raise ValueError(f"state: must have shape (n, 6), got {s.shape}")
    if accel is None:
        return s, None
    u = np.asarray(accel, dtype=float)
    if u.shape != (s.shape[0], 3):
        raise ValueError(f"accel_cmd: must have shape ({s.shape[0]}, 3), got {u.shape}")
    return s, u


def velocity_from_heading(
    speed: float | np.ndarray, heading: float | np.ndarray, flight_path_angle: float | np.ndarray = 0.0
) -> np.ndarray:
    """(n, 3) inertial velocity from speed V (m/s), heading χ and flight-path angle γ (rad)."""
    v, chi, gam = np.broadcast_arrays(
        np.atleast_1d(np.asarray(speed, dtype=float)),
        np.atleast_1d(np.asarray(heading, dtype=float)),
        np.atleast_1d(np.asarray(flight_path_angle, dtype=float)),
    )
    return np.stack([v * np.cos(gam) * np.cos(chi), v * np.cos(gam) * np.sin(chi), v * np.sin(gam)], axis=-1)


class VehicleModel(Protocol):
    """Interface the world node uses; all arrays are batched over n UAVs."""

    name: str

    def initial_state(self, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray: ...
    def positions(self, state: np.ndarray) -> np.ndarray: ...
    def velocities(self, state: np.ndarray) -> np.ndarray: ...
    def airspeed(self, state: np.ndarray) -> np.ndarray: ...
    def heading(self, state: np.ndarray) -> np.ndarray: ...
    def flight_path_angle(self, state: np.ndarray) -> np.ndarray: ...
    def saturate_accel(self, state: np.ndarray, accel_cmd: np.ndarray) -> np.ndarray: ...
    def step(self, state: np.ndarray, accel_cmd: np.ndarray, dt: float) -> np.ndarray: ...
    def limit_speed(self, state: np.ndarray, max_speed: np.ndarray) -> np.ndarray: ...


# --- fixed wing ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FixedWingParams:
    """Point-mass fixed-wing parameters (SI)."""

    mass: float = 13.5  # kg
    wing_area: float = 0.55  # m², S
    air_density: float = 1.225  # kg/m³, ρ (sea level)
    cd0: float = 0.03  # zero-lift drag coefficient C_D0
    k_induced: float = 0.026  # induced drag factor k = 1/(π e AR)
    v_min: float = 22.0  # m/s, V_min (≈1.2 × stall at C_Lmax 1.2)
    v_max: float = 60.0  # m/s, V_max
    n_max: float = 1.0  # maximum lateral overload: |χ̇| ≤ n_max g / V
    climb_min: float = -8.0  # m/s, λ_min (sink)
    climb_max: float = 6.0  # m/s, λ_max
    thrust_max: float = 60.0  # N, T_max
    envelope_time: float = 1.0  # s, τ_e of the speed/climb envelopes
    cruise_speed: float = 40.0  # m/s, nominal

    def __post_init__(self) -> None:
        positive = ("mass", "wing_area", "air_density", "v_min", "n_max", "thrust_max", "envelope_time")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        if self.cd0 < 0 or self.k_induced < 0:
            raise ValueError("cd0, k_induced: must be ≥ 0")
        if not self.v_min < self.v_max:
            raise ValueError(f"v_min < v_max required, got {self.v_min}, {self.v_max}")
        if not -self.v_min < self.climb_min < self.climb_max < self.v_min:
            raise ValueError("climb rates: need −v_min < climb_min < climb_max < v_min")


class FixedWingModel:
    """Eqs. (18)–(27): fixed-wing point mass with feedback linearisation and envelope saturation."""

    name = "fixed_wing"

    def __init__(self, params: FixedWingParams | None = None) -> None:
        self.params = params or FixedWingParams()

    # state accessors
    def initial_state(self, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """(n, 6) state from (n, 3) positions and velocities; V clipped to [V_min, V_max], γ to the climb limits."""
        p = self.params
        pos = np.asarray(positions, dtype=float).reshape(-1, 3)
        vel = np.asarray(velocities, dtype=float).reshape(pos.shape)
        speed = np.linalg.norm(vel, axis=1)
        v = np.clip(speed, p.v_min, p.v_max)
        gam = np.arcsin(np.clip(vel[:, 2] / np.maximum(speed, 1e-12), -1.0, 1.0))
        gam = np.clip(gam, np.arcsin(p.climb_min / v), np.arcsin(p.climb_max / v))
        chi = np.arctan2(vel[:, 1], vel[:, 0])
        return np.column_stack([pos, v, gam, chi])

    def positions(self, state: np.ndarray) -> np.ndarray:
        """(n, 3) x, y, h."""
        return _check(state)[0][:, :3].copy()

    def velocities(self, state: np.ndarray) -> np.ndarray:
        """(n, 3) inertial velocity, Eqs. (18)–(20)."""
        s = _check(state)[0]
        return velocity_from_heading(s[:, 3], s[:, 5], s[:, 4])

    def airspeed(self, state: np.ndarray) -> np.ndarray:
        """(n,) V."""
        return _check(state)[0][:, 3].copy()

    def heading(self, state: np.ndarray) -> np.ndarray:
        """(n,) χ."""
        return _check(state)[0][:, 5].copy()

    def flight_path_angle(self, state: np.ndarray) -> np.ndarray:
        """(n,) γ."""
        return _check(state)[0][:, 4].copy()

    # aerodynamics and dynamics
    def drag(self, speed: np.ndarray, lift: np.ndarray) -> np.ndarray:
        """D = qS C_D0 + k L²/(qS), q = ½ρV² (parabolic polar)."""
        p = self.params
        qs = 0.5 * p.air_density * np.asarray(speed) ** 2 * p.wing_area
        return qs * p.cd0 + p.k_induced * np.asarray(lift) ** 2 / qs

    def derivatives(self, state: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """Eqs. (18)–(23): state derivative (n, 6) for inputs (n, 3) = (T, L, φ)."""
        p = self.params
        v, gam, chi = state[:, 3], state[:, 4], state[:, 5]
        thrust, lift, phi = inputs[:, 0], inputs[:, 1], inputs[:, 2]
        cg, sg = np.cos(gam), np.sin(gam)
        return np.column_stack(
            [
                v * cg * np.cos(chi),
                v * cg * np.sin(chi),
                v * sg,
                (thrust - self.drag(v, lift)) / p.mass - G * sg,
                (lift * np.cos(phi) - p.mass * G * cg) / (p.mass * v),
                lift * np.sin(phi) / (p.mass * v * cg),
            ]
        )

    @staticmethod
    def _frame(state: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        gam, chi = state[:, 4], state[:, 5]
        cg, sg, cc, sc = np.cos(gam), np.sin(gam), np.cos(chi), np.sin(chi)
        t = np.column_stack([cg * cc, cg * sc, sg])
        n_gam = np.column_stack([-sg * cc, -sg * sc, cg])
        n_chi = np.column_stack([-sc, cc, np.zeros_like(sc)])
        return t, n_gam, n_chi

    def accel_from_inputs(self, state: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """Inverse of Eqs. (25)–(27): inertial acceleration (ẍ, ÿ, ḧ) (n, 3) produced by (T, L, φ)."""
        s, _ = _check(state)
        d = self.derivatives(s, np.asarray(inputs, dtype=float))
        t, n_gam, n_chi = self._frame(s)
        v, cg = s[:, 3:4], np.cos(s[:, 4:5])
        return d[:, 3:4] * t + v * d[:, 4:5] * n_gam + v * cg * d[:, 5:6] * n_chi

    def inputs_from_accel(self, state: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """Eqs. (25)–(27): (T, L, φ) (n, 3) realising the inertial acceleration (u_x, u_y, u_h) (n, 3)."""
        s, u = _check(state, accel)
        p = self.params
        t, n_gam, n_chi = self._frame(s)
        a_t, a_n, a_l = (u * t).sum(1), (u * n_gam).sum(1), (u * n_chi).sum(1)
        cg, sg = np.cos(s[:, 4]), np.sin(s[:, 4])
        vertical = a_n + G * cg  # (u_h + g) cosγ − (u_x cosχ + u_y sinχ) sinγ
        phi = np.arctan2(a_l, vertical)
        lift = p.mass * np.hypot(vertical, a_l)
        thrust = p.mass * (a_t + G * sg) + self.drag(s[:, 3], lift)
        return np.column_stack([thrust, lift, phi])

    def saturate_accel(self, state: np.ndarray, accel_cmd: np.ndarray) -> np.ndarray:
        """Eqs. (28)–(30) and T ∈ [0, T_max]: the achievable acceleration closest to the command (module doc)."""
        s, u = _check(state, accel_cmd)
        p = self.params
        v, gam = s[:, 3], s[:, 4]
        cg, sg = np.cos(gam), np.sin(gam)
        t, n_gam, n_chi = self._frame(s)
        a_t, a_n, a_l = (u * t).sum(1), (u * n_gam).sum(1), (u * n_chi).sum(1)
        lat_max = p.n_max * G * cg
        a_l = np.clip(a_l, -lat_max, lat_max)
        vc = np.clip(v, p.v_min, p.v_max)
        gam_lo, gam_hi = np.arcsin(p.climb_min / vc), np.arcsin(p.climb_max / vc)
        a_n = np.clip(a_n, v * (gam_lo - gam) / p.envelope_time, v * (gam_hi - gam) / p.envelope_time)
        a_n = np.maximum(a_n, -G * cg)
        lift = p.mass * np.hypot(a_n + G * cg, a_l)
        drag = self.drag(v, lift)
        a_t = np.clip(a_t, (p.v_min - v) / p.envelope_time, (p.v_max - v) / p.envelope_time)
        a_t = np.clip(a_t, -drag / p.mass - G * sg, (p.thrust_max - drag) / p.mass - G * sg)
        return a_t[:, None] * t + a_n[:, None] * n_gam + a_l[:, None] * n_chi

    def project(self, state: np.ndarray) -> np.ndarray:
        """Clip V into [V_min, V_max], γ into the climb-rate limits and wrap χ to (−π, π]."""
        p = self.params
        s = np.array(state, dtype=float)
        s[:, 3] = np.clip(s[:, 3], p.v_min, p.v_max)
        s[:, 4] = np.clip(s[:, 4], np.arcsin(p.climb_min / s[:, 3]), np.arcsin(p.climb_max / s[:, 3]))
        s[:, 5] = np.pi - np.mod(np.pi - s[:, 5], 2 * np.pi)
        return s

    def limit_speed(self, state: np.ndarray, max_speed: np.ndarray) -> np.ndarray:
        """V ← min(V, max(c, V_min)) per UAV for caps c (n,) (∞: none); γ stays inside the (wider) climb limits."""
        s = np.array(_check(state)[0], dtype=float)
        cap = np.maximum(np.asarray(max_speed, dtype=float), self.params.v_min)
        s[:, 3] = np.minimum(s[:, 3], cap)
        return s

    def step_inputs(self, state: np.ndarray, inputs: np.ndarray, dt: float) -> np.ndarray:
        """One RK4 step of Eqs. (18)–(23) with (T, L, φ) held constant; no projection."""
        s, _ = _check(state)
        w = np.asarray(inputs, dtype=float)
        k1 = self.derivatives(s, w)
        k2 = self.derivatives(s + 0.5 * dt * k1, w)
        k3 = self.derivatives(s + 0.5 * dt * k2, w)
        k4 = self.derivatives(s + dt * k3, w)
        return s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)

    def step(self, state: np.ndarray, accel_cmd: np.ndarray, dt: float) -> np.ndarray:
        """Saturate the command, invert (Eqs. 25–27), RK4 step with held inputs, project on the envelope."""
        if not dt > 0:
            raise ValueError(f"dt: must be > 0, got {dt}")
        s, u = _check(state, accel_cmd)
        inputs = self.inputs_from_accel(s, self.saturate_accel(s, u))
        return self.project(self.step_inputs(s, inputs, dt))


# --- double integrator -----------------------------------------------------------------------------


@dataclass(frozen=True)
class DoubleIntegratorParams:
    """Limits of the double integrator (SI)."""

    accel_max: float = 5.0  # m/s², |u| ≤ a_max
    speed_max: float = 60.0  # m/s, |v| ≤ v_max

    def __post_init__(self) -> None:
        if not (self.accel_max > 0 and self.speed_max > 0):
            raise ValueError("accel_max and speed_max: must be > 0")


class DoubleIntegratorModel:
    """ẍ = u with |u| ≤ a_max and |v| ≤ v_max; state (x, y, z, vx, vy, vz)."""

    name = "double_integrator"

    def __init__(self, params: DoubleIntegratorParams | None = None) -> None:
        self.params = params or DoubleIntegratorParams()

    def initial_state(self, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """(n, 6) state; the speed is clipped to v_max."""
        pos = np.asarray(positions, dtype=float).reshape(-1, 3)
        return np.column_stack([pos, self._clip_speed(np.asarray(velocities, dtype=float).reshape(pos.shape))])

    def positions(self, state: np.ndarray) -> np.ndarray:
        """(n, 3)."""
        return _check(state)[0][:, :3].copy()

    def velocities(self, state: np.ndarray) -> np.ndarray:
        """(n, 3)."""
        return _check(state)[0][:, 3:].copy()

    def airspeed(self, state: np.ndarray) -> np.ndarray:
        """(n,) |v|."""
        return np.linalg.norm(_check(state)[0][:, 3:], axis=1)

    def heading(self, state: np.ndarray) -> np.ndarray:
        """(n,) atan2(vy, vx)."""
        s = _check(state)[0]
        return np.arctan2(s[:, 4], s[:, 3])

    def flight_path_angle(self, state: np.ndarray) -> np.ndarray:
        """(n,) atan2(vz, |v_xy|)."""
        s = _check(state)[0]
        return np.arctan2(s[:, 5], np.hypot(s[:, 3], s[:, 4]))

    def _clip_speed(self, vel: np.ndarray) -> np.ndarray:
        speed = np.linalg.norm(vel, axis=1, keepdims=True)
        return vel * np.minimum(1.0, self.params.speed_max / np.maximum(speed, 1e-12))

    def limit_speed(self, state: np.ndarray, max_speed: np.ndarray) -> np.ndarray:
        """v ← v min(1, c / |v|) per UAV for caps c (n,) (∞: none)."""
        s = np.array(_check(state)[0], dtype=float)
        speed = np.linalg.norm(s[:, 3:], axis=1)
        s[:, 3:] *= np.minimum(1.0, np.asarray(max_speed, dtype=float) / np.maximum(speed, 1e-12))[:, None]
        return s

    def saturate_accel(self, state: np.ndarray, accel_cmd: np.ndarray) -> np.ndarray:
        """Norm clip |u| ≤ a_max."""
        _, u = _check(state, accel_cmd)
        norm = np.linalg.norm(u, axis=1, keepdims=True)
        return u * np.minimum(1.0, self.params.accel_max / np.maximum(norm, 1e-12))

    def step(self, state: np.ndarray, accel_cmd: np.ndarray, dt: float) -> np.ndarray:
        """Exact step for constant saturated u, then |v| clipped to v_max."""
        if not dt > 0:
            raise ValueError(f"dt: must be > 0, got {dt}")
        s, _ = _check(state, accel_cmd)
        u = self.saturate_accel(s, accel_cmd)
        pos = s[:, :3] + dt * s[:, 3:] + 0.5 * dt * dt * u
        return np.column_stack([pos, self._clip_speed(s[:, 3:] + dt * u)])


MODELS = {"fixed_wing": FixedWingModel, "double_integrator": DoubleIntegratorModel}


def make_model(
    name: str, params: FixedWingParams | DoubleIntegratorParams | None = None
) -> FixedWingModel | DoubleIntegratorModel:
    """Model by name: ``"fixed_wing"`` or ``"double_integrator"`` (default parameters if None)."""
    if name not in MODELS:
        raise ValueError(f"model: unknown name {name!r}; choose one of {sorted(MODELS)}")
    expected = FixedWingParams if name == "fixed_wing" else DoubleIntegratorParams
    if params is not None and not isinstance(params, expected):
        raise ValueError(f"model {name!r}: params must be {expected.__name__}, got {type(params).__name__}")
    return MODELS[name](params)
