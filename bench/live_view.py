"""Control-loop timing with and without the rerun live view. Not a test: numbers.

    .venv/bin/python -m bench.live_view --view process --control [--repeats 18] \
        [--duration-s 20] [--graph-cpus 0 --view-cpus 1] [--quick]

``--view process`` (result ``live-view``): the real-time graph in this process (all five nodes
on one EventsExecutor, plant on its wall-clock timer at the 0.5 ms period, paper test 1 with
the ARC) and the view as its own process (``python -m boom_tools.rerun_view_node`` with
config/rerun_view.yaml, headless, .rrd in a temporary folder), started before the graph; the
graph spins only once the view subscribed every publisher it reads. Each repeat runs the graph
without the view and with it, in an order rotated from repeat to repeat. Per case and repeat:
the plant's tick lateness p99 and missed deadlines (as bench.graph), the CPU time the executor
thread spent per control period (less sensitive to other load on the machine than the
lateness), M_e, and the view process's CPU (/proc), wake-ups, counters (from the line it logs
when it closes) and .rrd size; first the CPU of one publication of a 2 kHz topic, alone and
with a reader of it in the view process (``decimated: false``). ``--repeats 0`` gives that
publication cost only.

``--control``: each repeat also runs the graph a second time without the view, an A/A control
for the noise of the comparison (bench.stats.aa_control): how far the two runs without the view
differ, the view's run minus the mean of both, and in how many repeats the view's run used
more executor CPU per period than both runs without it, with the chance of that many with no
effect at all (one in three a repeat). Target (docs/LIVE_VIEW.md): the view must
not slow the control loop: its cost (executor CPU per period, and missed deadlines) within the
run-to-run spread of the A/A control.

``--reads``: what the view reads: ``copies`` (its default, ``decimated: true``: the nodes' 50 Hz
``<topic>/view`` copies, also of the status and platform topics, in batches of 0.2 s of stamp
time: 35 messages a second), ``full-rate`` (``decimated: false``: the 2 kHz topics themselves
and the 100 Hz status and platform) or ``both`` (each repeat runs the view on each).

``--load DUTY`` (with ``--control``): each repeat also runs without the view but with a process
that spins DUTY of each period of ``--load-hz`` (100 Hz unless given) on the view's CPUs: what
a load of the view's size there costs the loop whatever it does, against what the view costs.
``--load-hz 800`` gives the stand-in a few more wake-ups per second than the 50 Hz view has (the
view's and the stand-in's wake-ups per second: their threads' voluntary context switches,
/proc).

``--slow-hz HZ``: each repeat also runs the view with every /view copy it reads at that rate
(the nodes' ``view_rate_hz``) and logging at it: what the view costs when it is sent fewer
messages. With ``--rate-hz`` equal to it, the other view case logs as little but is sent the
50 Hz copies: the difference is the messages alone.

``--unbatched``: each repeat also runs the view with every copy sample in a batch of its own
(the graph's ``boom_ros_toolkit.ros_view.VIEW_BATCH_S`` set to 1 ns for that run): 350 messages a
second, against the batched copies' 35, in the same runs.

``--view inprocess`` (result ``live-view-inprocess``): the rerun_view node in the graph's
process, added to the same executor (boom_bringup.ros_graph.Graph, whose executor the harness
adds the node to), alternating without and with it; first the CPU per publication with and
without one and two extra keep-last-1 readers in the same process. rerun and the view are
imported before the first graph: importing rerun takes about 3 s, and done between the plant's
timer start and the first spin it shows as a 150 ms stall in the first run with the view.

``--quick``: one repeat of 2 s runs.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

from rclpy.parameter import Parameter

from bench import stats
from bench.domains import Domains
from bench.machine import ROOT, machine_busy, proc_cpu_s, proc_wakes
from bench.result import Record, parse, parser
from boom_bringup.ros_graph import Graph
from boom_ros_toolkit.ros_params import cpu_set, pin_to_cpus

CONFIG = ROOT / "config"
TC1 = str(ROOT / "scenarios" / "paper_tc1.yaml")
_dom = Domains(range(60, 80))  # ROS domains 60-79: below the tests' 100 and up


def _start_view_process(domain_id: int, sources: str, rate_hz: float, rrd: Path,
                        nice: int = 0, decimated: bool = True,
                        cpus: str = "") -> subprocess.Popen[str]:
    """``python -m boom_tools.rerun_view_node`` headless, .rrd at `rrd`, in domain `domain_id`.

    ``nice`` > 0: the process runs at that niceness (``nice -n`` on the command line), below the
    control graph when both want a core. ``decimated``: the view's parameter of that name
    (read the nodes' 50 Hz /view copies; false: the 2 kHz topics). ``cpus``: the CPUs it may
    run on (``taskset -c``, e.g. "1"; "" = any).
    """
    return subprocess.Popen(
        (["taskset", "-c", cpus] if cpus else []) +
        (["nice", "-n", str(nice)] if nice > 0 else []) +
        [sys.executable, "-m", "boom_tools.rerun_view_node", "--ros-args", "--params-file",
         str(CONFIG / "rerun_view.yaml"), "-p", f"rrd_path:={rrd}", "-p", f"sources:={sources}",
         "-p", f"rate_hz:={rate_hz}", "-p", "viewer:=none",
         "-p", f"decimated:={'true' if decimated else 'false'}"],
        env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)), stderr=subprocess.PIPE, text=True)


LOAD = "a load like the view's"
"""--load: the label of the run with a stand-in for the view's CPU use and no view."""

_LOAD_LOOP = """
import sys, time
busy, period = float(sys.argv[1]), float(sys.argv[2])
t = time.perf_counter()
while True:
    end = t + busy
    while time.perf_counter() < end:
        pass
    t += period
    time.sleep(max(t - time.perf_counter(), 0.0))
"""


def _start_load(duty: float, cpus: str, rate_hz: float = 100.0) -> subprocess.Popen[bytes]:
    """A process that spins ``duty`` of each 1/``rate_hz`` and sleeps the rest (on ``cpus``).

    The view's CPU use, at its poll rate (100 Hz) or at a little above its wake-up rate
    (800 Hz), without DDS, rerun or the view.
    """
    period_s = 1.0 / rate_hz
    return subprocess.Popen((["taskset", "-c", cpus] if cpus else []) +
                            [sys.executable, "-c", _LOAD_LOOP, str(duty * period_s),
                             str(period_s)])


def _wait_view_matched(graph: Graph, view: subprocess.Popen[str], sources: str,
                       decimated: bool) -> float:
    """Wait (bounded, 60 s) until the view process subscribes each graph publisher it reads."""
    from boom_tools.live_view import view_topics

    topics = set(view_topics(sources, decimated))
    internal = Counter(s.topic_name for n in graph.nodes.values() for s in n.subscriptions)
    pubs = [p for n in graph.nodes.values() for p in n.publishers if p.topic_name in topics]
    t0 = time.monotonic()
    while any(p.get_subscription_count() < internal[p.topic_name] + 1 for p in pubs):
        if view.poll() is not None:
            raise RuntimeError(f"rerun_view exited ({view.returncode}): "
                               f"{view.stderr.read() if view.stderr else ''}")
        if time.monotonic() - t0 > 60.0:
            raise RuntimeError("the rerun_view process did not subscribe within 60 s")
        time.sleep(0.05)
    return time.monotonic() - t0


def _spin_to_end(graph: Graph, duration_s: float) -> dict[str, Any]:
    """Spin the graph until the plant finishes (bounded); its metrics plus the executor CPU."""
    plant = graph.plant
    start = time.perf_counter()
    cpu0 = time.thread_time()
    limit = 120.0 + 5.0 * duration_s
    while not plant.finished:
        if time.perf_counter() - start > limit:
            raise RuntimeError(f"run exceeded {limit:.0f} s")
        graph.executor.spin_once(timeout_sec=0.1)
    m = dict(plant.metrics())
    m["executor_cpu_us_per_period"] = 1e6 * (time.thread_time() - cpu0) / max(m["periods"], 1)
    return m


def run_process(duration_s: float, with_view: bool, sources: str, rate_hz: float,
                tmp: Path, nice: int = 0, decimated: bool = True,
                period_s: float = 0.0005, view_cpus: str = "",
                load_pid: int | None = None,
                slow_hz: float | None = None,
                batch_s: float | None = None) -> dict[str, Any]:
    """One real-time run of the graph in this process; the view (if any) as its own process.

    The view process is started first and the graph spins only once the view has subscribed
    every graph publisher it reads (rerun's ~3 s import is over by then). The view's CPU is
    its process's user + system time over the run (/proc), its counters come from the line it
    logs when it closes (SIGINT after the run). ``load_pid``: a stand-in load process whose
    wake-ups over the run are counted as the view's are. ``slow_hz``: every /view copy the
    view reads comes at this rate (the nodes' view_rate_hz; the topics themselves keep their
    rates) and the view logs at it. ``batch_s``: the stamp time one batch of a copy covers
    in this run's graph (boom_ros_toolkit.ros_view.VIEW_BATCH_S, read when the nodes are built).
    """
    dom = next(_dom)
    over: dict[str, dict[str, Any]] = {
        "controller": {"controller": "arc", "control_period_s": period_s},
        "setpoint": {"control_period_s": period_s},
        "plant_sim": {"scenario": TC1, "mode": "realtime", "duration_s": duration_s,
                      "control_period_s": period_s}}
    if slow_hz is not None:
        for node in ("roll_estimator", "setpoint", "controller", "valve_driver", "plant_sim"):
            over.setdefault(node, {})["view_rate_hz"] = slow_hz
        rate_hz = slow_hz
    rrd = tmp / f"view-{time.monotonic_ns()}.rrd"
    view = (_start_view_process(dom, sources, rate_hz, rrd, nice, decimated, view_cpus)
            if with_view else None)
    from boom_ros_toolkit import ros_view

    default_batch_s = ros_view.VIEW_BATCH_S
    try:
        if batch_s is not None:
            ros_view.VIEW_BATCH_S = batch_s
        graph = Graph(CONFIG, over, dom)
    finally:
        ros_view.VIEW_BATCH_S = default_batch_s
    m: dict[str, Any] = {}
    try:
        if view is not None:
            m["view_match_s"] = _wait_view_matched(graph, view, sources, decimated)
            vcpu0 = proc_cpu_s(view.pid)
        other = view.pid if view is not None else load_pid
        wakes0 = proc_wakes(other) if other is not None else 0
        busy0 = machine_busy()
        start = time.perf_counter()
        m.update(_spin_to_end(graph, duration_s))
        wall = time.perf_counter() - start
        busy1 = machine_busy()
        m["machine_busy_pct"] = 100.0 * (busy1[0] - busy0[0]) / max(busy1[1] - busy0[1], 1.0)
        m["load_avg"] = " ".join(Path("/proc/loadavg").read_text().split()[:3])
        if other is not None:
            m["other_wakes_per_s"] = (proc_wakes(other) - wakes0) / wall
        if view is not None:
            m["view_cpu_s"] = proc_cpu_s(view.pid) - vcpu0
            m["view_wall_s"] = wall
    finally:
        graph.close()
        if view is not None:
            if view.poll() is None:
                view.send_signal(signal.SIGINT)
            try:
                _, err = view.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                view.kill()
                _, err = view.communicate()
            closed = [ln for ln in err.splitlines() if "rerun view closed" in ln]
            m["view_log"] = closed[-1] if closed else err.strip()[-300:]
            m["view_counters"] = {k: int(v) for k, v in re.findall(
                r"(offered|dropped|logged|errors) (\d+)", closed[-1])} if closed else {}
            m["view_rc"] = view.returncode
            m["rrd_mb"] = rrd.stat().st_size / 1e6 if rrd.exists() else 0.0
    return m


def run(duration_s: float, with_view: bool, sources: str, rate_hz: float,
        tmp: Path, mode: str = "realtime", decimated: bool = True) -> dict[str, Any]:
    """One run of the graph here, the view (if any) on its executor (--view inprocess)."""
    graph = Graph(CONFIG, {"controller": {"controller": "arc"},
                           "plant_sim": {"scenario": TC1, "mode": mode,
                                         "duration_s": duration_s}}, next(_dom))
    view = None
    rrd = tmp / f"view-{time.monotonic_ns()}.rrd"
    try:
        if with_view:
            from boom_tools.rerun_view_node import RerunViewNode

            view = RerunViewNode(
                context=graph.context,
                cli_args=["--ros-args", "--params-file", str(CONFIG / "rerun_view.yaml")],
                parameter_overrides=[Parameter("rrd_path", value=str(rrd)),
                                     Parameter("sources", value=sources),
                                     Parameter("rate_hz", value=rate_hz),
                                     Parameter("decimated", value=decimated)])
            graph.executor.add_node(view)
        start = time.perf_counter()
        m = _spin_to_end(graph, duration_s)
        if view is not None:
            m["view"] = view.close()
            m["view_cpu_s"] = view.poll_cpu_s + view.logger.cpu_s
            m["view_wall_s"] = time.perf_counter() - start
            m["rrd_mb"] = rrd.stat().st_size / 1e6 if rrd.exists() else 0.0
        return m
    finally:
        if view is not None:
            view.destroy_node()
        graph.close()


def publish_cost(n: int = 20_000) -> tuple[float, float, float]:
    """CPU per publish (us) of a 2 kHz topic with 0, 1 and 2 extra keep-last-1 raw readers.

    The one cost the view puts on the control thread directly: each publication is delivered
    to the view's reader too (Fast DDS intra-process delivery runs in the publisher's call).
    """
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

    from boom_msgs.msg import PlantTruth

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=next(_dom))
    try:
        node = Node("bench_publisher", context=ctx)
        sampler = Node("bench_sampler", context=ctx)
        rel = QoSReliabilityPolicy.RELIABLE
        pub = node.create_publisher(PlantTruth, "/bench/truth", QoSProfile(
            reliability=rel, history=QoSHistoryPolicy.KEEP_LAST, depth=10))
        msg = PlantTruth()

        def per_publish() -> float:
            return _cpu_per_publish_us(pub, msg, n)

        out = [per_publish()]
        for k in (1, 2):
            sampler.create_subscription(PlantTruth, "/bench/truth", lambda _: None, QoSProfile(
                reliability=rel, history=QoSHistoryPolicy.KEEP_LAST, depth=1), raw=True)
            for _ in range(1000):  # in-process matching; bounded
                if pub.get_subscription_count() == k:
                    break
                time.sleep(0.001)
            out.append(per_publish())
        node.destroy_node()
        sampler.destroy_node()
        return out[0], out[1], out[2]
    finally:
        rclpy.try_shutdown(context=ctx)


