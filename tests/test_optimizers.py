"""Tests of swarm_planner.optim: the pure update equations, each method's per-iteration draw sequence, the
adaptive β of FO-VPPSO, convergence, and the minimize / minimize_trials contract (bounds, seeds, trial axis,
non-finite values, callback, warm start, argument validation)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from swarm_planner.optim import (
    FOPSOOptions,
    FOVPPSOOptions,
    IterationInfo,
    OptimizeResult,
    PSOOptions,
    TrialsResult,
    VPPSOOptions,
    adaptive_beta,
    adaptive_factor,
    fractional_velocity_memory,
    gl_coefficients,
    linear_inertia,
    minimize,
    minimize_trials,
    pause_velocity,
    power_inertia,
    pso_velocity,
    relocate_around_gbest,
    scaled_inertia,
)
from swarm_planner.optim.benchmarks import make_problem, sphere
from swarm_planner.optim.fopso import FOPSORule
from swarm_planner.optim.fovppso import ConvergenceTrend, FOVPPSORule, relative_improvement
from swarm_planner.optim.pso import PSORule
from swarm_planner.optim.swarm import SwarmState
from swarm_planner.optim.vppso import VPPSORule

ALL_METHODS = ("pso", "vppso", "fovppso", "fopso")
A_END = math.exp(-(2.5**2.5))  # a(T) with the default b = 2.5


# ------------------------------------------------------------------------------------------------ helpers


class Recorder:
    """Objective wrapper keeping a copy of every swarm it was asked to evaluate, and the values it returned."""

    def __init__(self, function: Callable[[NDArray[np.float64]], NDArray[np.float64]] = sphere) -> None:
        self.function = function
        self.inputs: list[NDArray[np.float64]] = []
        self.outputs: list[NDArray[np.float64]] = []

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        self.inputs.append(np.array(x))  # a copy: the library may reuse the array it hands out
        values = np.asarray(self.function(x), dtype=float)
        self.outputs.append(values.copy())
        return values

    def positions(self, n_trials: int) -> NDArray[np.float64]:
        """(rounds, B, n, D) positions of every evaluation round."""
        stacked = np.stack(self.inputs)
        return stacked.reshape(stacked.shape[0], n_trials, -1, stacked.shape[-1])

    def values(self, n_trials: int) -> NDArray[np.float64]:
        """(rounds, B, n) returned objective values."""
        stacked = np.stack(self.outputs)
        return stacked.reshape(stacked.shape[0], n_trials, -1)


def box(dim: int, low: float = -1.0, high: float = 1.0) -> NDArray[np.float64]:
    return np.tile([low, high], (dim, 1)).astype(float)


def reference_improvement(previous: float, current: float) -> float:
    """I = clip((f_prev - f) / |f_prev|, 0, 1), 1 at the first finite value, 0 before it (written out case by case)."""
    if not math.isfinite(previous):
        return 1.0 if math.isfinite(current) else 0.0
    drop = previous - current
    if drop <= 0.0:
        return 0.0
    if previous == 0.0:
        return 1.0
    return min(drop / abs(previous), 1.0)


def reference_beta(series: list[float], threshold: float, window: int, minimum_beta: float, rule: str) -> float:
    """Eq. (45) from the explicit weighted sums of the FO-VPPSO docstring (no recursion)."""
    if len(series) < 2:
        return 1.0
    gains = [reference_improvement(a, b) for a, b in itertools.pairwise(series)]
    rho = 1.0 - 2.0 / (window + 1)
    t = len(gains)
    weights = [rho ** (t - 1 - s) for s in range(t)]  # newest age 0 (0.0 ** 0 == 1.0)
    mean_gain = sum(w * g for w, g in zip(weights, gains, strict=True)) / sum(weights)
    if t >= 2:
        changes = [abs(gains[s] - gains[s - 1]) for s in range(1, t)]
        rate = sum(w * c for w, c in zip(weights[1:], changes, strict=True)) / sum(weights[1:])
    else:
        rate = 0.0
    ratio = mean_gain / threshold
    term = ratio if rule == "literal" else max(0.0, 1.0 - ratio)
    return min(max(1.0 - term - rate, minimum_beta), 1.0)


def reference_gl(alpha: float, memory: int) -> list[float]:
    """c_k = (-1)^(k+1) binom(α, k) from the generalised binomial coefficient's product formula."""
    out = []
    for k in range(1, memory + 1):
        binom = math.prod(alpha - j for j in range(k)) / math.factorial(k)
        out.append((-1) ** (k + 1) * binom)
    return out


def tiny_state(n: int, velocity_limit: float | NDArray[np.float64] | None = None) -> SwarmState:
    """B = 2 trials of n particles in D = 3 with fixed, hand-chosen-pattern positions, velocities and bests."""
    k = np.arange(2 * n * 3, dtype=float).reshape(2, n, 3)
    positions = (k % 7 - 3.0) * 0.5  # values in {-1.5, ..., 1.5}
    velocities = ((3 * k) % 5 - 2.0) * 0.25  # values in {-0.5, ..., 0.5}, some zero, some negative
    pbest = positions + np.where(k % 2 == 0, 0.5, -0.25)
    gbest = np.array([[0.5, -1.0, 2.0], [-2.0, 0.25, 1.0]])
    fitness = np.sum(positions**2, axis=2)
    return SwarmState(
        positions=positions,
        velocities=velocities,
        fitness=fitness,
        pbest_x=pbest,
        pbest_f=np.sum(pbest**2, axis=2),
        gbest_x=gbest,
        gbest_f=np.sum(gbest**2, axis=1),
        velocity_limit=velocity_limit,
    )


def same_stream(a: np.random.Generator, b: np.random.Generator) -> bool:
    """True if both generators are at the same point of their streams (the rule drew exactly what we drew)."""
    return bool(np.array_equal(a.random(4), b.random(4)))


# ------------------------------------------------------------------------------------------------ PSO equations


def test_pso_velocity_by_hand() -> None:
    v = pso_velocity(
        v=np.array([[1.0, -1.0]]),
        x=np.array([[0.0, 0.0]]),
        pbest=np.array([[1.0, 2.0]]),
        gbest=np.array([2.0, 0.0]),
        w=0.5,
        c1=2.0,
        c2=1.0,
        r1=np.array([[0.5, 0.25]]),
        r2=np.array([[1.0, 0.5]]),
    )
    # d0: 0.5*1 + 2*0.5*1 + 1*1*2 = 3.5 ; d1: 0.5*-1 + 2*0.25*2 + 1*0.5*0 = 0.5
    np.testing.assert_allclose(v, [[3.5, 0.5]])


def test_pso_velocity_broadcasts_over_the_trial_axis() -> None:
    x = np.zeros((2, 1, 2))
    gbest = np.array([[[1.0, 2.0]], [[-3.0, 4.0]]])  # (B, 1, D): one gbest per trial
    v = pso_velocity(np.zeros((2, 1, 2)), x, x, gbest, 0.7, 2.0, 2.0, np.ones((2, 1, 2)), np.full((2, 1, 2), 0.5))
    np.testing.assert_allclose(v, [[[1.0, 2.0]], [[-3.0, 4.0]]])  # 2 * 0.5 * (gbest - 0)


def test_linear_inertia_by_hand() -> None:
    assert linear_inertia(0, 100, 0.9, 0.4) == pytest.approx(0.9)
    assert linear_inertia(50, 100, 0.9, 0.4) == pytest.approx(0.65)
    assert linear_inertia(100, 100, 0.9, 0.4) == pytest.approx(0.4)
    assert linear_inertia(1, 10, 0.9, 0.4) == pytest.approx(0.85)
    assert linear_inertia(3, 10, 0.7, 0.7) == pytest.approx(0.7)


def test_pso_options_normalise_w() -> None:
    assert PSOOptions(w=0.7).w == (0.7, 0.7)
    assert PSOOptions().w == (0.9, 0.4)
    assert PSOOptions(w=[0.8, 0.3]).w == (0.8, 0.3)


# ------------------------------------------------------------------------------------------------ VPPSO equations


def test_adaptive_factor_by_hand() -> None:
    assert adaptive_factor(0, 200, 2.5) == 1.0
    assert adaptive_factor(200, 200, 2.5) == pytest.approx(A_END)
    assert adaptive_factor(100, 200, 2.5) == pytest.approx(math.exp(-(1.25**2.5)))
    assert adaptive_factor(100, 200, 2.0) == pytest.approx(math.exp(-1.0))  # (2 * 0.5)^2 = 1
    assert adaptive_factor(30, 60, 1.0) == pytest.approx(math.exp(-0.5))
    values = [adaptive_factor(t, 50, 2.5) for t in range(51)]
    assert all(a > b for a, b in itertools.pairwise(values))


