"""valve_driver: the servo valve's driver, a managed (lifecycle) node.

Subscribes ``/boom/valve/command`` (boom_msgs/ValveCommand) and, in the same callback, decides
the valve voltage with `boom_drivers.valve_logic.ValveLogic`, writes it to the backend
(valve_backends: ``loopback`` or ``can``) and publishes what went to the valve on
``/boom/valve/applied`` (ValveCommand with the command's header.stamp, the voltage, saturated
= clipped or slew-limited here, enabled = the controller's command reached the valve). With the
``loopback`` backend that message is the valve (the simulated plant listens to it).

The applied message goes out for every command received, in every lifecycle state; the valve is
at 0 V in every state but active. Also:

- authenticated links (boom_ros_toolkit.link_auth, docs/SECURITY.md): with a key
  (``link_key_file``) a command or manual command is taken only with a valid tag, a sequence
  above the last and fresh against the monotonic clock; any other is counted and dropped (no
  decision, no applied message: a foreign publisher moves nothing). The applied message is
  signed (in simulation it is the valve the plant listens to);
- a command deadline watchdog on the node's clock (the simulated clock with use_sim_time,
  else the monotonic clock): a timer of period ``deadline_s``, restarted by every command, so
  it only fires when no command has arrived for ``deadline_s``; then it writes 0 V, reports
  ERROR on ``/diagnostics`` and starts a tick timer at ``watchdog_period_s`` that publishes an
  applied 0 V message stamped with the clock every period until commands return (the next
  command stops it and re-arms the deadline). The tick timer also runs before the first
  command after activation (override before any command);
- a second deadline, ``monotonic_deadline_s``, on the monotonic clock in every mode: a timer
  at a quarter of it trips the watchdog when no command arrived for that long on the wall,
  whatever the node's clock does (no /clock, a stalled simulator), and while tripped keeps
  writing the tripped output to the backend;
- the slew limit and both deadlines count from arrival times, never from message stamps;
- operator override and ~/enable: with ``operator_source: services``, service ``~/override``
  (std_srvs/SetBool) and topic ``/boom/valve/manual`` (ValveCommand): while on, the
  operator's command goes to the valve; service ``~/enable`` (std_srvs/SetBool): disabling
  holds the valve at 0 V at once. With ``operator_source: none`` (the default) neither
  service exists: no node on the domain switches them;
- ``monitor_only`` parameter: the controller runs, the valve stays at 0 V;
- soft stroke limits from ``/boom/cylinder/state``;
- lifecycle services ``~/change_state``, ``~/get_state`` (rclpy.lifecycle); with
  ``autostart`` the node configures and activates itself at start.

A DiagnosticStatus goes to ``/diagnostics`` on every mode change and every
``diagnostics_every_commands`` commands. docs/DRIVERS.md has the modes and the measurements.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from std_srvs.srv import SetBool

from boom_drivers.valve_backends import ValveBackend, open_backend
from boom_drivers.valve_driver_params import SCHEMA
from boom_drivers.valve_logic import Decision, ValveCounters, ValveLogic, diagnostic_status
from boom_msgs.msg import CylinderState, ValveCommand
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.link_auth import InputLinks, LinkCounters, sign_valve_command
from boom_ros_toolkit.ros_clock import now_ns_of
from boom_ros_toolkit.ros_lifecycle import guard_change_state
from boom_ros_toolkit.ros_messages import valve_command_msg
from boom_ros_toolkit.ros_params import (
    declare_schema_or_destroy,
    diagnostics_message,
    link_keys_or_destroy,
    run_node,
)
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS
from boom_ros_toolkit.ros_view import ViewedPublisher, flush_views

__all__ = ["QOS", "ValveDriverNode", "diagnostic_status", "main"]

QOS = SUBSCRIBE_QOS
"""Subscriptions (and tests): boom_ros_toolkit.ros_qos."""


class ValveDriverNode(LifecycleNode):
    """Thin rclpy lifecycle wrapper around ValveLogic and a valve backend.

    Args:
        **kwargs: Passed to rclpy.node.Node (context, cli_args, parameter_overrides, ...).

    Raises:
        ParameterError: Invalid initial parameters (the node is destroyed first).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("valve_driver", **kwargs)
        self.values = declare_schema_or_destroy(self, SCHEMA, self._apply)
        v = self.values
        keys = link_keys_or_destroy(self, SCHEMA, v)
        self.authenticated = keys.authenticated
        self._sign_applied = keys.signer("valve_applied")
        self.links = InputLinks(keys, {"command": "valve_command", "manual": "valve_manual",
                                       "state": "cylinder_state"}, self.get_logger().error)
        self.refused: dict[str, LinkCounters] = self.links.counters
        """Messages taken and refused by the link check, per input (bad tag, replayed,
        stale); all zero without a key."""
        # the watchdog's clock: simulated time with use_sim_time, else the monotonic clock
        # (the system clock of ROS_TIME can be set back or forward under a running node)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.watch_clock = (self.get_clock() if self.sim_time
                            else Clock(clock_type=ClockType.STEADY_TIME))
        self.logic = ValveLogic(v)
        self.output = self.logic.output
        self.backend: ValveBackend | None = None
        self.state = "unconfigured"
        self.mode = ""
        self._window_start = ValveCounters()
        self._last_stamp: Time | None = None
        self.decisions = 0
        self._trips_reported = 0
        self.last_tick_ns: int | None = None
        """Node-clock time of the latest watchdog tick."""
        self._now_ns = now_ns_of(self.watch_clock)
        self._out = valve_command_msg()
        self._pub = ViewedPublisher(self, ValveCommand, v["applied_topic"], PUBLISH_QOS,
                                    v["view_rate_hz"])
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        intra.create_subscription(self, ValveCommand, v["command_topic"], self._on_command, QOS)
        intra.create_subscription(self, ValveCommand, v["manual_topic"], self._on_manual, QOS)
        intra.create_subscription(self, CylinderState, v["cylinder_state_topic"], self._on_state,
                                  QOS)
        if v["operator_source"] == "services":
            self.create_service(SetBool, "~/enable", self._on_enable)
            self.create_service(SetBool, "~/override", self._on_override)
        # the watchdog's two timers (docs/DRIVERS.md): the deadline, restarted by every command,
        # and the per-period tick, running only while the deadline is not armed (tripped, or
        # no command since activation); so neither fires while commands flow
        self._ticking = False
        self._tick_timer = self.create_timer(v["watchdog_period_s"], self._on_tick,
                                             autostart=False, clock=self.watch_clock)
        self._deadline_timer = self.create_timer(v["deadline_s"], self._on_deadline,
                                                 autostart=False, clock=self.watch_clock)
        self._deadline_timer.timer_period_ns = self.logic.deadline_ns  # exact, not float-cut
        self._mono_timer = self.create_timer(
            v["monotonic_deadline_s"] / 4.0, self._on_monotonic,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._start_ticking()
        guard_change_state(self)
        if v["autostart"]:
            if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
                self.trigger_activate()
            else:
                self.get_logger().error("autostart: configure failed; the node stays "
                                        "unconfigured and the valve is not driven")

    # --- parameters and lifecycle -------------------------------------------------------------

    def _apply(self, values: dict[str, Any]) -> None:
        # what changes the valve's safety (limits, deadlines, modes, backend) is read-only
        self.logic.configure(values)
        self._pub.set_view_rate(values["view_rate_hz"])
        self.values = values

    # --- watchdog timers ----------------------------------------------------------------------

    def _start_ticking(self) -> None:
        """Disarm the deadline timer; the tick timer checks and answers every period."""
        self._deadline_timer.cancel()
        if not self._ticking:
            self._ticking = True
            self._tick_timer.reset()

    def _arm_deadline(self) -> None:
        """A command arrived: the deadline counts from now, the tick timer stops."""
        if self._ticking:
            self._ticking = False
            self._tick_timer.cancel()
        self._deadline_timer.reset()

    def _null_backend(self) -> None:
        if self.backend is not None:
            self.backend.write(0.0)
        self.logic.nulled()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the backend and write 0 V."""
        v = self.values
        try:
            self.backend = open_backend(v["backend"], v["can_interface"], v["can_channel"],
                                        v["can_id"])
        except (OSError, ValueError) as exc:
            self.get_logger().error(f"configure: backend {v['backend']!r}: {exc}")
            return TransitionCallbackReturn.FAILURE
        self._null_backend()
        self.state = "inactive"
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Let commands through; the watchdog arms on the first command."""
        self.logic.reset_watchdog()
        self._start_ticking()
        self.logic.active = True
        self.state = "active"
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """0 V to the valve at once."""
        self._stop("inactive")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """0 V, then close the backend."""
        self._stop("unconfigured")
        self._close_backend()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """0 V, then close the backend."""
        self._stop("finalized")
        self._close_backend()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """0 V and close the backend; the node goes back to unconfigured."""
        self._stop("unconfigured")
        self._close_backend()
        return TransitionCallbackReturn.SUCCESS

    def _stop(self, new_state: str) -> None:
        was_active = self.logic.active
        self.logic.active = False
        self.state = new_state
        self._null_backend()
        if was_active and self._last_stamp is not None:
            self._publish_applied(self._last_stamp, Decision(0.0, False, False, "inactive"),
                                  state_change=True)
        self._report(self._last_stamp or self.get_clock().now().to_msg(), "inactive",
                     force=True)

    def _close_backend(self) -> None:
        if self.backend is not None:
            self.backend.close()
            self.backend = None

    def destroy_node(self) -> None:
        """Send the live view's pending batch, write 0 V, close the backend, destroy the node."""
        flush_views(self)
        try:
            self._null_backend()
            self._close_backend()
        except (AttributeError, OSError):
            pass
        super().destroy_node()

    # --- data ---------------------------------------------------------------------------------

    def _publish_applied(self, stamp: Time, d: Decision, state_change: bool = False) -> None:
        """Publish the applied command (and its /view copy when due).

        ``state_change``: the last word before commands stop (stop, disable); the /view copy
        gets it too, although its stamp is that of the last command.
        """
        out = self._out = valve_command_msg()
        out.header.stamp = stamp
        out.voltage_v = d.voltage_v
        out.saturated = d.saturated
        out.enabled = d.applied
        sign_valve_command(self._sign_applied, out)
        self._pub.publish(out, force_view=state_change)

    def _drive(self, stamp: Time, d: Decision) -> None:
        if self.backend is not None:
            self.backend.write(d.voltage_v)
        self._publish_applied(stamp, d)
        self.decisions += 1
        trips = self.logic.stats.trips
        self._report(stamp, d.mode, force=trips != self._trips_reported)  # a trip: at once
        self._trips_reported = trips

    def _on_command(self, cmd: ValveCommand) -> None:
        if not self.links.accept("command", cmd):
            return
        stamp = cmd.header.stamp
        d = self.logic.command(cmd.voltage_v, cmd.enabled, self._now_ns(), time.monotonic_ns())
        self._arm_deadline()  # after the clock read: it fires at or after that + deadline
        self._last_stamp = stamp
        self._drive(stamp, d)

    def _on_deadline(self) -> None:
        """No command for deadline_s: trip now, then answer every period until one arrives."""
        self._start_ticking()
        self._on_tick()

    def _on_tick(self) -> None:
        now = self.watch_clock.now()
        self.last_tick_ns = int(now.nanoseconds)
        d = self.logic.tick(self.last_tick_ns, time.monotonic_ns())
        if d is not None:
            self._drive(now.to_msg(), d)

    def _on_monotonic(self) -> None:
        """The monotonic deadline: trip when the commands stopped on the wall clock.

        Before the trip it only checks; the trip decision is written and published at once
        (the node's clock may have stopped, so its own timers may never fire). While tripped
        it writes the tripped output to the backend (a CAN module keeps getting 0 V frames
        and never times out on a live driver); the node-clock tick timer publishes.
        """
        logic = self.logic
        if logic.last_command_mono_ns is None:
            return
        was = logic.tripped
        now = self.watch_clock.now()
        d = logic.tick(int(now.nanoseconds), time.monotonic_ns())
        if d is None:
            return
        if was:
            if self.backend is not None:
                self.backend.write(d.voltage_v)
            return
        moved_s = max(now.nanoseconds - (logic.last_command_ns or 0), 0) * 1e-9
        self.get_logger().error(
            f"no valve command for {self.values['monotonic_deadline_s']:g} s of wall time "
            f"(the node's clock moved {moved_s:g} s): valve nulled")
        self._start_ticking()
        self._drive(now.to_msg(), d)

    def _on_manual(self, msg: ValveCommand) -> None:
        if not self.links.accept("manual", msg):
            return
        self.logic.manual(msg.voltage_v, msg.enabled, self._now_ns())

    def _on_state(self, msg: CylinderState) -> None:
        if self.links.accept("state", msg):
            self.logic.position(msg.position_m)

    def _report(self, stamp: Time, mode: str, force: bool = False) -> None:
        c = self.output.counters
        due = c.commands - self._window_start.commands >= self.values["diagnostics_every_commands"]
        if not (force or due or mode != self.mode):
            return
        self.mode = mode
        window = c.since(self._window_start)
        level, message, values = diagnostic_status(self.logic, window, mode, self.state)
        values["authenticated"] = self.authenticated
        self.links.report(values)
        self._pub_diag.publish(diagnostics_message(
            stamp, f"{self.get_name()}: valve output", "boom_roll_valve", level, message,
            values))
        self._window_start = ValveCounters(c.commands, c.saturated, c.non_finite,
                                           c.held_closed)

    # --- services -----------------------------------------------------------------------------

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> Any:
        off = self.logic.enable(bool(request.data))
        if off is not None:
            self._null_backend()
            if self._last_stamp is not None:
                self._publish_applied(self._last_stamp, off, state_change=True)
        response.success = True
        response.message = (
            "valve output enabled" if self.output.enabled else "valve output disabled (0 V)"
        )
        self.get_logger().info(response.message)
        return response

    def _on_override(self, request: SetBool.Request, response: SetBool.Response) -> Any:
        self.logic.override = bool(request.data)
        if not self.logic.override:
            self._null_backend()  # back to the controller from the next command, 0 V till then
        response.success = True
        response.message = (
            f"operator override on: {self.values['manual_topic']} drives the valve"
            if self.logic.override else "operator override off: the controller drives the valve"
        )
        self.get_logger().info(response.message)
        return response


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``valve_driver``.

    ``ros2 run boom_arc_controller valve_driver --ros-args --params-file config/valve_driver.yaml``
    """
    return run_node(ValveDriverNode, args)


if __name__ == "__main__":
    sys.exit(main())
