"""In-process delivery between the nodes of one process (the one-process graph; issue 3).

A message between two nodes of one process normally goes through DDS: serialised, handed to
Fast DDS, taken by the executor as one event, deserialised into new message objects. With the
Jazzy wheels here that round trip costs 11-19 us and one executor event per subscription, and
the one-process graph has about eleven such deliveries a period besides the four ``/clock``
ones (docs/GRAPH.md). This module delivers a message to the subscriptions of the same process
by a function call instead, as rclcpp's intra-process communication does:

- ``create_publisher(node, ...)`` / ``create_subscription(node, ...)`` make the ordinary rclpy
  entities (so other processes, ``ros2 topic``, the recorder and the tests see the topics as
  before) and register them on the bus of the node's context (`IntraProcessBus`).
- ``publish(msg)`` goes by function call only when **every** reader DDS has matched to the
  publisher is a registered subscription of a node in the same `BusExecutor` (same topic, same
  type; ``get_subscription_count()`` equals their number). Then nothing goes to DDS. As soon as
  any other reader matches (another process, a recorder, a test's probe, a subscription made
  with ``node.create_subscription``) the message goes to DDS only, and the local subscriptions
  receive it from DDS as before. So every subscription gets every message exactly once either
  way, and a node alone in its process behaves exactly as without this module.
- Back from DDS to direct (the other reader left) only once the local subscriptions have taken
  every message this process sent them through DDS (counted per subscription; for ``/clock``:
  every sim-time clock shows the last time sent), so a direct message never overtakes one still
  in the executor's queue. (A DDS message from another process on the same topic also counts
  as taken; with two publishers on one topic the order between them is DDS's anyway.)
- ``/clock`` of a sim-time graph: the local readers are the rclpy TimeSources of the sim-time
  nodes of the executor; direct delivery sets each node's clock with the public
  ``ROSClock.set_ros_time_override``, what the TimeSource's own callback does.
- Delivery is deferred, never nested: a publication queues (subscription, message) pairs in
  FIFO order and `BusExecutor.spin_once` delivers them after the executor event that published
  them has returned, in the order the executor's own queue would have had. A callback never
  runs inside another node's callback; a queued delivery to a subscription destroyed or a node
  removed meanwhile is dropped. The drain is itself an executor event: with deliveries queued,
  ``spin_once`` sends one wake-up message on a hidden topic, and the drain runs in its
  callback, so everything the executor had queued before (a parameter set made between two
  spins, what the last drain sent through DDS to a recorder or a probe, a timer) is handled
  first, as with DDS. A drain delivers at most `DRAIN_BUDGET` messages (lockstep never empties
  the queue: the plant steps on the applied command and publishes the next period); the rest
  waits for the next wake-up. The budget is a count, so lockstep stays deterministic.

A receiver gets what DDS would have given it: a ``float32`` field (``sensor_msgs/Range``'s
range and limits) holds a Python float, which the wire rounds to single precision, so before a
direct delivery the bus rounds each such top-level field the same way; a type with ``float32``
inside a nested message or in an array always goes to DDS. So the one-process graph computes
the same trace, bit for bit, with and without the bus (tests/nodes/test_ros_intra.py).

The contract, as for rclcpp's intra-process messages: a message handed to ``publish`` is not
changed afterwards by its publisher, and a received message is not changed by its receiver
(several receivers share one object). The nodes of this project build a new message per
period for the topics they publish on the bus.

Only `BusExecutor` drains a bus: nodes in a context without one (every ``ros2 run`` node, the
tests' own executors) publish to DDS as before. ``BusExecutor(context, intra_process=False)``
turns the direct path off for A/B runs (``boom_graph run --no-intra-process``).
"""

from __future__ import annotations

import importlib
import itertools
import os
import struct
import weakref
from collections import deque
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.time import Time
from std_msgs.msg import Empty

__all__ = ["DRAIN_BUDGET", "BusExecutor", "IntraProcessBus", "IntraPublisher", "bus_for",
           "create_publisher", "create_subscription"]

DRAIN_BUDGET = 64
"""Direct deliveries per drain before the executor gets a turn: about four lockstep periods
of the one-process graph (15 deliveries each, 22 with the standby), so a timer, a service
call or a parameter set waits at most about that long."""

CLOCK_TOPIC = "/clock"
_WAKE_QOS = QoSProfile(reliability=QoSReliabilityPolicy.RELIABLE,
                       history=QoSHistoryPolicy.KEEP_LAST, depth=1,
                       durability=QoSDurabilityPolicy.VOLATILE)
