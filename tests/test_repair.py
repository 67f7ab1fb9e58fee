"""The infeasibility diagnosis and the repair phase after the priority pass (issue #24), on constructed cases."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from swarm_planner.mission import MissionContext, TimedPath, plan_swarm
from swarm_planner.mission.diagnosis import describe_infeasible, diagnose
from swarm_planner.mission.repair import terrain_seed
from world_sim.scenario import Scenario, parse_scenario

OPTIONS = {"inertia": "scaled", "beta_rule": "shortfall"}


def scenario(uavs: list[tuple[list[float], list[float]]], peaks: list[dict[str, Any]] | None = None) -> Scenario:
    """A flat (or ridged) 30 km x 30 km world in metres with the generator's safety and cost values."""
    return parse_scenario(document(uavs, peaks))


def document(uavs: list[tuple[list[float], list[float]]], peaks: list[dict[str, Any]] | None = None) -> dict:
    """The mapping of :func:`scenario`."""
    return ({
        "name": "constructed", "length_unit": "m",
        "flying_range": {"x": [-1000.0, 31000.0], "y": [-1000.0, 31000.0], "z": [0.0, 4000.0]},
        "terrain": {"peaks": peaks or [{"height": 10.0, "centre": [29000.0, 29000.0], "sigma": [500.0, 500.0]}]},
        "uavs": [{"id": k, "role": "leader" if k == 0 else "follower", "start": start, "goal": goal}
                 for k, (start, goal) in enumerate(uavs)],
        "safety": {"obstacle_distance": 300.0, "uav_distance": 500.0, "terrain_clearance": 50.0,
                   "takeoff_radius": 1000.0},
        "cost": {"length_unit": "km", "terrain_q": 1000.0, "terrain_penalty": 50.0, "collision_penalty": 10.0,
                 "constraint_penalty": 10.0,
                 "samples_per_leg": 20},
        "constraints": {"leg_length": [200.0, 30000.0], "max_turn_angle_deg": 60, "max_climb_angle_deg": 10,
                        "max_altitude": 3000.0},
        "mission": {"cruise_speed": 50.0},
    })


# UAV 1's goal lies on UAV 0's final approach, 1 km before UAV 0's goal at its altitude, and UAV 1 is parked
# there long before UAV 0 passes: planned first, UAV 0 flies in straight; UAV 1 cannot move its goal. Only
# UAV 0 giving way (PBS) repairs it.
GOAL_ON_THE_ROUTE = scenario([([0.0, 10000.0, 0.0], [20000.0, 10000.0, 400.0]),
                              ([18000.0, 13000.0, 0.0], [19000.0, 10000.0, 400.0])])
# A ridge 900 m high across the track of one UAV.
BEHIND_A_RIDGE = scenario([([0.0, 10000.0, 0.0], [24000.0, 10000.0, 1500.0])],
                          [{"height": 900.0, "centre": [12000.0, 10000.0], "sigma": [1200.0, 30000.0]}])
# Two UAVs crossing the centre at the same time.
CROSSING = scenario([([0.0, 12000.0, 0.0], [24000.0, 12000.0, 300.0]),
                     ([12000.0, 0.0, 0.0], [12000.0, 24000.0, 300.0])])


def test_the_fixed_order_conflict_is_diagnosed_and_repaired_by_the_higher_priority_uav_giving_way() -> None:
    fixed = plan_swarm(GOAL_ON_THE_ROUTE, seed=0, n_particles=20, max_iter=40, options=OPTIONS, repair_budget=0)
    leader, follower = fixed.uavs
    assert leader.feasible and not follower.feasible and fixed.repair is None
    separation = [v for v in follower.cost.violations if v.kind == "separation"]
    assert separation and {(v.other, v.leg) for v in separation} >= {(0, -1)}  # parked at its goal, UAV 0 passing
    assert all(0 < v.amount <= 500.0 for v in separation)
    assert "separation with UAV 0 at its goal after arrival" in separation[0].describe()
    lines = describe_infeasible([(uav.uav_id, uav.cost) for uav in fixed.uavs] * 6, limit=4)
    assert len(lines) == 5 and lines[0].startswith("UAV 1 infeasible: separation with UAV 0")
    assert lines[-1] == "... and 2 more infeasible UAVs"

    repaired = plan_swarm(GOAL_ON_THE_ROUTE, seed=0, n_particles=20, max_iter=40, options=OPTIONS)
    assert repaired.feasible and repaired.repair is not None
    assert repaired.repair.infeasible_before == (0, 1) and repaired.repair.infeasible_after == ()
    assert any(step.uav_id == 0 and step.kept and step.feasible for step in repaired.repair.steps)  # UAV 0 gave way
    assert 0 < repaired.repair.evaluations and repaired.uavs[0].nfev > leader.nfev  # counted


