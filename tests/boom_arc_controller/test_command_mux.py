"""CommandMux: primary while alive, standby after a stamp gap beyond failover_s, latched."""

from __future__ import annotations

import pytest

from boom_arc_controller.command_mux import PRIMARY, STANDBY, CommandMux, too_far_ahead

P = 500_000  # one 0.5 ms control period in ns


def test_primary_passes_and_the_shadow_standby_does_not() -> None:
    mux = CommandMux(0.001)
    for k in range(100):
        assert mux.primary(k * P)
        assert not mux.standby(k * P)  # the same period from the standby: not forwarded
    assert mux.active == PRIMARY and mux.counters.forwarded_standby == 0
    assert mux.counters.forwarded_primary == 100 and mux.counters.failovers == 0


def test_standby_first_within_a_period_is_no_loss() -> None:
    mux = CommandMux(0.001)
    mux.primary(9 * P)
    assert not mux.standby(10 * P)  # the standby's k = 10 before the primary's: 1 period
    assert mux.primary(10 * P) and mux.active == PRIMARY


@pytest.mark.parametrize(("failover_s", "first_standby_k"), [(0.001, 3), (0.0005, 2),
                                                               (0.0021, 5)])
def test_failover_after_the_gap_then_latched(failover_s: float, first_standby_k: int) -> None:
    mux = CommandMux(failover_s)
    assert mux.primary(0)
    forwarded = [k for k in range(1, 10) if mux.standby(k * P)]  # the primary died after k = 0
    assert forwarded == list(range(first_standby_k, 10))
    assert mux.active == STANDBY and mux.counters.failovers == 1
    assert mux.counters.failover_ns == first_standby_k * P
    assert not mux.primary(10 * P)  # a primary that comes back is not taken back by itself
    assert mux.standby(10 * P) and mux.active == STANDBY


def test_no_failover_before_the_primary_was_ever_seen() -> None:
    mux = CommandMux(0.001)  # a start-up order is not a loss; the driver's watchdog nulls
    assert not any(mux.standby(k * P) for k in range(100))
    assert mux.active == PRIMARY and mux.primary(100 * P)


def test_a_standby_hold_never_fails_over() -> None:
    """Stale inputs: both controllers hold, stamped with their clocks; the standby's hold may
    come first and far beyond failover_s of the primary's last driving command."""
    mux = CommandMux(0.001)
    assert mux.primary(0)
    assert not mux.standby(10_000_000, enabled=False)  # 5 ms of stale inputs: a hold
    assert mux.active == PRIMARY and mux.primary(10_000_000)  # the primary's own hold passes
    assert mux.standby(20 * 10_000_000, enabled=True)  # a driving standby, the primary gone
    assert mux.active == STANDBY


def test_restart_after_a_backward_jump_forgets_the_stamps_and_keeps_the_source() -> None:
    mux = CommandMux(0.001)
    mux.primary(1000 * P)
    mux.restart()
    assert mux.primary(0)  # not dropped as late
    for k in range(1, 5):
        mux.standby(k * P)
    assert mux.active == STANDBY
    mux.restart()
    assert mux.active == STANDBY and mux.standby(0)


def test_prefer_primary_only_when_it_is_fresh() -> None:
    mux = CommandMux(0.001)
    mux.primary(0)
    for k in range(1, 6):
        mux.standby(k * P)
    assert mux.active == STANDBY
    why = mux.prefer_primary()
    assert why is not None and why.startswith("the primary is not fresh")
    mux.primary(5 * P)  # back, fresh
    assert mux.prefer_primary() is None and mux.active == PRIMARY
    assert mux.primary(6 * P) and not mux.standby(6 * P)
    assert mux.prefer_primary() is None  # already: nothing to do


def test_older_commands_never_reach_the_valve() -> None:
    mux = CommandMux(0.001)
    assert mux.primary(10 * P)
    assert not mux.primary(9 * P)  # reordered
    assert mux.counters.dropped_late == 1
    for k in range(11, 14):
        mux.standby(k * P)
    assert not mux.standby(12 * P) and mux.counters.dropped_late == 2


@pytest.mark.parametrize("bad", [0.0, -0.001, float("nan")])
def test_failover_must_be_positive(bad: float) -> None:
    with pytest.raises(ValueError, match="failover_s"):
        CommandMux(bad)


def test_a_command_too_far_ahead_of_the_clock_is_refused_once_the_clock_runs() -> None:
    ms = 1_000_000
    assert not too_far_ahead(105 * ms, 100 * ms, 0.005)  # 5 ms ahead: allowed
    assert too_far_ahead(105 * ms + 1, 100 * ms, 0.005)
    assert not too_far_ahead(10_000 * ms, 0, 0.005)  # the clock has not started
    assert not too_far_ahead(50 * ms, 100 * ms, 0.0)  # the past is the mux's to judge
