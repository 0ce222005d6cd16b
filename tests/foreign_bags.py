"""Bags from another source, for the refusal tests of replay and boom-report."""

from __future__ import annotations

from pathlib import Path

from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import StoragePlugin

__all__ = ["OLD_VALVE", "UNKNOWN_REFUSAL", "UNKNOWN_TOPIC", "foreign_bag"]


def foreign_bag(path: Path, topic: str, msgtype: str, msgdef: str, digest: str,
                base: Path | None = None) -> Path:
    """A bag with one message on `topic` of that type, definition and RIHS01 hash; with `base`,
    after a copy of every topic and message of that bag."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        if base is not None:
            reader = Reader(base)
            reader.open()
            try:
                conns = {c.id: w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                                rihs01=c.digest) for c in reader.connections}
                for c, t, data in reader.messages():
                    w.write(conns[c.id], t, data)
            finally:
                reader.close()
        conn = w.add_connection(topic, msgtype, msgdef=msgdef, rihs01=digest)
        w.write(conn, 1, b"\0\1\0\0" + bytes(16))
    return path


OLD_VALVE = "std_msgs/Header header\nfloat64 voltage_v\n" + "=" * 80 + \
    "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" + "=" * 80 + \
    "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
UNKNOWN_TOPIC = ("/other/thing", "other_msgs/msg/Thing", "float64 x\n", "RIHS01_" + "0" * 64)
"""A topic of a type this stack does not know: (topic, type, definition, RIHS01 hash)."""
UNKNOWN_REFUSAL = \
    "topic /other/thing has type other_msgs/msg/Thing, which this stack does not know"
