"""Message helpers: builtin_interfaces/Time from nanoseconds, message classes by type name.

The other direction, nanoseconds of a Time or a stamped message, is pure
(`boom_ros_toolkit.stamp_pairing.time_ns` / `stamp_ns`: they read ``sec`` and ``nanosec``).
"""

from __future__ import annotations

import importlib
from typing import Any

from builtin_interfaces.msg import Time

from boom_msgs.msg import ValveCommand

__all__ = ["message_class", "time_of_ns", "valve_command_msg"]


def time_of_ns(ns: int) -> Time:
    """builtin_interfaces/Time of ``ns`` nanoseconds (sec, nanosec in [0, 1e9))."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def message_class(msgtype: str) -> Any:
    """The rosidl Python class of ``pkg/msg/Name``."""
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def valve_command_msg(enabled: bool = False) -> ValveCommand:
    """A new ValveCommand in the valve's frame (``boom_valve``).

    A new one per publication: a message on the in-process bus is shared with its receivers
    and must not change after it went out (boom_ros_toolkit.ros_intra).
    """
    m = ValveCommand(enabled=enabled)
    m.header.frame_id = "boom_valve"
    return m
