"""Publishers with a decimated copy on ``<topic>/view`` for the live view.

The live view (boom_tools rerun_view, docs/LIVE_VIEW.md) must not slow the control loop. A
reader of a 2 kHz topic in another process costs the publishing node about 9 µs per message
and its executor more (measured in docs/LIVE_VIEW.md), so the view reads none: each node that
publishes a topic the view shows also publishes a copy of it, decimated by stamp time
(boom_sensors.decimation.GridDecimator, one absolute grid for all nodes) to ``view_rate_hz``,
on ``<topic>/view`` with the same type (the 100 Hz controller status and platform motion too:
the view logs at 50 Hz, and each message it reads costs the graph's side of the link as
well). The copy is sent only while something subscribes to it; that check runs at the
decimated rate. A graph without a view pays the stamp read and the grid test per message:
0.5 µs per publication measured (0.87 against 0.39 µs for a bare publish call on a stand-in
publisher, timeit), 5 to 6 publications per period. A state change that must reach the view
although its stamp lies in an interval already sent (the valve driver's last 0 V on stop or
disable, the controller's hold or re-engage) is forced.
"""

from __future__ import annotations

from typing import Any

from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

from . import ros_intra as _intra
from .decimation import VIEW_SUFFIX, GridDecimator, period_ns_of
from .stamp_pairing import stamp_ns

__all__ = ["VIEW_QOS", "VIEW_SUFFIX", "ViewedPublisher"]

VIEW_QOS = QoSProfile(reliability=QoSReliabilityPolicy.BEST_EFFORT,
                      history=QoSHistoryPolicy.KEEP_LAST, depth=1,
                      durability=QoSDurabilityPolicy.VOLATILE)
"""Best effort, keep the newest only (as sensor-data topics): the view takes the latest sample
when it polls, and a lost copy is not worth an acknowledgement or a resend by the control
node's DDS threads. A reliable subscription does not match it (``ros2 topic echo`` adapts to the
publisher)."""


class ViewedPublisher:
    """A publisher of ``topic`` plus its decimated copy on ``topic/view`` (module docstring).

    Args:
        node: The rclpy node that publishes.
        msg_type: Message type (with a std_msgs/Header ``header``).
        topic: The topic (2 kHz, or the 100 Hz status and platform motion).
        qos: Its QoS (the copy uses VIEW_QOS).
        view_rate_hz: Rate of the copy, Hz; 0 = none.
        intra: The topic on the in-process bus (boom_sensors.ros_intra) for the chain's
            topics; False: a plain rclpy publisher (a topic no node of the chain reads).
    """

    def __init__(self, node: Any, msg_type: Any, topic: str, qos: QoSProfile,
                 view_rate_hz: float, intra: bool = True) -> None:
        self.full: Any = (_intra.create_publisher(node, msg_type, topic, qos) if intra
                          else node.create_publisher(msg_type, topic, qos))
        # from the resolved name: a node whose topic is remapped (the hot-standby controller's
        # status) sends its copy beside its own topic, not on the unremapped one's copy
        self.view = node.create_publisher(msg_type, self.full.topic_name + VIEW_SUFFIX,
                                          VIEW_QOS)
        self._grid = GridDecimator(period_ns_of(view_rate_hz))
        self.view_sent = 0
        """Copies published on the view topic."""

    def set_view_rate(self, view_rate_hz: float) -> None:
        """Change the copy's rate (a parameter set)."""
        self._grid.period_ns = period_ns_of(view_rate_hz)

    def view_due(self, stamp_ns: int) -> bool:
        """Whether a message stamped ``stamp_ns`` goes to the view (due and subscribed)."""
        return self._grid.due(stamp_ns) and self.view.get_subscription_count() > 0

    def publish_view(self, msg: Any) -> None:
        """Publish ``msg`` on the view topic only (after `view_due` said so)."""
        self.view.publish(msg)
        self.view_sent += 1

    def _view_wanted(self, stamp_ns: int, force_view: bool) -> bool:
        return self.view_due(stamp_ns) or bool(
            force_view and self._grid.period_ns and self.view.get_subscription_count() > 0)

    def publish(self, msg: Any, force_view: bool = False) -> None:
        """Publish ``msg`` on the topic, and on the view topic when it is due.

        ``force_view``: also when its interval was sent already (a state change the view
        must show; still only while subscribed).
        """
        self.send(msg, True, self._view_wanted(stamp_ns(msg), force_view))

    def wanted(self, stamp_ns: int, force_view: bool = False) -> tuple[bool, bool]:
        """For a message not built yet: (the topic has a reader, the copy goes out).

        A node whose message costs to build (the 100 Hz status and platform motion) builds
        it only when either is true, then calls `send`; ``force_view`` as for `publish`.
        """
        return self.full.get_subscription_count() > 0, self._view_wanted(stamp_ns, force_view)

    def send(self, msg: Any, full: bool, view: bool) -> None:
        """Publish ``msg`` where `wanted` said."""
        if full:
            self.full.publish(msg)
        if view:
            self.publish_view(msg)

    def get_subscription_count(self) -> int:
        """Subscriptions of the topic itself."""
        count: int = self.full.get_subscription_count()
        return count
