"""The planner's replan policy and plan-job inputs, pure: start-up wait and takeover, threat checks,
lockstep departures and their announcement, free-mode leads, merged requests, skipped and failed jobs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from swarm_node.parameters import defaults
from swarm_planner.mission import TimedPath, plan_swarm
from swarm_planner.plan_jobs import (
    HeardState,
    PlanResult,
    kept_infeasible,
    merged_plan,
    replan_inputs,
    takeover_inputs,
    with_margin,
)
from swarm_planner.planner_parameters import PARAMETERS, options_error, parameter_error
from swarm_planner.replan_policy import MAX_REPLAN_LEAD, MIN_REPLAN_LEAD, Dispatch, ReplanPolicy, Request, Sync
from world_sim.obstacles import DynamicObstacles
from world_sim.scenario import load_scenario
from world_sim.uav_modes import MODE_ARRIVED, MODE_COLLIDED, MODE_FLYING

SCENARIO = load_scenario(Path(__file__).resolve().parents[1] / "config" / "scenario1.yaml")
IDS = [int(i) for i in SCENARIO.uav_ids]
STRAIGHT = plan_swarm(SCENARIO, method="straight")  # arrivals 541-649 s
OBSTACLE = DynamicObstacles.from_observation([[0.0, 0.0]], [[1.0, 0.0]], [50.0], 0.0)


class Threats:
    """A scripted threat test: answers (uav ids, violation time) and records its calls."""

    def __init__(self, answer=([], math.inf)):
        self.answer, self.calls = answer, []

    def __call__(self, plan, observed, now):
        self.calls.append(now)
        return self.answer


def _policy(threats=None, **params):
    values = defaults(PARAMETERS) | {"scenario": "s.yaml", "algorithm": "straight"} | params
    log = []
    policy = ReplanPolicy(SCENARIO, values, threats=threats, log=lambda level, text: log.append((level, text)))
    return policy, log


def _states(policy, stamp, wall=0.0, ids=IDS, modes=None, velocity=(0.0, 0.0, 0.0)):
    n = len(ids)
    positions = np.asarray(SCENARIO.starts)[[IDS.index(i) for i in ids]] if set(ids) <= set(IDS) else np.zeros((n, 3))
    return policy.state(stamp, wall, np.array(ids), positions, np.tile(velocity, (n, 1)),
                        np.full(n, MODE_FLYING) if modes is None else np.array(modes))


def _planned(policy, plan=STRAIGHT, wall=0.0):
    """Run the start-up to a finished first plan."""
    _states(policy, 0.0, wall)
    job = policy.next_job(wall).job
    assert job is not None and job.reason == "initial"
    return policy.finish(PlanResult(job, plan, 2.0))


def test_the_first_plan_waits_for_every_state_until_the_start_up_wait_ends():
    policy, _ = _policy()
    assert policy.states_needed and not policy.waiting_for_states
    assert policy.next_job(10.0) == Dispatch()  # nothing yet: states missing
    assert policy.waiting_for_states and policy.startup_deadline == 13.0
    assert policy.replan_request() == (False, "the initial plan is still being computed")
    _states(policy, 0.0, ids=IDS[:4])
    assert policy.next_job(12.9).job is None and policy.waiting_for_states  # still some missing
    job = policy.next_job(13.0).job  # the wait is over
    assert job is not None and not policy.waiting_for_states and policy.running
    assert (job.plan_id, job.reason, job.replanned, job.start_time, job.whole) == (0, "initial", tuple(IDS), 0.0, True)
    kwargs = job.kwargs
    assert kwargs["max_iter"] == PARAMETERS["max_iterations"].default and kwargs["attempts"] == 1
    assert kwargs["repair_budget"] == PARAMETERS["repair_budget"].default > 0
    assert kwargs["dynamic_obstacles"] is None and kwargs["initial_paths"] is None and kwargs["others"] == []
    assert kwargs["start_time"] == 0.0 and np.array_equal(kwargs["starts"], SCENARIO.starts)
    assert kwargs["scenario"].safety.uav == SCENARIO.safety.uav + 100.0 and kwargs["options"] is None
    assert job.stride == 5 and job.algorithm == "straight" and job.iterations == 150
    assert policy.next_job(14.0).job is None  # one job at a time


def test_all_states_heard_at_t0_start_the_first_plan_at_once_and_lockstep_then_drops_the_states():
    policy, _ = _policy(startup_state_wait=30.0)
    applied = _planned(policy)
    assert applied.plan is STRAIGHT and applied.plan_id == 0 and applied.sync is None
    assert policy.last_plan_wall == 2.0 and policy.published_plan_id == 0 and not policy.states_needed


def test_the_optimizer_options_of_the_algorithm_go_into_the_job():
    policy, _ = _policy(algorithm="fovppso", startup_state_wait=0.0, seed=7)
    job = policy.next_job(0.0).job
    assert job.kwargs["options"] == {"inertia": "scaled", "beta_rule": "shortfall"} and job.kwargs["seed"] == 7
    policy, _ = _policy(algorithm="pso", pso_options="w=0.5", startup_state_wait=0.0)
    assert policy.next_job(0.0).job.kwargs["options"] == {"w": 0.5}


def test_lockstep_threat_checks_run_on_observation_stamps_and_announce_the_departure():
    threats = Threats(([2, 5], 40.0))
    policy, log = _policy(threats)
    _planned(policy)
    assert policy.observation(0.0, OBSTACLE) == Sync(0.0, 0, None)  # the start-up heartbeat: nothing checked
    assert policy.observation(1.0, None) == Sync(1.0, 0, None) and threats.calls == []  # before the first period
    sync = policy.observation(2.0, None)  # the last observation stays
    assert threats.calls == [2.0] and sync == Sync(2.0, 0, (1, 12.0))  # t0 = t_r + replan_latency
    assert log == [("info", "t=2.0 s: moving obstacle threatens UAVs [2, 5] from t=40.0 s, replanning them")]
    job = policy.next_job(5.0).job
    assert (job.plan_id, job.reason, job.replanned, job.start_time, job.whole) == (1, "threat", (2, 5), 12.0, False)
    assert job.kwargs["dynamic_obstacles"] is OBSTACLE and job.kwargs["max_iter"] == 60
    assert job.kwargs["attempts"] == 1 and job.kwargs["seed"] == 1 and len(job.kwargs["others"]) == 7
    assert policy.observation(4.0, None) == Sync(4.0, 0, (1, 12.0)) and threats.calls == [2.0]  # pending: no check
    assert policy.observation(4.0, None).stamp == 4.0  # a repeated stamp is answered again
    replan = plan_swarm(**{**job.kwargs, "method": "straight"})
    applied = policy.finish(PlanResult(job, replan, 0.5))
    assert applied.plan_id == 1 and policy.pending is None and policy.published_plan_id == 1
    assert [u.uav_id for u in applied.plan.uavs] == IDS and applied.plan.start_time == 12.0
    assert applied.plan.uavs[2] is replan.uavs[0] and applied.plan.uavs[0] is STRAIGHT.uavs[0]
    assert policy.last_plan_wall == 2.0 and policy.threat_time == math.inf
    policy.observation(6.0, None)  # due, but within min_replan_interval of the last threat replan
    assert threats.calls == [2.0] and policy.pending is None
    assert policy.observation(22.0, None).pending == (2, 31.0) and threats.calls == [2.0, 22.0]  # half of 40 - 22


def test_a_close_threat_halves_the_lead_but_never_below_the_minimum():
    policy, _ = _policy(Threats(([1], 14.0)))
    _planned(policy)
    assert policy.observation(2.0, OBSTACLE).pending == (1, 8.0)  # half of 12 s
    policy, _ = _policy(Threats(([1], 4.0)))
    _planned(policy)
    assert policy.observation(2.0, OBSTACLE).pending == (1, 2.0 + MIN_REPLAN_LEAD)


def test_no_threat_check_without_an_observation_or_when_disabled():
    threats = Threats(([1], 40.0))
    policy, _ = _policy(threats)
    _planned(policy)
    policy.observation(2.0, None)
    policy.params["replan_on_threat"] = False  # a runtime set: read at each decision
    policy.observation(4.0, OBSTACLE)
    assert threats.calls == [] and policy.pending is None
    policy.params["replan_on_threat"] = True
    assert policy.observation(6.0, OBSTACLE).pending == (1, 16.0)


def test_a_threat_check_without_threat_announces_nothing():
    threats = Threats()
    policy, _ = _policy(threats)
    _planned(policy)
    assert policy.observation(2.0, OBSTACLE) == Sync(2.0, 0, None) and threats.calls == [2.0]
    assert policy.next_job(1.0).job is None


def test_the_default_threat_test_is_the_planned_paths_against_the_predicted_obstacle():
    policy, _ = _policy()
    _planned(policy)
    uav = STRAIGHT.uavs[3]
    middle = 0.5 * (uav.waypoints[1] + uav.waypoints[2])
    on_path = DynamicObstacles.from_observation([middle[:2]], [[0.0, 0.0]], [60.0], 2.0)
    sync = policy.observation(2.0, on_path)
    assert sync.pending is not None and 3 in policy.requests[-1].uav_ids


def test_a_service_request_in_lockstep_is_decided_at_the_next_observation():
    policy, _ = _policy()
    _planned(policy)
    assert policy.replan_request() == (True, "replan queued (next plan_id 1)")
    assert policy.next_job(0.0).job is None  # not before an observation
    assert policy.observation(0.5, None) == Sync(0.5, 0, (1, 10.5))
    job = policy.next_job(0.0).job
    assert job.reason == "service" and job.replanned == tuple(IDS) and job.kwargs["dynamic_obstacles"] is None


def test_a_replan_nobody_needs_is_skipped_and_its_announcement_withdrawn():
    policy, log = _policy(Threats(([1], 700.0)))
    _planned(policy)
    policy.next_threat_check = 600.0
    assert policy.observation(600.0, OBSTACLE).pending == (1, 610.0)  # UAV 1 arrives at 541 s
    dispatch = policy.next_job(0.0)
    assert dispatch.job is None and dispatch.sync == Sync(600.0, 0, None) and policy.taken is None
    assert log[-1] == ("info", "replan (threat) skipped: every UAV concerned is (almost) at its goal")
    assert policy.plan_id == 0  # no plan id used


def test_a_failed_plan_keeps_the_current_one_and_withdraws_the_announcement():
    policy, log = _policy(Threats(([4], 90.0)))
    _planned(policy)
    policy.observation(2.0, OBSTACLE)
    job = policy.next_job(0.0).job
    applied = policy.finish(PlanResult(job, None, 1.0, "RuntimeError('gone')"))
    assert applied.plan is None and applied.sync == Sync(2.0, 0, None) and policy.current_plan is STRAIGHT
    assert log[-1] == ("error", "planning (threat) failed: RuntimeError('gone')")
    assert policy.observation(22.0, None).pending == (1, 32.0)  # the next one announces the same id
    assert policy.next_job(0.0).job.plan_id == 2


def test_a_failed_first_plan_is_retried_on_request_after_a_new_start_up_wait():
    policy, _ = _policy(stepping="free")
    _states(policy, 0.0)
    job = policy.next_job(0.0).job
    assert policy.finish(PlanResult(job, None, 1.0, "x")).sync is None
    assert policy.replan_request() == (True, "replan queued (next plan_id 0)")
    job = policy.next_job(1.0).job
    assert job.reason == "service" and job.whole and job.start_time == 0.0


def test_free_stepping_checks_threats_on_the_state_stream_and_leads_by_the_measured_rate():
    threats = Threats(([3], 500.0))
    policy, log = _policy(threats, stepping="free")
    assert policy.next_threat_check == 0.0 and policy.observation(1.0, OBSTACLE) is None
    _planned(policy, wall=0.0)  # last_plan_wall 2 s
    assert policy.states_needed and threats.calls == []  # the first check came before the plan: nothing to check
    _states(policy, 1.0, wall=1.0)  # not due (next at 2 s)
    _states(policy, 10.0, wall=2.5)  # 10 simulated s in 2.5 wall s: rate 4
    assert policy.sim_rate == pytest.approx(4.0) and threats.calls == [10.0]
    job = policy.next_job(2.5).job
    lead = 4.0 * 2.0 * (1 / 9 * 60 / 150) * 1.5
    assert job.reason == "threat" and job.replanned == (3,)
    assert job.start_time == pytest.approx(10.0 + max(lead, MIN_REPLAN_LEAD))
    assert job.kwargs["dynamic_obstacles"] is OBSTACLE and policy.threat_time == 500.0
    _states(policy, 20.0, wall=3.0)  # a job is out: no check
    assert threats.calls == [10.0]
    assert policy.replan_request() == (True, "replan queued (next plan_id 2)")
    policy.finish(PlanResult(job, plan_swarm(**{**job.kwargs}), 0.3))
    assert log[0][0] == "info"
    job = policy.next_job(3.0).job
    assert job.reason == "service" and job.plan_id == 2 and set(job.replanned) == set(IDS)


def test_free_leads_are_capped_by_the_threat_and_the_maximum():
    policy, _ = _policy(stepping="free")
    _planned(policy)
    policy.sim_rate, policy.last_plan_wall = 1000.0, 10.0
    assert policy._replan_start(IDS) == MAX_REPLAN_LEAD
    policy.threat_time = 40.0
    assert policy._replan_start(IDS) == 20.0


def test_free_replans_need_a_recent_state_of_every_uav():
    policy, log = _policy(stepping="free", replan_on_threat=False)
    _planned(policy)
    policy.states.pop(IDS[-1])
    policy.replan_request()
    assert policy.next_job(0.0).job is None and policy.taken is None
    assert log[-1] == ("warn", "replan (service) skipped: no recent state of every UAV")
    _states(policy, 30.0, ids=IDS[1:])  # the leader's state is 30 s old
    policy.replan_request()
    assert policy.next_job(0.0).job is None


def test_requests_while_a_job_is_out_are_merged():
    policy, _ = _policy(stepping="free")
    policy.requests += [Request("threat", (3,)), Request("threat", (1, 3))]
    assert policy._merged() == Request("threat", None)  # the initial one asks for every UAV
    policy.requests = [Request("threat", (3, 6)), Request("service", (1, 3), 9.0, OBSTACLE)]
    assert policy._merged() == Request("service", (1, 3, 6), 9.0, OBSTACLE) and policy.requests == []


def test_dropped_state_rows_are_counted():
    policy, _ = _policy()
    positions = np.array([[0.0, 0.0, 1.0], [np.nan, 0.0, 0.0], [1.0, 1.0, 1.0]])
    assert policy.state(0.0, 0.0, np.array([0, 1, 42]), positions, np.zeros((3, 3)), np.zeros(3)) == 2
    assert set(policy.states) == {0} and policy.states[0].position.tolist() == [0.0, 0.0, 1.0]


def test_a_planner_restarted_mid_run_takes_over_every_uav_still_flying():
    policy, log = _policy(startup_state_wait=5.0)
    modes = [MODE_FLYING] * len(IDS)
    modes[1], modes[4] = MODE_ARRIVED, MODE_COLLIDED
    _states(policy, 200.0, modes=modes, velocity=(20.0, 0.0, 0.0))
    job = policy.next_job(0.0).job
    start = 200.0 + max(1.0 * 1.0 * (60 / 150) * 1.5, MIN_REPLAN_LEAD)
    assert job.reason == "takeover" and job.whole and job.plan_id == 0 and job.start_time == start
    assert job.replanned == tuple(i for i in IDS if i not in (1, 4)) and len(job.kwargs["others"]) == 2
    assert job.kwargs["max_iter"] == 60 and job.kwargs["attempts"] == 1
    assert np.allclose(job.kwargs["starts"][0], SCENARIO.starts[0] + [20.0 * (start - 200.0), 0.0, 0.0])
    assert log == [("info", f"UAVs already airborne: planning {list(job.replanned)} from their current states")]
    policy.finish(PlanResult(job, STRAIGHT, 4.0))
    assert policy.last_plan_wall == 4.0 and policy.current_plan is STRAIGHT


def test_a_takeover_with_inconsistent_states_plans_nothing():
    policy, log = _policy(startup_state_wait=0.0)
    _states(policy, 200.0, ids=IDS[:5])
    _states(policy, 100.0, ids=IDS[5:])
    dispatch = policy.next_job(0.0)
    assert dispatch.job is None and dispatch.sync is None and policy.taken is None and not policy.waiting_for_states
    assert log == [("warn", "restarted mid-run but the UAV states are inconsistent; not planning")]


def test_replan_inputs_start_where_the_plan_puts_the_uavs_and_avoid_the_others():
    planning = with_margin(SCENARIO, 10.0)
    assert planning.safety.obstacle == SCENARIO.safety.obstacle + 10.0 and planning.terrain is SCENARIO.terrain
    inputs = replan_inputs(STRAIGHT, [5, 2, 99], 100.0, SCENARIO, planning, MIN_REPLAN_LEAD)
    assert inputs.replanned == [5, 2] and inputs.scenario.uav_ids.tolist() == [5, 2]
    fifth = STRAIGHT.uavs[5]
    assert np.array_equal(inputs.starts[0], TimedPath(fifth.waypoints, fifth.times).position_at(100.0))
    assert np.array_equal(inputs.scenario.goals, SCENARIO.goals[[5, 2]]) and len(inputs.others) == 7
    assert np.array_equal(inputs.initial_paths[0][0], inputs.starts[0])
    assert np.array_equal(inputs.initial_paths[0][-1], SCENARIO.goals[5])
    assert replan_inputs(STRAIGHT, [1], 537.0, SCENARIO, planning, MIN_REPLAN_LEAD) is None


def test_takeover_inputs_park_the_uavs_that_are_done():
    states = [HeardState(10.0, np.array(start, dtype=float), np.array([1.0, 0.0, 0.0]), MODE_FLYING)
              for start in SCENARIO.starts]
    states[0] = HeardState(12.0, states[0].position, states[0].velocity, MODE_ARRIVED)
    inputs = takeover_inputs(states, 20.0, SCENARIO, SCENARIO)
    assert inputs.replanned == IDS[1:] and np.allclose(inputs.starts[0], SCENARIO.starts[1] + [8.0, 0.0, 0.0])
    assert np.array_equal(inputs.others[0].position_at(1e6), SCENARIO.goals[0])


def test_a_merged_plan_keeps_the_other_uavs_paths():
    policy, _ = _policy(startup_state_wait=0.0)
    job = policy.next_job(0.0).job
    replan = plan_swarm(SCENARIO, method="straight", n_waypoints=1)
    from dataclasses import replace

    result = PlanResult(replace(job, replanned=tuple(IDS[::-1])), replan, 3.0)
    merged = merged_plan(STRAIGHT, result)
    assert merged.uavs[0] is replan.uavs[-1] and merged.wall_time == 3.0 and merged.method == "straight"


def test_a_replanned_uav_whose_new_path_is_infeasible_keeps_its_previous_path():
    from dataclasses import replace

    policy, _ = _policy(startup_state_wait=0.0)
    job = policy.next_job(0.0).job
    replan = plan_swarm(SCENARIO, method="straight", n_waypoints=1)
    replan = replace(replan, uavs=tuple(replace(uav, cost=replace(uav.cost, feasible=k != 1))
                                        for k, uav in enumerate(replan.uavs)))
    result = PlanResult(replace(job, replanned=tuple(IDS)), replan, 3.0)
    assert kept_infeasible(result) == (IDS[1],)
    merged = merged_plan(STRAIGHT, result)
    assert merged.uavs[1] is STRAIGHT.uavs[1] and merged.uavs[0] is replan.uavs[0]


def test_the_parameter_table_checks_ranges_choices_and_optimizer_options():
    assert parameter_error("algorithm", "de") is None and "one of" in parameter_error("algorithm", "gradient")
    assert "cmaes_options" in parameter_error("cmaes_options", "popsize=1")
    assert parameter_error("n_particles", 1) == "parameter n_particles: must be an integer >= 2 (finite), got 1"
    assert "> 0" in parameter_error("replan_latency", 0.0) and parameter_error("replan_latency", 0.1) is None
    assert parameter_error("nope", 1) == "unknown parameter nope"
    assert options_error({"fovppso_options": "inertia=scaled,beta_rule=shortfall", "seed": 1}) is None
    assert options_error({"pso_options": "w"}) == "parameter pso_options: optimizer option 'w' must be key=value"
    read_only = {name for name, spec in PARAMETERS.items() if spec.read_only}
    assert read_only == {"scenario", "stepping", "safety_margin", "startup_state_wait"}
