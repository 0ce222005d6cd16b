"""In-process delivery between the nodes of one process (the one-process graph).

A message between two nodes of one process normally goes through DDS: serialised, handed to
Fast DDS, taken by the executor as one event, deserialised into new message objects. With the
Jazzy wheels here that round trip costs 11-19 us and one executor event per subscription, and
the one-process graph has about eleven such deliveries a period besides the four ``/clock``
ones (docs/GRAPH.md). This module delivers a message to the subscriptions of the same process
by a function call instead, as rclcpp's intra-process communication does.

Where messages go:

- ``create_publisher(node, ...)`` / ``create_subscription(node, ...)`` make the ordinary rclpy
  entities (other processes, ``ros2 topic``, the recorder and the tests see the topics as
  before) and register them on the bus of the node's context (`IntraProcessBus`).
- ``publish(msg)`` goes by function call only when **every** reader DDS has matched to the
  publisher is a registered subscription of a node of the `BusExecutor` (same topic and type,
  a QoS DDS would match; ``get_subscription_count()`` equals their number). Then nothing goes
  to DDS. When any other reader matches (another process, a recorder, a test's probe, a
  subscription made with ``node.create_subscription``) the message goes to DDS only, and the
  local subscriptions receive it from DDS as before. Every subscription gets every message
  exactly once either way, and a node alone in its process behaves as without this module.
- Back from DDS to direct (the other reader left) only once the local subscriptions have taken
  every message this process sent them through DDS (counted per subscription, at most its
  keep-last depth: older ones are gone from its history), so a direct message never overtakes
  one still in the executor's queue. A DDS message from another process on the same topic
  also counts as taken (two publishers on one topic: their order is DDS's anyway).
- ``/clock`` of a sim-time graph: the local readers are the rclpy TimeSources of the sim-time
  nodes; direct delivery sets each node's clock with the public
  ``ROSClock.set_ros_time_override``, as the TimeSource's callback does (not the TimeSource's
  cached last time: a clock attached to it later starts from the last ``/clock`` it took from
  DDS). The TimeSources' takes cannot be counted, so once ``/clock`` went to DDS while local
  sim-time nodes read it, it stays on DDS.

When they are delivered:

- Never nested: a publication queues (subscription, message) pairs in FIFO order, and a
  callback never runs inside another node's callback. A queued delivery to a subscription
  destroyed or a node removed meanwhile is dropped.
- The drain is itself an executor event. With deliveries queued, ``spin_once`` posts one
  wake-up, an EventsExecutor task (``create_task``), and the drain runs in it, so what the
  executor had queued before (a parameter set made between two spins, what the last drain
  sent through DDS to a recorder or a probe, a timer) is handled first, as with DDS. A
  callback that sends to local readers through DDS ends the drain, so what is published
  directly after it waits behind that message. A parameter set on a node of the executor
  supersedes a wake-up already on its way with one queued behind the set's
  ``/parameter_events`` message, so the other nodes (a hot standby following the primary) see
  the set before the next delivery. This order relies on Fast DDS handing a message between
  two nodes of one process to the reader inside ``publish()`` (its executor event is queued
  before ``publish()`` returns), as it does with the Jazzy wheels here.
- A drain delivers at most `DRAIN_BUDGET` messages (lockstep never empties the queue: the
  plant steps on the applied command and publishes the next period); the rest waits for the
  next wake-up. The budget is a count, so lockstep stays deterministic.

What the receivers get: what DDS would have given them. A ``float32`` field (the range and
limits of ``sensor_msgs/Range``) holds a Python float that the wire rounds to single
precision, so before a direct delivery the bus rounds each such top-level field the same way;
a type with ``float32`` in a nested message, an array or a sequence always goes to DDS. The
one-process graph computes the same trace, bit for bit, with and without the bus
(tests/system/test_graph.py). The contract, as for rclcpp's intra-process messages: a message
handed to ``publish`` is not changed afterwards by its publisher, and a received message is
not changed by its receiver (several receivers share one object); the nodes of this project
build a new message per period for the topics they publish on the bus.

Only `BusExecutor` drains a bus, one per context. Nodes in a context without one (every
``ros2 run`` node, the tests' own executors) publish to DDS as before; nodes added to a
BusExecutor must be spun by it (another executor would leave their queued messages
undelivered). ``BusExecutor(context=..., intra_process=False)`` keeps the bus off for A/B
runs (``boom_graph run --no-intra-process``).
"""

from __future__ import annotations

import importlib
import math
import struct
import weakref
from collections import deque
from collections.abc import Callable
from typing import Any

