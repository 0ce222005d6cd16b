"""Height sensors as sprayers carry them: kinds, their figures, and the canopy they look at.

A reading of a boom-end height sensor, period by period (floats or numpy arrays of runs):

    target    d = geometric distance (+ bending deflection) − c_seen   (c_seen: the canopy
              top's departure from its mean plane, the target; 0 over soil)
    canopy    c_j = φ c_(j-1) + σ_c √(1 − φ²) w_j,  φ = exp(−Δx / L_c)  (exponentially
              correlated along the track, on a grid of Δx ≈ CANOPY_STEP_M passed at ground
              speed v; each boom end its own track)
    footprint c_seen += (Δx / F) (c − c_seen)   (the beam averages the canopy over F)
    response  y += a (d − y),  a = 1 − exp(−dt / τ)   (the sensor's output filter)
    update    every round(f_ctrl / f_upd) periods a new reading y + σ n, quantised; a dropped
              echo (probability p per reading, its own generator) repeats the last reading

The laser on soil with every figure 0 is the paper's sensor: the rig takes its reading
straight from the geometry, as before any of this existed (bit for bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Final

import numpy as np

from boom_plant_sim.sensor_models import (
    LASER_FIELD_OF_VIEW_RAD,
    LASER_MAX_RANGE_M,
    LASER_MIN_RANGE_M,
    NOISE_BLOCK,
)

__all__ = [
    "CANOPY_STEP_M",
    "HEIGHT_SENSOR_KINDS",
    "HEIGHT_TARGETS",
    "HeightSensorKind",
    "HeightSensorModel",
    "update_every",
]

HEIGHT_TARGETS: Final = ("soil", "canopy")


@dataclass(frozen=True)
class HeightSensorKind:
    """The figures of one kind of height sensor (SI), and where they come from."""

    update_hz: float
    """New readings per second; 0: one every control period."""
    response_s: float
    """Time constant of the output filter; 0: none."""
    noise_std_m: float
    dropout_probability: float
    """Share of readings lost (the sensor repeats its last one)."""
    footprint_m: float
    """Length of canopy the beam averages; 0: a spot."""
    field_of_view_rad: float
    """The Range message's field_of_view."""
    radiation: str
    """The Range message's radiation_type: "infrared" or "ultrasound"."""
    min_range_m: float
    max_range_m: float
    source: str


HEIGHT_SENSOR_KINDS: Final = MappingProxyType({
    "laser": HeightSensorKind(
        0.0, 0.0, 0.5e-3, 0.0, 0.0, LASER_FIELD_OF_VIEW_RAD, "infrared", LASER_MIN_RANGE_M,
        LASER_MAX_RANGE_M,
        "the paper's Banner LTF12 laser, read by the 2 kHz A/D: repeatability ±1 mm as 2σ "
        "[PAPER]; its response is taken as faster than the control period; range 0.05-12 m "
        "(Banner LTF12, order of magnitude)"),
    "ultrasonic": HeightSensorKind(
        10.0, 0.12, 2e-3, 0.02, 0.3, 0.35, "ultrasound", 0.23, 3.05,
        "boom ultrasonic sensors: MaxBotix HRXL-MaxSonar-WR 5.17-7.5 Hz readings, 1 mm "
        "stability at 1 m, free-run filter 1.2-1.5 Hz (τ = 1 / (2π 1.35 Hz) = 0.12 s); NORAC "
        "UC4/UC5 manual: a 12 in (30 cm) circle below the sensor, readings lost when wet or "
        "over sparse canopy (below 60 % cover): no rate given, 2 % per reading [CHOSEN]; "
        "10 Hz [CHOSEN, the low end of 10-50 Hz for boom sensors]; the cm-level error over a "
        "crop comes from the canopy (target: canopy), not the sensor; range 23 cm (NORAC: 9 in "
        "minimum) to 3.05 m (NORAC: over 120 in); field of view 0.35 rad [CHOSEN]"),
    "radar": HeightSensorKind(
        20.0, 0.05, 5e-3, 0.005, 0.5, 0.3, "infrared", 0.1, 10.0,
        "no public figures for boom radar height sensors were found: 20 Hz, 50 ms, 5 mm, "
        "0.5 % lost readings, a 0.5 m footprint, 0.1-10 m [CHOSEN, between the laser and the "
        "ultrasonic]; the Range message has no radar type: infrared"),
})


CANOPY_STEP_M = 0.01
"""Grid of the canopy field along the track, m: the field and the footprint's average move on
every this far (about 7 periods at 3 m/s and 0.5 ms), 30 times finer than the ultrasonic's
0.3 m footprint and 500 times finer than the field's correlation length."""

def update_every(update_hz: float, dt_s: float) -> int:
    """Control periods between a sensor's new readings (1: every period; ``update_hz`` 0)."""
    return max(1, round(1.0 / (update_hz * dt_s))) if update_hz > 0 else 1


