"""Benchmark of the recorder: every reliable topic of the graph at 2 kHz, recorded.

    .venv/bin/python -m bench.record [--source load] [--duration-s 60] [--storage mcap] \
        [--compression none] [--repeats 1] [--quick]

``--source load`` (the default; result ``record``): the recorder against bench.topic_load,
each in its own process: the graph's reliable topics with their types and QoS at the true rate
(2 kHz wall-clock schedule, about 18 200 messages/s), the rate the graph cannot reach in one
Python process on this machine. The recorder runs as its own process (``python -m
boom_tools.recorder_node`` with config/recorder.yaml), started first; the generator waits
until the recorder matched each of its publishers. After the run the recorder is given time to
write what it has queued, then stopped with SIGINT, and the bag is read back message by message
(boom_tools.bag_io.read_messages: count and distinct stamps per topic, against the metadata
count). Target (docs/RECORDING.md): recorded = published on every reliable topic, i.e. no
message lost (``lost``) and no topic that differs (``topics_differing``). Also given: the losses
the recorder itself reports (DDS-reported / sequence gaps), the generator's achieved rate and
lateness, the recorder's CPU use (user + system time, /proc) and resident memory (peak VmHWM),
the bag's size, how busy both cores were, and (in the result's raw part) the per-topic table
and a per-second timeline of the seconds with losses or generator lateness > 5 ms.

``--source graph`` (result ``record-graph``): the five graph nodes in this process on one
EventsExecutor, plant_sim in realtime mode; every ``publish`` of the graph's nodes is counted
(rclpy's Publisher.publish is wrapped here), and the plant starts only after the recorder has
matched every publisher. The graph does not reach 2 kHz here, so these figures are reported,
not measured against the target.

``--quick``: one 2 s run.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import rclpy.publisher
import yaml

from bench.domains import lock_given
from bench.machine import ROOT, load_avg, machine_busy, proc_cpu_s, proc_mem_mb
from bench.result import Record, parse, parser
from boom_ros_toolkit.ros_qos import PUBLISH_DEPTH
from boom_tools.bag_io import GRAPH_TOPICS

PUBLISHED: Counter[str] = Counter()
_original_publish = rclpy.publisher.Publisher.publish


def _counting_publish(self: Any, msg: Any) -> None:
    PUBLISHED[self.topic_name] += 1
    _original_publish(self, msg)


def _recorder_cmd(bag: Path, args: argparse.Namespace, *extra: str) -> list[str]:
    return [sys.executable, "-m", "boom_tools.recorder_node", "--ros-args", "--params-file",
            str(ROOT / "config" / "recorder.yaml"), "-p", f"bag:={bag}", "-p",
            f"storage:={args.storage}", "-p", f"compression:={args.compression}",
            *(["-p", f"queue_depth:={args.queue_depth}"] if args.queue_depth else []), *extra]


def _interp(samples: list[tuple[float, float]], t: float) -> float:
    """Linear interpolation of (time, value) samples at t (clamped to the ends)."""
    if t <= samples[0][0]:
        return samples[0][1]
    for (t0, v0), (t1, v1) in itertools.pairwise(samples):
        if t0 <= t <= t1:
            return v0 + (v1 - v0) * (t - t0) / (t1 - t0) if t1 > t0 else v1
    return samples[-1][1]


def _busy_between(busy: list[tuple[float, float, float]], a: float, b: float) -> float:
    """% of all CPUs busy between times a and b, from (time, busy, total) samples."""
    w0 = min(busy, key=lambda x: abs(x[0] - a))
    w1 = min(busy, key=lambda x: abs(x[0] - b))
    return 100.0 * (w1[1] - w0[1]) / max(w1[2] - w0[2], 1.0)


def _count_bag(bag: Path, period_ns: int
               ) -> tuple[Counter[str], Counter[str], Counter[str], dict[str, set[Any]]]:
    """Per topic: messages in the bag, distinct messages, stamps off the period grid.

    Read with the project's reader (boom_tools.bag_io.read_messages). Every stamp of the load
    is k * period and unique per topic (the four /diagnostics reports of a period share a
    stamp and differ in their bytes), so distinct = published shows every message is there,
    once.
    """
    from boom_tools.bag_io import read_messages, stamp_ns_of_cdr

    counts: Counter[str] = Counter()
    odd: Counter[str] = Counter()
    seen: dict[str, set[Any]] = {}
    for m in read_messages(bag):
        counts[m.topic] += 1
        ns = stamp_ns_of_cdr(m.data)
        if ns % period_ns:
            odd[m.topic] += 1
        seen.setdefault(m.topic, set()).add((ns, m.data) if m.topic == "/diagnostics" else ns)
    return counts, Counter({t: len(s) for t, s in seen.items()}), odd, seen


def _missing_by_second(seen: dict[str, set[Any]], published: dict[str, int], periods: int,
                       period_ns: int) -> Counter[int]:
    """Stamps of the every-period topics absent from the bag, per second of stamp time."""
    out: Counter[int] = Counter()
    per_s = 1_000_000_000 // period_ns
    for t in (t for t, n in published.items() if n == periods):
        s = seen.get(t, set())
        for k in range(periods):
            if k * period_ns not in s:
                out[k // per_s] += 1
    return out


def _bag_meta(bag: Path) -> tuple[dict[str, int], dict[str, dict[str, int]]]:
    """Message count per topic from the bag's metadata, and the recorder's loss counters."""
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    in_meta = {t["topic_metadata"]["name"]: t["message_count"]
               for t in meta["topics_with_message_count"]}
    custom = meta.get("custom_data") or {}

    def per_topic(key: str) -> dict[str, int]:
        return {k: int(v or 0) for k, _, v in (x.partition("=") for x in
                                               custom.get(key, "").split())}

    return in_meta, {"lost": per_topic("boom_tools.lost"),
                     "dds": per_topic("boom_tools.lost_reported_by_dds"),
                     "gaps": per_topic("boom_tools.lost_sequence_gaps")}


def _totals(topics: dict[str, dict[str, Any]], losses: dict[str, dict[str, int]]
            ) -> dict[str, int]:
    """Totals over the graph's topics (the result's figures).

    Published, recorded, lost (published, not in the bag), the topics that differ, and the
    recorder's own loss counts (all, DDS-reported, sequence gaps).
    """
    return {"published": sum(v["published"] for v in topics.values()),
            "recorded": sum(v["recorded"] for v in topics.values()),
            "lost": sum(max(v["published"] - v["recorded"], 0) for v in topics.values()),
            "topics_differing": sum(1 for v in topics.values() if not v["same"]),
            "lost_reported": sum(losses["lost"].values()), "dds": sum(losses["dds"].values()),
            "gaps": sum(losses["gaps"].values())}


def _bag_mib(bag: Path) -> float:
    return sum(f.stat().st_size for f in bag.iterdir()) / 2**20


def run_load(args: argparse.Namespace, tmp: Path) -> dict[str, Any]:
    """One --source load run: recorder and bench.topic_load each in its own process."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    bag = Path(args.bag) if args.bag else tmp / f"bench-{time.monotonic_ns()}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id))
    load_avg_start = load_avg()
    # no graph nodes to fetch parameters from
    rec = subprocess.Popen(_recorder_cmd(bag, args, "-p", "parameters_from:=''"), env=env,
                           stderr=subprocess.PIPE, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=args.domain_id)
    status: dict[str, str] = {}
    gen: subprocess.Popen[str] | None = None
    result_file = tmp / f"load-{time.monotonic_ns()}.json"
    try:
        probe = Node("bench_record_probe", context=ctx, start_parameter_services=False)

        def on_status(msg: Any) -> None:
            status.update({kv.key: kv.value for kv in msg.status[0].values})

        probe.create_subscription(DiagnosticArray, "/recorder/status", on_status, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(probe)
        deadline = time.monotonic() + 60.0
        while not status:  # the recorder is up and subscribed (bounded wait)
            if time.monotonic() > deadline or rec.poll() is not None:
                raise RuntimeError("no /recorder/status within 60 s")
            ex.spin_once(timeout_sec=0.1)
        # the generator waits (bounded) until the recorder matched each of its publishers
        gen = subprocess.Popen(
            [sys.executable, "-m", "bench.topic_load", "--duration-s",
             str(args.duration_s), "--rate-hz", str(args.rate_hz), "--domain-id",
             str(args.domain_id), "--wait-subscribers", "1", "--depth", str(args.publisher_depth),
             "--json", str(result_file)],
            env=env, cwd=ROOT, stderr=subprocess.PIPE, text=True)
        cpu: list[tuple[float, float]] = []
        busy: list[tuple[float, float, float]] = []
        rss_max = 0.0
        last = 0.0
        while gen.poll() is None:
            ex.spin_once(timeout_sec=0.1)
            now = time.monotonic()
            cpu.append((now, proc_cpu_s(rec.pid)))
            busy.append((now, *machine_busy()))
            if now - last > 1.0:
                last = now
                rss_max = max(rss_max, proc_mem_mb(rec.pid, "VmRSS"))
                if args.verbose:
                    print(f"recorder received {status.get('received')}, lost "
                          f"{status.get('lost')}", flush=True)
        gen_err = gen.stderr.read() if gen.stderr else ""
        if gen.returncode not in (0, 1) or not result_file.exists():
            raise RuntimeError(f"topic_load failed ({gen.returncode}): {gen_err.strip()}")
        res = json.loads(result_file.read_text())
        total = int(res["published_total"])
        # let the recorder write what it has queued: until its count reaches what was published
        # or stays put for 3 s
        settle = time.monotonic()
        seen = -1
        while time.monotonic() - settle < 3.0:
            ex.spin_once(timeout_sec=0.1)
            n = int(status.get("received", "0"))
            cpu.append((time.monotonic(), proc_cpu_s(rec.pid)))
            busy.append((time.monotonic(), *machine_busy()))
            if n >= total:
                break
            if n != seen:
                seen, settle = n, time.monotonic()
        t_done = time.monotonic()
        hwm = proc_mem_mb(rec.pid, "VmHWM")
        load_avg_end = load_avg()
        ex.shutdown()
        probe.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        if gen is not None and gen.poll() is None:
            gen.send_signal(signal.SIGINT)
            gen.wait(30)
        if rec.poll() is None:
            rec.send_signal(signal.SIGINT)
        _, err = rec.communicate(timeout=120)
    t_start, t_end = float(res["start_monotonic_s"]), float(res["end_monotonic_s"])
    rec_cpu = _interp(cpu, t_done) - _interp(cpu, t_start)
    rec_cpu_pub = _interp(cpu, t_end) - _interp(cpu, t_start)
    in_meta, losses = _bag_meta(bag)
    published: dict[str, int] = res["published"]
    period_ns = round(1e9 / args.rate_hz)
    t_read = time.monotonic()
    counts, distinct, odd, seen_stamps = _count_bag(bag, period_ns)
    t_read = time.monotonic() - t_read
    topics = {}
    for t in GRAPH_TOPICS:
        p = int(published.get(t, 0))
        topics[t] = {"published": p, "recorded": counts[t], "distinct": distinct[t],
                     "metadata": in_meta.get(t, 0), "off_grid": odd[t],
                     "lost_reported": losses["lost"].get(t, 0),
                     "dds": losses["dds"].get(t, 0), "gaps": losses["gaps"].get(t, 0),
                     "same": p == counts[t] == in_meta.get(t, 0) and distinct[t] == p
                     and not odd[t]}
    missing = _missing_by_second(seen_stamps, published, int(res["periods"]), period_ns)
    timeline = []
    for sec, late_us in enumerate(res["max_lateness_us_by_second"]):
        a, b = t_start + sec, t_start + sec + 1
        started = res["periods_started_by_wall_second"]
        row = {"second": sec, "periods_started": started[sec] if sec < len(started) else None,
               "generator_max_lateness_us": late_us,
               "recorder_cpu_pct": 100 * (_interp(cpu, b) - _interp(cpu, a)),
               "cores_busy_pct": _busy_between(busy, a, b), "missing_stamps": missing[sec]}
        if args.verbose or missing[sec] or late_us > 5000:
            timeline.append(row)
    return {"topics": topics, "generator": {k: v for k, v in res.items() if k not in (
                "max_lateness_us_by_second", "periods_started_by_wall_second")},
            **_totals(topics, losses),
            "dds_warning_lines": sum(1 for line in err.splitlines() if "DDS reports" in line),
            "recorder_cpu_s": rec_cpu_pub, "recorder_cpu_s_until_written": rec_cpu,
            "written_after_s": t_done - t_end, "wall_s": float(res["wall_s"]),
            "us_per_message": 1e6 * rec_cpu / max(total, 1), "rss_peak_mb": hwm,
            "rss_sampled_max_mb": rss_max, "bag_mib": _bag_mib(bag),
            "cores_busy_pct": _busy_between(busy, t_start, t_end), "bag_read_s": t_read,
            "load_avg": [load_avg_start, load_avg_end], "timeline": timeline,
            "recorder_last_line": err.strip().splitlines()[-1] if err.strip() else "",
            "generator_log": gen_err if args.verbose else ""}


def run_graph(args: argparse.Namespace, tmp: Path) -> dict[str, Any]:
    """One --source graph run: the five nodes here, the recorder as its own process."""
    from diagnostic_msgs.msg import DiagnosticArray

    from boom_bringup.ros_graph import Graph

    bag = Path(args.bag) if args.bag else tmp / f"bench-{time.monotonic_ns()}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id))
    rec = subprocess.Popen(_recorder_cmd(bag, args), env=env, stderr=subprocess.PIPE, text=True)
    PUBLISHED.clear()
    rclpy.publisher.Publisher.publish = _counting_publish  # type: ignore[method-assign]
    graph = Graph(ROOT / "config", {
        "plant_sim": {"scenario": str(ROOT / "scenarios" / "paper_tc1.yaml"),
                      "duration_s": args.duration_s, "mode": "realtime"}},
        domain_id=args.domain_id)
    status: dict[str, str] = {}
    try:
        probe = graph.nodes["plant_sim"]

        def on_status(msg: Any) -> None:
            status.update({kv.key: kv.value for kv in msg.status[0].values})

        probe.create_subscription(DiagnosticArray, "/recorder/status", on_status, 10)
        # the plant's timer fires only once the executor spins: first let DDS match every
        # publisher of a recorded topic with the recorder (wall-time wait, benchmark only)
        internal = Counter(s.topic_name for n in graph.nodes.values() for s in n.subscriptions)
        pubs = [p for n in graph.nodes.values() for p in n.publishers
                if p.topic_name in GRAPH_TOPICS]
        deadline = time.monotonic() + 60.0
        while any(p.get_subscription_count() < internal[p.topic_name] + 1 for p in pubs):
            if time.monotonic() > deadline or rec.poll() is not None:
                raise RuntimeError("the recorder did not match every publisher within 60 s")
            time.sleep(0.05)
        cpu0, t0 = proc_cpu_s(rec.pid), time.monotonic()
        rss_max = 0.0
        last = t0
        plant = graph.plant
        while not plant.finished:
            graph.executor.spin_once(timeout_sec=0.1)
            if time.monotonic() - last > 1.0:
                last = time.monotonic()
                rss_max = max(rss_max, proc_mem_mb(rec.pid, "VmRSS"))
                if args.verbose:
                    print(f"t = {last - t0:6.1f} s: published {sum(PUBLISHED.values())}, "
                          f"recorder: received {status.get('received')}, lost "
                          f"{status.get('lost')}, CPU {proc_cpu_s(rec.pid) - cpu0:.1f} s",
                          flush=True)
        wall = time.monotonic() - t0
        cpu = proc_cpu_s(rec.pid) - cpu0
        total = sum(PUBLISHED[t] for t in GRAPH_TOPICS)
        # let the recorder write its queue; stop when its count reaches what was published or
        # stays put for 3 s
        settle = time.monotonic()
        seen = -1
        while time.monotonic() - settle < 3.0:
            graph.executor.spin_once(timeout_sec=0.1)
            n = int(status.get("received", "0"))
            if n == total:
                break
            if n != seen:
                seen, settle = n, time.monotonic()
        hwm = proc_mem_mb(rec.pid, "VmHWM")
        metrics = plant.metrics()
    finally:
        graph.close()
        rclpy.publisher.Publisher.publish = _original_publish  # type: ignore[method-assign]
        if rec.poll() is None:
            rec.send_signal(signal.SIGINT)
        _, err = rec.communicate(timeout=60)
    recorded, losses = _bag_meta(bag)
    topics = {t: {"published": PUBLISHED[t], "recorded": recorded.get(t, 0),
                  "lost_reported": losses["lost"].get(t, 0),
                  "same": PUBLISHED[t] == recorded.get(t, 0)} for t in GRAPH_TOPICS}
    return {"topics": topics, **_totals(topics, losses), "periods": metrics["periods"],
            "missed_fraction": metrics.get("missed_fraction", 0.0), "recorder_cpu_s": cpu,
            "wall_s": wall, "rss_peak_mb": hwm, "rss_sampled_max_mb": rss_max,
            "bag_mib": _bag_mib(bag),
            "recorder_last_line": err.strip().splitlines()[-1] if err.strip() else ""}


def _print_run(i: int, r: dict[str, Any], source: str) -> None:
    print(f"[{i}] lost per topic = max(reported by DDS, publication sequence gaps); in total DDS "
          f"reported {r['dds']}, the sequence gaps show {r['gaps']}")
    print("| topic | published | recorded | lost (recorder) |")
    print("|---|---|---|---|")
    for t, v in r["topics"].items():
        print(f"| {t} | {v['published']} | {v['recorded']} | {v['lost_reported']} |"
              f"{'' if v['same'] else '  <-- differs'}")
    print(f"| total | {r['published']} | {r['recorded']} | {r['lost_reported']} |")
    if source == "load":
        g = r["generator"]
        print(f"[{i}] generator: {g['periods']} periods in {g['wall_s']:.2f} s = "
              f"{g['achieved_periods_per_s']:.1f} periods/s; lateness p99 "
              f"{g['lateness_p99_us']:.0f} us, max {g['lateness_max_us']:.0f} us; "
              f"{g['periods_late_over_1_period']} periods more than one period late; load "
              f"average {r['load_avg'][0]} at the start, {r['load_avg'][1]} at the end")
        for row in r["timeline"]:
            print(f"  {row['second']:3d} s: {row['periods_started']} periods | "
                  f"{row['generator_max_lateness_us']:9.0f} us | {row['recorder_cpu_pct']:4.0f} "
                  f"% | {row['cores_busy_pct']:4.0f} % | {row['missing_stamps']} missing")
    print(f"[{i}] recorder: CPU {r['recorder_cpu_s']:.1f} s over {r['wall_s']:.1f} s; RSS peak "
          f"{r['rss_peak_mb']:.0f} MB; bag {r['bag_mib']:.1f} MiB; "
          f"{r['recorder_last_line'] or '(recorder printed nothing)'}", flush=True)


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    ap = parser("bench.record", __doc__)
    ap.add_argument("--source", default="load", choices=("load", "graph"),
                    help="load: bench.topic_load in its own process at the true rate (default); "
                         "graph: the five nodes in this process")
    ap.add_argument("--duration-s", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=1, help="runs, one after another")
    ap.add_argument("--rate-hz", type=float, default=2000.0, help="--source load only")
    ap.add_argument("--publisher-depth", type=int, default=PUBLISH_DEPTH,
                    help=f"--source load only: the generator's publisher history depth "
                         f"(default {PUBLISH_DEPTH}, the graph's nodes')")
    ap.add_argument("--storage", default="mcap", choices=("mcap", "sqlite3"))
    ap.add_argument("--compression", default="none")
    ap.add_argument("--domain-id", type=int, default=50,
                    help="ROS domain (default 50: below the tests' 100 and up)")
    ap.add_argument("--queue-depth", type=int, default=None,
                    help="recorder queue_depth (default: config/recorder.yaml)")
    ap.add_argument("--bag", default=None,
                    help="bag folder (default: a temporary one; one run only)")
    ap.add_argument("--verbose", action="store_true",
                    help="progress every second, every second of the timeline, the logs")
    args, argv = parse(ap, argv, {"duration_s": 2.0, "repeats": 1})
    lock_given(args.domain_id, "bench.record")
    if args.repeats < 1 or not args.duration_s > 0 or (args.bag and args.repeats > 1):
        ap.error("--repeats >= 1 (1 with --bag), --duration-s > 0")
    load = args.source == "load"
    rec = Record("record" if load else "record-graph", "bench.record", argv, args)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):
            r = (run_load if load else run_graph)(args, Path(tmp))
            _print_run(i + 1, r, args.source)
            runs.append(r)
    rec.raw["runs"] = runs
    rate = f"{args.rate_hz:g} Hz" if load else "the real-time graph"
    what = f"{args.duration_s:g} s at {rate}, {args.storage}, compression {args.compression}"
    rec.add("lost", f"{what}: published but not in the bag", "messages",
            [r["lost"] for r in runs])
    rec.add("topics_differing", "topics whose recorded count differs from the published",
            "topics", [r["topics_differing"] for r in runs])
    rec.add("lost_reported", "lost, as the recorder counts it (DDS-reported or sequence gaps)",
            "messages", [r["lost_reported"] for r in runs])
    rec.add("published", "published", "messages", [r["published"] for r in runs])
    if load:
        rec.add("generator_rate", "generator: achieved rate", "periods/s",
                [r["generator"]["achieved_periods_per_s"] for r in runs])
        rec.add("generator_lateness_p99_us", "generator: lateness of the period start, p99",
                "µs", [r["generator"]["lateness_p99_us"] for r in runs])
        rec.add("us_per_message", "recorder: CPU per message", "µs",
                [r["us_per_message"] for r in runs])
        rec.add("cores_busy_pct", "both cores busy while publishing (all processes)", "%",
                [r["cores_busy_pct"] for r in runs])
    else:
        rec.add("missed_pct", "graph: missed deadlines", "%",
                [100 * r["missed_fraction"] for r in runs])
    rec.add("recorder_cpu_pct", "recorder: CPU while publishing", "% of a core",
            [100 * r["recorder_cpu_s"] / r["wall_s"] for r in runs])
    rec.add("rss_peak_mb", "recorder: resident memory, peak", "MB",
            [r["rss_peak_mb"] for r in runs])
    rec.add("bag_mib", "bag size", "MiB", [r["bag_mib"] for r in runs])
    return rec.finish(args.out, args.fail_on_miss)


if __name__ == "__main__":
    sys.exit(main())
