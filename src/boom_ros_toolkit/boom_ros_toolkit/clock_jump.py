"""Backward jumps of a node clock (a looping replay), without ROS.

`BackwardJump` notices a jump; boom_ros_toolkit.ros_clock wraps it around a node's clock.
`LeftoverFilter` drops the messages of the pass before a jump that were still queued.
"""

from __future__ import annotations

__all__ = ["BackwardJump", "LeftoverFilter"]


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


class LeftoverFilter:
    """After a backward clock jump, drops each input's messages of the pass before it.

    When the clock goes back (a replay loops), each input may still deliver messages queued
    before the jump: stamped more than the tolerance ahead of the new clock. They are dropped
    until that input's first message of the new pass (a stamp within the tolerance), or until
    the clock is back where it jumped from; after that every message passes (and is judged by
    the usual stamp checks: a clock that lags later in the pass drops nothing here).

    Args:
        inputs: Number of inputs (slots 0 .. inputs - 1).
    """

    def __init__(self, inputs: int) -> None:
        self.inputs = inputs
        self.dropped = 0
        """Messages dropped as left over from before a jump."""
        self._from_ns: int | None = None
        self._slots: set[int] = set()  # inputs that may still send the old pass

    def jumped(self, from_ns: int) -> None:
        """The clock jumped back from ``from_ns``: every input may send leftovers now."""
        self._from_ns = from_ns if self._from_ns is None else max(from_ns, self._from_ns)
        self._slots = set(range(self.inputs))

    def admit(self, slot: int, stamp_ns: int, now_ns: int, tolerance_ns: int) -> bool:
        """False (and counted) for a message of input ``slot`` left over from before a jump."""
        if slot not in self._slots:
            return True
        if self._from_ns is not None and now_ns >= self._from_ns:
            self._slots.clear()  # the clock is back where it jumped from
            return True
        if stamp_ns - now_ns > tolerance_ns:
            self.dropped += 1
            return False
        self._slots.discard(slot)  # this input's new pass has begun
        return True
