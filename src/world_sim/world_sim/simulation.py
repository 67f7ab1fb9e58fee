"""The world as a pure model: UAV states integrated at a fixed step, the moving obstacles' true
motion, goal arrival and safety monitoring. The world_sim node only wraps this in ROS.

Choices:
- A UAV within ``goal_tolerance`` of its goal is *arrived*: it is parked at its goal with zero
  velocity (its mission is over) and still counts for separation checks.
- A UAV whose terrain clearance becomes negative, or that enters a static obstacle, is
  *collided*: it is frozen where it hit and reported. Entering a safety distance (d_safe,
  minimum terrain clearance outside the take-off radius) is reported as an event once per entry.
- Commands are held (zero-order hold) between updates; a UAV never commanded keeps its initial
  velocity under the dynamics model. A command older than ``command_timeout`` (its agent died or
  holds) is dropped: the UAV then flies on unaccelerated and is reported HOLDING.
- The state can be checkpointed to a file and restored, so that a restarted world resumes the run.
- Disturbances (the scenario's ``disturbances``, world_sim.disturbances): the wind w_k of step k
  (held over the step) adds w_k dt to every flying UAV's position after the model's air-relative
  step, ``velocities`` reports the ground velocity v_air + w (parked UAVs: no wind); speed limits
  project the airspeed after every step (and on the initial state) with the model's
  ``limit_speed``. The turbulence seed is ``disturbance_seed`` (None: the scenario's wind seed);
  checkpoints hold the gust state and step index. A calm scenario runs none of this.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from world_sim import safety
from world_sim.disturbances import SpeedSchedule, WindField
from world_sim.scenario import Scenario
from world_sim.uav_modes import MODE_ARRIVED, MODE_COLLIDED, MODE_FLYING, MODE_HOLDING, MODE_IDLE  # (also from here)

KIND_TERRAIN, KIND_OBSTACLE, KIND_DYNAMIC_OBSTACLE, KIND_UAV, KIND_GOAL_REACHED = range(5)


class DynamicsModel(Protocol):
    """What the simulation needs from a vehicle model (see world_sim.dynamics)."""

    def initial_state(self, positions: NDArray, velocities: NDArray) -> NDArray: ...

    def step(self, state: NDArray, accel_cmd: NDArray, dt: float) -> NDArray: ...

    def positions(self, state: NDArray) -> NDArray: ...

    def velocities(self, state: NDArray) -> NDArray: ...

    def limit_speed(self, state: NDArray, max_speed: NDArray) -> NDArray: ...  # only with speed limits


@dataclass(frozen=True)
class SafetyEvent:
    """One entry into a violated safety distance (or a goal arrival)."""

    time: float
    kind: int
    uav_index: int
    other: int  # obstacle index / UAV index; -1 for terrain and goal
    distance: float
    threshold: float
    position: NDArray[np.float64]


@dataclass
class SafetyRecord:
    """Running minima over the whole run (m)."""

    min_uav_separation: float = np.inf
    min_terrain_clearance: float = np.inf
    min_obstacle_clearance: float = np.inf
    events: list[SafetyEvent] = field(default_factory=list)


class WorldSimulation:
    """All UAVs of a scenario under one dynamics model, advanced in fixed steps."""

    def __init__(self, scenario: Scenario, model: DynamicsModel, *, step_size: float,
                 goal_tolerance: float, initial_speed: float, command_timeout: float = math.inf,
                 disturbance_seed: int | None = None) -> None:
        if step_size <= 0 or goal_tolerance <= 0 or initial_speed < 0:
            raise ValueError("step_size and goal_tolerance must be > 0, initial_speed >= 0")
        if disturbance_seed is not None and disturbance_seed < 0:
            raise ValueError(f"disturbance_seed must be >= 0 (or None), got {disturbance_seed}")
        self.scenario = scenario
        self.model = model
        self.step_size = float(step_size)
        self.goal_tolerance = float(goal_tolerance)
        self.time = 0.0
        heading = scenario.goals[:, :2] - scenario.starts[:, :2]
        heading /= np.maximum(np.linalg.norm(heading, axis=1, keepdims=True), 1e-9)
        velocities = np.hstack([heading * initial_speed, np.zeros((scenario.n_uavs, 1))])
        self.state = model.initial_state(scenario.starts.copy(), velocities)
        disturbances = scenario.disturbances
        self.wind = (None if disturbances.wind.calm else
                     WindField(disturbances.wind, scenario.n_uavs, self.step_size, disturbance_seed))
        self.speed_schedule = (SpeedSchedule(disturbances.speed_limits, scenario.uav_ids)
                               if disturbances.speed_limits else None)
        if self.speed_schedule is not None:
            self.state = model.limit_speed(self.state, self.speed_schedule.caps(self.time))
        self.commands = np.zeros((scenario.n_uavs, 3))
        self.command_times = np.full(scenario.n_uavs, -math.inf)
        self.command_timeout = float(command_timeout)
        self.modes = np.full(scenario.n_uavs, MODE_IDLE, dtype=np.uint8)
        self.arrival_times = np.full(scenario.n_uavs, np.nan)
        self.flown_length = np.zeros(scenario.n_uavs)
        self.safety = SafetyRecord()
        self._inside: dict[int, NDArray[np.bool_]] = {}

    @property
    def positions(self) -> NDArray[np.float64]:
        return self.model.positions(self.state)

    @property
    def velocities(self) -> NDArray[np.float64]:
        """Ground velocity (n, 3): the model's air-relative velocity + the wind (flying UAVs)."""
        if self.wind is None:
            return self.model.velocities(self.state)
        return self.model.velocities(self.state) + self.wind_velocities

    @property
    def air_velocities(self) -> NDArray[np.float64]:
        """The model's air-relative velocity (n, 3)."""
        return self.model.velocities(self.state)

    @property
    def wind_velocities(self) -> NDArray[np.float64]:
        """Wind acting on each UAV now (n, 3), zero for arrived/collided UAVs."""
        if self.wind is None:
            return np.zeros((self.scenario.n_uavs, 3))
        flying = (self.modes != MODE_ARRIVED) & (self.modes != MODE_COLLIDED)
        return self.wind.velocity() * flying[:, None]

    @property
    def all_done(self) -> bool:
        """True when every UAV has arrived or collided."""
        return bool(np.all((self.modes == MODE_ARRIVED) | (self.modes == MODE_COLLIDED)))

    def set_command(self, uav_index: int, acceleration: NDArray) -> None:
        """Zero-order-hold acceleration command (m/s^2) for one UAV."""
        mask = np.zeros(self.scenario.n_uavs, dtype=bool)
        mask[uav_index] = True
        self.set_commands(mask, np.broadcast_to(acceleration, (self.scenario.n_uavs, 3)))

    def set_commands(self, which: NDArray[np.bool_], accelerations: NDArray) -> None:
        """Zero-order-hold acceleration commands (m/s^2, (n, 3)) for the UAVs in ``which`` (n,)."""
        which = which & (self.modes != MODE_ARRIVED) & (self.modes != MODE_COLLIDED)
        self.commands[which] = accelerations[which]
        self.command_times[which] = self.time
        self.modes[which] = MODE_FLYING

    def _expire_commands(self) -> None:
        """Commands older than command_timeout are dropped: the UAV flies on unaccelerated (HOLDING)."""
        stale = (self.time - self.command_times > self.command_timeout) & (self.modes == MODE_FLYING)
        self.commands[stale] = 0.0
        self.modes[stale] = MODE_HOLDING

    _CHECKPOINT_FIELDS = ("time", "state", "commands", "command_times", "modes", "arrival_times", "flown_length")

    def save_checkpoint(self, path: str | Path) -> None:
        """Write the simulation state (numpy .npz, atomically) so that a restarted world resumes."""
        path = Path(path)
        partial = path.with_name(path.name + ".partial.npz")
        record = self.safety
        wind: dict[str, Any] = {} if self.wind is None else {
            "wind_step": self.wind.step_index, "wind_gust": self.wind.gust, "wind_seed": self.wind.seed}
        np.savez(partial, **{name: getattr(self, name) for name in self._CHECKPOINT_FIELDS},
                 minima=np.array([record.min_uav_separation, record.min_terrain_clearance,
                                  record.min_obstacle_clearance]), **wind)
        os.replace(partial, path)

    def load_checkpoint(self, path: str | Path) -> None:
        """Resume from save_checkpoint's file (ValueError if it does not fit this scenario)."""
        with np.load(path) as data:
            if data["state"].shape != self.state.shape:
                raise ValueError(f"checkpoint {path}: state shape {data['state'].shape} does not fit "
                                 f"{self.state.shape}")
            if self.wind is None and "wind_gust" in data:
                raise ValueError(f"checkpoint {path}: written by a run with wind, this scenario is calm")
            if self.wind is not None:
                if "wind_gust" not in data or int(data["wind_seed"]) != self.wind.seed:
                    raise ValueError(f"checkpoint {path}: no wind state for turbulence seed {self.wind.seed} "
                                     f"(written by a run with other disturbances or another disturbance seed)")
                self.wind.set_state(int(data["wind_step"]), data["wind_gust"])
            for name in self._CHECKPOINT_FIELDS:
                value = data[name]
                setattr(self, name, float(value) if value.ndim == 0 else value.copy())
            (self.safety.min_uav_separation, self.safety.min_terrain_clearance,
             self.safety.min_obstacle_clearance) = map(float, data["minima"])

    def dynamic_obstacle_positions(self) -> NDArray[np.float64]:
        """True axis positions (M, 2) of the moving obstacles now."""
        return self.scenario.dynamic_obstacles.positions_at(self.time, include_maneuvers=True)

    def dynamic_obstacle_velocities(self) -> NDArray[np.float64]:
        """True axis velocities (M, 2) of the moving obstacles now."""
        return self.scenario.dynamic_obstacles.velocities_at(self.time, include_maneuvers=True)

    def advance(self, steps: int) -> list[SafetyEvent]:
        """Integrate ``steps`` fixed steps; return the safety events they produced."""
        first_new = len(self.safety.events)
        for _ in range(steps):
            self._step()
        return self.safety.events[first_new:]

    def _step(self) -> None:
        self._expire_commands()
        frozen = (self.modes == MODE_ARRIVED) | (self.modes == MODE_COLLIDED)
        before = self.positions
        new_state = self.model.step(self.state, self.commands, self.step_size)
        if self.wind is not None:  # zero-order hold of w_k over the step
            new_state[:, :3] += self.wind.velocity() * self.step_size
            self.wind.advance()
        if self.speed_schedule is not None:
            new_state = self.model.limit_speed(new_state, self.speed_schedule.caps(self.time + self.step_size))
        self.state = np.where(frozen[:, None], self.state, new_state)
        self.time += self.step_size
        after = self.positions
        self.flown_length += np.linalg.norm(after - before, axis=1)
        self._check_arrivals(after)
        self._monitor(after)

    def _park(self, mask: NDArray[np.bool_], positions: NDArray) -> None:
        if np.any(mask):
            parked = self.model.initial_state(positions[mask], np.zeros((int(mask.sum()), 3)))
            self.state[mask] = parked

    def _check_arrivals(self, positions: NDArray) -> None:
        active = (self.modes != MODE_ARRIVED) & (self.modes != MODE_COLLIDED)
        arrived = active & (np.linalg.norm(positions - self.scenario.goals, axis=1) <= self.goal_tolerance)
        for index in np.flatnonzero(arrived):
            self.arrival_times[index] = self.time
            self.safety.events.append(SafetyEvent(self.time, KIND_GOAL_REACHED, int(index), -1, 0.0,
                                                  self.goal_tolerance, positions[index].copy()))
        self.modes[arrived] = MODE_ARRIVED
        self._park(arrived, self.scenario.goals)

    def _monitor(self, positions: NDArray) -> None:
        scenario, limits, record = self.scenario, self.scenario.safety, self.safety
        counted = ~safety.near_endpoints(scenario, positions)
        clearance = safety.terrain_clearance(scenario, positions)
        if np.any(counted):
            record.min_terrain_clearance = min(record.min_terrain_clearance, float(clearance[counted].min()))
        self._transitions(KIND_TERRAIN, (counted & (clearance < limits.terrain))[:, None], clearance[:, None],
                          limits.terrain, positions, other_is_index=False)
        hit = (clearance < 0.0) & (counted | (clearance < -self.goal_tolerance))
        if len(scenario.static_obstacles):
            static = safety.static_clearance(scenario, positions)
            record.min_obstacle_clearance = min(record.min_obstacle_clearance, float(static.min()))
            self._transitions(KIND_OBSTACLE, static < limits.obstacle, static, limits.obstacle, positions)
            hit |= np.any(static < 0.0, axis=1)
        if len(scenario.dynamic_obstacles):
            dynamic = safety.dynamic_clearance(scenario, positions, self.time)
            record.min_obstacle_clearance = min(record.min_obstacle_clearance, float(dynamic.min()))
            self._transitions(KIND_DYNAMIC_OBSTACLE, dynamic < limits.obstacle, dynamic, limits.obstacle,
                              positions)
        if len(positions) > 1:
            gaps = safety.uav_separations(positions)
            record.min_uav_separation = min(record.min_uav_separation, float(gaps.min()))
            upper = np.triu(np.ones_like(gaps, dtype=bool), k=1)
            self._transitions(KIND_UAV, upper & (gaps < limits.uav), gaps, limits.uav, positions)

        active = (self.modes != MODE_ARRIVED) & (self.modes != MODE_COLLIDED)
        collided = active & hit
        self.modes[collided] = MODE_COLLIDED
        self._park(collided, positions)

    def _transitions(self, kind: int, violating: NDArray[np.bool_], distance: NDArray, threshold: float,
                     positions: NDArray, *, other_is_index: bool = True) -> None:
        """Emit one event per (UAV, other) pair that newly violates; (n, k) boolean matrices."""
        previous = self._inside.get(kind)
        if previous is None or previous.shape != violating.shape:
            previous = np.zeros_like(violating)
        for index, other in np.argwhere(violating & ~previous):
            self.safety.events.append(SafetyEvent(
                self.time, kind, int(index), int(other) if other_is_index else -1,
                float(distance[index, other]), threshold, positions[index].copy()))
        self._inside[kind] = violating
