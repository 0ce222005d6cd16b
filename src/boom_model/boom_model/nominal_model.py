"""The controller's nominal (design) model of the boom suspension and its hydraulic servo.

Every number carries its source: [PAPER] stated in Cui et al. (2019), DOI
10.1177/1687814018825012; [CHOSEN] not recoverable from the paper, chosen here with the reason
given; [DERIVED] arithmetic on the others. The simulated plant ("truth", boom_plant_sim) starts
from these values, applies the scenario's scale factors and adds what this design model leaves
out (valve dynamics, two chambers with pressure-dependent bulk modulus, Stribeck friction, end
stops, the compliant suspension path, sensor noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = [
    "BOOM_INERTIA_KG_M2",
    "BOOM_MASS_KG",
    "DEG",
    "GRAVITY_M_S2",
    "HydraulicModel",
    "SuspensionCalibration",
    "SuspensionModel",
    "calibrate_suspension",
    "validate_positive",
]

DEG = math.pi / 180.0
"""One degree in radians."""
GRAVITY_M_S2 = 9.80665
BOOM_MASS_KG = 992.6
"""[PAPER]"""
BOOM_INERTIA_KG_M2 = 32_700.0
"""[PAPER] "around 32,700 kg m^2"."""
PASSIVE_RATIO_AT_0P1_HZ = 3.21 / 3.0
"""[PAPER] test condition 1 without active control: 3.21° boom roll for 3° platform roll."""


def validate_positive(obj: object) -> None:
    """Raise ValueError naming the first field of a dataclass that is not a finite number > 0."""
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        if not math.isfinite(value) or value <= 0.0:
            raise ValueError(
                f"{type(obj).__name__}.{f.name} = {value!r}: must be a finite number > 0"
            )


@dataclass(frozen=True)
class HydraulicModel:
    """Electro-hydraulic servo axis as the controller believes it (SI units).

    Load dynamics  m ÿ = A P_L − B ẏ − A_f S_f(ẏ) + f,
    pressure       (V_t / 4β_e) Ṗ_L = −A ẏ − C_t P_L + Q_L,
    valve          Q_L = k_t u √(P_s − P_r − sgn(u) P_L).
    """

    area_m2: float = 904.78e-6
    """Effective ram area A of the double-rod cylinder [PAPER]."""
    supply_pressure_pa: float = 10.0e6
    """Supply pressure P_s [PAPER]."""
    return_pressure_pa: float = 0.08e6
    """Return pressure P_r [PAPER]."""
    total_volume_m3: float = 7.96e-5
    """Total control volume V_t [PAPER]. Smaller than the swept volume of the paper's own
    cylinder (A x 200 mm = 1.81e-4 m^3); kept as published in the design model. The truth
    plant uses geometric chamber volumes instead."""
    flow_gain: float = 1.18e-8
    """Total flow gain k_t = k_q k_i in m^3/(s V sqrt(Pa)) [PAPER]. 10 V at no load gives
    k_t 10 sqrt(P_s - P_r) / A = 0.411 m/s [DERIVED]."""
    bulk_modulus_pa: float = 7.0e8
    """Effective bulk modulus β_e [CHOSEN]: 700 MPa is the customary design value for mineral
    oil with hoses and a little entrained air (Merritt, Hydraulic Control Systems, 1967)."""
    moving_mass_kg: float = 120.0
    """Mass m rigidly moved by the piston [CHOSEN]: piston and both rods (about 6 kg for a
    40 mm bore, 100 mm stroke) plus the rocker and spring seats of the suspension linkage. The
    boom itself (992.6 kg) is behind the compliant suspension path and is not part of m."""
    viscous_friction_n_s_m: float = 1500.0
    """Viscous coefficient B [CHOSEN]: seal friction of a 40 mm servo cylinder, 0.5-3 kN s/m."""
    coulomb_friction_n: float = 150.0
    """Coulomb friction amplitude A_f [CHOSEN]: low-friction servo seals at 10 MPa, about 1.5 %
    of the 9 kN stall force."""
    coulomb_shape_gain_s_m: float = 900.0
    """Slope of the smooth Coulomb shape S_f(v) = (2/pi) atan(900 v) [RECONSTRUCTED, MODEL.md]."""
    disturbance_force_n: float = 200.0
    """Nominal constant external force f_n on the rod [CHOSEN]: hose and spring preload."""
    leakage_m3_s_pa: float = 5.0e-14
    """Internal leakage coefficient C_t [CHOSEN]: 0.015 L/min at 5 MPa, a servo cylinder with
    a tight piston seal. Bounded by the paper's passive test: with the valve closed the
    cylinder creeps under the ~1.5 kN suspension load at C_t (P_A - P_B)/A, and above about
    1e-13 the creep alone lifts the passive roll more than 5 % over the measured 3.21 deg."""
    max_voltage_v: float = 10.0
    """Valve input range +-10 V (Moog G761 with its driver) [PAPER: 0.3 V tests, +-10 V card]."""
    stroke_half_m: float = 0.100
    """Stroke +-100 mm [PAPER]."""

    def __post_init__(self) -> None:
        validate_positive(self)
        if self.return_pressure_pa >= self.supply_pressure_pa:
            raise ValueError("return_pressure_pa must be below supply_pressure_pa")

    @property
    def f1(self) -> float:
        """4 A^2 β_e / (m V_t) in 1/s^2: the hydraulic spring rate per unit mass."""
        return 4.0 * self.area_m2**2 * self.bulk_modulus_pa / (
            self.moving_mass_kg * self.total_volume_m3
        )

    @property
    def f2(self) -> float:
        """4 β_e / V_t in Pa/m^3."""
        return 4.0 * self.bulk_modulus_pa / self.total_volume_m3

    @property
    def g0(self) -> float:
        """4 A β_e k_t / (m V_t): input gain before the square-root pressure factor."""
        return (
            4.0 * self.area_m2 * self.bulk_modulus_pa * self.flow_gain
            / (self.moving_mass_kg * self.total_volume_m3)
        )

    @property
    def hydraulic_natural_frequency_rad_s(self) -> float:
        """sqrt(f1): natural frequency of the oil column with the moving mass."""
        return math.sqrt(self.f1)

    @property
    def no_load_speed_m_s(self) -> float:
        """Cylinder speed at full valve opening and zero load pressure."""
        dp = self.supply_pressure_pa - self.return_pressure_pa
        return self.flow_gain * self.max_voltage_v * math.sqrt(dp) / self.area_m2


@dataclass(frozen=True)
class SuspensionModel:
    """Linear roll model of the pendulum suspension: boom roll β in response to the cylinder.

    The paper's identified model (from an ADAMS sine sweep, 97.4 % fit) [PAPER]:
        G(s) = β(s)/l_d(s) = (c2 s^2 + c1 s + c0) / (s^2 + b1 s + b0),  β in degrees, l_d in m.
    """

    c0: float = 174.2
    c1: float = 67.29
    c2: float = -0.0058
    b0: float = 1.993
    b1: float = 0.834

    @property
    def natural_frequency_hz(self) -> float:
        """Undamped natural frequency of the roll mode."""
        return math.sqrt(self.b0) / (2.0 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """Damping ratio of the roll mode."""
        return self.b1 / (2.0 * math.sqrt(self.b0))

    @property
    def dc_gain_rad_m(self) -> float:
        """Static roll per metre of cylinder travel (rad/m)."""
        return self.c0 / self.b0 * DEG

    def frequency_response_rad_m(self, frequency_hz: float) -> complex:
        """G(j 2 pi f) in rad/m."""
        s = 2j * math.pi * frequency_hz
        return (self.c2 * s * s + self.c1 * s + self.c0) / (s * s + self.b1 * s + self.b0) * DEG


@dataclass(frozen=True)
class SuspensionCalibration:
    """Physical roll-model coefficients derived from the paper's G(s) and passive test."""

    lever_m: float
    spring_n_m_rad: float
    relative_damping_n_m_s_rad: float
    gravity_n_m_rad: float
    absolute_damping_n_m_s_rad: float
    pendulum_length_m: float


