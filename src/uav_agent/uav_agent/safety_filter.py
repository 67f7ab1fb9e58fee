"""The agent's safety filter: the smallest change to the formation command that keeps the UAV safe.

Pure (no ROS). One UAV per call; everything inside is vectorized over candidate commands, backup
manoeuvres, look-ahead samples, other UAVs and obstacles. docs/safety-filter.md derives it; in short:

Backup set. The vehicle (world_sim.dynamics.FixedWingModel, the world's own parameters) cannot stop,
so "safe" is not a distance but the existence of a manoeuvre that stays clear: B backups, each a
full-rate coordinated turn (|χ̇| = n_max g / V, right or left) for 45°, 90° or a whole circle, then
straight, ending in a circle after the look-ahead; the speed held, level or climbing at λ_max to the
ceiling (closed form: :func:`backup_positions`). A circle is periodic and a climbing circle only
rises, so one revolution clear of the terrain, the cylinders and the geofence is clear for ever:
the invariance argument for the static hazards. Non-cooperating UAVs (holding, arrived, collided,
or not flying under this filter) and moving obstacles are checked over ``traffic_horizon`` against
their constant-velocity prediction from their last (link-emulated, delayed) state, with a margin
that grows with the state's age and the look-ahead.

Barrier. h_b(x) = the smallest margin of backup b from state x over its samples (metres, each
margin = clearance − limit − model and sampling allowances), h(x) = max_b h_b(x) ≥ 0: some backup
is clear. Discrete-time CBF on it (Gurriet et al. 2018; a sampled predictive safety filter): among
the candidate commands u — the nominal, each backup's first command and blends u_nom + λ(u_b − u_nom)
— the model predicts x⁺ one control period ahead; u is admissible when h(x⁺) ≥ (1 − α) h(x),
α = ``decay_rate`` × period.

Cooperating UAVs (FLYING under their agents, hence under this filter): the pair barrier
P_ij = max(C_ij, S_ij). C_ij is the turning-circle barrier: c = p + r (sin χ, −cos χ), r = V²/(n_max g),
the centre of the UAV's full-rate right turn, C_ij = |c_i − c_j| − r_i − r_j − uav_distance −
model_margin − 2 |v_j| age_j: if both circle right their centres stay put and they never come
closer than |c_i − c_j| − r_i − r_j, so C_ij ≥ 0 is kept by the pair when each UAV keeps its own half
of the decay, e_ij · Δc_i − Δr_i ≥ −(α/2) C_ij (responsibility split as in Wang, Ames & Egerstedt
2017; the full right turn keeps its centre fixed, so it is always admissible: the recursive
feasibility, for every pair at once). S_ij is the best backup's constant-velocity margin against j
(a relaxation for geometry that does not converge: parallel flight closer than the circles allow).
A pair is kept when C_ij's half-condition or S_ij's condition holds.

The admissible u closest to the nominal flies; else, the one that keeps every margin within
``tolerance`` or does not let it fall (not a fallback); else the fallback, counted: the candidate
with the best static margin first (terrain, cylinders, geofence before separation), then the best
overall margin. Right turns come first in every tie.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uav_agent.safety_geometry import Hazards, MovingObstacles, PairCircles, Traffic, backup_positions
from world_sim.dynamics import FixedWingModel, G

KINDS = ("terrain", "obstacle", "geofence", "separation", "moving_obstacle")
STATIC_KINDS = 3  # the first three are the static hazards (checked over a whole revolution)


@dataclass(frozen=True)
class SafetySettings:
    """The filter's tuning (agent parameters ``safety_*``; units SI)."""

    decay_rate: float = 0.5  # 1/s, α per second of the discrete CBF condition
    traffic_horizon: float = 20.0  # s, look-ahead against other UAVs and moving obstacles
    traffic_step: float = 0.5  # s, sample spacing of that look-ahead
    samples_per_turn: int = 48  # samples of one backup revolution (static hazards)
    turn_angles: tuple[float, ...] = (45.0, 90.0, math.inf)  # deg, each backup's turn before it flies straight
    blends: tuple[float, ...] = (0.25, 0.5, 0.75)  # candidate blends towards each backup's command
    model_margin: float = 20.0  # m, allowance for the prediction model's error (added to every limit)
    age_growth: float = 3.0  # m/s, traffic margin per second of (state age + look-ahead)
    obstacle_speed_change: float = 5.0  # m/s, assumed bound on a moving obstacle's velocity change
    traffic_timeout: float = 10.0  # s, a UAV not heard for longer is no longer predicted
    tolerance: float = 2.0  # m, h may dip this far below 0 before it counts as a fallback (the sampled minimum jitters)
    barrier_cap: float = 200.0  # m, the CBF condition acts on min(h, cap): far from every limit nothing is changed
    takeoff_ramp: float = 0.5  # the take-off/landing zone's outer fraction over which the terrain rule ramps in

    def __post_init__(self) -> None:
        for name in ("decay_rate", "traffic_horizon", "traffic_step", "model_margin", "age_growth",
                     "obstacle_speed_change", "traffic_timeout", "tolerance", "barrier_cap", "takeoff_ramp"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"safety {name}: must be a finite number >= 0, got {value!r}")
        if self.takeoff_ramp > 1:
            raise ValueError(f"safety takeoff_ramp: must be in [0, 1], got {self.takeoff_ramp!r}")
        if self.traffic_step <= 0:
            raise ValueError(f"safety traffic_step: must be > 0, got {self.traffic_step!r}")
        if self.samples_per_turn < 8:
            raise ValueError(f"safety samples_per_turn: must be >= 8, got {self.samples_per_turn!r}")
        if not all(a > 0 for a in self.turn_angles):
            raise ValueError(f"safety turn_angles: each must be > 0 deg (inf: a circle), got {self.turn_angles!r}")
        if not all(0 < b < 1 for b in self.blends):
            raise ValueError(f"safety blends: each must be in (0, 1), got {self.blends!r}")


