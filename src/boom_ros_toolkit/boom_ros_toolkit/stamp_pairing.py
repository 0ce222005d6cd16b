"""Pair messages of several topics that belong to one control period (same header.stamp).

Lockstep start-up: the plant republishes its first sample until the chain answers, because
DDS discovery may not have matched every link when the first messages go out. So every node
must be idempotent per period: a period that was already completed is not computed again;
instead ``on_repeat`` is called so the node can republish its cached output for it (a message
lost downstream during discovery is then delivered). Periods older than the last completed
one are dropped. After a backward jump of the clock (a looping replay: the same stamps come
again) the node calls ``LiveSlotPairer.restart``, which forgets the periods so that the
earlier stamps are accepted again.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

__all__ = ["LiveSlotPairer", "StampPairer", "stamp_ns", "time_ns"]


def time_ns(t: Any) -> int:
    """A builtin_interfaces/Time in nanoseconds."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def stamp_ns(msg: Any) -> int:
    """header.stamp of a message in nanoseconds."""
    return time_ns(msg.header.stamp)


class StampPairer:
    """Pairs the messages of one period (same stamp) across the input slots.

    Calls ``on_complete(*msgs)`` once per period when every input slot holds a message with
    that period's stamp.

    Args:
        n_inputs: Number of input slots (topics).
        on_complete: Called with one message per slot, in slot order.
        on_repeat: Called when a message of the last completed period arrives again.
        max_pending: Incomplete periods kept at most; older ones are dropped and counted.
    """

    def __init__(
        self,
        n_inputs: int,
        on_complete: Callable[..., None],
        on_repeat: Callable[[], None] | None = None,
        max_pending: int = 8,
    ) -> None:
        self._n = n_inputs
        self._cb = on_complete
        self._repeat = on_repeat
        self._pending: dict[int, list[Any]] = {}
        self._max = max_pending
        self._last = -1
        self.dropped = 0
        self.completed = 0
        self.repeats = 0

    def put(self, slot: int, msg: Any) -> None:
        """Add a message for input ``slot``."""
        key = stamp_ns(msg)
        if key <= self._last:
            if key == self._last and self._repeat is not None:
                self.repeats += 1
                self._repeat()
            else:
                self.dropped += 1
            return
        entry = self._pending.get(key)
        if entry is None:
            entry = [None] * self._n
            self._pending[key] = entry
            if len(self._pending) > self._max:
                oldest = min(self._pending)
                del self._pending[oldest]
                self.dropped += 1
                if oldest == key:
                    return
        entry[slot] = msg
        if all(m is not None for m in entry):
            for old in [k for k in self._pending if k < key]:
                del self._pending[old]
                self.dropped += 1
            del self._pending[key]
            self._last = key
            self.completed += 1
            self._cb(*entry)


class LiveSlotPairer:
    """Like StampPairer, but a period also completes without the inputs that went silent.

    For N sensors of which some may stop publishing (a cable fault, a crashed driver). An
    input is *live* until it misses a period; a period completes, in stamp order, as soon as
    every live input has delivered, and ``on_complete(stamp_ns, msgs)`` gets None for the
    missing ones. An input is marked not live when

    - a period has waited longer than ``timeout_s`` of wall time for it (lockstep: the plant
      waits for the chain, so only a wall-clock bound can end the wait; measured on
      ``clock``, default time.monotonic: it decides *when* the period completes, and the
      outcome does not depend on it unless a live input's message arrives more than
      ``timeout_s`` after its siblings), or
    - more than ``max_pending`` periods are waiting (real time: newer periods keep coming);

    a period missing an input that already delivered a newer period completes at once (per
    topic, reliable DDS delivers in order, so the old message is lost). Any message makes its
    input live again; one that arrives for a period already completed without it is counted
    in ``late`` and not used. Start-up: until one period has completed with every input,
    nothing completes partially (all sensors must report once, and the plant's start-up
    republication is handled as in StampPairer: a repeat of the last completed period calls
    ``on_repeat``).
    """

    def __init__(
        self,
        n_inputs: int,
        on_complete: Callable[[int, list[Any]], None],
        on_repeat: Callable[[], None] | None = None,
        timeout_s: float = 0.25,
        max_pending: int = 8,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._n = n_inputs
        self._cb = on_complete
        self._repeat = on_repeat
        self.timeout_s = timeout_s
        self._max = max_pending
        self._clock = clock
        self._pending: dict[int, tuple[list[Any], float]] = {}
        self.dropped = self.completed = self.repeats = self.partial = self.late = 0
        self.restart()

    def put(self, slot: int, msg: Any) -> None:
        """Add a message for input ``slot``."""
        key = stamp_ns(msg)
        self.live[slot] = True
        if key <= self._last:
            if key == self._last and slot in self._last_slots:
                self.repeats += 1
                if self._repeat is not None:
                    self._repeat()
            elif key == self._last:
                self.late += 1
            else:
                self.dropped += 1
            return
        self._newest[slot] = max(self._newest[slot], key)
        entry = self._pending.get(key)
        if entry is None:
            entry = ([None] * self._n, self._clock())
            self._pending[key] = entry
        entry[0][slot] = msg
        self._settle()

    def restart(self) -> None:
        """Forget every period, as at construction; the counters go on.

        For a backward clock jump (a looping replay): the stamps start again from an earlier
        time, and every one of them is at or below the last completed period. The periods
        still waiting are dropped (counted in ``dropped``); start-up begins again (every input
        must report once before a period completes without one).
        """
        self.dropped += len(self._pending)
        self._pending.clear()
        self._last = -1
        self._last_slots: set[int] = set()
        self._newest = [-1] * self._n
        self.live = [True] * self._n
        self.started = False

    def check_timeout(self) -> None:
        """Call periodically: ends the wait of the oldest period after ``timeout_s``."""
        if not self.started or not self._pending:
            return
        key = min(self._pending)
        msgs, since = self._pending[key]
        if self._clock() - since > self.timeout_s:
            for i, m in enumerate(msgs):
                if m is None:
                    self.live[i] = False
            self._settle()

    def _settle(self) -> None:
        while self._pending:
            key = min(self._pending)
            msgs, _ = self._pending[key]
            missing = [i for i, m in enumerate(msgs) if m is None]
            if not missing:
                self._finish(key)
                continue
            if not self.started:
                newer_complete = any(all(m is not None for m in e[0])
                                     for k, e in self._pending.items() if k > key)
                if newer_complete or len(self._pending) > self._max:
                    del self._pending[key]
                    self.dropped += 1
                    continue
                return
            if all(not self.live[i] or self._newest[i] > key for i in missing):
                self._finish(key)
            elif len(self._pending) > self._max:
                for i in missing:
                    self.live[i] = False
                self._finish(key)
            else:
                return

    def _finish(self, key: int) -> None:
        msgs, _ = self._pending.pop(key)
        present = {i for i, m in enumerate(msgs) if m is not None}
        if len(present) == self._n:
            self.started = True
        else:
            self.partial += 1
        self._last, self._last_slots = key, present
        self.completed += 1
        self._cb(key, msgs)