def test_power_inertia_by_hand() -> None:
    v = np.array([[-4.0, 0.25, 9.0]])
    np.testing.assert_allclose(power_inertia(v, 0.5, 1.0), [[2.0, 0.5, 3.0]])  # |v|^0.5: the sign is lost
    np.testing.assert_allclose(power_inertia(v, 1.0, 0.25), [[math.sqrt(2.0), math.sqrt(0.5), math.sqrt(3.0)]])
    np.testing.assert_array_equal(power_inertia(np.zeros(3), 0.7, 0.9), 0.0)
    # one order per trial, broadcast over (B, n, D)
    order = np.array([1.0, 0.5])[:, None, None]
    out = power_inertia(np.full((2, 1, 2), 16.0), order, 0.5)
    np.testing.assert_allclose(out, [[[4.0, 4.0]], [[2.0, 2.0]]])


def test_scaled_inertia_by_hand() -> None:
    v = np.array([[-4.0, 0.25, 9.0]])
    np.testing.assert_allclose(scaled_inertia(v, 0.5, 0.5), [[-1.0, 0.0625, 2.25]])  # v * 0.25, sign kept
    order = np.array([[[1.0]], [[0.5]]])
    np.testing.assert_allclose(scaled_inertia(np.full((2, 1, 2), 8.0), order, 0.5), [[[4.0, 4.0]], [[2.0, 2.0]]])


def test_pause_velocity_updated_rows_take_the_new_velocity() -> None:
    old = np.arange(12.0).reshape(2, 3, 2)
    new = -old - 100.0
    updated = np.array([[True, False, True], [False, False, True]])
    out = pause_velocity(old.copy(), new, updated)
    expected = old.copy()
    expected[0, 0], expected[0, 2], expected[1, 2] = new[0, 0], new[0, 2], new[1, 2]
    np.testing.assert_array_equal(out, expected)
    np.testing.assert_array_equal(pause_velocity(old.copy(), new, np.ones((2, 3), bool)), new)
    np.testing.assert_array_equal(pause_velocity(old.copy(), new, np.zeros((2, 3), bool)), old)


def test_relocate_around_gbest_sign_and_magnitude_from_one_uniform() -> None:
    gbest = np.array([4.0, -9.0, 0.0])
    u = np.array([[0.5, -1.0, 0.25], [-0.5, 1.0, -1.0]])  # u = 2 r - 1
    x = relocate_around_gbest(gbest, 0.5, (u + 1.0) / 2.0)
    # step_d = u_d * a * |g_d|^a: a = 0.5 -> |g|^0.5 = (2, 3, 0)
    np.testing.assert_allclose(x, [[4.0 + 0.5, -9.0 - 1.5, 0.0], [4.0 - 0.5, -9.0 + 1.5, 0.0]])
    # the sign of u is the ±, |u| the r: x - gbest has the sign of u and grows with |u|
    steps = relocate_around_gbest(np.array([1.0]), 1.0, np.array([[0.125], [0.375], [0.625], [0.875]])) - 1.0
    np.testing.assert_allclose(steps.ravel(), [-0.75, -0.25, 0.25, 0.75])
    np.testing.assert_array_equal(gbest, [4.0, -9.0, 0.0])  # input untouched


# ------------------------------------------------------------------------------------------------ FO-PSO equations


def test_gl_coefficients_by_hand() -> None:
    np.testing.assert_allclose(gl_coefficients(0.5, 4), [0.5, 0.125, 0.0625, 0.0390625])
    np.testing.assert_allclose(gl_coefficients(1.0, 4), [1.0, 0.0, 0.0, 0.0])  # α = 1: plain inertia w = 1
    np.testing.assert_allclose(gl_coefficients(0.3, 1), [0.3])
    for alpha in (0.1, 0.6, 0.9):
        np.testing.assert_allclose(gl_coefficients(alpha, 6), reference_gl(alpha, 6), rtol=1e-12)
        assert np.all(gl_coefficients(alpha, 6) > 0)


def test_fractional_velocity_memory_by_hand() -> None:
    stack = np.array(
        [
            [[1.0, 2.0], [0.0, -4.0]],  # V(t), weight 0.5
            [[2.0, 0.0], [8.0, 8.0]],  # V(t-1), weight 0.125
            [[16.0, 16.0], [0.0, -16.0]],  # V(t-2), weight 0.0625
        ]
    )
    np.testing.assert_allclose(fractional_velocity_memory(stack, 0.5), [[1.75, 2.0], [1.0, -2.0]])
    batched = np.arange(4 * 2 * 3 * 2, dtype=float).reshape(4, 2, 3, 2)  # (M, B, n, D)
    expected = sum(ck * vk for ck, vk in zip(reference_gl(0.6, 4), batched, strict=True))
    np.testing.assert_allclose(fractional_velocity_memory(batched, 0.6), expected)


# ------------------------------------------------------------------------------------------------ adaptive β


def test_relative_improvement_finite_previous() -> None:
    previous = np.array([2.0, -4.0, 0.0, 1.0, 5.0, 0.0, 1.0])
    current = np.array([1.0, -6.0, 0.0, 1.0, -20.0, -3.0, 2.0])
    # 0.5 ; 2/4 ; 0 (no change at 0) ; 0 ; 25/5 clipped to 1 ; from 0 down: 1 ; a rise is no improvement
    np.testing.assert_allclose(relative_improvement(previous, current), [0.5, 0.5, 0.0, 0.0, 1.0, 1.0, 0.0])


def test_relative_improvement_after_inf() -> None:
    previous = np.array([np.inf, np.inf, 2.0, 8.0])
    current = np.array([3.0, np.inf, 1.0, 8.0])
    # first finite value after +inf counts as 1; nothing finite yet: 0; finite rows as usual
    np.testing.assert_allclose(relative_improvement(previous, current), [1.0, 0.0, 0.5, 0.0])


def test_beta_is_one_before_any_observation() -> None:
    assert adaptive_beta([5.0], 0.01, 10, 0.2) == 1.0
    assert adaptive_beta([np.inf], 0.01, 10, 0.2, "shortfall") == 1.0


def test_convergence_trend_literal_by_hand() -> None:
    # W = 3 -> ρ = 0.5; series 1, 0.5, 0.5, 0.25 -> I = 0.5, 0, 0.5; threshold 2
    # t=1: A = 0.5, R = 0 (no second improvement yet) -> β = 1 - 0.25 = 0.75
    # t=2: A = (0.5*0.5 + 0)/(1.5) = 1/6, R = |0 - 0.5| = 0.5 -> β = 1 - 1/12 - 1/2 = 5/12
    # t=3: A = (0.25*0.5 + 0.5*0 + 0.5)/1.75 = 5/14, R = (0.5*0.5 + 0.5)/1.5 = 0.5 -> β = 1 - 5/28 - 1/2 = 9/28
    trend = ConvergenceTrend(np.array([1.0]), threshold=2.0, window=3, minimum_beta=0.05, rule="literal")
    betas = [float(trend.update(np.array([f]))[0]) for f in (0.5, 0.5, 0.25)]
    assert betas == pytest.approx([0.75, 5 / 12, 9 / 28])
    assert adaptive_beta([1.0, 0.5, 0.5, 0.25], 2.0, 3, 0.05) == pytest.approx(9 / 28)
    assert adaptive_beta([1.0, 0.5, 0.5], 2.0, 3, 0.05, "literal") == pytest.approx(5 / 12)
    # the same series with a 1 % threshold: fast progress drives the literal β to its floor
    assert adaptive_beta([1.0, 0.5, 0.5, 0.25], 0.01, 3, 0.2) == 0.2


def test_convergence_trend_shortfall_by_hand() -> None:
    # W = 3, threshold 0.25, series 1, 0.5, 0.25, 0.1875 -> I = 0.5, 0.5, 0.25
    # t=1, t=2: A = 0.5 -> A/threshold = 2, shortfall max(0, 1 - 2) = 0, R = 0 -> β = 1
    # t=3: R = (0.5*0 + 0.25)/1.5 = 1/6, A/threshold = (0.625/1.75)/0.25 > 1 -> β = 1 - 0 - 1/6 = 5/6
    trend = ConvergenceTrend(np.array([1.0]), threshold=0.25, window=3, minimum_beta=0.05, rule="shortfall")
    betas = [float(trend.update(np.array([f]))[0]) for f in (0.5, 0.25, 0.1875)]
    assert betas == pytest.approx([1.0, 1.0, 5 / 6])
    # steady halving with threshold 2: A = 0.5, ratio 0.25 -> shortfall β = 0.25, literal β = 0.75
    halving = [1.0, 0.5, 0.25, 0.125]
    assert adaptive_beta(halving, 2.0, 3, 0.05, "shortfall") == pytest.approx(0.25)
    assert adaptive_beta(halving, 2.0, 3, 0.05, "literal") == pytest.approx(0.75)
    # a stalled search: the literal rule returns to 1, the shortfall rule falls to the floor
    stalled = [1.0] * 6
    assert adaptive_beta(stalled, 0.01, 3, 0.2, "literal") == 1.0
    assert adaptive_beta(stalled, 0.01, 3, 0.2, "shortfall") == 0.2