_wake_ids = itertools.count()
_F32 = struct.Struct("<f")
_NOT_DIRECT = None  # marks a type the bus never delivers directly
_BUSES: weakref.WeakKeyDictionary[Any, IntraProcessBus] = weakref.WeakKeyDictionary()


class _Entry:
    """One registered subscription: its node, topic, type and callback.

    ``pending``: messages that publishers of this process sent it through DDS and that it has
    not received yet; a publisher goes back to direct delivery only when none is pending (else
    a direct message would overtake them). ``live``: False once the subscription is destroyed.
    """

    __slots__ = ("callback", "live", "msg_type", "node", "pending", "topic")

    def __init__(self, node: Any, msg_type: Any, callback: Callable[[Any], Any]) -> None:
        self.node, self.msg_type, self.callback = node, msg_type, callback
        self.topic = ""
        self.pending = 0
        self.live = True

    def from_dds(self, msg: Any) -> None:
        """The rclpy subscription's callback: a message that came through DDS."""
        if self.pending:
            self.pending -= 1
        self.callback(msg)

    def deliver(self, msg: Any) -> None:
        self.callback(msg)

    def caught_up(self, _last_dds_ns: int) -> bool:
        return self.pending == 0


class _ClockTarget:
    """The /clock reader of a sim-time node: its TimeSource; direct delivery sets the clock."""

    __slots__ = ("clock", "live", "node")

    def __init__(self, node: Any) -> None:
        self.node, self.clock, self.live = node, node.get_clock(), True

    def deliver(self, msg: Any) -> None:
        self.clock.set_ros_time_override(Time.from_msg(msg.clock))

    def caught_up(self, last_dds_ns: int) -> bool:
        """Whether the TimeSource has taken the last /clock sent through DDS."""
        return bool(self.clock.now().nanoseconds == last_dds_ns)


class IntraProcessBus:
    """The registry and delivery queue of one rclpy Context (see the module docstring).

    Counters, for tests and benchmarks: ``published_direct`` (publications delivered by
    function call), ``published_dds`` (publications of bus publishers that went to DDS),
    ``delivered`` (callbacks called directly), ``dropped`` (queued deliveries to a
    subscription destroyed or a node removed meanwhile), ``wakes`` (wake-up messages sent).
    """

    def __init__(self) -> None:
        self._entries: dict[str, list[_Entry]] = {}
        self._cache: dict[tuple[str, Any], list[_Entry]] = {}
        self._clock_targets: list[_ClockTarget] = []
        self.queue: deque[tuple[Any, Any]] = deque()
        self.nodes: list[Any] = []  # the nodes of the draining executor
        self._node_ids: set[int] = set()
        self.active = False
        self.wake_pending = False  # no drain until the executor has reached the wake-up
        self.published_direct = 0
        self.published_dds = 0
        self.delivered = 0
        self.dropped = 0
        self.wakes = 0

    # --- registry
    def register(self, entry: _Entry) -> None:
        """Add a subscription of this context."""
        self._entries.setdefault(entry.topic, []).append(entry)
        self._cache.clear()

    def unregister(self, entry: _Entry) -> None:
        """Remove a subscription (destroyed); its queued deliveries are dropped."""
        entry.live = False
        entries = self._entries.get(entry.topic, [])
        if entry in entries:
            entries.remove(entry)
        self._cache.clear()

    def set_nodes(self, nodes: list[Any]) -> None:
        """The nodes of the draining executor (only their subscriptions count as local)."""
        self.nodes = list(nodes)
        self._node_ids = {id(n) for n in self.nodes}
        self._clock_targets = [_ClockTarget(n) for n in self.nodes]
        self._cache.clear()

    def readers(self, topic: str, msg_type: Any) -> list[_Entry]:
        """The registered subscriptions of ``topic`` and type in the executor's nodes."""
        key = (topic, msg_type)
        found = self._cache.get(key)
        if found is None:
            ids = self._node_ids
            found = [e for e in self._entries.get(topic, ())
                     if id(e.node) in ids and e.msg_type is msg_type]
            self._cache[key] = found
        return found

    def clock_readers(self) -> list[_ClockTarget]:
        """The sim-time nodes of the executor (each has a /clock reader, its TimeSource)."""
        return [t for t in self._clock_targets if t.clock.ros_time_is_active]

    # --- delivery
    def deliver(self, budget: int) -> None:
        """Deliver up to ``budget`` queued messages, oldest first (new ones queue behind).

        A delivery to a destroyed subscription or a removed node is dropped (counted).
        """
        q = self.queue
        ids = self._node_ids
        n = 0
        while q and n < budget:
            target, msg = q.popleft()
            n += 1
            if target.live and id(target.node) in ids:
                target.deliver(msg)
            else:
                self.dropped += 1
        self.delivered += n


