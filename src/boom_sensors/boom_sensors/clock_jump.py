"""Backward jumps of a node clock (a looping replay), without ROS: `BackwardJump`.

boom_sensors.ros_clock wraps it around a node's clock; boom_arc_controller.guard re-exports it.
"""

from __future__ import annotations

__all__ = ["BackwardJump"]


class BackwardJump:
    """Notices the clock going backwards by more than ``tolerance_s`` (a looping replay).

    Args:
        tolerance_s: Backward steps up to this are not a jump (reordered messages).
    """

    def __init__(self, tolerance_s: float) -> None:
        self.tolerance_ns = round(tolerance_s * 1e9)
        self.latest_ns: int | None = None
        """The latest time seen (before the last jump: the time it jumped back from)."""
        self.count = 0

    def check(self, now_ns: int) -> bool:
        """True (and counted) when now is behind the latest time seen by more than tolerance."""
        latest = self.latest_ns
        if latest is not None and latest - now_ns > self.tolerance_ns:
            self.latest_ns = now_ns
            self.count += 1
            return True
        if latest is None or now_ns > latest:
            self.latest_ns = now_ns
        return False
