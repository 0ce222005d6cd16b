"""The in-process bus (boom_ros_toolkit.ros_intra): direct delivery only when every reader is a
registered subscription of the executor's nodes, exactly once and in order across a switch
between DDS and direct, never nested, the executor served after the budget, the wire's float32
rounding, /clock to the sim-time nodes. All spins bounded."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
import rclpy
from builtin_interfaces.msg import Time
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Range

from boom_msgs.msg import ValveCommand
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS

TOPIC = "/intra_test/command"


def _cmd(i: int) -> ValveCommand:
    m = ValveCommand()
    m.header.stamp = Time(sec=0, nanosec=i)
    m.voltage_v = float(i)
    return m


def _spin(ex: Any, done: Callable[[], bool], max_spins: int = 200) -> None:
    for _ in range(max_spins):
        if done():
            return
        ex.spin_once(timeout_sec=0.05)
    raise AssertionError("condition not reached within the bounded spins")


class _Graph:
    """Publisher node ``a``, subscriber nodes ``b`` and ``c`` on TOPIC, one BusExecutor."""

    def __init__(self, ctx: Context, **executor_kwargs: Any) -> None:
        self.a = rclpy.create_node("a", context=ctx)
        self.b = rclpy.create_node("b", context=ctx)
        self.c = rclpy.create_node("c", context=ctx)
        self.pub = intra.create_publisher(self.a, ValveCommand, TOPIC, PUBLISH_QOS)
        self.got: dict[str, list[Any]] = {"b": [], "c": []}
        self.subs = {n: intra.create_subscription(node, ValveCommand, TOPIC,
                                                  self.got[n].append, SUBSCRIBE_QOS)
                     for n, node in (("b", self.b), ("c", self.c))}
        self.ex = intra.BusExecutor(context=ctx, **executor_kwargs)
        for n in (self.a, self.b, self.c):
            self.ex.add_node(n)
        self.bus = self.ex.bus

    def close(self) -> None:
        for n in (self.a, self.b, self.c):
            n.destroy_node()
        self.ex.shutdown(timeout_sec=1.0)


@pytest.fixture
def graph(ctx: Context) -> Any:
    g = _Graph(ctx)
    yield g
    g.close()


def test_only_local_readers_go_by_function_call_deferred_and_in_order(graph: _Graph) -> None:
    sent = [_cmd(i) for i in range(3)]
    for m in sent:
        graph.pub.publish(m)
    assert graph.got == {"b": [], "c": []}  # queued, not called inside publish
    _spin(graph.ex, lambda: len(graph.got["b"]) == 3 and len(graph.got["c"]) == 3)
    for n in ("b", "c"):  # the very objects, in order: nothing went through DDS
        assert all(x is y for x, y in zip(graph.got[n], sent, strict=True))
    assert (graph.bus.published_direct, graph.bus.published_dds) == (3, 0)
    assert graph.bus.delivered == 6


def test_a_foreign_reader_sends_through_dds_and_every_message_arrives_once_in_order(
    graph: _Graph,
) -> None:
    probe = graph.a.create_subscription(ValveCommand, TOPIC, lambda m: None, SUBSCRIBE_QOS)
    for i in range(5):  # a plain reader matched: DDS for everyone
        graph.pub.publish(_cmd(i))
    graph.a.destroy_subscription(probe)  # gone before a single spin: 0-4 still wait in
    for i in range(5, 10):  # the executor, so these follow them through DDS, not overtake
        graph.pub.publish(_cmd(i))
    assert (graph.bus.published_dds, graph.bus.published_direct) == (10, 0)
    _spin(graph.ex, lambda: len(graph.got["b"]) >= 10 and len(graph.got["c"]) >= 10)
    for i in range(10, 13):  # all taken: direct again
        graph.pub.publish(_cmd(i))
    assert (graph.bus.published_dds, graph.bus.published_direct) == (10, 3)
    _spin(graph.ex, lambda: len(graph.got["b"]) >= 13 and len(graph.got["c"]) >= 13)
    for _ in range(5):
        graph.ex.spin_once(timeout_sec=0.01)  # anything extra would show up here
    for n in ("b", "c"):
        assert [m.voltage_v for m in graph.got[n]] == [float(i) for i in range(13)]


def test_a_destroyed_subscription_is_not_called(graph: _Graph) -> None:
    graph.b.destroy_subscription(graph.subs["b"])
    graph.pub.publish(_cmd(1))
    _spin(graph.ex, lambda: len(graph.got["c"]) == 1)
    assert graph.got["b"] == [] and graph.bus.published_direct == 1


def test_a_node_outside_the_executor_makes_it_dds(ctx: Context) -> None:
    g = _Graph(ctx)
    try:
        g.ex.remove_node(g.c)  # c's subscription still matches but is not drained here
        g.pub.publish(_cmd(1))
        _spin(g.ex, lambda: len(g.got["b"]) == 1)
        assert (g.bus.published_direct, g.bus.published_dds) == (0, 1)
        assert g.got["b"][0].voltage_v == 1.0 and g.got["c"] == []
    finally:
        g.close()


def test_intra_process_false_and_a_plain_executor_use_dds_only(ctx: Context) -> None:
    g = _Graph(ctx, intra_process=False)
    try:
        g.pub.publish(_cmd(2))
        _spin(g.ex, lambda: len(g.got["b"]) == 1 and len(g.got["c"]) == 1)
        assert (g.bus.published_direct, g.bus.published_dds) == (0, 1)
    finally:
        g.close()
    ctx2 = Context()
    rclpy.init(args=[], context=ctx2)
    try:
        a, b = rclpy.create_node("a", context=ctx2), rclpy.create_node("b", context=ctx2)
        pub = intra.create_publisher(a, ValveCommand, TOPIC, PUBLISH_QOS)
        got: list[Any] = []
        intra.create_subscription(b, ValveCommand, TOPIC, got.append, SUBSCRIBE_QOS)
        ex = EventsExecutor(context=ctx2)
        ex.add_node(a)
        ex.add_node(b)
        pub.publish(_cmd(3))
        _spin(ex, lambda: len(got) == 1)
        assert intra.bus_for(ctx2).published_direct == 0
    finally:
        rclpy.try_shutdown(context=ctx2)


def test_drain_gives_the_executor_its_turn_after_the_budget(ctx: Context) -> None:
    """A ping-pong that never empties the queue (as lockstep) still lets a DDS-only message
    and a timer through, after at most one budget of deliveries."""
    a, b = rclpy.create_node("a", context=ctx), rclpy.create_node("b", context=ctx)
    pub_ab = intra.create_publisher(a, ValveCommand, "/ping", PUBLISH_QOS)
    pub_ba = intra.create_publisher(b, ValveCommand, "/pong", PUBLISH_QOS)
    count = [0]

    def on_ping(m: Any) -> None:
        count[0] += 1
        pub_ba.publish(_cmd(count[0]))

    def on_pong(m: Any) -> None:
        pub_ab.publish(_cmd(int(m.voltage_v)))

    intra.create_subscription(b, ValveCommand, "/ping", on_ping, SUBSCRIBE_QOS)
    intra.create_subscription(a, ValveCommand, "/pong", on_pong, SUBSCRIBE_QOS)
    plain_got: list[Any] = []
    plain_pub = a.create_publisher(ValveCommand, "/plain", PUBLISH_QOS)
    b.create_subscription(ValveCommand, "/plain", plain_got.append, SUBSCRIBE_QOS)
    ex = intra.BusExecutor(context=ctx, budget=4)
    try:
        ex.add_node(a)
        ex.add_node(b)
        pub_ab.publish(_cmd(0))
        _spin(ex, lambda: count[0] >= 8)
        plain_pub.publish(_cmd(99))
        at = count[0]
        _spin(ex, lambda: bool(plain_got))
        assert plain_got[0].voltage_v == 99.0
        assert count[0] - at <= 8  # the DDS message waited for at most two budgets
        assert ex.bus.wakes >= 2 and ex.bus.published_dds == 0
    finally:
        a.destroy_node()
        b.destroy_node()
        ex.shutdown(timeout_sec=1.0)


def test_float32_fields_arrive_as_the_wire_would_carry_them(ctx: Context) -> None:
    a, b = rclpy.create_node("a", context=ctx), rclpy.create_node("b", context=ctx)
    pub = intra.create_publisher(a, Range, "/range", PUBLISH_QOS)
    direct: list[Any] = []
    intra.create_subscription(b, Range, "/range", direct.append, SUBSCRIBE_QOS)
    ex = intra.BusExecutor(context=ctx)
    try:
        ex.add_node(a)
        ex.add_node(b)
        pub.publish(Range(range=0.1, min_range=0.05, max_range=12.0))
        _spin(ex, lambda: bool(direct))
        wire: list[Any] = []
        probe = a.create_subscription(Range, "/range", wire.append, SUBSCRIBE_QOS)
        pub.publish(Range(range=0.1, min_range=0.05, max_range=12.0))
        _spin(ex, lambda: bool(wire) and len(direct) == 2)
        a.destroy_subscription(probe)
        assert ex.bus.published_direct == 1 and ex.bus.published_dds == 1
        assert direct[0].range != 0.1  # rounded to single precision ...
        for field in ("range", "min_range", "max_range"):  # ... exactly as DDS delivers
            assert getattr(direct[0], field) == getattr(wire[0], field)
    finally:
        a.destroy_node()
        b.destroy_node()
        ex.shutdown(timeout_sec=1.0)


def test_clock_goes_directly_to_the_sim_time_nodes(ctx: Context) -> None:
    plant = rclpy.create_node("plant", context=ctx)
    sim = rclpy.create_node("sim", context=ctx,
                            parameter_overrides=[Parameter("use_sim_time", value=True)])
    pub = intra.create_publisher(plant, Clock, "/clock", PUBLISH_QOS)
    ex = intra.BusExecutor(context=ctx)
    try:
        ex.add_node(plant)
        ex.add_node(sim)
        pub.publish(Clock(clock=Time(sec=1, nanosec=500_000_000)))
        _spin(ex, lambda: sim.get_clock().now().nanoseconds == 1_500_000_000)
        assert ex.bus.published_direct == 1 and ex.bus.published_dds == 0
        assert plant.get_clock().now().nanoseconds > 1_000_000_000_000  # wall clock: untouched
    finally:
        plant.destroy_node()
        sim.destroy_node()
        ex.shutdown(timeout_sec=1.0)


def test_budget_must_be_positive(ctx: Context) -> None:
    with pytest.raises(ValueError, match="budget 0 must be >= 1"):
        intra.BusExecutor(context=ctx, budget=0)


def test_a_reader_whose_history_dropped_dds_messages_does_not_pin_the_topic(
    graph: _Graph,
) -> None:
    """Keep-last 10: of 25 messages sent through DDS a local reader gets the newest 10; the
    rest can never be taken, so they must not keep the topic on DDS."""
    probe = graph.a.create_subscription(ValveCommand, TOPIC, lambda m: None, SUBSCRIBE_QOS)
    for i in range(25):
        graph.pub.publish(_cmd(i))
    _spin(graph.ex, lambda: len(graph.got["b"]) >= 10 and len(graph.got["c"]) >= 10)
    graph.a.destroy_subscription(probe)
    _spin(graph.ex, lambda: graph.pub.get_subscription_count() == 2)  # DDS unmatches later
    graph.pub.publish(_cmd(25))
    assert graph.bus.published_direct == 1
    _spin(graph.ex, lambda: len(graph.got["b"]) == 11)
    assert [m.voltage_v for m in graph.got["b"]] == [float(i) for i in range(15, 26)]


def test_a_local_reader_dds_does_not_match_is_not_counted(graph: _Graph) -> None:
    """A transient-local reader does not match a volatile writer: with it and a foreign
    reader the counts would be equal, but the foreign reader must still get everything."""
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile

    late = QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    intra.create_subscription(graph.c, ValveCommand, TOPIC, lambda m: None, late)
    probe_got: list[Any] = []
    graph.a.create_subscription(ValveCommand, TOPIC, probe_got.append, SUBSCRIBE_QOS)
    graph.pub.publish(_cmd(1))
    _spin(graph.ex, lambda: bool(probe_got) and len(graph.got["b"]) == 1)
    assert (graph.bus.published_direct, graph.bus.published_dds) == (0, 1)


def test_a_message_through_dds_is_not_overtaken_by_a_later_direct_one(graph: _Graph) -> None:
    """b forwards each message on /x (a foreign reader listens: DDS) and then on /y (direct);
    c reads both and must see each x before its y, as with DDS alone."""
    pub_x = intra.create_publisher(graph.b, ValveCommand, "/x", PUBLISH_QOS)
    pub_y = intra.create_publisher(graph.b, ValveCommand, "/y", PUBLISH_QOS)
    order: list[tuple[str, float]] = []
    intra.create_subscription(graph.c, ValveCommand, "/x",
                              lambda m: order.append(("x", m.voltage_v)), SUBSCRIBE_QOS)
    intra.create_subscription(graph.c, ValveCommand, "/y",
                              lambda m: order.append(("y", m.voltage_v)), SUBSCRIBE_QOS)
    graph.a.create_subscription(ValveCommand, "/x", lambda m: None, SUBSCRIBE_QOS)  # foreign

    def forward(m: Any) -> None:
        pub_x.publish(m)
        pub_y.publish(m)

    intra.create_subscription(graph.b, ValveCommand, TOPIC, forward, SUBSCRIBE_QOS)
    graph.ex.spin_once(timeout_sec=0.01)  # the new entities join the executor
    for i in range(3):
        graph.pub.publish(_cmd(i))
    _spin(graph.ex, lambda: len(order) == 6)
    for i in range(3):
        assert order.index(("x", float(i))) < order.index(("y", float(i))), order
    assert graph.bus.published_direct >= 3  # the y copies (and the forwards) went direct


def test_one_bus_executor_per_context(graph: _Graph, ctx: Context) -> None:
    with pytest.raises(RuntimeError, match="drained by another BusExecutor"):
        intra.BusExecutor(context=ctx)
    other = intra.BusExecutor(context=ctx, intra_process=False)  # a plain one is fine
    other.shutdown(timeout_sec=1.0)
    graph.pub.publish(_cmd(1))  # and left the bus alone
    _spin(graph.ex, lambda: len(graph.got["b"]) == 1)
    assert graph.bus.published_direct == 1


def test_a_sim_time_node_destroyed_without_remove_node_leaves_the_clock_readers(
    ctx: Context,
) -> None:
    plant = rclpy.create_node("plant", context=ctx)
    sims = [rclpy.create_node(f"sim{i}", context=ctx,
                              parameter_overrides=[Parameter("use_sim_time", value=True)])
            for i in range(2)]
    pub = intra.create_publisher(plant, Clock, "/clock", PUBLISH_QOS)
    ex = intra.BusExecutor(context=ctx)
    try:
        for n in (plant, *sims):
            ex.add_node(n)
        sims[1].destroy_node()
        pub.publish(Clock(clock=Time(sec=2)))
        _spin(ex, lambda: sims[0].get_clock().now().nanoseconds == 2_000_000_000)
        assert ex.bus.published_direct == 1 and ex.get_nodes() == [plant, sims[0]]
    finally:
        plant.destroy_node()
        sims[0].destroy_node()
        ex.shutdown(timeout_sec=1.0)


def test_lossy_fields_are_the_top_level_float32_ones() -> None:
    from sensor_msgs.msg import Imu

    from boom_msgs.msg import RollEstimate

    assert intra._lossy_fields(Range) == ("field_of_view", "min_range", "max_range", "range",
                                          "variance")
    assert intra._lossy_fields(RollEstimate) == () and intra._lossy_fields(Imu) == ()
    assert intra._float32(0.1) != 0.1 and intra._float32(1e39) == float("inf")