def test_a_uav_behind_a_ridge_is_diagnosed_on_the_right_leg_and_repaired() -> None:
    straight = [np.linspace(BEHIND_A_RIDGE.starts[0], BEHIND_A_RIDGE.goals[0], 5)]  # seeds the pass through it
    small = {"n_particles": 2, "max_iter": 1, "options": OPTIONS, "seed": 1, "initial_paths": straight}
    fixed = plan_swarm(BEHIND_A_RIDGE, **small, repair_budget=0)
    cost = fixed.uavs[0].cost
    assert not cost.feasible and cost.terrain_depth > 0
    terrain = [v for v in cost.violations if v.kind == "terrain"]
    assert terrain and terrain[0].amount == pytest.approx(cost.terrain_depth)
    legs = fixed.uavs[0].waypoints[:, 0]
    for violation in terrain:  # the leg named crosses the ridge (x = 12 km +- 3 sigma)
        assert legs[violation.leg] < 15600.0 and legs[violation.leg + 1] > 8400.0

    repaired = plan_swarm(BEHIND_A_RIDGE, **small, repair_budget=20.0)
    assert repaired.feasible and repaired.uavs[0].cost.violations == ()
    assert repaired.uavs[0].cost.min_terrain_clearance >= 50.0


def test_the_terrain_seed_rides_over_the_ridge_within_the_climb_limit() -> None:
    start, goal = BEHIND_A_RIDGE.starts[0], BEHIND_A_RIDGE.goals[0]
    path = terrain_seed(start, goal, 4, MissionContext.from_scenario(BEHIND_A_RIDGE))
    assert np.array_equal(path[0], start) and np.array_equal(path[-1], goal) and path.shape == (6, 3)
    assert diagnose(path, MissionContext.from_scenario(BEHIND_A_RIDGE)) == ()  # feasible as it is


def test_two_crossing_uavs_are_separated_by_the_repair() -> None:
    straight = [np.linspace(start, goal, 5) for start, goal in zip(CROSSING.starts, CROSSING.goals, strict=True)]
    small = {"n_particles": 2, "max_iter": 1, "options": OPTIONS, "seed": 0, "initial_paths": straight}
    fixed = plan_swarm(CROSSING, **small, repair_budget=0)
    assert [v.kind for v in fixed.uavs[1].cost.violations].count("separation") >= 1  # both at the centre at 240 s
    repaired = plan_swarm(CROSSING, **small, repair_budget=500.0)
    assert repaired.feasible and repaired.repair is not None and repaired.repair.infeasible_before
    first, second = (TimedPath(uav.waypoints, uav.times) for uav in repaired.uavs)
    t = np.linspace(0.0, max(first.arrival_time, second.arrival_time), 4001)
    assert np.linalg.norm(first.position_at(t) - second.position_at(t), axis=1).min() >= 500.0


def test_two_crossing_uavs_that_clear_the_terrain_are_separated_by_a_departure_delay_alone() -> None:
    climbed = []  # straight over the ground at 300 m, climbing out at 8.5 deg: infeasible by separation only
    for start, goal in zip(CROSSING.starts, CROSSING.goals, strict=True):
        path = start + np.array([0.0, 1 / 12, 0.5, 11 / 12, 1.0])[:, None] * (goal - start)
        path[1:, 2] = 300.0
        climbed.append(path)
    small = {"n_particles": 2, "max_iter": 1, "options": OPTIONS, "seed": 0, "initial_paths": climbed}
    fixed = plan_swarm(CROSSING, **small, repair_budget=0)
    assert {v.kind for v in fixed.uavs[1].cost.violations} == {"separation"}
    repaired = plan_swarm(CROSSING, **small, repair_budget=500.0)
    assert repaired.feasible and repaired.repair is not None
    assert [step.reason for step in repaired.repair.steps] == ["delay"]  # no optimizer run, no detour
    assert repaired.repair.evaluations < 10 and sorted(repaired.repair.departure_delays) == [0.0, 20.0]
    assert all(np.array_equal(a.waypoints, b.waypoints) for a, b in zip(fixed.uavs, repaired.uavs, strict=True))
    first, second = (TimedPath(uav.waypoints, uav.times) for uav in repaired.uavs)
    t = np.linspace(0.0, max(first.arrival_time, second.arrival_time), 4001)
    assert np.linalg.norm(first.position_at(t) - second.position_at(t), axis=1).min() >= 500.0
    for uav in repaired.uavs:  # flown, never waited: every leg at 0.7 x cruise or faster
        speeds = np.linalg.norm(np.diff(uav.waypoints, axis=0), axis=1) / np.diff(uav.times)
        assert speeds.min() >= 0.7 * 50.0 - 1e-9 and speeds.max() <= 50.0 + 1e-9


