"""The live view without ROS and without rerun: entity paths, decimation, thread.

The parts of the rerun_view node that need neither: the entity paths, the topics it reads and
the background logging thread (its parameter schema is boom_tools.rerun_view_params, the stamp
decimation boom_ros_toolkit.decimation).

The rerun_view node (rerun_view_node.py) only queues what its polls take: the /view copies'
samples (numbers by field) or, for a replayed bag, the topics' serialized messages; when a
sample is due (at most ``rate_hz`` per second of stamp time) it offers it with the other
topics' joined samples to a :class:`BackgroundLogger`. That thread converts them, batches
``batch_size`` samples and hands each batch to the rerun adapter. The queue between the
two is bounded: when the thread falls behind, samples are dropped and counted, the executor is
never blocked.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from boom_ros_toolkit.decimation import VIEW_SUFFIX, GridDecimator
from boom_tools.rerun_view_params import SOURCES
from boom_tools.traces import PLATFORM_DOFS, Channel

__all__ = [
    "COHERENCE_POLLS",
    "CONTROL_RATE",
    "SCENE_PATHS",
    "SERIES_PATHS",
    "BackgroundLogger",
    "LiveSample",
    "SampleGate",
    "samples_to_channels",
    "view_topics",
]

CONTROL_RATE = frozenset(("/sim/truth", "/boom/roll", "/boom/cylinder/state",
                          "/boom/cylinder/setpoint", "/boom/valve/applied"))
"""The 2 kHz topics: a due sample waits for their messages of its interval (SampleGate). Not
/boom/controller/status and /platform/motion: their rates (status_every, platform_every) may
be below the view's, and a sample would then wait on every poll."""

def view_topics(sources: str, decimated: bool) -> dict[str, str]:
    """Topic to subscribe -> the graph topic it stands for, for a ``sources`` set.

    The publisher of every topic of ``SOURCES`` also sends a decimated copy on
    ``<topic>/view`` (boom_ros_toolkit.ros_view, ``view_rate_hz`` of each node; the 100 Hz status
    and platform motion too, which the view would otherwise read at twice the rate it logs).
    With ``decimated`` every topic is read from its ``/view`` copy, so the view reads no
    2 kHz topic and, at the default rates (its ``rate_hz`` and the nodes' ``view_rate_hz``
    both 50 Hz), nothing faster than it logs; without (a replayed bag: its topics only) the
    topics are read as they are.
    """
    return {(t + VIEW_SUFFIX if decimated else t): t for t in SOURCES[sources]}

SERIES_PATHS: dict[str, str] = {
    "roll_to_target_rad": "series/roll/to_target_rad",
    "roll_measured_rad": "series/roll/measured_rad",
    "stroke_m": "series/cylinder/position_m",
    "setpoint_m": "series/cylinder/setpoint_m",
    "valve_v": "series/valve/applied_v",
    "load_pressure_pa": "series/load/pressure_pa",
    "load_force_n": "series/load/force_n",
    **{f"theta_hat{i + 1}": f"series/theta_hat/theta{i + 1}" for i in range(4)},
    **{f"platform_{dof}": f"series/platform/{dof}" for dof in PLATFORM_DOFS},
}
"""Channel (boom_tools.traces names; θ̂ split in four) -> rerun entity path of its time series.
Values are logged in SI units, as on the wire."""

SCENE_PATHS = ("world/ground", "world/ground/surface", "world/platform", "world/platform/body",
               "world/platform/rod", "world/boom", "world/boom/beam", "world/boom/nozzles",
               "world/boom/sensors")
"""Entities of the 3D view (boom_tools.boom_scene)."""

TIMELINE = "sim_time"
"""The rerun timeline: the messages' header stamps (simulated time in lockstep), as durations."""

COHERENCE_POLLS = 3
"""Polls a sample of the trigger topic may wait, counted from the poll that took it, while
another control-rate topic has not reached its grid interval yet (that node's batch of the
block is on its way: in real time the nodes send their batches of one block within a
millisecond or so, a poll in between sees only some). At most 0.3 s at 10 Hz (poll_hz); a topic
that stopped delays each batch that much once, it does not slow the view."""


class SampleGate:
    """Which samples of the trigger topic the live view logs, and when (no ROS).

    A sample is logged when it is new and falls due on the view's grid (at most one per
    ``period_ns`` of stamp time, boom_ros_toolkit.decimation.GridDecimator); the other topics'
    samples of the same grid interval or earlier go with it (the rerun_view node's join).
    With ``coherent`` (the batched /view copies) a sample is held back while another
    control-rate topic's newest sample lies in an earlier grid interval than the sample's, for
    at most COHERENCE_POLLS polls from the poll that took it (`hold`). Intervals, not exact
    stamps: a copy stamped by another clock a little before the trigger is not late. Without
    ``coherent`` (the topics themselves, e.g. a replayed bag, always a period or so apart in
    real time) nothing waits.

    Args:
        period_ns: The view's grid period (1/rate_hz), 0 = log nothing.
        coherent: Wait for lagging topics (parameter ``decimated``).
    """

    def __init__(self, period_ns: int, coherent: bool) -> None:
        self.decimator = GridDecimator(period_ns)
        self.coherent = coherent
        self.waits = 0
        """Polls that held a sample back for a lagging topic."""
        self.last_ns = -1
        """Stamp of the last sample logged (ns), -1 before the first."""

    def interval(self, stamp_ns: int) -> int:
        """The grid interval of a stamp (the stamp itself while the grid is off)."""
        period = self.decimator.period_ns
        return stamp_ns // period if period else stamp_ns

    def hold(self, trigger_ns: int, others_ns: Sequence[int], polls_waited: int) -> bool:
        """Whether to hold the sample stamped ``trigger_ns`` back at this poll (counted).

        ``others_ns``: the newest stamp of each other control-rate topic that has one;
        ``polls_waited``: polls since the one that took the sample (0 at that one).
        """
        if not self.coherent or polls_waited >= COHERENCE_POLLS:
            return False
        now = self.interval(trigger_ns)
        if any(self.interval(t) < now for t in others_ns):
            self.waits += 1
            return True
        return False

    def take(self, trigger_ns: int) -> bool:
        """Whether the sample stamped ``trigger_ns`` (not held) is logged: new and due."""
        if trigger_ns == self.last_ns or not self.decimator.due(trigger_ns):
            return False
        self.last_ns = trigger_ns
        return True


