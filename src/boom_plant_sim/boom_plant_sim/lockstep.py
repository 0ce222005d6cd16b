"""When the lockstep plant stops waiting for a period's command (wall time, no ROS).

In lockstep the plant simulator node publishes period k's sample and advances only when the
command stamped t_k has come back (plant_sim_node.PlantSimNode). `LockstepWait` decides what
to do when it has not:

- **start-up** (no command yet for the first sample): DDS discovery may not be complete, so
  the same sample is sent again every ``startup_retry_s``; after ``startup_timeout_s`` since
  the node started the run fails ("is the graph running?"). The nodes answer a repeated
  period with their cached output (stamp_pairing.StampPairer), so a resend changes nothing.
- **later periods**: after ``lockstep_timeout_s`` the period is lost: the node counts and
  reports it and applies 0 V for it. A command that comes later is ignored.

All times are one wall clock in seconds (``time.perf_counter`` in the node); the timeouts are
passed at each check, so a parameter set applies at once.
"""

from __future__ import annotations

import math

__all__ = ["FAIL", "LOST", "RESEND", "LockstepWait", "applied_voltage"]

RESEND, FAIL, LOST = "resend", "fail", "lost"


def applied_voltage(voltage_v: float) -> float:
    """The voltage the plant applies for a received command: a non-finite one is 0 V."""
    return float(voltage_v) if math.isfinite(voltage_v) else 0.0


class LockstepWait:
    """The wait for the command of the current period.

    Args:
        now_s: When the node started (the start-up timeout counts from here).
    """

    def __init__(self, now_s: float) -> None:
        self.start_s = now_s
        self.since_s = now_s
        """When the current sample (or its last resend) went out."""

    def sent(self, now_s: float) -> None:
        """A sample, or a resend of it, went out at ``now_s``."""
        self.since_s = now_s

    def check(self, now_s: float, first_period: bool, timeout_s: float, retry_s: float,
              startup_timeout_s: float) -> str | None:
        """What to do now: RESEND, FAIL, LOST, or None (keep waiting)."""
        if first_period:
            if now_s - self.start_s > startup_timeout_s:
                return FAIL
            return RESEND if now_s - self.since_s > retry_s else None
        return LOST if now_s - self.since_s > timeout_s else None
