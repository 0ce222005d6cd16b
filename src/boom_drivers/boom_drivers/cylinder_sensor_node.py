"""cylinder_sensor: the roll cylinder's position and pressure sensors, a lifecycle node.

Polls its backend (boom_drivers.sensor_backends: ``sim`` or ``can``, a sensor module's frame
with the rod position and both chamber pressures) every ``poll_period_s`` while active and
publishes each new sample as boom_msgs/CylinderState on ``topic`` (``/boom/cylinder/state``):
position m (0 = mid stroke, + extended), pressures Pa, load pressure p_A − p_B, velocity NaN
(not measured; the controller estimates it). Stamps are the node's clock (wall time on the
sprayer). Lifecycle and /diagnostics as height_sensor (`PolledSensorNode`).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

from boom_drivers.ros_polled_sensor import PolledSensorNode
from boom_drivers.sensor_backends import (
    CYLINDER_BACKENDS,
    CylinderReading,
    open_cylinder_backend,
)
from boom_msgs.msg import CylinderState
from boom_ros_toolkit.decimation import view_rate_param
from boom_ros_toolkit.ros_params import run_node
from boom_ros_toolkit.ros_qos import PUBLISH_QOS
from boom_ros_toolkit.ros_view import ViewedPublisher
from boom_ros_toolkit.schema import Param, Schema, valid_topic_names

__all__ = ["SCHEMA", "CylinderSensorNode", "main"]

SCHEMA = Schema(
    node="cylinder_sensor",
    params=(
        Param("autostart", True, "Configure and activate the lifecycle node at start",
              read_only=True),
        Param("backend", "sim", "Where the samples come from: sim (the sim_* values) or can "
              "(sensor module frame, docs/DRIVERS.md)", choices=CYLINDER_BACKENDS,
              read_only=True),
        Param("topic", "/boom/cylinder/state", "Output topic (boom_msgs/CylinderState)",
              read_only=True),
        Param("frame_id", "boom_cylinder", "header.frame_id of the samples", read_only=True),
        Param("can_interface", "socketcan", "python-can interface of the can backend",
              read_only=True),
        Param("can_channel", "can0", "CAN channel of the can backend", read_only=True),
        Param("can_id", 385, "11-bit frame id of the sensor module (0x181, this project's "
              "layout)", min=0, max=2047, read_only=True),
        Param("sim_position_m", 0.0, "Rod position the sim backend reads (0 = mid stroke)",
              unit="m", min=-0.1, max=0.1),
        Param("sim_pressure_a_pa", 5.0e6, "Chamber A pressure the sim backend reads (half the "
              "10 MPa supply: a centred, unloaded servo cylinder)", unit="Pa", min=0.0,
              max=6.5e8),
        Param("sim_pressure_b_pa", 5.0e6, "Chamber B pressure the sim backend reads",
              unit="Pa", min=0.0, max=6.5e8),
        Param("poll_period_s", 0.0005, "Poll the backend this often (the 0.5 ms control "
              "period)", unit="s", min=0.0, max=1.0, exclusive_min=True, read_only=True),
        Param("diagnostics_every_polls", 2000, "Publish a DiagnosticStatus every N polls",
              min=1, max=1_000_000_000),
        view_rate_param("the cylinder state"),
    ),
    cross_checks=(valid_topic_names("topic"),),
)


def _sim_reading(v: dict[str, Any]) -> CylinderReading:
    return CylinderReading(v["sim_position_m"], v["sim_pressure_a_pa"], v["sim_pressure_b_pa"])


class CylinderSensorNode(PolledSensorNode):
    """Cylinder position and pressures → boom_msgs/CylinderState (see the module docstring).

    Args:
        **kwargs: Passed to rclpy.node.Node (context, cli_args, parameter_overrides, ...).

    Raises:
        ParameterError: Invalid initial parameters (the node is destroyed first).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("cylinder_sensor", SCHEMA, **kwargs)
        self._pub = ViewedPublisher(self, CylinderState, self.values["topic"], PUBLISH_QOS,
                                    self.values["view_rate_hz"])

    def _open(self) -> Any:
        v = self.values
        return open_cylinder_backend(v["backend"], reading=_sim_reading(v),
                                     interface=v["can_interface"], channel=v["can_channel"],
                                     can_id=v["can_id"])

    def _apply(self, values: dict[str, Any]) -> None:
        self.values = values
        self._pub.set_view_rate(values["view_rate_hz"])
        if self.backend is not None and hasattr(self.backend, "reading"):
            self.backend.reading = _sim_reading(values)

    def _publish_reading(self) -> bool:
        r = self.backend.read()
        if r is None:
            return False
        m = CylinderState()  # a new one each time: a published message must not change
        m.header.stamp = self.get_clock().now().to_msg()
        m.header.frame_id = self.values["frame_id"]
        m.velocity_m_s = math.nan
        m.position_m = r.position_m
        m.pressure_a_pa = r.pressure_a_pa
        m.pressure_b_pa = r.pressure_b_pa
        m.load_pressure_pa = r.pressure_a_pa - r.pressure_b_pa
        self._pub.publish(m)
        return True


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``cylinder_sensor``.

    ``ros2 run boom_sensors cylinder_sensor --ros-args --params-file config/cylinder_sensor.yaml``
    """
    return run_node(CylinderSensorNode, args)


if __name__ == "__main__":
    sys.exit(main())
