"""Path encodings, prioritized swarm planning and the campaign CLI."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from swarm_analysis.campaign_table6 import improvement_percent, main, paired_wilcoxon, straight_line_bound
from swarm_planner.mission import (
    DEFAULT_WAYPOINTS,
    MissionContext,
    WaypointEncoding,
    evaluate_paths,
    plan_swarm,
)
from swarm_planner.mission.encoding import LineOffsetEncoding
from world_sim.scenario import load_scenario

CONFIG = Path(__file__).resolve().parents[1] / "config"
SCENARIO1 = load_scenario(CONFIG / "scenario1.yaml")
SCENARIO2 = load_scenario(CONFIG / "scenario2.yaml")


@pytest.mark.parametrize("encoding_class", [WaypointEncoding, LineOffsetEncoding])
def test_encoding_round_trip_and_bounds(encoding_class):
    coder = encoding_class(SCENARIO1.starts[0], SCENARIO1.goals[0], 4, SCENARIO1.flying_range)
    assert coder.dimension == 12 and coder.bounds.shape == (12, 2)
    rng = np.random.default_rng(0)
    x = rng.uniform(coder.bounds[:, 0], coder.bounds[:, 1], size=(5, 12))
    paths = coder.decode(x)
    assert paths.shape == (5, 6, 3)
    np.testing.assert_allclose(paths[:, 0], np.broadcast_to(SCENARIO1.starts[0], (5, 3)))
    np.testing.assert_allclose(paths[:, -1], np.broadcast_to(SCENARIO1.goals[0], (5, 3)))
    np.testing.assert_allclose(coder.encode(paths), x, atol=1e-12)
    corners = coder.decode(coder.bounds.T)  # every waypoint of the box corners lies in the flying range
    assert np.all(corners[:, 1:-1] >= SCENARIO1.flying_range[:, 0] - 1e-9)
    assert np.all(corners[:, 1:-1] <= SCENARIO1.flying_range[:, 1] + 1e-9)


def test_line_encoding_origin_is_the_straight_line():
    coder = LineOffsetEncoding(SCENARIO1.starts[3], SCENARIO1.goals[3], 5, SCENARIO1.flying_range)
    np.testing.assert_allclose(coder.decode(np.zeros((1, 15)))[0], coder.straight())


def test_plan_scenario1_small_budget_is_feasible_for_all_uavs():
    plan = plan_swarm(SCENARIO1, method="fovppso", seed=1, n_particles=30, max_iter=60)
    assert [uav.uav_id for uav in plan.uavs] == list(range(9))
    assert plan.feasible, [(uav.uav_id, uav.cost) for uav in plan.uavs if not uav.feasible]
    assert plan.waypoints.shape == (9, DEFAULT_WAYPOINTS + 2, 3) and plan.times.shape == (9, DEFAULT_WAYPOINTS + 2)
    np.testing.assert_allclose(plan.waypoints[:, 0], SCENARIO1.starts)
    np.testing.assert_allclose(plan.waypoints[:, -1], SCENARIO1.goals)
    assert plan.total("length") >= straight_line_bound(SCENARIO1)
    assert plan.total_fitness == pytest.approx(sum(uav.cost.fitness for uav in plan.uavs))  # Eq. (3)
    for uav in plan.uavs:
        assert uav.cost.min_terrain_clearance >= SCENARIO1.safety.terrain
        assert uav.cost.min_uav_separation >= SCENARIO1.safety.uav or uav.uav_id == 0
        np.testing.assert_allclose(np.diff(uav.times) * SCENARIO1.cruise_speed,
                                   np.linalg.norm(np.diff(uav.waypoints, axis=0), axis=1))


def test_plan_report_agrees_with_the_cost_model():
    """Without repair: each UAV against the ones planned before it; after a repair: against every other."""
    context = MissionContext.from_scenario(SCENARIO2)
    plan = plan_swarm(SCENARIO2, method="pso", seed=0, n_particles=12, max_iter=15, repair_budget=0)
    assert not plan.feasible  # so that the repaired plan below differs
    planned = []
    for uav in plan.uavs:
        cost = evaluate_paths(uav.waypoints[None], context.with_others(planned)).path(0)
        assert cost == dataclasses.replace(uav.cost, violations=())
        assert uav.feasible == (uav.cost.violations == ())
        planned.append(context.timed(uav.waypoints))
    repaired = plan_swarm(SCENARIO2, method="pso", seed=0, n_particles=12, max_iter=15)
    assert repaired.repair is not None and repaired.repair.evaluations > 0
    timed = [context.timed(uav.waypoints) for uav in repaired.uavs]
    for k, uav in enumerate(repaired.uavs):
        cost = evaluate_paths(uav.waypoints[None], context.with_others(timed[:k] + timed[k + 1:])).path(0)
        assert cost == dataclasses.replace(uav.cost, violations=())


def test_histories_and_progress():
    calls = []
    plan = plan_swarm(SCENARIO2, method="fovppso", seed=4, n_particles=10, max_iter=12, repair_budget=0,
                      progress=lambda uav_id, info, cost: calls.append((uav_id, info.iteration, cost.fitness)))
    assert len(calls) == 9 * 12 and calls[0][:2] == (0, 1) and calls[-1][:2] == (8, 12)
    for uav in plan.uavs:
        history = uav.history
        assert uav.nit == 12 and len(history.fitness) == len(history.beta) == len(history.f_co) == 12
        assert np.all(np.diff(history.fitness) <= 1e-12)
        assert history.fitness[-1] == pytest.approx(uav.cost.fitness)
        np.testing.assert_allclose(history.fitness, history.f_le + history.f_tr + history.f_co
                                   + history.constraint_penalty)
        assert np.all((history.beta > 0) & (history.beta <= 1))


def test_same_seed_same_plan_other_seed_other_plan():
    def run(seed: int):
        return plan_swarm(SCENARIO2, method="vppso", seed=seed, n_particles=10, max_iter=10)

    first, again, other = run(5), run(5), run(6)
    np.testing.assert_array_equal(first.waypoints, again.waypoints)
    assert first.total_fitness == again.total_fitness
    assert not np.array_equal(first.waypoints, other.waypoints)


def test_replanning_from_the_air_with_a_prediction():
    starts = SCENARIO2.starts + np.array([5000.0, 1000.0, 1500.0])
    predicted = SCENARIO2.dynamic_obstacles.predicted(200.0)
    plan = plan_swarm(SCENARIO2, seed=0, n_particles=10, max_iter=10, n_waypoints=3, starts=starts,
                      start_time=200.0, dynamic_obstacles=predicted)
    np.testing.assert_allclose(plan.waypoints[:, 0], starts)
    assert plan.waypoints.shape == (9, 5, 3) and np.all(plan.times[:, 0] == 200.0)
    with pytest.raises(ValueError, match="starts"):
        plan_swarm(SCENARIO2, starts=starts[:3], max_iter=1, n_particles=2)


def test_through_resamples_a_polyline_by_length_between_the_fixed_ends():
    coder = LineOffsetEncoding(np.zeros(3), np.array([4000.0, 0.0, 0.0]), 3, SCENARIO1.flying_range)
    path = coder.through([[5.0, 5.0, 5.0], [0.0, 2000.0, 0.0], [4000.0, 2000.0, 0.0], [3.0, 3.0, 3.0]])
    np.testing.assert_allclose(path[0], coder.start)
    np.testing.assert_allclose(path[-1], coder.goal)
    # start -> (0, 2000) -> (4000, 2000) -> goal is 8 km long; marks every 2 km
    np.testing.assert_allclose(path[1:-1], [[0.0, 2000.0, 0.0], [2000.0, 2000.0, 0.0], [4000.0, 2000.0, 0.0]])


def test_replans_warm_start_from_the_current_paths():
    plan = plan_swarm(SCENARIO1, method="pso", seed=0, n_particles=10, max_iter=40, n_waypoints=3)
    seeded = plan_swarm(SCENARIO1, method="fovppso", seed=1, n_particles=4, max_iter=1, n_waypoints=3,
                        initial_paths=[uav.waypoints for uav in plan.uavs])
    cold = plan_swarm(SCENARIO1, method="fovppso", seed=1, n_particles=4, max_iter=1, n_waypoints=3)
    assert seeded.total_fitness <= plan.total_fitness + 1e-6  # the seeded particle is the old plan itself
    assert seeded.total_fitness < cold.total_fitness
    with pytest.raises(ValueError, match="initial_paths"):
        plan_swarm(SCENARIO1, max_iter=1, n_particles=2, initial_paths=[plan.uavs[0].waypoints])


def test_campaign_passes_optimizer_options(tmp_path):
    out = tmp_path / "opts"
    assert main(["--scenario", str(CONFIG / "scenario1.yaml"), "--algorithms", "fovppso", "--seeds", "1",
                 "--iterations", "3", "--particles", "4", "--options", "fovppso:inertia=scaled,beta_rule=shortfall",
                 "--out", str(out)]) == 0
    settings = json.loads((out / "summary.json").read_text())["settings"]
    assert settings["options"] == {"fovppso": {"inertia": "scaled", "beta_rule": "shortfall"}}


def test_plain_waypoint_encoding_is_available():
    plan = plan_swarm(SCENARIO1, method="pso", seed=0, n_particles=10, max_iter=5, encoding="waypoints")
    assert plan.waypoints.shape == (9, DEFAULT_WAYPOINTS + 2, 3)


def test_statistics_helpers():
    assert paired_wilcoxon([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]) == 1.0
    assert paired_wilcoxon(np.arange(10.0), np.arange(10.0) + 1.0) < 0.01
    assert improvement_percent(200.0, 150.0, lower_is_better=True) == pytest.approx(25.0)
    assert improvement_percent(0.5, 1.0, lower_is_better=False) == pytest.approx(100.0)
    assert improvement_percent(0.0, 1.0, lower_is_better=True) is None
    assert straight_line_bound(SCENARIO1) / 1000.0 == pytest.approx(248.8, abs=0.05)


def test_campaign_writes_summary_table_and_figures(tmp_path, capsys):
    out = tmp_path / "campaign"
    code = main(["--scenario", str(CONFIG / "scenario2.yaml"), "--algorithms", "pso,fovppso", "--seeds", "2",
                 "--iterations", "4", "--particles", "6", "--waypoints", "3", "--out", str(out)])
    assert code == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("[")]
    assert len(lines) == 4 and "fovppso" in lines[-1]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["lower_bound_km"] == pytest.approx(248.8, abs=0.05)
    stats = summary["statistics"]["fovppso"]["total_length_km"]
    assert set(stats) == {"mean", "std", "median", "min", "max"}
    assert set(summary["comparisons"]) == {"fovppso_vs_pso"}
    assert "p_value" in summary["comparisons"]["fovppso_vs_pso"]["total_fitness"]
    table = (out / "table6.md").read_text()
    assert "213.1238 km" in table and "lower bound" in table
    for name in ("paths_3d_fovppso.png", "paths_xz_pso.png", "paths_yz_fovppso.png", "convergence_pso.png",
                 "beta_trace.png", "obstacles_fovppso.png", "convergence_mean.png"):
        assert (out / name).stat().st_size > 1000


@pytest.mark.parametrize(
    "argv",
    [
        ["--algorithms", "pso,ga"],
        ["--algorithms", "pso,pso"],
        ["--seeds", "0"],
        ["--particles", "1"],
        ["--iterations", "many"],
        ["--encoding", "spline"],
        ["--options", "fovppso"],
        ["--options", "fovppso:inertia=linear"],
        ["--options", "ga:c1=1"],
    ],
)
def test_campaign_bad_arguments_exit_2(tmp_path, capsys, argv):
    with pytest.raises(SystemExit) as exit_info:
        main(["--scenario", str(CONFIG / "scenario1.yaml"), "--out", str(tmp_path), *argv])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("campaign: error:")


def test_campaign_bad_scenario_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [oops\n")
    assert main(["--scenario", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0]
    assert main(["--scenario", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "out")]) == 2
