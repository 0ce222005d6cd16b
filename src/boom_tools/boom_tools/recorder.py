"""The recorder's bookkeeping (pure Python; node: recorder_node.py, schema: recorder_params.py).

What is recorded: the topics of ``topics`` (default: every topic of the graph, all reliable),
as the serialized bytes DDS delivered, stamped with the receive time of the node clock (wall
time, or /clock with ``use_sim_time``), as rosbag2's recorder does. The parameters of the
nodes named in ``parameters_from`` are fetched from their parameter services once and stored
in the bag's metadata (``custom_data['boom_tools.parameters']``, a params-file YAML text) so
that a replay test can rebuild the same controller.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from boom_tools.bag_io import SplitBagWriter
from boom_tools.recorder_params import parse_topics

__all__ = ["RecorderCounters", "default_bag_name", "writer_for"]


def default_bag_name(now_s: float | None = None) -> str:
    """rosbag2_YYYY_MM_DD-HH_MM_SS (UTC), ros2 bag record's default."""
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S", time.gmtime(now_s))


def writer_for(values: Mapping[str, Any], bag: Path) -> SplitBagWriter:
    """The bag writer a (valid) parameter set stands for."""
    return SplitBagWriter(
        bag, parse_topics(values["topics"]), storage=values["storage"],
        compression=values["compression"],
        max_file_bytes=int(values["max_bag_size_mb"] * 2**20),
        max_file_duration_ns=int(values["max_bag_duration_s"] * 1e9),
    )


@dataclass
class RecorderCounters:
    """Per topic: messages received (= written) and messages lost.

    Two views of a loss: ``dds_lost``, what DDS reported (message_lost events), and ``gaps``,
    missing publication sequence numbers of a topic with one publisher (this also sees what
    the recorder's own keep-last queue overwrote, which DDS does not report). A loss DDS
    reports leaves a gap too, so `lost` is the larger of the two per topic, not their sum.
    """

    received: dict[str, int] = field(default_factory=dict)
    dds_lost: dict[str, int] = field(default_factory=dict)
    gaps: dict[str, int] = field(default_factory=dict)

    @property
    def lost(self) -> dict[str, int]:
        """Topic → messages lost (see the class docstring)."""
        return {k: max(self.dds_lost.get(k, 0), self.gaps.get(k, 0)) for k in self.received}

    def sequence(self, topic: str, last: int | None, seq: int | None, single: bool) -> None:
        """A message of ``topic`` with publication sequence number ``seq`` after ``last``.

        Numbers skipped count as lost (``gaps``), but only with one publisher on the topic
        (with several, the numbers of each writer interleave) and when both are known.
        """
        if single and seq is not None and last is not None and seq > last + 1:
            self.gaps[topic] += seq - last - 1

    def summary(self) -> str:
        """One line: totals and the topics that lost messages."""
        n = sum(self.received.values())
        lost = {k: v for k, v in self.lost.items() if v}
        text = f"{n} messages on {len(self.received)} topics"
        if lost:
            text += "; lost: " + ", ".join(f"{k} {v}" for k, v in lost.items())
        else:
            text += "; no message reported lost"
        return text
