"""What the live view's /view copies cost the graph's own thread. Not a test: numbers.

    .venv/bin/python -m bench.view_copies [--rounds 4] [--duration-s 5] [--quick]

The whole graph in lockstep in this process (one EventsExecutor, the in-process bus, paper
test 1 with the ARC), once without a reader of the copies and once with an idle one: a node in
the same context subscribing every ``<topic>/view`` (boom_msgs/ViewBatch, best effort, keep
last 64) that no executor spins, so it costs the graph nothing but its being matched. The two
alternate within each round (the order swapped every round). With a reader the nodes take the
50 Hz samples' numbers (boom_ros_toolkit.decimation.VIEW_FIELDS: read from the messages they
publish anyway, or, for the status, the platform motion and the truth, which nobody else reads
here, given without building a message) and publish one batch per 0.2 s of stamp time.
Printed per run: periods per second, the executor thread's CPU per period, batches sent and
M_e; then the figures: each per round (samples), the copies' cost as with minus without per
round (paired, bench.stats) and, from one more run with a reader, where the
time goes: the copy path (``ViewedPublisher.add_view``, every sample, which includes
``_send_batch``), the batch sends alone, the controller's status (``ControllerNode._status``,
100 Hz: the copy's θ̂ at 50 Hz, the message only for a reader) and the plant's platform motion
(``PlantSimNode._publish_platform``, 100 Hz: the moving DOFs sampled for the copy; test 1's
platform only rolls, so none but the roll, which the rig has), each
timed per call with ``time.perf_counter`` around the method (a wrapper adds about 0.3 us a
call). No target of its own (reported): the target of the live view is measured in real
time by bench.live_view.

This is the graph's side only, with no other process: the real-time cost with the view as
its own process is bench.live_view (docs/LIVE_VIEW.md). ``--quick``: one round of 0.5 s runs.
"""

from __future__ import annotations

import collections
import itertools
import os
import sys
import time
from collections.abc import Callable
from typing import Any

from bench import stats
from bench.machine import ROOT
from bench.result import Record, parse, parser

TC1 = str(ROOT / "scenarios" / "paper_tc1.yaml")
_DOMAINS = itertools.cycle(range(90, 100))


def run(duration_s: float, with_reader: bool) -> dict[str, float]:
    """One lockstep run of ``duration_s`` of test 1; the idle reader of the copies or not."""
    import rclpy
    from rclpy.qos import QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

    from boom_bringup.ros_graph import Graph
    from boom_msgs.msg import ViewBatch
    from boom_tools.live_view import view_topics

    graph = Graph(ROOT / "config", {"controller": {"controller": "arc"},
                                    "plant_sim": {"scenario": TC1, "duration_s": duration_s}},
                  domain_id=next(_DOMAINS))
    reader = None
    try:
        if with_reader:
            reader = rclpy.create_node("idle_view", context=graph.context)
            qos = QoSProfile(reliability=QoSReliabilityPolicy.BEST_EFFORT,
                             history=QoSHistoryPolicy.KEEP_LAST, depth=64)
            for topic in view_topics("all", True):
                reader.create_subscription(ViewBatch, topic, _unused, qos)
        wall0, cpu0 = time.perf_counter(), time.thread_time()
        graph.spin_until(lambda: False, max_spins=50_000_000)
        wall, cpu = time.perf_counter() - wall0, time.thread_time() - cpu0
        plant, n = graph.plant, graph.nodes
        periods = plant.stats.periods
        copies = [plant.pub_truth, plant.pub_state, plant.pub_platform,
                  n["roll_estimator"]._pub, n["setpoint"].pub, n["valve_driver"]._pub,
                  n["controller"].pub_status]
        return {"periods_per_s": periods / wall, "cpu_us_per_period": 1e6 * cpu / periods,
                "batches": sum(p.view_batches for p in copies), "periods": periods,
                "Me_deg": plant.metrics()["Me_deg"]}
    finally:
        if reader is not None:
            reader.destroy_node()
        graph.close()


def _unused(_: Any) -> None:
    """Callback of the idle reader; never called (no executor spins it)."""


