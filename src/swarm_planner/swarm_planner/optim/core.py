"""``minimize`` and ``minimize_trials``: the one loop that runs every method, for one or B trials.

Conventions (scipy.optimize.differential_evolution-like API, pyswarms-like vectorised objective):

* ``objective(X)`` receives the particles as rows of X, shape (n_particles, D) for one run and
  (B · n_particles, D) for B trials (trial b's particles are rows b·n … b·n + n - 1); X is
  read-only. It must return one value per row and treat rows independently. Non-finite values
  (NaN, ±inf) are treated as +inf — never accepted as a best — and counted in ``n_nonfinite``.
* Initialisation: positions uniform in ``bounds``, the first rows of every trial replaced by
  ``x0`` (warm start, clipped to the bounds); velocities zero; one evaluation round. Then, per
  iteration t = 1 … T: the method moves the swarm, positions outside the box are brought back by
  ``boundary``, the swarm is evaluated, personal/global bests are updated, and the method may
  adapt (FO-VPPSO's β). Each method clamps velocities to ``velocity_clamp`` times the box width.
* ``boundary``: "clip" (default; the VPPSO reference code's rule: clip the position, keep the
  velocity), "absorb" (clip, and zero the velocity components that left the box) or "reflect"
  (mirror the position at the wall, reverse those velocity components, then clip). With "clip",
  particles that overshoot stay on the wall and, at high D, the swarm often converges with some
  coordinates on a wall (see the boundary table in docs/results-optimizers.md); the other two counter that.
* All randomness comes from one ``numpy.random.Generator`` built from ``rng``: same seed, same run.
  A batch draws every random block for all B trials at once (leading trial axis), so trial b of
  ``minimize_trials(…, n_trials=B, rng=s)`` is reproducible but differs from ``minimize(…, rng=s)``.
* The baselines "cmaes" and "de" (:mod:`.baselines`) take the same arguments and the same budget,
  n_particles · (max_iter + 1) evaluations; ``boundary`` does not apply to them.
* ``callback(info)`` gets an :class:`~.result.IterationInfo` after every iteration; returning True
  stops the run (``message`` says so). ``success`` is False only if no finite objective value was
  ever seen.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .baselines import BudgetExhausted, CMAESOptions, DEOptions, EvaluationLedger, run_cmaes, run_differential_evolution
from .fopso import FOPSOOptions, FOPSORule
from .fovppso import FOVPPSOOptions, FOVPPSORule
from .pso import PSOOptions, PSORule
from .result import IterationInfo, OptimizeResult, TrialsResult
from .swarm import SwarmState, UpdateRule, clip_in_place, compact_bound
from .vppso import VPPSOOptions, VPPSORule

Objective = Callable[[NDArray[np.float64]], ArrayLike]
Progress = Callable[[int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], bool | None]
MethodOptions = PSOOptions | VPPSOOptions | FOVPPSOOptions | FOPSOOptions | CMAESOptions | DEOptions

BOUNDARIES = ("clip", "absorb", "reflect")
METHOD_NAMES = {"pso": "PSO", "vppso": "VPPSO", "fovppso": "FO-VPPSO", "fopso": "FO-PSO", "cmaes": "CMA-ES",
                "de": "DE"}  # for tables and figures

SWARM_RULES: dict[str, tuple[type[MethodOptions], type[UpdateRule]]] = {
    "pso": (PSOOptions, PSORule),
    "vppso": (VPPSOOptions, VPPSORule),
    "fovppso": (FOVPPSOOptions, FOVPPSORule),
    "fopso": (FOPSOOptions, FOPSORule),
}
BASELINES: dict[str, type[MethodOptions]] = {"cmaes": CMAESOptions, "de": DEOptions}  # see .baselines
METHODS: dict[str, type[MethodOptions]] = {name: rule[0] for name, rule in SWARM_RULES.items()} | BASELINES
SWARM_METHODS = tuple(SWARM_RULES)  # the particle swarms (velocity rules of .pso, .vppso, .fovppso, .fopso)


def _check_bounds(bounds: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    box = np.asarray(bounds, dtype=float)
    if box.ndim != 2 or box.shape[1] != 2 or box.shape[0] < 1:
        raise ValueError(f"bounds must have shape (D, 2) of [low, high] rows, got shape {box.shape}")
    if not np.all(np.isfinite(box)):
        raise ValueError("bounds must be finite")
    low, high = box[:, 0].copy(), box[:, 1].copy()
    bad = np.flatnonzero(low >= high)
    if bad.size:
        raise ValueError(f"bounds need low < high in every dimension; violated in dimensions {bad.tolist()}")
    return low, high


def _check_count(name: str, value: int, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _build_options(method: str, options: Mapping[str, Any] | MethodOptions | None) -> MethodOptions:
    options_class = METHODS[method]
    if options is None:
        return options_class()
    if isinstance(options, options_class):
        return options
    if not isinstance(options, Mapping):
        raise ValueError(f"options for {method!r} must be a dict or {options_class.__name__}")
    known = {f.name for f in dataclasses.fields(options_class)}
    unknown = sorted(set(options) - known)
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for method {method!r}; valid: {sorted(known)}")
    try:
        return options_class(**options)
    except TypeError as error:  # e.g. a string where a number belongs
        raise ValueError(f"options for {method!r}: {error}") from None


def parse_options(method: str, text: str) -> dict[str, Any]:
    """Method options from "key=value,key=value" text (numbers, strings, "none"); validated, ValueError naming the key.

    This is how command lines and ROS string parameters carry optimizer settings, e.g.
    ``parse_options("fovppso", "inertia=scaled,beta_rule=shortfall")``.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {sorted(METHODS)}")
    options: dict[str, Any] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, sep, raw = (piece.strip() for piece in item.partition("="))
        if not sep or not key or not raw:
            raise ValueError(f"optimizer option {item!r} must be key=value")
        options[key] = _option_value(raw)
    numeric = {f.name for f in dataclasses.fields(METHODS[method]) if isinstance(f.default, int | float | tuple)
               or f.name == "popsize"}
    for key, value in options.items():
        if key in numeric and isinstance(value, str):
            raise ValueError(f"optimizer option {key} of {method!r} must be a number, got {value!r}")
    _build_options(method, options)
    return options