@dataclass(frozen=True)
class FilterResult:
    """The filtered command and what the filter did."""

    acceleration: NDArray[np.float64]  # (3,) m/s², what the agent sends
    changed: bool  # the nominal command was not admissible
    fallback: bool  # no candidate was admissible: the fallback flies
    deviation: float  # m/s², |u − u_nominal| (after the model's saturation of both)
    barrier: float  # m, h(x): the best backup's smallest margin now
    binding: str  # the kind of the smallest margin of the nominal's best backup ("" when clear)


class SafetyFilter:
    """One UAV's filter (module docstring): ``filter(position, velocity, nominal, traffic, obstacles)``."""

    def __init__(self, hazards: Hazards, model: FixedWingModel, settings: SafetySettings, period: float,
                 uav_id: int = 0) -> None:
        if not period > 0:
            raise ValueError(f"safety filter period: must be > 0, got {period!r}")
        self.hazards, self.model, self.settings, self.period = hazards, model, settings, float(period)
        climbs = np.array([0.0, model.params.climb_max])
        if uav_id % 2:  # the vertical asymmetry of the fallback (MRS: the lower priority climbs): odd ids climb first
            climbs = climbs[::-1]
        turns = [(-1.0, 0.0)] + [(d, math.radians(a)) for d in (-1.0, 1.0) for a in settings.turn_angles]
        grid = np.array([(c, d, a) for c in climbs for d, a in turns])  # right first: the rule of the air
        self.climb_rates, self.directions, self.turn_angles = grid[:, 0], grid[:, 1], grid[:, 2]
        first = np.where(self.turn_angles > 0, self.directions, 0.0)  # each backup's first lateral command
        keys = list(dict.fromkeys(zip(first.tolist(), self.climb_rates.tolist(), strict=True)))
        self.first_lateral = np.array([k[0] for k in keys])
        self.first_climb = np.array([k[1] for k in keys])
        self.ceiling = hazards.scenario.constraints.max_altitude - 2 * settings.model_margin
        self.alpha = min(settings.decay_rate * self.period, 1.0)
        self.traffic_times = np.arange(0, round(settings.traffic_horizon / settings.traffic_step) + 1) \
            * settings.traffic_step
        self.fallbacks = 0
        self.changes = 0
        self.commands = 0

    # ---- the barrier
    def margins(self, position: NDArray, velocity: NDArray, traffic: Traffic, obstacles: MovingObstacles
                ) -> NDArray:
        """(R, B, kinds) smallest margin per backup and kind from R states (position, velocity (R, 3));
        every UAV of ``traffic`` predicted at constant velocity."""
        return self._evaluate(position, velocity, traffic, obstacles, Traffic.none(), np.zeros(len(position)))[0]

    def _evaluate(self, position: NDArray, velocity: NDArray, traffic: Traffic, obstacles: MovingObstacles,
                  pairs: Traffic, offsets: NDArray) -> tuple[NDArray, NDArray]:
        """:meth:`margins` against ``traffic`` and, (R, K), the best backup's constant-velocity separation
        margin against each UAV of ``pairs`` (the cooperating ones; their circle barrier is separate); the
        states are ``offsets`` (R,) s after now (the others' predictions start from their stamps)."""
        s, params = self.settings, self.model.params
        speed = np.maximum(np.linalg.norm(velocity, axis=1), 1e-6)
        rate = params.n_max * G / speed  # (R,)
        turn_rate = self.directions[None, :] * rate[:, None]  # (R, B)
        turn_time = self.turn_angles[None, :] / rate[:, None]
        horizon = float(self.traffic_times[-1])
        revolution = 2 * np.pi / rate.min()
        steps = np.concatenate([np.full(len(self.traffic_times), s.traffic_step),
                                np.full(s.samples_per_turn - 1, revolution / (s.samples_per_turn - 1))])
        near, slope = self._static_near(position, velocity, speed, rate, float(steps.max()))
        result = np.full((len(position), len(self.climb_rates), len(KINDS)), np.inf)
        pair_margins = np.full((len(position), len(pairs.ages)), np.inf)
        if not (near.any() or len(traffic.ages) or len(obstacles.ages) or len(pairs.ages)):
            return result, pair_margins
        circle = np.linspace(0.0, revolution, s.samples_per_turn)[1:]
        times = np.concatenate([self.traffic_times, horizon + circle])
        points = backup_positions(position, velocity, turn_rate, turn_time, self.climb_rates, horizon,
                                  self.ceiling, params.envelope_time, times)  # (R, B, S, 3)
        if near.any():
            spacing = np.broadcast_to(speed[:, None, None] * steps[None, None, :], points.shape[:-1])
            static = self.hazards.static_margins(points, spacing, s.model_margin, slope, s.takeoff_ramp).min(axis=2)
            result[..., :STATIC_KINDS] = np.where(near, static, np.inf)
        ahead = points[:, :, :len(self.traffic_times)]  # (R, B, T, 3)
        look = offsets[:, None] + self.traffic_times[None, :]  # (R, T) s from now
        speed = speed[:, None, None]
        if len(traffic.ages):
            result[..., 3] = self._separation(ahead, speed, look, traffic)
        if len(obstacles.ages):
            result[..., 4] = self._moving(ahead, speed, look, obstacles)
        if len(pairs.ages):
            pair_margins = self._separations(ahead, speed, look, pairs).max(axis=1)
        return result, pair_margins

    def _static_near(self, position: NDArray, velocity: NDArray, speed: NDArray, rate: NDArray, spacing: float
                     ) -> tuple[NDArray[np.bool_], float]:
        """(3,) whether terrain, cylinders, geofence can bind any backup from the states (R, 3) (exact gate),
        and the terrain's slope bound within that reach."""
        s, params = self.settings, self.model.params
        centre = position.mean(axis=0)
        reach = float(speed.max()) * (float(self.traffic_times[-1]) + 2 / rate.min()) + s.model_margin \
            + float(np.ptp(position[:, :2], axis=0).max())
        climbing = velocity[:, 2] * params.envelope_time
        low = float((position[:, 2] + np.minimum(climbing, 0.0)).min())
        high = float((position[:, 2] + np.maximum(climbing, 0.0)).max())
        slope = self.hazards.slope_within(centre, reach)
        allowance = s.model_margin + float(speed.max() * spacing) * (1 + slope)
        return self.hazards.within_reach(centre, reach, low, high, allowance), slope

    def _near_takeoff(self, position: NDArray, velocity: NDArray) -> bool:
        """Whether a backup can reach into the UAV's take-off or landing zone (where the terrain rule is waived:
        h jumps at its edge, so there only h(x⁺) ≥ 0 is asked, not the decay condition that would hold the UAV
        in the zone)."""
        speed = float(np.linalg.norm(velocity))
        rate = self.model.params.n_max * G / max(speed, 1e-6)
        reach = speed * (float(self.traffic_times[-1]) + 2 / rate) + self.hazards.scenario.safety.takeoff_radius
        return bool(np.linalg.norm(self.hazards.takeoff_points - position[:2], axis=1).min() <= reach)

    def _clear(self, position: NDArray, velocity: NDArray) -> bool:
        """Whether no static hazard can bind within reach of this state or of any state one period on."""
        params = self.model.params
        speed = np.array([params.v_max])
        rate = params.n_max * G / speed
        spacing = max(self.settings.traffic_step, 2 * np.pi / rate[0] / (self.settings.samples_per_turn - 1))
        spread = np.vstack([position - params.v_max * self.period, position + params.v_max * self.period])
        return not self._static_near(spread, np.vstack([velocity, velocity]), speed, rate, spacing)[0].any()

    def _separation(self, ahead: NDArray, speed: NDArray, look: NDArray, traffic: Traffic) -> NDArray:
        """(R, B) the smallest constant-velocity separation margin of each backup over the UAVs of ``traffic``."""
        return self._separations(ahead, speed, look, traffic).min(axis=2)

    def _separations(self, ahead: NDArray, speed: NDArray, look: NDArray, traffic: Traffic) -> NDArray:
        """(R, B, K) each backup's smallest margin against each UAV predicted at constant velocity from its
        stamp; ``look`` (R, T) the sample times from now."""
        s, limits = self.settings, self.hazards.scenario.safety
        since = traffic.ages[None, :, None] + look[:, None, :]  # (R, K, T) s since each state's stamp
        predicted = traffic.positions[None, :, None] + traffic.velocities[None, :, None] * since[..., None]
        gaps = np.linalg.norm(ahead[:, :, None] - predicted[:, None], axis=-1)  # (R, B, K, T)
        closing = speed[..., None] + np.linalg.norm(traffic.velocities, axis=1)[None, None, :, None]
        aged = (traffic.ages[None, :] + look[:, :1])[:, None, :, None]  # (R, 1, K, 1) age at the state
        allowance = limits.uav + s.model_margin + s.age_growth * since[:, None] \
            + 0.5 * self.model.params.n_max * G * aged**2 + 0.5 * closing * s.traffic_step
        return (gaps - allowance).min(axis=3)

    def _moving(self, ahead: NDArray, speed: NDArray, look: NDArray, obstacles: MovingObstacles) -> NDArray:
        s, limits = self.settings, self.hazards.scenario.safety
        since = obstacles.ages[None, :, None] + look[:, None, :]  # (R, M, T)
        predicted = obstacles.centres[None, :, None] + obstacles.velocities[None, :, None] * since[..., None]
        gaps = np.linalg.norm(ahead[:, :, None, :, :2] - predicted[:, None], axis=-1)  # (R, B, M, T)
        closing = speed[..., None] + np.linalg.norm(obstacles.velocities, axis=1)[None, None, :, None]
        allowance = obstacles.radii[None, None, :, None] + limits.obstacle + s.model_margin \
            + s.obstacle_speed_change * since[:, None] + 0.5 * closing * s.traffic_step
        return (gaps - allowance).min(axis=(2, 3))

    # ---- the filter
    def _state(self, position: NDArray, velocity: NDArray) -> NDArray:
        return self.model.initial_state(position[None], velocity[None])

    def _next(self, position: NDArray, velocity: NDArray, accelerations: NDArray, now: bool = False
              ) -> tuple[NDArray, NDArray]:
        """States one period ahead under each (achievable) acceleration (C, 3), constant over the period;
        ``now``: the first row is the current state itself."""
        dt = np.full((len(accelerations), 1), self.period)
        if now:
            dt[0] = 0.0
        return position + velocity * dt + 0.5 * accelerations * dt**2, velocity + accelerations * dt

    def _converging(self, position: NDArray, velocity: NDArray, pairs: Traffic) -> NDArray[np.bool_]:
        """(K,) False for the UAVs whose constant-velocity barrier with this UAV flying straight on stays above
        the cap by more than one step can take from it (own and other's full acceleration over the look-ahead):
        their pair condition then holds for any command (parallel or diverging tracks)."""
        if not len(pairs.ages):
            return np.zeros(0, bool)
        s, params = self.settings, self.model.params
        horizon = float(self.traffic_times[-1])
        relative = pairs.positions + pairs.velocities * pairs.ages[:, None] - position  # the others now
        closing = pairs.velocities - velocity
        speed2 = np.maximum((closing**2).sum(axis=1), 1e-9)
        when = np.clip(-(relative * closing).sum(axis=1) / speed2, 0.0, horizon)
        closest = np.linalg.norm(relative + closing * when[:, None], axis=1)
        span = pairs.ages + horizon
        allowance = self.hazards.scenario.safety.uav + s.model_margin + s.age_growth * span \
            + 0.5 * params.n_max * G * pairs.ages**2 + params.v_max * s.traffic_step
        step = 2 * params.n_max * G * self.period * (horizon + self.period)
        return closest - allowance < self.settings.barrier_cap + step

    def _in_reach(self, position: NDArray, velocity: NDArray, traffic: Traffic) -> Traffic:
        """The UAVs that could come within the separation limit during the look-ahead (the others cannot bind)."""
        if not len(traffic.ages):
            return traffic
        s = self.settings
        span = traffic.ages + self.traffic_times[-1]
        reach = (np.linalg.norm(velocity) + np.linalg.norm(traffic.velocities, axis=1)) * span \
            + self.hazards.scenario.safety.uav + s.model_margin + s.age_growth * span \
            + 0.5 * self.model.params.n_max * G * traffic.ages**2 + 2 * self.model.params.v_max * s.traffic_step
        keep = np.linalg.norm(traffic.positions - position, axis=1) <= reach
        return traffic if keep.all() else traffic.subset(keep)

    def backup_commands(self, state: NDArray) -> NDArray:
        """(C, 3) the backups' distinct first commands at ``state`` (1, 6): a full-rate turn or none,
        the vertical rate's first-order approach, the speed held."""
        params = self.model.params
        speed, gamma, heading = state[0, 3], state[0, 4], state[0, 5]
        n_gamma = np.array([-math.sin(gamma) * math.cos(heading), -math.sin(gamma) * math.sin(heading),
                            math.cos(gamma)])
        n_chi = np.array([-math.sin(heading), math.cos(heading), 0.0])
        lateral = self.first_lateral * params.n_max * G * math.cos(gamma)
        target = np.arcsin(np.clip(self.first_climb / speed, -1, 1))
        normal = speed * (target - gamma) / params.envelope_time
        return normal[:, None] * n_gamma + lateral[:, None] * n_chi

    def filter(self, position: NDArray, velocity: NDArray, nominal: NDArray, traffic: Traffic | None = None,
               obstacles: MovingObstacles | None = None) -> FilterResult:
        """The admissible command closest to ``nominal`` (module docstring)."""
        obstacles = obstacles or MovingObstacles.none()
        self.commands += 1
        position, velocity = np.asarray(position, float), np.asarray(velocity, float)
        traffic = self._in_reach(position, velocity, traffic or Traffic.none())
        n_max, tolerance, cap = self.model.params.n_max, self.settings.tolerance, self.settings.barrier_cap
        cooperating = traffic.cooperates
        pairs, others = traffic.subset(cooperating), traffic.subset(~cooperating)
        circles = PairCircles.of(position, velocity, pairs, self.hazards.scenario.safety.uav
                                 + self.settings.model_margin, n_max)
        binds = (circles.barrier < cap + 2 * self.model.params.v_max * self.period) \
            & self._converging(position, velocity, pairs)  # the others keep their condition for any command
        if not binds.all():
            pairs, circles = pairs.subset(binds), circles.subset(binds)
        if not (len(pairs.ages) or len(others.ages) or len(obstacles.ages)) and self._clear(position, velocity):
            return FilterResult(np.asarray(nominal, float), False, False, 0.0, math.inf, "")  # nothing can bind
        state = self._state(position, velocity)
        u_nom = self.model.saturate_accel(state, np.asarray(nominal, float)[None])
        positions, velocities = self._next(position, velocity, np.vstack([np.zeros((1, 3)), u_nom]), now=True)
        margins, pair_cv = self._evaluate(positions, velocities, others, obstacles, pairs,
                                          np.array([0.0, self.period]))  # (2, B, kinds), (2, K)
        per_backup = margins.min(axis=2)
        h_now, h_nominal = per_backup.max(axis=1)
        pair_now = np.maximum(circles.barrier, pair_cv[0])  # (K,) either barrier keeps the pair
        barrier = float(min(h_now, pair_now.min(initial=math.inf)))
        h_now, pair_now = min(h_now, cap), np.minimum(pair_now, cap)  # the condition acts near the limits only
        decay = 1.0 if self._near_takeoff(position, velocity) else self.alpha
        threshold = (1 - decay) * h_now

        def pairs_kept(cv_next: NDArray, change: NDArray, strict: bool) -> NDArray:
            """(C,) whether every pair's condition holds: its own half of the circle barrier's decay, or
            the constant-velocity barrier's; ``strict`` False: not getting worse (within the tolerance)."""
            circle_next = circles.barrier + change
            if strict:
                kept = (circle_next >= (1 - 0.5 * self.alpha) * pair_now) | (cv_next >= (1 - self.alpha) * pair_now)
            else:
                kept = np.maximum(circle_next, cv_next) >= np.minimum(pair_now, -tolerance)
            return kept.all(axis=1)

        nominal_change = circles.own_change(positions[1:], velocities[1:], n_max)
        backup_kept = h_nominal >= threshold
        if backup_kept and pairs_kept(pair_cv[1:], nominal_change, True)[0]:
            return FilterResult(u_nom[0], False, False, 0.0, barrier, "")
        binding = KINDS[int(margins[1, int(per_backup[1].argmax())].argmin())] if not backup_kept else "separation"
        candidates, choice, fallback = self._correct(position, velocity, state, u_nom, float(h_now), float(threshold),
                                                     circles, pair_now, (others, obstacles, pairs), pairs_kept)
        if choice == 0 and not fallback:  # the nominal stays safe (h jumped, e.g. at the take-off zone): unchanged
            return FilterResult(u_nom[0], False, False, 0.0, barrier, "")
        self.changes += 1
        deviation = float(np.linalg.norm(candidates[choice] - u_nom[0]))
        return FilterResult(candidates[choice], True, fallback, deviation, barrier, binding)

    def _correct(self, position: NDArray, velocity: NDArray, state: NDArray, u_nom: NDArray, h_now: float,
                 threshold: float, circles: PairCircles, pair_now: NDArray,
                 world: tuple[Traffic, MovingObstacles, Traffic],
                 pairs_kept: Callable[[NDArray, NDArray, bool], NDArray]) -> tuple[NDArray, int, bool]:
        """The nominal is not admissible: the candidates (C, 3; the nominal first), the one flown and whether it is
        the fallback. Preferred: the closest candidate that keeps the decay condition; else, from a safe state,
        the closest that stays safe (within the tolerance; h jumps, e.g. where the take-off waiver ends), from
        an unsafe one the one that recovers most without getting worse; else the fallback."""
        others, obstacles, pairs = world
        n_max, tolerance = self.model.params.n_max, self.settings.tolerance
        backups = self.backup_commands(state)
        blends = np.asarray(self.settings.blends)[:, None, None]
        candidates = np.vstack([(u_nom[0] + blends * (backups - u_nom[0])).reshape(-1, 3), backups])
        candidates = np.vstack([u_nom, self.model.saturate_accel(np.repeat(state, len(candidates), 0), candidates)])
        next_positions, next_velocities = self._next(position, velocity, candidates)
        options, cv_next = self._evaluate(next_positions, next_velocities, others, obstacles, pairs,
                                          np.full(len(candidates), self.period))  # (C, B, kinds), (C, K)
        change = circles.own_change(next_positions, next_velocities, n_max)
        h_next = options.min(axis=2).max(axis=1)
        pair_next = np.maximum(circles.barrier + change, cv_next).min(axis=1, initial=math.inf)
        deviation = np.linalg.norm(candidates - u_nom, axis=1)
        strict = (h_next >= threshold) & pairs_kept(cv_next, change, True)
        relaxed = (h_next >= min(h_now, -tolerance)) & pairs_kept(cv_next, change, False)
        combined = np.minimum(h_next, pair_next)
        if strict.any():
            admissible = np.flatnonzero(strict)
            return candidates, int(admissible[np.argmin(deviation[admissible])]), False
        if relaxed.any():  # safe within the tolerance, or not getting worse: no fallback
            admissible = np.flatnonzero(relaxed)
            safe = h_now >= 0 and pair_now.min(initial=math.inf) >= 0
            best = np.argmin(deviation[admissible]) if safe else np.argmax(combined[admissible])
            return candidates, int(admissible[best]), False
        static_best = options[..., :STATIC_KINDS].min(axis=2).max(axis=1)
        self.fallbacks += 1
        return candidates, int(np.lexsort((-combined, -np.minimum(static_best, 0.0)))[0]), True
