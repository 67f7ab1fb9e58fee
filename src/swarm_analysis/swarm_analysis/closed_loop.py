"""A formation flight in one process, in lockstep: the world's and the agents' cores without ROS.

:func:`fly_formation` runs world_sim.simulation.WorldSimulation (dynamics, disturbances, safety
monitor) and one uav_agent.agent_core.FormationAgent per UAV, and passes between them what the
nodes pass over their topics, in the lockstep order of the running system: at control instant
t_k every agent is given its own state and the states of t_k of the UAVs it listens to (graph
neighbours, and the leader for the reference ``leader``), with their modes; its command for t_k
is applied over [t_k, t_{k+1}). With ``safety_filter`` every agent also hears every UAV's state of
t_k (the /swarm/states the nodes' filters take) and filters its command as the node does
(uav_agent.safety_filter, the node's default settings). The agents' link emulation (delay τ, injected loss, jitter) is
theirs, seeded per agent as in the nodes (``seed``). What is left out is the transport: no
message is lost or late except by that emulation, which is what a lockstep run of the nodes
gives, too. The agents are separate objects as they are separate processes; looping over them is
the point of the harness (each computes its own command from what it has heard).

The run stops when every UAV is done (arrived or collided) or at ``duration`` simulated s. The
metrics are swarm_bringup.run_metrics' (slot, neighbour- and leader-relative formation errors,
separation, arrivals) on the states and formation statuses every ``status_period``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarm_bringup.run_metrics import TraceBuilder, formation_graph, run_metrics
from swarm_node.parameters import Parameter
from uav_agent.agent_core import FormationAgent, LinkSettings
from uav_agent.agent_parameters import PARAMETERS as AGENT
from uav_agent.formation_config import FormationConfig
from uav_agent.safety_filter import Hazards, SafetyFilter, SafetySettings
from world_sim.dynamics import FixedWingModel, FixedWingParams, make_model
from world_sim.lockstep import steps_per_period
from world_sim.scenario import Scenario
from world_sim.simulation import MODE_ARRIVED, MODE_COLLIDED, WorldSimulation
from world_sim.world_parameters import PARAMETERS as WORLD


def _default(parameters: Mapping[str, Parameter], name: str) -> Any:
    return parameters[name].default


@dataclass(frozen=True)
class FlightSettings:
    """World and timing settings: the node defaults (world_sim.world_parameters, uav_agent.agent_parameters)."""

    model: str = _default(WORLD, "dynamics_model")
    step_size: float = _default(WORLD, "step_size")  # s, integration step
    control_period: float = _default(WORLD, "control_period")  # s
    goal_tolerance: float = _default(WORLD, "goal_tolerance")  # m
    command_timeout: float = _default(WORLD, "command_timeout")  # s
    climb_rate: tuple[float, float] = (_default(WORLD, "climb_rate_min"), _default(WORLD, "climb_rate_max"))  # m/s
    status_period: float = _default(AGENT, "status_period")  # s between formation samples
    duration: float = np.inf  # s of simulated time at most
    settle_time: float = 0.0  # s, formation errors count from then on
    safety_filter: bool = False  # every agent filters its commands (fixed wing only)


def fly_formation(scenario: Scenario, config: FormationConfig, plan: Mapping[int, tuple[NDArray, NDArray]],
                  link: LinkSettings, *, seed: int = 0, disturbance_seed: int | None = None,
                  settings: FlightSettings = FlightSettings()) -> dict:
    """Fly ``plan`` ({uav id: (pose times (P,), waypoints (P, 3))}) in lockstep; run_metrics' summary."""
    world = flight_world(scenario, settings, disturbance_seed)
    ids = [int(i) for i in scenario.uav_ids]
    rows = {uav_id: scenario.index_of(uav_id) for uav_id in ids}
    order = [rows[uav_id] for uav_id in ids]
    agents = planned_agents(ids, config, plan, link, seed)
    if settings.safety_filter:
        enable_safety(agents, scenario, world.model, settings.control_period)
    trace = TraceBuilder(ids)
    steps = steps_per_period(settings.control_period, settings.step_size)
    accelerations = np.zeros((len(ids), 3))
    next_status = 0.0
    while True:
        now, positions, velocities, modes = world.time, world.positions, world.velocities, world.modes.copy()
        trace.add_states(now, ids, positions[order], modes[order])
        if world.all_done or now > settings.duration:
            break
        record = now >= next_status - 1e-9
        active = command_agents(agents, rows, now, positions, velocities, modes, accelerations,
                                trace if record else None)
        if record:
            next_status = now + settings.status_period
        world.set_commands(active, accelerations)
        world.advance(steps)
    summary = run_metrics(trace.build(), scenario, settings.settle_time, graph=formation_graph(config))
    summary["collisions"] = int(sum(summary.get("collided", {}).values()))
    summary["arrivals"] = int(sum(summary.get("goals_reached", {}).values()))
    return summary


