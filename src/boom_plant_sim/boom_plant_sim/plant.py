"""The simulated truth: electro-hydraulic cylinder, compliant pendulum suspension and boom roll.

States (SI units, REP-103: roll positive about +x):

    0 roll_rad        boom absolute roll ψ_b
    1 roll_rate_rad_s
    2 stroke_m        piston displacement y (0 = mid stroke, + rolls the boom +)
    3 velocity_m_s
    4 pressure_a_pa   chamber A (extends the cylinder)
    5 pressure_b_pa   chamber B
    6 spool           valve spool position, normalised (+-1 = fully open)
    7 spool_rate_1_s
    8 bending_m       left-tip deflection q of the antisymmetric bending mode (right tip −q)
    9 bending_rate_m_s
   10 valve_input_v   the valve's effective input after null bias and hysteresis (held)

Equations (derived in docs/MODEL.md):

    input     u_h = play(u + u_bias, width h) (hysteresis), u_e = u_h − clip(u_h, ±d/2) (dead band)
    spool     ẍ_v = ω_v² (u_e/u_max − x_v) − 2 ζ_v ω_v ẋ_v
    valve     Q_A = K x_v r(P_s − P_A) for x_v >= 0, K x_v r(P_A − P_r) otherwise (into A)
              Q_B = K x_v r(P_B − P_r) for x_v >= 0, K x_v r(P_s − P_B) otherwise (out of B)
              K = sqrt(2) k_t u_max, r(Δp) = Δp / (Δp² + p_lam²)^(1/4): turbulent orifice with a
              laminar region below p_lam so the flow is smooth through Δp = 0
    chambers  Ṗ_A = β(P_A)/V_A (Q_A − A ẏ − C_t (P_A − P_B)),  V_A = V_0 + A (s + y)
              Ṗ_B = β(P_B)/V_B (A ẏ − Q_B + C_t (P_A − P_B)),  V_B = V_0 + A (s − y)
    oil       β(p) = scale β_e,nom · b(p)/b(p_mid), b(p) the entrained-air bulk modulus
    friction  F_f = [F_c + (F_s − F_c) exp(−(ẏ/v_s)²)] tanh(ẏ/v_t) + B ẏ  (Stribeck)
    suspension  δ = y/r + ψ_p − ψ_c,  τ = k_s δ + c_r δ̇  (coil springs + shock absorber)
    boom      I ψ̈_b = τ − k_g ψ_b − c_a ψ̇_b  (k_g = M g L: pendulum gravity)
    bending   m_q q̈ = θ_0 τ − c_q q̇ − k_q q,  ψ_c = ψ_b + θ_0 q  (boom_plant_sim.flexible_boom;
              a rigid boom has θ_0 = k_q = c_q = 0 and q = 0)
    piston    m ÿ = A (P_A − P_B) − F_f − τ/r + f + F_stop

The step function is written once against an Ops namespace (boom_model.array_ops), so
it runs on floats (one run) or numpy arrays (a batch of runs with per-run parameters).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from boom_model.array_ops import Ops
from boom_model.kinematics import SuspensionGeometry
from boom_model.nominal_model import (
    BOOM_INERTIA_KG_M2,
    HydraulicModel,
    calibrate_suspension,
)
from boom_plant_sim.flexible_boom import bending_terms

__all__ = [
    "N_STATES",
    "PLANT_SCALE_NAMES",
    "PlantParams",
    "StepFn",
    "initial_state",
    "make_step",
]

N_STATES = 11


PLANT_SCALE_NAMES = (
    "bulk_modulus_scale",
    "leakage_scale",
    "viscous_friction_scale",
    "coulomb_friction_scale",
    "disturbance_force_scale",
    "flow_gain_scale",
    "moving_mass_scale",
    "boom_inertia_scale",
    "suspension_stiffness_scale",
    "suspension_damping_scale",
)


_CAL = calibrate_suspension()


def _air_bulk_modulus(p_gauge_pa: float, oil_pa: float, air: float, kappa: float) -> float:
    p = max(p_gauge_pa + 1.0e5, 1.0e4)
    k: float = oil_pa / (1.0 + air * (1.0e5 / p) ** (1.0 / kappa) * oil_pa / (kappa * p))
    return k  # typed local: typeshed types float ** float as Any


@dataclass(frozen=True)
class PlantParams:
    """Truth parameters. Defaults are the controller's nominal values plus truth-only terms.

    Use ``from_scales`` to offset the truth from the nominal model as a scenario asks.
    """

    # --- hydraulics (nominal values from boom_model.nominal_model.HydraulicModel)
    area_m2: float = HydraulicModel.area_m2
    supply_pressure_pa: float = HydraulicModel.supply_pressure_pa
    return_pressure_pa: float = HydraulicModel.return_pressure_pa
    flow_gain: float = HydraulicModel.flow_gain
    bulk_modulus_pa: float = HydraulicModel.bulk_modulus_pa
    """Effective bulk modulus at mid pressure (P_s + P_r)/2; varies with pressure below."""
    moving_mass_kg: float = HydraulicModel.moving_mass_kg
    viscous_friction_n_s_m: float = HydraulicModel.viscous_friction_n_s_m
    coulomb_friction_n: float = HydraulicModel.coulomb_friction_n
    disturbance_force_n: float = HydraulicModel.disturbance_force_n
    leakage_m3_s_pa: float = HydraulicModel.leakage_m3_s_pa
    max_voltage_v: float = HydraulicModel.max_voltage_v
    stroke_half_m: float = HydraulicModel.stroke_half_m
    # --- truth-only hydraulics [CHOSEN]
    dead_volume_m3: float = 1.5e-5
    """Per-chamber volume at the end of stroke: ports, manifold, 0.5 m of 10 mm hose."""
    oil_bulk_modulus_pa: float = 1.6e9
    """Pure mineral oil (ISO VG 46) at 40 °C."""
    air_fraction: float = 0.005
    """Entrained air by volume at atmospheric pressure (0.5 %, a well-bled circuit)."""
    air_polytropic: float = 1.4
    """Adiabatic compression of the air bubbles at 0.1-1 Hz cycle rates."""
    static_friction_ratio: float = 1.4
    """Breakaway / Coulomb friction ratio of the Stribeck curve (PTFE-bronze seals)."""
    stribeck_velocity_m_s: float = 0.01
    """Velocity at which the breakaway excess has fallen to 1/e: 10 mm/s, the usual order for
    lubricated hydraulic seals (Stribeck velocities of 1-20 mm/s are reported for cylinders)."""
    friction_smoothing_m_s: float = 1.0e-3
    """Velocity over which friction changes sign (tanh regularisation): 1 mm/s, small against
    the tests' 20-40 mm/s peak speeds, and large enough that the friction's stiffness
    F_s/(v_t m) keeps RK4 stable at the 0.5 ms step (about 1.75/step)."""
    laminar_pressure_pa: float = 1.0e5
    """Orifice pressure drop below which flow turns laminar (smooth sqrt near 0): 1 bar, where
    the Reynolds number of a servo-valve metering edge drops to the laminar range."""
    valve_bandwidth_hz: float = 100.0
    """Moog G761-3003: -90° phase at about 100 Hz for 40 % input (catalogue curve)."""
    valve_damping: float = 0.7
    """Damping of the second-order spool model: 0.7 matches the catalogue's flat amplitude up
    to the -90° frequency (no resonance peak in the G761 curves)."""
    end_stop_stiffness_n_m: float = 2.0e7
    """Steel-on-steel contact of the piston with the cylinder head through a 0.5 mm oil film:
    stiff against the oil column (4e7 N/m), soft enough for RK4 at 0.5 ms (about 410 rad/s with
    the 120 kg moving mass)."""
    end_stop_damping_n_s_m: float = 2.0e4
    """Contact damping: 0.2 of critical for the end-stop stiffness and moving mass (a lightly
    damped impact, as metal contact through oil)."""
    # --- the real rig's imperfections [CHOSEN per rig preset, docs/MODEL.md]: 0 is the ideal rig
    bending_frequency_hz: float = 0.0
    """The mounted boom's first antisymmetric vertical bending mode (Hz); 0: a rigid boom."""
    bending_damping_ratio: float = 0.03
    """Its modal damping ratio (welded steel truss: a few per cent)."""
    boom_half_span_m: float = 14.0
    """Half the boom's width: the 28 m boom of the paper."""
    valve_dead_band_v: float = 0.0
    """Total width of the valve's dead band at its input (V): spool overlap."""
    valve_hysteresis_v: float = 0.0
    """Width of the valve's hysteresis loop at its input (V): a play operator."""
    valve_null_bias_v: float = 0.0
    """Input the valve adds to the command (V, either sign): null shift."""
    # --- suspension and boom [PAPER] / [DERIVED], see calibrate_suspension
    boom_inertia_kg_m2: float = BOOM_INERTIA_KG_M2
    lever_m: float = _CAL.lever_m
    spring_n_m_rad: float = _CAL.spring_n_m_rad
    relative_damping_n_m_s_rad: float = _CAL.relative_damping_n_m_s_rad
    gravity_n_m_rad: float = _CAL.gravity_n_m_rad
    absolute_damping_n_m_s_rad: float = _CAL.absolute_damping_n_m_s_rad

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value) or (value < 0.0 and f.name != "valve_null_bias_v"):
                raise ValueError(f"PlantParams.{f.name} = {value!r}: must be finite and >= 0")
        if self.boom_half_span_m <= 0.0:
            raise ValueError(f"PlantParams.boom_half_span_m = {self.boom_half_span_m!r}: must "
                             "be > 0")

    @classmethod
    def from_scales(
        cls, scales: Mapping[str, float] | None = None, **overrides: float
    ) -> PlantParams:
        """Truth plant with scale factors (truth / nominal) applied to the nominal values."""
        scales = dict(scales or {})
        unknown = set(scales) - set(PLANT_SCALE_NAMES)
        if unknown:
            raise ValueError(
                f"unknown plant scale(s) {sorted(unknown)}; allowed: {', '.join(PLANT_SCALE_NAMES)}"
            )
        base = cls(**overrides)
        s = {name: float(scales.get(name, 1.0)) for name in PLANT_SCALE_NAMES}
        return replace(
            base,
            bulk_modulus_pa=base.bulk_modulus_pa * s["bulk_modulus_scale"],
            leakage_m3_s_pa=base.leakage_m3_s_pa * s["leakage_scale"],
            viscous_friction_n_s_m=base.viscous_friction_n_s_m * s["viscous_friction_scale"],
            coulomb_friction_n=base.coulomb_friction_n * s["coulomb_friction_scale"],
            disturbance_force_n=base.disturbance_force_n * s["disturbance_force_scale"],
            flow_gain=base.flow_gain * s["flow_gain_scale"],
            moving_mass_kg=base.moving_mass_kg * s["moving_mass_scale"],
            boom_inertia_kg_m2=base.boom_inertia_kg_m2 * s["boom_inertia_scale"],
            spring_n_m_rad=base.spring_n_m_rad * s["suspension_stiffness_scale"],
            gravity_n_m_rad=base.gravity_n_m_rad * s["suspension_stiffness_scale"],
            relative_damping_n_m_s_rad=base.relative_damping_n_m_s_rad
            * s["suspension_damping_scale"],
            absolute_damping_n_m_s_rad=base.absolute_damping_n_m_s_rad
            * s["suspension_damping_scale"],
        )

    @property
    def mid_pressure_pa(self) -> float:
        """Chamber pressure at rest with a centred critical-lap valve."""
        return 0.5 * (self.supply_pressure_pa + self.return_pressure_pa)

    def bulk_modulus_at(self, p_gauge_pa: float) -> float:
        """Effective bulk modulus at a chamber (gauge) pressure."""
        shape = _air_bulk_modulus(
            p_gauge_pa, self.oil_bulk_modulus_pa, self.air_fraction, self.air_polytropic
        ) / _air_bulk_modulus(
            self.mid_pressure_pa, self.oil_bulk_modulus_pa, self.air_fraction, self.air_polytropic
        )
        return self.bulk_modulus_pa * shape

    @property
    def geometry(self) -> SuspensionGeometry:
        """Linkage geometry whose effective lever equals lever_m."""
        return SuspensionGeometry()