def _option_value(raw: str) -> Any:
    if raw.lower() == "none":
        return None
    for convert in (int, float):
        try:
            return convert(raw)
        except ValueError:
            pass
    return raw


def _initial_positions(
    low: NDArray, high: NDArray, shape: tuple[int, int], x0: ArrayLike | None, rng: np.random.Generator
) -> NDArray[np.float64]:
    n_trials, n_particles = shape
    positions = rng.uniform(low, high, size=(n_trials, n_particles, low.size))
    seeds = _check_x0(x0, low, high, n_particles)
    if seeds is not None:
        positions[:, : seeds.shape[0]] = seeds
    return positions


def _check_x0(x0: ArrayLike | None, low: NDArray, high: NDArray, n_particles: int) -> NDArray[np.float64] | None:
    """The warm-start rows (m, D), m <= n_particles, clipped to the box; ValueError if malformed."""
    if x0 is None:
        return None
    seeds = np.atleast_2d(np.asarray(x0, dtype=float))
    if seeds.ndim != 2 or seeds.shape[1] != low.size or not 1 <= seeds.shape[0] <= n_particles:
        raise ValueError(
            f"x0 must have shape (m, {low.size}) with 1 <= m <= n_particles={n_particles}, got {np.shape(x0)}"
        )
    if not np.all(np.isfinite(seeds)):
        raise ValueError("x0 must be finite")
    return np.clip(seeds, low, high)


def _evaluate(objective: Objective, positions: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray | None]:
    """Objective of every particle of every trial as (B, n), and the non-finite count per trial (None: 0)."""
    n_trials, n_particles, dim = positions.shape
    rows = positions.reshape(n_trials * n_particles, dim).view()
    rows.flags.writeable = False
    values = np.asarray(objective(rows), dtype=float)
    if values.shape != (rows.shape[0],):
        raise ValueError(
            f"objective must return shape ({rows.shape[0]},) for a swarm of shape {rows.shape}, got {values.shape}"
        )
    values = values.reshape(n_trials, n_particles)
    finite = np.isfinite(values)
    if finite.all():
        return values, None
    return np.where(finite, values, np.inf), np.count_nonzero(~finite, axis=1)


def _confine(state: SwarmState, low: NDArray | float, high: NDArray | float, boundary: str) -> None:
    """Bring positions back into [low, high] by the ``boundary`` rule (in place)."""
    if boundary == "clip":
        clip_in_place(state.positions, low, high)
        return
    above, below = state.positions > high, state.positions < low
    outside = above | below
    if not outside.any():
        return
    if boundary == "absorb":
        state.velocities[outside] = 0.0
    else:
        state.positions = np.where(above, 2.0 * high - state.positions,
                                   np.where(below, 2.0 * low - state.positions, state.positions))
        state.velocities[outside] *= -1.0
    clip_in_place(state.positions, low, high)


@dataclasses.dataclass
class _Run:
    x: NDArray[np.float64]  # (B, D)
    fun: NDArray[np.float64]  # (B,)
    nit: int
    nfev: int
    n_nonfinite: NDArray[np.int64]
    message: str
    history: NDArray[np.float64]  # (B, nit)
    beta_history: NDArray[np.float64]  # (B, nit)


