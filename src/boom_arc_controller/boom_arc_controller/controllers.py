"""Cylinder position controllers behind one interface: ARC, the paper's PI, and passive.

All three take the desired trajectory (boom_arc_controller.setpoint) and the measured
cylinder state and return the servo-valve voltage, saturated to ±u_max. They hold their own
state (floats for one run, numpy arrays for a batch) and use an Ops namespace for maths.

ARC (docs/ARC.md has the derivation). Design model, x = [y, ẏ, A P_L/m]:
    ẋ1 = x2
    ẋ2 = x3 + θᵀφ2 + Δ,   φ2 = [−x2, −S_f(x2), 1, 0],   θ = [B/m, A_f/m, d_n, C_t]
    ẋ3 = g(u) u − f1 x2 − θ4 f2 x3 + q
Backstepping: z1 = x1 − x1d, z2 = x2 − ẋ1d + k1 z1, z3 = x3 − α2,
    α2 = ẍ1d − k1(x2 − ẋ1d) + θ̂1 x2 + θ̂2 S_f − θ̂3 − k2 z2,          k2 = k2s1 + k2s2
    u  = (f1 x2 + θ̂4 f2 x3 + α̇2c − z2 − k3 z3)/g,                       k3 = k3s1 + k3s2
    θ̂̇ = Proj(Γ (φ2 z2 + φ3 z3)),  φ3 = [0, 0, 0, −f2 x3] − (∂α2/∂x2) φ2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

from boom_arc_controller.setpoint import SetpointSample
from boom_model.array_ops import Ops
from boom_model.nominal_model import HydraulicModel, calibrate_suspension

__all__ = [
    "ArcConfig",
    "ArcController",
    "Controller",
    "PassiveController",
    "PiConfig",
    "PiController",
    "VelocityObserver",
    "make_controller",
]

CONTROLLER_NAMES = ("arc", "pi", "passive")

_SUSPENSION = calibrate_suspension()
SUSPENSION_VISCOUS_N_S_M = (
    _SUSPENSION.relative_damping_n_m_s_rad / _SUSPENSION.lever_m**2
)
"""The suspension's shock absorber seen at the cylinder rod, c_r / r² [DERIVED from the
paper's identified G(s) and passive test]: about 66.8 kN s/m, 45x the seal friction."""


class Controller(Protocol):
    """A servo-valve controller (volts out)."""

    name: str

    def step(self, sp: SetpointSample, y_m: Any, v_m_s: Any, p_load_pa: Any) -> Any:
        """Valve command for this period (V)."""
        ...

    def status(self) -> dict[str, Any]:
        """Internal signals for logging (z1..z3, θ̂, ...)."""
        ...


def _check_finite(obj: object, positive: tuple[str, ...] = ()) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        values = value if isinstance(value, tuple) else (value,)
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(
                    f"{type(obj).__name__}.{f.name} = {value!r}: must be finite numbers"
                )
        if f.name in positive and any(v <= 0 for v in values):
            raise ValueError(f"{type(obj).__name__}.{f.name} = {value!r}: must be > 0")


@dataclass(frozen=True)
class VelocityObserver:
    """Second-order tracking observer: cylinder velocity from the position sensor.

    ŷ' = v̂ + 2ζω (y_m − ŷ),  v̂' = ω² (y_m − ŷ); forward Euler at the control period.
    ω = 2π 60 Hz, ζ = 0.8 [CHOSEN]: with the 1.25 µm position noise at 2 kHz the velocity
    noise is about 1 mm/s r.m.s., and the 60 Hz bandwidth is 5x the ARC's k3 loop.
    """

    bandwidth_hz: float = 60.0
    damping: float = 0.8

    def make(self, dt_s: float, zeros: Any = 0.0) -> _Observer:
        """A stateful observer for one run (or a batch when zeros is an array)."""
        w = 2.0 * math.pi * self.bandwidth_hz
        return _Observer(
            dt_s * 2.0 * self.damping * w, dt_s * w * w, dt_s, zeros * 1.0, zeros * 1.0
        )


@dataclass
class _Observer:
    l1h: float
    l2h: float
    dt_s: float
    y_hat: Any
    v_hat: Any

    def update(self, y_meas: Any) -> Any:
        err = y_meas - self.y_hat
        self.y_hat = self.y_hat + self.dt_s * self.v_hat + self.l1h * err
        self.v_hat = self.v_hat + self.l2h * err
        return self.v_hat


