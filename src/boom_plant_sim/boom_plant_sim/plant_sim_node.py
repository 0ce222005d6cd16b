"""plant_sim: the simulated rig as a ROS 2 node.

It stands in for the valve driver's hardware and the real sensors. Publishes what the real
drivers will publish, with the same types: the two height sensors as ``sensor_msgs/Range``
and the cylinder position and chamber pressures as ``boom_msgs/CylinderState``; plus
``/clock`` (it is the time source), the ground truth ``/sim/truth`` and the platform motion.
It applies the voltage the valve driver reports on ``/boom/valve/applied``.

Modes:
- lockstep: period k is sampled and published; the plant advances to k+1 only when the applied
  command stamped t_k has arrived, or after ``lockstep_timeout_s`` of wall time, when the period
  counts as lost (reported on /diagnostics) and the valve is held at 0 V (a lost command never
  drives the valve). Deterministic: the same scenario and seed give the same trace.
- realtime: a wall-clock timer at the control period samples, publishes and advances with the
  latest applied command, as a plant would.

Injected faults (the scenario's ``faults``, docs/SCENARIOS.md) act in the rig's measurement
(stuck, spike, no_reading: +Inf on the wire) and here: a height sensor in a ``dropout`` and the
CylinderState during ``stop_state`` are not published at all.

All physics lives in boom_plant_sim.rig / plant; this file converts and times.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Range

from boom_model.array_ops import SCALAR_OPS
from boom_msgs.msg import CylinderState, PlantTruth, PlatformMotion, ValveCommand
from boom_plant_sim.height_sensors import HEIGHT_SENSOR_KINDS, HeightSensorKind
from boom_plant_sim.imu_model import ImuConfig, ImuSeries, scenario_imu
from boom_plant_sim.lockstep import FAIL, LOST, RESEND, LockstepWait, applied_voltage
from boom_plant_sim.plant_sim_params import SCHEMA
from boom_plant_sim.profiles import ZeroProfile
from boom_plant_sim.rig import SimulatedRig
from boom_plant_sim.rig_presets import nominal_rig, truth_params
from boom_plant_sim.run_stats import RunStats
from boom_plant_sim.scenario import load_scenario
from boom_plant_sim.scenario_files import find_scenario
from boom_plant_sim.sensor_models import SensorLayout
from boom_plant_sim.signals import input_signals
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.link_auth import sign_message, signed_again, verify_valve_command
from boom_ros_toolkit.ros_messages import time_of_ns
from boom_ros_toolkit.ros_params import (
    STOP_DEADLINE_S,
    ParameterError,
    declare_schema,
    init_ros,
    link_keys_or_destroy,
    noted_signals,
)
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS
from boom_ros_toolkit.ros_view import ViewedPublisher, flush_context_views, flush_views

__all__ = ["PlantSimNode", "imu_msg", "main", "stamp_of", "time_msg"]

_IMU = ImuConfig()
"""The simulated chassis IMU's figures (imu_model.scenario_imu's default)."""

RELIABLE = SUBSCRIBE_QOS
"""Subscriptions (and tests): boom_ros_toolkit.ros_qos."""


def time_msg(t_s: float) -> Time:
    """builtin_interfaces/Time from seconds (exact for multiples of 1 ns)."""
    return time_of_ns(round(t_s * 1e9))


def _range_msg(frame_id: str, kind: HeightSensorKind = HEIGHT_SENSOR_KINDS["laser"]) -> Range:
    """A height-sensor message with the constant fields of the simulated sensor kind."""
    r = Range()
    r.header.frame_id = frame_id
    r.radiation_type = Range.ULTRASOUND if kind.radiation == "ultrasound" else Range.INFRARED
    r.field_of_view = kind.field_of_view_rad
    r.min_range = kind.min_range_m
    r.max_range = kind.max_range_m
    return r


def _state_msg() -> CylinderState:
    """A cylinder-state message (the simulated sensors measure no velocity: NaN)."""
    s = CylinderState()
    s.header.frame_id = "boom_cylinder"
    s.velocity_m_s = math.nan
    return s


def imu_msg(series: ImuSeries, i: int, stamp: Time, config: ImuConfig = _IMU) -> Imu:
    """sensor_msgs/Imu of reading i: no orientation (covariance[0] = -1), diagonal noise."""
    msg = Imu()
    msg.header.stamp = stamp
    msg.header.frame_id = "chassis_imu"
    msg.orientation_covariance[0] = -1.0
    gx, gy, gz = (float(v) for v in series.gyro_rad_s[i])
    ax, ay, az = (float(v) for v in series.accel_m_s2[i])
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = gx, gy, gz
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = ax, ay, az
    g2, a2 = config.gyro_sigma_rad_s**2, config.accel_sigma_m_s2**2
    for j in (0, 4, 8):
        msg.angular_velocity_covariance[j] = g2
        msg.linear_acceleration_covariance[j] = a2
    return msg


def stamp_of(t: Time) -> int:
    """Nanoseconds of a stamp: the key by which messages of one period are paired."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


