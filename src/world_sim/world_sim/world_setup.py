"""The world's pure parts built from its parameter values (world_parameters.PARAMETERS, validated).

Pure (no ROS): the node declares the parameters, passes their values here and wires the parts.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from world_sim.command_intake import CommandIntake
from world_sim.dynamics import FixedWingParams, make_model
from world_sim.lockstep import LockstepGate
from world_sim.scenario import Scenario, load_scenario
from world_sim.simulation import WorldSimulation
from world_sim.start_up import StartUp
from world_sim.stepping import Stepping


@dataclass
class WorldSetup:
    """The scenario, the simulation and the decision classes of one world."""

    scenario: Scenario
    ids: list[int]
    lockstep: bool
    sim: WorldSimulation
    stepping: Stepping
    start_up: StartUp
    gate: LockstepGate
    intake: CommandIntake
    resumed: bool  # the simulation was restored from ``checkpoint``

    @classmethod
    def build(cls, p: Mapping[str, Any]) -> WorldSetup:
        """Load the scenario, build the simulation (resumed from ``checkpoint`` when that file exists)
        and the decision classes, from the parameter values ``p``."""
        scenario = load_scenario(p["scenario"])
        vehicle = None
        if p["dynamics_model"] == "fixed_wing":
            vehicle = FixedWingParams(climb_min=float(p["climb_rate_min"]), climb_max=float(p["climb_rate_max"]),
                                      cruise_speed=scenario.cruise_speed)
        initial_speed = p["initial_speed"]
        sim = WorldSimulation(
            scenario, make_model(p["dynamics_model"], vehicle), step_size=float(p["step_size"]),
            goal_tolerance=float(p["goal_tolerance"]),
            initial_speed=scenario.cruise_speed if initial_speed < 0 else initial_speed,
            command_timeout=float(p["command_timeout"]),
            disturbance_seed=None if p["disturbance_seed"] == -1 else p["disturbance_seed"])
        resumed = bool(p["checkpoint"]) and Path(p["checkpoint"]).exists()
        if resumed:
            sim.load_checkpoint(p["checkpoint"])
        ids = [int(uav_id) for uav_id in scenario.uav_ids]
        lockstep = p["stepping"] == "lockstep"
        return cls(
            scenario=scenario, ids=ids, lockstep=lockstep, sim=sim, resumed=resumed,
            stepping=Stepping(lockstep=lockstep, control_period=float(p["control_period"]), step_size=sim.step_size,
                              tick_period=float(p["tick_period"]), real_time_factor=float(p["real_time_factor"]),
                              end_time=float(p["end_time"]), observation_period=scenario.obstacle_measurement_period),
            start_up=StartUp(wait_for_agents=bool(p["wait_for_agents"]), awaited=p["start_after_subscribers"],
                             heartbeat_period=float(p["heartbeat_period"]),
                             planning_heartbeat_period=float(p["planning_heartbeat_period"]),
                             allow_infeasible=bool(p["allow_infeasible"])),
            gate=LockstepGate(len(ids), agent_timeout=float(p["agent_timeout"]),
                              planner_timeout=float(p["planner_timeout"]), plan_timeout=float(p["plan_timeout"]),
                              wait_for_planner=bool(p["wait_for_planner"])),
            intake=CommandIntake(ids, lockstep=lockstep))

    def apply(self, changes: Mapping[str, Any]) -> None:
        """Parameter values accepted at run time (validated by the table): hand them to their owners."""
        for name, value in changes.items():
            if name == "real_time_factor":
                self.stepping.real_time_factor = float(value)
            elif name == "wait_for_agents":
                self.start_up.wait_for_agents = bool(value)
            elif name in ("agent_timeout", "planner_timeout", "plan_timeout"):
                setattr(self.gate, name, float(value))

    def description(self, model: str) -> str:
        """The start-up log line: scenario, model, step, stepping, period and speed."""
        rtf = self.stepping.real_time_factor
        speed = ("as fast as the nodes allow" if rtf == 0 else
                 f"real-time factor {'at most ' if self.lockstep else ''}{rtf:g}")
        period = (f"control period {self.stepping.control_period:g} s" if self.lockstep else
                  f"tick {self.stepping.tick_period:g} s wall")
        return (f"world_sim: scenario {self.scenario.name} ({self.scenario.n_uavs} UAVs), model {model}, "
                f"step {self.sim.step_size} s, {'lockstep' if self.lockstep else 'free'} stepping, {period}, {speed}")