def timed(targets: list[tuple[Any, str]], duration_s: float) -> dict[str, tuple[int, float]]:
    """One run with a reader, each (class, method) of ``targets`` timed per call."""
    acc: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0.0])
    saved = [(cls, name, getattr(cls, name)) for cls, name in targets]

    def wrap(name: str, f: Callable[..., Any]) -> Callable[..., Any]:
        def timed_call(*a: Any, **k: Any) -> Any:
            t = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                acc[name][0] += 1
                acc[name][1] += time.perf_counter() - t
        return timed_call

    try:
        for cls, name, f in saved:
            setattr(cls, name, wrap(f"{cls.__name__}.{name}", f))
        m = run(duration_s, True)
    finally:
        for cls, name, f in saved:
            setattr(cls, name, f)
    return {k: (int(n), t / m["periods"]) for k, (n, t) in acc.items()}


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    ap = parser("bench.view_copies", __doc__)
    ap.add_argument("--rounds", type=int, default=4, help="alternated pairs of runs")
    ap.add_argument("--duration-s", type=float, default=5.0, help="simulated time per run, s")
    args, argv = parse(ap, argv, {"rounds": 1, "duration_s": 0.5})
    if args.rounds < 1 or not args.duration_s > 0:
        ap.error("--rounds >= 1 and --duration-s > 0")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    rec = Record("view-copies", "bench.view_copies", argv, args)
    res: dict[bool, list[dict[str, float]]] = {False: [], True: []}
    for r in range(args.rounds):
        for with_reader in ((False, True) if r % 2 == 0 else (True, False)):
            m = run(args.duration_s, with_reader)
            res[with_reader].append(m)
            print(f"[{r + 1}] {'with' if with_reader else 'without'} an idle reader of the "
                  f"copies: {m['periods_per_s']:.0f} periods/s, executor CPU "
                  f"{m['cpu_us_per_period']:.1f} us per period, {m['batches']:.0f} batches, "
                  f"M_e {m['Me_deg']:.6f} deg", flush=True)
    rec.raw["runs"] = {"without": res[False], "with": res[True]}
    rate = {w: [m["periods_per_s"] for m in ms] for w, ms in res.items()}
    cpu = {w: [m["cpu_us_per_period"] for m in ms] for w, ms in res.items()}
    for w, name in ((False, "without"), (True, "with")):
        rec.add(f"{name}_periods_per_s", f"lockstep, {name} an idle reader of the copies",
                "periods/s", rate[w])
        rec.add(f"{name}_cpu_us", f"{name} a reader: executor CPU per period", "µs", cpu[w])
    rec.add("copies_cost_us", "the copies' cost: with minus without, per round", "µs",
            stats.paired_differences(cpu[True], cpu[False]))
    rec.add("periods_ratio", "periods per second, with over without, per round", "x",
            stats.paired_ratios(rate[True], rate[False]))
    from boom_arc_controller.controller_node import ControllerNode
    from boom_plant_sim.plant_sim_node import PlantSimNode
    from boom_ros_toolkit.ros_view import ViewedPublisher

    split = timed([(ViewedPublisher, "add_view"), (ViewedPublisher, "_send_batch"),
                   (ControllerNode, "_status"), (PlantSimNode, "_publish_platform")],
                  args.duration_s)
    rec.raw["timed"] = split
    print("where it goes (one more run with the reader, per call and per period):")
    for name, (calls, s_per_period) in sorted(split.items()):
        per_call_us = 1e6 * s_per_period * res[True][0]["periods"] / max(calls, 1)
        print(f"  {name}: {calls} calls, {per_call_us:.1f} us a call, "
              f"{1e6 * s_per_period:.2f} us per period", flush=True)
        key = name.replace(".", "_").replace("__", "_").lower()
        rec.add(f"{key}_us_per_call", f"{name}, timed: per call", "µs", [per_call_us])
        rec.add(f"{key}_us_per_period", f"{name}, timed: per period", "µs",
                [1e6 * s_per_period])
    return rec.finish(args.out, args.fail_on_miss)


if __name__ == "__main__":
    sys.exit(main())