def test_k_is_raised_where_the_routes_need_more_legs_than_the_leg_length_limit_allows() -> None:
    from swarm_planner.mission.planning import waypoints_needed

    starts, goals = np.zeros((2, 3)), np.array([[24000.0, 0.0, 0.0], [9000.0, 0.0, 0.0]])
    assert waypoints_needed(starts, goals, 3, 30000.0) == 3  # 4 legs of 6 km: room enough
    assert waypoints_needed(starts, goals, 3, 5000.0) == 5  # 24 km / (0.8 x 5 km) = 6 legs
    limited = document([([0.0, 10000.0, 0.0], [23000.0, 10000.0, 400.0])])  # 23.0 km / 4 km: 6 legs
    limited["constraints"]["leg_length"] = [200.0, 5000.0]
    plan = plan_swarm(parse_scenario(limited), seed=0, n_particles=10, max_iter=20, options=OPTIONS)
    assert plan.n_waypoints == 5 and plan.uavs[0].waypoints.shape == (7, 3)  # K = 3 asked: 4 legs >= 5.75 km
    legs = np.linalg.norm(np.diff(plan.uavs[0].waypoints, axis=0), axis=1)
    assert plan.uavs[0].cost.leg_length_violations == int((legs > 5000.0).sum() + (legs < 200.0).sum())


def test_repair_is_deterministic_per_seed_and_changes_nothing_when_the_pass_is_feasible() -> None:
    runs = [plan_swarm(GOAL_ON_THE_ROUTE, seed=seed, n_particles=20, max_iter=40, options=OPTIONS) for seed in (0, 0)]
    assert np.array_equal(runs[0].waypoints, runs[1].waypoints) and runs[0].repair == runs[1].repair
    one = scenario([([0.0, 10000.0, 0.0], [20000.0, 10000.0, 400.0])])
    plans = [plan_swarm(one, seed=2, n_particles=10, max_iter=20, repair_budget=budget) for budget in (0.0, 5.0)]
    assert plans[0].feasible and plans[1].repair is None
    assert np.array_equal(plans[0].waypoints, plans[1].waypoints) and plans[0].uavs[0].cost == plans[1].uavs[0].cost


def test_the_diagnosis_names_constraints_by_leg_and_amount() -> None:
    context = MissionContext.from_scenario(CROSSING)
    start, goal = CROSSING.starts[0], CROSSING.goals[0]
    steep = np.array([start, [1000.0, 12000.0, 600.0], [12000.0, 12000.0, 600.0], [12000.0, 12150.0, 600.0], goal])
    found = {(v.kind, v.leg): v.amount for v in diagnose(steep, context)}
    assert found[("climb", 0)] == pytest.approx(np.degrees(np.arctan2(600.0, 1000.0)) - 10.0)
    assert found[("leg_length", 2)] == pytest.approx(50.0)  # 150 m against 200 m
    assert found[("turn", 2)] == pytest.approx(30.0)  # 90 deg at waypoint 2
    assert found[("turn", 3)] == pytest.approx(30.0 + np.degrees(np.arctan2(150.0, 12000.0)))  # 90.7 deg at 3
    assert ("terrain", 0) not in found  # inside the take-off zone and above ground
    other = TimedPath.from_waypoints(np.array([[12000.0, 0.0, 600.0], [12000.0, 24000.0, 600.0]]), 50.0)
    crossing = diagnose(steep, context.with_others([other], [7]))
    assert any(v.kind == "separation" and v.other == 7 and v.leg in (1, 2) for v in crossing)


def test_the_bag_report_reads_the_diagnosis_and_bags_recorded_before_it() -> None:
    from types import SimpleNamespace

    from swarm_analysis.report import plan_cost, plan_diagnosis

    new = SimpleNamespace(uav_id=3, feasible=False, violation_kinds=["climb", "separation"], violation_legs=[0, -1],
                          violation_amounts=[1.5, 120.0], violation_others=[-1, 4])
    old = SimpleNamespace(uav_id=5, feasible=False)  # a PathCost recorded before issue #24
    plans = [{"plan_id": 1, "algorithm": "fovppso", "costs": [plan_cost(new), plan_cost(old),
                                                               plan_cost(SimpleNamespace(uav_id=0, feasible=True))]}]
    assert plan_diagnosis(plans) == [{"plan_id": 1, "algorithm": "fovppso", "reason": "", "feasible_uavs": 1, "uavs": 3,
                                      "infeasible": {"3": [{"kind": "climb", "leg": 0, "amount": 1.5, "other": -1},
                                                           {"kind": "separation", "leg": -1, "amount": 120.0,
                                                            "other": 4}],
                                                     "5": []}}]
