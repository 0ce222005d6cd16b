"""The node clock of the setpoint and controller nodes, and their staleness-timer restart.

`JumpWatchedClock` (backward-jump detection) and `now_ns_of` live in boom_sensors.ros_clock,
which the roll estimator uses too; they are re-exported here.
"""

from __future__ import annotations

from typing import Any

from boom_sensors.ros_clock import JumpWatchedClock, now_ns_of

__all__ = ["JumpWatchedClock", "now_ns_of", "restart_if_due"]


def restart_if_due(timer: Any, within_ns: int) -> None:
    """Keep a staleness timer from firing while the data flows: call it at every good period.

    The timer is restarted (a full timer period from now) only when it would fall due within
    ``within_ns`` (before the next period's output): a restart is an executor event with
    rclpy's EventsExecutor (rcl's on-reset callback), as costly as the timer firing. After the
    inputs stop the timer fires within one timer period and, at every firing, holds once they
    are stale: within timeout_s + timer period of the last good message, as with a
    free-running timer.
    """
    until = timer.time_until_next_call()
    if until is not None and until <= within_ns:
        timer.reset()