def _run(
    objective: Objective,
    bounds: ArrayLike,
    method: str,
    n_particles: int,
    max_iter: int,
    n_trials: int,
    rng: np.random.Generator | int | None,
    x0: ArrayLike | None,
    on_iteration: Progress | None,
    options: Mapping[str, Any] | MethodOptions | None,
    boundary: str,
) -> _Run:
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {sorted(METHODS)}")
    if boundary not in BOUNDARIES:
        raise ValueError(f"unknown boundary {boundary!r}; choose one of {list(BOUNDARIES)}")
    low, high = _check_bounds(bounds)
    n_particles = _check_count("n_particles", n_particles, 2)
    max_iter = _check_count("max_iter", max_iter, 1)
    n_trials = _check_count("n_trials", n_trials, 1)
    settings = _build_options(method, options)
    generator = np.random.default_rng(rng)
    if method in BASELINES:
        if on_iteration is not None and n_trials > 1:
            raise ValueError(f"callback is not supported by minimize_trials for {method!r} (its trials run "
                             "one after another); use minimize")
        return _run_baseline(objective, low, high, method, n_particles, max_iter, n_trials, generator,
                             _check_x0(x0, low, high, n_particles), on_iteration, settings)

    assert not isinstance(settings, CMAESOptions | DEOptions)  # a swarm method from here on
    positions = _initial_positions(low, high, (n_trials, n_particles), x0, generator)
    limit = None if settings.velocity_clamp is None else compact_bound(settings.velocity_clamp * (high - low))
    fitness, bad = _evaluate(objective, positions)
    n_nonfinite = np.zeros(n_trials, dtype=np.int64) if bad is None else bad
    state = SwarmState.start(positions, fitness, limit)
    rule = SWARM_RULES[method][1](settings, n_particles, n_trials)

    best_so_far = np.empty((n_trials, max_iter + 1))  # f_0 (initial swarm), f_1, ..., f_T
    best_so_far[:, 0] = state.gbest_f
    betas = np.empty((n_trials, max_iter))
    nit = 0
    message = "Maximum number of iterations reached."
    lowest, highest = compact_bound(low), compact_bound(high)
    while nit < max_iter:
        nit += 1
        rule.move(state, nit, max_iter, generator)
        betas[:, nit - 1] = rule.beta
        _confine(state, lowest, highest, boundary)
        state.fitness, bad = _evaluate(objective, state.positions)
        if bad is not None:
            n_nonfinite += bad
        state.update_bests()
        best_so_far[:, nit] = state.gbest_f
        rule.observe(best_so_far[:, : nit + 1])
        if on_iteration is not None and on_iteration(nit, state.gbest_x, state.gbest_f, betas[:, nit - 1]):
            message = f"Stopped by the callback after iteration {nit}."
            break
    return _Run(state.gbest_x, state.gbest_f, nit, n_particles * (nit + 1), n_nonfinite, message,
                best_so_far[:, 1 : nit + 1].copy(), betas[:, :nit].copy())


def _run_baseline(
    objective: Objective,
    low: NDArray[np.float64],
    high: NDArray[np.float64],
    method: str,
    n_particles: int,
    max_iter: int,
    n_trials: int,
    generator: np.random.Generator,
    x0: NDArray[np.float64] | None,
    on_iteration: Progress | None,
    settings: MethodOptions,
) -> _Run:
    """CMA-ES or DE (see .baselines) on the swarms' budget, the trials one after another."""
    budget = n_particles * (max_iter + 1)
    x, fun = np.empty((n_trials, low.size)), np.empty(n_trials)
    nfev, n_nonfinite = np.empty(n_trials, dtype=np.int64), np.empty(n_trials, dtype=np.int64)
    histories, messages = [], set()
    def on_round(completed: int, best_x: NDArray, best_fun: float) -> bool | None:
        assert on_iteration is not None  # passed to the ledger only then
        return on_iteration(completed, best_x[None], np.array([best_fun]), np.ones(1))  # one trial only

    for trial, trial_generator in enumerate(generator.spawn(n_trials)):
        ledger = EvaluationLedger(objective, low, high, n_particles, budget,
                                  None if on_iteration is None else on_round)
        try:
            if method == "cmaes":
                assert isinstance(settings, CMAESOptions)
                message = run_cmaes(ledger, settings, trial_generator, x0)
            else:
                assert isinstance(settings, DEOptions)
                message = run_differential_evolution(ledger, settings, n_particles, trial_generator, x0)
        except BudgetExhausted:
            message = f"Stopped by the callback after iteration {len(ledger.round_best) - 1}."
        x[trial], fun[trial] = ledger.best_x, ledger.best_fun
        nfev[trial], n_nonfinite[trial] = ledger.nfev, ledger.n_nonfinite
        rounds = np.asarray(ledger.round_best[1:])
        if not ledger.stopped_by_callback:  # rounds left unfilled by an unused remainder keep the final best
            rounds = np.concatenate([rounds, np.full(max_iter - rounds.size, ledger.best_fun)])
        histories.append(rounds)
        messages.add(message)
    history = np.stack(histories)
    return _Run(x, fun, history.shape[1], int(nfev.max()), n_nonfinite, " ".join(sorted(messages)),
                history, np.ones_like(history))


