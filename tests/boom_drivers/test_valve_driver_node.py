"""valve_driver: the pure ValveOutput, parameters, and the node end to end over topics.

No launch: an own rclpy.Context per test, discovery limited to the process
(ROS_AUTOMATIC_DISCOVERY_RANGE=OFF), bounded spins.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import given
from hypothesis import strategies as st
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool

from boom_drivers.valve_driver_node import QOS, ValveDriverNode, main
from boom_drivers.valve_logic import ValveOutput
from boom_msgs.msg import ValveCommand
from boom_ros_toolkit.ros_params import ParameterError

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "valve_driver.yaml"


# --- pure ValveOutput ----------------------------------------------------------------------------


def test_valve_output_saturates_nulls_faults_and_disabled() -> None:
    out = ValveOutput()
    assert out.apply(15.0) == (10.0, True)
    assert out.apply(-15.0) == (-10.0, True)
    assert out.apply(10.0) == (10.0, False)
    assert out.apply(-3.5) == (-3.5, False)
    assert out.apply(math.nan) == (0.0, False)
    assert out.apply(math.inf) == (0.0, False)
    assert out.apply(5.0, command_enabled=False) == (0.0, False)
    out.enabled = False
    assert out.apply(5.0) == (0.0, False)
    assert out.apply(math.nan) == (0.0, False)
    c = out.counters
    assert (c.commands, c.saturated, c.non_finite, c.held_closed) == (9, 2, 3, 2)


@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(min_value=1e-6, max_value=10.0))
def test_applied_voltage_is_always_finite_and_within_the_limit(v: float, limit: float) -> None:
    applied, saturated = ValveOutput(limit).apply(v)
    assert math.isfinite(applied) and abs(applied) <= limit
    assert saturated == (math.isfinite(v) and abs(v) > limit)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, True])
def test_valve_output_refuses_a_bad_limit(bad: float) -> None:
    with pytest.raises(ValueError, match="max_voltage_v"):
        ValveOutput(bad)


# --- ROS fixtures --------------------------------------------------------------------------------


def params_file(tmp_path: Path, **values: Any) -> list[str]:
    path = tmp_path / "valve_driver.yaml"
    path.write_text(yaml.safe_dump({"valve_driver": {"ros__parameters": values}}))
    return ["--ros-args", "--params-file", str(path)]


def spin_until(executor: SingleThreadedExecutor, cond: Callable[[], bool], n: int = 2000) -> bool:
    # bounded: the driver's 0.5 ms watchdog timer (wall clock without a params file) wakes
    # the executor, so n spins last at least n x 0.5 ms
    for _ in range(n):
        if cond():
            return True
        executor.spin_once(timeout_sec=0.05)
    return cond()


SIM = [Parameter("use_sim_time", value=True), Parameter("operator_source", value="services"),
       Parameter("monotonic_deadline_s", value=10.0)]
"""The harness's driver: on the /clock the test publishes (as in a simulated run), the
operator's services on, and a monotonic deadline no pause of the test can reach."""


class Harness:
    """The driver plus a test node that commands it and records /boom/valve/applied.

    Each command first sets the driver's clock to its stamp, as the lockstep graph does.
    """

    def __init__(self, ctx: Context, parameter_overrides: list[Parameter] | None = None,
                 **node_kwargs: Any) -> None:
        self.node = ValveDriverNode(context=ctx,
                                    parameter_overrides=[*SIM, *(parameter_overrides or [])],
                                    **node_kwargs)
        self.io = Node("valve_driver_test_io", context=ctx)
        self.clock = self.io.create_publisher(Clock, "/clock", 10)
        self.cmd = self.io.create_publisher(ValveCommand, "/boom/valve/command", QOS)
        self.applied: list[ValveCommand] = []
        self.diags: list[DiagnosticArray] = []
        self.io.create_subscription(ValveCommand, "/boom/valve/applied", self.applied.append, QOS)
        self.io.create_subscription(DiagnosticArray, "/diagnostics", self.diags.append, 10)
        self.enable = self.io.create_client(SetBool, "/valve_driver/enable")
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        self.executor.add_node(self.io)
        assert spin_until(self.executor, lambda: (
            self.cmd.get_subscription_count() >= 1
            and self.clock.get_subscription_count() >= 1
            and self.io.count_publishers("/boom/valve/applied") >= 1
        ))

    def command(self, t: Time, voltage_v: float, enabled: bool = True) -> ValveCommand:
        """Set the clock to ``t``, publish one command stamped ``t``, return what was applied."""
        ns = int(t.sec) * 1_000_000_000 + int(t.nanosec)
        self.clock.publish(Clock(clock=t))
        assert spin_until(self.executor, lambda: self._settled_at(ns))
        msg = ValveCommand(voltage_v=voltage_v, saturated=False, enabled=enabled)
        msg.header.stamp = t
        n = len(self.applied)
        self.cmd.publish(msg)
        assert spin_until(self.executor, lambda: len(self.applied) > n)
        return self.applied[-1]

    def _settled_at(self, ns: int) -> bool:
        """The driver's clock reads ns and none of its timers is due (a watchdog answer to a
        clock jump has gone out before the command)."""
        if self.node.get_clock().now().nanoseconds != ns:
            return False
        return all(until is None or until > 0
                   for until in (t.time_until_next_call() for t in self.node.timers))

    def set_enabled(self, on: bool) -> SetBool.Response:
        assert spin_until(self.executor, self.enable.service_is_ready)
        future = self.enable.call_async(SetBool.Request(data=on))
        assert spin_until(self.executor, future.done)
        return future.result()

    def close(self) -> None:
        self.executor.shutdown()
        self.io.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def harness(ctx: Context) -> Iterator[Harness]:
    h = Harness(ctx, cli_args=["--ros-args", "--params-file", str(CONFIG)])
    try:
        yield h
    finally:
        h.close()