@dataclass
class LiveSample:
    """One decimated sample of the graph: stamp time (s) and channel values (SI, NaN = none)."""

    t_s: float
    values: dict[str, float] = field(default_factory=dict)
    theta_hat: tuple[float, ...] = ()


def samples_to_channels(samples: Sequence[LiveSample]) -> dict[str, Channel]:
    """Columns of a batch of samples, one Channel per channel name seen (theta_hat (n, 4))."""
    t = np.array([s.t_s for s in samples], dtype=float)
    names: dict[str, None] = {}
    for s in samples:
        names.update(dict.fromkeys(s.values))
    out = {n: Channel(t, np.array([s.values.get(n, math.nan) for s in samples], dtype=float))
           for n in names}
    rows = [(s.t_s, s.theta_hat) for s in samples if len(s.theta_hat) == 4]
    if rows:
        out["theta_hat"] = Channel(np.array([r[0] for r in rows], dtype=float),
                                   np.array([r[1] for r in rows], dtype=float))
    return out


class BackgroundLogger:
    """A thread that converts offered items to samples and sends them in batches.

    Args:
        convert: Item -> LiveSample, run on the thread (e.g. deserialization).
        sink: Called on the thread with each batch of samples (e.g. the rerun adapter).
        queue_size: Bound of the queue; offer() drops and counts when it is full.
        batch_size: Samples per sink call.
        flush_after_s: A partial batch is sent after this long without a new item.
        start: Start the thread now (False: call start() later; tests fill the queue first).
    """

    def __init__(self, convert: Callable[[Any], LiveSample],
                 sink: Callable[[Sequence[LiveSample]], None], queue_size: int = 256,
                 batch_size: int = 25, flush_after_s: float = 0.5, start: bool = True) -> None:
        if queue_size < 1 or batch_size < 1 or not flush_after_s > 0:
            raise ValueError("BackgroundLogger: queue_size and batch_size >= 1, "
                             "flush_after_s > 0")
        self._q: queue.Queue[Any] = queue.Queue(maxsize=queue_size)
        self._convert = convert
        self._sink = sink
        self._batch = batch_size
        self._flush_s = flush_after_s
        self._stop = object()
        self.offered = 0
        self.dropped = 0
        self.logged = 0
        self.errors = 0
        self.first_error = ""
        self.cpu_s = 0.0
        """CPU time the thread used (s), known after close()."""
        self._thread = threading.Thread(target=self._run, name="rerun_view-logger", daemon=True)
        self._started = False
        if start:
            self.start()

    def start(self) -> None:
        """Start the thread (once)."""
        if not self._started:
            self._started = True
            self._thread.start()

    def offer(self, item: Any) -> bool:
        """Queue an item without blocking; False (and counted in dropped) when full."""
        self.offered += 1
        try:
            self._q.put_nowait(item)
        except queue.Full:
            self.dropped += 1
            return False
        return True

    def _send(self, batch: list[LiveSample]) -> None:
        try:
            self._sink(batch)
            self.logged += len(batch)
        except Exception as exc:  # never let a viewer problem take the node down
            self.errors += 1
            self.first_error = self.first_error or f"{type(exc).__name__}: {exc}"

    def _run(self) -> None:
        batch: list[LiveSample] = []
        while True:
            try:
                item = self._q.get(timeout=self._flush_s)
            except queue.Empty:
                if batch:
                    self._send(batch)
                    batch = []
                continue
            if item is self._stop:
                break
            try:
                batch.append(self._convert(item))
            except Exception as exc:
                self.errors += 1
                self.first_error = self.first_error or f"{type(exc).__name__}: {exc}"
            if len(batch) >= self._batch:
                self._send(batch)
                batch = []
        if batch:
            self._send(batch)
        self.cpu_s = time.thread_time()

    def close(self, timeout_s: float = 30.0) -> bool:
        """Send what is queued, stop the thread; False when it did not end within timeout_s."""
        if not self._started:
            self.start()
        try:
            self._q.put(self._stop, timeout=timeout_s)
        except queue.Full:
            return False
        self._thread.join(timeout_s)
        return not self._thread.is_alive()

    def counters(self) -> Mapping[str, int]:
        """offered, dropped, logged, errors."""
        return {"offered": self.offered, "dropped": self.dropped, "logged": self.logged,
                "errors": self.errors}
