"""Height and cylinder sensor drivers: the parsers and frames (pure), the serial backend on a
pseudo-terminal, the CAN backend on a python-can virtual bus, and both lifecycle nodes
publishing what a simulated device sends."""

from __future__ import annotations

import importlib
import itertools
import math
import os
import select
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import can
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import given
from hypothesis import strategies as st
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Range

from boom_drivers.can_frames import FrameError
from boom_drivers.cylinder_sensor_node import CylinderSensorNode
from boom_drivers.height_sensor_node import QOS, HeightSensorNode, range_value
from boom_drivers.sensor_backends import (
    AsciiDistanceParser,
    CanCylinderSensor,
    CylinderReading,
    SerialDistanceSensor,
    decode_cylinder_frame,
    encode_cylinder_frame,
    format_distance,
    open_distance_backend,
)
from boom_msgs.msg import CylinderState
from boom_ros_toolkit.ros_params import ParameterError

ROOT = Path(__file__).resolve().parents[2]
_channels = (f"boom_sensor_test_{i}" for i in itertools.count())


# --- pure ----------------------------------------------------------------------------------------


def test_ascii_parser_reads_any_chunking_and_resynchronises() -> None:
    p = AsciiDistanceParser(no_target_mm=5000)
    stream = format_distance(1234) + b"xx" + format_distance(5000) + b"R12a4\r" + \
        format_distance(300)
    got: list[float] = []
    for i in range(0, len(stream), 3):  # 3-byte chunks split every frame
        got += p.feed(stream[i:i + 3])
    assert got == [1.234, math.inf, 0.3]
    assert p.readings == 3 and p.bad_frames >= 2
    with pytest.raises(ValueError, match="4 digits"):
        format_distance(10000)


@given(st.integers(0, 9999))
def test_ascii_round_trip(mm: int) -> None:
    (d,) = AsciiDistanceParser(no_target_mm=-1).feed(format_distance(mm))
    assert d == mm / 1000.0


def test_range_value_follows_rep117() -> None:
    assert range_value(1.5, 0.05, 12.0) == 1.5
    assert range_value(math.inf, 0.05, 12.0) == math.inf
    assert range_value(12.5, 0.05, 12.0) == math.inf
    assert range_value(0.01, 0.05, 12.0) == -math.inf
    assert range_value(math.nan, 0.05, 12.0) == math.inf


def test_cylinder_frame_round_trip_and_refusals() -> None:
    r = CylinderReading(-0.04321, 7.5e6, 2.51e6)
    back, counter = decode_cylinder_frame(0x181, encode_cylinder_frame(0x181, r, 258))
    assert counter == 2
    assert back.position_m == pytest.approx(r.position_m, abs=5e-6)
    assert back.pressure_a_pa == pytest.approx(7.5e6) and back.pressure_b_pa == \
        pytest.approx(2.51e6)
    data = bytearray(encode_cylinder_frame(0x181, r, 0))
    data[1] ^= 0x10
    with pytest.raises(FrameError, match="checksum"):
        decode_cylinder_frame(0x181, bytes(data))
    with pytest.raises(FrameError, match="8 data bytes"):
        decode_cylinder_frame(0x181, bytes(4))
    with pytest.raises(ValueError, match="position"):
        encode_cylinder_frame(0x181, CylinderReading(math.nan, 0.0, 0.0), 0)
    with pytest.raises(ValueError, match="pressure_b_pa"):
        encode_cylinder_frame(0x181, CylinderReading(0.0, 0.0, -1.0e5), 0)


def test_unknown_backend_and_port_are_named() -> None:
    with pytest.raises(ValueError, match="unknown distance backend 'usb'; known: sim, serial"):
        open_distance_backend("usb")
    with pytest.raises(OSError, match="cannot open serial port '/nonexistent/tty'"):
        SerialDistanceSensor("/nonexistent/tty", 9600, 5000)


# --- serial on a pseudo-terminal, CAN on a virtual bus ------------------------------------------


@pytest.fixture
def pty() -> Iterator[tuple[int, str]]:
    """(master fd: the simulated sensor writes here, slave path: the driver opens it)."""
    master, slave = os.openpty()
    try:
        yield master, os.ttyname(slave)
    finally:
        os.close(master)
        os.close(slave)


def _read_until(sensor: SerialDistanceSensor, n: int = 50) -> float | None:
    """Read until a reading comes; waits on the port (select, bounded) between reads."""
    for _ in range(n):
        d = sensor.read()
        if d is not None:
            return d
        select.select([sensor.fileno()], [], [], 0.1)
    return None