def _cpu_per_publish_us(pub: Any, msg: Any, n: int, yield_every: int = 0) -> float:
    """Best of 3: this thread's CPU time per ``pub.publish(msg)`` over n publications (us).

    ``yield_every`` > 0: a ``time.sleep(0)`` every that many, so a receiver can run.
    """
    best = float("inf")
    for _ in range(3):
        c0 = time.thread_time()
        for i in range(n):
            msg.step = i
            pub.publish(msg)
            if yield_every and i % yield_every == 0:
                time.sleep(0)
        best = min(best, 1e6 * (time.thread_time() - c0) / n)
    return best


def publish_cost_remote(n: int = 20_000, view_cpus: str = "") -> tuple[float, float]:
    """CPU per publish (us) of /sim/truth alone and with the view process's reader.

    The view process (sources truth) subscribes /sim/truth keep-last-1 from another process:
    the publisher's call then goes through the DDS transport instead of intra-process delivery.
    ``view_cpus``: as `_start_view_process`.
    """
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

    from boom_msgs.msg import PlantTruth

    dom = next(_dom)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=dom)
    view = None
    try:
        node = Node("bench_publisher", context=ctx)
        pub = node.create_publisher(PlantTruth, "/sim/truth", QoSProfile(
            reliability=QoSReliabilityPolicy.RELIABLE, history=QoSHistoryPolicy.KEEP_LAST,
            depth=10))
        msg = PlantTruth()

        def per_publish() -> float:  # yields now and then: the receiving side runs
            return _cpu_per_publish_us(pub, msg, n, yield_every=10)

        alone = per_publish()
        with tempfile.TemporaryDirectory() as tmp:
            view = _start_view_process(dom, "truth", 50.0, Path(tmp) / "cost.rrd",
                                       decimated=False, cpus=view_cpus)
            t0 = time.monotonic()
            while pub.get_subscription_count() < 1:  # bounded wait for the view's reader
                if time.monotonic() - t0 > 60.0 or view.poll() is not None:
                    raise RuntimeError("the rerun_view process did not subscribe within 60 s")
                time.sleep(0.05)
            remote = per_publish()
            view.send_signal(signal.SIGINT)
            view.communicate(timeout=60)
        node.destroy_node()
        return alone, remote
    finally:
        if view is not None and view.poll() is None:
            view.kill()
            view.communicate()
        rclpy.try_shutdown(context=ctx)


