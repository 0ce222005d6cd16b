"""The rigs a scenario runs on: named presets of the truth plant's tolerances, as distributions.

A rig parameter is a truth-plant scale factor (truth / the controller's nominal value, the
names of ``PLANT_SCALE_NAMES``) or a physical figure of the real rig the nominal model lacks
(the boom's bending mode, the valve's dead band, hysteresis and null bias). Each has a nominal
value (the single run's plant) and a spread (uniform ``range`` or normal ``sigma``) that
``boom-sim montecarlo`` draws plants from, and the source of both. docs/MODEL.md ("The rig
presets") gives the reasoning for every figure.

Presets:

- ``ideal``: the calibrated plant, nothing uncertain: the rig of every scenario without a
  ``rig`` section.
- ``paper_rig``: the paper's rig: its servo valve (Moog G761 class) with catalogue tolerances,
  its 28 m boom with its first antisymmetric bending mode, and the hydraulic tolerances.
- ``field_rig``: a sprayer in the field: a mobile proportional valve (overlap, hysteresis, null
  shift, a flow gain that moves with oil temperature), the same boom and a softer spread, and
  ultrasonic height sensors over a crop canopy (``PRESET_SENSORS``).

Where no public figure was found the entry says so; its spread is then wide.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Final

import numpy as np

from boom_plant_sim.flexible_boom import bending_terms
from boom_plant_sim.plant import PLANT_SCALE_NAMES, PlantParams

__all__ = [
    "PRESETS",
    "PRESET_SENSORS",
    "RIG_FIELDS",
    "RIG_PARAMETER_NAMES",
    "Distribution",
    "check_rig",
    "draw_rig",
    "nominal_rig",
    "split_rig",
    "truth_params",
]

RIG_FIELDS: Final = (
    "bending_frequency_hz",
    "bending_damping_ratio",
    "valve_dead_band_v",
    "valve_hysteresis_v",
    "valve_null_bias_v",
)
"""Physical PlantParams fields a rig sets (the rest of a rig is scale factors)."""
RIG_PARAMETER_NAMES: Final = (*PLANT_SCALE_NAMES, *RIG_FIELDS)


@dataclass(frozen=True)
class Distribution:
    """One rig parameter: nominal value, spread and source.

    ``low``/``high``: a uniform range; ``sigma``: a normal spread about the nominal value,
    cut at ``low``/``high`` when given (a physical bound); neither: a fixed value.
    """

    nominal: float
    source: str
    low: float | None = None
    high: float | None = None
    sigma: float | None = None

    def __post_init__(self) -> None:
        values = [self.nominal, self.low, self.high, self.sigma]
        if not all(v is None or math.isfinite(v) for v in values):
            raise ValueError(f"rig parameter: every figure must be finite, got {values}")
        if (self.low is None) != (self.high is None):
            raise ValueError("rig parameter: a range needs both ends (range: [low, high])")
        if self.low is not None and self.high is not None and not (
                self.low <= self.nominal <= self.high):
                raise ValueError(f"rig parameter: nominal {self.nominal} outside its range "
                                 f"[{self.low}, {self.high}]")
        if self.sigma is not None and self.sigma < 0.0:
            raise ValueError(f"rig parameter: sigma {self.sigma} must be >= 0")

    @property
    def fixed(self) -> bool:
        """True when the parameter has no spread."""
        return self.sigma is None and (self.low is None or self.low == self.high)

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Draw n samples (the nominal value n times when fixed)."""
        if self.sigma is not None:
            x = self.nominal + self.sigma * rng.standard_normal(n)
            lo = -np.inf if self.low is None else self.low
            hi = np.inf if self.high is None else self.high
            return np.clip(x, lo, hi)
        if self.low is not None and self.high is not None:
            return rng.uniform(self.low, self.high, n)
        return np.full(n, self.nominal)

    def describe(self) -> str:
        """One line: nominal and spread."""
        if self.sigma is not None:
            return f"{self.nominal:g} ± {self.sigma:g} (σ)"
        if self.low is not None:
            return f"{self.nominal:g} in [{self.low:g}, {self.high:g}]"
        return f"{self.nominal:g}"


