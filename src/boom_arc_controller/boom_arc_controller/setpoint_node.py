"""setpoint: measured roll to target -> desired cylinder trajectory (position .. jerk).

Pairs ``/boom/roll`` (boom_msgs/RollEstimate) with ``/boom/cylinder/state`` of the same stamp
and publishes ``/boom/cylinder/setpoint`` (boom_msgs/CylinderSetpoint) with that stamp. What
is published each period (trajectory, cylinder at rest, holds, restarts, the stroke limit) is
decided by the ROS-free boom_arc_controller.setpoint_stage.SetpointGate, around the algorithm,
boom_arc_controller.setpoint.SetpointGenerator; the input checks are
boom_arc_controller.input_guards (docs/SAFETY_CONTROLLER.md). The offline simulator runs the
same gate (boom_sim.chain).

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
    PRIMARY,
    STATE,
    HoldState,
    RejectionCounters,
    guard_report,
)
from boom_arc_controller.setpoint import SetpointConfig
from boom_arc_controller.setpoint_params import SCHEMA
from boom_arc_controller.setpoint_stage import SetpointGate, SetpointOutput, SetpointStage
from boom_model.nominal_model import SuspensionModel
from boom_msgs.msg import CylinderSetpoint, CylinderState, RollEstimate, ValveCommand
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.link_auth import InputLinks, sign_message, signed_again
from boom_ros_toolkit.ros_clock import JumpWatchedClock, restart_if_due
from boom_ros_toolkit.ros_messages import time_of_ns
from boom_ros_toolkit.ros_params import (
    declare_schema,
    diagnostics_message,
    link_keys_or_destroy,
    run_node,
)
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS
from boom_ros_toolkit.ros_view import ViewedPublisher, flush_views
from boom_ros_toolkit.stamp_pairing import stamp_ns

__all__ = ["SetpointNode", "main"]

RELIABLE = SUBSCRIBE_QOS
"""Subscriptions (and tests): boom_ros_toolkit.ros_qos."""


def _setpoint_msg() -> CylinderSetpoint:
    m = CylinderSetpoint()
    m.header.frame_id = "boom_cylinder"
    return m


class SetpointNode(Node):
    """Thin wrapper around SetpointGate: its messages in, its answers out, its timer."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("setpoint", **kwargs)
        self.values = declare_schema(self, SCHEMA, self._apply)
        v = self.values
        keys = link_keys_or_destroy(self, SCHEMA, v)
        self._sign = keys.signer("cylinder_setpoint")
        self.links = InputLinks(keys, {"roll": "roll_estimate", "state": "cylinder_state"},
                                self.get_logger().error)
        """The roll and state inputs' link checks (their counts: ``links.counters``)."""
        self.gate = SetpointGate(v, SetpointStage(v["control_period_s"], *self._make(v)),
                                 self._emit, on_good_period=self._good_period)
        self.pub = ViewedPublisher(self, CylinderSetpoint, "/boom/cylinder/setpoint", PUBLISH_QOS,
                                   self.values["view_rate_hz"])
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        intra.create_subscription(self, RollEstimate, "/boom/roll",
                                  lambda m: self._on_input(PRIMARY, m), RELIABLE)
        intra.create_subscription(self, CylinderState, "/boom/cylinder/state",
                                  lambda m: self._on_input(STATE, m), RELIABLE)
        intra.create_subscription(self, ValveCommand, "/boom/valve/applied", self._on_applied,
                                  RELIABLE)
        self._out = _setpoint_msg()
        self._time = JumpWatchedClock(self, self._reset_after_jump)
        self.gate.start(self.get_clock().now().nanoseconds)
        self._period_ns = round(v["control_period_s"] * 1e9)
        self._timer = self.create_timer(self.gate.timer_period_s, self._on_timer)

    @property
    def stage(self) -> SetpointStage:
        """The trajectory stage (SetpointGate.stage)."""
        return self.gate.stage

    @property
    def hold(self) -> HoldState:
        """The node's hold state (SetpointGate.hold)."""
        return self.gate.hold

    @property
    def counters(self) -> RejectionCounters:
        """Rejected messages per input and kind (SetpointGate.counters)."""
        return self.gate.counters

    @property
    def time_jumps(self) -> int:
        """Backward clock jumps so far."""
        return self.gate.time_jumps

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

    def _apply(self, values: dict[str, Any]) -> None:
        """New parameters; the generator inherits the old filter state (no bump)."""
        self.gate.stage.reconfigure(*self._make(values))
        self.gate.values = values
        self.pub.set_view_rate(values["view_rate_hz"])
        self.values = values

    # --- time
    def _reset_after_jump(self, now_ns: int) -> None:
        self.gate.reset_after_jump(now_ns)
        self.get_logger().warning(
            f"clock jumped back to {now_ns * 1e-9:.6f} s: setpoint generator and pairing reset "
            f"(jump {self.gate.time_jumps})")
        self._diagnostics(self._out.header.stamp)

    def _good_period(self) -> None:
        restart_if_due(self._timer, self._period_ns)

    # --- inputs
    def _on_applied(self, msg: ValveCommand) -> None:
        self.gate.on_applied(stamp_ns(msg), bool(msg.enabled))

    def _on_input(self, slot: int, msg: Any) -> None:
        if self.links.accept("roll" if slot == PRIMARY else "state", msg):
            self.gate.on_input(slot, msg, self._time.now_ns())
        if self.gate.period_warning is not None:  # once: the counters go on
            self.get_logger().error(f"refused: {self.gate.period_warning}")
            self.gate.period_warning = None

    def _on_timer(self) -> None:
        self.gate.on_timer(self._time.now_ns())

    # --- outputs
    def _emit(self, sp: SetpointOutput, repeat: bool) -> None:
        """Publish the gate's answer (``repeat``: the cached message again)."""
        if repeat:
            self._out = signed_again(self._sign, self._out)
            self.pub.publish(self._out)
            return
        # a new message each period: one on the in-process bus is shared with its
        # receivers and must not change after it went out (boom_ros_toolkit.ros_intra)
        out = self._out = _setpoint_msg()
        out.header.stamp = time_of_ns(sp.stamp_ns)
        out.position_m = sp.position_m
        out.velocity_m_s = sp.velocity_m_s
        out.acceleration_m_s2 = sp.acceleration_m_s2
        out.jerk_m_s3 = sp.jerk_m_s3
        out.valid = sp.valid
        sign_message(self._sign, out)
        self.pub.publish(out)
        if sp.event == "hold":
            self.get_logger().warning(f"setpoint holds: {self.gate.hold.reason}")
            self._diagnostics(out.header.stamp)
        elif sp.event == "reengage":
            self.get_logger().info("inputs good again: setpoint re-engages from the cylinder")
            self._diagnostics(out.header.stamp)
        if self.gate.periods % self.values["diagnostics_every_periods"] == 0:
            self._diagnostics(out.header.stamp)

    def _diagnostics(self, stamp: Any) -> None:
        g = self.gate
        level, message, values = guard_report(g.hold, g.counters, g.time_jumps, {
            "periods": g.periods, "valve_driven": g.engaged,
            "pairing_dropped": g.pairer.dropped})
        self.links.report(values)
        self._pub_diag.publish(diagnostics_message(
            stamp, f"{self.get_name()}: input guard", "boom_roll_setpoint", level, message,
            values))


def main(args: list[str] | None = None) -> int:
    """Console script: ros2 run boom_arc_controller setpoint --ros-args --params-file ..."""
    return run_node(SetpointNode, args)


if __name__ == "__main__":
    sys.exit(main())
