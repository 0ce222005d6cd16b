"""Closed-chain kinematics of the pendulum suspension: boom roll <-> cylinder displacement.

Geometry (support-frame coordinates, x to the right when looking along the boom, z up; the
figure is Fig. 3 of the paper):

- the pendulum rod OP of length L hangs from pivot O = (0, 0) at angle φ to the vertical,
  so P = (L sin φ, -L cos φ); P is the boom's centre of mass;
- the boom turns about P by β; the cylinder's boom-side pin R sits a lever ρ above P:
  R = P + ρ (-sin β, cos β);
- the cylinder's frame-side pin A = (l_d0, ρ - L) is fixed, so with φ = β = 0 the cylinder is
  horizontal with its mid-stroke length l_d0;
- the cylinder displacement is y = |A - R| - l_d0 (paper eq. 2).

Eliminating the angle between OP and PR gives the rod angle as a linear function of the
generalised coordinates, φ = a1 β + a2 l_d (paper eq. 5; the paper justifies the linearisation
by |β| <= 6°). With the rod held vertical the chain gives the paper's geometric figure
±6° <-> ±81 mm; with the rod swinging as eq. 5 says, the effective lever dy/dβ is smaller.
The values of a1 and a2 are not in the paper's text. Here a2 = 0 and a1 is [DERIVED]: it is
the value for which the effective lever equals the one implied by the paper's identified
G(s) together with its passive test (3.21° boom roll for 3° platform roll at 0.1 Hz), see
docs/MODEL.md. That lever, 0.575 m, is what the plant's linear roll model uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from boom_model.nominal_model import DEG, calibrate_suspension

__all__ = ["SuspensionGeometry"]


def _lever_for_paper_stroke(stroke_m: float, roll_rad: float, length_m: float) -> float:
    """Lever ρ for which the rigid chain (φ = 0) turns roll_rad into stroke_m (bisection)."""
    lo, hi = 0.1, 5.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        rx = -mid * math.sin(roll_rad)
        rz = mid * math.cos(roll_rad)
        y = math.hypot(length_m - rx, mid - rz) - length_m
        if y < stroke_m:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


_EFFECTIVE_LEVER_M = calibrate_suspension().lever_m
_PAPER_ROLL_RAD = 6.0 * DEG
_PAPER_STROKE_M = 0.081
_MID_LENGTH_M = 0.55


@dataclass(frozen=True)
class SuspensionGeometry:
    """Dimensions of the suspension linkage (SI units).

    Attributes:
        rod_length_m: Pendulum rod length L = |OP| [CHOSEN]: equal to the effective pendulum
            length 0.82 m implied by the gravity stiffness of the calibrated roll model
            (k_g = M g L, docs/MODEL.md).
        lever_m: Lever ρ = |PR| [DERIVED]: the value for which the rigid chain gives the
            paper's ±6° <-> ±81 mm (0.775 m).
        mid_length_m: Cylinder pin-to-pin length at mid stroke l_d0 [CHOSEN]: 0.55 m, a
            200 mm stroke double-rod cylinder with clevis mounts.
        a1: Rod angle per boom roll in eq. 5 (rad/rad) [DERIVED], see the module docstring.
        a2: Rod angle per cylinder length in eq. 5 (rad/m) [CHOSEN 0].
    """

    rod_length_m: float = 0.82
    lever_m: float = _lever_for_paper_stroke(_PAPER_STROKE_M, _PAPER_ROLL_RAD, _MID_LENGTH_M)
    mid_length_m: float = _MID_LENGTH_M
    a1: float = (
        _lever_for_paper_stroke(_PAPER_STROKE_M, _PAPER_ROLL_RAD, _MID_LENGTH_M)
        - _EFFECTIVE_LEVER_M
    ) / 0.82
    a2: float = 0.0

    def __post_init__(self) -> None:
        for name in ("rod_length_m", "lever_m", "mid_length_m"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"SuspensionGeometry.{name} = {value!r}: must be finite and > 0")
        if not (math.isfinite(self.a1) and math.isfinite(self.a2)):
            raise ValueError("SuspensionGeometry.a1 and a2 must be finite")

    def _stroke(self, roll_rad: float, rod_angle_rad: float) -> float:
        big_l, rho, l0 = self.rod_length_m, self.lever_m, self.mid_length_m
        rx = big_l * math.sin(rod_angle_rad) - rho * math.sin(roll_rad)
        rz = -big_l * math.cos(rod_angle_rad) + rho * math.cos(roll_rad)
        ax, az = l0, rho - big_l
        return math.hypot(ax - rx, az - rz) - l0

    def stroke_rigid_m(self, roll_rad: float) -> float:
        """Cylinder displacement for boom roll roll_rad with the rod held vertical (φ = 0)."""
        return self._stroke(roll_rad, 0.0)

    def stroke_m(self, roll_rad: float) -> float:
        """Cylinder displacement for boom roll roll_rad with the rod on eq. 5.

        Solves y = chain(β, φ = a1 β + a2 (l_d0 + y)) by fixed-point iteration (the map is a
        contraction for the small a2 allowed here).
        """
        if not math.isfinite(roll_rad):
            raise ValueError(f"roll_rad = {roll_rad!r}: must be finite")
        y = 0.0
        for _ in range(50):
            phi = self.a1 * roll_rad + self.a2 * y
            y_new = self._stroke(roll_rad, phi)
            if abs(y_new - y) < 1e-13:
                return y_new
            y = y_new
        return y

    def roll_rad(self, stroke_m: float) -> float:
        """Inverse of stroke_m: boom roll for a cylinder displacement (bisection, |β| < 30°)."""
        if not math.isfinite(stroke_m):
            raise ValueError(f"stroke_m = {stroke_m!r}: must be finite")
        lo, hi = -30.0 * DEG, 30.0 * DEG
        if not self.stroke_m(lo) <= stroke_m <= self.stroke_m(hi):
            raise ValueError(
                f"stroke_m = {stroke_m:.4f} m is outside the linkage's range "
                f"[{self.stroke_m(lo):.4f}, {self.stroke_m(hi):.4f}] m"
            )
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if self.stroke_m(mid) < stroke_m:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    @property
    def effective_lever_m(self) -> float:
        """dy/dβ at β = 0 with the rod on eq. 5: the lever of the linear roll model."""
        return (self.lever_m - self.rod_length_m * self.a1) / (
            1.0 + self.rod_length_m * self.a2
        )
