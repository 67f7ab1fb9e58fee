"""Mountain terrain as a sum of 2-D Gaussian peaks (paper §2.2, Eq. 2).

The paper's Table 2 gives, per peak, an altitude A_i, a centre (X_i, Y_i) and a "slope decrease"
along x and y; we read the slope decrease as the standard deviation sigma of Eq. (2). Peaks are
summed (the paper says so), over a flat ground at z = 0. All lengths in metres.

Peak cutoff (choice, optional; absent in the paper's scenarios): with ``cutoff = c`` (in sigmas),
the model is by definition

    z = sum_i A_i exp(-d_i^2 / 2) [d_i^2 <= c^2],   d_i^2 = ((x-X_i)/sx_i)^2 + ((y-Y_i)/sy_i)^2,

i.e. peak i contributes exactly 0 at points whose normalized squared distance d_i^2 exceeds c^2
(computed in floating point in this order). The gradient is the sum of the gradients of the
contributing peaks. The dropped value is below A_i exp(-c^2 / 2) per peak: at c = 6 below
A_i e^-18, ~2e-5 m for a 1200 m peak. ``cutoff = None`` is Eq. (2) exactly, every peak everywhere
(the code path of the paper scenarios). With a cutoff, a batch of points (n, ...) is evaluated by
groups (one per leading index; a 0-D or 1-D input is one group): only the (group, peak) pairs
whose cutoff box [X_i ± c sx_i] x [Y_i ± c sy_i] reaches the group's bounding box are evaluated,
so a path near a few peaks costs a few peaks. The result equals the definition above up to the
order of summation.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

_BOX_MARGIN = 1e-6  # relative widening of the cutoff boxes, so that rounding never drops a contributing pair


@dataclass(frozen=True)
class GaussianTerrain:
    """Terrain z = sum_i A_i exp(-(x-X_i)^2 / (2 sx_i^2) - (y-Y_i)^2 / (2 sy_i^2)).

    ``cutoff`` (sigmas, > 0): peak i counts only where its normalized squared distance is <= cutoff^2
    (module docstring); None = every peak everywhere.
    """

    amplitudes: NDArray[np.float64]  # (P,) m
    centres: NDArray[np.float64]  # (P, 2) m
    sigmas: NDArray[np.float64]  # (P, 2) m
    cutoff: float | None = None  # in sigmas; None = exact Eq. (2) over all peaks
    _box_low: NDArray[np.float64] = field(init=False, repr=False, compare=False)  # (P, 2) cutoff boxes
    _box_high: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        amplitudes = np.asarray(self.amplitudes, dtype=float).reshape(-1)
        centres = np.asarray(self.centres, dtype=float).reshape(-1, 2)
        sigmas = np.asarray(self.sigmas, dtype=float).reshape(-1, 2)
        if not (len(amplitudes) == len(centres) == len(sigmas)):
            raise ValueError("terrain: amplitudes, centres and sigmas must have the same number of peaks")
        if np.any(sigmas <= 0):
            raise ValueError("terrain: every sigma must be > 0")
        object.__setattr__(self, "amplitudes", amplitudes)
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "sigmas", sigmas)
        reach = np.full_like(sigmas, np.inf)
        if self.cutoff is not None:
            if isinstance(self.cutoff, bool) or not isinstance(self.cutoff, numbers.Real):
                raise ValueError(f"terrain: cutoff must be a number of sigmas or None, got {self.cutoff!r}")
            cutoff = float(self.cutoff)
            if not (math.isfinite(cutoff) and cutoff > 0):
                raise ValueError(f"terrain: cutoff must be finite and > 0 (sigmas), got {cutoff:g}")
            object.__setattr__(self, "cutoff", cutoff)
            reach = cutoff * (1.0 + _BOX_MARGIN) * sigmas
        object.__setattr__(self, "_box_low", centres - reach)
        object.__setattr__(self, "_box_high", centres + reach)

    def _peak_values(self, x: NDArray, y: NDArray) -> NDArray:
        """Eq. (2): value of every Gaussian peak at (x, y); shape x.shape + (P,). In place, for speed."""
        exponent = x[..., None] - self.centres[:, 0]
        exponent /= self.sigmas[:, 0]
        exponent *= exponent
        dy = y[..., None] - self.centres[:, 1]
        dy /= self.sigmas[:, 1]
        dy *= dy
        exponent += dy
        exponent *= -0.5
        np.exp(exponent, out=exponent)
        exponent *= self.amplitudes
        return exponent

    def height(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Eq. (2): terrain height (m) at points (x, y) of any broadcastable shape (with the cutoff, if any)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if self.cutoff is None:
            return self._peak_values(x, y).sum(axis=-1)
        return self._cutoff_sums(x, y, self.cutoff, gradient=False)[0]

    def gradient(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Analytic gradient (dz/dx, dz/dy) of Eq. (2) at points (x, y) (of the contributing peaks)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if self.cutoff is not None:
            _, dzdx, dzdy = self._cutoff_sums(x, y, self.cutoff, gradient=True)
            return dzdx, dzdy
        peaks = self._peak_values(x, y)
        dzdx = -(peaks * (x[..., None] - self.centres[:, 0]) / self.sigmas[:, 0] ** 2).sum(axis=-1)
        dzdy = -(peaks * (y[..., None] - self.centres[:, 1]) / self.sigmas[:, 1] ** 2).sum(axis=-1)
        return dzdx, dzdy

    def _near_pairs(self, x: NDArray, y: NDArray) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(group, peak) pairs, sorted by group, whose cutoff box reaches the group's bounding box.

        x, y: (G, Q), one group per row. Conservative: a point within a peak's cutoff lies in its
        (slightly widened) box. A group with a NaN coordinate is paired with every peak, so that the
        NaN propagates as in the definition.
        """
        low_x, high_x = x.min(axis=1)[:, None], x.max(axis=1)[:, None]
        low_y, high_y = y.min(axis=1)[:, None], y.max(axis=1)[:, None]
        near = ((low_x <= self._box_high[:, 0]) & (high_x >= self._box_low[:, 0])
                & (low_y <= self._box_high[:, 1]) & (high_y >= self._box_low[:, 1]))
        near |= np.isnan(low_x + low_y)
        groups, peaks = np.nonzero(near)
        return groups, peaks

    def _cutoff_sums(self, x: NDArray, y: NDArray, cutoff: float, gradient: bool) -> tuple[NDArray[np.float64], ...]:
        """Height (and dz/dx, dz/dy if gradient) of the cutoff model at (x, y) of equal shapes."""
        shape = x.shape
        n_groups = shape[0] if x.ndim >= 2 else 1
        n_outputs = 3 if gradient else 1
        if x.size == 0 or len(self.amplitudes) == 0:
            return tuple(np.zeros(shape) for _ in range(n_outputs))
        x = x.reshape(n_groups, -1)
        y = y.reshape(n_groups, -1)
        groups, peaks = self._near_pairs(x, y)
        sums = np.zeros((n_outputs, n_groups, x.shape[1]))
        if len(groups):
            # d^2 per (pair, point) in the operation order of _peak_values, so that each term and each
            # cutoff decision equal the definition's; in place, for speed.
            centres, sigmas = self.centres[peaks], self.sigmas[peaks]
            d2 = x[groups]
            d2 -= centres[:, 0, None]
            d2 /= sigmas[:, 0, None]
            d2 *= d2
            dy = y[groups]
            dy -= centres[:, 1, None]
            dy /= sigmas[:, 1, None]
            dy *= dy
            d2 += dy
            within = np.greater(d2, cutoff**2)
            np.logical_not(within, out=within)  # not beyond: a NaN stays NaN, as in the definition
            d2 *= -0.5
            values = dy  # reused: fresh large arrays cost page faults
            values.fill(0.0)
            np.exp(d2, out=values, where=within)
            values *= self.amplitudes[peaks, None]
            starts = np.flatnonzero(np.diff(groups, prepend=-1))  # groups is sorted: one run per group
            present = groups[starts]
            sums[0, present] = np.add.reduceat(values, starts, axis=0)
            if gradient:
                for axis, points in ((0, x), (1, y)):
                    terms = values * (points[groups] - centres[:, axis, None]) / sigmas[:, axis, None] ** 2
                    sums[1 + axis, present] = -np.add.reduceat(terms, starts, axis=0)
        return tuple(s.reshape(shape) for s in sums)

    def clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Vertical clearance z - terrain(x, y) of points (..., 3); negative below the ground."""
        points = np.asarray(points, dtype=float)
        return points[..., 2] - self.height(points[..., 0], points[..., 1])

    @property
    def max_height(self) -> float:
        """Upper bound of the terrain height (sum of the amplitudes)."""
        return float(self.amplitudes.sum())
