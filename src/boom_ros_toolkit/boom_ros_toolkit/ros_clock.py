"""A node clock with backward-jump detection, for every node that keeps time-dependent state.

A replayed bag that loops sends /clock backwards. rcl reports that through a jump callback,
called inside the /clock subscription; `BackwardJump` also catches a jump that rcl does not
report (a clock that was not yet ROS time). Either way the node's reset runs once, before the
next use of the time, on the executor thread. Used by the roll estimator here and by the
setpoint, controller and command_mux nodes. `restart_if_due` keeps a staleness timer from
firing while data flows.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.clock import JumpThreshold, TimeJump
from rclpy.duration import Duration

from boom_ros_toolkit.clock_jump import BackwardJump

__all__ = ["JumpWatchedClock", "now_ns_of", "restart_if_due"]


def now_ns_of(clock: Any) -> Callable[[], int]:
    """A function returning the time of an rclpy Clock in ns: ``clock.now().nanoseconds``.

    Reads the clock's rcl handle directly. Same value, but without the rclpy Time object
    that ``Clock.now()`` builds on every call (2.8 µs against 0.7 µs here; the nodes read
    the clock a few times per 0.5 ms control period).
    """
    get_now = clock.handle.get_now

    def now_ns() -> int:
        t: int = get_now().nanoseconds
        return t

    return now_ns


class JumpWatchedClock:
    """``now_ns()`` of ``node``'s clock; calls ``on_back(now_ns)`` first after a backward jump.

    Args:
        node: The rclpy node whose clock is read (sim time with use_sim_time).
        on_back: The node's reset; called with the new time. ``jumped_from_ns`` then holds
            the time the clock jumped back from.
        tolerance_s: Backward steps up to this are not a jump (0: any step back is).
    """

    def __init__(self, node: Any, on_back: Callable[[int], None],
                 tolerance_s: float = 0.0) -> None:
        self._clock = node.get_clock()
        self._clock_ns = now_ns_of(self._clock)
        self._on_back = on_back
        self._watch = BackwardJump(tolerance_s)
        self._back_ns = 0  # the largest step back rcl reported since the last reading
        self.jumped_from_ns: int | None = None
        self._handle = self._clock.create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False),
            post_callback=self._on_jump)

    @property
    def tolerance_ns(self) -> int:
        """Backward steps up to this (ns) are not a jump."""
        return self._watch.tolerance_ns

    def set_tolerance(self, tolerance_s: float) -> None:
        """Change the tolerance (a parameter set)."""
        self._watch.tolerance_ns = round(tolerance_s * 1e9)

    def _on_jump(self, jump: TimeJump) -> None:
        # handled at the next now_ns() (rcl calls this inside the /clock subscription)
        self._back_ns = max(self._back_ns, -int(jump.delta.nanoseconds), 1)

    def now_ns(self) -> int:
        """The clock's time in ns, after running the reset if it jumped back since last time."""
        now = self._clock_ns()
        latest = self._watch.latest_ns
        back, self._back_ns = self._back_ns, 0
        if self._watch.check(now) or back > self._watch.tolerance_ns:
            self.jumped_from_ns = latest if latest is not None and latest > now else now + back
            self._on_back(now)
        return now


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
