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

from boom_drivers.cylinder_sensor_params import SCHEMA, sim_reading
from boom_drivers.ros_polled_sensor import PolledSensorNode
from boom_drivers.sensor_backends import open_cylinder_backend
from boom_msgs.msg import CylinderState
from boom_ros_toolkit.link_auth import sign_message
from boom_ros_toolkit.ros_params import link_keys_or_destroy, run_node
from boom_ros_toolkit.ros_qos import PUBLISH_QOS
from boom_ros_toolkit.ros_view import ViewedPublisher

__all__ = ["CylinderSensorNode", "main"]


class CylinderSensorNode(PolledSensorNode):
    """Cylinder position and pressures → boom_msgs/CylinderState (see the module docstring).

    Args:
        **kwargs: Passed to rclpy.node.Node (context, cli_args, parameter_overrides, ...).

    Raises:
        ParameterError: Invalid initial parameters (the node is destroyed first).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("cylinder_sensor", SCHEMA, **kwargs)
        self._sign = link_keys_or_destroy(self, SCHEMA, self.values).signer("cylinder_state")
        self._pub = ViewedPublisher(self, CylinderState, self.values["topic"], PUBLISH_QOS,
                                    self.values["view_rate_hz"])

    def _open(self) -> Any:
        v = self.values
        return open_cylinder_backend(v["backend"], reading=sim_reading(v),
                                     interface=v["can_interface"], channel=v["can_channel"],
                                     can_id=v["can_id"])

    def _apply(self, values: dict[str, Any]) -> None:
        self.values = values
        self._pub.set_view_rate(values["view_rate_hz"])
        if self.backend is not None and hasattr(self.backend, "reading"):
            self.backend.reading = sim_reading(values)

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
        sign_message(self._sign, m)
        self._pub.publish(m)
        return True


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``cylinder_sensor``.

    ``ros2 run boom_sensors cylinder_sensor --ros-args --params-file config/cylinder_sensor.yaml``
    """
    return run_node(CylinderSensorNode, args)


if __name__ == "__main__":
    sys.exit(main())