def calibrate_suspension(
    model: SuspensionModel | None = None,
    inertia_kg_m2: float = BOOM_INERTIA_KG_M2,
    passive_ratio: float = PASSIVE_RATIO_AT_0P1_HZ,
    passive_frequency_hz: float = 0.1,
) -> SuspensionCalibration:
    """Turn the paper's identified G(s) and its passive test into physical coefficients.

    The linear roll model above gives, with the cylinder locked, boom roll / platform roll
    T(s) = (c_r s + k_s)/(I s² + (c_r + c_a) s + k_s + k_g) and, with the platform still,
    G(s) = T(s)/r. Matching the denominator to s² + b1 s + b0, the numerator to c1 s + c0
    (the c2 s² term, -0.0058, is below 1e-4 of the others over 0.01-1 Hz and is dropped) and
    |T(j 2π 0.1)| to the measured 3.21/3 fixes all six coefficients.
    """
    m = model or SuspensionModel()
    g_abs = abs(m.frequency_response_rad_m(passive_frequency_hz))
    lever = passive_ratio / g_abs
    k_total = m.b0 * inertia_kg_m2
    c_total = m.b1 * inertia_kg_m2
    k_s = m.c0 * DEG * lever * inertia_kg_m2
    c_r = m.c1 * DEG * lever * inertia_kg_m2
    k_g = k_total - k_s
    return SuspensionCalibration(
        lever_m=lever,
        spring_n_m_rad=k_s,
        relative_damping_n_m_s_rad=c_r,
        gravity_n_m_rad=k_g,
        absolute_damping_n_m_s_rad=c_total - c_r,
        pendulum_length_m=k_g / (BOOM_MASS_KG * GRAVITY_M_S2),
    )
