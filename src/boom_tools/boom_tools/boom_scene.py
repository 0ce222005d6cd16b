"""Geometry of the live view's 3D scene: the target surface, the platform (chassis) and the boom.

Pure numpy; boom_tools.rerun_adapter turns it into rerun entities. World frame REP-103: x
forward, y left, z up, origin on the target surface under the boom centre at rest.

Dimensions (schematic where the paper gives no figure):

- boom: 28 m wide [PAPER: the 28 m boom of the test rig], drawn as a 0.15 m x 28 m x 0.15 m
  beam; the two height sensors at y = ±13 m (config/roll_estimator.yaml, SensorLayout:
  1 m in from the tips);
- nozzles every 0.5 m [CHOSEN: the usual spacing of field-sprayer booms, and the spacing the
  plant's 0.5 m nominal height is chosen for, boom_plant_sim.sensor_models.SensorLayout], i.e. 56
  nozzles at y = ±0.25, ±0.75, ..., ±13.75 m, each covering its 0.5 m strip of the 28 m swath;
- boom centre 0.5 m above the target at rest (SensorLayout.nominal_height_m), hanging from the
  pendulum pivot O 0.82 m higher (docs/MODEL.md: pendulum length L = 0.82 m); the rod is drawn
  vertical and the boom turned by its absolute roll about its centre;
- chassis: a 4 m x 2.5 m x 1 m box [CHOSEN, drawing only] ahead of the boom, moved by the
  platform's six DOFs about the pivot O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["BOOM_WIDTH_M", "NOZZLE_SPACING_M", "BoomScene", "Pose", "rpy_quaternion"]

BOOM_WIDTH_M = 28.0
NOZZLE_SPACING_M = 0.5
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Pose:
    """A rigid transform: translation (m) and rotation as a unit quaternion (x, y, z, w)."""

    translation: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]


def rpy_quaternion(roll_rad: float, pitch_rad: float = 0.0,
                   yaw_rad: float = 0.0) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll) (REP-103 fixed-axis RPY)."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def rpy_quaternions(roll: FloatArray, pitch: FloatArray, yaw: FloatArray) -> FloatArray:
    """Vectorised rpy_quaternion: (n, 4) quaternions (x, y, z, w)."""
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return np.column_stack((sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy))


@dataclass(frozen=True)
class BoomScene:
    """Dimensions of the drawing (see the module docstring for their sources)."""

    boom_width_m: float = BOOM_WIDTH_M
    nozzle_spacing_m: float = NOZZLE_SPACING_M
    sensor_positions_m: tuple[float, ...] = (13.0, -13.0)
    boom_height_m: float = 0.5
    rod_length_m: float = 0.82
    chassis_size_m: tuple[float, float, float] = (4.0, 2.5, 1.0)
    chassis_offset_m: tuple[float, float, float] = (2.6, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (self.boom_width_m > 0 and 0 < self.nozzle_spacing_m <= self.boom_width_m):
            raise ValueError("BoomScene: need boom_width_m > 0 and 0 < nozzle_spacing_m <= it")

    @property
    def pivot_height_m(self) -> float:
        """Height of the pendulum pivot O above the target at rest (m)."""
        return self.boom_height_m + self.rod_length_m

    def nozzle_positions_m(self) -> FloatArray:
        """Lateral positions of the nozzles (m, +y left), one per spacing, centred."""
        n = round(self.boom_width_m / self.nozzle_spacing_m)
        return np.asarray((np.arange(n) - 0.5 * (n - 1)) * self.nozzle_spacing_m,
                          dtype=np.float64)

    def nozzle_points(self) -> FloatArray:
        """(n, 3) nozzle positions in the boom frame (0.1 m below the beam axis)."""
        y = self.nozzle_positions_m()
        return np.column_stack((np.zeros_like(y), y, np.full_like(y, -0.1)))

    def sensor_points(self) -> FloatArray:
        """(k, 3) height sensor positions in the boom frame."""
        y = np.asarray(self.sensor_positions_m, dtype=float)
        return np.column_stack((np.zeros_like(y), y, np.full_like(y, -0.1)))

    def boom_poses(self, boom_roll: FloatArray, surge: FloatArray, sway: FloatArray,
                   heave: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Boom frames in the world: (n, 3) translations, (n, 4) quaternions.

        The boom centre hangs the rod length below the pivot, which rides on the platform's
        translations; the boom is turned by its absolute roll.
        """
        n = boom_roll.shape[0]
        trans = np.column_stack((surge, sway, self.boom_height_m + heave))
        z = np.zeros(n)
        return trans, rpy_quaternions(boom_roll, z, z)

    def platform_poses(self, roll: FloatArray, pitch: FloatArray, yaw: FloatArray,
                       surge: FloatArray, sway: FloatArray,
                       heave: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Platform frames (origin at the pivot O) in the world: translations, quaternions."""
        trans = np.column_stack((surge, sway, self.pivot_height_m + heave))
        return trans, rpy_quaternions(roll, pitch, yaw)

    def ground_poses(self, target_roll: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Target surface frames: the plane z = 0 turned by the target roll about x."""
        n = target_roll.shape[0]
        z = np.zeros(n)
        return np.zeros((n, 3)), rpy_quaternions(target_roll, z, z)

    def nozzle_heights_m(self, roll_to_target_rad: float, centre_height_m: float) -> FloatArray:
        """Height of each nozzle above the target for a boom rolled by roll_to_target_rad."""
        return centre_height_m + self.nozzle_positions_m() * math.tan(roll_to_target_rad)
