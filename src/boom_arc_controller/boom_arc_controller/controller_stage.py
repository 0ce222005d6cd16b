"""What the controller commands each period: the law, a hold at 0 V, or monitor (no ROS).

The controller node (controller_node.ControllerNode) checks and pairs the messages and calls
one method of ControllerStage per period; the stage owns the law (bumpless_switch.BumplessSwitch)
and decides (docs/SAFETY_CONTROLLER.md):

- **Run**: a good setpoint and state while the valve applies our commands: the law's voltage,
  ``enabled = true``. The first good period after a hold re-engages from the 0 V the valve had
  (BumplessSwitch.reengage), without a bump.
- **Hold**: any other period (bad or stale input, clock jumped back): 0 V, ``enabled = false``.
  θ̂ and the integrator do not move; the observer follows a good position sample.
- **Monitor**: the driver answered a command we sent with ``enabled = true`` with
  ``enabled = false`` on ``/boom/valve/applied`` (disabled, watchdog, override, monitor-only,
  stroke soft limit): 0 V with ``enabled = true``, so the driver may apply again at any period,
  from 0 V; the law is evaluated (``shadow_v``, shown in the status) but does not advance. The
  first applied command of ours ends it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from boom_arc_controller.bumpless_switch import BumplessSwitch, LawConfig
from boom_arc_controller.input_guards import HoldState
from boom_arc_controller.setpoint import SetpointSample

__all__ = ["VALVE_NOT_APPLIED", "Command", "ControllerStage"]

VALVE_NOT_APPLIED = ("valve not driven (/boom/valve/applied enabled = false: disabled, watchdog, "
                     "override, monitor-only or stroke soft limit)")
SENT_REMEMBERED = 64
"""Stamps of commands sent with enabled = true that an applied message is matched against:
32 ms at 2 kHz, more than the driver's answer takes across processes (docs/GRAPH.md)."""


@dataclass(slots=True)
class Command:
    """The valve command of one period, and what changed.

    One is built per period: slots and not frozen, 0.16 µs against 0.65 µs to build here
    (timeit of the two dataclass forms with these five fields, 2026-12-14).
    """

    voltage_v: float
    enabled: bool
    saturated: bool
    entered_hold: bool
    """This period started a hold (log it, publish status and diagnostics)."""
    reengaged: bool
    """This period left a hold (the law re-engaged from 0 V)."""


class ControllerStage:
    """The control law behind the hold, monitor and re-engage rules.

    Args:
        config: The law and its gains (bumpless_switch.LawConfig).
        dt_s: Control period (s).

    A command at the law's limit (``max_voltage_v`` of its configuration) is flagged
    ``saturated``.
    """

    def __init__(self, config: LawConfig, dt_s: float) -> None:
        self.law = BumplessSwitch(config, dt_s)
        self.hold = HoldState()
        self.valve_not_applied = False
        """True while the driver does not apply the commands sent with enabled = true."""
        self.shadow_v = 0.0
        """What the law commands (or would command, while it holds) this period (V)."""
        self._sent_enabled: deque[int] = deque(maxlen=SENT_REMEMBERED)

    def reconfigure(self, config: LawConfig) -> None:
        """New law or gains: applied bumplessly at the next run period."""
        self.law.request(config)

    @property
    def mode(self) -> str:
        """``active``, ``hold`` or ``monitor`` (ControllerStatus.MODE_*)."""
        if not self.hold.holding:
            return "active"
        return "monitor" if self.hold.reason == VALVE_NOT_APPLIED else "hold"

    def applied(self, stamp_ns: int, enabled: bool) -> bool:
        """The driver's answer to the command of ``stamp_ns``; True when it stops applying.

        Only answers to our own commands sent with enabled = true count.
        """
        sent = self._sent_enabled
        if not (sent and sent[-1] == stamp_ns) and stamp_ns not in sent:  # usually the latest
            return False
        if not enabled and not self.valve_not_applied:
            self.valve_not_applied = True
            return True
        if enabled:
            self.valve_not_applied = False  # re-engages at the next run period
        return False

    def sent(self, stamp_ns: int, command: Command) -> None:
        """The node published ``command`` for the period ``stamp_ns``."""
        if command.enabled:
            self._sent_enabled.append(stamp_ns)

    def run(self, sample: SetpointSample, y_m: float, p_load_pa: float) -> Command:
        """A period with a good setpoint and state."""
        if self.valve_not_applied:
            return self.hold_period(VALVE_NOT_APPLIED, sample, y_m, p_load_pa,
                                    request_valve=True)
        reengaged = self.hold.run()
        if reengaged:
            self.law.reengage(0.0)  # the valve had 0 V during the hold
        u = self.shadow_v = self.law.step(sample, y_m, p_load_pa)
        return Command(u, True, abs(u) >= self.law.max_voltage_v, False, reengaged)

    def hold_period(self, reason: str, sample: SetpointSample | None = None,
                    y_m: float | None = None, p_load_pa: float | None = None,
                    request_valve: bool = False) -> Command:
        """A period the law must not drive the valve in: 0 V; θ̂ and the integrator frozen.

        ``y_m`` / ``p_load_pa``: a good state of the period (the observer follows it), else
        None. ``request_valve``: monitor (0 V with enabled = true).
        """
        self.shadow_v = self.law.hold_step(sample, y_m, p_load_pa)
        entered = self.hold.hold(reason)
        return Command(0.0, request_valve, False, entered, False)

    def reset_after_time_jump(self) -> None:
        """The clock jumped back: θ̂, integrator and observer restart; hold until good data."""
        self.law.reset_after_time_jump()
        self._sent_enabled.clear()
        self.valve_not_applied = False
        self.hold.hold("clock jumped back")
