"""How the running world advances: the plan in force at a stamp, the end of the run, when an obstacle
observation goes out, the lockstep speed cap and the free mode's steps per tick.

* lockstep: a step of ``control_period`` simulated seconds (``steps_per_control`` integration
  steps) when world_sim.lockstep.LockstepGate lets it; ``real_time_factor`` > 0 caps the speed:
  control instant t may go out at anchor_wall + (t - anchor_sim) / real_time_factor at the
  earliest (the anchor: the first step after the start or after a change of the factor), so a
  late step does not slow the ones after it. The world waits for that with a timer, never a sleep.
* free: each tick of ``tick_period`` wall seconds advances real_time_factor x tick_period simulated
  seconds, in whole integration steps (the remainder carries over to the next tick).

A plan is in force from the first control instant at or after its stamp in lockstep (the planner
stamps a replan with its effective time); in free mode the newest received one is.

Pure (no ROS): times are plain numbers (simulated s, wall s, stamps in integer ns).
"""

from __future__ import annotations

from world_sim.lockstep import pace_delay, steps_per_period


class Stepping:
    """The stepping decisions of one world (see the module docstring)."""

    def __init__(self, *, lockstep: bool, control_period: float, step_size: float, tick_period: float,
                 real_time_factor: float, end_time: float, observation_period: float) -> None:
        self.lockstep = lockstep
        self.control_period = control_period
        self.step_size = step_size
        self.steps_per_control = steps_per_period(control_period, step_size)
        self.tick_period = tick_period
        self.end_time = end_time
        self.observation_period = observation_period
        self.plans: list[tuple[int, int]] = []  # (plan_id, effective stamp ns) of every plan received
        self.next_observation = 0.0
        self._real_time_factor = real_time_factor
        self._anchor: tuple[float, float] | None = None  # (sim s, wall s) of the last speed change
        self._carry = 0.0

    @property
    def real_time_factor(self) -> float:
        return self._real_time_factor

    @real_time_factor.setter
    def real_time_factor(self, value: float) -> None:
        """A new speed (cap): the next step anchors it anew."""
        self._real_time_factor = value
        self._anchor = None

    def add_plan(self, plan_id: int, effective_ns: int) -> None:
        """A plan arrived, stamped ``effective_ns``."""
        self.plans.append((int(plan_id), int(effective_ns)))

    def plan_in_force(self, stamp_ns: int) -> int:
        """Id of the plan in force at ``stamp_ns`` (-1: none): lockstep, the newest one whose stamp
        (effective time) has come; free mode, the newest received."""
        return max((plan_id for plan_id, effective in self.plans if effective <= stamp_ns or not self.lockstep),
                   default=-1)

    def finished(self, sim_time: float, all_done: bool) -> bool:
        """Every UAV done, or the end time (> 0) reached."""
        return all_done or (self.end_time > 0 and sim_time >= self.end_time - 1e-9)

    def observation_due(self, sim_time: float) -> bool:
        """Whether the states of ``sim_time`` go out with an obstacle observation (every obstacle
        measurement period); if so, the next one is scheduled."""
        if sim_time < self.next_observation - 1e-9:
            return False
        self.next_observation = sim_time + self.observation_period
        return True

    def observe_now(self, sim_time: float) -> None:
        """The next states (a start-up heartbeat) carry an observation."""
        self.next_observation = sim_time

    def pace(self, next_time: float, sim_time: float, wall: float) -> float:
        """Lockstep: wall seconds to wait before the step from ``sim_time`` to ``next_time`` under the cap
        (0: step now); the first call after the start or a change of the factor anchors the cap."""
        if self._anchor is None:
            self._anchor = (sim_time, wall)
        return pace_delay(next_time, *self._anchor, wall, self._real_time_factor)

    def free_steps(self) -> int:
        """Free mode: the integration steps of one tick (the fraction left over carries to the next)."""
        self._carry += self._real_time_factor * self.tick_period / self.step_size
        steps = int(self._carry)
        self._carry -= steps
        return steps
