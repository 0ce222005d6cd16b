"""height_sensor: a boom height (distance) sensor's driver, a managed (lifecycle) node.

Polls its backend (boom_drivers.sensor_backends: ``sim`` or ``serial``, an ASCII ultrasonic /
laser sensor) every ``poll_period_s`` while active and publishes each new reading as
``sensor_msgs/Range`` on ``topic`` (default ``/boom/height/left``; start one node per sensor,
e.g. ``--ros-args -r __node:=height_right -p topic:=/boom/height/right -p
frame_id:=boom_height_right``). Range follows REP-117: +Inf when the sensor reports no target or
a distance beyond ``max_range_m``, -Inf below ``min_range_m``; radiation type, field of view and
the range limits come from the parameters. Stamps are the node's clock (wall time on the
sprayer: ``use_sim_time`` false in config/height_sensor.yaml).

Lifecycle (rclpy.lifecycle): configure opens the device, activate starts publishing,
deactivate stops, cleanup / shutdown close it; ``autostart`` configures and activates at start.
Every ``diagnostics_every_polls`` polls a DiagnosticStatus (readings, polls without a new
reading, frames that could not be parsed) goes to ``/diagnostics``.

The lifecycle and polling part is boom_drivers.ros_polled_sensor.PolledSensorNode, shared with
cylinder_sensor_node.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

from sensor_msgs.msg import Range

from boom_drivers.height_sensor_params import SCHEMA
from boom_drivers.ros_polled_sensor import PolledSensorNode
from boom_drivers.sensor_backends import open_distance_backend
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.ros_params import (
    run_node,
)
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS

__all__ = ["QOS", "HeightSensorNode", "main"]

QOS = SUBSCRIBE_QOS
"""Subscriptions (and tests): boom_ros_toolkit.ros_qos."""


def range_value(distance_m: float, min_range_m: float, max_range_m: float) -> float:
    """REP-117: +Inf for no target or beyond max_range, -Inf below min_range, else the value."""
    if math.isnan(distance_m) or distance_m > max_range_m:
        return math.inf
    if distance_m < min_range_m:
        return -math.inf
    return distance_m


class HeightSensorNode(PolledSensorNode):
    """Distance sensor → sensor_msgs/Range (see the module docstring).

    Args:
        **kwargs: Passed to rclpy.node.Node (context, cli_args, parameter_overrides, ...).

    Raises:
        ParameterError: Invalid initial parameters (the node is destroyed first).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("height_sensor", SCHEMA, **kwargs)
        v = self.values
        self._pub = intra.create_publisher(self, Range, v["topic"], PUBLISH_QOS)

    def _open(self) -> Any:
        v = self.values
        return open_distance_backend(v["backend"], distance_m=v["sim_distance_m"],
                                     port=v["serial_port"], baud=v["baud"],
                                     no_target_mm=v["no_target_mm"])

    def _apply(self, values: dict[str, Any]) -> None:
        self.values = values
        if self.backend is not None and hasattr(self.backend, "distance_m"):
            self.backend.distance_m = values["sim_distance_m"]

    def _publish_reading(self) -> bool:
        d = self.backend.read()
        if d is None:
            return False
        v = self.values
        m = Range()  # a new one each time: a published message must not change afterwards
        m.header.stamp = self.get_clock().now().to_msg()
        m.header.frame_id = v["frame_id"]
        m.radiation_type = Range.INFRARED if v["radiation_type"] == "infrared" else \
            Range.ULTRASOUND
        m.field_of_view = v["field_of_view_rad"]
        m.min_range = v["min_range_m"]
        m.max_range = v["max_range_m"]
        m.range = range_value(d, v["min_range_m"], v["max_range_m"])
        self._pub.publish(m)
        return True


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``height_sensor``.

    ``ros2 run boom_sensors height_sensor --ros-args --params-file config/height_sensor.yaml``
    """
    return run_node(HeightSensorNode, args)


if __name__ == "__main__":
    sys.exit(main())
