"""ROS domain ids for the tests that start graphs: a private range per pytest run.

``BOOM_TEST_DOMAIN_BASE`` (default 120) moves the range, so that two test runs on one machine
(two checkouts, two terminals) do not discover each other's nodes. Each test file takes ids
from its own slice of 10 so that files do not share one either.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterator

BASE = int(os.environ.get("BOOM_TEST_DOMAIN_BASE", "120"))

def domain_ids(offset: int) -> Iterator[int]:
    """Domain ids BASE+offset, BASE+offset+1, ... (ROS allows 0..232 with Fast DDS)."""
    start = BASE + offset
    if not 0 <= start <= 222:
        raise ValueError(f"BOOM_TEST_DOMAIN_BASE + {offset} = {start}: must be within 0..222")
    return itertools.count(start)