from rclpy.experimental import EventsExecutor
from rclpy.qos import (
    QoSCompatibility,
    QoSHistoryPolicy,
    QoSProfile,
    qos_check_compatible,
)
from rclpy.time import Time
from rosidl_parser.definition import AbstractNestedType, BasicType, NamespacedType

__all__ = ["DRAIN_BUDGET", "BusExecutor", "IntraProcessBus", "IntraPublisher", "bus_for",
           "create_publisher", "create_subscription"]

DRAIN_BUDGET = 64
"""Direct deliveries per drain before the executor gets a turn: about four lockstep periods
of the one-process graph (15 deliveries each, 22 with the standby), so a timer, a service
call or a parameter set waits at most about that long."""

CLOCK_TOPIC = "/clock"
_F32 = struct.Struct("<f")
_NOT_DIRECT = None  # marks a type the bus never delivers directly
_BUSES: weakref.WeakKeyDictionary[Any, IntraProcessBus] = weakref.WeakKeyDictionary()


class _Entry:
    """One registered subscription: its node, topic, type, QoS and callback.

    ``pending``: messages that publishers of this process sent it through DDS and that it has
    not received yet, at most its history depth (a keep-last history keeps no more; the older
    ones are gone). A publisher goes back to direct delivery only when none is pending (else a
    direct message would overtake them). ``live``: False once the subscription is destroyed.
    """

    __slots__ = ("callback", "depth", "live", "msg_type", "node", "pending", "qos", "topic")

    def __init__(self, node: Any, msg_type: Any, callback: Callable[[Any], Any],
                 qos: QoSProfile) -> None:
        self.node, self.msg_type, self.callback, self.qos = node, msg_type, callback, qos
        self.depth = qos.depth if qos.history == QoSHistoryPolicy.KEEP_LAST else None
        self.topic = ""
        self.pending = 0
        self.live = True

    def from_dds(self, msg: Any) -> None:
        """The rclpy subscription's callback: a message that came through DDS."""
        if self.pending:
            self.pending -= 1
        self.callback(msg)

    def sent_through_dds(self) -> None:
        self.pending += 1
        if self.depth is not None and self.pending > self.depth:
            self.pending = self.depth


class _ClockTarget:
    """The /clock reader of a sim-time node: its TimeSource; direct delivery sets the clock."""

    __slots__ = ("clock", "live", "node")

    def __init__(self, node: Any) -> None:
        self.node, self.clock, self.live = node, node.get_clock(), True

    def callback(self, msg: Any) -> None:
        self.clock.set_ros_time_override(Time.from_msg(msg.clock))


class IntraProcessBus:
    """The registry and delivery queue of one rclpy Context (see the module docstring).

    Counters, for tests and benchmarks: ``published_direct`` (publications delivered by
    function call), ``published_dds`` (publications of bus publishers that went to DDS),
    ``delivered`` (callbacks called directly), ``dropped`` (queued deliveries to a
    subscription destroyed or a node removed meanwhile), ``wakes`` (wake-up tasks posted).
    """

    def __init__(self) -> None:
        self._entries: dict[str, list[_Entry]] = {}
        self.version = 0  # bumped by every change of the registry or of the nodes
        self._clock_targets: list[_ClockTarget] = []
        self.queue: deque[tuple[Any, Any]] = deque()
        self._node_ids: set[int] = set()  # the nodes of the draining executor
        self.active = False  # a BusExecutor drains this bus
        self.wake_pending = False  # a wake-up is on its way: the drain runs when it arrives
        self.dds_to_local = False  # a drain sent a message to local readers through DDS
        self.published_direct = 0
        self.published_dds = 0
        self.delivered = 0
        self.dropped = 0
        self.wakes = 0

    # --- registry
    def register(self, entry: _Entry) -> None:
        """Add a subscription of this context."""
        self._entries.setdefault(entry.topic, []).append(entry)
        self.version += 1

    def unregister(self, entry: _Entry) -> None:
        """Remove a subscription (destroyed); its queued deliveries are dropped."""
        entry.live = False
        entries = self._entries.get(entry.topic, [])
        if entry in entries:
            entries.remove(entry)
        self.version += 1

    def set_nodes(self, nodes: list[Any]) -> None:
        """The nodes of the draining executor (only their subscriptions count as local)."""
        self._node_ids = {id(n) for n in nodes}
        self._clock_targets = [_ClockTarget(n) for n in nodes]
        self.version += 1

    def readers(self, topic: str, msg_type: Any, pub_qos: QoSProfile) -> list[_Entry]:
        """The subscriptions DDS matches to a ``topic`` publisher with ``pub_qos``.

        Those of the executor's nodes, of the same type, with a compatible QoS.
        """
        ids = self._node_ids
        return [e for e in self._entries.get(topic, ())
                if id(e.node) in ids and e.msg_type is msg_type
                and qos_check_compatible(pub_qos, e.qos)[0] != QoSCompatibility.ERROR]

    def clock_readers(self) -> list[_ClockTarget]:
        """The sim-time nodes of the executor (each has a /clock reader, its TimeSource)."""
        return [t for t in self._clock_targets if t.clock.ros_time_is_active]

    # --- delivery
    def deliver(self, budget: int) -> None:
        """Deliver up to ``budget`` queued messages, oldest first (new ones queue behind).

        A delivery to a destroyed subscription or a removed node is dropped (counted). The
        drain stops early once a callback sent a message to local readers through DDS: the
        next drain waits for the executor to hand them that one first.
        """
        q = self.queue
        self.dds_to_local = False
        n = 0
        try:
            while q and n < budget and not self.dds_to_local:
                target, msg = q.popleft()
                if target.live and id(target.node) in self._node_ids:
                    n += 1
                    target.callback(msg)
                else:
                    self.dropped += 1
        finally:
            self.delivered += n


