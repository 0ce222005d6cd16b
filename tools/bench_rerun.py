"""Control-loop timing with and without the rerun live view (issue 4). Not a test: numbers.

    .venv/bin/python tools/bench_rerun.py [--duration-s 30] [--repeats 1] [--sources all]

The real-time graph (all five nodes in one process on one EventsExecutor, plant on its
wall-clock timer at the 0.5 ms period, paper test 1 with the ARC), run once without and once
with the rerun_view node in the same process (added to the same executor; headless, .rrd in a
temporary folder), alternating, in one run. Prints the plant's tick lateness p50/p99/max and
missed deadlines (as tools/bench_graph.py), the CPU time the executor thread spent per control
period (less sensitive to other load on the machine than the lateness), and the view's
counters (samples offered, dropped, logged), its threads' CPU time and the recording size.
The harness builds boom_plant_sim.ros_graph.Graph and adds the extra node to its executor
(ros_graph.run_in_process has no hook for an extra node). rerun and the view are imported
before the first graph: importing rerun takes about 3 s, and done between the plant's timer
start and the first spin it showed as a 150 ms stall in the first run with the view.
First it measures the one cost the view puts on the control thread directly: CPU per
publication with and without an extra keep-last-1 reader.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from rclpy.parameter import Parameter

from boom_plant_sim.ros_graph import Graph

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
TC1 = str(ROOT / "config" / "scenarios" / "paper_tc1.yaml")
_dom = itertools.count(200)


def run(duration_s: float, with_view: bool, sources: str, rate_hz: float,
        tmp: Path, mode: str = "realtime") -> dict[str, Any]:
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
                                     Parameter("rate_hz", value=rate_hz)])
            graph.executor.add_node(view)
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
            best = float("inf")
            for _ in range(3):
                c0 = time.thread_time()
                for i in range(n):
                    msg.step = i
                    pub.publish(msg)
                best = min(best, 1e6 * (time.thread_time() - c0) / n)
            return best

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration-s", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--sources", default="all", choices=("all", "truth", "measured"))
    ap.add_argument("--rate-hz", type=float, default=50.0)
    ap.add_argument("--mode", default="realtime", choices=("realtime", "lockstep"),
                    help="lockstep: periods per second and CPU per period instead of lateness")
    args = ap.parse_args()
    if args.mode == "realtime" and not 20.0 <= args.duration_s <= 60.0:
        print("bench_rerun: note: the brief's range is 20-60 s", file=sys.stderr)
    # import the view (and rerun, ~3 s) before any graph exists, so that no run pays for it
    import boom_tools.rerun_adapter
    import boom_tools.rerun_view_node  # noqa: F401

    c0, c1, c2 = publish_cost()
    print(f"publication CPU (best of 3 x 20000): {c0:.2f} us alone, {c1:.2f} us with one "
          f"keep-last-1 raw reader (+{c1 - c0:.2f}), {c2:.2f} us with two (+{c2 - c0:.2f}); "
          f"the view adds one reader to each topic of its sources", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            for with_view in (False, True):
                m = run(args.duration_s, with_view, args.sources, args.rate_hz, Path(tmp),
                        args.mode)
                label = (f"with rerun_view ({args.sources}, {args.rate_hz:g} Hz)" if with_view
                         else "without rerun_view")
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


if __name__ == "__main__":
    main()
