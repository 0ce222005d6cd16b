"""Performance indices of the paper (after Bu & Yao): M_e, μ, σ of the roll error.

Over a window of T seconds sampled uniformly:
    M_e = max |e|,  μ = (1/T) ∫ |e| dt,  σ = sqrt((1/T) ∫ (|e| − μ)² dt).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["Indices", "indices", "window_mask"]


@dataclass(frozen=True)
class Indices:
    """Indices of one error signal, in the signal's unit."""

    max_abs: float
    mean_abs: float
    std_abs: float

    def scaled(self, factor: float) -> Indices:
        """The same indices multiplied by factor (e.g. rad -> deg)."""
        return Indices(self.max_abs * factor, self.mean_abs * factor, self.std_abs * factor)


def window_mask(
    t_s: npt.NDArray[np.floating[Any]], t_start_s: float, t_end_s: float
) -> npt.NDArray[np.bool_]:
    """Samples with t_start_s <= t < t_end_s (half-open so back-to-back windows don't overlap)."""
    return (t_s >= t_start_s - 1e-12) & (t_s < t_end_s - 1e-12)


def indices(error: npt.ArrayLike) -> Indices:
    """M_e, μ and σ of a uniformly sampled error signal.

    Raises:
        ValueError: Empty input or a non-finite sample (a NaN must never vanish into a mean).
    """
    e = np.abs(np.asarray(error, dtype=float))
    if e.size == 0:
        raise ValueError("indices of an empty window: the metrics window holds no samples")
    if not np.all(np.isfinite(e)):
        raise ValueError(f"error signal has {int(np.sum(~np.isfinite(e)))} non-finite samples")
    mu = float(np.mean(e))
    return Indices(float(np.max(e)), mu, math.sqrt(float(np.mean((e - mu) ** 2))))