READS = {"copies": True, "full-rate": False}
"""--reads: the view's ``decimated`` parameter for each choice (``both`` runs the two)."""


def _what_it_reads(sources: str, decimated: bool) -> str:
    from boom_tools.live_view import CONTROL_RATE, view_topics

    topics = view_topics(sources, decimated)
    if decimated:
        return (f"{', '.join(sorted(topics))} (the nodes' 50 Hz copies, in batches of 0.2 s: "
                f"{5 * len(topics)} messages a second)")
    fast = sorted(w for w, t in topics.items() if t in CONTROL_RATE)
    slow = sorted(w for w, t in topics.items() if t not in CONTROL_RATE)
    return f"{', '.join(fast)} (2 kHz) and {', '.join(slow)} (100 Hz)"


UNBATCHED = "view reads copies, unbatched"
"""--unbatched: the label of the run where each copy sample goes out alone (VIEW_BATCH_S 1 ns)."""

SLOW = "view reads copies, slow"
"""--slow-hz: the label of the run where every topic the view reads comes at that rate."""

CONTROL = "without, again"
"""--control: the label of the second run without the view in each repeat (an A/A control)."""


def _cases(reads: str, control: bool = False, load: bool = False,
           slow: bool = False, unbatched: bool = False) -> list[tuple[str, bool | None]]:
    """(label, decimated or None for no view) of one repeat, in the order they run."""
    views = [(r, READS[r]) for r in READS if reads in (r, "both")]
    again = [(CONTROL, None)] if control else []
    stand_in = [(LOAD, None)] if load else []
    return [("without", None), *again, *stand_in,
            *((f"view reads {r}", d) for r, d in views), *([(SLOW, True)] if slow else []),
            *([(UNBATCHED, True)] if unbatched else [])]



