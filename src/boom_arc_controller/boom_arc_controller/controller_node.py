"""controller: cylinder servo (ARC | PI | passive), switchable at run time without a bump.

Pairs ``/boom/cylinder/setpoint`` with ``/boom/cylinder/state`` of the same stamp and publishes
``/boom/valve/command`` (boom_msgs/ValveCommand, same stamp) and, every ``status_every``
periods, ``/boom/controller/status``. The control law is boom_arc_controller.controllers behind
boom_arc_controller.bumpless_switch.BumplessSwitch (bumpless switching and re-tuning); what is
commanded each period (the law, a hold, monitor, a re-engage) is decided by the ROS-free
boom_arc_controller.controller_stage.ControllerStage.
Service ``~/reset`` (std_srvs/Trigger) restarts the active law (θ̂, integrator) bumplessly.

Hold (docs/SAFETY_CONTROLLER.md): the command is 0 V with ``enabled = false`` and
``/boom/controller/status`` says ``holding`` with the reason when the setpoint of the period is
invalid (``valid = false``, non-finite, out of bounds, wrong frame id) or the state is bad, or
one input is stale (no good message within ``setpoint_timeout_s`` / ``state_timeout_s`` of the
node clock; a timer on the node clock answers when nothing arrives). Messages stamped too far
in the past or future are rejected and counted. θ̂ and the integrator do not move in a hold.

``/boom/valve/applied`` with ``enabled = false`` for a command sent with ``enabled = true``
(driver disabled, watchdog, override, monitor-only, stroke soft limit) also holds the law:
the commands are then 0 V with ``enabled = true`` (so the driver can apply again at any
period without a bump) and the status shows what the law would command (``control_v``). When
the valve is driven again the law re-engages from 0 V (BumplessSwitch.reengage). A backward jump
of the clock restarts θ̂, the integrator and the observer, is logged and counted.
``/diagnostics`` carries the rejection counters per input and kind.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterEvent
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import qos_profile_parameter_events
from std_srvs.srv import Trigger

from boom_arc_controller.bumpless_switch import BumplessSwitch
from boom_arc_controller.controller_params import SCHEMA, law_config
from boom_arc_controller.controller_stage import (
    VALVE_NOT_APPLIED,
    Command,
    ControllerGate,
    ControllerStage,
)
from boom_arc_controller.input_guards import (
    PRIMARY,
    STATE,
    HoldState,
    RejectionCounters,
    guard_report,
)
from boom_msgs.msg import ControllerStatus, CylinderSetpoint, CylinderState, ValveCommand
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.link_auth import InputLinks, sign_valve_command, signed_again
from boom_ros_toolkit.ros_clock import JumpWatchedClock, restart_if_due
from boom_ros_toolkit.ros_messages import time_of_ns, valve_command_msg
from boom_ros_toolkit.ros_params import (
    ParameterError,
    declare_schema,
    diagnostics_message,
    link_keys_or_destroy,
    run_node,
)
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS
from boom_ros_toolkit.ros_view import ViewedPublisher, flush_views
from boom_ros_toolkit.stamp_pairing import stamp_ns, time_ns

__all__ = ["ControllerNode", "main"]


def _differs(new: Any, old: Any) -> bool:
    if isinstance(old, tuple):
        return tuple(float(x) for x in new) != old
    return bool(new != old)


RELIABLE = SUBSCRIBE_QOS
"""Subscriptions (and tests): boom_ros_toolkit.ros_qos."""
FOLLOWED = frozenset(p.name for p in SCHEMA.params if not p.read_only)
"""What follow_node copies: every parameter that may change at run time."""
_MODES = {"active": ControllerStatus.MODE_ACTIVE, "hold": ControllerStatus.MODE_HOLD,
          "monitor": ControllerStatus.MODE_MONITOR}
_NO_THETA = (math.nan,) * 4
"""θ̂ on the view's copy of a controller without one (PI, passive): NaN, shown as a gap."""