def _lossy_fields(msg_type: Any) -> tuple[str, ...] | None:
    """Top-level ``float32`` fields of a message type (rounded before a direct delivery).

    None when a ``float32`` sits deeper (in a nested message, an array or a sequence): DDS
    only.
    """
    out = []
    for name, slot in zip(msg_type.get_fields_and_field_types(), msg_type.SLOT_TYPES,
                          strict=True):
        if isinstance(slot, AbstractNestedType):
            slot = slot.value_type
            if isinstance(slot, BasicType) and slot.typename == "float":
                return _NOT_DIRECT
        if isinstance(slot, BasicType) and slot.typename == "float":
            out.append(name)
        elif isinstance(slot, NamespacedType):
            nested = getattr(importlib.import_module(".".join(slot.namespaces)), slot.name)
            if _lossy_fields(nested) != ():
                return _NOT_DIRECT
    return tuple(out)


def _float32(x: float) -> float:
    """``x`` as DDS carries a float32: rounded to single precision, inf beyond its range."""
    try:
        return float(_F32.unpack(_F32.pack(x))[0])
    except OverflowError:
        return math.copysign(math.inf, x)


def _to_float32(msg: Any, fields: tuple[str, ...]) -> None:
    for name in fields:
        setattr(msg, name, _float32(getattr(msg, name)))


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

    __slots__ = ("_bus", "_clock", "_f32", "_qos", "_readers", "_type", "_version", "_via_dds",
                 "rclpy_publisher", "topic_name")

    def __init__(self, node: Any, msg_type: Any, topic: str, qos: QoSProfile | int) -> None:
        self._qos = QoSProfile(depth=qos) if isinstance(qos, int) else qos
        self.rclpy_publisher = node.create_publisher(msg_type, topic, self._qos)
        self.topic_name = self.rclpy_publisher.topic_name
        self._type = msg_type
        self._bus = bus_for(node.context)
        self._clock = self.topic_name == CLOCK_TOPIC
        self._via_dds = False  # /clock: went to DDS while local sim-time nodes read it
        self._f32 = _lossy_fields(msg_type)
        self._version = -1
        self._readers: list[_Entry] = []

    def publish(self, msg: Any) -> None:
        """Queue ``msg`` for the local subscriptions, or publish it to DDS (module docstring)."""
        bus = self._bus
        if bus.active and self._f32 is not _NOT_DIRECT:
            if self._clock:
                if self._publish_clock(bus, msg):
                    return
            elif self._publish_data(bus, msg):
                return
        bus.published_dds += 1
        self.rclpy_publisher.publish(msg)

    def _publish_data(self, bus: IntraProcessBus, msg: Any) -> bool:
        if self._version != bus.version:
            self._readers = bus.readers(self.topic_name, self._type, self._qos)
            self._version = bus.version
        readers = self._readers
        if not readers:
            return False
        # direct only when DDS matched no one else, and nothing sent through DDS is still on
        # its way to a local reader
        if (self.rclpy_publisher.get_subscription_count() == len(readers)
                and all(r.pending == 0 for r in readers)):
            if self._f32:
                _to_float32(msg, self._f32)
            bus.queue.extend((r, msg) for r in readers)
            bus.published_direct += 1
            return True
        bus.dds_to_local = True
        for r in readers:
            r.sent_through_dds()
        return False

    def _publish_clock(self, bus: IntraProcessBus, msg: Any) -> bool:
        readers = bus.clock_readers()
        if not readers:
            return False
        # the readers are rclpy's TimeSources, whose takes cannot be counted: once /clock went
        # to DDS with local sim-time nodes, it stays there
        if not self._via_dds and \
                self.rclpy_publisher.get_subscription_count() == len(readers):
            bus.queue.extend((r, msg) for r in readers)
            bus.published_direct += 1
            return True
        bus.dds_to_local = True
        self._via_dds = True
        return False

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
    profile = QoSProfile(depth=qos) if isinstance(qos, int) else qos
    entry = _Entry(node, msg_type, callback, profile)
    sub = node.create_subscription(msg_type, topic, entry.from_dds, profile)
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
        self._bus = bus_for(context)
        if intra_process and self._bus.active:
            raise RuntimeError("BusExecutor: this rclpy Context's in-process bus is drained by "
                               "another BusExecutor already; one per context (or "
                               "intra_process=False)")
        self._ex = EventsExecutor(context=context)
        self._budget = budget
        self._nodes: list[Any] = []
        self._owner = intra_process  # this executor drains the bus (only then it is told)
        if intra_process:
            self._bus.active = True
        self._wake_id = 0  # the wake-up the drain waits for; older ones are stale

    @property
    def bus(self) -> IntraProcessBus:
        """The bus this executor drains (its counters)."""
        return self._bus

    def add_node(self, node: Any) -> bool:
        """Add a node to the executor; its registered subscriptions become local readers."""
        added = bool(self._ex.add_node(node))
        if all(n is not node for n in self._nodes):
            self._nodes.append(node)
            if self._owner:
                self._bus.set_nodes(self._nodes)
            destroy = node.destroy_node

            def forget_and_destroy() -> Any:
                self._forget(node)
                return destroy()

            node.destroy_node = forget_and_destroy  # a node destroyed without remove_node
            if self._owner:
                node.add_post_set_parameters_callback(self._on_parameters_set)
        return added

    def _on_parameters_set(self, _parameters: Any) -> None:
        """A node's parameters changed; its /parameter_events message went out just before.

        A drain must not run before the other nodes have seen it (the hot standby follows
        the primary's changes), so a pending wake-up is superseded by one queued behind it.
        """
        if self._bus.wake_pending:
            self._send_wake()

    def _forget(self, node: Any) -> None:
        if any(n is node for n in self._nodes):
            self._nodes = [n for n in self._nodes if n is not node]
            if self._owner:
                self._bus.set_nodes(self._nodes)
                node.remove_post_set_parameters_callback(self._on_parameters_set)

    def remove_node(self, node: Any) -> None:
        """Remove a node; deliveries still queued for it are dropped."""
        self._ex.remove_node(node)
        self._forget(node)

    def get_nodes(self) -> list[Any]:
        """The nodes added."""
        return list(self._nodes)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """One executor event, waiting up to ``timeout_sec``; the bus drains in one of them.

        With deliveries queued, a wake-up task is posted first, and the drain runs when the
        executor reaches it: after the events queued before it (a parameter set made between
        two spins, what the last drain sent through DDS to a recorder or a probe, a timer).
        """
        bus = self._bus
        if bus.queue and not bus.wake_pending and self._owner:
            self._send_wake()
        self._ex.spin_once(timeout_sec=timeout_sec)

    def _send_wake(self) -> None:
        bus = self._bus
        bus.wake_pending = True
        bus.wakes += 1
        self._wake_id += 1
        # an executor task: queued behind the events already in the EventsExecutor's queue
        self._ex.create_task(self._on_wake, self._wake_id)

    def _on_wake(self, wake_id: int) -> None:
        """The wake-up came round: drain (a top-level executor callback, never nested)."""
        if wake_id != self._wake_id:
            return  # superseded by a later one (a parameter set)
        bus = self._bus
        bus.wake_pending = False
        bus.deliver(self._budget)

    def wake(self) -> None:
        """Wake the EventsExecutor (rclpy calls this on context shutdown)."""
        self._ex.wake()

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """Stop delivering (the queue is dropped: the nodes are going) and shut down."""
        if self._owner and self._bus.active:
            self._bus.active = False
            self._bus.wake_pending = False
            self._bus.queue.clear()
            self._bus.set_nodes([])
        self._nodes = []
        return bool(self._ex.shutdown(timeout_sec=timeout_sec))