def test_convergence_trend_is_per_trial() -> None:
    series = np.array([[1.0, 0.5, 0.5, 0.25], [np.inf, np.inf, 3.0, 2.9], [4.0, 4.0, 4.0, 4.0]])
    for rule in ("literal", "shortfall"):
        trend = ConvergenceTrend(series[:, 0], 0.5, 4, 0.1, rule)
        for t in range(1, series.shape[1]):
            beta = trend.update(series[:, t].copy())
            assert beta.shape == (3,)
            expected = [adaptive_beta(row[: t + 1], 0.5, 4, 0.1, rule) for row in series]
            np.testing.assert_allclose(beta, expected)
            expected_ref = [reference_beta(list(row[: t + 1]), 0.5, 4, 0.1, rule) for row in series]
            np.testing.assert_allclose(beta, expected_ref, atol=1e-12)


@st.composite
def best_so_far_series(draw: st.DrawFn) -> list[float]:
    """A non-increasing best-so-far series f_0, f_1, ..., possibly starting with +inf (nothing finite yet)."""
    leading_inf = draw(st.integers(0, 3))
    start = draw(st.floats(-1e3, 1e3))
    drops = draw(st.lists(st.one_of(st.just(0.0), st.floats(0.0, 1e3)), min_size=0, max_size=25))
    values = [start]
    for drop in drops:
        values.append(values[-1] - drop)
    return [math.inf] * leading_inf + values


@settings(max_examples=150, deadline=None)
@given(
    series=best_so_far_series(),
    threshold=st.floats(1e-3, 10.0),
    window=st.integers(2, 30),
    minimum_beta=st.floats(0.01, 1.0),
    rule=st.sampled_from(["literal", "shortfall"]),
)
def test_adaptive_beta_property(
    series: list[float], threshold: float, window: int, minimum_beta: float, rule: str
) -> None:
    beta = adaptive_beta(series, threshold, window, minimum_beta, rule)
    assert minimum_beta <= beta <= 1.0
    assert beta == pytest.approx(reference_beta(series, threshold, window, minimum_beta, rule), abs=1e-9)


def test_adaptive_beta_window_one_has_a_rate_term() -> None:
    # W = 1 -> ρ = 0: only the newest improvement counts; I = 0.5, 0 -> A = 0, R = |0 - 0.5| = 0.5 -> β = 0.5
    assert adaptive_beta([1.0, 0.5, 0.5], 1.0, 1, 0.01) == pytest.approx(0.5)


def test_relative_improvement_does_not_overflow_to_nan() -> None:
    with np.errstate(all="ignore"):
        gain = relative_improvement(np.array([1e308]), np.array([-1e308]))
        beta = adaptive_beta([1e308, -1e308], 0.01, 10, 0.2)
    assert gain[0] == 1.0
    assert 0.2 <= beta <= 1.0


def test_convergence_trend_copies_its_input() -> None:
    trend = ConvergenceTrend(np.array([1.0]), 1.0, 3, 0.01)
    buffer = np.array([0.5])
    trend.update(buffer)
    buffer[0] = 0.25  # the next best value, written into the same buffer
    fresh = ConvergenceTrend(np.array([1.0]), 1.0, 3, 0.01)
    fresh.update(np.array([0.5]))
    np.testing.assert_allclose(trend.update(buffer), fresh.update(np.array([0.25])))


# ------------------------------------------------------------------------------------------------ one move by hand


@pytest.mark.parametrize("limit", [None, 0.3, np.array([0.2, 0.5, 1.0])])
def test_pso_move_reproduces_the_draw_sequence(limit: float | NDArray[np.float64] | None) -> None:
    state = tiny_state(4, limit)
    x, v, p, g = state.positions.copy(), state.velocities.copy(), state.pbest_x.copy(), state.gbest_x.copy()
    rng = np.random.default_rng(11)
    PSORule(PSOOptions(c1=1.5, c2=2.5), 4, 2).move(state, t=2, max_iter=4, rng=rng)

    draws = np.random.default_rng(11)
    r1 = draws.random((2, 4, 3))  # r1 first, then r2, per trial, particle and dimension
    r2 = draws.random((2, 4, 3))
    w = 0.9 + (0.4 - 0.9) * 2 / 4
    expected_v = w * v + 1.5 * r1 * (p - x) + 2.5 * r2 * (g[:, None, :] - x)
    if limit is not None:
        expected_v = np.clip(expected_v, -limit, limit)
    np.testing.assert_allclose(state.velocities, expected_v, rtol=1e-13)
    np.testing.assert_allclose(state.positions, x + expected_v, rtol=1e-13)
    assert same_stream(rng, draws)


@pytest.mark.parametrize("inertia", ["power", "scaled"])
@pytest.mark.parametrize("random_per", ["particle", "component"])
def test_vppso_move_reproduces_the_draw_sequence(random_per: str, inertia: str) -> None:
    n, n1, n2 = 5, 3, 2  # first swarm ceil(0.5 * 5) = 3
    state = tiny_state(n, velocity_limit=0.75)
    state.velocities[:, n1:] = 0.0  # the second swarm is always at rest
    x, v, p, g = state.positions.copy(), state.velocities.copy(), state.pbest_x.copy(), state.gbest_x.copy()
    options = VPPSOOptions(update_probability=0.5, random_per=random_per, inertia=inertia, c1=1.5, c2=2.5)
    rng = np.random.default_rng(3)
    VPPSORule(options, n, 2).move(state, t=3, max_iter=10, rng=rng)

    draws = np.random.default_rng(3)
    updated = draws.random((2, n1)) < 0.5  # one pausing draw per first-swarm particle
    per = 1 if random_per == "particle" else 3
    r5 = draws.random((2, n1, per))
    r6 = draws.random((2, n1, per))
    r7 = draws.random((2, n1, per))
    u = 2.0 * draws.random((2, n2, 3)) - 1.0
    assert updated.any() and not updated.all()  # the seed exercises both branches of Eq. (42)
    a = math.exp(-((2.5 * 3 / 10) ** 2.5))
    gb = g[:, None, :]
    inertial = np.abs(v[:, :n1]) ** (r5 * a) if inertia == "power" else v[:, :n1] * (r5 * a)
    v_new = np.clip(inertial + 1.5 * r6 * (p[:, :n1] - x[:, :n1]) + 2.5 * r7 * (gb - x[:, :n1]), -0.75, 0.75)
    expected_v1 = np.where(updated[:, :, None], v_new, v[:, :n1])
    np.testing.assert_allclose(state.velocities[:, :n1], expected_v1, rtol=1e-13)
    np.testing.assert_allclose(state.positions[:, :n1], x[:, :n1] + expected_v1, rtol=1e-13)  # paused ones move too
    np.testing.assert_allclose(state.positions[:, n1:], gb + u * a * np.abs(gb) ** a, rtol=1e-13)
    np.testing.assert_array_equal(state.velocities[:, n1:], 0.0)
    assert same_stream(rng, draws)


@pytest.mark.parametrize("inertia", ["power", "scaled"])
def test_fovppso_move_reproduces_the_draw_sequence(inertia: str) -> None:
    n, n1, n2 = 5, 3, 2
    state = tiny_state(n)
    state.velocities[:, n1:] = 0.0
    x, v, p, g = state.positions.copy(), state.velocities.copy(), state.pbest_x.copy(), state.gbest_x.copy()
    rule = FOVPPSORule(FOVPPSOOptions(update_probability=0.6, inertia=inertia, velocity_clamp=None), n, 2)
    assert np.array_equal(rule.beta, [1.0, 1.0])
    rule.beta = np.array([0.4, 0.9])  # as if observe() had set one β per trial
    rng = np.random.default_rng(8)
    rule.move(state, t=4, max_iter=10, rng=rng)

    draws = np.random.default_rng(8)
    updated = draws.random((2, n1)) < 0.6
    r6 = draws.random((2, n1, 1))  # no r5: β replaces it
    r7 = draws.random((2, n1, 1))
    u = 2.0 * draws.random((2, n2, 3)) - 1.0
    assert updated.any() and not updated.all()
    a = math.exp(-((2.5 * 4 / 10) ** 2.5))
    beta = np.array([0.4, 0.9])[:, None, None]
    gb = g[:, None, :]
    inertial = np.abs(v[:, :n1]) ** (beta * a) if inertia == "power" else v[:, :n1] * (beta * a)
    v_new = inertial + 2.0 * r6 * (p[:, :n1] - x[:, :n1]) + 2.0 * r7 * (gb - x[:, :n1])
    expected_v1 = np.where(updated[:, :, None], v_new, v[:, :n1])
    np.testing.assert_allclose(state.velocities[:, :n1], expected_v1, rtol=1e-13)
    np.testing.assert_allclose(state.positions[:, :n1], x[:, :n1] + expected_v1, rtol=1e-13)
    np.testing.assert_allclose(state.positions[:, n1:], gb + u * a * np.abs(gb) ** a, rtol=1e-13)
    assert same_stream(rng, draws)


