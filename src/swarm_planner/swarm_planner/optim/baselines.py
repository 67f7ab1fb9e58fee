"""CMA-ES (pycma) and differential evolution (scipy) behind the same ``minimize`` interface.

They are the baselines a researcher would pick for a box-bounded black-box problem; both run on
the swarm methods' budget, ``n_particles · (max_iter + 1)`` objective evaluations (30 030 at the
paper's 30 particles × 1000 iterations), so every method of a campaign sees the same budget.

Choices, all documented in docs/design.md (choices where the paper is silent):

* **CMA-ES** is ``cma.CMAEvolutionStrategy`` (pycma, pinned) driven through ask/tell. It searches
  the unit cube mapped affinely onto the box (so one step size σ0 fits boxes of any aspect ratio),
  with pycma's own ``BoundTransform`` boundary handler on [0, 1]; start mean uniform in the cube
  (or the best row of ``x0``, whose rows are evaluated first); σ0 = 0.3 of the box width
  (pycma's advice: a quarter to a third of the domain); population λ = pycma's default
  4 + ⌊3 ln D⌋ (17 at D = 100) unless ``popsize`` is given. pycma's seed is drawn from the
  run's generator. Its tolerance-based termination criteria
  are switched off (this is a fixed-budget comparison); if pycma still stops (e.g. a degenerate
  covariance), it restarts from a fresh mean with the remaining budget. The last generation is
  evaluated only up to the budget and not told, so a run uses the budget exactly. pycma draws
  from numpy's global RandomState, which it seeds itself: runs are reproducible per process.
* **Differential evolution** is ``scipy.optimize.differential_evolution`` with ``vectorized=True``
  (``updating="deferred"``), ``polish=False``, scipy's default strategy ``best1bin``, dithered
  mutation (0.5, 1) and recombination 0.7, seeded from the run's generator. Its population is the
  swarm size (``popsize`` overrides it), drawn uniformly in the box by our generator (the rows of
  ``x0`` first; scipy's scaling to the unit cube and back may move them by
  round-off); ``maxiter`` is set so that population × (generations + 1) fills the budget, and
  ``tol = atol = 0`` so it never stops early on convergence of the population (if it does, it
  restarts). A population that does not divide the budget leaves the remainder unused.
* Evaluations are counted by the wrapper that every objective call passes through; non-finite
  values count as +inf and in ``n_nonfinite``, as for the swarms. ``history`` holds the best value
  after each round of ``n_particles`` evaluations (the swarms' iterations), so convergence curves
  share one axis; ``beta_history`` is 1.0 (integer-order methods). The callback is called after
  each completed round; returning True stops the run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

Objective = Callable[[NDArray[np.float64]], ArrayLike]


@dataclass(frozen=True)
class CMAESOptions:
    """CMA-ES settings: population λ (None: pycma's 4 + ⌊3 ln D⌋) and σ0 as a fraction of the box width."""

    popsize: int | None = None
    sigma0: float = 0.3

    def __post_init__(self) -> None:
        if self.popsize is not None and (isinstance(self.popsize, bool) or not isinstance(self.popsize, int)
                                         or self.popsize < 2):
            raise ValueError(f"popsize must be an integer >= 2 or None, got {self.popsize!r}")
        if isinstance(self.sigma0, bool) or not isinstance(self.sigma0, int | float) or not 0 < self.sigma0 <= 1:
            raise ValueError(f"sigma0 must be a number in (0, 1], got {self.sigma0!r}")


DE_STRATEGIES = ("best1bin", "best1exp", "rand1bin", "rand1exp", "rand2bin", "rand2exp", "randtobest1bin",
                 "randtobest1exp", "currenttobest1bin", "currenttobest1exp", "best2bin", "best2exp")


@dataclass(frozen=True)
class DEOptions:
    """Differential-evolution settings: population (None: the swarm size), strategy, mutation F, crossover CR."""

    popsize: int | None = None
    strategy: str = "best1bin"
    mutation: float | tuple[float, float] = (0.5, 1.0)
    recombination: float = 0.7

    def __post_init__(self) -> None:
        if self.popsize is not None and (isinstance(self.popsize, bool) or not isinstance(self.popsize, int)
                                         or self.popsize < 5):
            raise ValueError(f"popsize must be an integer >= 5 or None, got {self.popsize!r}")
        if self.strategy not in DE_STRATEGIES:
            raise ValueError(f"strategy must be one of {list(DE_STRATEGIES)}, got {self.strategy!r}")
        factors = np.asarray(self.mutation, dtype=float) if not isinstance(self.mutation, str) else np.array(np.nan)
        if factors.shape not in ((), (2,)) or not np.all((factors >= 0) & (factors <= 2)):
            raise ValueError(f"mutation must be a number or a (low, high) pair in [0, 2], got {self.mutation!r}")
        if factors.shape == (2,):
            object.__setattr__(self, "mutation", (float(factors[0]), float(factors[1])))
        if isinstance(self.recombination, bool) or not isinstance(self.recombination, int | float) \
                or not 0 <= self.recombination <= 1:
            raise ValueError(f"recombination must be a number in [0, 1], got {self.recombination!r}")


class BudgetExhausted(Exception):
    """Raised inside an optimizer's objective call when the run must stop (budget spent or callback)."""


@dataclass
class EvaluationLedger:
    """Every evaluation of one run: exact counts, the best point, best-so-far after each round."""

    objective: Objective
    low: NDArray[np.float64]
    high: NDArray[np.float64]
    round_size: int
    budget: int
    on_round: Callable[[int, NDArray[np.float64], float], bool | None] | None = None
    nfev: int = 0
    n_nonfinite: int = 0
    best_x: NDArray[np.float64] | None = None
    best_fun: float = math.inf
    round_best: list[float] = field(default_factory=list)  # best after round 0 (initial), 1, 2, ...
    stopped_by_callback: bool = False

    @property
    def remaining(self) -> int:
        """Evaluations left in the budget."""
        return self.budget - self.nfev

    def evaluate(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Objective of the rows of ``points`` (box coordinates), non-finite as +inf; counts and records them."""
        rows = points.view()
        rows.flags.writeable = False
        values = np.asarray(self.objective(rows), dtype=float)
        if values.shape != (rows.shape[0],):
            raise ValueError(f"objective must return shape ({rows.shape[0]},) for a swarm of shape {rows.shape}, "
                             f"got {values.shape}")
        finite = np.isfinite(values)
        if not finite.all():
            self.n_nonfinite += int(np.count_nonzero(~finite))
            values = np.where(finite, values, np.inf)
        running = np.minimum.accumulate(np.concatenate([[self.best_fun], values]))[1:]
        best = int(np.argmin(values))
        if values[best] < self.best_fun or self.best_x is None:
            self.best_fun, self.best_x = float(values[best]), np.array(points[best], dtype=float)
        first = self.nfev
        self.nfev += values.size
        for end in range((first // self.round_size + 1) * self.round_size, self.nfev + 1, self.round_size):
            self.round_best.append(float(running[end - first - 1]))
            completed = len(self.round_best) - 1
            if completed >= 1 and self.on_round is not None and self.on_round(completed, self.best_x, self.best_fun):
                self.stopped_by_callback = True
                raise BudgetExhausted
        return values


def run_cmaes(ledger: EvaluationLedger, options: CMAESOptions, generator: np.random.Generator,
              x0: NDArray[np.float64] | None) -> str:
    """CMA-ES ask/tell loop in the unit cube until the ledger's budget is spent; the stop message."""
    try:
        import cma  # imported on use: pycma loads in about a second
    except ImportError as error:  # not in rosdep: apt installs need pip (README)
        raise ValueError("method 'cmaes' needs pycma: pip install cma==4.6.0") from error

    width = ledger.high - ledger.low
    dim = width.size
    mean = None
    if x0 is not None:  # the warm start is evaluated (never lost) and its best row becomes the first mean
        seeds = x0[: ledger.remaining]
        mean = (seeds[int(np.argmin(ledger.evaluate(seeds)))] - ledger.low) / width
    restarts = 0
    settings = {"bounds": [0.0, 1.0], "verbose": -9, "tolfun": 0, "tolfunhist": 0, "tolx": 0,
                "tolstagnation": 2**62, "tolflatfitness": 2**62, "tolfunrel": 0, "tolxstagnation": False,
                "maxfevals": math.inf}
    if options.popsize is not None:
        settings["popsize"] = options.popsize
    while ledger.remaining > 0:
        start = generator.uniform(0.0, 1.0, dim) if mean is None else mean
        settings["seed"] = int(generator.integers(1, 2**31 - 1))
        strategy = cma.CMAEvolutionStrategy(start, options.sigma0, settings)
        mean = None
        while ledger.remaining > 0 and not strategy.stop():
            candidates = np.asarray(strategy.ask())
            count = min(len(candidates), ledger.remaining)
            values = ledger.evaluate(ledger.low + candidates[:count] * width)
            if count == len(candidates):
                strategy.tell(list(candidates), values.tolist())
        restarts += ledger.remaining > 0
    return "Evaluation budget spent." + (f" pycma stopped and was restarted {restarts} time(s)." if restarts else "")


def run_differential_evolution(ledger: EvaluationLedger, options: DEOptions, population: int,
                               generator: np.random.Generator, x0: NDArray[np.float64] | None) -> str:
    """scipy's vectorised differential evolution until the budget is spent; the stop message."""
    from scipy.optimize import differential_evolution

    size = options.popsize or population
    if size < 5:
        raise ValueError(f"method 'de' needs a population of at least 5 "
                         f"(n_particles or the popsize option), got {size}")
    bounds = np.column_stack([ledger.low, ledger.high])
    runs = 0
    while ledger.remaining >= size:
        initial = generator.uniform(ledger.low, ledger.high, (size, ledger.low.size))
        if x0 is not None and runs == 0:
            initial[: x0.shape[0]] = x0
        try:
            differential_evolution(
                lambda columns: ledger.evaluate(columns.T), bounds, strategy=options.strategy,
                maxiter=ledger.remaining // size - 1, popsize=1, init=initial, tol=0.0, atol=0.0,
                mutation=options.mutation, recombination=options.recombination, polish=False, vectorized=True,
                updating="deferred", rng=np.random.default_rng(generator.integers(2**63)))
        except RuntimeError as error:  # scipy wraps a ValueError of the objective (e.g. a wrong shape)
            if isinstance(error.__cause__, ValueError):
                raise error.__cause__ from None
            raise
        runs += 1
    unused = f" {ledger.remaining} evaluations unused (population {size} does not divide the budget)." \
        if ledger.remaining else ""
    return "Evaluation budget spent." + (f" Restarted {runs - 1} time(s)." if runs > 1 else "") + unused
