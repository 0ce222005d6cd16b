"""Decimation of a message stream by its stamps, on a grid of absolute stamp time (no ROS).

Used by the nodes' decimated ``<topic>/view`` copies (boom_sensors.ros_view) and by the
rerun_view node. The grid is absolute (multiples of the period from stamp 0), so every node of
a graph decimates onto the same instants without knowing the others: the 50 Hz copies of
/sim/truth, /boom/roll and /boom/valve/applied of one graph carry the same stamps. The copies
go out in batches of one block of stamp time (`BlockBatcher`, VIEW_BATCH_S), on the same
absolute grid, so the nodes' batches of one block leave together as well.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .schema import Param

__all__ = ["VIEW_BATCH_S", "VIEW_SUFFIX", "BlockBatcher", "GridDecimator", "period_ns_of",
           "split_batch", "view_rate_param"]

VIEW_SUFFIX = "/view"
"""Name of a topic's decimated copy: ``/boom/roll`` -> ``/boom/roll/view``."""

VIEW_BATCH_S = 0.2
"""Stamp time one batch of a copy covers (s): 10 samples at 50 Hz. Each message the view is sent
costs the publishing loop (docs/LIVE_VIEW.md, tenth session: the 50 Hz copies one sample a
message, 350 a second, cost +26 us per period, batched, 35 a second, +16 us in the same runs;
most of the rest is the nodes' own work for the samples). At 0.2 s the view gets a batch 0.2 to
0.3 s after its first sample, and its logging thread's batch adds up to 0.5 s: live to the eye."""


def view_rate_param(what: str) -> Param:
    """The ``view_rate_hz`` parameter of a node that publishes ``what`` with a view copy."""
    return Param("view_rate_hz", 50.0, f"rate of the decimated copy of {what} on "
                 f"<topic>{VIEW_SUFFIX}, for the live view (first message in each 1/rate "
                 f"interval of stamp time, sent in batches of {VIEW_BATCH_S:g} s of stamp time; "
                 "sent only while subscribed; 0 = none; docs/LIVE_VIEW.md)", unit="Hz",
                 min=0.0, max=1000.0)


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


class BlockBatcher:
    """Collects the samples of one copy into batches of one block of stamp time (no ROS).

    Blocks are absolute, [n·block_ns, (n+1)·block_ns) of stamp time, as the grid. A batch goes
    out with the last sample of its block: the one after which the next grid interval starts
    at or past the block's end, so a batch waits for no later message. A sample of another
    block (the stamps jumped, or a sample was not due) sends what is pending first; a forced
    sample (a state change) sends its batch at once.

    Args:
        block_ns: Block length, ns (> 0).
    """

    def __init__(self, block_ns: int) -> None:
        if block_ns <= 0:
            raise ValueError(f"block_ns = {block_ns}: must be > 0")
        self.block_ns = block_ns
        self._raws: list[bytes] = []
        self._block = 0
        self._last_ns = 0

    def add(self, stamp_ns: int, raw: bytes, period_ns: int,
            flush: bool = False) -> list[tuple[int, list[bytes]]]:
        """Add a sample; the batches now complete, each (stamp of its newest sample, samples).

        ``period_ns``: the copy's grid period (0: send at once); ``flush``: send now.
        """
        out = []
        block = stamp_ns // self.block_ns
        if self._raws and block != self._block:
            out.append(self.take())
        self._raws.append(raw)
        self._block = block
        self._last_ns = stamp_ns
        next_due = (stamp_ns // period_ns + 1) * period_ns if period_ns > 0 else stamp_ns
        if flush or period_ns <= 0 or next_due >= (block + 1) * self.block_ns:
            out.append(self.take())
        return out

    @property
    def pending(self) -> int:
        """Samples waiting for their batch."""
        return len(self._raws)

    def take(self) -> tuple[int, list[bytes]]:
        """The pending batch (stamp of its newest sample, samples), now; empty: (0, [])."""
        raws, self._raws = self._raws, []
        return (self._last_ns if raws else 0), raws

    def clear(self) -> None:
        """Drop the pending samples (nobody reads the copy any more)."""
        self._raws = []


def split_batch(sizes: Sequence[int], data: bytes) -> list[bytes]:
    """The samples of a batch (``sizes`` bytes each, back to back in ``data``).

    Raises:
        ValueError: The sizes do not add up to the data's length.
    """
    if sum(sizes) != len(data) or any(n <= 0 for n in sizes):
        raise ValueError(f"a view batch of {len(data)} bytes with sample sizes adding up to "
                         f"{sum(sizes)} (each must be > 0): not a batch of this topic's "
                         "messages")
    out, at = [], 0
    for n in sizes:
        out.append(data[at:at + n])
        at += n
    return out