_HYDRAULIC_SPREAD = "range of plausible values for a rig of this class (no public tolerance " \
    "found for this rig): oil bulk modulus with entrained air and hose compliance"
_BENDING = (
    "first antisymmetric vertical bending mode of the mounted 28 m boom: no public figure "
    "for this mode was found; 22-24 m trailed booms deform at about 1 Hz (horizontal) and jolt "
    "at about 2 Hz (Gembloux sensor-fusion measurements of boom movements), and large booms "
    "are reported with first modes of 1-3 Hz; below about 1.45 Hz the rigid-plus-mode plant "
    "leaves the paper's identified G(s) by more than 15 % in 0.01-0.5 Hz (boom-sim "
    "calibrate), and the paper's G was fitted to a model with flexible arms: 1.5 Hz is the "
    "lowest kept")
_BENDING_DAMPING = (
    "no public figure for boom modal damping was found; 1-5 % of critical is the usual range "
    "of welded and bolted steel frames")
_FLOW_SERVO = "servo valve rated flow tolerance ±10 % (Moog D661 data: rated flow ±10 %)"
_FLOW_FIELD = ("rated flow ±10 % (Moog D661 data) and the flow change of a mobile circuit "
               "between cold and hot oil (no public figure found): ×0.7-1.3")

_COMMON: Final = {
    "bulk_modulus_scale": Distribution(1.0, _HYDRAULIC_SPREAD, 0.5, 2.0),
    "leakage_scale": Distribution(1.0, "cylinder and valve internal leakage of worn against "
                                  "new seals: no public figure found", 0.5, 5.0),
    "viscous_friction_scale": Distribution(1.0, "seal friction with oil temperature: no public "
                                           "figure found", 0.5, 2.0),
    "coulomb_friction_scale": Distribution(1.0, "seal friction, new against run-in seals: no "
                                           "public figure found", 0.5, 3.0),
    "disturbance_force_scale": Distribution(1.0, "unmodelled load on the cylinder (hoses, "
                                            "boom imbalance): no public figure found", 0.5, 3.0),
    "moving_mass_scale": Distribution(1.0, "piston, rod and linkage mass uncertainty: no "
                                      "public figure found", 0.7, 1.5),
    "bending_damping_ratio": Distribution(0.03, _BENDING_DAMPING, 0.01, 0.05),
}

PRESETS: Final[Mapping[str, Mapping[str, Distribution]]] = MappingProxyType({
    "ideal": MappingProxyType({}),
    "paper_rig": MappingProxyType({
        **_COMMON,
        "flow_gain_scale": Distribution(1.0, _FLOW_SERVO, 0.9, 1.1),
        "bending_frequency_hz": Distribution(2.0, _BENDING, 1.5, 3.0),
        "valve_dead_band_v": Distribution(
            0.02, "servo valve dead band 0.2 % of rated input (Eaton Vickers SA4 servo valve "
            "manual: deadband .2 %), of the ±10 V input", 0.0, 0.05),
        "valve_hysteresis_v": Distribution(
            0.1, "servo valve hysteresis below 2 % of rated input (Vickers SA4 manual: "
            "hysteresis less than 2 %): up to 0.2 V of ±10 V", 0.0, 0.2),
        "valve_null_bias_v": Distribution(
            0.0, "null shift 0.03 %/°F (Vickers SA4 manual) over a 40 °F (22 K) warm-up: "
            "±1.2 % of 10 V", -0.12, 0.12),
    }),
    "field_rig": MappingProxyType({
        **_COMMON,
        "flow_gain_scale": Distribution(1.0, _FLOW_FIELD, 0.7, 1.3),
        "bending_frequency_hz": Distribution(1.5, _BENDING, 1.5, 3.0),
        "valve_dead_band_v": Distribution(
            0.3, "mobile proportional valve: spool overlap of a low-overlap valve up to 4-5 % "
            "of travel, more for standard spools (Power & Motion, proportional valve "
            "overlap); left after the driver's dead-band compensation: 0.1-0.6 V of ±10 V",
            0.1, 0.6),
        "valve_hysteresis_v": Distribution(
            0.2, "proportional valve hysteresis of a few per cent of input (no catalogue "
            "figure for a mobile valve found; servo valves: below 2 %)", 0.1, 0.4),
        "valve_null_bias_v": Distribution(
            0.0, "proportional valve neutral tolerance (Danfoss PVG: ±0.5 mm of ±7 mm spool "
            "travel, about ±7 %); after the installer's null adjustment: ±0.2 V", -0.2, 0.2),
    }),
})


