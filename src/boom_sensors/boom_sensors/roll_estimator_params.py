"""The roll_estimator node's parameter schema and what its values stand for (no ROS)."""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from boom_ros_toolkit.decimation import view_rate_param
from boom_ros_toolkit.link_auth import KEY_FILE_PARAM
from boom_ros_toolkit.schema import Param, Schema, topic_name_problem
from boom_sensors.sensor_health import HealthConfig

__all__ = ["MAX_SENSORS", "SCHEMA", "health_config", "sensor_names"]

MAX_SENSORS = 16
"""Most sensors on one boom (commercial systems carry 2 to 7; oversized lists are refused)."""
STUCK_UPDATE_PERIODS = 3.0
"""Shortest stuck_time_s, in update periods, for a sensor that holds its reading: two lost
readings in a row repeat one value for three periods."""
_NAME = re.compile(r"[a-z][a-z0-9_]{0,31}")


def sensor_names(text: str) -> list[str]:
    """'left,right' → ['left', 'right'] (spaces around commas are allowed)."""
    return [n.strip() for n in text.split(",")]


def _check_sensors(v: Mapping[str, Any]) -> str | None:
    names = sensor_names(v["sensor_names"])
    bad = [n for n in names if not _NAME.fullmatch(n)]
    if bad:
        return (f"sensor_names = {v['sensor_names']!r}: {bad[0]!r} is not a sensor name; allowed: "
                "comma-separated names of lower-case letters, digits and '_', starting with a "
                "letter, at most 32 characters")
    if not 2 <= len(names) <= MAX_SENSORS:
        return (f"sensor_names = {v['sensor_names']!r}: {len(names)} sensors; allowed: 2 to "
                f"{MAX_SENSORS}")
    if len(set(names)) != len(names):
        return f"sensor_names = {v['sensor_names']!r}: names must differ"
    pos = v["sensor_positions_m"]
    if len(pos) != len(names):
        return (f"sensor_positions_m = {list(pos)!r}: {len(pos)} positions for {len(names)} "
                f"sensor_names; allowed: one position per name")
    if len(set(pos)) != len(pos):
        return f"sensor_positions_m = {list(pos)!r}: two sensors share a position; must differ"
    for n in names:
        topic = v["sensor_topic_prefix"] + n
        problem = topic_name_problem(topic)
        if problem is not None:
            return f"sensor_topic_prefix = {v['sensor_topic_prefix']!r}: topic {topic!r}: {problem}"
    problem = topic_name_problem(v["output_topic"])
    if problem is not None:
        return f"output_topic = {v['output_topic']!r}: not a valid topic name: {problem}"
    upd, stuck = v["sensor_update_period_s"], v["stuck_time_s"]
    if upd > 0.0 and 0.0 < stuck < STUCK_UPDATE_PERIODS * upd:
        return (f"stuck_time_s = {stuck!r}, sensor_update_period_s = {upd!r}: a sensor that "
                "holds its reading between updates repeats it after a lost reading; allowed: "
                f"stuck_time_s 0 (off) or at least {STUCK_UPDATE_PERIODS:g} update periods "
                f"({STUCK_UPDATE_PERIODS * upd:g} s)")
    if v["min_height_m"] >= v["max_height_m"]:
        return (f"min_height_m = {v['min_height_m']!r}, max_height_m = {v['max_height_m']!r}: "
                "min_height_m must be less than max_height_m")
    return None