def flight_world(scenario: Scenario, settings: FlightSettings, disturbance_seed: int | None) -> WorldSimulation:
    """The world core of a flight (a fixed wing gets the scenario's cruise speed and the climb rates)."""
    vehicle = FixedWingParams(climb_min=settings.climb_rate[0], climb_max=settings.climb_rate[1],
                              cruise_speed=scenario.cruise_speed) if settings.model == "fixed_wing" else None
    return WorldSimulation(scenario, make_model(settings.model, vehicle), step_size=settings.step_size,
                           goal_tolerance=settings.goal_tolerance, initial_speed=scenario.cruise_speed,
                           command_timeout=settings.command_timeout, disturbance_seed=disturbance_seed)


def enable_safety(agents: list[FormationAgent], scenario: Scenario, model: Any, period: float) -> None:
    """Every agent's safety filter as the node builds it (the world's vehicle, the node's default settings)."""
    if not isinstance(model, FixedWingModel):
        raise ValueError("safety_filter: the filter models the fixed wing")
    timeout = float(_default(AGENT, "safety_traffic_timeout"))
    for agent in agents:
        agent.enable_safety(SafetyFilter(Hazards.of(scenario, agent.uav_id), model, SafetySettings(), period,
                                         agent.uav_id), timeout)


def planned_agents(ids: list[int], config: FormationConfig, plan: Mapping[int, tuple[NDArray, NDArray]],
                   link: LinkSettings, seed: int) -> list[FormationAgent]:
    """One agent per UAV, each given the whole plan and its own path at t = 0 (ValueError if one rejects it)."""
    agents = [FormationAgent(uav_id, config, link, seed=seed) for uav_id in ids]
    for agent in agents:
        if not (agent.set_plan(0, dict(plan)) and agent.set_own_path(*plan[agent.uav_id], 0.0)):
            raise ValueError(f"plan rejected by the agent of UAV {agent.uav_id}")
    return agents


def command_agents(agents: list[FormationAgent], rows: Mapping[int, int], now: float, positions: NDArray,
                   velocities: NDArray, modes: NDArray, accelerations: NDArray,
                   trace: TraceBuilder | None) -> NDArray[np.bool_]:
    """One control instant: every flying agent hears the states of ``now`` and commands; the active rows.

    The states are the world's rows (``rows``: uav id -> row). ``accelerations`` is updated in place
    where an agent commands; its formation sample goes to ``trace`` when one is given (a status instant).
    """
    active = np.zeros(len(agents), dtype=bool)
    ids = np.array(list(rows), dtype=np.int64)
    order = [rows[uav_id] for uav_id in rows]
    for agent in agents:
        row = rows[agent.uav_id]
        if modes[row] in (MODE_ARRIVED, MODE_COLLIDED):  # the node sends no command either
            continue
        if agent.safety is not None:
            agent.on_swarm_states(now, ids, positions[order], velocities[order], modes[order])
        agent.on_own_state(now, positions[row], velocities[row])
        for sender in agent.input_ids:
            other = rows[sender]
            agent.on_neighbour_state(sender, now, positions[other], velocities[other], now, int(modes[other]))
        command = agent.command(now)
        if command is None:
            continue
        accelerations[row], active[row] = command.acceleration, True
        if trace is not None:
            trace.add_formation(now, command.formation_error, agent.uav_id, tuple(command.plan_deviation))
            if agent.safety is not None:  # the filter's counts, as the agent's formation status carries them
                trace.add_safety(agent.uav_id, agent.safety.commands, agent.safety.changes, agent.safety.fallbacks,
                                 agent.safety_peak_deviation, agent.last_fallback)
    return active
