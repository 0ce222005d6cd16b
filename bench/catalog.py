"""The benchmarks, their standard commands and the targets their figures are measured against.

One entry per ``make bench-<name>``. ``standard`` entries are what ``make bench`` runs. A target
is taken from what the docs say the benchmark measures against (``source``); a figure without
one is reported, not judged. A target compares one statistic of the figure's samples (the
median unless ``on`` says otherwise) with a number, or with the median of another figure of
the same result (``ref``: e.g. the A/A spread of the same runs).

Not here, since they are no benchmarks: ``bench.profiling.profile_graph`` (where a lockstep
period goes, under cProfile), ``bench.analysis.live_view_pool`` (paired and pooled figures of
saved live-view results) and ``bench.analysis.imc_floor`` (the roll error floor of the IMC
setpoint, from the model). ``bench.topic_load`` is the load generator of ``bench-record``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["BENCHMARKS", "OPS", "Benchmark", "Target", "benchmark", "standard_set"]

OPS = {">=": "≥", "<=": "≤", "==": "="}
"""The comparisons a target may make, and how they are printed."""

_STATISTICS = ("median", "max", "min")


@dataclass(frozen=True)
class Target:
    """What one figure is measured against.

    Args:
        op: ``>=``, ``<=`` or ``==``.
        value: The number, in the figure's unit (None with ``ref``).
        ref: Instead of a number, the key of another figure of the same result, compared by
            its median.
        on: Which statistic of the samples is compared: ``median`` (default), ``max`` (every
            sample) or ``min``.
        unit: The unit of ``value`` (the figure's).
        note: What the docs say, in a few words (printed beside the target).
        source: Where they say it.
    """

    op: str
    value: float | None = None
    ref: str | None = None
    on: str = "median"
    unit: str = ""
    note: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        if self.op not in OPS:
            raise ValueError(f"Target: op {self.op!r} is not one of {sorted(OPS)}")
        if (self.value is None) == (self.ref is None):
            raise ValueError("Target: give exactly one of value (a number) and ref (a figure)")
        if self.value is not None and not math.isfinite(self.value):
            raise ValueError(f"Target: value {self.value} must be a finite number")
        if self.on not in _STATISTICS:
            raise ValueError(f"Target: on {self.on!r} is not one of {list(_STATISTICS)}")

    def text(self, ref_text: str = "") -> str:
        """``≥ 3000 periods/s``, ``max ≤ 500 µs``; with ``ref``: ``≤ <ref_text>``."""
        on = "" if self.on == "median" else f"{self.on} "
        bound = (f"{self.value:g} {self.unit}".strip() if self.value is not None
                 else ref_text or f"the median of {self.ref}")
        return f"{on}{OPS[self.op]} {bound}"

    def met(self, measured: float, ref_value: float | None = None) -> bool:
        """Whether ``measured`` (the statistic ``on``) meets the target."""
        bound = self.value if self.ref is None else ref_value
        if bound is None:
            raise ValueError(f"Target: the figure {self.ref!r} it refers to is not in the result")
        if self.op == ">=":
            return measured >= bound
        if self.op == "<=":
            return measured <= bound
        return measured == bound

    def as_dict(self) -> dict[str, object]:
        """JSON-ready."""
        return {"op": self.op, "value": self.value, "ref": self.ref, "on": self.on,
                "unit": self.unit, "note": self.note, "source": self.source}

    @classmethod
    def from_dict(cls, d: dict[str, object]) -> Target:
        """The inverse of `as_dict`; a bad entry raises ValueError naming what is wrong."""
        try:
            value = d.get("value")
            return cls(op=str(d["op"]), value=None if value is None else float(str(value)),
                       ref=None if d.get("ref") is None else str(d["ref"]),
                       on=str(d.get("on", "median")), unit=str(d.get("unit", "")),
                       note=str(d.get("note", "")), source=str(d.get("source", "")))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"target {d!r}: needs op and value or ref ({exc})") from None


@dataclass(frozen=True)
class Benchmark:
    """One benchmark: ``make bench-<name>`` runs ``python -m <module> <args>``.

    Args:
        name: Its name (the result file is out/bench/<name>.json).
        module: The module run.
        title: One line: what it measures.
        args: The standard command's arguments (``--quick`` shortens any of them).
        standard: Part of ``make bench``.
        docs: Where the figures are discussed.
        targets: Figure key to target; figures not listed are reported.
    """

    name: str
    module: str
    title: str
    args: tuple[str, ...] = ()
    standard: bool = True
    docs: str = ""
    targets: dict[str, Target] = field(default_factory=dict)


_GRAPH = "docs/GRAPH.md"
_OFFLINE = "a Monte Carlo of 1000 plants x 60 s of test 1 in 2 minutes"

BENCHMARKS: tuple[Benchmark, ...] = (
    Benchmark(
        "offline", "bench.offline",
        "Offline simulator: one closed-loop run per controller and the vectorised batch, side "
        "by side", docs="docs/ARCHITECTURE.md (boom_sim)",
        targets={
            "batch_rtf_arc": Target(">=", 500.0, unit="x real time",
                                    note="aggregate, at N = 1000", source=_OFFLINE),
            "batch_rtf_arc_field_rig": Target(
                ">=", 500.0, unit="x real time", note="every real-rig effect on, N = 1000",
                source="the rig issue: 1000 plants x 60 s of test 1 in 2 minutes"),
            "batch_rtf_arc_field_rig_jobs": Target(
                ">=", 500.0, unit="x real time",
                note="every real-rig effect on, N = 1000, one process per core",
                source="the rig issue: 1000 plants x 60 s of test 1 in 2 minutes on this "
                       "2-core machine"),
        }),
    Benchmark(
        "graph", "bench.graph",
        "Node graph: lockstep speed, real-time timer lateness, missed deadlines and late "
        "commands, with this machine's floors measured in the same run", docs=_GRAPH,
        targets={
            "lockstep_bus": Target(">=", 3000.0, unit="periods/s", note="1.5x real time",
                                   source=_GRAPH),
            "lockstep_per_node": Target(">=", 2000.0, unit="periods/s", note="1x real time",
                                        source=_GRAPH),
            "rt_bus_2khz_idle_p99_us": Target("<=", 200.0, unit="µs", note="2 kHz, one process",
                                              source=_GRAPH),
            "rt_bus_2khz_idle_missed_pct": Target("<=", 0.1, unit="%",
                                                  note="2 kHz, one process", source=_GRAPH),
        }),
    Benchmark(
        "floor", "bench.floor",
        "What this machine gives a loop that does no work: a sleep loop, a bare rclpy timer, "
        "a ring of processes passing one message", args=("--duration-s", "20"),
        standard=False, docs=_GRAPH),
    Benchmark(
        "record", "bench.record",
        "Recorder against the graph's reliable topics at 2 kHz from a load generator of its "
        "own: published against recorded per topic", args=("--source", "load", "--duration-s",
                                                           "60"),
        docs="docs/RECORDING.md",
        targets={
            key: Target("==", 0.0, on="max", unit=unit, note="recorded = published on every "
                        "reliable topic at 2 kHz for 60 s", source="docs/RECORDING.md")
            for key, unit in (("lost", "messages"), ("topics_differing", "topics"))
        }),
    Benchmark(
        "record-graph", "bench.record",
        "Recorder against the real-time graph in one process (which does not reach 2 kHz here: "
        "not the recorder's target)", args=("--source", "graph", "--duration-s", "60"),
        standard=False, docs="docs/RECORDING.md"),
    Benchmark(
        "live-view", "bench.live_view",
        "Control-loop timing with and without the live view as its own process, against an "
        "A/A control", args=("--view", "process", "--reads", "copies", "--control",
                             "--repeats", "18", "--duration-s", "20", "--graph-cpus", "0",
                             "--view-cpus", "1"),
        docs="docs/LIVE_VIEW.md",
        targets={
            "view_copies_minus_mean_without_cpu_us": Target(
                "<=", ref="aa_abs_diff_cpu_us", note="must not slow the control loop: within "
                "the run-to-run spread", source="docs/LIVE_VIEW.md"),
            "view_copies_minus_mean_without_missed_pts": Target(
                "<=", ref="aa_abs_diff_missed_pts", note="missed deadlines not changed beyond "
                "run-to-run noise", source="docs/LIVE_VIEW.md"),
        }),
    Benchmark(
        "live-view-inprocess", "bench.live_view",
        "Control-loop timing with and without the live view in the graph's own process",
        args=("--view", "inprocess", "--repeats", "2", "--duration-s", "30"), standard=False,
        docs="docs/LIVE_VIEW.md"),
    Benchmark(
        "view-copies", "bench.view_copies",
        "What the live view's copies cost the graph's own thread, lockstep, per call",
        args=("--rounds", "4", "--duration-s", "5"), docs="docs/LIVE_VIEW.md"),
    Benchmark(
        "watchdog", "bench.watchdog",
        "Valve driver watchdog: trip, valve write and null output after a missed command "
        "deadline, real time", args=("--trials", "30"), docs="docs/DRIVERS.md",
        targets={
            "null_us": Target("<=", 500.0, on="max", unit="µs", note="the null within one control "
                              "period (0.5 ms) after the deadline, every trial",
                              source="docs/DRIVERS.md, bench/watchdog.py"),
        }),
    Benchmark(
        "watchdog-callbacks", "bench.watchdog",
        "Valve driver: the cost of its callback bodies per period (called directly)",
        args=("--callbacks",), docs="docs/DRIVERS.md"),
)
"""Every benchmark, in the order ``make bench`` runs and docs/RESULTS.md lists them."""


def benchmark(name: str) -> Benchmark:
    """The entry called ``name``; ValueError naming the names there are."""
    for b in BENCHMARKS:
        if b.name == name:
            return b
    raise ValueError(f"no benchmark {name!r}; there are: {', '.join(b.name for b in BENCHMARKS)}")


def standard_set() -> list[Benchmark]:
    """What ``make bench`` runs."""
    return [b for b in BENCHMARKS if b.standard]
