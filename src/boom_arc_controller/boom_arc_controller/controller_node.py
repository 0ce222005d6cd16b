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
import re
import sys
from collections.abc import Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterEvent
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import qos_profile_parameter_events
from std_srvs.srv import Trigger

from boom_arc_controller.bumpless_switch import LawConfig
from boom_arc_controller.controller_stage import VALVE_NOT_APPLIED, Command, ControllerStage
from boom_arc_controller.controllers import CONTROLLER_NAMES, ArcConfig, PiConfig, VelocityObserver
from boom_arc_controller.input_guards import (
    Checked,
    Freshness,
    InputBounds,
    Rejection,
    RejectionCounters,
    admit,
    check_cylinder_state,
    check_frame,
    check_setpoint,
    guard_report,
)
from boom_arc_controller.setpoint import SetpointSample
from boom_msgs.msg import ControllerStatus, CylinderSetpoint, CylinderState, ValveCommand
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.decimation import view_rate_param
from boom_ros_toolkit.ros_clock import JumpWatchedClock, restart_if_due
from boom_ros_toolkit.ros_messages import valve_command_msg
from boom_ros_toolkit.ros_params import (
    ParameterError,
    declare_schema,
    diagnostics_message,
    run_node,
)
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS
from boom_ros_toolkit.ros_view import ViewedPublisher, flush_views
from boom_ros_toolkit.schema import Param, Schema
from boom_ros_toolkit.stamp_pairing import StampPairer, stamp_ns, time_ns

__all__ = ["SCHEMA", "ControllerNode", "law_config", "main"]

_A = ArcConfig()
_THETA_UNITS = "1/s, m/s², m/s², m³/(s·Pa)"  # of B/m, A_f/m, d_n, C_t (docs/ARC.md)
_P = PiConfig()
_O = VelocityObserver()


def _theta_order(v: Mapping[str, Any]) -> str | None:
    lo, hi = v["arc.theta_min"], v["arc.theta_max"]
    bad = [i for i, (a, b) in enumerate(zip(lo, hi, strict=True)) if a >= b]
    return None if not bad else (
        f"arc.theta_min must be below arc.theta_max elementwise (index {bad[0]}: "
        f"{lo[bad[0]]!r} >= {hi[bad[0]]!r})"
    )


_NODE_NAME = re.compile(r"(/[A-Za-z_][A-Za-z0-9_]*)+")


def _follow_node_name(v: Mapping[str, Any]) -> str | None:
    name = v["follow_node"]
    return None if name == "" or _NODE_NAME.fullmatch(name) else (
        f"follow_node = {name!r}: must be '' (none) or a fully qualified node name such as "
        "'/controller'")


