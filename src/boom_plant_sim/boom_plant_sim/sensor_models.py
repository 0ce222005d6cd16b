"""Measurement models of the rig's sensors: noise, quantisation, dropouts, sample-and-hold.

Noise is drawn from one numpy Generator per run in fixed-size blocks, so a run and the same
run inside a batch see identical samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from boom_model.array_ops import Ops

__all__ = [
    "LASER_FIELD_OF_VIEW_RAD",
    "LASER_MAX_RANGE_M",
    "LASER_MIN_RANGE_M",
    "N_NOISE_CHANNELS",
    "NoiseSource",
    "SensorLayout",
    "boom_distances",
]

LASER_MIN_RANGE_M, LASER_MAX_RANGE_M = 0.05, 12.0
"""Measuring range of the simulated laser height sensors (the Range messages' min_range,
max_range), m: the Banner LTF12's [datasheet order of magnitude]."""
LASER_FIELD_OF_VIEW_RAD = 0.002
"""Spot of the simulated lasers (the Range messages' field_of_view), rad."""

N_NOISE_CHANNELS = 5
"""Columns: left height, right height, cylinder position, pressure A, pressure B."""
NOISE_BLOCK = 4096


@dataclass(frozen=True)
class SensorLayout:
    """Where the sensors are.

    Attributes:
        left_position_m: Lateral position of the left height sensor (+y left) [CHOSEN]: 13 m,
            1 m in from the tip of the 28 m boom, so D_L = 26 m.
        right_position_m: Lateral position of the right sensor.
        nominal_height_m: Boom height above the target at the centre [CHOSEN]: 0.5 m, the
            usual nozzle height for 110° flat-fan nozzles at 0.5 m spacing.
    """

    left_position_m: float = 13.0
    right_position_m: float = -13.0
    nominal_height_m: float = 0.5

    @property
    def spacing_m(self) -> float:
        """D_L: distance between the two height sensors."""
        return self.left_position_m - self.right_position_m


def boom_distances(
    ops: Ops, layout: SensorLayout, roll_rad: Any, target_roll_rad: Any, heave_m: Any
) -> tuple[Any, Any]:
    """Exact distances along the boom normal from the two sensors to a flat, rolled target.

    With Δ = ψ_b − ψ_t: d_i = (h0 + heave) cos ψ_t / cos Δ + y_i tan Δ, so that
    atan((d_l − d_r)/D_L) = Δ exactly.
    """
    delta = roll_rad - target_roll_rad
    # cos and tan through the ops namespace are not needed for |Δ| < 30°: use series-free forms
    cos_d = _cos(delta)
    tan_d = _sin(delta) / cos_d
    base = (layout.nominal_height_m + heave_m) * _cos(target_roll_rad) / cos_d
    return base + layout.left_position_m * tan_d, base + layout.right_position_m * tan_d


def _cos(x: Any) -> Any:
    return np.cos(x) if isinstance(x, np.ndarray) else math.cos(x)


def _sin(x: Any) -> Any:
    return np.sin(x) if isinstance(x, np.ndarray) else math.sin(x)


class NoiseSource:
    """Standard-normal noise for one run, in blocks of NOISE_BLOCK steps."""

    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def block(self) -> np.ndarray:
        """The next (NOISE_BLOCK, N_NOISE_CHANNELS) block of N(0, 1) samples."""
        return self._rng.standard_normal((NOISE_BLOCK, N_NOISE_CHANNELS))
