"""The height_sensor node's parameter schema (no ROS)."""

from __future__ import annotations

from boom_drivers.sensor_backends import DISTANCE_BACKENDS
from boom_ros_toolkit.schema import Param, Schema, greater_than, valid_topic_names

__all__ = ["SCHEMA"]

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