SCHEMA = Schema(
    node="controller",
    params=(
        Param("controller", "arc", "active control law", choices=CONTROLLER_NAMES),
        Param("control_period_s", 0.0005, "control period (paper: 0.5 ms)", unit="s",
              min=1e-4, max=0.01, read_only=True),
        Param("max_voltage_v", 10.0, "valve command limit", unit="V", exclusive_min=True,
              min=0.0, max=10.0),
        Param("bump_time_constant_s", 0.05, "decay of the hand-over offset after a switch or "
              "a gain change", unit="s", exclusive_min=True, min=0.0, max=10.0),
        Param("status_every", 20, "publish /boom/controller/status every N periods", min=1,
              max=100000),
        view_rate_param("/boom/controller/status"),
        Param("pi.kp_v_m", _P.kp_v_m, "PI proportional gain (paper: 1500)", unit="V/m", min=0.0,
              max=1e6),
        Param("pi.ki_v_m_s", _P.ki_v_m_s, "PI integral gain (paper: 500)", unit="V/(m s)",
              min=0.0, max=1e7),
        Param("arc.k1", _A.k1, "ARC position-error gain", unit="1/s", exclusive_min=True,
              min=0.0, max=1e4),
        Param("arc.k2s1", _A.k2s1, "ARC velocity-error proportional gain", unit="1/s",
              exclusive_min=True, min=0.0, max=1e4),
        Param("arc.k2s2", _A.k2s2, "ARC velocity-error robust gain", unit="1/s", min=0.0, max=1e4),
        Param("arc.k3s1", _A.k3s1, "ARC pressure-error proportional gain", unit="1/s",
              exclusive_min=True, min=0.0, max=1e4),
        Param("arc.k3s2", _A.k3s2, "ARC pressure-error robust gain", unit="1/s", min=0.0, max=1e4),
        Param("arc.gamma", _A.gamma, "adaptation rates Γ for θ = [B/m, A_f/m, d_n, C_t] "
              "(dθ̂_i/dt = Γ_i τ_i, τ the adaptation function, docs/ARC.md)",
              unit="θ_i/(s·τ_i)", min=0.0, max=1e9, length=4),
        Param("arc.theta_min", _A.theta_min, "projection lower bounds of θ = [B/m, A_f/m, "
              "d_n, C_t]", unit=_THETA_UNITS, min=-1e9, max=1e9, length=4),
        Param("arc.theta_max", _A.theta_max, "projection upper bounds of θ = [B/m, A_f/m, "
              "d_n, C_t]", unit=_THETA_UNITS, min=-1e9, max=1e9, length=4),
        Param("observer.bandwidth_hz", _O.bandwidth_hz, "velocity observer bandwidth",
              unit="Hz", exclusive_min=True, min=0.0, max=500.0),
        Param("setpoint_timeout_s", 0.005, "hold when no good /boom/cylinder/setpoint for this "
              "long (10 control periods: above the 1 ms worst timer lateness measured at 2 kHz, "
              "docs/GRAPH.md; 1/900 of the boom's 4.4 s period)", unit="s", min=1e-3, max=1.0,
              read_only=True),
        Param("state_timeout_s", 0.005, "hold when no good /boom/cylinder/state for this long "
              "(same reasoning as setpoint_timeout_s)", unit="s", min=1e-3, max=1.0,
              read_only=True),
        Param("max_future_s", 0.005, "reject messages stamped further ahead of the node clock "
              "(the clock may lag a message by a few periods across processes)", unit="s",
              min=0.0, max=1.0),
        Param("setpoint_frame_id", "boom_cylinder", "header.frame_id required on "
              "/boom/cylinder/setpoint"),
        Param("state_frame_id", "boom_cylinder", "header.frame_id required on "
              "/boom/cylinder/state"),
        Param("diagnostics_every_periods", 2000, "publish /diagnostics every N periods (and at "
              "every hold or re-engage)", min=1, max=1_000_000_000),
        Param("follow_node", "", "fully qualified name of a controller node (e.g. /controller) "
              "whose run-time parameter changes this node copies from /parameter_events (the "
              "hot standby follows the primary's law and gains, docs/SAFETY.md); '' = none",
              read_only=True),
    ),
    cross_checks=(_theta_order, _follow_node_name),
)

def _differs(new: Any, old: Any) -> bool:
    if isinstance(old, tuple):
        return tuple(float(x) for x in new) != old
    return bool(new != old)


RELIABLE = SUBSCRIBE_QOS
"""Subscriptions (and tests): boom_ros_toolkit.ros_qos."""
FOLLOWED = frozenset(p.name for p in SCHEMA.params if not p.read_only)
"""What follow_node copies: every parameter that may change at run time."""
SETPOINT, STATE = 0, 1
_MODES = {"active": ControllerStatus.MODE_ACTIVE, "hold": ControllerStatus.MODE_HOLD,
          "monitor": ControllerStatus.MODE_MONITOR}
_NO_THETA = (math.nan,) * 4
"""θ̂ on the view's copy of a controller without one (PI, passive): NaN, shown as a gap."""


