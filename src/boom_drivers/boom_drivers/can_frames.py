"""What every CAN link of the drivers shares: the frame checksum, the frame error, the bus.

The frame layouts are this project's (docs/DRIVERS.md): the cylinder sensor module's in
boom_drivers.sensor_backends, the valve module's in boom_drivers.valve_backends. Both end in
the same 8-bit checksum.
"""

from __future__ import annotations

from typing import Any

__all__ = ["FrameError", "checksum", "open_can_bus"]


class FrameError(ValueError):
    """A frame that cannot be decoded (length, checksum, characters)."""


def checksum(can_id: int, payload: bytes) -> int:
    """8-bit checksum: 0xFF minus the byte sum of the 11-bit id (two bytes) and the payload."""
    total = (can_id & 0xFF) + ((can_id >> 8) & 0xFF) + sum(payload)
    return 0xFF - (total & 0xFF)


def open_can_bus(interface: str, channel: str) -> Any:
    """A python-can bus; OSError naming interface and channel when it cannot be opened."""
    import can

    try:
        return can.Bus(interface=interface, channel=channel)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise OSError(f"cannot open CAN bus interface={interface!r} channel={channel!r}: "
                      f"{exc}") from exc