def _lossy_fields(msg_type: Any) -> tuple[str, ...] | None:
    """Top-level ``float32`` fields of a message type (rounded before a direct delivery).

    None when a ``float32`` sits deeper (in a nested message or an array): DDS only.
    """
    out = []
    for name, kind in msg_type.get_fields_and_field_types().items():
        base = kind.split("<")[-1].rstrip(">").split("[")[0]
        if base == "float":
            if kind != "float":
                return _NOT_DIRECT
            out.append(name)
        elif "/" in base:
            package, _, cls = base.partition("/")
            nested = getattr(importlib.import_module(f"{package}.msg"), cls)
            if _lossy_fields(nested) != ():
                return _NOT_DIRECT
    return tuple(out)


def _to_float32(msg: Any, fields: tuple[str, ...]) -> None:
    for name in fields:
        setattr(msg, name, _F32.unpack(_F32.pack(getattr(msg, name)))[0])


def bus_for(context: Any) -> IntraProcessBus:
    """The bus of an rclpy Context (made on first use)."""
    bus = _BUSES.get(context)
    if bus is None:
        bus = _BUSES[context] = IntraProcessBus()
    return bus


class IntraPublisher:
    """An rclpy publisher whose ``publish`` may deliver by function call (module docstring).

    ``get_subscription_count`` and ``topic_name`` are the rclpy publisher's; ``rclpy_publisher``
    is the publisher itself.
    """

    __slots__ = ("_bus", "_clock", "_f32", "_last_clock_ns", "_type", "_via_dds",
                 "rclpy_publisher", "topic_name")

    def __init__(self, node: Any, msg_type: Any, topic: str, qos: Any) -> None:
        self.rclpy_publisher = node.create_publisher(msg_type, topic, qos)
        self.topic_name = self.rclpy_publisher.topic_name
        self._type = msg_type
        self._bus = bus_for(node.context)
        self._clock = self.topic_name == CLOCK_TOPIC
        self._via_dds = False  # the last publication went to DDS
        self._last_clock_ns = -1  # /clock: the time of the last one sent through DDS
        self._f32 = _lossy_fields(msg_type)

    def publish(self, msg: Any) -> None:
        """Queue ``msg`` for the local subscriptions, or publish it to DDS (module docstring)."""
        bus = self._bus
        if bus.active and self._f32 is not _NOT_DIRECT:
            readers: list[Any] = (bus.clock_readers() if self._clock
                                  else bus.readers(self.topic_name, self._type))
            matched = self.rclpy_publisher.get_subscription_count()
            if readers and matched == len(readers) and (
                    not self._via_dds
                    or all(r.caught_up(self._last_clock_ns) for r in readers)):
                self._via_dds = False
                if self._f32:
                    _to_float32(msg, self._f32)
                bus.queue.extend((r, msg) for r in readers)
                bus.published_direct += 1
                return
            if matched >= len(readers) and not self._clock:
                for r in readers:  # they take this one from DDS
                    r.pending += 1
        self._via_dds = True
        if self._clock:
            self._last_clock_ns = Time.from_msg(msg.clock).nanoseconds
        bus.published_dds += 1
        self.rclpy_publisher.publish(msg)

    def get_subscription_count(self) -> int:
        """Readers DDS has matched (the local subscriptions included)."""
        return int(self.rclpy_publisher.get_subscription_count())


def create_publisher(node: Any, msg_type: Any, topic: str, qos: Any) -> IntraPublisher:
    """``node.create_publisher`` whose messages may go by function call within the process."""
    return IntraPublisher(node, msg_type, topic, qos)