def minimize(
    objective: Objective,
    bounds: ArrayLike,
    *,
    method: str = "fovppso",
    n_particles: int = 30,
    max_iter: int = 200,
    rng: np.random.Generator | int | None = None,
    x0: ArrayLike | None = None,
    callback: Callable[[IterationInfo], bool | None] | None = None,
    options: Mapping[str, Any] | MethodOptions | None = None,
    boundary: str = "clip",
) -> OptimizeResult:
    """Minimise a vectorised ``objective`` over the box ``bounds`` with one particle swarm.

    Args:
        objective: X (n_particles, D) -> (n_particles,) values; non-finite values count as +inf.
        bounds: (D, 2) array-like of [low, high] per dimension, low < high.
        method: "fovppso" (default), "vppso", "pso", "fopso", or the baselines "cmaes" and "de"
            (pycma / scipy, on the same budget of n_particles * (max_iter + 1) evaluations).
        n_particles: swarm size N >= 2.
        max_iter: iterations T >= 1 after the initial evaluation.
        rng: seed or Generator for every random draw.
        x0: optional (m, D) initial particles (m <= n_particles) seeding the swarm.
        callback: called with an IterationInfo after every iteration; return True to stop.
        options: method settings, a dict of field names of (or an instance of) PSOOptions,
            VPPSOOptions, FOVPPSOOptions, FOPSOOptions, CMAESOptions or DEOptions.
        boundary: "clip" (default), "absorb" or "reflect": how positions leaving the box return
            (swarms only; CMA-ES and DE keep to the box by their own rules).
    Raises:
        ValueError: naming the argument, for bad bounds, budgets, x0, method or options.
    """

    def on_iteration(nit: int, best_x: NDArray, best_fun: NDArray, beta: NDArray) -> bool | None:
        assert callback is not None  # passed on only then
        return callback(IterationInfo(nit, best_x[0].copy(), float(best_fun[0]), float(beta[0]),
                                      n_particles * (nit + 1)))

    run = _run(objective, bounds, method, n_particles, max_iter, 1, rng, x0,
               None if callback is None else on_iteration, options, boundary)
    found = bool(np.isfinite(run.fun[0]))
    return OptimizeResult(
        x=run.x[0].copy(),
        fun=float(run.fun[0]),
        nit=run.nit,
        nfev=run.nfev,
        n_nonfinite=int(run.n_nonfinite[0]),
        success=found,
        message=run.message if found else "No finite objective value was found.",
        history=run.history[0],
        beta_history=run.beta_history[0],
        method=method,
    )


def minimize_trials(
    objective: Objective,
    bounds: ArrayLike,
    *,
    n_trials: int,
    method: str = "fovppso",
    n_particles: int = 30,
    max_iter: int = 200,
    rng: np.random.Generator | int | None = None,
    x0: ArrayLike | None = None,
    callback: Callable[[IterationInfo], bool | None] | None = None,
    options: Mapping[str, Any] | MethodOptions | None = None,
    boundary: str = "clip",
) -> TrialsResult:
    """Run ``n_trials`` independent swarms on the same problem as one batched array computation.

    Arguments as for :func:`minimize`; ``objective`` receives all trials' particles stacked as
    (n_trials · n_particles, D) rows. The callback's IterationInfo carries (B, D) / (B,) arrays.
    CMA-ES and DE run their trials one after another (objective calls carry one trial's
    candidates), each from a generator spawned from ``rng``; they take no callback here.
    """

    def on_iteration(nit: int, best_x: NDArray, best_fun: NDArray, beta: NDArray) -> bool | None:
        assert callback is not None  # passed on only then
        return callback(IterationInfo(nit, best_x.copy(), best_fun.copy(), beta.copy(), n_particles * (nit + 1)))

    run = _run(objective, bounds, method, n_particles, max_iter, n_trials, rng, x0,
               None if callback is None else on_iteration, options, boundary)
    found = np.isfinite(run.fun)
    return TrialsResult(
        x=run.x.copy(),
        fun=run.fun.copy(),
        nit=run.nit,
        nfev=run.nfev,
        n_nonfinite=run.n_nonfinite,
        success=found,
        message=run.message if found.all() else f"No finite objective value was found in {int((~found).sum())} trials.",
        history=run.history,
        beta_history=run.beta_history,
        method=method,
    )
