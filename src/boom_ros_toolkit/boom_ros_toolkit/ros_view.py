"""Publishers with a decimated, batched copy on ``<topic>/view`` for the live view.

The live view (boom_tools rerun_view, docs/LIVE_VIEW.md) must not slow the control loop. A
reader of a 2 kHz topic in another process costs the publishing node about 9 µs per message and
its executor more (measured in docs/LIVE_VIEW.md), so the view reads none: each node that
publishes a topic the view shows also publishes a copy of it, decimated by stamp time
(boom_ros_toolkit.decimation.GridDecimator, one absolute grid for all nodes) to ``view_rate_hz``
(the 100 Hz controller status and platform motion too: the view logs at 50 Hz). A copy carries
only the numbers the view shows of each message (boom_ros_toolkit.decimation.VIEW_FIELDS, read from
the message, or given by a node that has them without building one), not the message: building
a status, platform or truth message for the view and serializing every sample would cost the
loop 12 to 30 µs a sample (docs/LIVE_VIEW.md). The samples go out in batches: one
boom_msgs/ViewBatch (the stamps and a float64 matrix) per VIEW_BATCH_S of stamp time
(boom_ros_toolkit.decimation.BlockBatcher), 5 messages a second per copy instead of 50, since
each message sent costs the loop too. The copy is sent only while
something subscribes to it; that check runs at the decimated rate. A graph without a view pays
the stamp read and the grid test per message: 0.5 µs per publication measured (0.87 against
0.39 µs for a bare publish call on a stand-in publisher, timeit), 5 to 6 publications per
period. A state change that must reach the view although its stamp lies in an interval already
sent (the valve driver's last 0 V on stop or disable, the controller's hold or re-engage) is
forced: it is added and its batch sent at once. A node's pending batch goes out when it is
destroyed (`flush_views`), and the plant sends those of every node in its process when the run
ends (`flush_context_views`), so a view that outlives the graph gets the end of the run.
"""

from __future__ import annotations

import contextlib
import weakref
from array import array
from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

from boom_msgs.msg import ViewBatch
from boom_ros_toolkit import ros_intra as _intra
from boom_ros_toolkit.decimation import (
    VIEW_BATCH_S,
    VIEW_FIELDS,
    VIEW_SUFFIX,
    Batch,
    BlockBatcher,
    GridDecimator,
    field_reader,
    period_ns_of,
)
from boom_ros_toolkit.ros_messages import time_of_ns
from boom_ros_toolkit.stamp_pairing import stamp_ns

__all__ = ["VIEW_QOS", "VIEW_SUFFIX", "ViewedPublisher", "batch_message",
           "flush_context_views", "flush_views", "type_name"]

VIEW_QOS = QoSProfile(reliability=QoSReliabilityPolicy.BEST_EFFORT,
                      history=QoSHistoryPolicy.KEEP_LAST, depth=4,
                      durability=QoSDurabilityPolicy.VOLATILE)
"""Best effort (as sensor-data topics): a lost batch is not worth an acknowledgement or a
resend by the control node's DDS threads. Keep the last 4: a stamp jump or a forced sample
sends two batches back to back. A reliable subscription does not match it (``ros2 topic echo``
adapts to the publisher)."""

_VIEWED: list[weakref.ref[ViewedPublisher]] = []
"""Every ViewedPublisher alive (flush_views). Weak: a publisher lives as long as its node keeps
it (a registry keyed by node would keep the nodes alive through the in-process bus)."""


def _alive() -> list[ViewedPublisher]:
    _VIEWED[:] = [r for r in _VIEWED if r() is not None]
    return [p for r in _VIEWED if (p := r()) is not None]