# --- parameters ----------------------------------------------------------------------------------


def test_node_starts_with_the_real_config_file(ctx: Context) -> None:
    node = ValveDriverNode(context=ctx, cli_args=["--ros-args", "--params-file", str(CONFIG)])
    try:
        assert node.get_name() == "valve_driver"
        assert node.output.max_voltage_v == 10.0 and node.output.enabled
    finally:
        node.destroy_node()


@pytest.mark.parametrize(
    ("values", "words"),
    [
        ({"max_voltage_v": 20.0}, "valve_driver.max_voltage_v = 20.0: must be a finite number "
                                  "in (0, 10] [V]"),
        ({"max_voltage_v": 0}, "valve_driver.max_voltage_v = 0: must be"),
        ({"backend": "spi"}, "valve_driver.backend = 'spi': must be one of 'loopback', 'can'"),
        ({"deadline_s": 0.0005}, "valve_driver: deadline_s = 0.0005, watchdog_period_s = 0.0005: "
                                 "deadline_s must be greater than watchdog_period_s"),
        ({"soft_limit_m": 0.1}, "soft_limit_m must be less than end_stop_m"),
        ({"can_id": 4096}, "valve_driver.can_id = 4096: must be an integer in [0, 2047]"),
        ({"start_enabled": "yes"}, "valve_driver.start_enabled = 'yes': must be true or false"),
    ],
)
def test_invalid_params_file_refuses_to_construct(
    ctx: Context, tmp_path: Path, values: dict[str, Any], words: str
) -> None:
    with pytest.raises(ParameterError) as err:
        ValveDriverNode(context=ctx, cli_args=params_file(tmp_path, **values))
    assert str(err.value) == words or words in str(err.value)


