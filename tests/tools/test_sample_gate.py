"""Tests of boom_tools.live_view.SampleGate: which poll of the live view offers a sample."""

from __future__ import annotations

from boom_tools.live_view import COHERENCE_POLLS, SampleGate

MS = 1_000_000
PERIOD = 20 * MS  # 50 Hz


def test_a_new_due_trigger_stamp_is_offered_once() -> None:
    g = SampleGate(PERIOD, coherent=True)
    assert g.last_ns == -1
    assert g.offer(100 * MS, [100 * MS])
    assert g.last_ns == 100 * MS
    assert not g.offer(100 * MS, [100 * MS])  # the same stamp again
    assert not g.offer(110 * MS, [110 * MS])  # new, but in the same 20 ms interval
    assert g.offer(120 * MS, [120 * MS])


def test_a_lagging_topic_holds_the_sample_back_for_a_few_polls_only() -> None:
    g = SampleGate(PERIOD, coherent=True)
    assert g.offer(100 * MS, [100 * MS])
    # the trigger of the next interval is there, the setpoint's copy still of the last one
    held = [g.offer(120 * MS, [100 * MS, 120 * MS]) for _ in range(COHERENCE_POLLS)]
    assert held == [False] * COHERENCE_POLLS and g.waits == COHERENCE_POLLS
    assert g.offer(120 * MS, [100 * MS, 120 * MS])  # a topic that stopped does not stop it
    # a copy stamped a little earlier within the same interval is not late
    assert g.offer(141 * MS, [140 * MS])
    assert g.waits == COHERENCE_POLLS


def test_a_sample_already_offered_is_not_waited_for_again() -> None:
    g = SampleGate(PERIOD, coherent=True)
    assert g.offer(120 * MS, [120 * MS])
    # polled again before the next trigger, with a copy of an earlier interval still newest
    # on another topic (a topic that stopped): no wait counted for a sample already sent
    assert not g.offer(120 * MS, [100 * MS])
    assert g.waits == 0


def test_the_waits_start_again_for_each_sample() -> None:
    g = SampleGate(PERIOD, coherent=True)
    for trigger in (120, 140):  # a topic stuck at 100 ms holds each new sample back again
        held = [g.offer(trigger * MS, [100 * MS]) for _ in range(COHERENCE_POLLS)]
        assert held == [False] * COHERENCE_POLLS
        assert g.offer(trigger * MS, [100 * MS])
    assert g.waits == 2 * COHERENCE_POLLS


def test_the_lagging_topic_arriving_releases_the_sample_at_once() -> None:
    g = SampleGate(PERIOD, coherent=True)
    assert not g.offer(120 * MS, [100 * MS])
    assert g.offer(120 * MS, [120 * MS])
    assert g.waits == 1


def test_without_coherence_or_with_the_view_off_nothing_waits() -> None:
    g = SampleGate(PERIOD, coherent=False)
    assert g.offer(120 * MS, [100 * MS]) and g.waits == 0
    off = SampleGate(0, coherent=True)
    assert not off.offer(120 * MS, [100 * MS]) and off.waits == 0


def test_stamps_that_go_back_restart_the_stream() -> None:
    g = SampleGate(PERIOD, coherent=True)
    assert g.offer(500 * MS, [500 * MS])
    assert g.offer(0, [0])  # a bag played again