PRESET_SENSORS: Final[Mapping[str, Mapping[str, str]]] = MappingProxyType({
    "ideal": MappingProxyType({}),
    "paper_rig": MappingProxyType({}),
    "field_rig": MappingProxyType({"height_sensor": "ultrasonic", "height_target": "canopy"}),
})
"""The height sensors each preset carries where the scenario's ``sensors`` section names none:
the paper's lasers on soil, or on the field rig the ultrasonic sensors of commercial boom
height systems (NORAC UC5, boom_plant_sim.height_sensors) over a crop canopy."""


def draw_rig(parameters: Mapping[str, Distribution], n: int,
             seed: int) -> list[dict[str, float]]:
    """Draw n plants: for each, every rig parameter (in sorted name order, one generator)."""
    rng = np.random.default_rng(seed)
    cols = {name: parameters[name].draw(rng, n) for name in sorted(parameters)}
    return [{name: float(col[i]) for name, col in cols.items()} for i in range(n)]


def nominal_rig(parameters: Mapping[str, Distribution]) -> dict[str, float]:
    """Every rig parameter at its nominal value."""
    return {name: d.nominal for name, d in parameters.items()}


def split_rig(values: Mapping[str, float]) -> tuple[dict[str, float], dict[str, float]]:
    """(scale factors, PlantParams field values) of one drawn or nominal rig."""
    scales = {k: v for k, v in values.items() if k in PLANT_SCALE_NAMES}
    return scales, {k: v for k, v in values.items() if k not in PLANT_SCALE_NAMES}


def truth_params(plant_scales: Mapping[str, float],
                 rig_values: Mapping[str, float] | None = None) -> PlantParams:
    """The truth plant of a scenario's ``plant`` scales and one rig (its values; none: ideal).

    A scale in both multiplies (the scenario's offset on top of the rig's draw).
    """
    scales, fields_ = split_rig(rig_values or {})
    merged = {k: float(plant_scales.get(k, 1.0)) * scales.get(k, 1.0)
              for k in set(plant_scales) | set(scales)}
    return PlantParams.from_scales(merged, **fields_)


def check_rig(scenario: object) -> None:
    """ValueError naming the parameter when a rig's nominal plant or its range cannot be built.

    ``scenario``: a Scenario (its ``plant_scales`` and ``rig``); the bending mode's frequency
    is checked at the nominal value and at the low end of its spread (a normal spread is cut
    at the parameter's bounds, so its low end is the lower bound).
    """
    rig: Mapping[str, Distribution] = scenario.rig  # type: ignore[attr-defined]
    scales: Mapping[str, float] = scenario.plant_scales  # type: ignore[attr-defined]
    values = nominal_rig(rig)
    bend = rig.get("bending_frequency_hz")
    trials = [values]
    if bend is not None and not bend.fixed:
        # every draw must be a boom: the low end of the spread (a spread from 0, the rigid
        # boom, reaches the frequencies just above it, which no boom has)
        low = bend.low if bend.low is not None else 0.0
        trials.append({**values, "bending_frequency_hz": low if low > 0.0 else 1e-3})
    for v in trials:
        p = truth_params(scales, v)
        try:
            bending_terms(p.boom_inertia_kg_m2, p.spring_n_m_rad, p.relative_damping_n_m_s_rad,
                          p.gravity_n_m_rad, p.bending_frequency_hz, p.bending_damping_ratio,
                          p.boom_half_span_m)
        except ValueError as exc:
            raise ValueError(f"parameters.bending_frequency_hz: {exc}") from None
