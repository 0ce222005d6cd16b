"""The replay node's parameter schema (no ROS)."""

from __future__ import annotations

from boom_ros_toolkit.schema import Param, Schema

__all__ = ["SCHEMA"]

SCHEMA = Schema(
    node="replay",
    params=(
        Param("bag", "", "rosbag2 bag folder to replay (required)", read_only=True),
        Param("rate", 1.0, "playback speed factor (2 = twice as fast as recorded)",
              exclusive_min=True, min=0.0, max=1000.0, read_only=True),
        Param("loop", False, "start again at the beginning after the last message",
              read_only=True),
        Param("start_offset_s", 0.0, "skip this much bag time from the first message", unit="s",
              min=0.0, max=1e7, read_only=True),
        Param("topics", "all", "topics to replay: 'all' or names separated by spaces",
              read_only=True),
        Param("clock", True, "publish /clock with the bag time (the bag's own /clock is then "
              "not replayed)", read_only=True),
        Param("clock_period_s", 0.0005, "publish /clock whenever the bag time advanced by at "
              "least this much (0.5 ms = every control period of the graph)", unit="s",
              exclusive_min=True, min=0.0, max=10.0, read_only=True),
        Param("start_delay_s", 1.0, "wall time to wait after start before the first message, "
              "so that subscribers are discovered (DDS discovery)", unit="s", min=0.0,
              max=600.0, read_only=True),
        Param("tick_s", 0.0005, "period of the wall-clock timer that publishes what is due",
              unit="s", exclusive_min=True, min=0.0, max=1.0, read_only=True),
        Param("queue_depth", 100, "publisher history depth (reliable, keep last)", min=1,
              max=100000, read_only=True),
    ),
)
