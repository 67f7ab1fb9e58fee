"""The CMA-ES (pycma) and DE (scipy) baselines behind ``minimize``: budget, determinism, bounds, errors."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_planner.optim import BASELINES, METHODS, minimize, minimize_trials, parse_options
from swarm_planner.optim.benchmarks import make_problem


class Recorder:
    """A shifted sphere that records every point it is asked about."""

    def __init__(self, centre: float = 3.0) -> None:
        self.centre = centre
        self.points: list[np.ndarray] = []

    def __call__(self, x: np.ndarray) -> np.ndarray:
        assert not x.flags.writeable
        self.points.append(np.array(x))
        return np.sum((x - self.centre) ** 2, axis=1)

    @property
    def evaluations(self) -> np.ndarray:
        return np.concatenate(self.points)


BOX = np.array([[-10.0, 10.0], [-5.0, 5.0], [0.0, 20.0], [-1.0, 7.0]])


@pytest.mark.parametrize("method", sorted(BASELINES))
@pytest.mark.parametrize(("particles", "iterations", "options"), [(10, 20, None), (7, 13, {"popsize": 5}),
                                                                  (30, 3, None)])
def test_the_budget_is_spent_exactly_and_counted(method: str, particles: int, iterations: int,
                                                 options: dict | None) -> None:
    objective = Recorder()
    result = minimize(objective, BOX, method=method, n_particles=particles, max_iter=iterations, rng=4,
                      options=options)
    budget = particles * (iterations + 1)
    if method == "de" and options:  # whole generations of the given population only
        budget -= budget % options["popsize"]
    assert objective.evaluations.shape[0] == result.nfev == budget
    assert result.nit == iterations and result.history.shape == (iterations,)
    assert np.all(np.diff(result.history) <= 0) and result.history[-1] == result.fun
    assert result.fun == pytest.approx(np.sum((result.x - 3.0) ** 2)) and result.success
    assert np.array_equal(result.beta_history, np.ones(iterations))


def test_de_with_a_population_that_does_not_divide_the_budget_leaves_the_remainder_unused() -> None:
    objective = Recorder()
    result = minimize(objective, BOX, method="de", n_particles=10, max_iter=20, rng=1, options={"popsize": 8})
    assert result.nfev == objective.evaluations.shape[0] == 208  # 26 rounds of 8 in a budget of 210
    assert "2 evaluations unused" in result.message


@pytest.mark.parametrize("method", sorted(BASELINES))
def test_same_seed_same_run_other_seed_other_run(method: str) -> None:
    runs = [minimize(Recorder(), BOX, method=method, n_particles=12, max_iter=30, rng=seed) for seed in (5, 5, 6)]
    assert np.array_equal(runs[0].x, runs[1].x) and np.array_equal(runs[0].history, runs[1].history)
    assert not np.array_equal(runs[0].history, runs[2].history)
    batch = [minimize_trials(Recorder(), BOX, n_trials=3, method=method, n_particles=12, max_iter=30, rng=9)
             for _ in range(2)]
    assert np.array_equal(batch[0].fun, batch[1].fun) and batch[0].history.shape == (3, 30)
    assert np.unique(batch[0].fun).size == 3  # independent trials


@pytest.mark.parametrize("method", sorted(BASELINES))
def test_every_evaluated_point_lies_in_the_box(method: str) -> None:
    objective = Recorder(centre=50.0)  # optimum outside the box: the search presses against the walls
    result = minimize(objective, BOX, method=method, n_particles=10, max_iter=60, rng=2)
    points = objective.evaluations
    assert np.all(points >= BOX[:, 0]) and np.all(points <= BOX[:, 1])
    assert np.allclose(result.x, BOX[:, 1], atol=0.05)  # the corner nearest the optimum


@pytest.mark.parametrize(("method", "tolerance"), [("cmaes", 1e-10), ("de", 1e-2)])
def test_they_find_the_optimum_of_a_shifted_sphere(method: str, tolerance: float) -> None:
    problem = make_problem("F1", 10, "shifted", seed=3)
    result = minimize(problem.objective(), problem.bounds, method=method, n_particles=30, max_iter=300, rng=0)
    assert result.fun < tolerance
    assert np.allclose(result.x, problem.optimum_x, atol=np.sqrt(tolerance) * 10)


@pytest.mark.parametrize("method", sorted(BASELINES))
def test_non_finite_values_are_counted_and_never_best(method: str) -> None:
    def holes(x: np.ndarray) -> np.ndarray:
        values = np.sum(x * x, axis=1)
        return np.where(x[:, 0] < 0.0, np.nan, values)

    result = minimize(holes, BOX, method=method, n_particles=10, max_iter=20, rng=3)
    assert result.n_nonfinite > 0 and np.isfinite(result.fun) and result.x[0] >= 0.0


@pytest.mark.parametrize("method", sorted(BASELINES))
def test_a_warm_start_is_never_lost_and_the_callback_can_stop(method: str) -> None:
    start = np.array([[3.0, 3.0, 3.0, 3.0]])  # the optimum of Recorder
    result = minimize(Recorder(), BOX, method=method, n_particles=10, max_iter=5, rng=0, x0=start)
    assert result.fun <= 1e-20  # DE: scipy's scaling of the population to the unit cube and back
    seen: list[int] = []
    stopped = minimize(Recorder(), BOX, method=method, n_particles=10, max_iter=50, rng=0,
                       callback=lambda info: seen.append(info.iteration) or info.iteration >= 4)
    assert seen == [1, 2, 3, 4] and stopped.nit == 4 and stopped.history.shape == (4,)
    assert "callback" in stopped.message


@pytest.mark.parametrize(("method", "options", "key"), [
    ("cmaes", {"popsize": 1}, "popsize"), ("cmaes", {"sigma0": 2.0}, "sigma0"), ("cmaes", {"sigma": 0.1}, "sigma"),
    ("de", {"popsize": 3}, "popsize"), ("de", {"strategy": "best9bin"}, "strategy"),
    ("de", {"mutation": 3.0}, "mutation"), ("de", {"recombination": -0.1}, "recombination"),
])
def test_bad_options_name_the_key(method: str, options: dict, key: str) -> None:
    with pytest.raises(ValueError, match=key):
        minimize(Recorder(), BOX, method=method, options=options)


def test_de_refuses_a_swarm_smaller_than_scipy_allows() -> None:
    with pytest.raises(ValueError, match="population of at least 5"):
        minimize(Recorder(), BOX, method="de", n_particles=4, max_iter=2)


def test_the_error_contract_of_minimize_holds_for_the_baselines() -> None:
    assert set(BASELINES) == {"cmaes", "de"} <= set(METHODS)
    for method in BASELINES:
        with pytest.raises(ValueError, match="bounds"):
            minimize(Recorder(), [[1.0, 0.0]], method=method)
        with pytest.raises(ValueError, match="x0"):
            minimize(Recorder(), BOX, method=method, x0=np.zeros((1, 3)))
        with pytest.raises(ValueError, match="max_iter"):
            minimize(Recorder(), BOX, method=method, max_iter=0)
        with pytest.raises(ValueError, match="shape"):
            minimize(lambda x: np.zeros(2), BOX, method=method, n_particles=5, max_iter=2)
        with pytest.raises(ValueError, match="callback"):
            minimize_trials(Recorder(), BOX, n_trials=2, method=method, callback=lambda info: None)
    with pytest.raises(ValueError, match="popsize"):
        parse_options("cmaes", "popsize=many")
    assert parse_options("de", "popsize=12,strategy=rand1bin") == {"popsize": 12, "strategy": "rand1bin"}


def test_every_entry_point_accepts_the_baselines_by_name(tmp_path) -> None:
    from swarm_analysis.campaign_table1 import parse_args as bench_args
    from swarm_analysis.campaign_table6 import build_parser as plan_parser
    from swarm_analysis.sweep import parse_args as sweep_args
    from swarm_bringup.launcher import build_parser as run_parser
    from swarm_planner.mission import plan_swarm
    from swarm_planner.planner_parameters import parameter_error
    from world_sim.scenario import load_scenario

    assert bench_args(["--algorithms", "pso,vppso,fovppso,cmaes,de"]).algorithms[-2:] == ["cmaes", "de"]
    assert plan_parser().parse_args(["--scenario", "x.yaml", "--out", "o", "--algorithms", "cmaes,de"]).algorithms \
        == ["cmaes", "de"]
    assert sweep_args(["--scenario", "config/scenario2.yaml", "--algorithms", "de,cmaes", "--seeds", "2", "--out",
                       str(tmp_path)]).algorithms == ["de", "cmaes"]
    assert run_parser().parse_args(["run", "config/scenario1.yaml", "--algorithm", "cmaes"]).algorithm == "cmaes"
    assert parameter_error("algorithm", "de") is None and parameter_error("cmaes_options", "popsize=1")
    scenario = load_scenario("config/scenario1.yaml")
    for method in BASELINES:  # the planner's own call: every UAV planned on the exact budget
        plan = plan_swarm(scenario, method=method, n_particles=10, max_iter=5, seed=1, repair_budget=0)
        assert [uav.nfev for uav in plan.uavs] == [60] * scenario.n_uavs
        assert all(np.isfinite(uav.cost.fitness) for uav in plan.uavs)
