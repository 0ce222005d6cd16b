"""Decimation of a message stream by its stamps, on a grid of absolute stamp time (no ROS).

Used by the nodes' decimated ``<topic>/view`` copies (boom_ros_toolkit.ros_view) and by the
rerun_view node. The grid is absolute (multiples of the period from stamp 0), so every node of
a graph decimates onto the same instants without knowing the others: the 50 Hz copies of
/sim/truth, /boom/roll and /boom/valve/applied of one graph carry the same stamps. The copies
carry only the numbers the view shows of each message (`VIEW_FIELDS`) and go out in batches of
one block of stamp time (`BlockBatcher`, VIEW_BATCH_S), on the same absolute grid, so the
nodes' batches of one block leave together as well.
"""

from __future__ import annotations

import math
import operator
from array import array
from collections.abc import Callable, Sequence
from typing import Any, cast

from boom_ros_toolkit.schema import Param

__all__ = ["VIEW_BATCH_S", "VIEW_FIELDS", "VIEW_SUFFIX", "Batch", "BlockBatcher",
           "GridDecimator", "batch_rows", "field_reader", "period_ns_of", "view_rate_param"]

Batch = tuple[array, array]
"""A batch of a copy: its stamps (int64 ns) and its values (float64, one row per stamp)."""

VIEW_FIELDS: dict[str, tuple[str, ...]] = {
    "boom_msgs/msg/PlantTruth": ("roll_to_target_rad", "boom_roll_rad", "target_roll_rad",
                                 "stroke_m", "load_force_n", "valve_voltage_v"),
    "boom_msgs/msg/RollEstimate": ("roll_rad",),
    "boom_msgs/msg/CylinderState": ("position_m", "load_pressure_pa"),
    "boom_msgs/msg/CylinderSetpoint": ("position_m",),
    "boom_msgs/msg/ValveCommand": ("voltage_v",),
    "boom_msgs/msg/PlatformMotion": ("roll_rad", "pitch_rad", "yaw_rad", "surge_m", "sway_m",
                                     "heave_m"),
    "boom_msgs/msg/ControllerStatus": tuple(f"theta_hat[{i}]" for i in range(4)),
}
"""What a ``<topic>/view`` copy carries of each message type: the fields the live view shows
(boom_tools.rerun_view_node), as float64 in SI units; ``name[i]`` is element i of an array
field. A copy sends these numbers, not the message: a node that built a message only for the
view, or serialized one per sample, would cost the control loop (docs/LIVE_VIEW.md)."""

VIEW_SUFFIX = "/view"
"""Name of a topic's decimated copy: ``/boom/roll`` -> ``/boom/roll/view``."""

VIEW_BATCH_S = 0.2
"""Stamp time one batch of a copy covers (s): 10 samples at 50 Hz. Each message the view is sent
costs the publishing loop, so the samples go in batches: 35 messages a second for the seven
copies instead of 350 (docs/LIVE_VIEW.md; bench.view_copies measures the cost). At 0.2 s the
view gets a batch 0.2 to 0.3 s after its first sample, and its logging thread's batch adds up
to 0.5 s: live to the eye."""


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


def field_reader(fields: Sequence[str]) -> Callable[[Any], tuple[float, ...]]:
    """A function reading ``fields`` (VIEW_FIELDS names) of a message, as a tuple.

    ``name[i]`` reads element i of an array field, NaN when the array is shorter (the PI
    controller's status has no θ̂).
    """
    if not fields:
        raise ValueError("field_reader: no fields")
    parts = [(f.split("[", 1)[0], int(f.split("[", 1)[1].rstrip("]")) if "[" in f else -1)
             for f in fields]
    if all(i < 0 for _, i in parts):
        get: Callable[[Any], Any] = operator.attrgetter(*fields)  # C: fast
        if len(fields) == 1:
            return lambda msg: (get(msg),)
        return cast(Callable[[Any], tuple[float, ...]], get)

    def read(msg: Any) -> tuple[float, ...]:
        out = []
        for name, i in parts:
            value = getattr(msg, name)
            out.append(value if i < 0 else value[i] if i < len(value) else math.nan)
        return tuple(out)
    return read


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

    A sample is its stamp and its values (the copy's VIEW_FIELDS, ``width`` numbers); they go
    straight into two arrays (int64 stamps, float64 values row by row), the layout of
    boom_msgs/ViewBatch, so a batch is sent without a copy per sample. Blocks are absolute,
    [n·block_ns, (n+1)·block_ns) of stamp time, as the grid. A batch goes out with the last
    sample of its block: the one after which the next grid interval starts at or past the
    block's end, so a batch waits for no later message. A sample of another block (the stamps
    jumped, or a sample was not due) sends what is pending first; a forced sample (a state
    change) sends its batch at once.

    Args:
        block_ns: Block length, ns (> 0).
        width: Values per sample (> 0).
    """

    def __init__(self, block_ns: int, width: int) -> None:
        if block_ns <= 0:
            raise ValueError(f"block_ns = {block_ns}: must be > 0")
        if width <= 0:
            raise ValueError(f"width = {width}: a sample needs at least one value")
        self.block_ns = block_ns
        self.width = width
        self._stamps = array("q")
        self._values = array("d")
        self._block = 0

    def add(self, stamp_ns: int, values: Sequence[float], period_ns: int,
            flush: bool = False) -> list[Batch]:
        """Add a sample; the batches now complete, each (stamps ns, values row by row).

        ``period_ns``: the copy's grid period (0: send at once); ``flush``: send now.

        Raises:
            ValueError: ``values`` is not ``width`` numbers.
            TypeError: A value is not a number.
        """
        row = array("d", values)  # first: a value that is not a number changes nothing
        if len(row) != self.width:
            raise ValueError(f"a view sample of {len(row)} values; this copy's samples "
                             f"have {self.width} (its VIEW_FIELDS)")
        out = []
        block = stamp_ns // self.block_ns
        if self._stamps and block != self._block:
            out.append(self.take())
        self._stamps.append(stamp_ns)
        self._values.extend(row)
        self._block = block
        next_due = (stamp_ns // period_ns + 1) * period_ns if period_ns > 0 else stamp_ns
        if flush or period_ns <= 0 or next_due >= (block + 1) * self.block_ns:
            out.append(self.take())
        return out

    @property
    def pending(self) -> int:
        """Samples waiting for their batch."""
        return len(self._stamps)

    def take(self) -> Batch:
        """The pending batch (stamps, values), now; empty arrays when nothing is pending."""
        out = (self._stamps, self._values)
        self._stamps, self._values = array("q"), array("d")
        return out

    def clear(self) -> None:
        """Drop the pending samples (nobody reads the copy any more)."""
        self.take()


def batch_rows(width: int, stamps_ns: Sequence[int],
               values: Sequence[float]) -> list[tuple[int, Sequence[float]]]:
    """The samples of a batch: (stamp ns, its ``width`` values) each, in order.

    Raises:
        ValueError: The values are not ``width`` per stamp.
    """
    if width <= 0 or len(values) != width * len(stamps_ns):
        raise ValueError(f"a view batch of {len(stamps_ns)} stamps and {len(values)} values "
                         f"for {width} fields: each sample must have one value per field")
    return [(int(t), values[i * width:(i + 1) * width]) for i, t in enumerate(stamps_ns)]