def create_subscription(node: Any, msg_type: Any, topic: str, callback: Callable[[Any], Any],
                        qos: Any) -> Any:
    """``node.create_subscription``, registered on the bus of the node's context.

    An `IntraPublisher` of the same process may then call ``callback`` directly. Destroying
    the subscription (or its node) unregisters it.
    """
    entry = _Entry(node, msg_type, callback)
    sub = node.create_subscription(msg_type, topic, entry.from_dds, qos)
    entry.topic = sub.topic_name
    bus = bus_for(node.context)
    bus.register(entry)
    destroy = sub.destroy

    def destroy_and_unregister() -> None:
        bus.unregister(entry)
        destroy()

    sub.destroy = destroy_and_unregister  # what Node.destroy_subscription calls
    return sub


class BusExecutor:
    """An rclpy EventsExecutor that also drains its context's bus (module docstring).

    The nodes' direct messages are delivered in ``spin_once``: right away when the queue is not
    empty and no wake-up is pending, else after one executor event. Everything else is the
    EventsExecutor's (``add_node``, ``remove_node``, ``get_nodes``, ``shutdown``, ``wake``).

    Args:
        context: The rclpy Context of the nodes.
        intra_process: False: the bus stays inactive and every message goes to DDS (A/B runs).
        budget: Direct deliveries per drain (`DRAIN_BUDGET`).
    """

    def __init__(self, *, context: Any, intra_process: bool = True,
                 budget: int = DRAIN_BUDGET) -> None:
        if budget < 1:
            raise ValueError(f"BusExecutor: budget {budget} must be >= 1")
        self._ex = EventsExecutor(context=context)
        self._bus = bus_for(context)
        self._budget = budget
        self._nodes: list[Any] = []
        self._wake_node: Any = None
        self._wake_pub: Any = None
        if intra_process:
            # A hidden node and topic (leading underscore): one wake-up message makes the
            # executor return to the drain after the events queued in front of it.
            self._wake_node = rclpy.create_node(
                f"_intra_process_bus_{os.getpid()}_{next(_wake_ids)}", context=context,
                start_parameter_services=False, enable_rosout=False)
            topic = f"/_intra_process_bus/{self._wake_node.get_name()}"
            self._wake_pub = self._wake_node.create_publisher(Empty, topic, _WAKE_QOS)
            self._wake_node.create_subscription(Empty, topic, self._on_wake, _WAKE_QOS)
            self._ex.add_node(self._wake_node)
            self._bus.active = True
        self._wake_msg = Empty()

    @property
    def bus(self) -> IntraProcessBus:
        """The bus this executor drains (its counters)."""
        return self._bus

    def add_node(self, node: Any) -> bool:
        """Add a node to the executor; its registered subscriptions become local readers."""
        added = bool(self._ex.add_node(node))
        if all(n is not node for n in self._nodes):
            self._nodes.append(node)
            self._bus.set_nodes(self._nodes)
        return added

    def remove_node(self, node: Any) -> None:
        """Remove a node; deliveries still queued for it are dropped."""
        self._ex.remove_node(node)
        self._nodes = [n for n in self._nodes if n is not node]
        self._bus.set_nodes(self._nodes)

    def get_nodes(self) -> list[Any]:
        """The nodes added (not the bus's own wake-up node)."""
        return list(self._nodes)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """One executor event, waiting up to ``timeout_sec``; the bus drains in one of them.

        With deliveries queued, a wake-up message goes out first, and the drain runs when the
        executor reaches it: after the events queued before it (a parameter set made between
        two spins, what the last drain sent through DDS to a recorder or a probe, a timer).
        """
        bus = self._bus
        if bus.queue and not bus.wake_pending:
            self._send_wake()
        self._ex.spin_once(timeout_sec=timeout_sec)

    def _send_wake(self) -> None:
        bus = self._bus
        bus.wake_pending = True
        bus.wakes += 1
        self._wake_pub.publish(self._wake_msg)

    def _on_wake(self, _msg: Any) -> None:
        """The wake-up came round: drain (a top-level executor callback, never nested)."""
        bus = self._bus
        bus.wake_pending = False
        bus.deliver(self._budget)

    def wake(self) -> None:
        """Wake the EventsExecutor (rclpy calls this on context shutdown)."""
        self._ex.wake()

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """Stop delivering (the queue is dropped: the nodes are going) and shut down."""
        self._bus.active = False
        self._bus.wake_pending = False
        self._bus.queue.clear()
        self._bus.set_nodes([])
        if self._wake_node is not None:
            self._ex.remove_node(self._wake_node)
            self._wake_node.destroy_node()
            self._wake_node = None
        return bool(self._ex.shutdown(timeout_sec=timeout_sec))