StepFn = Callable[..., list[Any]]


def initial_state(params: PlantParams) -> list[float]:
    """Boom level, piston centred, both chambers at mid pressure, spool closed.

    The constant disturbance force f is balanced by a pressure difference f/A so the run
    starts at rest.
    """
    dp = -params.disturbance_force_n / params.area_m2
    pm = 0.5 * (params.supply_pressure_pa + params.return_pressure_pa)
    return [0.0, 0.0, 0.0, 0.0, pm + 0.5 * dp, pm - 0.5 * dp, 0.0, 0.0, 0.0, 0.0, 0.0]


def make_step(params: Any, ops: Ops, dt_s: float) -> StepFn:
    """Build ``step(state, u_v, psi_p0, dpsi_p0, psi_pm, dpsi_pm, psi_p1, dpsi_p1)``.

    One classical RK4 step of dt_s with the valve voltage u_v held (zero-order hold) and the
    platform roll and its rate given at the start, middle and end of the step. ``params``
    fields may be floats or numpy arrays of one value per run (batch).

    Returns:
        A function returning the new state list.
    """
    p = params
    sqrt, exp, log, tanh, select = ops.sqrt, ops.exp, ops.log, ops.tanh, ops.select
    maximum, minimum = ops.maximum, ops.minimum
    area = p.area_m2
    ps, pr = p.supply_pressure_pa, p.return_pressure_pa
    # spool is normalised to +-1 at u_max, k_t is per volt
    k_orifice = math.sqrt(2.0) * p.flow_gain * p.max_voltage_v
    plam2 = p.laminar_pressure_pa**2
    v0, s_half = p.dead_volume_m3, p.stroke_half_m
    umax = p.max_voltage_v
    wv = 2.0 * math.pi * p.valve_bandwidth_hz
    wv2, two_zw = wv * wv, 2.0 * p.valve_damping * wv
    mass = p.moving_mass_kg
    b_visc, f_c = p.viscous_friction_n_s_m, p.coulomb_friction_n
    f_s = f_c * p.static_friction_ratio
    vs, vt = p.stribeck_velocity_m_s, p.friction_smoothing_m_s
    f_dist = p.disturbance_force_n
    c_t = p.leakage_m3_s_pa
    k_stop, c_stop = p.end_stop_stiffness_n_m, p.end_stop_damping_n_s_m
    inertia, lever = p.boom_inertia_kg_m2, p.lever_m
    k_s, c_r, m_q, k_q, c_q, theta = _bending(p)
    inv_mq = 1.0 / m_q
    u_bias, half_hyst = p.valve_null_bias_v, 0.5 * p.valve_hysteresis_v
    half_db = 0.5 * p.valve_dead_band_v
    k_g, c_a = p.gravity_n_m_rad, p.absolute_damping_n_m_s_rad
    oil, air, kap = p.oil_bulk_modulus_pa, p.air_fraction, p.air_polytropic
    inv_kap = 1.0 / kap
    pmid_abs = 0.5 * (ps + pr) + 1.0e5
    b_mid = oil / (1.0 + air * (1.0e5 / pmid_abs) ** inv_kap * oil / (kap * pmid_abs))
    beta_scale = p.bulk_modulus_pa / b_mid
    air_oil_kap = air * oil / kap

    # constants folded once per run (each may be a per-run array in a batch)
    beta_oil = beta_scale * oil
    air_coef = air_oil_kap * 1.0e5**inv_kap  # b(p) = oil / (1 + air_coef p^(-1/κ - 1))
    air_exp = -inv_kap - 1.0
    vol0 = v0 + area * s_half
    vol_min = 0.2 * v0  # floor on a chamber volume past the end stop (only reached in contact)
    f_sc = f_s - f_c
    inv_vs, inv_vt = 1.0 / vs, 1.0 / vt
    inv_lever = 1.0 / lever
    inv_inertia, inv_mass = 1.0 / inertia, 1.0 / mass

    def deriv(s: list[Any], u_n: Any, psi_p: Any, dpsi_p: Any) -> list[Any]:
        psi, om, y, v, pa, pb, xv, dxv, q, dq = s[:10]
        # valve spool
        ddxv = wv2 * (u_n - xv) - two_zw * dxv
        opening = xv >= 0.0
        da = select(opening, ps - pa, pa - pr)
        db = select(opening, pb - pr, ps - pb)
        kx = k_orifice * xv
        qa = kx * da / sqrt(sqrt(da * da + plam2))
        qb = kx * db / sqrt(sqrt(db * db + plam2))
        # chambers, entrained-air bulk modulus
        # p^e as exp(e ln p): the same value, half the time of numpy's power on arrays
        beta_a = beta_oil / (1.0 + air_coef * exp(air_exp * log(maximum(pa + 1.0e5, 1.0e4))))
        beta_b = beta_oil / (1.0 + air_coef * exp(air_exp * log(maximum(pb + 1.0e5, 1.0e4))))
        ay = area * y
        av = area * v
        q_leak = c_t * (pa - pb)
        dpa = beta_a / maximum(vol0 + ay, vol_min) * (qa - av - q_leak)
        dpb = beta_b / maximum(vol0 - ay, vol_min) * (av - qb + q_leak)
        # friction (Stribeck) and end stops
        r = v * inv_vs
        f_fric = (f_c + f_sc * exp(-r * r)) * tanh(v * inv_vt) + b_visc * v
        pen = maximum(y - s_half, 0.0) + minimum(y + s_half, 0.0)
        f_stop = -k_stop * pen - select(pen != 0.0, c_stop * v, 0.0)
        # suspension path and boom
        psi_c, om_c = psi + theta * q, om + theta * dq
        tau = k_s * (y * inv_lever + psi_p - psi_c) + c_r * (v * inv_lever + dpsi_p - om_c)
        dom = (tau - k_g * psi - c_a * om) * inv_inertia
        ddq = (theta * tau - c_q * dq - k_q * q) * inv_mq
        dv = (area * (pa - pb) - f_fric - tau * inv_lever + f_dist + f_stop) * inv_mass
        return [om, dom, v, dv, dpa, dpb, dxv, ddxv, dq, ddq]

    h = dt_s
    hh = 0.5 * dt_s
    h6 = dt_s / 6.0

    def step(
        s: list[Any], u_v: Any, psi0: Any, dpsi0: Any, psim: Any, dpsim: Any, psi1: Any, dpsi1: Any
    ) -> list[Any]:
        u_b = u_v + u_bias
        # play (hysteresis); the command first: Python's max/min return their first argument
        # when it is NaN, so a NaN command reaches the spool as in the old plant and the batch
        u_h = minimum(maximum(u_b - half_hyst, s[10]), u_b + half_hyst)
        u_e = u_h - maximum(minimum(u_h, half_db), -half_db)  # dead band
        u_n = maximum(minimum(u_e, umax), -umax) / umax
        # B905: hot loop; every k is a 10-element list (deriv) and zip stops there, before the
        # held valve input (set after the step); zip(strict=True) would refuse that.
        k1 = deriv(s, u_n, psi0, dpsi0)
        k2 = deriv([a + hh * b for a, b in zip(s, k1)], u_n, psim, dpsim)  # noqa: B905
        k3 = deriv([a + hh * b for a, b in zip(s, k2)], u_n, psim, dpsim)  # noqa: B905
        k4 = deriv([a + h * b for a, b in zip(s, k3)], u_n, psi1, dpsi1)  # noqa: B905
        out = [
            a + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)  # noqa: B905
        ]
        out.append(u_h)
        return out

    return step


def _bending(p: Any) -> tuple[Any, ...]:
    """(k_s, c_r, m_q, k_q, c_q, θ_0) of `flexible_boom.bending_terms`; arrays for a batch."""
    names = ("boom_inertia_kg_m2", "spring_n_m_rad", "relative_damping_n_m_s_rad",
             "gravity_n_m_rad", "bending_frequency_hz", "bending_damping_ratio",
             "boom_half_span_m")
    values = [getattr(p, n) for n in names]
    if not isinstance(values[0], np.ndarray):
        return tuple(bending_terms(*values))
    rows = [bending_terms(*(float(v[i]) for v in values)) for i in range(len(values[0]))]
    return tuple(np.array(c) for c in zip(*rows, strict=True))