class ControllerNode(Node):
    """Thin wrapper around ControllerGate: its messages in, its commands out, its timer."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        self.values = declare_schema(self, SCHEMA, self._apply)
        v = self.values
        keys = link_keys_or_destroy(self, SCHEMA, v)
        self._sign = keys.signer("valve_command")
        self.links = InputLinks(keys, {"setpoint": "cylinder_setpoint",
                                       "state": "cylinder_state"}, self.get_logger().error)
        """The setpoint and state inputs' link checks (their counts: ``links.counters``)."""
        self.gate = ControllerGate(v, ControllerStage(law_config(v), v["control_period_s"]),
                                   self._emit, on_good_period=self._good_period)
        self.pub_cmd = intra.create_publisher(self, ValveCommand, "/boom/valve/command",
                                              PUBLISH_QOS)
        self.pub_status = ViewedPublisher(self, ControllerStatus, "/boom/controller/status",
                                          PUBLISH_QOS, v["view_rate_hz"], intra=False)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        intra.create_subscription(self, CylinderSetpoint, "/boom/cylinder/setpoint",
                                  lambda m: self._on_input(PRIMARY, m), RELIABLE)
        intra.create_subscription(self, CylinderState, "/boom/cylinder/state",
                                  lambda m: self._on_input(STATE, m), RELIABLE)
        intra.create_subscription(self, ValveCommand, "/boom/valve/applied", self._on_applied,
                                  RELIABLE)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.followed = 0
        """Parameter values copied from follow_node."""
        self.follow_refused = 0
        """follow_node changes this node's schema refused (the two controllers then differ)."""
        if v["follow_node"] == self.get_fully_qualified_name():
            self.destroy_node()
            raise ParameterError("controller", [
                f"follow_node = {v['follow_node']!r}: this node itself; name another controller"])
        if v["follow_node"]:
            self.create_subscription(ParameterEvent, "/parameter_events", self._on_followed,
                                     qos_profile_parameter_events)
        self._cmd = valve_command_msg(enabled=True)
        self._time = JumpWatchedClock(self, self._reset_after_jump)
        self.gate.start(self.get_clock().now().nanoseconds)
        self._period_ns = round(v["control_period_s"] * 1e9)
        self._timer = self.create_timer(self.gate.timer_period_s, self._on_timer)

    @property
    def stage(self) -> ControllerStage:
        """The law behind the hold, monitor and re-engage rules (ControllerGate.stage)."""
        return self.gate.stage

    @property
    def law(self) -> BumplessSwitch:
        """The active law and its bumpless switching (ControllerStage.law)."""
        return self.gate.stage.law

    @property
    def hold(self) -> HoldState:
        """The hold state (ControllerStage.hold)."""
        return self.gate.stage.hold

    @property
    def counters(self) -> RejectionCounters:
        """Rejected messages per input and kind (ControllerGate.counters)."""
        return self.gate.counters

    @property
    def time_jumps(self) -> int:
        """Backward clock jumps so far."""
        return self.gate.time_jumps

    def destroy_node(self) -> None:
        """Send the live view's pending batch (ros_view.flush_views), then destroy the node."""
        flush_views(self)
        super().destroy_node()

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Any:
        """~/reset: restart the control law (θ̂ to nominal, integrator), bumplessly."""
        del request
        self.law.reset()
        response.success = True
        response.message = f"{self.values['controller']}: restarts at the next period"
        return response

    def _apply(self, values: dict[str, Any]) -> None:
        self.gate.stage.reconfigure(law_config(values))
        self.gate.values = values
        self.pub_status.set_view_rate(values["view_rate_hz"])
        self.values = values

    def _on_followed(self, event: ParameterEvent) -> None:
        """follow_node changed parameters: set the same ones here (validated as any set)."""
        if event.node != self.values["follow_node"]:
            return
        # changed only: the new_parameters of a (re)starting primary are its file's values,
        # which must not undo what was tuned on a standby that is driving the valve
        params = [Parameter(p.name, value=parameter_value_to_python(p.value))
                  for p in event.changed_parameters if p.name in FOLLOWED]
        params = [p for p in params if _differs(p.value, self.values[p.name])]
        if not params:
            return
        # one event is one set on the primary: applied together, as there (the cross-checks,
        # e.g. theta_min < theta_max, hold for the whole set, not for each value alone)
        result = self.set_parameters_atomically(params)
        what = ", ".join(f"{p.name} = {p.value!r}" for p in params)
        if result.successful:
            self.followed += len(params)
            self.get_logger().info(f"follow_node {event.node}: copied {what}")
        else:
            self.follow_refused += 1
            self.get_logger().warning(
                f"follow_node {event.node}: {what} not copied: {result.reason}")

    # --- time
    def _reset_after_jump(self, now_ns: int) -> None:
        self.gate.reset_after_jump(now_ns)
        self.get_logger().warning(
            f"clock jumped back to {now_ns * 1e-9:.6f} s: θ̂, integrator and observer reset "
            f"(jump {self.gate.time_jumps})")
        self._diagnostics(self._cmd.header.stamp)

    def _good_period(self) -> None:
        restart_if_due(self._timer, self._period_ns)

    # --- inputs
    def _on_applied(self, msg: ValveCommand) -> None:
        if self.gate.on_applied(stamp_ns(msg), bool(msg.enabled)):
            self.get_logger().warning(f"controller holds: {VALVE_NOT_APPLIED}")

    def _on_input(self, slot: int, msg: Any) -> None:
        if self.links.accept("setpoint" if slot == PRIMARY else "state", msg):
            self.gate.on_input(slot, msg, self._time.now_ns())
        if self.gate.period_warning is not None:  # once: the counters go on
            self.get_logger().error(f"refused: {self.gate.period_warning}")
            self.gate.period_warning = None

    def _on_timer(self) -> None:
        self.gate.on_timer(self._time.now_ns())

    # --- outputs
    def _emit(self, stamp_ns: int, command: Command, repeat: bool) -> None:
        """Publish the gate's command (``repeat``: the cached message again)."""
        if repeat:  # under a new sequence: the valve refuses a sequence it has seen
            self._cmd = signed_again(self._sign, self._cmd)
            self.pub_cmd.publish(self._cmd)
            return
        if command.entered_hold:
            self.get_logger().warning(f"controller holds: {self.hold.reason}")
        elif command.reengaged:
            self.get_logger().info("controller re-engages from 0 V")
        cmd = self._cmd = valve_command_msg()  # new each period (valve_command_msg)
        stamp = cmd.header.stamp = time_of_ns(stamp_ns)
        cmd.voltage_v = float(command.voltage_v)
        cmd.saturated = command.saturated
        cmd.enabled = command.enabled
        sign_valve_command(self._sign, cmd)
        self.pub_cmd.publish(cmd)
        count = self.gate.periods
        transition = command.entered_hold or command.reengaged
        if transition or count % self.values["status_every"] == 0:
            self._status(stamp, force_view=transition)
        if transition or count % self.values["diagnostics_every_periods"] == 0:
            self._diagnostics(stamp)

    def _status(self, stamp: Any, force_view: bool = False) -> None:
        """Publish the status; ``force_view``: a hold or re-engage, also on the view's copy.

        Built only when someone listens: with the plant's platform motion, which does the
        same, about 5 us a period saved when nobody does (lockstep A/B, docs/GRAPH.md). The
        view's copy gets θ̂ only (boom_ros_toolkit.decimation.VIEW_FIELDS), without a message.
        """
        ns = time_ns(stamp)
        full, view = self.pub_status.wanted(ns, force_view)
        if not (full or view):
            return
        if view:  # θ̂ of the active controller (none: PI, passive), without its status dict
            theta = getattr(self.law.controller, "theta_hat", ())
            self.pub_status.add_view(ns, [float(x) for x in theta] if len(theta) == 4
                                     else _NO_THETA, force_view)
        if not full:
            return
        st = self.law.status()
        h = self.hold
        msg = ControllerStatus()
        msg.header.stamp = stamp
        msg.controller = st["controller"]
        msg.mode = _MODES[self.stage.mode]
        msg.z1_m = float(st.get("z1_m", 0.0))
        msg.z2_m_s = float(st.get("z2_m_s", 0.0))
        msg.z3 = float(st.get("z3_m_s2", 0.0))
        msg.theta_hat = [float(x) for x in st.get("theta_hat", [])]
        msg.control_v = float(self.stage.shadow_v)
        msg.holding = h.holding
        msg.hold_reason = h.reason
        self.pub_status.full.publish(msg)

    def _diagnostics(self, stamp: Any) -> None:
        g = self.gate
        level, message, values = guard_report(g.hold, g.counters, g.time_jumps, {
            "periods": g.periods, "valve_not_applied": g.stage.valve_not_applied,
            "pairing_dropped": g.pairer.dropped})
        self.links.report(values)
        self._pub_diag.publish(diagnostics_message(
            stamp, f"{self.get_name()}: input guard", "boom_roll_controller", level, message,
            values))


def main(args: list[str] | None = None) -> int:
    """Console script: ros2 run boom_arc_controller controller --ros-args --params-file ..."""
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
