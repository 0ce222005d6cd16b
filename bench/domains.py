"""ROS domain ids for the benchmarks, each locked while a benchmark uses it.

The benchmarks run graphs on ids below the tests' (``BOOM_TEST_DOMAIN_BASE``, 100) and above
``boom_graph --domain-id auto``'s (1 to 29). Every id is taken with the machine-wide lock of
`boom_ros_toolkit.domain_lock` before a node starts on it, so a benchmark never meets another
run's nodes (a test session, ``make demo``, a second benchmark): `Domains` skips ids another run
holds, and `lock_given` refuses a ``--domain-id`` that is in use.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable

from boom_ros_toolkit.domain_lock import DomainBusyError, DomainLocks, free_domain

__all__ = ["Domains", "lock_given"]


class Domains:
    """An endless source of free, locked domain ids from ``ids`` (in turn).

    ``next()`` releases the id it gave last and locks the next free one: one id in use at a
    time, as the benchmarks run one graph after another.
    """

    def __init__(self, ids: Iterable[int]) -> None:
        self._ids = list(ids)
        self._next = 0
        self._locks = DomainLocks()

    def __iter__(self) -> Domains:
        return self

    def __next__(self) -> int:
        self._locks.release()
        ids = self._ids[self._next:] + self._ids[:self._next]
        got = free_domain(self._locks, ids)
        self._next = (self._ids.index(got) + 1) % len(self._ids)
        return got


_HELD = DomainLocks()


def lock_given(domain_id: int, what: str) -> None:
    """Lock a benchmark's ``--domain-id`` for the rest of the process, or exit 2 naming why."""
    try:
        _HELD.lock(domain_id, what)
    except DomainBusyError as exc:
        print(f"{what}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