SCHEMA = Schema(
    node="roll_estimator",
    params=(
        Param("sensor_names", "left,right",
              "Height sensors, comma-separated (a string: the schema has no string arrays); "
              "each subscribes sensor_topic_prefix + name and expects frame sensor_frame_prefix "
              "+ name", read_only=True),
        Param("sensor_positions_m", (13.0, -13.0),
              "Lateral position of each sensor from the boom centre, +y left, in sensor_names "
              "order (13 m: 1 m in from the tips of the 28 m boom, docs/MODEL.md)",
              unit="m", min=-50.0, max=50.0),
        Param("sensor_topic_prefix", "/boom/height/", "Sensor input topic = this + name "
              "(sensor_msgs/Range)", read_only=True),
        Param("sensor_frame_prefix", "boom_height_", "Expected header.frame_id = this + name; "
              "another frame is INVALID", read_only=True),
        Param("output_topic", "/boom/roll", "Roll estimate output (boom_msgs/RollEstimate)",
              read_only=True),
        view_rate_param("the roll estimate"),
        Param("diagnostics_every_pairs", 2000,
              "Publish the DiagnosticStatus reports every N periods (and on every change)",
              min=1, max=1_000_000_000),
        Param("sensor_timeout_s", 0.01, "No message from a sensor for longer than this: "
              "NO_COMMUNICATION; shorter gaps reuse its last good reading (20 periods at 2 kHz; "
              "the lasers update at the control rate, a 100 Hz sensor needs >= 0.01)",
              unit="s", min=0.0, max=10.0),
        Param("hold_max_s", 0.2, "Longest hold of the last good roll; then valid = false and "
              "the controller holds the valve at null (docs/SAFETY.md: about 0.4 deg of target "
              "roll at the 1.9 deg/s of test 1)", unit="s", min=0.0, max=10.0),
        Param("single_sensor_max_s", 5.0, "With one good sensor left, estimate the roll from "
              "it and the centre height of the last fit through two (error: the change of the "
              "centre height over the sensor's lever, 0.44 deg per 0.1 m at 13 m) for at most "
              "this long after that fit; then hold and go invalid. 0 = off (docs/SAFETY.md)",
              unit="s", min=0.0, max=3600.0),
        Param("min_height_m", 0.05, "Lowest plausible reading: below it OUT_OF_RANGE (the "
              "laser's near limit)", unit="m", min=0.0, max=100.0),
        Param("max_height_m", 4.0, "Highest plausible reading: above it OUT_OF_RANGE (above "
              "the highest working position of a sprayer boom, about 2.5 m, with margin)",
              unit="m", min=0.0, max=100.0),
        Param("height_noise_std_m", 0.5e-3, "Noise sigma of a working height sensor (Banner "
              "LTF12 repeatability 1 mm as 2 sigma): sets the spike allowance",
              unit="m", min=0.0, max=0.1),
        Param("max_roll_rate_rad_s", 1.0, "Fastest possible boom roll relative to the target "
              "(2x the 0.42 rad/s of a 10 deg platform roll at the 0.225 Hz suspension mode): "
              "a faster jump is a SPIKE", unit="rad/s", min=0.0, max=100.0, exclusive_min=True),
        Param("max_height_rate_m_s", 1.0, "Fastest possible common height change (boom or "
              "target heave) allowed by the spike test", unit="m/s", min=0.0, max=100.0),
        Param("stuck_time_s", 0.1, "Within stuck_band_m of one value for longer than this: "
              "STUCK; 0 = off (needed for a noise-free sensor; docs/SAFETY.md)",
              unit="s", min=0.0, max=100.0),
        Param("sensor_update_period_s", 0.0, "Interval between the height sensors' new "
              "readings when they update more slowly than they are read (an output held "
              "between updates: 0.1 s for 10 Hz ultrasonic sensors); the spike test gives a "
              "jump at least this long to build up. 0: a new reading every period (the lasers)",
              unit="s", min=0.0, max=10.0),
        Param("stuck_band_m", 1e-4, "Band of 'the same value' for STUCK, and the quantisation "
              "allowance of the spike test (one 0.1 mm step of the simulated laser)",
              unit="m", min=0.0, max=0.1),
        Param("outlier_residual_m", 0.05, "With 3 or more good sensors, a line-fit residual "
              "beyond this is a SPIKE (a tenth of the 0.5 m nozzle height)",
              unit="m", min=0.0, max=10.0, exclusive_min=True),
        Param("stamp_future_tolerance_s", 0.02, "A stamp further ahead of the node clock is "
              "INVALID (clock offsets between computers, 40 periods)",
              unit="s", min=0.0, max=10.0),
        Param("stamp_max_age_s", 0.2, "A stamp further behind the node clock is INVALID "
              "(transport delay allowance)", unit="s", min=0.0, max=100.0),
        Param("pairing_timeout_s", 0.25, "Wall time a period waits for a silent sensor before "
              "it completes without it (must stay below plant_sim's lockstep_timeout_s, 1 s)",
              unit="s", min=0.001, max=10.0),
        KEY_FILE_PARAM,
    ),
    cross_checks=(_check_sensors,),
)


def health_config(values: Mapping[str, Any]) -> HealthConfig:
    """The HealthConfig of a full set of parameter values."""
    names = (
        "sensor_timeout_s", "hold_max_s", "min_height_m", "max_height_m", "height_noise_std_m",
        "max_roll_rate_rad_s", "max_height_rate_m_s", "stuck_time_s", "stuck_band_m",
        "outlier_residual_m", "stamp_future_tolerance_s", "stamp_max_age_s",
        "single_sensor_max_s", "sensor_update_period_s",
    )
    return HealthConfig(**{n: float(values[n]) for n in names})