SLUGS = {"without": "without", CONTROL: "without_again", LOAD: "load_stand_in",
         "view reads copies": "view_copies", "view reads full-rate": "view_full_rate",
         SLOW: "view_copies_slow", UNBATCHED: "view_copies_unbatched"}
"""Case label to the key its figures are named by."""


def _print_run(rep: int, label: str, m: dict[str, Any], args: argparse.Namespace,
               with_view: bool) -> None:
    pin = f", CPUs {args.view_cpus}" if args.view_cpus else ""
    hz = args.slow_hz if label == SLOW else args.rate_hz
    what = (f"with rerun_view as its own process ({args.sources}, {hz:g} Hz, nice "
            f"{args.view_nice}{pin}, {label})" if with_view
            else f"without rerun_view, {100 * args.load:g} % of a core spun at "
                 f"{args.load_hz:g} Hz{pin} instead" if label == LOAD
            else "without rerun_view")
    extra = f"; stand-in wakes {m['other_wakes_per_s']:.0f}/s" if label == LOAD else ""
    if with_view:
        v = m["view_counters"]
        extra = (f"; view process: offered {v.get('offered')}, dropped {v.get('dropped')}, "
                 f"logged {v.get('logged')}, errors {v.get('errors')}, .rrd "
                 f"{m['rrd_mb']:.1f} MB, CPU {m['view_cpu_s']:.2f} s "
                 f"({100 * m['view_cpu_s'] / m['view_wall_s']:.1f} % of one core), wakes "
                 f"{m['other_wakes_per_s']:.0f}/s, exit {m['view_rc']}, subscribed after "
                 f"{m['view_match_s']:.1f} s")
    print(f"[{rep}] realtime {1e-3 / args.period_s:g} kHz, graph in this process, {what}: "
          f"tick lateness p50 {m['tick_lateness_p50_us']:.0f} us, p99 "
          f"{m['tick_lateness_p99_us']:.0f} us, max {m['tick_lateness_max_us']:.0f} us; missed "
          f"deadlines {m['missed_deadlines']} ({100 * m['missed_fraction']:.3f} %); M_e "
          f"{m['Me_deg']:.4f} deg; executor thread CPU {m['executor_cpu_us_per_period']:.0f} us "
          f"per period; both cores busy {m['machine_busy_pct']:.0f} %; load average "
          f"{m['load_avg']}{extra}", flush=True)
    if with_view and args.verbose:
        print(f"    view log: {m['view_log']}", flush=True)


