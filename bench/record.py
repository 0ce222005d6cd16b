"""Benchmark of the recorder: the real-time graph at 2 kHz for 60 s, every reliable topic recorded.

    .venv/bin/python tools/bench_record.py [--duration-s 60] [--storage mcap] [--compression none]

The recorder runs as its own process (``python -m boom_tools.recorder_node`` with
config/recorder.yaml), started first; the five graph nodes run in this process on one
EventsExecutor (boom_graph's default), plant_sim in realtime mode. Every ``publish`` of the
graph's nodes is counted per topic (rclpy's Publisher.publish is wrapped here), the plant starts
only after the recorder has matched every publisher, and after the run the recorder is given
time to write what it has queued, then stopped with SIGINT. Printed: published vs recorded per
topic, the losses DDS reported (recorder's message_lost events), the recorder's CPU use (user +
system time over the run's wall time, from /proc) and its resident memory (peak VmHWM).

    .venv/bin/python tools/bench_record.py --source load [--duration-s 60] [--storage ...]

``--source load``: the recorder against tools/topic_load.py, each in its own process: the
graph's reliable topics with their types and QoS at the true rate (2 kHz wall-clock schedule,
about 18 200 messages/s), so the recorder is shown at the rate the graph cannot reach in one
Python process on this machine. Printed as well: the generator's achieved rate and lateness,
the bag read back message by message (boom_tools.bag_io.read_messages: count and distinct
stamps per topic, against the metadata count), the losses per topic (DDS-reported / sequence
gaps), and a per-second timeline of the seconds with losses or generator lateness > 5 ms.
Exit status 0 when every topic's recorded count equals its published count.
"""

from __future__ import annotations

import argparse
import itertools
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

from boom_bringup.ros_graph import Graph
from boom_ros_toolkit.ros_qos import PUBLISH_DEPTH
from boom_tools.bag_io import GRAPH_TOPICS

ROOT = Path(__file__).resolve().parents[1]

PUBLISHED: Counter[str] = Counter()
_original_publish = rclpy.publisher.Publisher.publish


def _counting_publish(self: Any, msg: Any) -> None:
    PUBLISHED[self.topic_name] += 1
    _original_publish(self, msg)


def _proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _proc_mem_mb(pid: int, key: str) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def _recorder_cmd(bag: Path, args: argparse.Namespace, *extra: str) -> list[str]:
    return [sys.executable, "-m", "boom_tools.recorder_node", "--ros-args", "--params-file",
            str(ROOT / "config" / "recorder.yaml"), "-p", f"bag:={bag}", "-p",
            f"storage:={args.storage}", "-p", f"compression:={args.compression}",
            *(["-p", f"queue_depth:={args.queue_depth}"] if args.queue_depth else []), *extra]


def _machine_busy() -> tuple[float, float]:
    """(busy, total) jiffies of all CPUs from /proc/stat."""
    f = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    idle = f[3] + f[4]
    return float(sum(f) - idle), float(sum(f))


def _interp(samples: list[tuple[float, float]], t: float) -> float:
    """Linear interpolation of (time, value) samples at t (clamped to the ends)."""
    if t <= samples[0][0]:
        return samples[0][1]
    for (t0, v0), (t1, v1) in itertools.pairwise(samples):
        if t0 <= t <= t1:
            return v0 + (v1 - v0) * (t - t0) / (t1 - t0) if t1 > t0 else v1
    return samples[-1][1]


def _load_avg() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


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


