"""setpoint: measured roll to target -> desired cylinder trajectory (position .. jerk).

Pairs ``/boom/roll`` (boom_msgs/RollEstimate) with ``/boom/cylinder/state`` of the same stamp
and publishes ``/boom/cylinder/setpoint`` (boom_msgs/CylinderSetpoint) with that stamp. What
is published each period (trajectory, cylinder at rest, restarts, the stroke limit) is decided
by the ROS-free boom_arc_controller.setpoint_stage.SetpointStage around the
algorithm, boom_arc_controller.setpoint.SetpointGenerator; the input checks are
boom_arc_controller.input_guards (docs/SAFETY_CONTROLLER.md).

Hold: the setpoint is published with ``valid = false`` (the controller then nulls the valve)
when the roll estimate says ``valid = false``, or a roll or state message is bad (non-finite,
out of bounds, wrong frame id, oversized), or one input is stale (no good message within
``roll_timeout_s`` / ``state_timeout_s`` of the node clock). Messages stamped too far in the
past or the future are rejected and counted without being paired. A timer on the node clock
(simulated time in lockstep) publishes the hold when nothing arrives at all.

Re-engage: while ``/boom/valve/applied`` says the valve is not driven (``enabled = false``:
the controller holds, or the driver is disabled, in override or monitor-only), the published
setpoint is the measured cylinder position at rest (the filter keeps running on good inputs);
when the valve is driven again a C³ blend (setpoint.ReengageBlend, ``reengage_time_s``) hands
over from the cylinder to the roll-derived trajectory. After inputs the filter could not use
(no valid roll, bad state) it restarts at rest at the roll target (SetpointGenerator.restart).

A backward jump of the clock (a replayed bag that loops) resets the generator and the pairing,
is logged once and counted. ``/diagnostics`` carries the rejection counters per input and kind.
"""

from __future__ import annotations

import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from boom_arc_controller.input_guards import (
    Checked,
    Freshness,
    HoldState,
    InputBounds,
    Rejection,
    RejectionCounters,
    admit,
    check_cylinder_state,
    check_frame,
    check_roll,
    guard_report,
)
from boom_arc_controller.setpoint import SetpointConfig
from boom_arc_controller.setpoint_stage import SetpointStage
from boom_model.nominal_model import SuspensionModel
from boom_msgs.msg import CylinderSetpoint, CylinderState, RollEstimate, ValveCommand
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.decimation import view_rate_param
from boom_ros_toolkit.ros_clock import JumpWatchedClock, restart_if_due
from boom_ros_toolkit.ros_params import declare_schema, diagnostics_message, run_node
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS
from boom_ros_toolkit.ros_view import ViewedPublisher, flush_views
from boom_ros_toolkit.schema import Param, Schema
from boom_ros_toolkit.stamp_pairing import StampPairer, stamp_ns

__all__ = ["SCHEMA", "SetpointNode", "main"]

_SM = SuspensionModel()
_SC = SetpointConfig()
_TIMEOUT = ("input timeout: 10 control periods; above the 1 ms worst timer lateness measured "
            "at 2 kHz (docs/GRAPH.md), 1/900 of the boom's 4.4 s period")
SCHEMA = Schema(
    node="setpoint",
    params=(
        Param("control_period_s", 0.0005, "control period the filter is discretised for "
              "(paper: 0.5 ms)", unit="s", min=1e-4, max=0.01, read_only=True),
        Param("filter_time_constant_s", _SC.filter_time_constant_s, "τ of the IMC filter "
              "Q(s) = (6τs+1)/(τs+1)^6", unit="s", min=1e-3, max=1.0),
        Param("stroke_limit_m", _SC.stroke_limit_m, "soft limit on |y_d|, inside the ±0.1 m "
              "end stops", unit="m", min=1e-3, max=0.1),
        Param("model.c0", _SM.c0, "suspension model numerator c0 (β in deg, l_d in m)",
              unit="deg/m", exclusive_min=True, min=0.0, max=1e4),
        Param("model.c1", _SM.c1, "numerator c1", unit="deg s/m", exclusive_min=True, min=0.0,
              max=1e4),
        Param("model.b0", _SM.b0, "denominator b0 = ω_n²", unit="1/s²", exclusive_min=True,
              min=0.0, max=1e3),
        Param("model.b1", _SM.b1, "denominator b1 = 2ζω_n", unit="1/s", exclusive_min=True,
              min=0.0, max=1e3),
        Param("roll_timeout_s", 0.005, f"hold when no good /boom/roll for this long ({_TIMEOUT})",
              unit="s", min=1e-3, max=1.0, read_only=True),
        Param("state_timeout_s", 0.005, "hold when no good /boom/cylinder/state for this long "
              "(same reasoning as roll_timeout_s)", unit="s", min=1e-3, max=1.0,
              read_only=True),
        Param("max_future_s", 0.005, "reject messages stamped further ahead of the node clock "
              "(the clock may lag a message by a few periods across processes)", unit="s",
              min=0.0, max=1.0),
        Param("roll_frame_id", "boom", "header.frame_id required on /boom/roll"),
        Param("state_frame_id", "boom_cylinder", "header.frame_id required on "
              "/boom/cylinder/state"),
        Param("reengage_time_s", 0.5, "hand-over from the cylinder to the roll-derived "
              "trajectory after a hold (C³ blend). 0.5 s: a 10 mm difference then needs at "
              "most 44 mm/s, a ninth of the valve's 0.41 m/s, so the ARC does not saturate",
              unit="s", min=1e-3, max=10.0),
        Param("diagnostics_every_periods", 2000, "publish /diagnostics every N periods (and at "
              "every hold or re-engage)", min=1, max=1_000_000_000),
        view_rate_param("the setpoint"),
    ),
)