class PlantSimNode(Node):
    """Simulated rig node (see module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant_sim", **kwargs)
        self.values = declare_schema(self, SCHEMA, self._apply)
        # the simulated valve takes what the valve driver applied, and only that: with a key,
        # an applied message from anyone else is dropped (docs/SECURITY.md)
        keys = link_keys_or_destroy(self, SCHEMA, self.values)
        self._verify_applied = keys.verifier("valve_applied")
        # it stands in for the cylinder sensor's driver, which signs the cylinder state
        self._sign_state = keys.signer("cylinder_state")
        self.refused_applied = 0
        """Applied messages dropped by the link check."""
        v = self.values
        if not v["scenario"]:
            raise ParameterError("plant_sim", ["scenario = '': a scenario file is required"])
        overrides: dict[str, Any] = {}
        if v["duration_s"] > 0.0:
            overrides["duration_s"] = v["duration_s"]
            overrides["metrics"] = None
        if v["seed"] >= 0:
            overrides["seed"] = v["seed"]
        if v["control_period_s"] > 0.0:
            overrides["control_period_s"] = v["control_period_s"]
        self.scenario = load_scenario(find_scenario(v["scenario"]), overrides or None)
        for w in self.scenario.warnings:
            self.get_logger().warning(w)
        sc = self.scenario
        self.dt = sc.control_period_s
        self.signals = input_signals(sc)
        self.layout = SensorLayout(v["left_position_m"], v["right_position_m"])
        self.rig = SimulatedRig(
            SCALAR_OPS, self.signals, truth_params(sc.plant_scales, nominal_rig(sc.rig)),
            sc.sensors, [sc.seed], self.layout,
        )
        self.pub_clock = intra.create_publisher(self, Clock, "/clock", PUBLISH_QOS)
        self.pub_left = intra.create_publisher(self, Range, "/boom/height/left", PUBLISH_QOS)
        self.pub_right = intra.create_publisher(self, Range, "/boom/height/right", PUBLISH_QOS)
        self.pub_state = ViewedPublisher(self, CylinderState, "/boom/cylinder/state",
                                         PUBLISH_QOS, v["view_rate_hz"])
        self.pub_truth = ViewedPublisher(self, PlantTruth, "/sim/truth", PUBLISH_QOS,
                                         v["view_rate_hz"])
        self.pub_platform = ViewedPublisher(self, PlatformMotion, "/platform/motion",
                                            PUBLISH_QOS, v["view_rate_hz"], intra=False)
        plat = sc.platform
        sampled = {"pitch_rad": plat.pitch, "yaw_rad": plat.yaw, "surge_m": plat.surge,
                   "sway_m": plat.sway, "heave_m": plat.heave}  # roll: the rig's measurement
        self._moving_dofs = [(n, p) for n, p in sampled.items()
                             if not isinstance(p, ZeroProfile)]
        self._still_dofs = {n: 0.0 for n, p in sampled.items() if isinstance(p, ZeroProfile)}
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        self._kind = HEIGHT_SENSOR_KINDS[sc.sensors.height_sensor]
        # the chassis IMU, as an IMU driver publishes it (boom_plant_sim.imu_model)
        self._imu = scenario_imu(sc)
        self._imu_i = 0
        self.pub_imu = self.create_publisher(Imu, "/boom/chassis/imu", PUBLISH_QOS)
        intra.create_subscription(self, ValveCommand, "/boom/valve/applied", self._on_applied,
                                  RELIABLE)
        # the messages of the current period (the start-up handshake sends them again); new
        # ones every period: a message on the in-process bus is shared with its receivers
        # and must not change after it went out (boom_ros_toolkit.ros_intra)
        self._msgs: tuple[Clock, Range, Range, CylinderState] = (
            Clock(), _range_msg("boom_height_left", self._kind),
            _range_msg("boom_height_right", self._kind),
            _state_msg())
        self.u_hold = 0.0
        self.u_latest = 0.0
        self.received = 0
        self.finished = False
        self.failed = ""
        self.republished = 0
        self.stats = RunStats(self.dt)
        """The run's record and timing (run_stats.RunStats)."""
        self.valve_trace = self.stats.valve_v
        """Voltage applied in each period so far (the run's valve record, V)."""
        self._applied_ns = -1  # stamp of the latest command received (its sample's)
        self._loop_start: float | None = None
        self._wall_start = time.perf_counter()
        self._wait = LockstepWait(self._wall_start)
        self._current: Any = None
        self._stamp = Time()
        """Stamp of the current period's sample (the one whose command is awaited)."""
        self._stamp_ns = -1
        if v["mode"] == "lockstep":
            self._timeout_timer = self.create_timer(
                min(0.05, v["lockstep_timeout_s"] / 4.0), self._check_timeout
            )
            self._publish_sample()
        else:
            self._rt_timer = self.create_timer(self.dt, self._on_realtime_tick)

    def destroy_node(self) -> None:
        """Send the live view's pending batch (ros_view.flush_views), then destroy the node."""
        flush_views(self)
        super().destroy_node()

    def _apply(self, values: dict[str, Any]) -> None:
        self.values = values
        self.pub_state.set_view_rate(values["view_rate_hz"])
        self.pub_truth.set_view_rate(values["view_rate_hz"])
        self.pub_platform.set_view_rate(values["view_rate_hz"])

    # --- sampling and publishing
    def _publish_sample(self) -> None:
        m = self.rig.measure()
        self._current = m
        t = m.k * self.dt
        stamp = self._stamp = time_msg(t)
        self._stamp_ns = stamp_of(stamp)
        clock, left, right, state = self._msgs = (
            Clock(), _range_msg("boom_height_left", self._kind),
            _range_msg("boom_height_right", self._kind),
            _state_msg())
        clock.clock = stamp
        self.pub_clock.publish(clock)
        left.header.stamp = stamp
        left.range = m.height_left_m if m.left_ok else math.inf
        right.header.stamp = stamp
        right.range = m.height_right_m if m.right_ok else math.inf
        if m.left_sent:  # scenario faults: a dropout publishes nothing
            self.pub_left.publish(left)
        if m.right_sent:
            self.pub_right.publish(right)
        state.header.stamp = stamp
        state.position_m = m.stroke_meas_m
        state.pressure_a_pa = m.pressure_a_meas_pa
        state.pressure_b_pa = m.pressure_b_meas_pa
        state.load_pressure_pa = m.pressure_a_meas_pa - m.pressure_b_meas_pa
        sign_message(self._sign_state, state)
        if m.state_sent:  # stop_state: the cylinder state stops
            self.pub_state.publish(state)
        if m.k % self.values["platform_every"] == 0:
            self._publish_platform(m, t, stamp)
        imu = self._imu
        if self._imu_i < imu.step.size and imu.step[self._imu_i] == m.k:
            self.pub_imu.publish(imu_msg(imu, self._imu_i, stamp))
            self._imu_i += 1
        self._wait.sent(time.perf_counter())

    def _publish_platform(self, m: Any, t: float, stamp: Time) -> None:
        """Period k's platform motion, only when someone listens, as /sim/truth.

        Building it (five platform signals sampled) and the controller's status at 100 Hz
        cost the loop about 5 us a period together (docs/GRAPH.md); the view's copy gets the
        numbers without a message. A still DOF (ZeroProfile) is 0 without sampling it (the
        five would cost about 15 us a call in the graph).
        """
        full, view = self.pub_platform.wanted(self._stamp_ns)
        if not (full or view):
            return
        tt = np.array([t])
        dofs = dict(self._still_dofs, roll_rad=float(m.platform_roll_rad))
        for name, profile in self._moving_dofs:
            dofs[name] = float(profile.sample(tt)[0][0])
        if view:
            self.pub_platform.add_view(self._stamp_ns, dofs)
        if full:
            pm = PlatformMotion(**dofs)
            pm.header.stamp = stamp
            pm.header.frame_id = "platform"
            self.pub_platform.full.publish(pm)

    def _republish(self) -> None:
        """Send period k's sample again, unchanged (start-up handshake)."""
        clock, left, right, state = self._msgs
        self.pub_clock.publish(clock)
        m = self._current
        if m is None or m.left_sent:
            self.pub_left.publish(left)
        if m is None or m.right_sent:
            self.pub_right.publish(right)
        if m is None or m.state_sent:
            state = signed_again(self._sign_state, state)
            self._msgs = (clock, left, right, state)
            self.pub_state.publish(state)
        self.republished += 1
        self._wait.sent(time.perf_counter())

    def _finish_period(self, u_next: float) -> None:
        """Record period k's truth, integrate [t_k, t_k+1] with the held command, go on."""
        if self._loop_start is None:
            self._loop_start = time.perf_counter()
        m = self._current
        u_now = self.u_hold
        self._record(m, u_now)
        self.rig.advance(u_now)
        self.u_hold = u_next
        if self.rig.done:
            self._end()
            return
        if self.stats.periods % self.values["diagnostics_every_periods"] == 0:
            self._publish_status("running")
        if self.values["mode"] == "lockstep":
            self._publish_sample()

    def _record(self, m: Any, u_now: float) -> None:
        force = self.rig.params.area_m2 * m.load_pressure_pa
        self.stats.record(m.roll_to_target_rad, m.stroke_m, u_now, force)
        # /sim/truth only when someone listens (recorder, tests; the live view reads the
        # decimated /sim/truth/view): unmatched, the message would reach nobody, and building
        # and publishing it costs ~2 % of a period
        full = (m.k % self.values["truth_every"] == 0
                and self.pub_truth.get_subscription_count() > 0)
        if self.pub_truth.view_due(self._stamp_ns):  # the view's numbers: no message
            self.pub_truth.add_view(self._stamp_ns, {
                "roll_to_target_rad": m.roll_to_target_rad, "boom_roll_rad": m.boom_roll_rad,
                "target_roll_rad": m.target_roll_rad, "stroke_m": m.stroke_m,
                "load_force_n": force, "valve_voltage_v": u_now})
        if full:
            tr = PlantTruth()
            tr.header.stamp = self._stamp  # m is the current sample: its stamp
            tr.step = m.k
            tr.roll_to_target_rad = m.roll_to_target_rad
            tr.boom_roll_rad = m.boom_roll_rad
            tr.target_roll_rad = m.target_roll_rad
            tr.platform_roll_rad = m.platform_roll_rad
            tr.stroke_m = m.stroke_m
            tr.velocity_m_s = m.velocity_m_s
            tr.load_force_n = force
            tr.valve_voltage_v = u_now
            self.pub_truth.full.publish(tr)

    # --- lockstep
    def _on_applied(self, msg: ValveCommand) -> None:
        why = verify_valve_command(self._verify_applied, msg)
        if why is not None:
            self.refused_applied += 1
            if str(self.refused_applied).rstrip("0") == "1":  # the 1st, 10th, 100th, ...
                self.get_logger().error(
                    f"refused applied message #{self.refused_applied}: {why}")
            return
        self.received += 1
        u = applied_voltage(msg.voltage_v)
        self.u_latest = u
        self._applied_ns = stamp_of(msg.header.stamp)
        if self.values["mode"] != "lockstep" or self.finished or self._current is None:
            return
        if self._applied_ns != self._stamp_ns:
            return  # a late command for a period already declared lost
        self._finish_period(u)

    def _check_timeout(self) -> None:
        if self.finished or self._current is None:
            return
        v = self.values
        what = self._wait.check(time.perf_counter(), self.rig.k == 0, v["lockstep_timeout_s"],
                                v["startup_retry_s"], v["startup_timeout_s"])
        if what == RESEND:  # start-up: discovery may not be complete (lockstep.LockstepWait)
            self._republish()
        elif what == FAIL:
            self.failed = (f"no command for the first sample after "
                           f"{v['startup_timeout_s']} s: is the graph running?")
            self.get_logger().error(self.failed)
            self.finished = True
        elif what == LOST:
            self.stats.lost += 1
            self.get_logger().warning(
                f"command for t = {self._current.k * self.dt:.4f} s lost after "
                f"{self.values['lockstep_timeout_s']} s; valve held at 0 V ({self.lost} lost)"
            )
            self._publish_status(f"period at t = {self._current.k * self.dt:.4f} s lost")
            self._finish_period(0.0)

    # --- realtime
    def _on_realtime_tick(self) -> None:
        if self.finished:
            return
        now = time.perf_counter()
        # rcl's own schedule: this call was due one period before the next one; when the
        # timer was more than a period late rcl skips the periods it missed (missed deadlines)
        until_next = self._rt_timer.time_until_next_call()
        due = now + (until_next or 0) * 1e-9 - self.dt
        # answered: the chain's command for the last sample has come (none before the first)
        self.stats.tick(now, due, self._stamp_ns < 0 or self._applied_ns == self._stamp_ns)
        self._publish_sample()
        self._finish_period(self.u_latest)

    # --- end of run
    @property
    def lost(self) -> int:
        """Lockstep periods declared lost so far."""
        return self.stats.lost

    @property
    def late_commands(self) -> int:
        """Realtime mode: ticks at which no command for the previous sample had come.

        The plant held an older one for another period.
        """
        return self.stats.late_commands

    def metrics(self) -> dict[str, Any]:
        """Indices over the scenario's window and the run's timing (RunStats.metrics)."""
        now = time.perf_counter()
        window = self.scenario.metrics.resolve(self.stats.periods * self.dt)
        return {
            **self.stats.metrics(window, now - (self._loop_start or self._wall_start),
                                 now - self._wall_start),
            "mode": self.values["mode"], "scenario": self.scenario.name, "seed": self.scenario.seed,
        }

    def roll_trace(self) -> list[float]:
        """True roll to target of each period so far (rad)."""
        return list(self.stats.roll_to_target_rad)

    def _publish_status(self, what: str) -> None:
        """The run's status on /diagnostics: WARN once a lockstep period was lost."""
        status = DiagnosticStatus(
            level=DiagnosticStatus.OK if self.lost == 0 else DiagnosticStatus.WARN,
            name=f"plant_sim: {self.values['mode']}", hardware_id="simulated rig",
            message=f"{what}, {self.lost} lost periods",
            values=[KeyValue(key="lost_periods", value=str(self.lost)),
                    KeyValue(key="periods", value=str(self.stats.periods))],
        )
        diag = DiagnosticArray(status=[status])
        diag.header.stamp = time_msg(self.stats.periods * self.dt)
        self.pub_diag.publish(diag)

    def _end(self) -> None:
        self.finished = True
        # the run's last samples reach the live view now: the plant's, and those of the nodes
        # in this process, which get no more samples once the plant has stopped
        flush_context_views(self.context)
        self._publish_status("run finished")
        out = self.values["metrics_out"]
        if out:
            Path(out).parent.mkdir(parents=True, exist_ok=True)
            Path(out).write_text(json.dumps(self.metrics(), indent=2) + "\n")