def test_main_exits_2_with_one_line(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    assert main(["valve_driver", *params_file(tmp_path, max_voltage_v=20.0)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "valve_driver: invalid parameters: valve_driver.max_voltage_v = 20.0: must be a finite "
        "number in (0, 10] [V]"
    ]


SAFETY_PARAMS = {"max_voltage_v": 5.0, "deadline_s": 0.004, "monotonic_deadline_s": 1.0,
                 "manual_deadline_s": 0.5, "slew_rate_v_s": 100.0, "end_stop_m": 0.2,
                 "soft_limit_m": 0.01, "monitor_only": True, "backend": "can",
                 "operator_source": "none", "link_key_file": "/tmp/k", "start_enabled": False,
                 "use_sim_time": False}
"""Every valve_driver parameter that changes the valve's safety, and a valid other value."""


@pytest.mark.parametrize("name", sorted(SAFETY_PARAMS))
def test_safety_parameters_are_read_only_at_run_time(harness: Harness, name: str) -> None:
    node = harness.node
    before = node.get_parameter(name).value
    (result,) = node.set_parameters([Parameter(name, value=SAFETY_PARAMS[name])])
    assert not result.successful and "read-only" in result.reason
    assert node.get_parameter(name).value == before
    assert (node.output.max_voltage_v, node.logic.deadline_ns) == (10.0, 2_000_000)
    applied = harness.command(Time(sec=1), 7.0)  # the node still runs on what it started with
    assert (applied.voltage_v, applied.saturated, applied.enabled) == (7.0, False, True)


def test_a_limit_given_at_start_limits(ctx: Context) -> None:
    h = Harness(ctx, parameter_overrides=[Parameter("max_voltage_v", value=5)])  # int accepted
    try:
        assert h.node.get_parameter("max_voltage_v").value == 5.0
        applied = h.command(Time(sec=1), 7.0)
        assert (applied.voltage_v, applied.saturated) == (5.0, True)
    finally:
        h.close()


# --- end to end ----------------------------------------------------------------------------------


def test_commands_are_limited_and_stamps_preserved(harness: Harness) -> None:
    cases = [  # a non-finite command is not applied: 0 V, enabled false (the controller holds)
        (Time(sec=1, nanosec=500_000), 15.0, 10.0, True, True),
        (Time(sec=1, nanosec=1_000_000), -15.0, -10.0, True, True),
        (Time(sec=1, nanosec=1_500_000), 3.25, 3.25, False, True),
        (Time(sec=1, nanosec=2_000_000), math.nan, 0.0, False, False),
        (Time(sec=1, nanosec=2_500_000), math.inf, 0.0, False, False),
    ]
    for t, cmd, volts, sat, applied in cases:
        a = harness.command(t, cmd)
        assert a.header.stamp == t
        assert (a.voltage_v, a.saturated, a.enabled) == (volts, sat, applied)
    held = harness.command(Time(sec=2), 4.0, enabled=False)  # the command says: closed
    assert (held.voltage_v, held.enabled) == (0.0, False)


def test_disable_service_nulls_the_output(harness: Harness) -> None:
    assert harness.command(Time(sec=1), 6.0).voltage_v == 6.0
    response = harness.set_enabled(False)
    assert response.success and "disabled" in response.message
    # 0 V at once, with the last command's stamp
    assert spin_until(harness.executor, lambda: len(harness.applied) >= 2)
    nulled = harness.applied[1]
    assert (nulled.voltage_v, nulled.enabled, nulled.header.stamp) == (0.0, False, Time(sec=1))
    a = harness.command(Time(sec=1, nanosec=1_000_000), 6.0)
    assert (a.voltage_v, a.enabled, a.header.stamp) == (0.0, False, Time(sec=1, nanosec=1_000_000))
    assert harness.set_enabled(True).success
    assert harness.command(Time(sec=1, nanosec=1_500_000), 6.0).voltage_v == 6.0


def test_start_disabled_and_diagnostics(ctx: Context) -> None:
    # a deadline the test's commands, a second apart on the clock, cannot miss
    h = Harness(ctx, parameter_overrides=[Parameter("start_enabled", value=False),
                                          Parameter("diagnostics_every_commands", value=2),
                                          Parameter("deadline_s", value=1.0)])
    try:
        assert h.command(Time(sec=1), 6.0).voltage_v == 0.0
        # a mode change is reported at once: disabled (WARN)
        assert spin_until(h.executor, lambda: len(h.diags) >= 1)
        (status,) = h.diags[0].status
        assert status.level == b"\x01" and "mode disabled" in status.message
        assert h.diags[0].header.stamp == Time(sec=1)
        h.command(Time(sec=1, nanosec=200_000_000), math.nan)
        h.command(Time(sec=1, nanosec=400_000_000), 1.0)  # the second since the first report
        assert spin_until(h.executor, lambda: len(h.diags) >= 2)
        (status,) = h.diags[-1].status
        values = {kv.key: kv.value for kv in status.values}
        assert values == {"mode": "disabled", "lifecycle_state": "active", "enabled": "False",
                          "override": "False", "monitor_only": "False",
                          "watchdog_tripped": "False", "watchdog_trips": "0",
                          "watchdog_monotonic_trips": "0",
                          "soft_limit_blocks": "0", "commands": "3", "saturated": "0",
                          "non_finite": "0", "held_closed": "3", "authenticated": "False",
                          "refused_command": "0", "refused_manual": "0", "refused_state": "0"}
        assert status.level == b"\x01"
        assert h.diags[-1].header.stamp == Time(sec=1, nanosec=400_000_000)
    finally:
        h.close()


def test_non_finite_commands_are_an_error_on_diagnostics(ctx: Context) -> None:
    h = Harness(ctx, parameter_overrides=[Parameter("diagnostics_every_commands", value=2)])
    try:
        h.command(Time(sec=1), math.nan)
        assert spin_until(h.executor, lambda: len(h.diags) >= 1)
        (status,) = h.diags[-1].status
        assert status.level == b"\x02" and "mode fault" in status.message
        values = {kv.key: kv.value for kv in status.values}
        assert (values["non_finite"], values["mode"]) == ("1", "fault")
    finally:
        h.close()


def test_after_enable_off_and_on_the_slew_limit_ramps_from_zero_volts(ctx: Context) -> None:
    """The driver nulls the valve itself on ~/enable off; the next command after ~/enable on
    must ramp from that 0 V (ValveLogic.nulled), not from the voltage before the null."""
    h = Harness(ctx, parameter_overrides=[Parameter("slew_rate_v_s", value=1000.0),
                                          Parameter("deadline_s", value=1.0)])
    try:
        half_ms = 500_000
        out = [h.command(Time(sec=1, nanosec=k * half_ms), 5.0).voltage_v for k in range(4)]
        assert out == pytest.approx([0.0, 0.5, 1.0, 1.5])  # 0.5 V per 0.5 ms period
        assert h.set_enabled(False).success
        assert h.set_enabled(True).success
        after = h.command(Time(sec=1, nanosec=4 * half_ms), 5.0)
        assert after.enabled and after.voltage_v == pytest.approx(0.5)  # not 2.0
    finally:
        h.close()