RELIABLE = SUBSCRIBE_QOS
"""Subscriptions (and tests): boom_ros_toolkit.ros_qos."""
ROLL, STATE = 0, 1


def _setpoint_msg() -> CylinderSetpoint:
    m = CylinderSetpoint()
    m.header.frame_id = "boom_cylinder"
    return m


class SetpointNode(Node):
    """Thin wrapper around SetpointStage and the input guards."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("setpoint", **kwargs)
        self.values = declare_schema(self, SCHEMA, self._apply)
        v = self.values
        self.stage = SetpointStage(v["control_period_s"], *self._make(v))
        self.bounds = InputBounds()
        self.counters = RejectionCounters()
        self.hold = HoldState()
        self.time_jumps = 0
        self._fresh = (Freshness(v["roll_timeout_s"]), Freshness(v["state_timeout_s"]))
        self._engaged = True  # the valve drives the controller's commands (/boom/valve/applied)
        self._applied_ns = -1
        self._last_out_ns = -1
        self._periods = 0
        self.pub = ViewedPublisher(self, CylinderSetpoint, "/boom/cylinder/setpoint", PUBLISH_QOS,
                                   self.values["view_rate_hz"])
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        self.pairer = self._new_pairer()
        intra.create_subscription(self, RollEstimate, "/boom/roll",
                                  lambda m: self._on_input(ROLL, m), RELIABLE)
        intra.create_subscription(self, CylinderState, "/boom/cylinder/state",
                                  lambda m: self._on_input(STATE, m), RELIABLE)
        intra.create_subscription(self, ValveCommand, "/boom/valve/applied", self._on_applied,
                                  RELIABLE)
        self._out = _setpoint_msg()
        clock = self.get_clock()
        self._time = JumpWatchedClock(self, self._reset_after_jump)
        now = clock.now().nanoseconds
        for f in self._fresh:
            f.start(now)
        self._period_ns = round(v["control_period_s"] * 1e9)
        self._timer = self.create_timer(
            0.5 * min(v["roll_timeout_s"], v["state_timeout_s"]), self._on_timer)

    @staticmethod
    def _make(v: dict[str, Any]) -> tuple[SuspensionModel, SetpointConfig, float]:
        model = SuspensionModel(c0=v["model.c0"], c1=v["model.c1"], c2=0.0,
                                b0=v["model.b0"], b1=v["model.b1"])
        cfg = SetpointConfig(v["filter_time_constant_s"], v["stroke_limit_m"])
        return model, cfg, v["reengage_time_s"]

    def destroy_node(self) -> None:
        """Send the live view's pending batch (ros_view.flush_views), then destroy the node."""
        flush_views(self)
        super().destroy_node()

    def _new_pairer(self) -> StampPairer:
        return StampPairer(2, self._on_pair, lambda: self.pub.publish(self._out))

    def _apply(self, values: dict[str, Any]) -> None:
        """New parameters; the generator inherits the old filter state (no bump)."""
        self.stage.reconfigure(*self._make(values))
        self.pub.set_view_rate(values["view_rate_hz"])
        self.values = values

    # --- time
    def _now_ns(self) -> int:
        """The node clock; a backward jump since the last call resets the node first."""
        return self._time.now_ns()

    def _reset_after_jump(self, now_ns: int) -> None:
        self.time_jumps += 1
        self.stage.reset()
        self.pairer = self._new_pairer()
        self._last_out_ns = -1
        self._applied_ns = -1
        for f in self._fresh:
            f.reset(now_ns)
        self.get_logger().warning(
            f"clock jumped back to {now_ns * 1e-9:.6f} s: setpoint generator and pairing reset "
            f"(jump {self.time_jumps})")
        self.hold.hold("clock jumped back")
        self._diagnostics(self._out.header.stamp)

    # --- inputs
    def _on_applied(self, msg: ValveCommand) -> None:
        key = stamp_ns(msg)
        if key >= self._applied_ns:
            self._applied_ns = key
            self._engaged = bool(msg.enabled)

    def _check(self, slot: int, msg: Any) -> Rejection | None:
        b = self.bounds
        if slot == ROLL:
            return check_frame("roll", msg.header.frame_id, self.values["roll_frame_id"]) or \
                check_roll(msg.valid, msg.roll_rad, msg.roll_rate_rad_s,
                           (len(msg.heights_m), len(msg.sensor_positions_m),
                            len(msg.sensor_valid), len(msg.sensor_status)), b)
        return check_frame("state", msg.header.frame_id, self.values["state_frame_id"]) or \
            check_cylinder_state(msg.position_m, msg.pressure_a_pa, msg.pressure_b_pa,
                                 msg.load_pressure_pa, b)

    def _on_input(self, slot: int, msg: Any) -> None:
        what = ("roll", "state")[slot]
        now = self._now_ns()
        key = stamp_ns(msg)
        timeout = self.values[("roll_timeout_s", "state_timeout_s")[slot]]
        checked = admit(what, msg, key, now, timeout, self.values["max_future_s"],
                        lambda: self._check(slot, msg), self._fresh[slot], self.counters)
        if checked is None:
            return
        problem = checked.problem
        self.pairer.put(slot, checked)
        if problem is None and slot == STATE:
            self.stage.stroke_measured(msg.position_m)
        if key > self._last_out_ns and self._fresh[1 - slot].stale(now):
            ran = False
            if slot == ROLL:
                ran = self.stage.roll_without_state(msg.roll_rad if problem is None else None)
            self._publish_hold(msg.header.stamp, key, f"{('roll', 'state')[1 - slot]} stale",
                               filter_ran=ran)

    def _on_timer(self) -> None:
        now = self._now_ns()
        if now <= self._last_out_ns:
            return
        for slot, what in ((STATE, "state"), (ROLL, "roll")):  # the root cause first
            if self._fresh[slot].stale(now):
                if slot == STATE:
                    self.stage.without_state()
                stamp = self.get_clock().now().to_msg()
                self._publish_hold(stamp, now, f"{what} stale")
                return

    # --- outputs
    def _on_pair(self, roll_c: Checked, state_c: Checked) -> None:
        key = stamp_ns(roll_c)
        if key < self._last_out_ns:
            return
        if key == self._last_out_ns:  # already answered (a hold): send it again
            self.pub.publish(self._out)
            return
        roll, state = roll_c.msg, state_c.msg
        y = state.position_m
        if state_c.problem is not None:
            self.stage.without_state()
            self._publish_hold(roll.header.stamp, key, str(state_c.problem))
            return
        if roll_c.problem is not None:
            self.stage.without_roll(y)  # d̂ stays right for the restart
            self._publish_hold(roll.header.stamp, key, str(roll_c.problem), position_m=y)
            return
        sp = self.stage.step(roll.roll_rad, y, self._engaged and not self.hold.holding)
        # a new message each period: one on the in-process bus is shared with its
        # receivers and must not change after it went out (boom_ros_toolkit.ros_intra)
        out = self._out = _setpoint_msg()
        out.header.stamp = roll.header.stamp
        out.position_m = sp.position_m
        out.velocity_m_s = sp.velocity_m_s
        out.acceleration_m_s2 = sp.acceleration_m_s2
        out.jerk_m_s3 = sp.jerk_m_s3
        out.valid = True
        self.pub.publish(out)
        self._last_out_ns = key
        restart_if_due(self._timer, self._period_ns)  # a good period
        if self.hold.run():
            self.get_logger().info("inputs good again: setpoint re-engages from the cylinder")
            self._diagnostics(out.header.stamp)
        self._count_period(out.header.stamp)

    def _publish_hold(self, stamp: Any, key: int, reason: str,
                      position_m: float | None = None, filter_ran: bool = False) -> None:
        self.stage.held(filter_ran)  # restart the filter at the next good pair unless it ran
        held = self._out.position_m
        out = self._out = _setpoint_msg()  # new each time, as in _on_pair
        out.header.stamp = stamp
        out.position_m = held if position_m is None else float(position_m)
        out.velocity_m_s = out.acceleration_m_s2 = out.jerk_m_s3 = 0.0
        out.valid = False
        self.pub.publish(out)
        self._last_out_ns = key
        if self.hold.hold(reason):
            self.get_logger().warning(f"setpoint holds: {reason}")
            self._diagnostics(stamp)
        else:
            self.hold.reason = reason
        self._count_period(stamp)

    def _count_period(self, stamp: Any) -> None:
        self._periods += 1
        if self._periods % self.values["diagnostics_every_periods"] == 0:
            self._diagnostics(stamp)

    def _diagnostics(self, stamp: Any) -> None:
        level, message, values = guard_report(self.hold, self.counters, self.time_jumps, {
            "periods": self._periods, "valve_driven": self._engaged,
            "pairing_dropped": self.pairer.dropped})
        self._pub_diag.publish(diagnostics_message(
            stamp, f"{self.get_name()}: input guard", "boom_roll_setpoint", level, message,
            values))


def main(args: list[str] | None = None) -> int:
    """Console script: ros2 run boom_arc_controller setpoint --ros-args --params-file ..."""
    return run_node(SetpointNode, args)


if __name__ == "__main__":
    sys.exit(main())
