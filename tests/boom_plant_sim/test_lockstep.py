"""Tests of boom_plant_sim.lockstep (the lockstep plant's wait for a command, no ROS)."""

from __future__ import annotations

import math

from boom_plant_sim.lockstep import FAIL, LOST, RESEND, LockstepWait, applied_voltage

TIMEOUTS = {"timeout_s": 1.0, "retry_s": 0.2, "startup_timeout_s": 30.0}


def test_the_first_sample_is_resent_every_retry_until_the_start_up_timeout() -> None:
    w = LockstepWait(100.0)
    assert w.check(100.1, True, **TIMEOUTS) is None
    assert w.check(100.25, True, **TIMEOUTS) == RESEND
    w.sent(100.25)
    assert w.check(100.4, True, **TIMEOUTS) is None  # the retry counts from the resend
    assert w.check(100.5, True, **TIMEOUTS) == RESEND
    # the start-up timeout counts from the node's start, not from the last resend
    w.sent(129.9)
    assert w.check(130.05, True, **TIMEOUTS) == FAIL
    # past both: the run fails rather than resending once more
    assert w.check(131.0, True, **TIMEOUTS) == FAIL


def test_a_later_period_is_lost_after_the_lockstep_timeout() -> None:
    w = LockstepWait(0.0)
    w.sent(50.0)  # long after the start: no start-up timeout any more
    assert w.check(50.9, False, **TIMEOUTS) is None  # no resend after the first period
    assert w.check(51.01, False, **TIMEOUTS) == LOST
    w.sent(51.01)  # the next period's sample
    assert w.check(51.5, False, **TIMEOUTS) is None


def test_a_changed_timeout_applies_at_the_next_check() -> None:
    w = LockstepWait(0.0)
    w.sent(10.0)
    assert w.check(10.2, False, **TIMEOUTS) is None
    assert w.check(10.2, False, **{**TIMEOUTS, "timeout_s": 0.1}) == LOST


def test_a_non_finite_command_is_applied_as_zero_volts() -> None:
    assert applied_voltage(2.5) == 2.5
    for bad in (math.nan, math.inf, -math.inf):
        assert applied_voltage(bad) == 0.0
