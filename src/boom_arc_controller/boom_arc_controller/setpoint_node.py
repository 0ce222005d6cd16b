"""setpoint: measured roll to target -> desired cylinder trajectory (position .. jerk).

Pairs ``/boom/roll`` (boom_msgs/RollEstimate) with ``/boom/cylinder/state`` of the same stamp
and publishes ``/boom/cylinder/setpoint`` (boom_msgs/CylinderSetpoint) with that stamp. The
algorithm is boom_arc_controller.setpoint.SetpointGenerator.
"""

from __future__ import annotations

import sys
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

from boom_msgs.msg import CylinderSetpoint, CylinderState, RollEstimate
from boom_sensors.ros_params import declare_schema, run_node
from boom_sensors.schema import Param, Schema
from boom_sensors.stamp_pairing import StampPairer

from .nominal import SuspensionModel
from .numeric import SCALAR_OPS
from .setpoint import SetpointConfig, SetpointGenerator

__all__ = ["SCHEMA", "SetpointNode", "main"]

_SM = SuspensionModel()
_SC = SetpointConfig()
SCHEMA = Schema(
    node="setpoint",
    params=(
        Param("control_period_s", 0.0005, "control period the filter is discretised for "
              "(paper: 0.5 ms)", unit="s", min=1e-4, max=0.01, read_only=True),
        Param("filter_time_constant_s", _SC.filter_time_constant_s, "τ of the IMC filter "
              "Q(s) = (6τs+1)/(τs+1)^6", unit="s", min=1e-3, max=1.0),
        Param("stroke_limit_m", _SC.stroke_limit_m, "soft limit on |y_d|, inside the ±0.1 m "
              "end stops", unit="m", min=1e-3, max=0.1),
        Param("model.c0", _SM.c0, "suspension model numerator c0 (β in deg, l_d in m)",
              unit="deg/m", exclusive_min=True, min=0.0, max=1e4),
        Param("model.c1", _SM.c1, "numerator c1", unit="deg s/m", exclusive_min=True, min=0.0,
              max=1e4),
        Param("model.b0", _SM.b0, "denominator b0 = ω_n²", unit="1/s²", exclusive_min=True,
              min=0.0, max=1e3),
        Param("model.b1", _SM.b1, "denominator b1 = 2ζω_n", unit="1/s", exclusive_min=True,
              min=0.0, max=1e3),
    ),
)

RELIABLE = QoSProfile(reliability=QoSReliabilityPolicy.RELIABLE,
                      history=QoSHistoryPolicy.KEEP_LAST, depth=10)


class SetpointNode(Node):
    """Thin wrapper around SetpointGenerator."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("setpoint", **kwargs)
        self.values = declare_schema(self, SCHEMA, self._apply)
        self.generator = self._make(self.values)
        self.pub = self.create_publisher(CylinderSetpoint, "/boom/cylinder/setpoint", RELIABLE)
        self.pairer = StampPairer(2, self._on_pair, lambda: self.pub.publish(self._out))
        self.create_subscription(RollEstimate, "/boom/roll",
                                 lambda m: self.pairer.put(0, m), RELIABLE)
        self.create_subscription(CylinderState, "/boom/cylinder/state",
                                 lambda m: self.pairer.put(1, m), RELIABLE)
        self._out = CylinderSetpoint()
        self._out.header.frame_id = "boom_cylinder"

    @staticmethod
    def _make(v: dict[str, Any]) -> SetpointGenerator:
        model = SuspensionModel(c0=v["model.c0"], c1=v["model.c1"], c2=0.0,
                                b0=v["model.b0"], b1=v["model.b1"])
        cfg = SetpointConfig(v["filter_time_constant_s"], v["stroke_limit_m"])
        return SetpointGenerator(v["control_period_s"], SCALAR_OPS, model, cfg)

    def _apply(self, values: dict[str, Any]) -> None:
        """Rebuild the generator for new parameters; it inherits the old filter state."""
        old = self.generator
        new = self._make(values)
        new.adopt_state(old)
        self.generator = new
        self.values = values

    def _on_pair(self, roll: RollEstimate, state: CylinderState) -> None:
        sp = self.generator.step(roll.roll_rad, state.position_m)
        out = self._out
        out.header.stamp = roll.header.stamp
        out.position_m = sp.position_m
        out.velocity_m_s = sp.velocity_m_s
        out.acceleration_m_s2 = sp.acceleration_m_s2
        out.jerk_m_s3 = sp.jerk_m_s3
        out.valid = True
        self.pub.publish(out)


def main(args: list[str] | None = None) -> int:
    """Console script: ros2 run boom_arc_controller setpoint --ros-args --params-file ..."""
    return run_node(SetpointNode, args)


if __name__ == "__main__":
    sys.exit(main())
