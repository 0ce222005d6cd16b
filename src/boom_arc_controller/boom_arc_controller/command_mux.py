"""Primary / standby selection of valve commands, with a latching failover. No ROS.

A hot-standby controller runs the same law on the same inputs as the primary and publishes its
commands on its own topic; `CommandMux` passes the primary's commands on and, once the primary
has gone silent, the standby's. The decision is made from the commands' stamps only (the
control period's t_k), so it is the same in lockstep and in real time and needs no timer:

- the primary counts as lost when a *driving* standby command (``enabled = true``: its law ran
  on fresh inputs) arrives stamped more than ``failover_s`` after the primary's newest command.
  A hold (``enabled = false``) never fails over: when the inputs go stale both controllers
  hold, stamped with their own clocks, and the standby's hold may come first. Before the
  primary's first command nothing fails over (a start-up order is not a loss; a primary that
  never starts leaves the valve to the driver's watchdog, at null). ``failover_s`` must be at
  least one control period: in real time the standby's command of period k may arrive before
  the primary's, which must not count as a loss;
- the failover latches: a primary that comes back (a restarted node starts its law from
  nominal θ̂ and no history) is not taken back until `prefer_primary` is called (the node's
  ``~/prefer_primary`` service), and only while it is fresh;
- a command older than the newest forwarded one is dropped (no reordering reaches the valve);
  `restart` forgets the stamps (a backward clock jump: a looping replay), keeping the source;
- a command stamped too far ahead of the node clock is dropped before it reaches the mux
  (`too_far_ahead`): one bad stamp would otherwise make every later command look old.

The standby's commands are bumpless by construction while it is a shadow: it sees the same
setpoint, state and applied messages as the primary, and the driver's ``/boom/valve/applied``
says ``enabled = true`` for the primary's commands, so its law runs (and adapts) as if it were
driving. A fault that is in both (the same code, the same bad parameter) is not covered.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PRIMARY", "STANDBY", "CommandMux", "MuxCounters", "too_far_ahead"]

PRIMARY, STANDBY = "primary", "standby"


def too_far_ahead(stamp_ns: int, now_ns: int, max_future_s: float) -> bool:
    """Whether a command stamped ``stamp_ns`` is further ahead of the clock than allowed.

    A clock at 0 has not started (simulated time before the first /clock): nothing is judged.
    """
    return now_ns > 0 and stamp_ns - now_ns > round(max_future_s * 1e9)


@dataclass
class MuxCounters:
    """Counts since start (all ints); ``failover_ns`` the stamp of the last failover."""

    primary_in: int = 0
    standby_in: int = 0
    forwarded_primary: int = 0
    forwarded_standby: int = 0
    dropped_late: int = 0
    failovers: int = 0
    failover_ns: int | None = None


class CommandMux:
    """Chooses, per command, whether it goes on to the valve driver.

    Args:
        failover_s: Stamp gap between the primary's newest command and a standby command
            beyond which the primary counts as lost (s, > 0).
    """

    def __init__(self, failover_s: float) -> None:
        if not failover_s > 0.0:
            raise ValueError(f"failover_s = {failover_s}: must be > 0")
        self.failover_ns = round(failover_s * 1e9)
        self.active = PRIMARY
        self.primary_ns: int | None = None
        self.standby_ns: int | None = None
        self._forwarded_ns: int | None = None
        self.counters = MuxCounters()

    def _forward(self, stamp_ns: int) -> bool:
        if self._forwarded_ns is not None and stamp_ns < self._forwarded_ns:
            self.counters.dropped_late += 1
            return False
        self._forwarded_ns = stamp_ns
        return True

    def restart(self) -> None:
        """Forget every stamp (after a backward clock jump); the active source stays."""
        self.primary_ns = self.standby_ns = self._forwarded_ns = None

    def primary(self, stamp_ns: int) -> bool:
        """A primary command stamped `stamp_ns` arrived: True if it goes to the valve."""
        c = self.counters
        c.primary_in += 1
        if self.primary_ns is None or stamp_ns > self.primary_ns:
            self.primary_ns = stamp_ns
        if self.active != PRIMARY or not self._forward(stamp_ns):
            return False
        c.forwarded_primary += 1
        return True

    def standby(self, stamp_ns: int, enabled: bool = True) -> bool:
        """A standby command stamped `stamp_ns` arrived: True if it goes to the valve.

        Fails over (and latches) when the primary is lost by the rule of the module docstring;
        `enabled`: the command's flag (a hold is false).
        """
        c = self.counters
        c.standby_in += 1
        if self.standby_ns is None or stamp_ns > self.standby_ns:
            self.standby_ns = stamp_ns
        if self.active == PRIMARY:
            if (not enabled or self.primary_ns is None
                    or stamp_ns - self.primary_ns <= self.failover_ns):
                return False
            self.active = STANDBY
            c.failovers += 1
            c.failover_ns = stamp_ns
        if not self._forward(stamp_ns):
            return False
        c.forwarded_standby += 1
        return True

    def primary_fresh(self) -> bool:
        """The primary's newest command is within ``failover_s`` of the standby's newest."""
        if self.primary_ns is None:
            return False
        if self.standby_ns is None:
            return True
        return self.standby_ns - self.primary_ns <= self.failover_ns

    def prefer_primary(self) -> str | None:
        """Hand back to the primary; None when done, else why not (the primary is not fresh)."""
        if self.active == PRIMARY:
            return None
        if not self.primary_fresh():
            return ("the primary is not fresh: its newest command is "
                    + ("none" if self.primary_ns is None else
                       f"{(self.standby_ns or 0) - self.primary_ns} ns older than the standby's")
                    + f" (allowed {self.failover_ns} ns)")
        self.active = PRIMARY
        return None
