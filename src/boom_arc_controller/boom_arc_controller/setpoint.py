"""Setpoint generation: measured roll to target -> desired cylinder trajectory (x1d in C³).

The paper's Fig. 7: the height sensors give the boom's roll to the target β, the boom must be
parallel to the target (β_d = -β), and the suspension model turns that into the cylinder
trajectory y_d the servo controller tracks. Here this is an internal-model (IMC) structure
around the paper's identified suspension model G_m(s) = β/l_d:

    d̂   = β_meas − G_m(s) y_meas               roll that the cylinder has not caused
    y_d = −Q(s) G_m(s)⁻¹ d̂,   Q(s) = (n τ s + 1)/(τ s + 1)^n,  n = 6

G_m is minimum phase (its zero at −c0/c1 = −2.59 rad/s), so G_m⁻¹ is stable. Q has unit DC gain
and a double zero of 1 − Q at s = 0 (the numerator n τ s + 1 cancels the first-order term), so
the residual roll (1 − Q) d̂ falls as (τ ω)², and Q G_m⁻¹ has relative degree 4: position,
velocity, acceleration and jerk of y_d are all outputs of the filter state (no feed-through),
as the ARC's backstepping design needs (x1d ∈ C³).

IMC keeps zero steady-state roll error for any error in the model's gain, and the model only
has to be right for stability (robust stability |1 − G/G_m| |Q| < 1).

The filter is a cascade of six first-order lags w1..w6 followed by the polynomial part of
(n τ s + 1)(s² + b1 s + b0)/(c1 s + c0) = q2 s² + q1 s + q0 + R/(c1 s + c0):

    y_d = q2 w6'' + q1 w6' + q0 w6 + e,  c1 ė = R w6 − c0 e,

with w6^(k) = τ^-k Σ_j C(k, j) (−1)^(k−j) w_(6−j) for k <= 5. The 7-state filter
[w1..w6, e] is discretised exactly (matrix exponential) for an input held over the control
period, so every output is the exact sample of the continuous filter driven by the held input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import comb
from typing import Any

from boom_model.array_ops import Ops
from boom_model.nominal_model import DEG, SuspensionModel

__all__ = ["ReengageBlend", "SetpointConfig", "SetpointGenerator", "SetpointSample"]

_ORDER = 6


@dataclass(frozen=True)
class SetpointConfig:
    """Parameters of the setpoint generator.

    Attributes:
        filter_time_constant_s: τ of Q(s). Default 0.03 s: the residual |1 − Q| is 15 (τω)²,
            0.5 % at 0.1 Hz and 2 % at 0.2 Hz, while the trajectory's bandwidth (about
            1/τ = 33 rad/s) stays an order of magnitude below the servo's hydraulic natural
            frequency (about 350 rad/s).
        stroke_limit_m: Soft limit on |y_d|: 95 mm, 5 mm inside the ±100 mm end stops.
    """

    filter_time_constant_s: float = 0.03
    stroke_limit_m: float = 0.095

    def __post_init__(self) -> None:
        if not (
            math.isfinite(self.filter_time_constant_s)
            and 1e-3 <= self.filter_time_constant_s <= 1.0
        ):
            raise ValueError(
                f"filter_time_constant_s = {self.filter_time_constant_s!r}: allowed 0.001 to 1.0 s"
            )
        if not (math.isfinite(self.stroke_limit_m) and 0.0 < self.stroke_limit_m <= 0.1):
            raise ValueError(f"stroke_limit_m = {self.stroke_limit_m!r}: allowed (0, 0.1] m")


@dataclass
class SetpointSample:
    """Desired cylinder trajectory at one instant (m, m/s, m/s², m/s³)."""

    position_m: Any
    velocity_m_s: Any
    acceleration_m_s2: Any
    jerk_m_s3: Any
    disturbance_rad: Any
    """d̂: the roll to target that the cylinder has not caused (rad)."""


class SetpointGenerator:
    """Discrete-time IMC setpoint generator (state held here, floats or numpy arrays).

    Args:
        dt_s: Control period (s).
        model: The suspension model G_m (defaults to the paper's identified one).
        config: Filter and limit parameters.
        ops: Elementwise maths (SCALAR_OPS for one run, ARRAY_OPS for a batch).
        zeros: Initial value of every state (0.0, or ``np.zeros(n)`` for a batch of n).
    """

    def __init__(
        self,
        dt_s: float,
        ops: Ops,
        model: SuspensionModel | None = None,
        config: SetpointConfig | None = None,
        zeros: Any = 0.0,
    ) -> None:
        self.model = model or SuspensionModel()
        self.config = config or SetpointConfig()
        self.dt_s = dt_s
        self._ops = ops
        m = self.model
        tau = self.config.filter_time_constant_s
        # G_m in rad/m, c2 (-0.0058, below 1e-4 of c1 s + c0 up to 1 Hz) dropped
        c1, c0 = m.c1 * DEG, m.c0 * DEG
        b1, b0 = m.b1, m.b0
        n_tau = _ORDER * tau
        p3, p2, p1, p0 = n_tau, n_tau * b1 + 1.0, n_tau * b0 + b1, b0
        q2 = p3 / c1
        q1 = (p2 - q2 * c0) / c1
        q0 = (p1 - q1 * c0) / c1
        self._rem = p0 - q0 * c0
        self._c0_rad, self._b0 = c0, b0
        # exact discretisation of the 7-state filter x = [w1..w6, e] for an input ramping
        # linearly from the previous to the newest measurement over the period (first-order
        # hold): the filter sees a continuous input, so even the jerk is free of the
        # sample-rate ripple a held (staircase) input would put on it
        self._ad, self._b_prev, self._b_new = _foh_filter(tau, self._rem, c1, c0, dt_s)
        # output rows over the state x = [w1..w6, e]: w6^(k) = sum_j C(k,j)(-1)^(k-j) w_(6-j)/τ^k
        def d_row(k: int) -> list[float]:
            row = [0.0] * 7
            for j in range(k + 1):
                row[5 - j] += comb(k, j) * (-1.0) ** (k - j) / tau**k
            return row

        def lin(*terms: tuple[float, list[float]]) -> list[float]:
            return [sum(a * r[i] for a, r in terms) for i in range(7)]

        # e^(k+1) = (R w6^(k) - c0 e^(k)) / c1
        e_rows = [[0.0] * 6 + [1.0]]
        for k in range(3):
            e_rows.append(lin((self._rem / c1, d_row(k)), (-c0 / c1, e_rows[-1])))
        self._rows = tuple(
            tuple(lin((q2, d_row(k + 2)), (q1, d_row(k + 1)), (q0, d_row(k)), (1.0, e_rows[k])))
            for k in range(4)
        )
        # model G_m(s) = (c1 s + c0)/(s² + b1 s + b0), exact ZOH of its state space
        self._gm = _zoh_second_order(b1, b0, c1, c0, dt_s)
        self.reset(zeros)

    def reset(self, zeros: Any = 0.0) -> None:
        """Zero every state (bumpless start from a centred cylinder)."""
        import numpy as np

        self._vec = isinstance(zeros, np.ndarray)
        # filter state x = [w1..w6, e]: a list of floats, or a (7, N) array for a batch
        self._x: Any = np.zeros((7, len(zeros))) + zeros if self._vec else [zeros * 1.0] * 7
        if self._vec:
            self._ad_np = np.array(self._ad)
            self._bp_np = np.array(self._b_prev)[:, None]
            self._bn_np = np.array(self._b_new)[:, None]
            self._rows_np = np.array(self._rows)
        self._m1 = zeros * 1.0
        self._m2 = zeros * 1.0
        self._r_prev = zeros * 1.0

    def reinitialise(self, position_m: Any, model_at_rest: bool = False) -> None:
        """Restart the filter at rest at ``position_m`` (bumpless re-engage after a hold).

        The filter state becomes the steady state whose output is y_d = position_m with every
        derivative zero: the lags w1..w6 at r0 = G_m(0) y and e = R r0 / c0 (the DC gain of
        Q G_m⁻¹ is 1/G_m(0)). From there the trajectory converges to the roll-derived target
        with the filter's own dynamics (C³, no jump). The model state G_m y is kept: it follows
        the measured stroke, so d̂ stays right. ``model_at_rest`` also sets the model state to
        rest at ``position_m`` (when the stroke measurement itself was missing or bad).
        """
        if model_at_rest:
            self._m1 = position_m / self._b0
            self._m2 = 0.0 * position_m
        self._filter_at_rest(position_m * (self._c0_rad / self._b0))

    def restart(self, roll_meas_rad: Any, stroke_meas_m: Any, model_at_rest: bool = False) -> None:
        """Restart the filter at rest at the roll-derived target (after inputs it could not use).

        The filter input r = -d̂ is taken as constant: the filter state becomes its steady
        state for the current d̂ = β - G_m y, so the next samples are the target at rest with
        no transient (a restart at any other point would start the IMC's response to a step,
        whose derivatives are large). ``model_at_rest`` first sets the model state to rest at
        ``stroke_meas_m``. The node hands over from the cylinder with a ReengageBlend.
        """
        if model_at_rest:
            self._m1 = stroke_meas_m / self._b0
            self._m2 = 0.0 * stroke_meas_m
        self._filter_at_rest(-(roll_meas_rad - self.model_roll_rad()))

    def _filter_at_rest(self, r0: Any) -> None:
        import numpy as np

        e0 = self._rem * r0 / self._c0_rad
        if self._vec:
            self._x = np.vstack([np.broadcast_to(r0, self._x.shape[1:])] * 6
                                + [np.broadcast_to(e0, self._x.shape[1:])]).astype(float)
        else:
            self._x = [r0 * 1.0] * 6 + [e0 * 1.0]
        self._r_prev = r0 * 1.0

    def adopt_state(self, other: SetpointGenerator) -> None:
        """Continue from another generator's filter and model states (parameter change)."""
        self._x = other._x.copy() if self._vec else list(other._x)
        self._m1, self._m2 = other._m1, other._m2
        self._r_prev = other._r_prev

    def model_roll_rad(self) -> Any:
        """G_m y: the roll the model attributes to the cylinder so far."""
        return self._gm[4] * self._m1 + self._gm[5] * self._m2

    def step(self, roll_meas_rad: Any, stroke_meas_m: Any) -> SetpointSample:
        """Advance one control period with the newest roll and stroke measurement."""
        ops = self._ops
        d_hat = roll_meas_rad - self.model_roll_rad()
        r = -d_hat
        # outputs from the current state (no feed-through: relative degree 4)
        x = self._x
        if self._vec:
            # column by column: the same summation order as the scalar path (bit-identical)
            rows = self._rows_np
            o = rows[:, 0:1] * x[0]
            for j in range(1, 7):
                o = o + rows[:, j : j + 1] * x[j]
            pos, vel, acc_, jerk = o
        else:
            w1, w2, w3, w4, w5, w6, e0 = x
            out = []
            for c in self._rows:
                out.append(c[0] * w1 + c[1] * w2 + c[2] * w3 + c[3] * w4 + c[4] * w5
                           + c[5] * w6 + c[6] * e0)
            pos, vel, acc_, jerk = out
        lim = self.config.stroke_limit_m
        inside = ops.abs(pos) <= lim
        sample = SetpointSample(
            position_m=ops.maximum(ops.minimum(pos, lim), -lim),
            velocity_m_s=ops.select(inside, vel, 0.0 * vel),
            acceleration_m_s2=ops.select(inside, acc_, 0.0 * acc_),
            jerk_m_s3=ops.select(inside, jerk, 0.0 * jerk),
            disturbance_rad=d_hat,
        )
        # state update (first-order hold from r_prev to r; Ad is lower triangular)
        r_prev = self._r_prev
        self._r_prev = r
        if self._vec:
            ad = self._ad_np
            nx = self._bp_np * r_prev + self._bn_np * r
            for j in range(7):
                nx = nx + ad[:, j : j + 1] * x[j]
            self._x = nx
        else:
            a, bp, bn = self._ad, self._b_prev, self._b_new
            new = []
            for i in range(7):
                row = a[i]
                acc = bp[i] * r_prev + bn[i] * r
                for j in range(i + 1):
                    acc = acc + row[j] * x[j]
                new.append(acc)
            self._x = new
        self.advance_model(stroke_meas_m)
        return sample

    def advance_model(self, stroke_meas_m: Any) -> None:
        """Advance the model state G_m y by one period with the measured stroke.

        `step` does this itself; a node that holds (no valid roll) calls it alone so that d̂
        stays right for the re-engagement.
        """
        g = self._gm
        m1, m2 = self._m1, self._m2
        self._m1 = g[0] * m1 + g[1] * m2 + g[6] * stroke_meas_m
        self._m2 = g[2] * m1 + g[3] * m2 + g[7] * stroke_meas_m


class ReengageBlend:
    """C³ hand-over from where the cylinder is to the generator's trajectory (re-engage).

    When the valve is driven again after a hold, the published setpoint must start at the
    cylinder (position, and velocity, acceleration and jerk of the cylinder at rest: 0) and
    reach the roll-derived trajectory without a step in any derivative. `start` takes the
    offsets o_k = (start value − trajectory value) of position .. jerk; `apply` adds
    o(t) = Σ c_i t^i (degree 7), whose value and first three derivatives are the offsets at
    t = 0 and zero at t = duration_s, to each trajectory sample; after that it adds nothing.

    Args:
        duration_s: Length of the hand-over (s).
        dt_s: Control period (s).
    """

    def __init__(self, duration_s: float, dt_s: float) -> None:
        if not (math.isfinite(duration_s) and duration_s > 0.0):
            raise ValueError(f"duration_s = {duration_s!r}: must be a finite number > 0 s")
        self.duration_s = duration_s
        self.dt_s = dt_s
        self._c: list[float] = []
        self._n = 0
        self._steps = 0

    @property
    def active(self) -> bool:
        """True while the hand-over adds an offset."""
        return self._n < self._steps

    def start(self, p0: float, v0: float, a0: float, j0: float) -> None:
        """Begin a hand-over with these offsets (m, m/s, m/s², m/s³)."""
        import numpy as np

        t = self.duration_s
        c = [p0, v0, a0 / 2.0, j0 / 6.0]
        # o^(k)(T) = 0, k = 0..3, for the unknown c4..c7
        m = np.array([[math.perm(i, k) * t ** (i - k) for i in range(4, 8)] for k in range(4)])
        rhs = -np.array([sum(math.perm(i, k) * c[i] * t ** (i - k) for i in range(k, 4))
                         for k in range(4)])
        c += [float(x) for x in np.linalg.solve(m, rhs)]
        self._c = c
        self._n = 0
        self._steps = max(1, round(t / self.dt_s))

    def cancel(self) -> None:
        """Stop adding an offset."""
        self._steps = self._n = 0

    def apply(self, sp: SetpointSample) -> SetpointSample:
        """The sample plus the hand-over offset of this period; advances one period."""
        if not self.active:
            return sp
        t = self._n * self.dt_s
        self._n += 1
        c = self._c
        o = [sum(math.perm(i, k) * c[i] * t ** (i - k) for i in range(k, 8)) for k in range(4)]
        return SetpointSample(sp.position_m + o[0], sp.velocity_m_s + o[1],
                              sp.acceleration_m_s2 + o[2], sp.jerk_m_s3 + o[3],
                              sp.disturbance_rad)


def _zoh_second_order(
    b1: float, b0: float, c1: float, c0: float, dt_s: float
) -> tuple[float, float, float, float, float, float, float, float]:
    """Exact ZOH of (c1 s + c0)/(s² + b1 s + b0) in controllable form.

    Returns (a11, a12, a21, a22, cx1, cx2, bd1, bd2) with x' = A x + B u, y = c0 x1 + c1 x2.
    """
    import numpy as np
    from scipy.linalg import expm

    a = np.array([[0.0, 1.0], [-b0, -b1]])
    b = np.array([[0.0], [1.0]])
    aug = np.zeros((3, 3))
    aug[:2, :2] = a * dt_s
    aug[:2, 2:] = b * dt_s
    e = expm(aug)
    ad, bd = e[:2, :2], e[:2, 2]
    return (
        float(ad[0, 0]), float(ad[0, 1]), float(ad[1, 0]), float(ad[1, 1]),
        c0, c1, float(bd[0]), float(bd[1]),
    )


def _foh_filter(
    tau: float, rem: float, c1: float, c0: float, dt_s: float
) -> tuple[tuple[tuple[float, ...], ...], tuple[float, ...], tuple[float, ...]]:
    """Exact first-order-hold discretisation of the lag cascade plus the e-state.

    For ẋ = A x + B r with r ramping from r_prev to r_new over [0, h]:
    x(h) = Ad x(0) + (Γ0 − Γ1) r_prev + Γ1 r_new,
    Γ0 = ∫ e^{Aσ} dσ B, Γ1 = (1/h) ∫ e^{A(h−s)} s ds B.
    """
    import numpy as np
    from scipy.linalg import expm

    a = np.zeros((7, 7))
    b = np.zeros(7)
    for i in range(6):
        a[i, i] = -1.0 / tau
        if i > 0:
            a[i, i - 1] = 1.0 / tau
    b[0] = 1.0 / tau
    a[6, 5] = rem / c1
    a[6, 6] = -c0 / c1
    aug = np.zeros((9, 9))
    aug[:7, :7] = a * dt_s
    aug[:7, 7] = b * dt_s
    aug[7, 8] = 1.0
    e = expm(aug)
    ad, g0, g1 = e[:7, :7], e[:7, 7], e[:7, 8]
    return (
        tuple(tuple(float(v) for v in row) for row in ad),
        tuple(float(v) for v in g0 - g1),
        tuple(float(v) for v in g1),
    )
