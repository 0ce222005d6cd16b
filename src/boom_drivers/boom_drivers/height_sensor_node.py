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

from boom_drivers.ros_polled_sensor import PolledSensorNode
from boom_drivers.sensor_backends import DISTANCE_BACKENDS, open_distance_backend
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.ros_params import (
    run_node,
)
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS
from boom_ros_toolkit.schema import Param, Schema, greater_than, valid_topic_names

__all__ = ["QOS", "SCHEMA", "HeightSensorNode", "main"]

QOS = SUBSCRIBE_QOS
"""Subscriptions (and tests): boom_ros_toolkit.ros_qos."""

SCHEMA = Schema(
    node="height_sensor",
    params=(
        Param("autostart", True, "Configure and activate the lifecycle node at start",
              read_only=True),
        Param("backend", "sim", "Where the readings come from: sim (sim_distance_m) or serial "
              "(ASCII R dddd CR sensor, docs/DRIVERS.md)", choices=DISTANCE_BACKENDS,
              read_only=True),
        Param("topic", "/boom/height/left", "Output topic (sensor_msgs/Range)", read_only=True),
        Param("frame_id", "boom_height_left", "header.frame_id of the readings", read_only=True),
        Param("serial_port", "/dev/ttyUSB0", "Serial device of the serial backend",
              read_only=True),
        Param("baud", 9600, "Baud rate of the serial backend (HRXL-MaxSonar: 9600)", unit="Bd",
              min=300, max=4_000_000, read_only=True),
        Param("no_target_mm", 5000, "Value the sensor sends for no target (HRXL-MaxSonar 5 m "
              "models: 5000, 10 m models: 9999)", unit="mm", min=0, max=9999, read_only=True),
        Param("sim_distance_m", 1.0, "Distance the sim backend reads", unit="m", min=0.0,
              max=100.0),
        Param("radiation_type", "infrared", "Range.radiation_type: infrared (laser) or "
              "ultrasound", choices=("infrared", "ultrasound"), read_only=True),
        Param("field_of_view_rad", 0.002, "Range.field_of_view (laser spot; as plant_sim's "
              "simulated lasers; an ultrasonic cone is about 0.3)", unit="rad", min=0.0,
              max=3.2, exclusive_min=True, read_only=True),
        Param("min_range_m", 0.05, "Range.min_range; shorter readings are published as -Inf "
              "(Banner LTF12 laser, as plant_sim)", unit="m", min=0.0, max=100.0,
              read_only=True),
        Param("max_range_m", 12.0, "Range.max_range; longer readings and no target are +Inf",
              unit="m", min=0.0, max=100.0, exclusive_min=True, read_only=True),
        Param("poll_period_s", 0.0005, "Poll the backend this often (the 0.5 ms control "
              "period)", unit="s", min=0.0, max=1.0, exclusive_min=True, read_only=True),
        Param("diagnostics_every_polls", 2000, "Publish a DiagnosticStatus every N polls",
              min=1, max=1_000_000_000),
    ),
    cross_checks=(
        valid_topic_names("topic"),
        greater_than("max_range_m", "min_range_m", "the measuring range"),
    ),
)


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