class HeightSensorModel:
    """Both boom-end sensors of one kind over a soil or canopy target, for one or N runs.

    Args:
        kind: The sensor kind's figures (noise comes from the rig's noise block; the other
            random numbers from ``rngs``, one generator per run).
        dt_s: Control period.
        quantization_m: Reading step.
        canopy: (σ m, correlation length m, ground speed m/s) of the canopy top's departure
            from its mean plane (the target the boom keeps its height to), or None (soil).
        rngs: One numpy Generator per run (canopy and dropouts).
        zeros: 0.0 for one run, np.zeros(N) for a batch.
        start_m: The geometric distances at period 0 (the filters start settled).
    """

    def __init__(self, kind: HeightSensorKind, dt_s: float, quantization_m: float,
                 canopy: tuple[float, float, float] | None, rngs: list[np.random.Generator],
                 zeros: Any, start_m: tuple[Any, Any],
                 dropout_rngs: list[np.random.Generator] | None = None) -> None:
        self.kind = kind
        self._q = quantization_m
        self._every = update_every(kind.update_hz, dt_s)
        self._a = 1.0 - math.exp(-dt_s / kind.response_s) if kind.response_s > 0 else 1.0
        self._rngs = rngs
        self._drop_rngs = rngs if dropout_rngs is None else dropout_rngs
        self._batch = not isinstance(zeros, float)
        self._canopy = canopy
        self._c_every = 1
        if canopy is not None:
            sigma, corr, speed = canopy
            per = speed * dt_s
            self._c_every = max(1, round(CANOPY_STEP_M / per)) if per > 0 else 1
            step = per * self._c_every
            self._phi = math.exp(-step / corr)
            self._c_step = sigma * math.sqrt(1.0 - self._phi**2)
            self._fp = min(1.0, step / kind.footprint_m) if kind.footprint_m > 0 else 1.0
            c0 = self._normal(2) * sigma  # the stationary field at the start
            self._c = [zeros + c0[0], zeros + c0[1]]
            self._seen = list(self._c)
        self._y = [zeros + start_m[0] - self._canopy_now(0),
                   zeros + start_m[1] - self._canopy_now(1)]
        self._last = [zeros + float("nan"), zeros + float("nan")]
        self._w: Any = None
        self._u: Any = None

    def _normal(self, n: int) -> Any:
        """N standard normals per run: shape (n,) for one run, (n, N) for a batch."""
        if not self._batch:
            return self._rngs[0].standard_normal(n)
        return np.stack([g.standard_normal(n) for g in self._rngs], axis=1)

    def _block(self, rngs: list[np.random.Generator], normal: bool) -> Any:
        """The next NOISE_BLOCK pairs of draws of every run, each from its own generator.

        A list of [left, right] pairs for one run; for a batch a (NOISE_BLOCK, 2, N) array
        whose row [j][i] is one contiguous array over the runs. Each run draws its block on
        its own, so a run and the same run inside a batch see the same numbers.
        """
        shape = (NOISE_BLOCK, 2)
        blocks = [g.standard_normal(shape) if normal else g.random(shape) for g in rngs]
        if not self._batch:
            return blocks[0].tolist()
        return np.stack(blocks, axis=2)

    def _canopy_now(self, i: int) -> Any:
        if self._canopy is None:
            return 0.0
        return self._seen[i]

    def read(self, k: int, d_left_m: Any, d_right_m: Any, noise: tuple[Any, Any]) -> list[Any]:
        """The two readings of period k from the geometric distances and the period's noise."""
        if self._canopy is not None and k % self._c_every == 0:
            j = (k // self._c_every) % NOISE_BLOCK
            if j == 0:
                self._w = self._block(self._rngs, True)
            w = self._w[j]
            for i in (0, 1):
                self._c[i] = self._phi * self._c[i] + self._c_step * w[i]
                self._seen[i] = self._seen[i] + self._fp * (self._c[i] - self._seen[i])
        a = self._a
        for i, d in enumerate((d_left_m, d_right_m)):
            self._y[i] = self._y[i] + a * (d - self._canopy_now(i) - self._y[i])
        if k % self._every == 0:
            p_lost = self.kind.dropout_probability
            q = self._q
            if p_lost > 0.0:
                j = (k // self._every) % NOISE_BLOCK
                if j == 0:
                    self._u = self._block(self._drop_rngs, False)
                u = self._u[j]
            for i in (0, 1):
                fresh = np.rint((self._y[i] + self.kind.noise_std_m * noise[i]) / q) * q
                if not self._batch:
                    fresh = float(fresh)
                    if not (p_lost > 0.0 and u[i] < p_lost and self._last[i] == self._last[i]):
                        self._last[i] = fresh
                elif p_lost > 0.0:
                    keep = (u[i] < p_lost) & np.isfinite(self._last[i])
                    self._last[i] = np.where(keep, self._last[i], fresh)
                else:
                    self._last[i] = fresh
        return [self._last[0], self._last[1]]