def run_load(args: argparse.Namespace) -> int:
    """--source load: recorder and tools/topic_load.py each in its own process (docstring)."""
    import json

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    tmp = tempfile.TemporaryDirectory()
    bag = Path(args.bag) if args.bag else Path(tmp.name) / "bench"
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id))
    load_avg_start = _load_avg()
    # no graph nodes to fetch parameters from
    rec = subprocess.Popen(_recorder_cmd(bag, args, "-p", "parameters_from:=''"), env=env,
                           stderr=subprocess.PIPE, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=args.domain_id)
    status: dict[str, str] = {}
    gen: subprocess.Popen[str] | None = None
    result_file = Path(tmp.name) / "load.json"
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
            [sys.executable, str(ROOT / "tools" / "topic_load.py"), "--duration-s",
             str(args.duration_s), "--rate-hz", str(args.rate_hz), "--domain-id",
             str(args.domain_id), "--wait-subscribers", "1", "--depth", str(args.publisher_depth),
             "--json", str(result_file)],
            env=env, stderr=subprocess.PIPE, text=True)
        cpu: list[tuple[float, float]] = []
        busy: list[tuple[float, float, float]] = []
        rss_max = 0.0
        last = 0.0
        while gen.poll() is None:
            ex.spin_once(timeout_sec=0.1)
            now = time.monotonic()
            cpu.append((now, _proc_cpu_s(rec.pid)))
            busy.append((now, *_machine_busy()))
            if now - last > 1.0:
                last = now
                rss_max = max(rss_max, _proc_mem_mb(rec.pid, "VmRSS"))
                if args.verbose:
                    print(f"published so far (generator) ?, recorder received "
                          f"{status.get('received')}, lost {status.get('lost')}", flush=True)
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
            cpu.append((time.monotonic(), _proc_cpu_s(rec.pid)))
            busy.append((time.monotonic(), *_machine_busy()))
            if n >= total:
                break
            if n != seen:
                seen, settle = n, time.monotonic()
        t_done = time.monotonic()
        hwm = _proc_mem_mb(rec.pid, "VmHWM")
        load_avg_end = _load_avg()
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
    b0 = min(busy, key=lambda x: abs(x[0] - t_start))
    b1 = min(busy, key=lambda x: abs(x[0] - t_end))
    machine = 100.0 * (b1[1] - b0[1]) / max(b1[2] - b0[2], 1.0)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    in_meta = {t["topic_metadata"]["name"]: t["message_count"]
               for t in meta["topics_with_message_count"]}
    custom = meta.get("custom_data") or {}

    def _per_topic(key: str) -> dict[str, int]:
        return {k: int(v or 0) for k, _, v in (x.partition("=") for x in
                                               custom.get(key, "").split())}

    lost, dds, gaps = (_per_topic("boom_tools.lost"),
                       _per_topic("boom_tools.lost_reported_by_dds"),
                       _per_topic("boom_tools.lost_sequence_gaps"))
    published: dict[str, int] = res["published"]
    period_ns = round(1e9 / args.rate_hz)
    t_read = time.monotonic()
    counts, distinct, odd, seen_stamps = _count_bag(bag, period_ns)
    t_read = time.monotonic() - t_read
    dds_lines = sum(1 for line in err.splitlines() if "DDS reports" in line)
    print(f"--source load: tools/topic_load.py (own process) -> recorder (own process), "
          f"{args.duration_s:g} s at {args.rate_hz:g} Hz, {args.storage}, compression "
          f"{args.compression}, queue_depth {args.queue_depth or 'config'}, domain "
          f"{args.domain_id}; load average {load_avg_start} at the start, {load_avg_end} at "
          f"the end")
    print(f"generator: {res['periods']} periods in {res['wall_s']:.2f} s = "
          f"{res['achieved_periods_per_s']:.1f} periods/s (1 s windows "
          f"{res['min_periods_in_1s_window']}-{res['max_periods_in_1s_window']}); lateness of "
          f"the period start p50 {res['lateness_p50_us']:.0f} us, p99 "
          f"{res['lateness_p99_us']:.0f} us, max {res['lateness_max_us']:.0f} us (at "
          f"{res['lateness_max_at_s']:.2f} s); {res['periods_late_over_1_period']} periods more "
          f"than one period late ({res['periods_late_over_1_period_first_1s']} in the first "
          f"second; longest "
          f"catch-up burst {res['longest_catch_up_burst_periods']} periods); "
          f"{total / res['wall_s']:.0f} messages/s; CPU {res['cpu_s']:.1f} s "
          f"({100 * res['cpu_s'] / res['wall_s']:.0f} % of a core); all acknowledged "
          f"{res['all_acked']} ({res['ack_wait_s']:.2f} s after the last period)")
    print(f"lost per topic = max(reported by DDS, publication sequence gaps); in total DDS "
          f"reported {sum(dds.values())} ({dds_lines} warning lines in the recorder's log), "
          f"the sequence gaps show {sum(gaps.values())}")
    print("| topic | published | recorded (bag read back) | distinct stamps | metadata count "
          "| lost (DDS / gaps) |")
    print("|---|---|---|---|---|---|")
    ok = True
    for t in GRAPH_TOPICS:
        p = int(published.get(t, 0))
        same = p == counts[t] == in_meta.get(t, 0) and distinct[t] == p and not odd[t]
        ok = ok and same
        print(f"| {t} | {p} | {counts[t]} | {distinct[t]} | {in_meta.get(t, 0)} | "
              f"{lost.get(t, 0)} ({dds.get(t, 0)} / {gaps.get(t, 0)}) |"
              f"{'' if same else '  <-- differs'}")
    print(f"| total | {total} | {sum(counts.values())} | {sum(distinct.values())} | "
          f"{sum(in_meta.values())} | {sum(lost.values())} ({sum(dds.values())} / "
          f"{sum(gaps.values())}) |")
    print(f"recorder: CPU {rec_cpu_pub:.1f} s over the {res['wall_s']:.1f} s of publishing = "
          f"{100 * rec_cpu_pub / res['wall_s']:.0f} % of a core ({rec_cpu:.1f} s until it had "
          f"written everything, {t_done - t_end:.1f} s later); "
          f"{1e6 * rec_cpu / max(total, 1):.1f} us per message; RSS peak {hwm:.0f} MB "
          f"(sampled max {rss_max:.0f} MB); bag "
          f"{sum(f.stat().st_size for f in bag.iterdir()) / 2**20:.1f} MiB; both cores busy "
          f"{machine:.0f} % on average while publishing (/proc/stat, all processes)")
    print(f"(bag read back in {t_read:.1f} s with boom_tools.bag_io.read_messages)")
    missing = _missing_by_second(seen_stamps, published, int(res["periods"]), period_ns)
    late_s = res["max_lateness_us_by_second"]
    started = res["periods_started_by_wall_second"]
    print("timeline, one line per second of the schedule: generator periods started (wall "
          "second) | its max lateness | recorder CPU % | both cores busy % | stamps of the "
          "2 kHz topics missing in the bag")
    for sec in range(len(late_s)):
        a, b = t_start + sec, t_start + sec + 1
        rc = 100 * (_interp(cpu, b) - _interp(cpu, a))
        w0 = min(busy, key=lambda x: abs(x[0] - a))
        w1 = min(busy, key=lambda x: abs(x[0] - b))
        mb = 100 * (w1[1] - w0[1]) / max(w1[2] - w0[2], 1.0)
        if args.verbose or missing[sec] or late_s[sec] > 5000:
            print(f"  {sec:3d} s: {started[sec] if sec < len(started) else '-':>5} periods | "
                  f"{late_s[sec]:9.0f} us | {rc:4.0f} % | {mb:4.0f} % | {missing[sec]}")
    print("  (seconds not listed: no stamp missing, lateness <= 5 ms)")
    if args.verbose:
        print(gen_err)
        print(err)
    print(err.strip().splitlines()[-1] if err.strip() else "(recorder printed nothing)")
    tmp.cleanup()
    return 0 if ok else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--source", default="graph", choices=("graph", "load"),
                    help="graph: the five nodes in this process; load: tools/topic_load.py in "
                         "its own process at the true rate")
    ap.add_argument("--duration-s", type=float, default=60.0)
    ap.add_argument("--rate-hz", type=float, default=2000.0, help="--source load only")
    ap.add_argument("--publisher-depth", type=int, default=PUBLISH_DEPTH,
                    help=f"--source load only: the generator's publisher history depth "
                         f"(default {PUBLISH_DEPTH}, the graph's nodes')")
    ap.add_argument("--storage", default="mcap", choices=("mcap", "sqlite3"))
    ap.add_argument("--compression", default="none")
    ap.add_argument("--domain-id", type=int, default=151)
    ap.add_argument("--queue-depth", type=int, default=None,
                    help="recorder queue_depth (default: config/recorder.yaml)")
    ap.add_argument("--bag", default=None, help="bag folder (default: a temporary one)")
    ap.add_argument("--verbose", action="store_true",
                    help="progress every second and the recorder's whole log")
    args = ap.parse_args()
    if args.source == "load":
        return run_load(args)

    tmp = tempfile.TemporaryDirectory()
    bag = Path(args.bag) if args.bag else Path(tmp.name) / "bench"
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id))
    rec = subprocess.Popen(
        [sys.executable, "-m", "boom_tools.recorder_node", "--ros-args", "--params-file",
         str(ROOT / "config" / "recorder.yaml"), "-p", f"bag:={bag}", "-p",
         f"storage:={args.storage}", "-p", f"compression:={args.compression}",
         *(["-p", f"queue_depth:={args.queue_depth}"] if args.queue_depth else [])],
        env=env, stderr=subprocess.PIPE, text=True)
    rclpy.publisher.Publisher.publish = _counting_publish  # type: ignore[method-assign]
    graph = Graph(ROOT / "config", {
        "plant_sim": {"scenario": str(ROOT / "scenarios" / "paper_tc1.yaml"),
                      "duration_s": args.duration_s, "mode": "realtime"}},
        domain_id=args.domain_id)
    status: dict[str, str] = {}
    try:
        from diagnostic_msgs.msg import DiagnosticArray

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
        cpu0, t0 = _proc_cpu_s(rec.pid), time.monotonic()
        rss_max = 0.0
        last = t0
        plant = graph.plant
        while not plant.finished:
            graph.executor.spin_once(timeout_sec=0.1)
            if time.monotonic() - last > 1.0:
                last = time.monotonic()
                rss_max = max(rss_max, _proc_mem_mb(rec.pid, "VmRSS"))
                if args.verbose:
                    print(f"t = {last - t0:6.1f} s: published {sum(PUBLISHED.values())}, "
                          f"recorder: received {status.get('received')}, lost "
                          f"{status.get('lost')}, CPU {_proc_cpu_s(rec.pid) - cpu0:.1f} s",
                          flush=True)
        wall = time.monotonic() - t0
        cpu = _proc_cpu_s(rec.pid) - cpu0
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
        hwm = _proc_mem_mb(rec.pid, "VmHWM")
        metrics = plant.metrics()
    finally:
        graph.close()
        if rec.poll() is None:
            rec.send_signal(signal.SIGINT)
        _, err = rec.communicate(timeout=60)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    recorded = {t["topic_metadata"]["name"]: t["message_count"]
                for t in meta["topics_with_message_count"]}
    lost_txt = (meta.get("custom_data") or {}).get("boom_tools.lost", "")
    lost = {k: int(v) for k, _, v in (x.partition("=") for x in lost_txt.split())}
    custom = meta.get("custom_data") or {}

    def _total(key: str) -> int:
        return sum(int(x.partition("=")[2] or 0) for x in custom.get(key, "").split())

    dds, gaps = _total("boom_tools.lost_reported_by_dds"), _total("boom_tools.lost_sequence_gaps")
    print(f"real time {args.duration_s:g} s at 2 kHz, {args.storage}, compression "
          f"{args.compression}: periods {metrics['periods']}, missed deadlines "
          f"{metrics.get('missed_deadlines', 0)} ({100 * metrics.get('missed_fraction', 0):.2f} %)")
    print(f"lost per topic = max(reported by DDS, publication sequence gaps); in total DDS "
          f"reported {dds}, the sequence gaps show {gaps}")
    print("| topic | published | recorded | lost |")
    print("|---|---|---|---|")
    for t in GRAPH_TOPICS:
        mark = "" if PUBLISHED[t] == recorded.get(t, 0) else "  <-- differs"
        print(f"| {t} | {PUBLISHED[t]} | {recorded.get(t, 0)} | {lost.get(t, 0)} |{mark}")
    print(f"| total | {sum(PUBLISHED[t] for t in GRAPH_TOPICS)} | {sum(recorded.values())} "
          f"| {sum(lost.values())} |")
    print(f"recorder: CPU {cpu:.1f} s over {wall:.1f} s = {100 * cpu / wall:.0f} % of a core; "
          f"RSS peak {hwm:.0f} MB (sampled max {rss_max:.0f} MB); bag "
          f"{sum(f.stat().st_size for f in bag.iterdir()) / 2**20:.1f} MiB")
    if args.verbose:
        print(err)
    print(err.strip().splitlines()[-1] if err.strip() else "(recorder printed nothing)")
    tmp.cleanup()
    return 0 if all(PUBLISHED[t] == recorded.get(t, 0) for t in GRAPH_TOPICS) else 1


if __name__ == "__main__":
    sys.exit(main())
