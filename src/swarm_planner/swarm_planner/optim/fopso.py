"""Fractional-order PSO with Grünwald–Letnikov velocity memory (Pires et al. 2010), method "fopso".

E. J. S. Pires, J. A. T. Machado, P. B. de Moura Oliveira, J. B. Cunha, L. Mendes, "Particle swarm
optimization with fractional-order velocity", Nonlinear Dynamics 61 (2010). The classic meaning
of "fractional-order PSO", here as a fourth method so that FO-VPPSO's adaptive exponent can be
compared with it. The inertia term w V(t) of PSO becomes the truncated GL fractional derivative
of order α of the velocity:

    V(t+1) = sum_{k=1..M} c_k(α) V(t+1-k) + c1 r1 (Pbest - X) + c2 r2 (gbest - X),
    c_k(α) = (-1)^(k+1) binom(α, k) = α, α(1-α)/2, α(1-α)(2-α)/6, α(1-α)(2-α)(3-α)/24, …

Choices: memory M = 4 (Pires et al.'s truncation); velocities before the start are zero; the
memory holds the realised (clamped) velocities; α = 0.6 constant by default (a mid value of the
range Pires et al. explored; a (start, end) pair gives a linear schedule like PSO's w); c1 = c2 =
2, r1, r2 per particle and dimension and the velocity clamp as in :mod:`.pso`. The run records α
as its fractional order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .pso import linear_inertia
from .swarm import SwarmState, UpdateRule, attraction, check_acceleration, check_velocity_clamp


@dataclass(frozen=True)
class FOPSOOptions:
    """FO-PSO settings: order α (number or (start, end) schedule), memory M, c1, c2, velocity clamp."""

    alpha: float | tuple[float, float] = 0.6
    memory: int = 4
    c1: float = 2.0
    c2: float = 2.0
    velocity_clamp: float | None = 0.1

    def __post_init__(self) -> None:
        schedule = np.asarray(self.alpha, dtype=float)
        if schedule.shape not in ((), (2,)):
            raise ValueError(f"alpha must be a number or a (start, end) pair, got {self.alpha!r}")
        schedule = np.broadcast_to(schedule, (2,))
        if not np.all((schedule > 0) & (schedule <= 1)):
            raise ValueError(f"alpha must be in (0, 1] (a number or a (start, end) pair), got {self.alpha}")
        object.__setattr__(self, "alpha", (float(schedule[0]), float(schedule[1])))
        if isinstance(self.memory, bool) or not isinstance(self.memory, int | np.integer) or self.memory < 1:
            raise ValueError(f"memory must be an integer >= 1, got {self.memory!r}")
        check_acceleration(self.c1, self.c2)
        check_velocity_clamp(self.velocity_clamp)


def gl_coefficients(alpha: float, memory: int) -> NDArray[np.float64]:
    """Grünwald–Letnikov weights c_k = (-1)^(k+1) binom(α, k), k = 1..memory, by c_{k+1} = c_k (k - α)/(k + 1)."""
    coefficients = [alpha]
    for k in range(1, memory):
        coefficients.append(coefficients[-1] * (k - alpha) / (k + 1))
    return np.array(coefficients)


def fractional_velocity_memory(
    velocity_memory: NDArray[np.float64], alpha: float, newest: int = 0
) -> NDArray[np.float64]:
    """GL inertia sum_k c_k(α) V(t+1-k) of a (M, ...) ring of velocities: V(t) at ``newest``, V(t-1) after it."""
    depth = velocity_memory.shape[0]
    coefficients = gl_coefficients(alpha, depth)
    weights = np.concatenate((coefficients, coefficients))[depth - newest : 2 * depth - newest]  # c[(j - newest) % M]
    return (weights @ velocity_memory.reshape(depth, -1)).reshape(velocity_memory.shape[1:])


class FOPSORule(UpdateRule):
    """FO-PSO: GL velocity memory instead of the inertia weight; draws r1, r2 as one (2, B, n, D) block."""

    options: FOPSOOptions

    def __init__(self, options: FOPSOOptions, n_particles: int, n_trials: int) -> None:
        super().__init__(options, n_particles, n_trials)
        self._memory: NDArray[np.float64] | None = None  # (M, B·n·D) ring of the last M velocities

    def move(self, state: SwarmState, t: int, max_iter: int, rng: np.random.Generator) -> None:
        """V(t+1) from the GL memory and the attraction terms (clamped), then X(t+1) = X(t) + V(t+1)."""
        o = self.options
        assert isinstance(o.alpha, tuple)  # normalised to (start, end) by FOPSOOptions.__post_init__
        alpha = linear_inertia(t, max_iter, *o.alpha)
        self.beta = np.full(state.positions.shape[0], alpha)
        if self._memory is None:
            self._memory = np.zeros((o.memory, state.velocities.size))
        newest = (1 - t) % o.memory  # V(t) here, V(t-1) in the next slot (mod M), … (no copying of the ring)
        self._memory[newest] = state.velocities.ravel()
        inertia = fractional_velocity_memory(self._memory, alpha, newest).reshape(state.velocities.shape)
        r1, r2 = rng.random((2, *state.positions.shape))
        v = inertia + attraction(
            state.positions, state.pbest_x, state.gbest_x[:, None], o.c1, o.c2, r1, r2
        )
        state.velocities = state.clamp(v)
        state.positions = state.positions + state.velocities
