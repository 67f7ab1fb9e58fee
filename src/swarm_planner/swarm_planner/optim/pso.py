"""Classical global-best PSO, paper §5.1 (Eqs. 36–41).

Equation numbers of §5 are counted back from Eq. (45), the only one printed in our copy of the
paper: (36)–(37) the velocity/position vectors, (38) velocity, (39) position, (40) pbest, (41) gbest.

Choices (the paper gives no PSO settings): the inertia weight w decreases linearly from 0.9 to
0.4 over the run, w(t) = w_start + (w_end - w_start) t / T (Shi & Eberhart 1998, the schedule of
the inertia-weight PSO the comparison literature uses), or is constant if ``w`` is a single
number; c1 = c2 = 2 (Kennedy & Eberhart's original values, and VPPSO's, so that the three methods
differ only in their velocity rules); r1, r2 are drawn per particle and per dimension; velocities
start at zero and are clamped to ``velocity_clamp`` (default 0.1) times the box width per
dimension, as in the VPPSO reference code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .swarm import SwarmState, UpdateRule, attraction, check_acceleration, check_velocity_clamp


@dataclass(frozen=True)
class PSOOptions:
    """PSO settings: inertia w (number, or (start, end) linear schedule), c1, c2, velocity clamp."""

    w: float | tuple[float, float] = (0.9, 0.4)
    c1: float = 2.0
    c2: float = 2.0
    velocity_clamp: float | None = 0.1  # fraction of (high - low); None disables the clamp

    def __post_init__(self) -> None:
        schedule = np.asarray(self.w, dtype=float)
        if schedule.shape not in ((), (2,)):
            raise ValueError(f"w must be a number or a (start, end) pair, got {self.w!r}")
        schedule = np.broadcast_to(schedule, (2,))
        if not np.all(np.isfinite(schedule)):
            raise ValueError(f"w must be a finite number or a (start, end) pair, got {self.w}")
        object.__setattr__(self, "w", (float(schedule[0]), float(schedule[1])))
        check_acceleration(self.c1, self.c2)
        check_velocity_clamp(self.velocity_clamp)


def linear_inertia(t: int, max_iter: int, w_start: float, w_end: float) -> float:
    """Inertia weight w(t) of Eq. (38), linear from w_start (t = 0) to w_end (t = T)."""
    return w_start + (w_end - w_start) * t / max_iter


def pso_velocity(
    v: NDArray[np.float64],
    x: NDArray[np.float64],
    pbest: NDArray[np.float64],
    gbest: NDArray[np.float64],
    w: float,
    c1: float,
    c2: float,
    r1: NDArray[np.float64],
    r2: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Eq. (38): classical PSO velocity update w V + c1 r1 (Pbest - X) + c2 r2 (gbest - X)."""
    return w * v + attraction(x, pbest, gbest, c1, c2, r1, r2)


class PSORule(UpdateRule):
    """Eqs. (38)–(39) for all trials; draws r1 then r2 as one (2, B, n, D) block."""

    options: PSOOptions

    def move(self, state: SwarmState, t: int, max_iter: int, rng: np.random.Generator) -> None:
        """Eqs. (38)–(39): new velocities (clamped), then X(t+1) = X(t) + V(t+1)."""
        o = self.options
        assert isinstance(o.w, tuple)  # normalised to (start, end) by PSOOptions.__post_init__
        w = linear_inertia(t, max_iter, *o.w)
        r1, r2 = rng.random((2, *state.positions.shape))
        v = pso_velocity(
            state.velocities, state.positions, state.pbest_x, state.gbest_x[:, None], w, o.c1, o.c2, r1, r2
        )
        state.velocities = state.clamp(v)
        state.positions = state.positions + state.velocities