def test_serial_backend_on_a_pseudo_terminal(pty: tuple[int, str]) -> None:
    master, path = pty
    sensor = SerialDistanceSensor(path, 9600, 5000)
    try:
        assert sensor.read() is None  # nothing sent yet
        os.write(master, format_distance(875))
        assert _read_until(sensor) == 0.875
        os.write(master, format_distance(1000) + format_distance(5000))
        assert _read_until(sensor) == math.inf  # the newest of the two
        assert sensor.parser.readings == 3
    finally:
        sensor.close()


def test_can_cylinder_backend_on_a_virtual_bus() -> None:
    channel = next(_channels)
    module = can.Bus(interface="virtual", channel=channel)
    sensor = CanCylinderSensor("virtual", channel, 0x181)
    try:
        assert sensor.read() is None
        for k, y in enumerate((0.01, 0.02)):
            module.send(can.Message(arbitration_id=0x181, is_extended_id=False, data=(
                encode_cylinder_frame(0x181, CylinderReading(y, 6e6, 4e6), k))))
        module.send(can.Message(arbitration_id=0x181, is_extended_id=False, data=bytes(8)))
        r = None
        for _ in range(200):
            r = sensor.read() or r
            if sensor.frames + sensor.bad_frames >= 3:
                break
        assert r is not None and r.position_m == pytest.approx(0.02)
        assert (sensor.frames, sensor.bad_frames) == (2, 1)
    finally:
        sensor.close()
        module.shutdown()


# --- nodes ---------------------------------------------------------------------------------------


class Listener:
    def __init__(self, ctx: Context, node: Any, msg_type: Any, topic: str) -> None:
        self.node = node
        self.io = Node("sensor_test_io", context=ctx)
        self.got: list[Any] = []
        self.diags: list[DiagnosticArray] = []
        self.io.create_subscription(msg_type, topic, self.got.append, QOS)
        self.io.create_subscription(DiagnosticArray, "/diagnostics", self.diags.append, 10)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(node)
        self.ex.add_node(self.io)

    def spin_until(self, cond: Callable[[], bool], n: int = 10_000) -> bool:
        # the poll timer wakes the executor every 0.5 ms: n spins last at least n x 0.5 ms
        for _ in range(n):
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.02)
        return cond()

    def close(self) -> None:
        self.ex.shutdown()
        self.io.destroy_node()
        self.node.destroy_node()


def test_height_node_publishes_the_pty_sensor_as_range(ctx: Context,
                                                       pty: tuple[int, str]) -> None:
    master, path = pty
    node = HeightSensorNode(context=ctx, cli_args=[
        "--ros-args", "--params-file", str(ROOT / "config" / "height_sensor.yaml")],
        parameter_overrides=[Parameter("backend", value="serial"),
                             Parameter("serial_port", value=path),
                             Parameter("radiation_type", value="ultrasound"),
                             Parameter("min_range_m", value=0.3),
                             Parameter("max_range_m", value=5.0),
                             Parameter("diagnostics_every_polls", value=50)])
    h = Listener(ctx, node, Range, "/boom/height/left")
    try:
        assert node.state == "active"
        assert h.spin_until(lambda: h.io.count_publishers("/boom/height/left") >= 1)
        for mm, expected in ((1234, 1.234), (5000, math.inf), (120, -math.inf)):
            n = len(h.got)
            os.write(master, format_distance(mm))
            assert h.spin_until(lambda: len(h.got) > n)  # noqa: B023
            assert h.got[-1].range == pytest.approx(expected, rel=1e-6)
        r = h.got[0]
        assert r.header.frame_id == "boom_height_left"
        assert r.radiation_type == Range.ULTRASOUND
        assert (r.min_range, r.max_range) == (pytest.approx(0.3), 5.0)
        assert r.field_of_view == pytest.approx(0.002)
        # no new reading for 50 polls: WARN on /diagnostics
        assert h.spin_until(lambda: any(s.level == b"\x01" for d in h.diags for s in d.status))
        node.trigger_deactivate()
        n = len(h.got)
        os.write(master, format_distance(1000))
        for _ in range(20):
            h.ex.spin_once(timeout_sec=0.005)
        assert len(h.got) == n  # inactive: nothing published
        node.trigger_cleanup()
        assert node.backend is None and node.state == "unconfigured"
    finally:
        h.close()