def main_process(args: argparse.Namespace, rec: Record) -> None:
    """--view process: the graph here, the view as its own process; order rotated per repeat."""
    try:
        # the view on its CPUs, or on those this process had before it was pinned (taskset:
        # a child would otherwise inherit the graph's pinning)
        if args.view_cpus:
            cpu_set(args.view_cpus)
        elif args.graph_cpus:
            args.view_cpus = ",".join(str(c) for c in sorted(os.sched_getaffinity(0)))
        if args.graph_cpus:
            # this thread, before any rclpy context: the executor and the DDS threads made
            # later inherit it
            pin_to_cpus(args.graph_cpus)
            print(f"graph (this process) on CPUs {args.graph_cpus}, the view on "
                  f"{args.view_cpus}", flush=True)
    except ValueError as exc:
        raise SystemExit(f"bench.live_view: {exc}") from None
    alone, remote = publish_cost_remote(view_cpus=args.view_cpus)
    print(f"publication CPU of a 2 kHz topic (best of 3 x 20000): {alone:.2f} us alone, "
          f"{remote:.2f} us with a keep-last-1 reader of it in another process (the view "
          f"process with decimated:=false) (+{remote - alone:.2f})", flush=True)
    rec.add("publish_alone_us", "publication CPU of a 2 kHz topic, alone", "µs", [alone])
    rec.add("publish_remote_reader_us", "the same, with a keep-last-1 reader in the view "
            "process", "µs", [remote])
    if args.repeats < 1:
        return  # --repeats 0: the publication cost only
    cases = _cases(args.reads, args.control, args.load > 0, args.slow_hz > 0, args.unbatched)
    if args.slow_hz:
        print(f"{SLOW}: every /view copy the view reads at {args.slow_hz:g} Hz (the nodes' "
              f"view_rate_hz) and the view logging at it", flush=True)
    if args.unbatched:
        print(f"{UNBATCHED}: the same copies, each sample in a message of its own (350 "
              f"messages a second)", flush=True)
    for label, decimated in cases[1:]:
        if decimated is not None and label not in (SLOW, UNBATCHED):
            print(f"{label}: {_what_it_reads(args.sources, bool(decimated))}", flush=True)
    rows: dict[str, list[dict[str, Any]]] = {label: [] for label, _ in cases}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            turn = rep % len(cases)  # rotate the order: a drift of the machine hits each case
            for label, decimated in cases[turn:] + cases[:turn]:
                with_view = decimated is not None
                load = (_start_load(args.load, args.view_cpus, args.load_hz)
                        if label == LOAD else None)
                try:
                    m = run_process(args.duration_s, with_view, args.sources, args.rate_hz,
                                    Path(tmp), args.view_nice, bool(decimated), args.period_s,
                                    args.view_cpus, load.pid if load is not None else None,
                                    args.slow_hz if label == SLOW else None,
                                    1e-9 if label == UNBATCHED else None)
                finally:
                    if load is not None:
                        load.kill()
                        load.wait()
                rows[label].append(m)
                _print_run(rep + 1, label, m, args, with_view)
    rec.raw["runs"] = rows
    _print_table(rows, [label for label, _ in cases], args.repeats)
    _figures(rec, rows, cases, args.control)


