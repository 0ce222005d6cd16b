"""Decimation of a message stream by its stamps, on a grid of absolute stamp time (no ROS).

Used by the nodes' decimated ``<topic>/view`` copies (boom_sensors.ros_view) and by the
rerun_view node. The grid is absolute (multiples of the period from stamp 0), so every node of
a graph decimates onto the same instants without knowing the others: the 50 Hz copies of
/sim/truth, /boom/roll and /boom/valve/applied of one graph carry the same stamps.
"""

from __future__ import annotations

import math

from .schema import Param

__all__ = ["VIEW_SUFFIX", "GridDecimator", "period_ns_of", "view_rate_param"]

VIEW_SUFFIX = "/view"
"""Name of a topic's decimated copy: ``/boom/roll`` -> ``/boom/roll/view``."""


def view_rate_param(what: str) -> Param:
    """The ``view_rate_hz`` parameter of a node that publishes ``what`` with a view copy."""
    return Param("view_rate_hz", 50.0, f"rate of the decimated copy of {what} on "
                 f"<topic>{VIEW_SUFFIX}, for the live view (first message in each 1/rate "
                 "interval of stamp time; sent only while subscribed; 0 = none; "
                 "docs/LIVE_VIEW.md)", unit="Hz", min=0.0, max=1000.0)


def period_ns_of(rate_hz: float) -> int:
    """The grid period (ns) of a rate; 0 for a rate of 0 (decimation off: nothing passes)."""
    if not math.isfinite(rate_hz) or rate_hz < 0.0:
        raise ValueError(f"rate_hz = {rate_hz!r}: must be a finite number >= 0 [Hz]")
    return 0 if rate_hz == 0.0 else max(1, round(1e9 / rate_hz))


class GridDecimator:
    """Passes the first stamp in each interval [n·period, (n+1)·period) of stamp time.

    A stream polled at twice the rate therefore still passes one stamp per period despite
    jitter. A stamp in another interval than the last one passes, so when the stamps go back
    (a bag played again, a reset simulation) the stream restarts at once. ``period_ns = 0``
    passes nothing (decimation switched off).
    """

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self._bucket: int | None = None

    @property
    def period_ns(self) -> int:
        """The grid period, ns (0 = off)."""
        return self._period_ns

    @period_ns.setter
    def period_ns(self, value: int) -> None:
        if value < 0:
            raise ValueError(f"period_ns = {value}: must be >= 0")
        if value != getattr(self, "_period_ns", None):
            self._period_ns = int(value)
            self._bucket = None  # a new grid: the next stamp passes

    def due(self, stamp_ns: int) -> bool:
        """Whether the message stamped ``stamp_ns`` is to pass."""
        if self._period_ns == 0:
            return False
        bucket = stamp_ns // self._period_ns
        if bucket == self._bucket:
            return False
        self._bucket = bucket
        return True