@dataclass(frozen=True)
class PiConfig:
    """The paper's PI: kp = 1500 V/m, ki = 500 V/(m s).

    The gains were "obtained based on tracking errors and repeated attempts" [PAPER].
    Anti-windup by conditional integration (clamping).
    """

    kp_v_m: float = 1500.0
    ki_v_m_s: float = 500.0
    max_voltage_v: float = 10.0

    def __post_init__(self) -> None:
        _check_finite(self, positive=("max_voltage_v",))
        for name in ("kp_v_m", "ki_v_m_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"PiConfig.{name} = {getattr(self, name)!r}: must be >= 0")


class PiController:
    """u = kp e + ki ∫e, e = y_d − y; the integrator stops while it would deepen saturation."""

    name = "pi"

    def __init__(self, config: PiConfig, dt_s: float, ops: Ops, zeros: Any = 0.0) -> None:
        self.config = config
        self.dt_s = dt_s
        self._ops = ops
        self.integral = zeros * 1.0
        self._e = zeros * 1.0
        self._u = zeros * 1.0

    def step(self, sp: SetpointSample, y_m: Any, v_m_s: Any, p_load_pa: Any) -> Any:
        """Valve command for this period (V)."""
        ops, c = self._ops, self.config
        e = sp.position_m - y_m
        u_raw = c.kp_v_m * e + c.ki_v_m_s * self.integral
        u = ops.maximum(ops.minimum(u_raw, c.max_voltage_v), -c.max_voltage_v)
        # integrate unless saturated with the error pushing further out
        winding = ((u_raw > c.max_voltage_v) & (e > 0.0)) | ((u_raw < -c.max_voltage_v) & (e < 0.0))
        integral = self.integral + ops.select(winding, 0.0 * e, e * self.dt_s)
        # a non-finite input never enters the integrator and never drives the valve
        ok = ops.isfinite(sp.position_m) & ops.isfinite(y_m) & ops.isfinite(integral)
        self.integral = ops.select(ok, integral, self.integral)
        u = ops.select(ok, u, 0.0 * self.integral)
        self._e, self._u = ops.select(ok, e, 0.0 * self.integral), u
        return u

    def status(self) -> dict[str, Any]:
        """Internal signals for logging: error, integral and command."""
        return {"z1_m": -self._e, "integral_m_s": self.integral, "control_v": self._u}


class PassiveController:
    """Valve closed (0 V): the cylinder is hydraulically locked.

    Only the passive suspension acts. The paper's "non-active control" case.
    """

    name = "passive"

    def __init__(self, zeros: Any = 0.0) -> None:
        self._zero = zeros * 0.0

    def step(self, sp: SetpointSample, y_m: Any, v_m_s: Any, p_load_pa: Any) -> Any:
        """Valve command for this period: always 0 V."""
        return self._zero

    def status(self) -> dict[str, Any]:
        """Internal signals for logging: the (zero) command."""
        return {"control_v": self._zero}


@dataclass(frozen=True)
class ArcConfig:
    """Gains and adaptation of the ARC.

    Gain rule [CHOSEN, docs/ARC.md]: the three error loops are spaced by about 2x and the
    fastest (k3) stays at 1/2.5 of the valve bandwidth (628 rad/s) and below the hydraulic
    natural frequency of the truth plant (about 350 rad/s), so the unmodelled valve and oil
    dynamics do not destabilise it: k1 = 50, k2 = 100 + 50, k3 = 150 + 100 (1/s).
    The robust parts k2s2, k3s2 satisfy k ≥ h²/(4ε) for the ε reported in ARC.md.
    Projection bounds: B ∈ [0, 6000] N s/m, A_f ∈ [0, 600] N, d ∈ ±9000 N (the paper's peak
    cylinder load 8697 N), C_t ∈ [0, 2e-12] m³/(s Pa); divided by the nominal mass.
    Adaptation rates Γ are set so that each estimate can cross a tenth of its range in about a
    second at the error levels of the paper's tests.
    """

    k1: float = 50.0
    k2s1: float = 100.0
    k2s2: float = 50.0
    k3s1: float = 150.0
    k3s2: float = 100.0
    gamma: tuple[float, float, float, float] = (3.0, 0.01, 0.3, 1.0e-28)
    theta_min: tuple[float, float, float, float] = (0.0, 0.0, -75.0, 0.0)
    theta_max: tuple[float, float, float, float] = (1000.0, 5.0, 75.0, 2.0e-12)
    suspension_viscous_n_s_m: float = SUSPENSION_VISCOUS_N_S_M
    """Viscous load of the suspension path added to the seal friction in θ1 = B/m: the
    designer knows it from the identified G(s). Without it the design model misses 98 % of
    the viscous load and the adaptation has to make up for it."""
    min_pressure_margin_pa: float = 0.2e6
    """Floor on P_s − P_r ∓ P_L in g(u) so the model inverse stays bounded at the extremes."""
    hydraulics: HydraulicModel = field(default_factory=HydraulicModel)

    def __post_init__(self) -> None:
        for name in ("k1", "k2s1", "k2s2", "k3s1", "k3s2", "min_pressure_margin_pa",
                     "suspension_viscous_n_s_m"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0 or (name in ("k1", "k2s1", "k3s1") and v == 0):
                raise ValueError(f"ArcConfig.{name} = {v!r}: must be finite and > 0")
        for name in ("gamma", "theta_min", "theta_max"):
            v = getattr(self, name)
            if len(v) != 4 or not all(math.isfinite(x) for x in v):
                raise ValueError(f"ArcConfig.{name} = {v!r}: must be 4 finite numbers")
        if any(g < 0 for g in self.gamma):
            raise ValueError(f"ArcConfig.gamma = {self.gamma!r}: must be >= 0")
        if any(lo >= hi for lo, hi in zip(self.theta_min, self.theta_max, strict=True)):
            raise ValueError("ArcConfig.theta_min must be below theta_max elementwise")

    def clip_theta(self, theta: Sequence[float]) -> list[float]:
        """θ clipped element by element into [theta_min, theta_max] (floats)."""
        return [min(max(float(t), lo), hi)
                for t, lo, hi in zip(theta, self.theta_min, self.theta_max, strict=True)]

    def theta_nominal(self) -> tuple[float, float, float, float]:
        """θ from the nominal hydraulic model: [B/m, A_f/m, f_n/m, C_t]."""
        h = self.hydraulics
        return (
            (h.viscous_friction_n_s_m + self.suspension_viscous_n_s_m) / h.moving_mass_kg,
            h.coulomb_friction_n / h.moving_mass_kg,
            h.disturbance_force_n / h.moving_mass_kg,
            h.leakage_m3_s_pa,
        )


class ArcController:
    """Adaptive robust controller (Yao's ARC by backstepping, discontinuous projection)."""

    name = "arc"

    def __init__(self, config: ArcConfig, dt_s: float, ops: Ops, zeros: Any = 0.0) -> None:
        self.config = config
        self.dt_s = dt_s
        self._ops = ops
        self.theta_hat = [zeros * 0.0 + t for t in config.clip_theta(config.theta_nominal())]
        h = config.hydraulics
        self._f1, self._f2, self._g0 = h.f1, h.f2, h.g0
        self._a_over_m = h.area_m2 / h.moving_mass_kg
        self._dps = h.supply_pressure_pa - h.return_pressure_pa
        self._umax = h.max_voltage_v
        self._kf = h.coulomb_shape_gain_s_m
        z = zeros * 0.0
        self._z = (z, z, z)
        self._u = z

    def step(self, sp: SetpointSample, y_m: Any, v_m_s: Any, p_load_pa: Any) -> Any:
        """Valve command for this period (V); advances the adaptation θ̂ by one period."""
        ops, c = self._ops, self.config
        k1 = c.k1
        k2 = c.k2s1 + c.k2s2
        k3 = c.k3s1 + c.k3s2
        f1, f2 = self._f1, self._f2
        th1, th2, th3, th4 = self.theta_hat
        x1, x2 = y_m, v_m_s
        x3 = self._a_over_m * p_load_pa
        xd, vd, ad, jd = sp.position_m, sp.velocity_m_s, sp.acceleration_m_s2, sp.jerk_m_s3
        kf = self._kf
        sf = (2.0 / math.pi) * ops.atan(kf * x2)
        dsf = (2.0 / math.pi) * kf / (1.0 + (kf * x2) ** 2)
        # step 1
        z1 = x1 - xd
        z2 = x2 - vd + k1 * z1
        # step 2: virtual control α2 and z3
        alpha2 = ad - k1 * (x2 - vd) + th1 * x2 + th2 * sf - th3 - k2 * z2
        z3 = x3 - alpha2
        # adaptation function and law (discrete projection onto the box)
        da_dx2 = -k1 + th1 + th2 * dsf - k2
        # φ2 = [-x2, -S_f, 1, 0], φ3 = -(∂α2/∂x2) φ2 + [0, 0, 0, -f2 x3]; τ = φ2 z2 + φ3 z3
        g1, g2, g3, g4 = c.gamma
        w3 = z2 - da_dx2 * z3
        dth = (g1 * (-x2 * w3), g2 * (-sf * w3), g3 * w3, g4 * (-f2 * x3 * z3))
        # calculable part of α̇2 (with the model's estimate of ẋ2 and the known θ̂̇)
        x2dot_hat = x3 - th1 * x2 - th2 * sf + th3
        alpha2_dot_c = (
            jd
            + (k1 + k2) * ad
            + k1 * k2 * vd
            - k1 * k2 * x2
            + da_dx2 * x2dot_hat
            + x2 * dth[0]
            + sf * dth[1]
            - dth[2]
        )
        # step 3: control law, g(u) evaluated with the sign of the flow the model part needs
        num = f1 * x2 + th4 * f2 * x3 + alpha2_dot_c - z2 - k3 * z3
        p_load = p_load_pa
        dp = self._dps - ops.sgn(num) * p_load
        g = self._g0 * ops.sqrt(ops.maximum(dp, c.min_pressure_margin_pa))
        u = num / g
        u = ops.maximum(ops.minimum(u, self._umax), -self._umax)
        # projection: an estimate at a bound stays there while the update points outward
        h = self.dt_s
        lo, hi = c.theta_min, c.theta_max
        mx, mn = ops.maximum, ops.minimum
        new = [
            mx(mn(th1 + h * dth[0], hi[0]), lo[0]),
            mx(mn(th2 + h * dth[1], hi[1]), lo[1]),
            mx(mn(th3 + h * dth[2], hi[2]), lo[2]),
            mx(mn(th4 + h * dth[3], hi[3]), lo[3]),
        ]
        # NaN guard: with any non-finite input (or result) θ̂ keeps its value and the command
        # is 0 V. The check is on the inputs too: ±Inf would be clipped to finite values by
        # the projection and the saturation and pass unnoticed otherwise.
        fin = ops.isfinite
        ok = fin(x1) & fin(x2) & fin(p_load_pa) & fin(xd) & fin(vd) & fin(ad) & fin(jd) & fin(u)
        for t in new:
            ok = ok & fin(t)
        zero = 0.0 * th1
        self.theta_hat = [ops.select(ok, t_new, t_old)
                          for t_new, t_old in zip(new, self.theta_hat, strict=True)]
        u = ops.select(ok, u, zero)
        self._z = (ops.select(ok, z1, zero), ops.select(ok, z2, zero), ops.select(ok, z3, zero))
        self._u = u
        return u

    def status(self) -> dict[str, Any]:
        """Internal signals for logging: z1..z3, θ̂ and the command."""
        z1, z2, z3 = self._z
        return {"z1_m": z1, "z2_m_s": z2, "z3_m_s2": z3, "theta_hat": list(self.theta_hat),
                "control_v": self._u}


def make_controller(
    name: str,
    dt_s: float,
    ops: Ops,
    zeros: Any = 0.0,
    arc: ArcConfig | None = None,
    pi: PiConfig | None = None,
) -> Controller:
    """Build a controller by name: 'arc', 'pi' or 'passive'."""
    if name == "arc":
        return ArcController(arc or ArcConfig(), dt_s, ops, zeros)
    if name == "pi":
        return PiController(pi or PiConfig(), dt_s, ops, zeros)
    if name == "passive":
        return PassiveController(zeros)
    raise ValueError(f"controller {name!r}: allowed {', '.join(CONTROLLER_NAMES)}")