def _print_table(rows: dict[str, list[dict[str, Any]]], labels: list[str], repeats: int) -> None:
    """Per repeat and case: missed deadlines, executor CPU per period, M_e; then the medians.

    The rows bench.analysis.live_view_pool reads back from a saved output.
    """
    def cell(ms: list[dict[str, Any]]) -> str:
        med = stats.median
        return (f"{med([100 * m['missed_fraction'] for m in ms]):.1f} %, "
                f"{med([m['executor_cpu_us_per_period'] for m in ms]):.0f} us, "
                f"{med([m['Me_deg'] for m in ms]):.4f} deg")

    print("| run | " + " | ".join(f"{c}: missed, executor CPU per period, M_e" for c in labels)
          + " |")
    print("|---" * (len(labels) + 1) + "|")
    for rep in range(repeats):
        print(f"| {rep + 1} | " + " | ".join(cell([rows[c][rep]]) for c in labels) + " |")
    print("| median | " + " | ".join(cell(rows[c]) for c in labels) + " |", flush=True)


def _figures(rec: Record, rows: dict[str, list[dict[str, Any]]],
             cases: list[tuple[str, bool | None]], control: bool) -> None:
    """The figures of --view process from the runs of each case (one per repeat)."""

    def series(label: str, key: str, scale: float = 1.0) -> list[float]:
        return [scale * m[key] for m in rows[label]]

    for label, decimated in cases:
        k = SLUGS[label]
        rec.add(f"{k}_cpu_us", f"{label}: executor CPU per period", "µs",
                series(label, "executor_cpu_us_per_period"))
        rec.add(f"{k}_missed_pct", f"{label}: missed deadlines", "%",
                series(label, "missed_fraction", 100.0))
        rec.add(f"{k}_p99_us", f"{label}: tick lateness p99", "µs",
                series(label, "tick_lateness_p99_us"))
        rec.add(f"{k}_Me_deg", f"{label}: M_e", "deg", series(label, "Me_deg"))
        if decimated is not None:
            rec.add(f"{k}_view_cpu_pct", f"{label}: view process CPU", "% of a core",
                    [100 * m["view_cpu_s"] / m["view_wall_s"] for m in rows[label]])
            rec.add(f"{k}_view_dropped", f"{label}: samples the view dropped", "samples",
                    [m["view_counters"].get("dropped", 0) for m in rows[label]])
    for label, _ in cases[1:]:
        k = SLUGS[label]
        rec.add(f"{k}_minus_without_cpu_us", f"{label} minus without, per repeat: executor "
                "CPU per period", "µs", stats.paired_differences(
                    series(label, "executor_cpu_us_per_period"),
                    series("without", "executor_cpu_us_per_period")))
        rec.add(f"{k}_minus_without_missed_pts", f"{label} minus without, per repeat: missed "
                "deadlines", "points", stats.paired_differences(
                    series(label, "missed_fraction", 100.0),
                    series("without", "missed_fraction", 100.0)))
    if not control:
        return
    for key, unit, scale, what in (("executor_cpu_us_per_period", "µs", 1.0, "cpu_us"),
                                   ("missed_fraction", "points", 100.0, "missed_pts")):
        w, a = series("without", key, scale), series(CONTROL, key, scale)
        name = "executor CPU per period" if what == "cpu_us" else "missed deadlines"
        rec.add(f"aa_abs_diff_{what}", f"A/A spread (two runs without the view): {name}", unit,
                [abs(y - x) for x, y in zip(w, a, strict=True)])
        for label, _ in cases:
            if label in ("without", CONTROL):
                continue
            aa = stats.aa_control(w, a, series(label, key, scale))
            k = SLUGS[label]
            rec.add(f"{k}_minus_mean_without_{what}", f"{label} minus the mean of both runs "
                    f"without: {name}", unit, aa.minus_mean_without)
            if what == "cpu_us":
                rec.add(f"{k}_above_both", f"{label}: repeats with executor CPU above both "
                        f"runs without (of {aa.n})", "repeats", [aa.above_both])
                rec.add(f"{k}_above_both_chance", f"{label}: chance of that many with no "
                        "effect (p = 1/3 a repeat)", "", [aa.above_both_chance])
                print(f"{label}: executor CPU above both runs without the view in "
                      f"{aa.above_both} of {aa.n} repeats (chance of {aa.above_both} or more "
                      f"with no effect: {aa.above_both_chance:.3f}); minus the mean of both, "
                      f"median {stats.median(aa.minus_mean_without):+.1f} us; A/A median "
                      f"{stats.median(aa.aa_abs_diff):.1f} us", flush=True)


