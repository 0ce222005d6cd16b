"""Valve backends: the CAN frame layout, and the can backend against a simulated valve module
on a python-can virtual bus (also through the valve_driver node)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import can
import pytest
from builtin_interfaces.msg import Time
from hypothesis import given
from hypothesis import strategies as st
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from boom_drivers.can_frames import FrameError, checksum
from boom_drivers.valve_backends import (
    CanValveBackend,
    LoopbackBackend,
    SimulatedCanValveModule,
    decode_valve_frame,
    encode_valve_frame,
    open_backend,
)
from boom_drivers.valve_driver_node import QOS, ValveDriverNode
from boom_msgs.msg import ValveCommand

_channels = (f"boom_valve_test_{i}" for i in itertools.count())


def test_frame_layout_is_int16_millivolts_counter_checksum() -> None:
    data = encode_valve_frame(0x200, -2.5, 7)
    assert data[:2] == (-2500).to_bytes(2, "little", signed=True)
    assert data[2] == 7
    assert data[3] == 0xFF - ((0x00 + 0x02 + sum(data[:3])) & 0xFF)
    assert checksum(0x200, data[:3]) == data[3]
    assert decode_valve_frame(0x200, data).voltage_v == -2.5


@given(st.floats(min_value=-32.767, max_value=32.767), st.integers(0, 1000),
       st.integers(0, 0x7FF))
def test_frame_round_trip_to_the_millivolt(v: float, counter: int, can_id: int) -> None:
    f = decode_valve_frame(can_id, encode_valve_frame(can_id, v, counter))
    assert abs(f.voltage_v - v) <= 0.0005 + 1e-12
    assert f.counter == counter % 256


def test_bad_frames_are_refused() -> None:
    data = bytearray(encode_valve_frame(0x200, 1.0, 0))
    with pytest.raises(FrameError, match="checksum"):
        decode_valve_frame(0x201, bytes(data))  # wrong id
    data[0] ^= 0x01
    with pytest.raises(FrameError, match="checksum"):
        decode_valve_frame(0x200, bytes(data))
    with pytest.raises(FrameError, match="4 data bytes"):
        decode_valve_frame(0x200, bytes(data[:3]))
    with pytest.raises(ValueError, match="finite"):
        encode_valve_frame(0x200, math.nan, 0)
    with pytest.raises(ValueError, match="int16"):
        encode_valve_frame(0x200, 40.0, 0)


def test_open_backend_names_what_is_wrong() -> None:
    assert isinstance(open_backend("loopback"), LoopbackBackend)
    with pytest.raises(ValueError, match="unknown valve backend 'spi'; known: loopback, can"):
        open_backend("spi")
    with pytest.raises(ValueError, match="11-bit"):
        CanValveBackend("virtual", next(_channels), 0x800)


def test_can_backend_reaches_the_simulated_module() -> None:
    channel = next(_channels)
    module = SimulatedCanValveModule("virtual", channel, 0x200)
    backend = CanValveBackend("virtual", channel, 0x200)
    try:
        for v in (0.0, 1.25, -9.999, 10.0, 0.0):
            backend.write(v)
        assert module.poll(timeout_s=1.0) == 5
        assert module.history == [0.0, 1.25, -9.999, 10.0, 0.0]
        assert (module.frames, module.bad_frames, module.counter_gaps) == (5, 0, 0)
        # a corrupted frame and a foreign id
        bus = can.Bus(interface="virtual", channel=channel)
        bus.send(can.Message(arbitration_id=0x200, data=bytes(4), is_extended_id=False))
        bus.send(can.Message(arbitration_id=0x300, data=bytes(8), is_extended_id=False))
        bus.shutdown()
        module.poll(timeout_s=1.0)
        assert (module.bad_frames, module.voltage_v) == (1, 0.0)
    finally:
        backend.close()
        module.close()


def _spin_until(ex: SingleThreadedExecutor, cond: Callable[[], bool], n: int = 2000) -> bool:
    for _ in range(n):
        if cond():
            return True
        ex.spin_once(timeout_sec=0.02)
    return cond()


def test_node_with_can_backend_drives_the_module_and_nulls_on_deactivate(ctx: Context) -> None:
    channel = next(_channels)
    module = SimulatedCanValveModule("virtual", channel, 0x123)
    node = ValveDriverNode(context=ctx, parameter_overrides=[
        Parameter("backend", value="can"), Parameter("can_interface", value="virtual"),
        Parameter("can_channel", value=channel), Parameter("can_id", value=0x123),
        Parameter("deadline_s", value=1.0),  # wall clock: the watchdog must not trip here
    ])
    io = Node("can_test_io", context=ctx)
    pub = io.create_publisher(ValveCommand, "/boom/valve/command", QOS)
    applied: list[ValveCommand] = []
    io.create_subscription(ValveCommand, "/boom/valve/applied", applied.append, QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(io)
    try:
        assert node.state == "active"
        assert _spin_until(ex, lambda: pub.get_subscription_count() >= 1
                           and io.count_publishers("/boom/valve/applied") >= 1)
        for k, v in enumerate((2.0, -4.5, 12.0)):
            msg = ValveCommand(voltage_v=v, enabled=True)
            msg.header.stamp = Time(sec=1, nanosec=k)
            pub.publish(msg)
            assert _spin_until(ex, lambda: len(applied) > k)  # noqa: B023
        module.poll(timeout_s=1.0)
        # configure wrote 0 V, then the three commands, the last one saturated
        assert module.history == [0.0, 2.0, -4.5, 10.0]
        assert [a.voltage_v for a in applied] == [2.0, -4.5, 10.0]
        node.trigger_deactivate()
        module.poll(timeout_s=1.0)
        assert module.voltage_v == 0.0 and node.state == "inactive"
        assert module.counter_gaps == 0 and module.bad_frames == 0
    finally:
        ex.shutdown()
        io.destroy_node()
        node.destroy_node()
        module.close()


def test_node_reports_a_bus_that_cannot_be_opened(ctx: Context) -> None:
    node = ValveDriverNode(context=ctx, parameter_overrides=[
        Parameter("backend", value="can"), Parameter("can_interface", value="no_such_iface"),
    ])
    try:
        assert node.state == "unconfigured" and node.backend is None
        assert not node.logic.active
    finally:
        node.destroy_node()