def test_height_node_sim_backend_and_bad_parameters(ctx: Context) -> None:
    node = HeightSensorNode(context=ctx, parameter_overrides=[
        Parameter("sim_distance_m", value=0.8)])
    h = Listener(ctx, node, Range, "/boom/height/left")
    try:
        assert h.spin_until(lambda: len(h.got) >= 3)
        assert h.got[-1].range == pytest.approx(0.8)
        (res,) = node.set_parameters([Parameter("sim_distance_m", value=1.1)])
        assert res.successful
        assert h.spin_until(lambda: h.got[-1].range == pytest.approx(1.1))
    finally:
        h.close()
    with pytest.raises(ParameterError, match="max_range_m must be greater than min_range_m"):
        HeightSensorNode(context=ctx, parameter_overrides=[Parameter("max_range_m", value=0.01)])
    with pytest.raises(ParameterError, match=r"height_sensor\.backend = 'usb': must be one of"):
        HeightSensorNode(context=ctx, parameter_overrides=[Parameter("backend", value="usb")])


def test_cylinder_node_publishes_the_can_module(ctx: Context) -> None:
    channel = next(_channels)
    module = can.Bus(interface="virtual", channel=channel)
    node = CylinderSensorNode(context=ctx, cli_args=[
        "--ros-args", "--params-file", str(ROOT / "config" / "cylinder_sensor.yaml")],
        parameter_overrides=[Parameter("backend", value="can"),
                             Parameter("can_interface", value="virtual"),
                             Parameter("can_channel", value=channel)])
    h = Listener(ctx, node, CylinderState, "/boom/cylinder/state")
    try:
        assert h.spin_until(lambda: h.io.count_publishers("/boom/cylinder/state") >= 1)
        module.send(can.Message(arbitration_id=0x181, is_extended_id=False, data=(
            encode_cylinder_frame(0x181, CylinderReading(-0.0305, 6.2e6, 3.8e6), 0))))
        assert h.spin_until(lambda: len(h.got) >= 1)
        s = h.got[-1]
        assert s.position_m == pytest.approx(-0.0305, abs=5e-6)
        assert (s.pressure_a_pa, s.pressure_b_pa) == (pytest.approx(6.2e6), pytest.approx(3.8e6))
        assert s.load_pressure_pa == pytest.approx(2.4e6)
        assert math.isnan(s.velocity_m_s) and s.header.frame_id == "boom_cylinder"
    finally:
        h.close()
        module.shutdown()


def test_sensor_node_lifecycle_services_refuse_an_impossible_transition(ctx: Context) -> None:
    lc = importlib.import_module("lifecycle_msgs.srv")
    lm = importlib.import_module("lifecycle_msgs.msg")
    node = CylinderSensorNode(context=ctx,
                              parameter_overrides=[Parameter("autostart", value=False)])
    h = Listener(ctx, node, CylinderState, "/boom/cylinder/state")
    client = h.io.create_client(lc.ChangeState, "/cylinder_sensor/change_state")
    try:
        assert h.spin_until(client.service_is_ready)
        results = []
        for tid in (lm.Transition.TRANSITION_ACTIVATE, lm.Transition.TRANSITION_CONFIGURE,
                    lm.Transition.TRANSITION_ACTIVATE):
            future = client.call_async(lc.ChangeState.Request(transition=lm.Transition(id=tid)))
            assert h.spin_until(future.done)
            results.append((future.result().success, node.state))
        assert results == [(False, "unconfigured"), (True, "inactive"), (True, "active")]
        assert h.spin_until(lambda: len(h.got) >= 1)  # still spinning, now publishing
    finally:
        h.close()


def test_cylinder_node_sim_backend(ctx: Context) -> None:
    node = CylinderSensorNode(context=ctx, parameter_overrides=[
        Parameter("sim_position_m", value=0.012)])
    h = Listener(ctx, node, CylinderState, "/boom/cylinder/state")
    try:
        assert h.spin_until(lambda: len(h.got) >= 2)
        assert h.got[-1].position_m == 0.012 and h.got[-1].load_pressure_pa == 0.0
    finally:
        h.close()


def test_poll_counts_report_each_window_and_warn_when_it_had_no_reading() -> None:
    from boom_drivers.sensor_backends import PollCounts

    c = PollCounts()
    for got in (True, False, True):
        c.poll(got)
    assert not c.window_due(4) and c.window_due(3)
    assert c.close_window() == (0, "2 readings in 3 polls")
    for _ in range(3):
        c.poll(False)
    assert c.window_due(3)
    assert c.close_window() == (1, "0 readings in 3 polls, no reading")
    assert (c.polls, c.readings) == (6, 2) and not c.window_due(1)
