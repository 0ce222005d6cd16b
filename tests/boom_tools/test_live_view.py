"""Tests of boom_tools.live_view.SampleGate: which samples the live view logs, and when."""

from __future__ import annotations

from boom_tools.live_view import COHERENCE_POLLS, SampleGate

MS = 1_000_000
PERIOD = 20 * MS  # 50 Hz


def test_a_new_due_trigger_stamp_is_taken_once() -> None:
    g = SampleGate(PERIOD, coherent=True)
    assert g.last_ns == -1
    assert g.take(100 * MS)
    assert g.last_ns == 100 * MS
    assert not g.take(100 * MS)  # the same stamp again
    assert not g.take(110 * MS)  # new, but in the same 20 ms interval
    assert g.take(120 * MS)


def test_a_lagging_topic_holds_the_sample_back_for_a_few_polls_only() -> None:
    g = SampleGate(PERIOD, coherent=True)
    # the trigger of the next interval is there, the setpoint's copy still of the last one
    held = [g.hold(120 * MS, [100 * MS, 120 * MS], polls) for polls in range(COHERENCE_POLLS)]
    assert held == [True] * COHERENCE_POLLS and g.waits == COHERENCE_POLLS
    # a topic that stopped does not stop it: once it has waited its polls, it goes
    assert not g.hold(120 * MS, [100 * MS, 120 * MS], COHERENCE_POLLS)
    assert not g.hold(120 * MS, [100 * MS], COHERENCE_POLLS + 5)
    assert g.waits == COHERENCE_POLLS


def test_a_copy_stamped_a_little_earlier_in_the_same_interval_is_not_late() -> None:
    g = SampleGate(PERIOD, coherent=True)
    assert not g.hold(141 * MS, [140 * MS], 0)
    assert g.hold(141 * MS, [139 * MS], 0)  # the interval before
    assert g.waits == 1


def test_the_lagging_topic_arriving_releases_the_sample_at_once() -> None:
    g = SampleGate(PERIOD, coherent=True)
    assert g.hold(120 * MS, [100 * MS], 0)
    assert not g.hold(120 * MS, [120 * MS], 1)
    assert not g.hold(120 * MS, [], 0)  # no other topic yet: nothing to wait for
    assert g.waits == 1


def test_without_coherence_nothing_waits_and_with_the_grid_off_nothing_is_taken() -> None:
    g = SampleGate(PERIOD, coherent=False)
    assert not g.hold(120 * MS, [100 * MS], 0) and g.waits == 0
    assert g.take(120 * MS)
    off = SampleGate(0, coherent=True)
    assert not off.take(120 * MS) and off.last_ns == -1


def test_stamps_that_go_back_restart_the_stream() -> None:
    g = SampleGate(PERIOD, coherent=True)
    assert g.take(500 * MS)
    assert g.take(0)  # a bag played again


def test_intervals_are_the_grid_s_or_the_stamps_with_the_grid_off() -> None:
    assert SampleGate(PERIOD, coherent=True).interval(41 * MS) == 2
    assert SampleGate(0, coherent=True).interval(41 * MS) == 41 * MS
