"""One UAV's agent as a pure model: what it has heard, what it flies, what it commands.

The agent node feeds it messages (as arrays) and asks for a command at every own-state update.
Formation mode: every UAV flies its own planned timed path (world_sim.timed_path.TimedPath, the
common virtual-leader time base being the plan's pose stamps); the formation offsets are the
planned relative positions r_mn(t) = ref_m(t) - ref_n(t), and the Eq. (14) coupling with the
graph neighbours acts on the delayed states (t - tau) interpolated from per-neighbour histories.
Neighbours not heard recently drop out of the sum (the graph is re-weighted by who is heard),
and so do neighbours that are not under formation control (mode not FLYING: their agent is
gone and the world holds them, or they have arrived) or whose planned path has ended. With the
reference ``leader`` (formation.yaml) a follower also hears the leader, graph neighbour or not,
and its slot moves with the leader's delayed deviation from the leader's plan
(formation_controller.leader_corrected); a leader not heard leaves the follower on its own plan.

Inputs are checked on arrival. Dropped and counted: non-finite fields (``invalid``), a sender
that is not a graph neighbour (``unknown_id``), a stamp more than ``max_message_age`` old or
more than ``future_tolerance`` ahead of the agent's clock (``stale``), and messages removed on
purpose by the loss injection (``injected_loss``); paths with no poses, non-finite or
non-increasing times are rejected (``plans_rejected``). Degraded links are emulated on receive,
seeded: each neighbour message is lost with ``loss_probability`` and otherwise released to the
history only ``extra_delay`` (+ uniform jitter in [0, ``delay_jitter``]) after its stamp. The
random draws are a hash of (seed, own id, sender, stamp, draw) rather than a sequential stream,
so a message's fate does not depend on the order in which messages happened to arrive (lockstep
runs are reproducible whatever the transport's interleaving of the neighbours' topics).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from uav_agent.consensus import NeighbourHistories, StateHistory
from uav_agent.formation_config import FormationConfig
from uav_agent.formation_controller import agent_formation_accel, leader_corrected
from uav_agent.link_draws import DRAW_JITTER, DRAW_LOSS, message_uniform
from uav_agent.safety_filter import FilterResult, MovingObstacles, SafetyFilter
from uav_agent.traffic import TrafficPicture
from world_sim.timed_path import TimedPath
from world_sim.uav_modes import MODE_FLYING

DROP_REASONS = ("invalid", "unknown_id", "stale", "injected_loss", "plans_rejected")
@dataclass(frozen=True)
class LinkSettings:
    """Emulated link quality on receive, and the agent's acceptance rules (s)."""

    tau: float = 0.2  # communication delay used by the protocol (Eq. 14)
    extra_delay: float = 0.0
    delay_jitter: float = 0.0
    loss_probability: float = 0.0
    max_message_age: float = 5.0
    future_tolerance: float = 0.5
    neighbour_timeout: float = 3.0  # a neighbour not heard for this long is dropped from the sum
    max_extrapolation: float = 1.0  # a neighbour's last sample is dead-reckoned at most this far
    blend_time: float = 10.0  # s, corner blending of the reference paths

    def __post_init__(self) -> None:
        for name in ("tau", "extra_delay", "delay_jitter", "max_message_age", "future_tolerance",
                     "neighbour_timeout", "max_extrapolation", "blend_time"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
        if not 0.0 <= self.loss_probability <= 1.0:
            raise ValueError(f"loss_probability: must be in [0, 1], got {self.loss_probability!r}")


@dataclass(frozen=True)
class AgentCommand:
    """Commanded acceleration and the formation figures reported with it."""

    acceleration: NDArray[np.float64]  # (3,) m/s^2
    formation_error: float  # m, |x_m - ref_m(t)|, ref_m the planned slot
    plan_deviation: NDArray[np.float64]  # (3,) m, x_m - ref_m(t)
    leader_heard: bool  # the reference moved with the leader's received state (reference "leader")
    velocity_disagreement: float  # m/s, mean |v_n - v_m| over heard neighbours (nan if none)
    neighbours_heard: tuple[int, ...]
    safety: FilterResult | None = None  # what the safety filter did (None: it is off)


def _finite(*arrays: NDArray) -> bool:
    return all(np.isfinite(a).all() for a in arrays)


def _flyable(times: NDArray, waypoints: NDArray) -> bool:
    """Whether a planned path can be flown: >= 2 finite poses (times (P,), waypoints (P, 3)), times increasing."""
    return len(times) >= 2 and waypoints.shape == (len(times), 3) and _finite(times, waypoints) \
        and not np.any(np.diff(times) <= 0)


def _finite_sample(stamp: float, position: NDArray, velocity: NDArray) -> bool:
    """Whether one state sample is finite (on Python floats: ~10x faster than numpy for (3,) rows)."""
    return math.isfinite(stamp) and all(map(math.isfinite, np.asarray(position).ravel().tolist())) \
        and all(map(math.isfinite, np.asarray(velocity).ravel().tolist()))


def timed_plan(paths: Mapping[int, tuple[NDArray, NDArray]], blend_time: float) -> dict[int, TimedPath | tuple]:
    """A swarm plan's (times, waypoints) as TimedPaths, built once for all the agents of a process
    (a malformed path stays as it is: :meth:`FormationAgent.set_plan` rejects and counts it)."""
    timed: dict[int, TimedPath | tuple] = {}
    for uav, (times, waypoints) in paths.items():
        flyable = _flyable(np.asarray(times, dtype=float), np.asarray(waypoints, dtype=float))
        timed[uav] = TimedPath(waypoints, times, blend_time=blend_time) if flyable else (times, waypoints)
    return timed


class FormationAgent:
    """Delayed-consensus path-following agent of one UAV (see the module docstring)."""

    def __init__(self, uav_id: int, config: FormationConfig, link: LinkSettings, seed: int = 0) -> None:
        if not 0 <= uav_id < config.graph.n:
            raise ValueError(f"uav_id {uav_id} is not a node of the formation graph (0..{config.graph.n - 1})")
        self.uav_id = int(uav_id)
        self.config = config
        self.link = link
        self.seed = int(seed)
        self.is_leader = config.leader == uav_id
        self.neighbour_ids = [int(n) for n in config.graph.neighbours(uav_id)] if not self.is_leader else []
        self.weights = {n: float(config.graph.adjacency[uav_id, n]) for n in self.neighbour_ids}
        self.follows_leader = config.reference == "leader" and not self.is_leader
        leader = config.leader
        self.input_ids: list[int] = self.neighbour_ids + (
            [leader] if self.follows_leader and leader is not None and leader not in self.neighbour_ids else [])
        self.histories = NeighbourHistories(self.input_ids, capacity=256,
                                            max_extrapolation=link.max_extrapolation)
        self.own_history = StateHistory(capacity=256)
        self.pending: list[tuple[float, int, float, NDArray, NDArray, int]] = []  # (release, sender, stamp, x, v, mode)
        self.last_heard: dict[int, float] = {}
        self.neighbour_modes: dict[int, int] = {}
        self.dropped: Counter[str] = Counter()
        self.own_path: TimedPath | None = None
        self._raw_own_path: tuple[NDArray, NDArray] | None = None
        self.plan_paths: dict[int, TimedPath] = {}
        self.plan_id: int | None = None
        self.position: NDArray | None = None
        self.velocity: NDArray | None = None
        self.state_time: float | None = None
        self.safety: SafetyFilter | None = None
        self.traffic: TrafficPicture | None = None
        self.obstacles: tuple[float, MovingObstacles] | None = None  # (stamp, as observed)
        self.safety_peak_deviation = 0.0  # m/s², the largest change the filter made
        self.last_fallback = math.nan  # s, the stamp of the latest fallback

    def enable_safety(self, safety: SafetyFilter | None, traffic_timeout: float) -> None:
        """Filter every command through ``safety`` (None: off); the other UAVs' states then come from
        :meth:`on_swarm_states` through this agent's link emulation (uav_agent.traffic)."""
        self.safety = safety
        if safety is None:
            self.traffic = None
        elif self.traffic is None:
            self.traffic = TrafficPicture(self.uav_id, self.link, self.seed, traffic_timeout)
        else:
            self.traffic.timeout = float(traffic_timeout)

    def on_swarm_states(self, stamp: float, ids: NDArray, positions: NDArray, velocities: NDArray,
                        modes: NDArray) -> None:
        """Every UAV's state of ``stamp`` (/swarm/states), for the safety filter's traffic picture."""
        if self.traffic is not None:
            self.traffic.link = self.link
            self.traffic.receive(stamp, ids, positions, velocities, modes)

    def on_obstacles(self, stamp: float, centres: NDArray, velocities: NDArray, radii: NDArray) -> None:
        """The moving obstacles as observed at ``stamp`` (/world/obstacles): axes (M, 2), velocities (M, 2)."""
        if self.obstacles is None or stamp >= self.obstacles[0]:
            self.obstacles = (stamp, MovingObstacles(np.asarray(centres, float).reshape(-1, 2),
                                                     np.asarray(velocities, float).reshape(-1, 2),
                                                     np.asarray(radii, float).reshape(-1), np.zeros(len(radii))))

    def _moving_obstacles(self, now: float) -> MovingObstacles:
        """The newest observation stamped before ``now`` (a lockstep round trip separates the two: the
        same observation whatever the transport's timing), aged to ``now``."""
        if self.obstacles is None or self.obstacles[0] >= now:
            return MovingObstacles.none()
        stamp, seen = self.obstacles
        return MovingObstacles(seen.centres, seen.velocities, seen.radii, np.full(len(seen.radii), now - stamp))

    # ---- inputs
    def _timed_path(self, times: NDArray, waypoints: NDArray) -> TimedPath | None:
        times, waypoints = np.asarray(times, dtype=float), np.asarray(waypoints, dtype=float)
        if not _flyable(times, waypoints):
            self.dropped["plans_rejected"] += 1
            return None
        return TimedPath(waypoints, times, blend_time=self.link.blend_time)

    def set_plan(self, plan_id: int, paths: Mapping[int, tuple[NDArray, NDArray] | TimedPath]) -> bool:
        """All UAVs' planned (times, waypoints) of a swarm plan: the neighbours' references.

        A value may be a TimedPath already, built with the link's ``blend_time`` (:func:`timed_plan`):
        the agents of one process then share a plan's paths, and each path's last reference."""
        timed = {uav: path if isinstance(path, TimedPath) else self._timed_path(*path)
                 for uav, path in paths.items()}
        if any(path is None for path in timed.values()) or self.uav_id not in timed:
            return False
        self.plan_paths, self.plan_id = cast(dict[int, TimedPath], timed), plan_id
        return True

    def set_own_path(self, times: NDArray, waypoints: NDArray, now: float) -> bool:
        """This UAV's own path; a replacement re-anchors from the current position (no jump)."""
        raw = (np.asarray(times, dtype=float), np.asarray(waypoints, dtype=float))
        previous = self._raw_own_path
        if previous is not None and all(np.array_equal(a, b) for a, b in zip(raw, previous, strict=True)):
            return True  # the same path again (republished plan): keep the current reference
        path = self._timed_path(times, waypoints)
        if path is None:
            return False
        self._raw_own_path = raw
        if self.own_path is not None and self.position is not None:
            path = path.reanchored(now, self.position)
        self.own_path = path
        return True

    def fly_plan(self, plan_id: int, paths: Mapping[int, tuple[NDArray, NDArray] | TimedPath],
                 own: tuple[NDArray, NDArray] | None, now: float) -> bool:
        """Fly swarm plan ``plan_id`` from ``now``: ``paths`` the references (:meth:`set_plan`), ``own`` this
        UAV's (times, waypoints) (:meth:`set_own_path`); False if it has no path for this UAV or a malformed one."""
        return own is not None and self.set_plan(plan_id, paths) and self.set_own_path(*own, now)

    def on_own_state(self, stamp: float, position: NDArray, velocity: NDArray) -> bool:
        """Own state from the world; False (and counted) if malformed."""
        if not _finite_sample(stamp, position, velocity):
            self.dropped["invalid"] += 1
            return False
        self.position, self.velocity, self.state_time = np.array(position, float), np.array(velocity, float), stamp
        self.own_history.add(stamp, self.position, self.velocity)
        return True

    def on_neighbour_state(self, sender: int, stamp: float, position: NDArray, velocity: NDArray,
                           now: float, mode: int = MODE_FLYING) -> str | None:
        """A neighbour's state; returns the drop reason, or None if kept."""
        reason = None
        if not _finite_sample(stamp, position, velocity):
            reason = "invalid"
        elif sender not in self.histories:
            reason = "unknown_id"
        elif stamp > now + self.link.future_tolerance or now - stamp > self.link.max_message_age:
            reason = "stale"
        elif self.link.loss_probability > 0 and \
                message_uniform(self.seed, self.uav_id, sender, stamp, DRAW_LOSS) < self.link.loss_probability:
            reason = "injected_loss"
        if reason is not None:
            self.dropped[reason] += 1
            return reason
        jitter = self.link.delay_jitter * message_uniform(self.seed, self.uav_id, sender, stamp, DRAW_JITTER) \
            if self.link.delay_jitter > 0 else 0.0
        release = stamp + self.link.extra_delay + jitter
        self.pending.append((release, sender, stamp, np.array(position, float), np.array(velocity, float), mode))
        return None

    def _release(self, now: float) -> None:
        if not self.pending:
            return
        ready = [item for item in self.pending if item[0] <= now]
        self.pending = [item for item in self.pending if item[0] > now]
        for _, sender, stamp, position, velocity, mode in ready:
            self.histories.add(sender, stamp, position, velocity)
            self.last_heard[sender] = max(self.last_heard.get(sender, -np.inf), now)
            self.neighbour_modes[sender] = mode

    # ---- output
    @property
    def ready(self) -> bool:
        return self.own_path is not None and self.position is not None

    def command(self, now: float) -> AgentCommand | None:
        """Acceleration command at sim time ``now`` (None until a path and an own state exist)."""
        path, position, velocity = self.own_path, self.position, self.velocity
        if path is None or position is None or velocity is None:
            return None
        self._release(now)
        slot = path.reference(min(now, path.arrival_time))
        delayed = now - self.link.tau
        own = self.own_history.query(delayed) or (position, velocity)
        fresh = [n for n in self.input_ids
                 if now - self.last_heard.get(n, -math.inf) <= self.link.neighbour_timeout
                 and self.neighbour_modes.get(n) == MODE_FLYING
                 and n in self.plan_paths and delayed < self.plan_paths[n].arrival_time]
        reference, leader_heard = slot, False
        leader = self.config.leader
        if self.follows_leader and leader is not None and leader in fresh:
            sample = self.histories[leader].query(delayed)
            if sample is not None:
                reference, leader_heard = leader_corrected(slot, self.plan_paths[leader].reference(delayed),
                                                           sample[0], sample[1]), True
        fresh = [n for n in fresh if n in self.weights]
        heard, positions, velocities, weights, offsets, rates = [], [], [], [], [], []
        if fresh and self.uav_id in self.plan_paths and delayed < self.plan_paths[self.uav_id].arrival_time:
            mine = self.plan_paths[self.uav_id].reference(delayed)
            for n in fresh:
                sample = self.histories[n].query(delayed)
                if sample is None:
                    continue
                theirs = self.plan_paths[n].reference(delayed)
                heard.append(n)
                positions.append(sample[0])
                velocities.append(sample[1])
                weights.append(self.weights[n])
                offsets.append(mine.position - theirs.position)
                rates.append(mine.velocity - theirs.velocity)
        k = len(heard)
        neighbour_velocities = np.array(velocities, float).reshape(k, 3)
        accel = agent_formation_accel(
            position, velocity, reference, own[0], own[1],
            np.array(positions, float).reshape(k, 3), neighbour_velocities, np.array(weights, float),
            np.array(offsets, float).reshape(k, 3), np.array(rates, float).reshape(k, 3),
            self.config.formation_gains)
        disagreement = float(np.linalg.norm(neighbour_velocities - own[1], axis=1).mean()) if k else math.nan
        deviation = position - np.asarray(slot.position, float)
        accel, safety = np.asarray(accel, float), None
        if self.safety is not None and self.traffic is not None:
            safety = self.safety.filter(position, velocity, accel, self.traffic.known(now),
                                        self._moving_obstacles(now))
            accel = safety.acceleration
            self.safety_peak_deviation = max(self.safety_peak_deviation, safety.deviation)
            if safety.fallback:
                self.last_fallback = now
        return AgentCommand(accel, math.sqrt(deviation @ deviation), deviation, leader_heard,
                            disagreement, tuple(heard), safety)
