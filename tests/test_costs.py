"""Cost terms (Eqs. 4-7), constraints (Eqs. 8-11), timing and the vectorization contract on hand-built paths."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from swarm_planner.mission import (
    MissionContext,
    PathBundle,
    TimedPath,
    climb_angles,
    constraint_violations,
    evaluate_paths,
    sample_times,
    turn_angles,
    waypoint_times,
)
from swarm_planner.mission.costs import certified_distance, near_pairs, uav_separation
from swarm_planner.mission.timing import sample_legs
from world_sim.obstacles import DynamicObstacles, StaticObstacles
from world_sim.scenario import ConstraintLimits, CostParameters, SafetyDistances, load_scenario
from world_sim.terrain import GaussianTerrain
from world_sim.timed_path import max_departure_delay

CONFIG = Path(__file__).resolve().parents[1] / "config"
FLAT = GaussianTerrain(np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)))
SAFETY = SafetyDistances(obstacle=50.0, uav=100.0, terrain=20.0, takeoff_radius=200.0)
COST = CostParameters(terrain_q=1000.0, terrain_penalty=50.0, collision_penalty=10.0, constraint_penalty=7.0,
                      samples_per_leg=21, length_unit=1000.0)
LIMITS = ConstraintLimits(leg_length_min=100.0, leg_length_max=5000.0, max_turn_angle=math.radians(60),
                          max_climb_angle=math.radians(25), max_altitude=3000.0)
SPEED = 50.0


def context(**changes) -> MissionContext:
    base = MissionContext(FLAT, StaticObstacles.empty(), DynamicObstacles.empty(), SAFETY, COST, LIMITS, SPEED)
    return dataclasses.replace(base, **changes)


def cost_of(path, **changes):
    return evaluate_paths(np.asarray(path, dtype=float)[None], context(**changes)).path(0)


LEVEL = [[0.0, 0.0, 500.0], [1000.0, 0.0, 500.0], [3000.0, 0.0, 500.0]]


def test_straight_level_path_over_flat_ground():
    cost = cost_of(LEVEL)
    assert cost.length == pytest.approx(3000.0)
    assert cost.f_le == pytest.approx(3.0)  # km, the scenario's length unit
    assert cost.f_tr == pytest.approx(1000.0 / 500.0)  # Q / clearance
    assert cost.f_co == 0.0 and cost.constraint_penalty == 0.0
    assert cost.fitness == pytest.approx(5.0)
    assert cost.feasible and not cost.through_terrain
    assert cost.min_terrain_clearance == pytest.approx(500.0)
    assert cost.min_obstacle_clearance == math.inf and cost.min_uav_separation == math.inf


PEAK = GaussianTerrain([800.0], [[1500.0, 0.0]], [[300.0, 300.0]])


def test_path_through_a_peak_costs_epsilon():
    cost = cost_of(LEVEL, terrain=PEAK)
    assert cost.through_terrain and cost.f_tr == 50.0 and not cost.feasible
    assert cost.min_terrain_clearance == pytest.approx(500.0 - 800.0)


def test_path_closer_than_terrain_clearance_is_through_the_mountains():
    low = [[0.0, 0.0, 810.0], [1000.0, 0.0, 810.0], [3000.0, 0.0, 810.0]]
    assert cost_of(low, terrain=PEAK).through_terrain  # 10 m above the summit < 20 m
    high = [[0.0, 0.0, 900.0], [1000.0, 0.0, 900.0], [3000.0, 0.0, 900.0]]
    cost = cost_of(high, terrain=PEAK)
    assert not cost.through_terrain
    points = np.concatenate([np.linspace(LEVEL[0], LEVEL[1], 21), np.linspace(LEVEL[1], LEVEL[2], 21)])
    avg_r = np.mean(900.0 - PEAK.height(points[:, 0], points[:, 1]))  # Eq. (6) by hand
    assert cost.f_tr == pytest.approx(1000.0 / avg_r)
    assert cost.min_terrain_clearance == pytest.approx(100.0, abs=0.5)


def test_takeoff_zone_tolerates_the_ground_but_not_a_slow_climb():
    assert not cost_of([[0.0, 0.0, -0.5], [1000.0, 0.0, 400.0], [2000.0, 0.0, 400.0]]).through_terrain
    assert cost_of([[0.0, 0.0, -5.0], [1000.0, 0.0, 400.0], [2000.0, 0.0, 400.0]]).through_terrain
    # 250 m from the start (outside the 200 m zone) the climb is only 10 m high: < 20 m clearance
    assert cost_of([[0.0, 0.0, 0.0], [1000.0, 0.0, 40.0], [2000.0, 0.0, 40.0]]).through_terrain


def test_terrain_cost_is_capped_at_epsilon():
    skim = [[0.0, 0.0, 1.0], [1000.0, 0.0, 1.0], [3000.0, 0.0, 1.0]]
    cost = cost_of(skim, safety=dataclasses.replace(SAFETY, terrain=0.0))
    assert not cost.through_terrain and cost.f_tr == pytest.approx(50.0)  # Q / 1 m = 1000, capped


def timed(path, start_time: float = 0.0) -> TimedPath:
    return TimedPath.from_waypoints(path, SPEED, start_time)


CROSSING = timed([[0.0, -1000.0, 500.0], [0.0, 1000.0, 500.0]])  # at the origin at t = 20 s


def test_uavs_at_the_same_point_at_the_same_time_violate_d_safe():
    cost = cost_of([[-1000.0, 0.0, 500.0], [1000.0, 0.0, 500.0]], others=(CROSSING,))
    assert cost.uav_violations == 1 and cost.f_co == 10.0 and not cost.feasible
    assert cost.min_uav_separation == pytest.approx(0.0, abs=1e-9)


def test_uavs_at_the_same_point_at_different_times_do_not():
    cost = cost_of([[-3000.0, 0.0, 500.0], [1000.0, 0.0, 500.0]], others=(CROSSING,))  # origin at t = 60 s
    assert cost.uav_violations == 0 and cost.f_co == 0.0 and cost.feasible
    assert cost.min_uav_separation > SAFETY.uav


def test_departure_time_offset_shifts_the_check():
    path = [[-1000.0, 0.0, 500.0], [1000.0, 0.0, 500.0]]
    assert cost_of(path, others=(CROSSING,), start_time=30.0).uav_violations == 0


def test_uav_parked_at_its_goal_is_an_obstacle_for_the_other():
    # the higher-priority UAV has arrived at the origin (t = 20 s) and stays there
    short = timed([[0.0, -1000.0, 500.0], [0.0, 0.0, 500.0]])
    assert cost_of([[-3000.0, 0.0, 500.0], [1000.0, 0.0, 500.0]], others=(short,)).uav_violations == 1
    # this UAV arrives at (500, 0) at t = 10 s; the higher-priority one passes there at t = 50 s
    passing = timed([[-2000.0, 0.0, 500.0], [2000.0, 0.0, 500.0]])
    cost = cost_of([[500.0, -500.0, 500.0], [500.0, 0.0, 500.0]], others=(passing,))
    assert cost.uav_violations == 1 and cost.min_uav_separation == pytest.approx(0.0, abs=1e-9)


def moving(velocity, **maneuver) -> DynamicObstacles:
    return DynamicObstacles([[0.0, -2000.0]], [velocity], [100.0], [0.0], **maneuver)


EAST = [[-1000.0, 0.0, 500.0], [1000.0, 0.0, 500.0]]  # at the origin at t = 20 s


def test_dynamic_obstacle_at_the_uavs_time():
    assert cost_of(EAST, dynamic_obstacles=moving([0.0, 100.0])).dynamic_violations == 1  # at (0, 0), t = 20 s
    far = cost_of(EAST, dynamic_obstacles=moving([0.0, 50.0]))  # at (0, -1000) then
    assert far.dynamic_violations == 0
    # closest approach at t = 30 s, certified with the relative step between samples (100, -100) m
    closest, step = math.hypot(500.0, 500.0) - 100.0, math.hypot(100.0, 100.0)
    assert far.min_obstacle_clearance == pytest.approx(math.sqrt(closest**2 - (step / 2) ** 2), abs=1.0)
    assert cost_of(EAST, dynamic_obstacles=moving([0.0, 100.0]), start_time=10.0).dynamic_violations == 0


def test_dynamic_truth_follows_the_maneuver_the_prediction_does_not():
    turning = moving([0.0, 50.0], maneuver_times=[0.0], maneuver_velocities=[[0.0, 100.0]])
    assert cost_of(EAST, dynamic_obstacles=turning).dynamic_violations == 0
    assert cost_of(EAST, dynamic_obstacles=turning, dynamic_truth=True).dynamic_violations == 1


CYLINDER = StaticObstacles([[0.0, 0.0]], [100.0], [400.0])


# 21 samples on a 2 km leg are h = 100 m apart: a leg keeps d_safe = 50 m for sure when every sample
# is at least sqrt(50^2 + 50^2) = 70.7 m away
@pytest.mark.parametrize(
    ("y", "z", "violations"),
    [(0.0, 300.0, 1), (0.0, 440.0, 1), (0.0, 460.0, 1), (0.0, 480.0, 0), (130.0, 300.0, 1), (180.0, 300.0, 0)],
)
def test_static_obstacle_violations(y, z, violations):
    cost = cost_of([[-1000.0, y, z], [1000.0, y, z]], static_obstacles=CYLINDER)
    assert cost.static_violations == violations and cost.f_co == 10.0 * violations


def test_closest_approach_between_samples_is_caught():
    between = StaticObstacles([[50.0, 0.0]], [100.0], [400.0])  # centre between the samples at x = 0 and 100
    leg = [[-1000.0, 145.0, 300.0], [1000.0, 145.0, 300.0]]  # truly 45 m from the mantle at x = 50
    sampled = math.hypot(50.0, 145.0) - 100.0
    assert sampled > SAFETY.obstacle  # the samples alone would miss it
    cost = cost_of(leg, static_obstacles=between)
    assert cost.static_violations == 1
    assert cost.min_obstacle_clearance == pytest.approx(math.sqrt(sampled**2 - 50.0**2))
    assert cost.min_obstacle_clearance <= 45.0


def test_certified_distance():
    np.testing.assert_allclose(certified_distance(np.array([5.0, 3.0, 1.0, -2.0]), np.array(6.0)),
                               [4.0, 0.0, -2.0, -5.0])


def test_one_violation_per_leg_and_collision_centre():
    two_legs = [[-1000.0, 120.0, 300.0], [0.0, 120.0, 300.0], [1000.0, 120.0, 300.0]]
    assert cost_of(two_legs, static_obstacles=CYLINDER).static_violations == 2
    pair = StaticObstacles([[0.0, 0.0], [500.0, 0.0]], [100.0, 100.0], [400.0, 400.0])
    one_leg = [[-1000.0, 0.0, 300.0], [1000.0, 0.0, 300.0]]  # 21 samples inside the cylinders, 2 centres
    assert cost_of(one_leg, static_obstacles=pair).static_violations == 2
    # 100 m deep at the centre sample, minus half the 100 m sample spacing
    assert cost_of(one_leg, static_obstacles=CYLINDER).min_obstacle_clearance == pytest.approx(-150.0)


COMPLIANT = [[0.0, 0.0, 500.0], [1000.0, 0.0, 500.0], [1866.0, 500.0, 700.0], [3000.0, 500.0, 700.0]]


@pytest.mark.parametrize(
    ("path", "field", "excess"),
    [
        ([[0, 0, 500], [50, 0, 500], [1000, 0, 500]], "leg_length", 1 - 50 / 100),  # 50 m < l_min
        ([[0, 0, 500], [6000, 0, 500], [7000, 0, 500]], "leg_length", 6000 / 5000 - 1),  # 6 km > l_max
        ([[0, 0, 500], [1000, 0, 500], [1000, 1000, 500]], "turn_angle", 90 / 60 - 1),  # 90 deg > 60
        ([[0, 0, 500], [1000, 0, 1500], [2000, 0, 1500]], "climb_angle", 45 / 25 - 1),  # 45 deg climb > 25
        ([[0, 0, 1500], [1000, 0, 500], [2000, 0, 500]], "climb_angle", 45 / 25 - 1),  # 45 deg dive
        ([[0, 0, 2500], [4000, 0, 3100], [8000, 0, 2500]], "altitude", 3100 / 3000 - 1),  # 3100 m > A_max
    ],
)
def test_each_constraint_violated_alone(path, field, excess):
    path = np.asarray(path, dtype=float)[None]
    violations = constraint_violations(path, LIMITS)
    counts = {name: int(getattr(violations, name)[0]) for name in ("leg_length", "turn_angle", "climb_angle",
                                                                   "altitude")}
    assert counts == {name: int(name == field) for name in counts}
    assert violations.excess[0] == pytest.approx(excess)
    cost = evaluate_paths(path, context()).path(0)
    assert cost.constraint_violations == 1 and not cost.feasible
    assert cost.constraint_penalty == pytest.approx(7.0 * (1 + excess))  # per instance: P (1 + relative excess)


def test_compliant_path_has_no_violation():
    path = np.asarray(COMPLIANT)[None]
    violations = constraint_violations(path, LIMITS)
    assert violations.total[0] == 0 and violations.excess[0] == 0.0
    cost = cost_of(COMPLIANT)
    assert cost.constraint_penalty == 0.0 and cost.feasible


def test_turn_and_climb_angles_by_hand():
    path = np.array([[[0, 0, 0], [1000, 0, 1000], [1000, 1000, 1000], [0, 2000, 1000]]], dtype=float)
    np.testing.assert_allclose(turn_angles(path)[0], [math.pi / 2, math.pi / 4])
    np.testing.assert_allclose(climb_angles(path)[0], [math.pi / 4, 0.0, 0.0])
    vertical = np.array([[[0, 0, 0], [0, 0, 100], [100, 0, 100]]], dtype=float)
    assert turn_angles(vertical)[0, 0] == 0.0 and climb_angles(vertical)[0, 0] == pytest.approx(math.pi / 2)


def test_a_departure_delay_is_flown_at_the_delay_speed_from_the_start_until_it_is_made_up():
    path = np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0], [3000.0, 0.0, 0.0], [6000.0, 0.0, 0.0]])
    per_metre = 1.0 / 35.0 - 1.0 / 50.0  # s of delay a metre flown at 0.7 x 50 m/s absorbs
    np.testing.assert_allclose(waypoint_times(path, 50.0, 5.0, 20.0),
                               [5.0, 25.0 + 1000.0 * per_metre, 85.0, 145.0])  # made up on leg 1
    np.testing.assert_allclose(waypoint_times(np.stack([path, path]), 50.0, 0.0, np.array([0.0, 100.0]))[:, -1],
                               [120.0, 120.0 + 6000.0 * per_metre])  # per path, capped at the whole path flown slow
    assert max_departure_delay(path, 50.0) == pytest.approx(6000.0 * per_metre)
    assert np.array_equal(waypoint_times(path, 50.0, 5.0, 0.0), waypoint_times(path, 50.0, 5.0))


def test_time_parameterization():
    path = np.array([[0.0, 0.0, 0.0], [300.0, 400.0, 0.0], [300.0, 400.0, 1000.0]])
    np.testing.assert_allclose(waypoint_times(path, 50.0, 5.0), [5.0, 15.0, 35.0])
    times = sample_times(path, 3, 50.0, 5.0)
    np.testing.assert_allclose(times, [[5.0, 10.0, 15.0], [15.0, 25.0, 35.0]])
    track = TimedPath.from_waypoints(path, 50.0, 5.0)
    np.testing.assert_allclose(track.position_at([0.0, 10.0, 25.0, 99.0]),
                               [[0, 0, 0], [150, 200, 0], [300, 400, 500], [300, 400, 1000]])
    assert track.arrival_time == 35.0
    # distance to the part still to be flown: from t = 25 s on only the upper half of the climb
    bundle = PathBundle([track, TimedPath.from_waypoints(path[:2], 50.0, 5.0)])  # padded to 3 points
    np.testing.assert_allclose(bundle.distance_after([0, 0, 0, 1, 1, 1], [[300, 400, 0], [0, 0, 0], [300, 400, 0]] * 2,
                                                     [25, 0, 40] * 2), [500, 0, np.inf, np.inf, 0, np.inf])


def test_path_bundle_stacks_every_paths_positions_in_order():
    rng = np.random.default_rng(11)
    paths = [TimedPath.from_waypoints(rng.normal(0.0, 1000.0, (int(rng.integers(2, 9)), 3)), rng.uniform(20.0, 60.0),
                                      rng.uniform(-10.0, 10.0)) for _ in range(37)]  # 2 to 8 points each
    rows = np.sort(rng.integers(0, 37, 60))
    queries = rng.uniform(-50.0, 400.0, (60, 2, 9))
    stacked = np.moveaxis(PathBundle(paths).coordinates_of(rows, queries), 0, -1)
    assert stacked.shape == (60, 2, 9, 3)
    assert all(np.array_equal(stacked[m], paths[row].position_at(queries[m])) for m, row in enumerate(rows))
    assert PathBundle([]).coordinates_of(np.zeros(0, dtype=np.int64), np.zeros((0, 4))).shape == (3, 0, 4)


def test_vectorized_evaluation_equals_per_path_evaluation():
    scenario = load_scenario(CONFIG / "scenario2.yaml")
    rng = np.random.default_rng(7)
    others = [TimedPath.from_waypoints(np.stack([scenario.starts[i], scenario.goals[i]]), scenario.cruise_speed)
              for i in (1, 2)]
    ctx = MissionContext.from_scenario(scenario, others=others)
    n = 16
    inner = rng.uniform(scenario.flying_range[:, 0], scenario.flying_range[:, 1], size=(n, 4, 3))
    paths = np.concatenate([np.broadcast_to(scenario.starts[0], (n, 1, 3)), inner,
                            np.broadcast_to(scenario.goals[0], (n, 1, 3))], axis=1)
    paths[:3] = np.linspace(scenario.starts[0], scenario.goals[0], 6)  # a few feasible-ish rows
    paths[1, 1:-1, 2] += 2500.0
    batch = evaluate_paths(paths, ctx)
    assert batch.fitness.shape == (n,) and len(batch) == n
    for i in range(n):
        single = evaluate_paths(paths[i : i + 1], ctx).path(0)
        assert single == batch.path(i)
    assert len({float(f) for f in batch.fitness}) > 1


@pytest.mark.parametrize("seed", range(6))
def test_the_separation_broad_phase_loses_no_violation(seed: int) -> None:
    """Every (leg, other UAV) violation of the all-pairs check is found through near_pairs' pairs."""
    rng = np.random.default_rng(seed)
    def random_path(points: int) -> np.ndarray:
        start = rng.uniform(0, 8000, 3) * [1, 1, 0.2]
        return start + np.cumsum(rng.normal(0, 1500, (points, 3)) * [1, 1, 0.2], axis=0)
    others = PathBundle([TimedPath.from_waypoints(random_path(int(rng.integers(2, 6))), rng.uniform(30, 70),
                                                  rng.uniform(-50, 50)) for _ in range(25)])
    paths = np.stack([random_path(5) for _ in range(30)])
    samples, times = sample_legs(paths, 12), sample_times(paths, 12, 50.0, rng.uniform(-20, 20))
    count, closest = uav_separation(paths, samples, times, others, 600.0)
    rows, columns = np.repeat(np.arange(len(others)), len(paths)), np.tile(np.arange(len(paths)), len(others))
    relative = samples[columns].transpose(3, 0, 1, 2) - others.coordinates_of(rows, times[columns])
    separation = np.sqrt((relative**2).sum(axis=0))
    step = np.sqrt((np.diff(relative, axis=-1) ** 2).sum(axis=0)).max(axis=-1, keepdims=True)
    certified = np.maximum(certified_distance(separation, step), 0.0).reshape(len(others), len(paths), 4, 12)
    parked = others.distance_after(rows, paths[columns, -1], times[columns, -1, -1]).reshape(len(others), -1)
    expected = (certified < 600.0).any(axis=-1).sum(axis=(0, 2)) + (parked < 600.0).sum(axis=0)
    assert expected.sum() > 0 and np.array_equal(count, expected)
    near = np.minimum(certified.min(axis=(2, 3)), parked).min(axis=0)
    assert np.all(closest >= near) and np.array_equal(closest[near < 600.0], near[near < 600.0])
    kept_rows, _ = near_pairs(samples, times, others, 600.0)
    assert len(kept_rows) < len(rows) and np.all(np.diff(kept_rows) >= 0)  # pruned, sorted by other UAV