def test_fopso_moves_reproduce_the_draw_sequence_and_the_memory() -> None:
    state = tiny_state(4, velocity_limit=0.9)
    options = FOPSOOptions(alpha=(0.8, 0.4), memory=3, c1=1.0, c2=3.0)
    rule = FOPSORule(options, 4, 2)
    rng = np.random.default_rng(21)
    draws = np.random.default_rng(21)
    past = [state.velocities.copy()]  # V(0): the state's velocities before the first move
    for t in (1, 2, 3):
        x, p, g = state.positions.copy(), state.pbest_x.copy(), state.gbest_x.copy()
        rule.move(state, t=t, max_iter=4, rng=rng)
        alpha = 0.8 + (0.4 - 0.8) * t / 4
        np.testing.assert_allclose(rule.beta, [alpha, alpha])
        r1 = draws.random((2, 4, 3))
        r2 = draws.random((2, 4, 3))
        c = reference_gl(alpha, 3)
        inertia = sum(c[k] * past[-1 - k] for k in range(min(3, len(past))))  # older terms are zero
        expected_v = np.clip(inertia + 1.0 * r1 * (p - x) + 3.0 * r2 * (g[:, None, :] - x), -0.9, 0.9)
        np.testing.assert_allclose(state.velocities, expected_v, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(state.positions, x + expected_v, rtol=1e-12, atol=1e-15)
        past.append(expected_v)  # the memory holds the realised (clamped) velocity
    assert same_stream(rng, draws)


# ------------------------------------------------------------------------------------------------ whole runs by hand


def reference_pso_move(x: NDArray, v: NDArray, pb: NDArray, gb: NDArray, t: int, max_iter: int, vmax: NDArray,
                       rng: np.random.Generator) -> tuple[NDArray, NDArray]:
    """PSO by hand: linearly decreasing inertia 0.9 -> 0.4, c1 = c2 = 2, clamped velocity; (x, v)."""
    w = 0.9 - 0.5 * t / max_iter
    r1, r2 = rng.random(x.shape), rng.random(x.shape)
    v = np.clip(w * v + 2 * r1 * (pb - x) + 2 * r2 * (gb - x), -vmax, vmax)
    return x + v, v


def reference_fopso_move(x: NDArray, pb: NDArray, gb: NDArray, past: list[NDArray], alpha: float, vmax: NDArray,
                         rng: np.random.Generator) -> tuple[NDArray, NDArray]:
    """FOPSO by hand: a 4-term Grünwald-Letnikov inertia over ``past`` (appended to); (x, v)."""
    c = reference_gl(alpha, 4)
    r1, r2 = rng.random(x.shape), rng.random(x.shape)
    inertia = sum(c[k] * past[-1 - k] for k in range(min(4, len(past))))
    v = np.clip(inertia + 2 * r1 * (pb - x) + 2 * r2 * (gb - x), -vmax, vmax)
    past.append(v)
    return x + v, v


def reference_vppso_move(method: str, x: NDArray, v: NDArray, pb: NDArray, gb: NDArray, beta: NDArray, t: int,
                         max_iter: int, vmax: NDArray, update_probability: float,
                         rng: np.random.Generator) -> tuple[NDArray, NDArray]:
    """(FO)VPPSO by hand: the first half paused / updated with a random (VPPSO) or β order, the rest around gbest."""
    n_trials, n, dim = x.shape
    n1 = math.ceil(0.5 * n)
    a = math.exp(-((2.5 * t / max_iter) ** 2.5))
    updated = rng.random((n_trials, n1)) < update_probability
    order = rng.random((n_trials, n1, 1)) if method == "vppso" else beta[:, None, None]
    r6, r7 = rng.random((n_trials, n1, 1)), rng.random((n_trials, n1, 1))
    x1, v1 = x[:, :n1], v[:, :n1]
    v_new = np.abs(v1) ** (order * a) + 2 * r6 * (pb[:, :n1] - x1) + 2 * r7 * (gb - x1)
    v1 = np.where(updated[:, :, None], np.clip(v_new, -vmax, vmax), v1)
    u = 2.0 * rng.random((n_trials, n - n1, dim)) - 1.0
    return np.concatenate([x1 + v1, gb + u * a * np.abs(gb) ** a], axis=1), np.concatenate([v1, v[:, n1:]], axis=1)


def reference_update_bests(x: NDArray, f: NDArray, pb: NDArray, pbf: NDArray, g: NDArray, gf: NDArray) -> None:
    """Personal and global bests of every trial updated in place from the new positions ``x`` and costs ``f``."""
    better = f < pbf
    pb[better], pbf[better] = x[better], f[better]
    for b in range(len(gf)):
        if pbf[b].min() < gf[b]:
            g[b], gf[b] = pb[b, np.argmin(pbf[b])], pbf[b].min()


def reference_run(method: str, objective: Callable, bounds: NDArray, n_trials: int, n: int, max_iter: int,
                  seed: int, options: dict) -> dict:
    """The documented loop written out independently: init, then move / clip / evaluate / bests / adapt."""
    rng = np.random.default_rng(seed)
    low, high = bounds[:, 0], bounds[:, 1]
    dim = low.size
    trials = np.arange(n_trials)
    x = rng.uniform(low, high, size=(n_trials, n, dim))
    v = np.zeros_like(x)
    f = objective(x.reshape(-1, dim)).reshape(n_trials, n)
    pb, pbf = x.copy(), f.copy()
    g, gf = x[trials, np.argmin(f, axis=1)].copy(), f.min(axis=1)
    vmax = 0.1 * (high - low)
    series = [gf.copy()]
    betas, positions = [], [x.copy()]
    past = [v.copy()]
    beta = np.ones(n_trials)
    for t in range(1, max_iter + 1):
        gb = g[:, None, :]
        if method == "pso":
            x, v = reference_pso_move(x, v, pb, gb, t, max_iter, vmax, rng)
            beta = np.ones(n_trials)
        elif method == "fopso":
            alpha = options.get("alpha", 0.6)
            x, v = reference_fopso_move(x, pb, gb, past, alpha, vmax, rng)
            beta = np.full(n_trials, alpha)
        else:
            x, v = reference_vppso_move(method, x, v, pb, gb, beta, t, max_iter, vmax,
                                        options.get("update_probability", 0.3), rng)
        betas.append(beta.copy())
        x = np.clip(x, low, high)
        positions.append(x.copy())
        f = objective(x.reshape(-1, dim)).reshape(n_trials, n)
        reference_update_bests(x, f, pb, pbf, g, gf)
        series.append(gf.copy())
        if method == "fovppso":
            history = np.array(series)
            beta = np.array([reference_beta(list(history[:, b]), 0.01, 10, 0.2, "literal") for b in trials])
    return {"x": g, "fun": gf, "history": np.array(series[1:]).T, "betas": np.array(betas).T,
            "positions": np.array(positions)}


def shifted_sphere(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.sum((x - np.array([0.3, -0.2, 0.45])) ** 2, axis=1)


@pytest.mark.parametrize(
    ("method", "options"),
    [("pso", {}), ("vppso", {}), ("vppso", {"update_probability": 0.7}), ("fovppso", {}), ("fopso", {}),
     ("fopso", {"alpha": 0.35})],
)
def test_whole_batched_run_matches_the_loop_written_out(method: str, options: dict) -> None:
    bounds = np.array([[-1.0, 1.0], [-0.5, 2.0], [-2.0, 0.5]])
    recorder = Recorder(shifted_sphere)
    result = minimize_trials(recorder, bounds, n_trials=2, method=method, n_particles=6, max_iter=6, rng=17,
                             options=options)
    expected = reference_run(method, shifted_sphere, bounds, 2, 6, 6, 17, options)
    np.testing.assert_allclose(recorder.positions(2), expected["positions"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(result.x, expected["x"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(result.fun, expected["fun"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(result.history, expected["history"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(result.beta_history, expected["betas"], rtol=1e-12)
    if method == "fovppso":
        assert result.beta_history.min() < 1.0  # β actually adapted within the few iterations


# ------------------------------------------------------------------------------------------------ VPPSO pausing rate


@pytest.mark.parametrize("method", ["vppso", "fovppso"])
@pytest.mark.parametrize("probability", [0.3, 0.7])
def test_measured_velocity_update_frequency(method: str, probability: float) -> None:
    n, n_trials, rounds = 200, 2, 60
    base = np.random.default_rng(0)
    x0 = base.uniform(-1, 1, (n_trials, n, 4))
    v0 = base.normal(size=(n_trials, n, 4))
    v0[:, n // 2 :] = 0.0
    state = SwarmState(x0.copy(), v0.copy(), np.zeros((n_trials, n)), base.uniform(-1, 1, (n_trials, n, 4)),
                       np.zeros((n_trials, n)), base.uniform(-1, 1, (n_trials, 4)), np.zeros(n_trials), None)
    options_class, rule_class = (VPPSOOptions, VPPSORule) if method == "vppso" else (FOVPPSOOptions, FOVPPSORule)
    rule = rule_class(options_class(update_probability=probability, velocity_clamp=None), n, n_trials)
    n1 = rule.first_swarm_size
    assert n1 == n // 2
    rng = np.random.default_rng(1)
    changed_count = 0
    for _ in range(rounds):
        state.positions, state.velocities = x0.copy(), v0.copy()
        rule.move(state, t=1, max_iter=100, rng=rng)
        diff = state.velocities[:, :n1] != v0[:, :n1]
        changed = diff.any(axis=2)
        np.testing.assert_array_equal(changed, diff.all(axis=2))  # a particle's velocity changes as a whole
        np.testing.assert_array_equal(state.velocities[:, n1:], 0.0)
        changed_count += int(changed.sum())
    frequency = changed_count / (rounds * n_trials * n1)
    sigma = math.sqrt(probability * (1 - probability) / (rounds * n_trials * n1))
    assert abs(frequency - probability) < 5 * sigma  # 5σ ≈ 0.024


@pytest.mark.parametrize("probability", [0.0, 1.0])
def test_update_probability_extremes(probability: float) -> None:
    recorder = Recorder()
    minimize(recorder, box(3), method="vppso", n_particles=6, max_iter=5, rng=2,
             options={"update_probability": probability})
    first_swarm = recorder.positions(1)[:, 0, :3]  # (rounds, 3, D)
    moved = np.any(first_swarm[1:] != first_swarm[0], axis=(0, 2))
    # never updated: velocities stay 0 and the first swarm never moves; always updated: it moves
    assert (not moved.any()) if probability == 0.0 else moved.all()


# ------------------------------------------------------------------------------------------------ β trace


@pytest.mark.parametrize("rule", ["literal", "shortfall"])
def test_fovppso_beta_trace(rule: str) -> None:
    recorder = Recorder()
    options = {"beta_rule": rule, "threshold": 0.02, "window": 5, "minimum_beta": 0.3}
    result = minimize(recorder, box(5, -10, 10), method="fovppso", n_particles=10, max_iter=40, rng=4,
                      options=options)
    betas = result.beta_history
    assert betas.shape == (result.nit,) == (40,)
    assert betas[0] == 1.0
    assert np.all((betas >= 0.3) & (betas <= 1.0))
    assert np.unique(betas).size > 2  # it adapts
    f0 = recorder.outputs[0].min()
    series = [f0, *result.history]
    for t in range(result.nit):  # β of iteration t+1 comes from f_0 ... f_t
        assert betas[t] == pytest.approx(reference_beta(series[: t + 1], 0.02, 5, 0.3, rule), abs=1e-12)


def test_fovppso_beta_trace_per_trial() -> None:
    result = minimize_trials(sphere, box(4, -5, 5), n_trials=3, method="fovppso", n_particles=8, max_iter=30, rng=6,
                             options={"threshold": 0.5})
    assert result.beta_history.shape == (3, 30)
    np.testing.assert_array_equal(result.beta_history[:, 0], 1.0)
    assert np.all((result.beta_history >= 0.2) & (result.beta_history <= 1.0))
    assert not np.array_equal(result.beta_history[0], result.beta_history[1])  # each trial has its own β


@pytest.mark.parametrize("method", ["pso", "vppso"])
def test_pso_and_vppso_record_beta_one(method: str) -> None:
    result = minimize_trials(sphere, box(3), n_trials=2, method=method, n_particles=6, max_iter=7, rng=0)
    np.testing.assert_array_equal(result.beta_history, np.ones((2, 7)))


def test_fopso_records_alpha() -> None:
    constant = minimize(sphere, box(3), method="fopso", n_particles=6, max_iter=5, rng=0)
    np.testing.assert_allclose(constant.beta_history, 0.6)
    schedule = minimize(sphere, box(3), method="fopso", n_particles=6, max_iter=4, rng=0,
                        options={"alpha": (0.9, 0.5)})
    np.testing.assert_allclose(schedule.beta_history, [0.8, 0.7, 0.6, 0.5])  # α(t) = 0.9 - 0.4 t / 4


def test_first_finite_value_after_inf_drives_literal_beta_to_its_floor() -> None:
    calls = []

    def objective(x: NDArray[np.float64]) -> NDArray[np.float64]:
        calls.append(1)
        return np.full(x.shape[0], np.inf) if len(calls) == 1 else sphere(x)

    result = minimize(objective, box(3), method="fovppso", n_particles=6, max_iter=3, rng=0)
    # f_0 = inf, f_1 finite: I_1 = 1 -> A/threshold = 100 -> β = minimum_beta for iteration 2
    assert result.beta_history[0] == 1.0
    assert result.beta_history[1] == 0.2
    assert result.n_nonfinite == 6


# ------------------------------------------------------------------------------------------------ convergence


SPHERE_BUDGET = {"pso": 1500, "vppso": 1000, "fovppso": 1000, "fopso": 1000}  # PSO's w(t) needs a longer run


@pytest.mark.parametrize("method", ALL_METHODS)
def test_sphere_30d_converges(method: str) -> None:
    bounds = box(30, -100, 100)
    batch = minimize_trials(sphere, bounds, n_trials=4, method=method, max_iter=SPHERE_BUDGET[method], rng=12)
    assert np.all(batch.fun < 1e-3), batch.fun
    for seed in (1, 2):
        single = minimize(sphere, bounds, method=method, max_iter=SPHERE_BUDGET[method], rng=seed)
        assert single.fun < 1e-3
        assert single.success
        assert np.all(np.diff(single.history) <= 0)  # best-so-far never gets worse


@pytest.mark.parametrize("method", ["pso", "fopso"])
def test_shifted_sphere_pso_and_fopso(method: str) -> None:
    """PSO and FO-PSO converge on the shifted sphere wherever the box walls do not pin a coordinate.

    The documented boundary rule (clip the position, keep the velocity) lets a coordinate of the whole swarm
    stick to a wall when the shifted optimum lies near it (o is drawn in the central 80 % of the box): about
    half of the 30-D trials end with such a pinned coordinate. So this asserts that some trials reach 1e-3, that
    every trial that misses has a coordinate exactly on the wall, and that all other coordinates are converged.
    """
    for seed in (0, 1, 2):
        problem = make_problem("F1", 30, "shifted", seed=seed)
        result = minimize_trials(problem.objective(), problem.bounds, n_trials=8, method=method,
                                 max_iter=SPHERE_BUDGET[method], rng=seed)
        converged = result.fun < 1e-3
        on_wall = (result.x == problem.bounds[:, 0]) | (result.x == problem.bounds[:, 1])
        assert converged.any()
        assert np.all(on_wall[~converged].any(axis=1))
        assert np.all(np.abs(result.x - problem.optimum_x)[~on_wall] < 1e-2)


@pytest.mark.parametrize("method", ["vppso", "fovppso"])
def test_shifted_sphere_vppso_and_fovppso(method: str) -> None:
    """No false claim: the power inertia and the |gbest|-scaled second swarm are not translation-invariant.

    Observed at 1000 iterations: typically 3e-8 – 9e-8 (a floor set by the second swarm's step a(T) |gbest|^a(T) ≈
    a(T) ≈ 6e-5 per coordinate when gbest is away from the origin; on the classic sphere both reach exactly 0),
    with an occasional trial stuck far away (up to ~1e2). Asserted loosely: a good median, and every trial at least
    10x better than after its first iteration.
    """
    for seed in (0, 1):
        problem = make_problem("F1", 30, "shifted", seed=seed)
        result = minimize_trials(problem.objective(), problem.bounds, n_trials=4, method=method, max_iter=1000,
                                 rng=seed)
        assert np.all(result.fun < 0.1 * result.history[:, 0])
        assert np.median(result.fun) < 1e-3


def test_pso_and_fopso_are_translation_equivariant_vppso_is_not() -> None:
    offset = np.array([37.5, -12.25, 60.0, 5.5])
    bounds = box(4, -100, 100)

    def shifted(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return sphere(x - offset)

    for method in ("pso", "fopso", "vppso"):
        plain, moved = Recorder(), Recorder(shifted)
        minimize(plain, bounds, method=method, n_particles=8, max_iter=25, rng=9)
        minimize(moved, bounds + offset[:, None], method=method, n_particles=8, max_iter=25, rng=9)
        difference = np.abs(moved.positions(1) - offset - plain.positions(1)).max()
        if method == "vppso":
            assert difference > 1.0
        else:
            assert difference < 1e-6


# ------------------------------------------------------------------------------------------------ bounds, seeds, trials


@pytest.mark.parametrize("method", ALL_METHODS)
def test_positions_stay_inside_bounds_and_velocity_is_clamped(method: str) -> None:
    bounds = np.array([[-1.0, 1.0], [0.0, 10.0], [-0.5, 0.0]])  # unequal widths: per-dimension clamp

    def far_away(x: NDArray[np.float64]) -> NDArray[np.float64]:  # optimum outside the box pushes to the walls
        return np.sum((x - np.array([5.0, -20.0, 3.0])) ** 2, axis=1)

    recorder = Recorder(far_away)
    result = minimize_trials(recorder, bounds, n_trials=2, method=method, n_particles=8, max_iter=40, rng=3)
    positions = recorder.positions(2)
    assert np.all(positions >= bounds[:, 0]) and np.all(positions <= bounds[:, 1])
    assert np.all(result.x >= bounds[:, 0]) and np.all(result.x <= bounds[:, 1])
    np.testing.assert_allclose(result.x, [[1.0, 0.0, 0.0]] * 2)  # the nearest corner
    moving = slice(None) if method in ("pso", "fopso") else slice(0, 4)  # VPPSO: only the first swarm has velocity
    steps = np.abs(np.diff(positions[:, :, moving], axis=0))
    assert np.all(steps <= 0.1 * (bounds[:, 1] - bounds[:, 0]) + 1e-12)


@pytest.mark.parametrize("method", ALL_METHODS)
def test_same_seed_same_run_different_seed_different_run(method: str) -> None:
    def run(seed: int | np.random.Generator) -> OptimizeResult:
        return minimize(sphere, box(4), method=method, n_particles=6, max_iter=15, rng=seed)

    a, b, c = run(5), run(5), run(6)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.history, b.history)
    np.testing.assert_array_equal(a.beta_history, b.beta_history)
    assert a.fun == b.fun
    assert not np.array_equal(a.x, c.x)
    np.testing.assert_array_equal(run(np.random.default_rng(5)).x, a.x)  # a Generator seeds the same way

    def batch(seed: int) -> TrialsResult:
        return minimize_trials(sphere, box(4), n_trials=3, method=method, n_particles=6, max_iter=15, rng=seed)

    p, q, r = batch(5), batch(5), batch(6)
    np.testing.assert_array_equal(p.x, q.x)
    np.testing.assert_array_equal(p.history, q.history)
    np.testing.assert_array_equal(p.beta_history, q.beta_history)
    assert not np.array_equal(p.x, r.x)
    # one trial in a batch is a single run
    one = minimize_trials(sphere, box(4), n_trials=1, method=method, n_particles=6, max_iter=15, rng=5)
    np.testing.assert_array_equal(one.x[0], a.x)
    np.testing.assert_array_equal(one.history[0], a.history)


@pytest.mark.parametrize("method", ALL_METHODS)
def test_minimize_trials_result_shapes(method: str) -> None:
    recorder = Recorder()
    result = minimize_trials(recorder, box(3), n_trials=4, method=method, n_particles=5, max_iter=9, rng=1)
    assert isinstance(result, TrialsResult)
    assert result.n_trials == 4
    assert result.x.shape == (4, 3)
    assert result.fun.shape == result.success.shape == result.n_nonfinite.shape == (4,)
    assert result.history.shape == result.beta_history.shape == (4, 9)
    assert result.nit == 9 and result.nfev == 5 * 10
    assert result.method == method
    assert result.message == "Maximum number of iterations reached."
    assert result.success.all()
    np.testing.assert_array_equal(result.n_nonfinite, 0)
    assert all(x.shape == (20, 3) for x in recorder.inputs)  # (B * n, D) rows, one call per round
    assert len(recorder.inputs) == 10
    # trials are independent runs: each has its own initial swarm and its own outcome
    initial = recorder.positions(4)[0]
    assert all(not np.array_equal(initial[i], initial[j]) for i in range(4) for j in range(i))
    assert np.unique(result.fun).size == 4
    # fun is the best value each trial ever evaluated, history the running best per iteration
    values = recorder.values(4)
    np.testing.assert_allclose(result.fun, values.min(axis=(0, 2)))
    np.testing.assert_allclose(result.history, np.minimum.accumulate(values.min(axis=2), axis=0)[1:].T)
    np.testing.assert_allclose(sphere(result.x), result.fun)


def test_minimize_result_fields() -> None:
    result = minimize(sphere, box(3), method="pso", n_particles=7, max_iter=11, rng=0)
    assert isinstance(result, OptimizeResult)
    assert result.x.shape == (3,)
    assert isinstance(result.fun, float)
    assert result.nit == 11 and result.nfev == 7 * 12
    assert result.n_nonfinite == 0 and result.success
    assert result.history.shape == result.beta_history.shape == (11,)
    assert result.method == "pso"
    assert result.fun == result.history[-1] == pytest.approx(float(sphere(result.x)[0]))


def test_default_method_is_fovppso() -> None:
    assert minimize(sphere, box(2), n_particles=4, max_iter=2, rng=0).method == "fovppso"
    assert minimize_trials(sphere, box(2), n_trials=2, n_particles=4, max_iter=2, rng=0).method == "fovppso"


# ------------------------------------------------------------------------------------------------ non-finite values


def ragged(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sphere with holes: NaN, -inf and +inf on parts of the box."""
    values = sphere(x)
    values[x[:, 0] > 0.3] = np.nan
    values[(x[:, 0] <= 0.3) & (x[:, 1] > 0.4)] = -np.inf
    values[(x[:, 0] <= 0.3) & (x[:, 1] <= 0.4) & (x[:, 2] > 0.6)] = np.inf
    return values


@pytest.mark.parametrize("method", ALL_METHODS)
def test_non_finite_values_are_inf_never_best_and_counted(method: str) -> None:
    recorder = Recorder(ragged)
    result = minimize_trials(recorder, box(3), n_trials=2, method=method, n_particles=8, max_iter=12, rng=2)
    values = recorder.values(2)  # (rounds, B, n)
    bad = ~np.isfinite(values)
    assert bad.any()
    np.testing.assert_array_equal(result.n_nonfinite, bad.sum(axis=(0, 2)))
    finite_values = np.where(bad, np.inf, values)
    np.testing.assert_array_equal(result.fun, finite_values.min(axis=(0, 2)))
    assert np.all(np.isfinite(result.fun)) and result.success.all()
    np.testing.assert_allclose(ragged(result.x), result.fun)  # the best point is a finite one
    assert np.all(np.isfinite(result.history))

    single = minimize(ragged, box(3), method=method, n_particles=8, max_iter=12, rng=2)
    assert isinstance(single.n_nonfinite, int) and single.n_nonfinite > 0
    assert math.isfinite(single.fun) and single.success


@pytest.mark.parametrize("bad_value", [np.nan, np.inf, -np.inf])
def test_nothing_finite_means_no_success(bad_value: float) -> None:
    def objective(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.full(x.shape[0], bad_value)

    result = minimize(objective, box(2), method="pso", n_particles=4, max_iter=5, rng=0)
    assert not result.success
    assert result.fun == np.inf
    assert result.message == "No finite objective value was found."
    assert result.n_nonfinite == 4 * 6
    np.testing.assert_array_equal(result.history, np.inf)


def test_trials_without_a_finite_value_are_reported_per_trial() -> None:
    def objective(x: NDArray[np.float64]) -> NDArray[np.float64]:
        values = sphere(x)
        values[:5] = np.nan  # trial 0 is rows 0..4: never finite
        return values

    result = minimize_trials(objective, box(3), n_trials=2, method="fovppso", n_particles=5, max_iter=4, rng=0)
    np.testing.assert_array_equal(result.success, [False, True])
    np.testing.assert_array_equal(result.n_nonfinite, [5 * 5, 0])
    assert result.n_nonfinite.dtype == np.int64
    assert result.fun[0] == np.inf and np.isfinite(result.fun[1])
    assert result.message == "No finite objective value was found in 1 trials."
    np.testing.assert_array_equal(result.beta_history[0], 1.0)  # no finite progress: the literal β stays 1


def test_huge_finite_values_are_not_counted_as_non_finite() -> None:
    def objective(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.full(x.shape[0], 1e308)  # the row sum overflows, the values do not

    result = minimize(objective, box(2), method="vppso", n_particles=4, max_iter=3, rng=0)
    assert result.n_nonfinite == 0 and result.success and result.fun == 1e308


# ------------------------------------------------------------------------------------------------ callback


@pytest.mark.parametrize("method", ALL_METHODS)
def test_callback_sees_every_iteration(method: str) -> None:
    infos: list[IterationInfo] = []
    result = minimize(sphere, box(3), method=method, n_particles=6, max_iter=8, rng=1, callback=infos.append)
    assert [i.iteration for i in infos] == list(range(1, 9))
    assert all(isinstance(i, IterationInfo) for i in infos)
    assert [i.nfev for i in infos] == [6 * (t + 1) for t in range(1, 9)]
    np.testing.assert_array_equal([i.best_fun for i in infos], result.history)
    np.testing.assert_array_equal([i.beta for i in infos], result.beta_history)
    for info in infos:  # best_x is a snapshot, not a view that keeps changing
        assert info.best_x.shape == (3,)
        assert float(sphere(info.best_x)[0]) == pytest.approx(info.best_fun)


def test_callback_info_fields_are_plain_numbers_for_minimize() -> None:
    """The mission planner (mission/planning.py) records info.beta and info.best_fun as plain floats."""
    infos: list[IterationInfo] = []
    minimize(sphere, box(3), method="fovppso", n_particles=6, max_iter=3, rng=0, callback=infos.append)
    for info in infos:
        assert type(info.best_fun) is float
        assert type(info.beta) is float
        assert type(info.iteration) is int and type(info.nfev) is int
        assert isinstance(info.best_x, np.ndarray) and info.best_x.dtype == np.float64


def test_callback_returning_true_stops_minimize() -> None:
    seen: list[int] = []

    def stop_at_three(info: IterationInfo) -> bool:
        seen.append(info.iteration)
        return info.iteration == 3

    result = minimize(sphere, box(3), method="pso", n_particles=6, max_iter=50, rng=0, callback=stop_at_three)
    assert seen == [1, 2, 3]
    assert result.nit == 3 and result.nfev == 6 * 4
    assert result.history.shape == result.beta_history.shape == (3,)
    assert result.message == "Stopped by the callback after iteration 3."
    assert result.success


def test_callback_for_minimize_trials_gets_arrays_and_can_stop() -> None:
    infos: list[IterationInfo] = []

    def callback(info: IterationInfo) -> bool:
        infos.append(info)
        return info.iteration >= 4

    result = minimize_trials(sphere, box(3), n_trials=3, method="fovppso", n_particles=6, max_iter=50, rng=0,
                             callback=callback)
    assert len(infos) == 4 and result.nit == 4 and result.nfev == 6 * 5
    assert result.message == "Stopped by the callback after iteration 4."
    assert result.history.shape == (3, 4)
    for info in infos:
        assert info.best_x.shape == (3, 3)
        assert np.shape(info.best_fun) == (3,) and np.shape(info.beta) == (3,)
        np.testing.assert_allclose(sphere(info.best_x), info.best_fun)
    np.testing.assert_array_equal(np.stack([i.best_fun for i in infos], axis=1), result.history)
    np.testing.assert_array_equal(np.stack([i.beta for i in infos], axis=1), result.beta_history)


# ------------------------------------------------------------------------------------------------ objective contract


@pytest.mark.parametrize("method", ALL_METHODS)
def test_warm_start_rows_are_clipped_into_every_trial(method: str) -> None:
    x0 = np.array([[5.0, -0.5, 0.25], [0.1, 0.2, -7.0]])
    recorder = Recorder()
    minimize_trials(recorder, box(3), n_trials=2, method=method, n_particles=5, max_iter=2, rng=0, x0=x0)
    initial = recorder.positions(2)[0]
    for b in range(2):
        np.testing.assert_array_equal(initial[b, :2], [[1.0, -0.5, 0.25], [0.1, 0.2, -1.0]])
        assert not np.any(np.all(initial[b, 2:] == initial[b, :1], axis=1))  # the other rows are random
    single = Recorder()
    minimize(single, box(3), method=method, n_particles=5, max_iter=2, rng=0, x0=np.array([0.5, 0.5, 0.5]))
    np.testing.assert_array_equal(single.inputs[0][0], [0.5, 0.5, 0.5])  # one (D,) point is one row


def test_warm_start_at_the_optimum_is_kept_and_lands_in_the_first_swarm() -> None:
    optimum = np.array([0.3, -0.2, 0.45])
    for method in ("pso", "vppso", "fovppso", "fopso"):
        recorder = Recorder(shifted_sphere)
        result = minimize(recorder, box(3), method=method, n_particles=6, max_iter=5, rng=1, x0=optimum)
        assert result.fun == 0.0
        np.testing.assert_array_equal(result.history, 0.0)
        # row 0 is gbest and its own pbest with zero velocity: nothing pulls it (a second-swarm row would jump)
        np.testing.assert_array_equal(recorder.inputs[1][0], optimum)


def test_objective_input_is_read_only() -> None:
    def mutating(x: NDArray[np.float64]) -> NDArray[np.float64]:
        x[0, 0] = 0.0
        return sphere(x)

    for method in ALL_METHODS:
        with pytest.raises(ValueError, match="read-only"):
            minimize(mutating, box(2), method=method, n_particles=4, max_iter=2, rng=0)
        with pytest.raises(ValueError, match="read-only"):
            minimize_trials(mutating, box(2), n_trials=2, method=method, n_particles=4, max_iter=2, rng=0)


@pytest.mark.parametrize(
    "wrong",
    [lambda x: sphere(x)[:, None], lambda x: sphere(x)[:-1], lambda x: float(sphere(x).sum()), lambda x: x],
    ids=["column", "short", "scalar", "rows"],
)
def test_wrong_objective_output_shape_raises(wrong: Callable) -> None:
    with pytest.raises(ValueError, match="objective must return shape"):
        minimize(wrong, box(2), n_particles=4, max_iter=2, rng=0)
    with pytest.raises(ValueError, match=r"objective must return shape \(8,\)"):
        minimize_trials(wrong, box(2), n_trials=2, n_particles=4, max_iter=2, rng=0)


# ------------------------------------------------------------------------------------------------ argument validation


@pytest.mark.parametrize(
    "bounds",
    [[-1.0, 1.0], [[-1.0, 1.0, 2.0]], np.zeros((0, 2)), [[[-1.0, 1.0]]], [[-1.0, np.inf]], [[np.nan, 1.0]],
     [[1.0, 1.0]], [[-1.0, 1.0], [2.0, -2.0]]],
    ids=["1d", "three-columns", "empty", "3d", "inf", "nan", "low-equals-high", "low-above-high"],
)
def test_bad_bounds_raise(bounds: object) -> None:
    with pytest.raises(ValueError, match="bounds"):
        minimize(sphere, bounds, n_particles=4, max_iter=2)
    with pytest.raises(ValueError, match="bounds"):
        minimize_trials(sphere, bounds, n_trials=2, n_particles=4, max_iter=2)


@pytest.mark.parametrize(
    ("name", "value"),
    [("n_particles", 1), ("n_particles", 0), ("n_particles", 4.0), ("n_particles", True), ("n_particles", "4"),
     ("max_iter", 0), ("max_iter", -3), ("max_iter", 2.5), ("max_iter", False)],
)
def test_bad_budgets_raise(name: str, value: object) -> None:
    kwargs = {"n_particles": 4, "max_iter": 2, name: value}
    with pytest.raises(ValueError, match=name):
        minimize(sphere, box(2), **kwargs)
    with pytest.raises(ValueError, match=name):
        minimize_trials(sphere, box(2), n_trials=2, **kwargs)


@pytest.mark.parametrize("n_trials", [0, -1, 1.0, True, None])
def test_bad_n_trials_raise(n_trials: object) -> None:
    with pytest.raises(ValueError, match="n_trials"):
        minimize_trials(sphere, box(2), n_trials=n_trials, n_particles=4, max_iter=2)


def test_numpy_integers_are_accepted() -> None:
    result = minimize_trials(sphere, box(2), n_trials=np.int64(2), n_particles=np.int32(4), max_iter=np.int64(3))
    assert result.x.shape == (2, 2) and result.nit == 3


@pytest.mark.parametrize("method", ["PSO", "fo-vppso", "", "gradient"])
def test_unknown_method_raises(method: str) -> None:
    with pytest.raises(ValueError, match="unknown method"):
        minimize(sphere, box(2), method=method, n_particles=4, max_iter=2)


@pytest.mark.parametrize(
    ("method", "options"),
    [("pso", {"alpha": 0.5}), ("vppso", {"alpha": 0.3}), ("vppso", {"threshold": 0.1}), ("fovppso", {"memory": 4}),
     ("fovppso", {"beta": 0.5}), ("fopso", {"w": 0.7}), ("fopso", {"update_probability": 0.3})],
)
def test_unknown_option_names_raise(method: str, options: dict) -> None:
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['" + next(iter(options)) + r"'\]"):
        minimize(sphere, box(2), method=method, n_particles=4, max_iter=2, options=options)


@pytest.mark.parametrize(
    ("method", "name", "value"),
    [
        *[(m, "update_probability", v) for m in ("vppso", "fovppso") for v in (-0.1, 1.5, math.nan)],
        ("vppso", "b", 0.0), ("vppso", "b", -1.0), ("fovppso", "b", math.nan),
        ("vppso", "first_swarm_fraction", 0.0), ("vppso", "first_swarm_fraction", 1.2),
        ("fovppso", "first_swarm_fraction", -0.5),
        ("vppso", "inertia", "linear"), ("fovppso", "inertia", "Power"),
        ("vppso", "random_per", "dimension"), ("fovppso", "random_per", None),
        ("fovppso", "threshold", 0.0), ("fovppso", "threshold", -0.01), ("fovppso", "threshold", math.nan),
        ("fovppso", "window", 0), ("fovppso", "window", 2.5), ("fovppso", "window", True),
        ("fovppso", "minimum_beta", 0.0), ("fovppso", "minimum_beta", 1.5), ("fovppso", "minimum_beta", math.nan),
        ("fovppso", "beta_rule", "prose"), ("fovppso", "beta_rule", "Literal"),
        ("fopso", "alpha", 0.0), ("fopso", "alpha", 1.5), ("fopso", "alpha", -0.2), ("fopso", "alpha", (0.5, 0.0)),
        ("fopso", "alpha", (1.2, 0.5)), ("fopso", "alpha", math.nan),
        ("fopso", "memory", 0), ("fopso", "memory", 2.0), ("fopso", "memory", True),
        ("pso", "w", math.inf), ("pso", "w", (0.9, math.nan)),
        *[(m, c, v) for m in ALL_METHODS for c in ("c1", "c2") for v in (-1.0, math.nan)],
        *[(m, "velocity_clamp", v) for m in ALL_METHODS for v in (0.0, -0.1, math.nan)],
    ],
)
def test_bad_option_values_raise_naming_the_option(method: str, name: str, value: object) -> None:
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        minimize(sphere, box(2), method=method, n_particles=4, max_iter=2, options={name: value})
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        minimize_trials(sphere, box(2), n_trials=2, method=method, n_particles=4, max_iter=2, options={name: value})


@pytest.mark.parametrize(
    ("options_class", "name", "value"),
    [(VPPSOOptions, "update_probability", 2.0), (FOVPPSOOptions, "window", 0), (FOPSOOptions, "memory", -1),
     (PSOOptions, "c2", -0.5), (FOVPPSOOptions, "minimum_beta", -1.0)],
)
def test_option_classes_validate_on_construction(options_class: type, name: str, value: object) -> None:
    with pytest.raises(ValueError, match=name):
        options_class(**{name: value})


@pytest.mark.parametrize(("method", "name"), [("pso", "w"), ("fopso", "alpha")])
def test_wrong_length_schedule_raises_naming_the_option(method: str, name: str) -> None:
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        minimize(sphere, box(2), method=method, n_particles=4, max_iter=2, options={name: (0.9, 0.6, 0.3)})


def test_valid_option_values_are_accepted() -> None:
    cases = [
        ("pso", {"w": 0.7, "c1": 0.0, "c2": 1.0, "velocity_clamp": None}),
        ("vppso", {"update_probability": 0.0, "b": 1.0, "first_swarm_fraction": 1.0, "inertia": "scaled",
                   "random_per": "component", "velocity_clamp": 0.5}),
        ("fovppso", {"threshold": 1.0, "window": np.int64(1), "minimum_beta": 1.0, "beta_rule": "shortfall",
                     "first_swarm_fraction": 0.01}),
        ("fopso", {"alpha": 1.0, "memory": 1, "velocity_clamp": None}),
        ("fopso", {"alpha": (0.9, 0.1), "memory": np.int64(8)}),
    ]
    for method, options in cases:
        result = minimize(sphere, box(2), method=method, n_particles=4, max_iter=3, rng=0, options=options)
        assert result.nit == 3 and result.success
    pinned = minimize(sphere, box(2), method="fovppso", n_particles=4, max_iter=5, rng=0,
                      options={"minimum_beta": 1.0})
    np.testing.assert_array_equal(pinned.beta_history, 1.0)  # minimum_beta = 1 pins β


def test_options_instances_are_accepted_for_their_own_method_only() -> None:
    instances = {"pso": PSOOptions(w=0.6), "vppso": VPPSOOptions(update_probability=0.5),
                 "fovppso": FOVPPSOOptions(beta_rule="shortfall"), "fopso": FOPSOOptions(alpha=0.4)}
    for method, options in instances.items():
        minimize(sphere, box(2), method=method, n_particles=4, max_iter=2, rng=0, options=options)
        for other, wrong in instances.items():
            if other != method:
                with pytest.raises(ValueError, match="options"):
                    minimize(sphere, box(2), method=method, n_particles=4, max_iter=2, rng=0, options=wrong)
    with pytest.raises(ValueError, match="options"):
        minimize(sphere, box(2), method="pso", n_particles=4, max_iter=2, options=[("w", 0.5)])


def test_options_dict_and_instance_give_the_same_run() -> None:
    as_dict = minimize(sphere, box(3), method="vppso", n_particles=6, max_iter=6, rng=3,
                       options={"update_probability": 0.5, "random_per": "component"})
    as_instance = minimize(sphere, box(3), method="vppso", n_particles=6, max_iter=6, rng=3,
                           options=VPPSOOptions(update_probability=0.5, random_per="component"))
    np.testing.assert_array_equal(as_dict.x, as_instance.x)
    default = minimize(sphere, box(3), method="vppso", n_particles=6, max_iter=6, rng=3)
    assert not np.array_equal(default.x, as_dict.x)


@pytest.mark.parametrize(
    "x0",
    [np.zeros(3), np.zeros((1, 3)), np.zeros((5, 2)), np.zeros((0, 2)), np.zeros((1, 1, 2)), [np.nan, 0.0],
     [[0.0, 0.0], [np.inf, 0.0]]],
    ids=["wrong-D", "wrong-D-2d", "too-many-rows", "no-rows", "3d", "nan", "inf"],
)
def test_bad_x0_raises(x0: object) -> None:
    with pytest.raises(ValueError, match="x0"):
        minimize(sphere, box(2), n_particles=4, max_iter=2, x0=x0)
    with pytest.raises(ValueError, match="x0"):
        minimize_trials(sphere, box(2), n_trials=2, n_particles=4, max_iter=2, x0=x0)


# ---------------------------------------------------------------- boundary handling


def _state_outside() -> SwarmState:
    positions = np.array([[[1.5, 0.2], [-1.25, -3.5]]])  # one trial, two particles in [-1, 1]^2
    state = SwarmState.start(positions.copy(), np.zeros((1, 2)), None)
    state.velocities = np.array([[[0.8, 0.1], [-0.5, -0.9]]])
    return state


def test_boundary_rules_by_hand() -> None:
    from swarm_planner.optim.core import _confine

    clipped = _state_outside()
    _confine(clipped, -1.0, 1.0, "clip")
    np.testing.assert_array_equal(clipped.positions, [[[1.0, 0.2], [-1.0, -1.0]]])
    np.testing.assert_array_equal(clipped.velocities, [[[0.8, 0.1], [-0.5, -0.9]]])  # kept
    absorbed = _state_outside()
    _confine(absorbed, -1.0, 1.0, "absorb")
    np.testing.assert_array_equal(absorbed.positions, [[[1.0, 0.2], [-1.0, -1.0]]])
    np.testing.assert_array_equal(absorbed.velocities, [[[0.0, 0.1], [0.0, 0.0]]])
    reflected = _state_outside()
    _confine(reflected, np.array([-1.0, -1.0]), np.array([1.0, 1.0]), "reflect")
    np.testing.assert_array_equal(reflected.positions, [[[0.5, 0.2], [-0.75, 1.0]]])  # -3.5 -> 1.5 -> clipped
    np.testing.assert_array_equal(reflected.velocities, [[[-0.8, 0.1], [0.5, 0.9]]])


@pytest.mark.parametrize("boundary", ["absorb", "reflect"])
@pytest.mark.parametrize("method", ALL_METHODS)
def test_every_boundary_rule_keeps_the_swarm_inside(method: str, boundary: str) -> None:
    seen: list[NDArray[np.float64]] = []

    def objective(x: NDArray[np.float64]) -> NDArray[np.float64]:
        seen.append(x.copy())
        return sphere(x - 0.9)

    minimize_trials(objective, box(4), n_trials=3, method=method, n_particles=10, max_iter=30, rng=1,
                    boundary=boundary)
    everything = np.concatenate(seen)
    assert everything.min() >= -1.0 and everything.max() <= 1.0


def test_reflecting_walls_free_pso_on_a_shifted_sphere() -> None:
    problem = make_problem("F1", 100, "shifted", seed=4)
    runs = {b: minimize_trials(problem.objective(), problem.bounds, n_trials=8, method="pso", max_iter=1000, rng=0,
                               boundary=b) for b in ("clip", "reflect")}
    on_wall = np.isclose(np.abs(runs["clip"].x), 100.0).any(axis=1)
    assert on_wall.mean() >= 0.75  # at D = 100 clipping leaves coordinates on the wall in most trials
    assert np.median(runs["reflect"].fun) < 0.1 * np.median(runs["clip"].fun)


def test_unknown_boundary_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown boundary 'bounce'"):
        minimize(sphere, box(2), boundary="bounce")


# ---------------------------------------------------------------- options from text (command lines, ROS parameters)


def test_parse_options_converts_values_and_validates() -> None:
    from swarm_planner.optim import parse_options

    assert parse_options("fovppso", " inertia=scaled, threshold=0.02,window=5,velocity_clamp=none ") == {
        "inertia": "scaled", "threshold": 0.02, "window": 5, "velocity_clamp": None}
    assert parse_options("pso", "") == {}
    for method, text, message in [("fovppso", "inertia", "key=value"), ("fovppso", "alpha=0.5", "unknown option"),
                                  ("fovppso", "threshold=fast", "threshold .* must be a number"),
                                  ("vppso", "inertia=linear", "inertia"), ("ga", "c1=1", "unknown method")]:
        with pytest.raises(ValueError, match=message):
            parse_options(method, text)
