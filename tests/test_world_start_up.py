"""The world's decisions without ROS: its start-up sequence (start_up), how it steps (stepping), the
command intake, its parameter table and rules, and the parts built from the parameter values."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import REPO

from swarm_node.parameters import defaults, parameter_error
from world_sim.command_intake import CommandIntake
from world_sim.lockstep import LockstepGate
from world_sim.start_up import Endpoints, Poll, StartUp, subscribers_reached
from world_sim.stepping import Stepping
from world_sim.world_parameters import PARAMETERS, cross_check
from world_sim.world_setup import WorldSetup

SECOND = 1_000_000_000


def start_up(**kwargs) -> StartUp:
    settings = {"wait_for_agents": True, "awaited": ["monitor", ""], "heartbeat_period": 0.2,
                "planning_heartbeat_period": 1.0} | kwargs
    return StartUp(**settings)


def topic(*nodes: str, compatible: int | None = None, matched: int | None = None) -> Endpoints:
    compatible = len(nodes) if compatible is None else compatible
    return Endpoints(frozenset(nodes), compatible, compatible if matched is None else matched)


# ---- start-up --------------------------------------------------------------------------------------

def test_the_clock_waits_for_the_plan_the_awaited_nodes_and_every_agent_then_republishes_t0_once():
    s = start_up()
    assert s.awaited == {"monitor"}  # empty names are no nodes
    assert s.awaited_now(0.0) == set()  # no plan yet: the graph is not even asked
    assert s.poll(0.0, all_commanded=True, reached=True) == Poll(republish=False, begin=False, started=False)
    s.on_plan()
    assert s.awaited_now(0.0) == {"monitor"}
    poll = s.poll(0.0, all_commanded=True, reached=False)
    assert not (poll.republish or poll.begin or poll.started)
    poll = s.poll(0.0, all_commanded=False, reached=True)  # reached: t = 0 once more, agents still missing
    assert poll.republish and not poll.begin and not poll.started and s.awaited_now(0.0) == set()
    poll = s.poll(0.0, all_commanded=False, reached=False)  # reach is no longer asked
    assert not (poll.republish or poll.started)
    poll = s.poll(0.0, all_commanded=True, reached=False)
    assert poll.begin and poll.started and not poll.republish and s.running
    poll = s.poll(0.0, all_commanded=True, reached=False)
    assert poll.started and not poll.begin  # begins once


def test_an_infeasible_first_plan_is_refused_unless_allowed_and_a_feasible_one_lifts_the_refusal():
    s = start_up(wait_for_agents=False)  # refusal holds the clock even when nobody is waited for
    assert s.on_plan(feasible=False) and s.refused and not s.plan_out
    assert s.poll(0.0, all_commanded=True, reached=True) == Poll(republish=False, begin=False, started=False)
    assert not s.on_plan(feasible=True) and not s.refused and s.poll(0.0, True, True).begin
    assert not s.on_plan(feasible=False) and not s.refused  # once the clock runs, plans are not judged here
    allowed = start_up(allow_infeasible=True)
    assert not allowed.on_plan(feasible=False) and allowed.plan_out and not allowed.refused


def test_the_late_awaited_subscriber_of_the_last_stop_is_reached_only_when_matched():
    """The start-up bug: the monitor was in the graph but its reader not yet matched, so the world
    started and the monitor missed t = 0. Announced is not enough: matched with every compatible."""
    s = start_up()
    s.on_plan()
    announced = topic("planner", "monitor", compatible=2, matched=1)
    assert not subscribers_reached(s.awaited_now(0.0), announced, [])
    poll = s.poll(0.0, all_commanded=True, reached=False)
    assert not poll.started
    matched = topic("planner", "monitor")
    assert subscribers_reached(s.awaited_now(0.0), matched, [])
    poll = s.poll(0.0, all_commanded=True, reached=True)
    assert poll.republish and poll.begin  # t = 0 once more, then the clock starts


def test_awaited_nodes_on_the_per_uav_topics_must_take_every_one_of_them():
    awaited = {"recorder", "monitor"}
    swarm = topic("monitor")
    assert subscribers_reached(awaited, swarm, [topic("recorder"), topic("recorder", "agent1")])
    assert not subscribers_reached(awaited, swarm, [topic("recorder"), topic("agent1")])  # one topic missing
    assert not subscribers_reached(awaited, swarm, [topic("recorder", compatible=1, matched=0)])
    assert not subscribers_reached(awaited, topic("monitor", compatible=1, matched=0), [topic("recorder")])
    assert subscribers_reached({"recorder"}, topic(), [topic("recorder")])  # nobody on /swarm/states: fine
    asked = []

    def per_uav():
        for index in range(5):
            asked.append(index)
            yield topic() if index == 1 else topic("recorder")

    assert not subscribers_reached({"recorder"}, topic(), per_uav()) and asked == [0, 1]  # stops at the first
    assert subscribers_reached({"monitor"}, swarm, iter(()))
    assert subscribers_reached({"monitor"}, swarm, per_uav()) and asked == [0, 1]  # per-UAV topics not asked


def test_no_wait_a_resumed_run_and_no_awaited_nodes_start_without_asking_the_graph():
    s = start_up(wait_for_agents=False)
    assert s.awaited_now(0.0) == set()
    assert s.poll(0.0, all_commanded=False, reached=False) == Poll(republish=False, begin=True, started=True)
    resumed = start_up()
    resumed.on_plan()
    assert resumed.awaited_now(12.5) == set()
    assert resumed.poll(12.5, all_commanded=False, reached=False).begin
    nobody = start_up(awaited=[""])
    nobody.on_plan()
    assert nobody.awaited_now(0.0) == set()
    assert nobody.poll(0.0, all_commanded=False, reached=False) == Poll(republish=False, begin=False, started=False)
    no_republish = Poll(republish=False, begin=True, started=True)
    assert nobody.poll(0.0, all_commanded=True, reached=False) == no_republish


def test_heartbeats_slow_while_planning_at_once_on_the_first_plan_then_every_heartbeat_period():
    s = start_up()
    assert s.heartbeat_due(100.0)  # the first one at once
    assert not s.heartbeat_due(100.5)
    assert s.heartbeat_due(101.0)  # planning_heartbeat_period
    s.on_plan()
    assert s.heartbeat_due(101.1)  # the agents can answer now
    assert not s.heartbeat_due(101.2)
    assert s.heartbeat_due(101.3)
    s.on_plan()  # a later plan changes nothing
    assert not s.heartbeat_due(101.4) and s.heartbeat_due(101.5)


# ---- stepping --------------------------------------------------------------------------------------

def stepping(**kwargs) -> Stepping:
    settings = {"lockstep": True, "control_period": 0.1, "step_size": 0.05, "tick_period": 0.02,
                "real_time_factor": 2.0, "end_time": 0.0, "observation_period": 0.5} | kwargs
    return Stepping(**settings)


def test_a_plan_is_in_force_from_its_stamp_in_lockstep_and_at_once_in_free_mode():
    for lockstep, at_1s in ((True, 0), (False, 1)):
        s = stepping(lockstep=lockstep)
        assert s.plan_in_force(0) == -1
        s.add_plan(0, 0)
        s.add_plan(1, 5 * SECOND)  # a replan, effective at 5 s
        assert s.plan_in_force(SECOND) == at_1s
        assert s.plan_in_force(5 * SECOND) == 1


def test_the_run_ends_when_every_uav_is_done_or_at_the_end_time():
    assert not stepping().finished(1e6, all_done=False)  # no end time
    assert stepping().finished(0.0, all_done=True)
    assert not stepping(end_time=40.0).finished(39.9, all_done=False)
    assert stepping(end_time=40.0).finished(40.0 - 1e-12, all_done=False)


def test_observations_every_measurement_period_and_with_every_start_up_heartbeat():
    s = stepping()
    assert [s.observation_due(round(0.1 * k, 10)) for k in range(12)] == [k % 5 == 0 for k in range(12)]
    s.observe_now(0.0)
    assert s.observation_due(0.0) and not s.observation_due(0.1)


def test_the_speed_cap_anchors_at_the_first_step_and_again_after_a_change():
    s = stepping(real_time_factor=2.0)
    assert s.steps_per_control == 2
    assert s.pace(0.1, 0.0, wall=100.0) == pytest.approx(0.05)  # anchored at (0 s, wall 100)
    assert s.pace(0.2, 0.1, wall=100.03) == pytest.approx(0.07)  # due at 100.1: a late step does not drift
    assert s.pace(0.2, 0.1, wall=100.2) == 0.0
    s.real_time_factor = 0.5
    assert s.real_time_factor == 0.5
    assert s.pace(0.3, 0.2, wall=200.0) == pytest.approx(0.2)  # anchored anew at (0.2 s, wall 200)
    s.real_time_factor = 0.0
    assert s.pace(0.4, 0.3, wall=200.0) == 0.0  # no cap
    with pytest.raises(ValueError, match="whole multiple"):
        stepping(control_period=0.12)


def test_free_mode_steps_carry_the_fraction_to_the_next_tick():
    s = stepping(lockstep=False, real_time_factor=1.25)  # half a step per tick
    assert [s.free_steps() for _ in range(4)] == [0, 1, 0, 1]
    fast = stepping(lockstep=False, real_time_factor=10.0)
    assert [fast.free_steps() for _ in range(3)] == [4, 4, 4]


# ---- command intake --------------------------------------------------------------------------------

def test_lockstep_commands_are_held_for_the_step_and_bad_ones_dropped_counted_and_warned_about_sparingly():
    intake = CommandIntake([3, 4, 5], lockstep=True)
    assert intake.batch(0, [3, 4], [(1.0, 0.0, 0.0)], current_ns=0, wall=0.0) is None
    assert intake.malformed_batches == 1
    taken = intake.batch(0, [3, 42, 5], [(0.0, 0.0, 2.0), (1.0, 1.0, 1.0), (np.nan, 0.0, 0.0)], current_ns=0, wall=0.1)
    assert [index for index, _ in taken] == [0] and taken[0][1].tolist() == [0.0, 0.0, 2.0]
    assert intake.unknown_commands == 1 and intake.non_finite_commands == 1
    assert intake.take(1, SECOND, (0.0, 0.0, 0.0), current_ns=0, wall=0.2) is None  # from the future
    assert intake.future_commands == 1
    assert intake.pop_warnings() == [
        "dropped a swarm command with 2 ids and 1 accelerations (1 so far)",
        "dropped a command for unknown UAV 42 (1 so far)", "dropped non-finite command for UAV 5",
        "dropped a command for UAV 4 stamped ahead of the world (1 so far)"]
    assert intake.batch(0, [42], [(0.0, 0.0, 0.0)], current_ns=0, wall=4.0) == []
    assert intake.pop_warnings() == [] and intake.unknown_commands == 2  # counted, not warned within 5 s
    intake.batch(0, [42], [(0.0, 0.0, 0.0)], current_ns=0, wall=5.1)
    assert intake.pop_warnings() == ["dropped a command for unknown UAV 42 (3 so far)"]
    assert not intake.all_commanded
    intake.take(1, 0, (0.5, 0.0, 0.0), current_ns=0, wall=6.0)
    intake.take(2, 0, (0.0, 0.5, 0.0), current_ns=0, wall=6.0)
    assert intake.all_commanded
    received, commands = intake.pop_received()
    assert received.tolist() == [True, True, True] and commands[1].tolist() == [0.5, 0.0, 0.0]
    assert not intake.received.any() and received.any()  # the next step starts empty


def test_free_mode_commands_apply_at_once_whatever_their_stamp():
    intake = CommandIntake([0, 1], lockstep=False)
    command = intake.take(0, 10 * SECOND, (1.0, 2.0, 3.0), current_ns=0, wall=0.0)
    assert command.tolist() == [1.0, 2.0, 3.0] and not intake.received.any() and intake.commanded == {0}


# ---- the lockstep gate's warnings ------------------------------------------------------------------

def test_the_gate_reports_silent_agents_and_a_given_up_replan_once():
    gate = LockstepGate(2, agent_timeout=1.0, planner_timeout=5.0, plan_timeout=2.0)
    gate.begin(0, wall=0.0, observation=False)
    assert gate.notices([7, 8], 0.0) == []
    gate.blockers(SECOND, np.ones(2, bool), wall=1.5)
    gate.gave_up_on_plan = True
    assert gate.notices([7, 8], 12.34) == [
        "t=12.3 s: agents of UAVs [7, 8] silent for 1 s: not waiting for them",
        "t=12.3 s: the announced replan did not come within 2 s: flying on"]
    assert not gate.gave_up_on_plan


# ---- parameters and the parts built from them ------------------------------------------------------

def test_the_parameter_table_holds_the_old_defaults_and_ranges():
    values = defaults(PARAMETERS)
    assert values["real_time_factor"] == 1.0 and values["control_period"] == 0.1 and values["step_size"] == 0.05
    assert cross_check(values) is None
    assert "free stepping" in cross_check(values | {"stepping": "free", "real_time_factor": 0.0})
    assert cross_check(values | {"real_time_factor": 0.0}) is None  # no cap, in lockstep
    assert "whole multiple of step_size" in cross_check(values | {"control_period": 0.12})
    for name, bad in [("step_size", 0.0), ("real_time_factor", -1.0), ("dynamics_model", "jet"),
                      ("stepping", "fast"), ("disturbance_seed", -2), ("odometry_period", -0.1),
                      ("climb_rate_min", 1.0), ("end_time", float("inf")), ("agent_timeout", 0.0)]:
        error = parameter_error(PARAMETERS[name], bad)
        assert error is not None and name in error, (name, error)
    assert parameter_error(PARAMETERS["odometry_period"], 0.0) is None
    assert parameter_error(PARAMETERS["disturbance_seed"], -1) is None
    mutable = {name for name, spec in PARAMETERS.items() if not spec.read_only}
    assert mutable == {"real_time_factor", "wait_for_agents", "agent_timeout", "planner_timeout", "plan_timeout"}


def test_the_world_is_built_from_the_parameter_values_and_takes_changes(tmp_path):
    values = defaults(PARAMETERS) | {"scenario": str(REPO / "config" / "scenario1.yaml"),
                                     "start_after_subscribers": ["swarm_monitor"], "real_time_factor": 0.0}
    world = WorldSetup.build(values)
    assert world.lockstep and not world.resumed and world.ids == list(range(9)) and world.sim.step_size == 0.05
    assert world.start_up.awaited == {"swarm_monitor"} and world.gate.n_uavs == 9 and world.intake.lockstep
    assert world.description("fixed_wing") == (
        "world_sim: scenario scenario1 (9 UAVs), model fixed_wing, step 0.05 s, lockstep stepping, "
        "control period 0.1 s, as fast as the nodes allow")
    world.apply({"real_time_factor": 3.0, "wait_for_agents": False, "agent_timeout": 4.0, "plan_timeout": 9.0,
                 "scenario": "ignored"})
    assert world.stepping.real_time_factor == 3.0 and not world.start_up.wait_for_agents
    assert world.gate.agent_timeout == 4.0 and world.gate.plan_timeout == 9.0
    assert "real-time factor at most 3" in world.description("fixed_wing")

    checkpoint = tmp_path / "world.npz"
    world.sim.advance(4)
    world.sim.save_checkpoint(checkpoint)
    free = WorldSetup.build(values | {"stepping": "free", "real_time_factor": 2.0, "initial_speed": 30.0,
                                      "dynamics_model": "double_integrator", "disturbance_seed": 5,
                                      "checkpoint": str(checkpoint)})
    assert free.resumed and free.sim.time == pytest.approx(0.2) and not free.lockstep and not free.intake.lockstep
    assert free.description("double_integrator").endswith("free stepping, tick 0.02 s wall, real-time factor 2")