def type_name(msg_type: Any) -> str:
    """``package/msg/Name`` of a generated message class (ViewBatch.msg_type)."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def batch_message(msg_type: str, fields: list[str], stamps_ns: array,
                  values: array) -> ViewBatch:
    """A ViewBatch of samples of ``fields`` of ``msg_type``, stamped with the newest sample.

    ``stamps_ns``: array('q'); ``values``: array('d'), one row per stamp.
    """
    out = ViewBatch(msg_type=msg_type, fields=fields, stamps_ns=stamps_ns,
                    values=values)  # arrays of the field's type: no per-element check
    newest = stamps_ns[-1] if stamps_ns else 0
    out.header.stamp = time_of_ns(newest)
    return out


def flush_views(node: Any) -> None:
    """Send the pending batch of every ViewedPublisher of ``node`` (at its end).

    Best effort: after Ctrl-C the context may be gone, and a view copy must never stop a
    node's teardown, so a failed send is dropped.
    """
    _flush([p for p in _alive() if p._node() is node])


def flush_context_views(context: Any) -> None:
    """`flush_views` for every node of ``context``.

    The plant calls it at the run's end: in one process the chain's nodes get no more samples
    once the plant has stopped.
    """
    _flush([p for p in _alive() if p._context is context])


def _flush(pubs: list[ViewedPublisher]) -> None:
    for pub in pubs:
        with contextlib.suppress(Exception):  # the context is shut down: nothing to send
            pub.flush()


class ViewedPublisher:
    """A publisher of ``topic`` plus its decimated, batched copy on ``topic/view``.

    See the module docstring.

    Args:
        node: The rclpy node that publishes.
        msg_type: Message type (with a std_msgs/Header ``header``).
        topic: The topic (2 kHz, or the 100 Hz status and platform motion).
        qos: Its QoS (the copy uses VIEW_QOS).
        view_rate_hz: Rate of the copy, Hz; 0 = none.
        intra: The topic on the in-process bus (boom_ros_toolkit.ros_intra) for the chain's
            topics; False: a plain rclpy publisher (a topic no node of the chain reads).
    """

    def __init__(self, node: Any, msg_type: Any, topic: str, qos: QoSProfile,
                 view_rate_hz: float, intra: bool = True) -> None:
        self.full: Any = (_intra.create_publisher(node, msg_type, topic, qos) if intra
                          else node.create_publisher(msg_type, topic, qos))
        # from the resolved name: a node whose topic is remapped (the hot-standby controller's
        # status) sends its copy beside its own topic, not on the unremapped one's copy
        self.view = node.create_publisher(ViewBatch, self.full.topic_name + VIEW_SUFFIX,
                                          VIEW_QOS)
        self._grid = GridDecimator(period_ns_of(view_rate_hz))
        self._type = type_name(msg_type)
        if self._type not in VIEW_FIELDS:
            raise ValueError(f"{self._type} on {topic}: the live view has no fields of this "
                             f"type (boom_ros_toolkit.decimation.VIEW_FIELDS has "
                             f"{', '.join(sorted(VIEW_FIELDS))})")
        self.fields = list(VIEW_FIELDS[self._type])
        """The copy's columns (boom_ros_toolkit.decimation.VIEW_FIELDS of the topic's type)."""
        self._read = field_reader(self.fields)
        self._batcher = BlockBatcher(round(VIEW_BATCH_S * 1e9), len(self.fields))
        self.view_sent = 0
        """Samples sent on the view topic (in batches)."""
        self.view_batches = 0
        """Batches published on the view topic."""
        self._node = weakref.ref(node)
        self._context = getattr(node, "context", None)
        _VIEWED.append(weakref.ref(self))

    def set_view_rate(self, view_rate_hz: float) -> None:
        """Change the copy's rate (a parameter set); a batch begun at the old rate is sent."""
        period = period_ns_of(view_rate_hz)
        if period != self._grid.period_ns:
            self.flush()
            self._grid.period_ns = period

    def view_due(self, stamp_ns: int) -> bool:
        """Whether a message stamped ``stamp_ns`` goes to the view (due and subscribed)."""
        if not self._grid.due(stamp_ns):
            return False
        if self.view.get_subscription_count() > 0:
            return True
        self._batcher.clear()  # nobody reads the copy: a later reader gets no old samples
        return False

    def add_view(self, ns: int, values: Sequence[float] | Mapping[str, float],
                 force_view: bool = False) -> None:
        """Add a sample stamped ``ns`` (after `wanted` or `view_due` said so); send it if due.

        For a node that has the numbers without the message: ``values`` in the order of
        `fields`, or by field name (at least `fields`; others are ignored), SI.
        ``force_view``: send its batch now (a state change).

        Raises:
            KeyError: A field is missing from ``values`` given by name.
            ValueError: ``values`` in order are not one per field.
            TypeError: A value is not a number.
        """
        row = [values[f] for f in self.fields] if isinstance(values, Mapping) else values
        for batch in self._batcher.add(ns, row, self._grid.period_ns,
                                       flush=force_view):
            self._send_batch(batch)

    def flush(self) -> None:
        """Send the pending batch now (the node's end: `flush_views`)."""
        batch = self._batcher.take()
        if batch[0] and self._grid.period_ns and self.view.get_subscription_count() > 0:
            self._send_batch(batch)

    def _send_batch(self, batch: Batch) -> None:
        self.view.publish(batch_message(self._type, self.fields, *batch))
        self.view_sent += len(batch[0])
        self.view_batches += 1

    def _view_wanted(self, stamp_ns: int, force_view: bool) -> bool:
        return self.view_due(stamp_ns) or bool(
            force_view and self._grid.period_ns and self.view.get_subscription_count() > 0)

    def publish(self, msg: Any, force_view: bool = False) -> None:
        """Publish ``msg`` on the topic, and on the view topic when it is due.

        ``force_view``: also when its interval was sent already (a state change the view
        must show; still only while subscribed).
        """
        self.full.publish(msg)
        ns = stamp_ns(msg)
        if self._view_wanted(ns, force_view):
            self.add_view(ns, self._read(msg), force_view)

    def wanted(self, stamp_ns: int, force_view: bool = False) -> tuple[bool, bool]:
        """For a message not built yet: (the topic has a reader, the copy goes out).

        A node whose message costs to build (the 100 Hz status and platform motion, the truth)
        builds it only for a reader and publishes it on `full`; the copy's numbers it gives
        to `add_view`; ``force_view`` as for `publish`.
        """
        return self.full.get_subscription_count() > 0, self._view_wanted(stamp_ns, force_view)

    def get_subscription_count(self) -> int:
        """Subscriptions of the topic itself."""
        count: int = self.full.get_subscription_count()
        return count