def main(args: list[str] | None = None) -> int:
    """Console script of the plant_sim node.

    ``ros2 run boom_plant_sim plant_sim --ros-args --params-file config/plant_sim.yaml``
    runs until the scenario ends (exit 0), the start-up handshake fails (exit 1), or Ctrl-C.
    Signals as in `run_node`: SIGINT and SIGTERM are only noted, the first ends the spin at
    its next turn and the node shuts down in order, however many follow; the process ends at
    the latest STOP_DEADLINE_S after the first.
    """
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    with noted_signals(ignore_after_a_signal=True, end_within_s=STOP_DEADLINE_S) as signals:
        if not init_ros(args, signal_handler_options=SignalHandlerOptions.NO):
            return 2
        node: PlantSimNode | None = None
        try:
            try:
                node = PlantSimNode()
            except (ParameterError, ValueError) as exc:  # ScenarioError is a ValueError
                print(f"plant_sim: {exc}", file=sys.stderr)
                return 2
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor(context=node.context)
            executor.add_node(node)
            while rclpy.ok() and not node.finished and not signals:
                executor.spin_once(timeout_sec=0.1)
            if node.failed and not signals:
                print(f"plant_sim: {node.failed}", file=sys.stderr)
                return 1
            return 0
        except (KeyboardInterrupt, ExternalShutdownException):
            return 0
        finally:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