def main_inprocess(args: argparse.Namespace, rec: Record) -> None:
    """--view inprocess: the view on the graph's executor, alternating without and with it."""
    if args.reads == "both":
        raise SystemExit("bench.live_view: --reads both needs --view process")
    # import the view (and rerun, ~3 s) before any graph exists, so that no run pays for it
    import boom_tools.rerun_adapter
    import boom_tools.rerun_view_node  # noqa: F401

    c0, c1, c2 = publish_cost()
    print(f"publication CPU (best of 3 x 20000): {c0:.2f} us alone, {c1:.2f} us with one "
          f"keep-last-1 raw reader (+{c1 - c0:.2f}), {c2:.2f} us with two (+{c2 - c0:.2f}); "
          f"the view reads {_what_it_reads(args.sources, READS[args.reads])}", flush=True)
    rec.add("publish_alone_us", "publication CPU of a 2 kHz topic, alone", "µs", [c0])
    rec.add("publish_one_reader_us", "the same, one keep-last-1 reader in the process", "µs",
            [c1])
    rec.add("publish_two_readers_us", "the same, two readers", "µs", [c2])
    rows: dict[bool, list[dict[str, Any]]] = {False: [], True: []}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            for with_view in (False, True):
                m = run(args.duration_s, with_view, args.sources, args.rate_hz, Path(tmp),
                        args.mode, READS[args.reads])
                rows[with_view].append(m)
                label = (f"with rerun_view ({args.sources}, {args.rate_hz:g} Hz, reads "
                         f"{args.reads})" if with_view else "without rerun_view")
                extra = ""
                if with_view:
                    v = m["view"]
                    extra = (f"; view: offered {v['offered']}, dropped {v['dropped']}, logged "
                             f"{v['logged']}, errors {v['errors']}, .rrd {m['rrd_mb']:.1f} MB, "
                             f"view threads CPU {m['view_cpu_s']:.2f} s "
                             f"({100 * m['view_cpu_s'] / m['view_wall_s']:.1f} % of one core)")
                if args.mode == "lockstep":
                    print(f"[{rep + 1}] lockstep, one process, {label}: "
                          f"{m['cycles_per_s']:.0f} periods/s; executor thread CPU "
                          f"{m['executor_cpu_us_per_period']:.0f} us per period; M_e "
                          f"{m['Me_deg']:.4f} deg{extra}", flush=True)
                    continue
                print(f"[{rep + 1}] realtime 2 kHz, one process, {label}: tick lateness p50 "
                      f"{m['tick_lateness_p50_us']:.0f} us, p99 {m['tick_lateness_p99_us']:.0f} "
                      f"us, max {m['tick_lateness_max_us']:.0f} us; missed deadlines "
                      f"{m['missed_deadlines']} ({100 * m['missed_fraction']:.3f} %); M_e "
                      f"{m['Me_deg']:.4f} deg; executor thread CPU "
                      f"{m['executor_cpu_us_per_period']:.0f} us per period{extra}", flush=True)
    rec.raw["runs"] = {"without": rows[False], "with": rows[True]}
    cpu = {w: [m["executor_cpu_us_per_period"] for m in rows[w]] for w in rows}
    mode = "lockstep" if args.mode == "lockstep" else "real time"
    for w, name in ((False, "without"), (True, "with the view in the process")):
        rec.add(f"inprocess_{'with' if w else 'without'}_cpu_us",
                f"{mode}, {name}: executor CPU per period", "µs", cpu[w])
        if args.mode == "lockstep":
            rec.add(f"inprocess_{'with' if w else 'without'}_periods_per_s",
                    f"lockstep, {name}: periods per second", "periods/s",
                    [m["cycles_per_s"] for m in rows[w]])
        else:
            rec.add(f"inprocess_{'with' if w else 'without'}_missed_pct",
                    f"real time, {name}: missed deadlines", "%",
                    [100 * m["missed_fraction"] for m in rows[w]])
    rec.add("inprocess_with_minus_without_cpu_us", "with minus without, per repeat: executor "
            "CPU per period", "µs", stats.paired_differences(cpu[True], cpu[False]))


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    ap = parser("bench.live_view", __doc__)
    ap.add_argument("--duration-s", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--sources", default="all", choices=("all", "truth", "measured"))
    ap.add_argument("--rate-hz", type=float, default=50.0)
    ap.add_argument("--mode", default="realtime", choices=("realtime", "lockstep"),
                    help="--view inprocess: lockstep gives periods per second and CPU per "
                         "period instead of lateness")
    ap.add_argument("--view", default="inprocess", choices=("inprocess", "process"),
                    help="inprocess: the view on the graph's executor; process: the view as "
                         "its own process (python -m boom_tools.rerun_view_node), realtime only")
    ap.add_argument("--view-nice", type=int, default=0,
                    help="--view process: run the view at this niceness (nice -n; 0 = as the "
                         "graph)")
    ap.add_argument("--graph-cpus", default="",
                    help="--view process: CPUs the graph (this process) may run on, e.g. 0 "
                         "(sched_setaffinity; default: any)")
    ap.add_argument("--view-cpus", default="",
                    help="--view process: CPUs the view process may run on, e.g. 1 "
                         "(taskset -c; default: any, also with --graph-cpus)")
    ap.add_argument("--control", action="store_true",
                    help="--view process: each repeat also runs a second time without the view "
                         "(an A/A control: how far two runs differ with no view at all)")
    ap.add_argument("--load", type=float, default=0.0, metavar="DUTY",
                    help="--view process --control: each repeat also runs without the view "
                         "but with a process that spins DUTY of a core (e.g. 0.05, the view's "
                         "share) at --load-hz on the view's CPUs: what any such load there costs "
                         "the loop, apart from what the view does")
    ap.add_argument("--load-hz", type=float, default=100.0, metavar="HZ",
                    help="--load: the stand-in's wake-ups per second, each followed by its "
                         "spin (100: the view's poll rate; 800: a little more than all the "
                         "50 Hz view's wake-ups)")
    ap.add_argument("--slow-hz", type=float, default=0.0, metavar="HZ",
                    help="--view process: each repeat also runs the view with every /view "
                         "copy it reads at this rate (the nodes' view_rate_hz) and logging at "
                         "it: does the view's cost follow its messages?")
    ap.add_argument("--unbatched", action="store_true",
                    help="--view process: each repeat also runs the view with every copy "
                         "sample in a batch of its own (350 messages a second) against the "
                         "batched copies (35)")
    ap.add_argument("--verbose", action="store_true", help="--view process: the view's log line")
    ap.add_argument("--period-s", type=float, default=0.0005,
                    help="--view process: control period of the real-time graph (0.0005: "
                         "2 kHz; 0.001: 1 kHz, where the one-process loop has headroom; above "
                         "the valve driver's 2 ms deadline_s every period would trip it)")
    ap.add_argument("--reads", default="copies", choices=(*READS, "both"),
                    help="copies: the view reads the nodes' 50 Hz /view copies (its default); "
                         "full-rate: the 2 kHz topics (decimated:=false); both: each repeat "
                         "runs without, with copies and with full-rate, in an order rotated "
                         "per repeat (--view process only)")
    args, argv = parse(ap, argv, {"duration_s": 2.0, "repeats": 1})
    if not 0.0 <= args.load < 1.0:
        ap.error(f"--load {args.load}: a duty in [0, 1)")
    if not 1.0 <= args.load_hz <= 10000.0:
        ap.error(f"--load-hz {args.load_hz}: a rate in [1, 10000] Hz")
    if args.slow_hz and not (0.1 <= args.slow_hz <= 50.0 and args.view == "process"):
        ap.error(f"--slow-hz {args.slow_hz}: a rate in [0.1, 50] Hz, with --view process")
    if args.load and not args.control:
        ap.error("--load needs --control (its summary compares the runs)")
    if args.view == "process" and args.mode != "realtime":
        ap.error("--view process measures the real-time graph only")
    if args.repeats < (0 if args.view == "process" else 1):
        ap.error("--repeats must be >= 1 (0 with --view process: the publication cost only)")
    if args.view == "process":
        rec = Record("live-view", "bench.live_view", argv, args)
        main_process(args, rec)
    else:
        rec = Record("live-view-inprocess", "bench.live_view", argv, args)
        main_inprocess(args, rec)
    return rec.finish(args.out, args.fail_on_miss)


if __name__ == "__main__":
    sys.exit(main())
