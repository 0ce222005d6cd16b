"""The cylinder_sensor node's parameter schema and the sim backend's reading (no ROS)."""

from __future__ import annotations

from typing import Any

from boom_drivers.sensor_backends import CYLINDER_BACKENDS, CylinderReading
from boom_ros_toolkit.decimation import view_rate_param
from boom_ros_toolkit.link_auth import KEY_FILE_PARAM
from boom_ros_toolkit.schema import Param, Schema, valid_topic_names

__all__ = ["SCHEMA", "sim_reading"]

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
        KEY_FILE_PARAM,
    ),
    cross_checks=(valid_topic_names("topic"),),
)


def sim_reading(v: dict[str, Any]) -> CylinderReading:
    """The reading of the sim backend that a full set of parameter values sets."""
    return CylinderReading(v["sim_position_m"], v["sim_pressure_a_pa"], v["sim_pressure_b_pa"])