def law_config(v: dict[str, Any]) -> LawConfig:
    """The pure configuration a parameter set stands for."""
    hyd = _A.hydraulics.__class__(max_voltage_v=v["max_voltage_v"])
    arc = ArcConfig(
        k1=v["arc.k1"], k2s1=v["arc.k2s1"], k2s2=v["arc.k2s2"], k3s1=v["arc.k3s1"],
        k3s2=v["arc.k3s2"], gamma=tuple(v["arc.gamma"]), theta_min=tuple(v["arc.theta_min"]),
        theta_max=tuple(v["arc.theta_max"]), hydraulics=hyd,
    )
    pi = PiConfig(v["pi.kp_v_m"], v["pi.ki_v_m_s"], v["max_voltage_v"])
    return LawConfig(
        controller=v["controller"], arc=arc, pi=pi,
        observer=VelocityObserver(bandwidth_hz=v["observer.bandwidth_hz"]),
        bump_time_constant_s=v["bump_time_constant_s"],
    )


class ControllerNode(Node):
    """Thin wrapper around ControllerStage and the input guards."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        self.values = declare_schema(self, SCHEMA, self._apply)
        v = self.values
        self.stage = ControllerStage(law_config(v), v["control_period_s"])
        # the stage's own objects under the names the node has always had (tests read them);
        # the stage never replaces them
        self.law = self.stage.law
        self.hold = self.stage.hold
        self.bounds = InputBounds()
        self.counters = RejectionCounters()
        self.time_jumps = 0
        self._fresh = (Freshness(v["setpoint_timeout_s"]), Freshness(v["state_timeout_s"]))
        self._last_out_ns = -1
        self._count = 0
        self.pub_cmd = intra.create_publisher(self, ValveCommand, "/boom/valve/command",
                                              PUBLISH_QOS)
        self.pub_status = ViewedPublisher(self, ControllerStatus, "/boom/controller/status",
                                          PUBLISH_QOS, v["view_rate_hz"], intra=False)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        self.pairer = self._new_pairer()
        intra.create_subscription(self, CylinderSetpoint, "/boom/cylinder/setpoint",
                                  lambda m: self._on_input(SETPOINT, m), RELIABLE)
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
        clock = self.get_clock()
        self._time = JumpWatchedClock(self, self._reset_after_jump)
        now = clock.now().nanoseconds
        for f in self._fresh:
            f.start(now)
        self._period_ns = round(v["control_period_s"] * 1e9)
        self._timer = self.create_timer(
            0.5 * min(v["setpoint_timeout_s"], v["state_timeout_s"]), self._on_timer)

    def _new_pairer(self) -> StampPairer:
        return StampPairer(2, self._on_pair, lambda: self.pub_cmd.publish(self._cmd))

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
        self.stage.reconfigure(law_config(values))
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
    def _now_ns(self) -> int:
        """The node clock; a backward jump since the last call resets the node first."""
        return self._time.now_ns()

    def _reset_after_jump(self, now_ns: int) -> None:
        self.time_jumps += 1
        self.stage.reset_after_time_jump()
        self.pairer = self._new_pairer()
        self._last_out_ns = -1
        for f in self._fresh:
            f.reset(now_ns)
        self.get_logger().warning(
            f"clock jumped back to {now_ns * 1e-9:.6f} s: θ̂, integrator and observer reset "
            f"(jump {self.time_jumps})")
        self._diagnostics(self._cmd.header.stamp)

    # --- inputs
    def _on_applied(self, msg: ValveCommand) -> None:
        if self.stage.applied(stamp_ns(msg), bool(msg.enabled)):
            self.get_logger().warning(f"controller holds: {VALVE_NOT_APPLIED}")

    def _check(self, slot: int, msg: Any) -> Rejection | None:
        b, v = self.bounds, self.values
        if slot == SETPOINT:
            return check_frame("setpoint", msg.header.frame_id, v["setpoint_frame_id"]) or \
                check_setpoint(msg.valid, msg.position_m, msg.velocity_m_s,
                               msg.acceleration_m_s2, msg.jerk_m_s3, b)
        return check_frame("state", msg.header.frame_id, v["state_frame_id"]) or \
            check_cylinder_state(msg.position_m, msg.pressure_a_pa, msg.pressure_b_pa,
                                 msg.load_pressure_pa, b)

    def _on_input(self, slot: int, msg: Any) -> None:
        what = ("setpoint", "state")[slot]
        now = self._now_ns()
        key = stamp_ns(msg)
        timeout = self.values[("setpoint_timeout_s", "state_timeout_s")[slot]]
        checked = admit(what, msg, key, now, timeout, self.values["max_future_s"],
                        lambda: self._check(slot, msg), self._fresh[slot], self.counters)
        if checked is None:
            return
        problem = checked.problem
        self.pairer.put(slot, checked)
        if key <= self._last_out_ns:
            return
        if slot == SETPOINT and problem is not None:
            # a hold does not need the state: answer the period now (with the root cause
            # when the state is stale too: the setpoint node then holds for the same reason)
            reason = "state stale" if self._fresh[STATE].stale(now) else str(problem)
            self._publish_hold(msg.header.stamp, key, reason)
        elif self._fresh[1 - slot].stale(now):
            self._publish_hold(msg.header.stamp, key, f"{('setpoint', 'state')[1 - slot]} stale")

    def _on_timer(self) -> None:
        now = self._now_ns()
        if now <= self._last_out_ns:
            return
        for slot, what in ((STATE, "state"), (SETPOINT, "setpoint")):  # the root cause first
            if self._fresh[slot].stale(now):
                self._publish_hold(self.get_clock().now().to_msg(), now, f"{what} stale")
                return

    # --- outputs
    def _on_pair(self, sp_c: Checked, state_c: Checked) -> None:
        key = stamp_ns(sp_c)
        if key < self._last_out_ns:
            return
        if key == self._last_out_ns:  # already answered (a hold): send it again
            self.pub_cmd.publish(self._cmd)
            return
        sp, state = sp_c.msg, state_c.msg
        problem = sp_c.problem or state_c.problem
        good_state = state_c.problem is None
        if problem is not None:
            self._publish_hold(sp.header.stamp, key, str(problem),
                               state if good_state else None)
            return
        restart_if_due(self._timer, self._period_ns)  # a good period
        sample = SetpointSample(sp.position_m, sp.velocity_m_s, sp.acceleration_m_s2,
                                sp.jerk_m_s3, 0.0)
        command = self.stage.run(sample, state.position_m, state.load_pressure_pa)
        if command.entered_hold:
            self.get_logger().warning(f"controller holds: {self.hold.reason}")
        elif command.reengaged:
            self.get_logger().info("controller re-engages from 0 V")
        self._publish_command(sp.header.stamp, key, command)

    def _publish_hold(self, stamp: Any, key: int, reason: str, state: Any = None) -> None:
        """Valve null for this period (ControllerStage.hold_period); ``state``: a good one."""
        if state is None:
            command = self.stage.hold_period(reason)
        else:
            command = self.stage.hold_period(reason, None, state.position_m,
                                             state.load_pressure_pa)
        if command.entered_hold:
            self.get_logger().warning(f"controller holds: {reason}")
        self._publish_command(stamp, key, command)

    def _publish_command(self, stamp: Any, key: int, command: Command) -> None:
        cmd = self._cmd = valve_command_msg()  # new each period (valve_command_msg)
        cmd.header.stamp = stamp
        cmd.voltage_v = float(command.voltage_v)
        cmd.saturated = command.saturated
        cmd.enabled = command.enabled
        self.pub_cmd.publish(cmd)
        self._last_out_ns = key
        self.stage.sent(key, command)
        self._count += 1
        transition = command.entered_hold or command.reengaged
        if transition or self._count % self.values["status_every"] == 0:
            self._status(stamp, force_view=transition)
        if transition or self._count % self.values["diagnostics_every_periods"] == 0:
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
        level, message, values = guard_report(self.hold, self.counters, self.time_jumps, {
            "periods": self._count, "valve_not_applied": self.stage.valve_not_applied,
            "pairing_dropped": self.pairer.dropped})
        self._pub_diag.publish(diagnostics_message(
            stamp, f"{self.get_name()}: input guard", "boom_roll_controller", level, message,
            values))


def main(args: list[str] | None = None) -> int:
    """Console script: ros2 run boom_arc_controller controller --ros-args --params-file ..."""
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
