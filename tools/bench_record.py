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
"""

from __future__ import annotations

import argparse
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

from boom_plant_sim.ros_graph import Graph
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration-s", type=float, default=60.0)
    ap.add_argument("--storage", default="mcap", choices=("mcap", "sqlite3"))
    ap.add_argument("--compression", default="none")
    ap.add_argument("--domain-id", type=int, default=91)
    ap.add_argument("--queue-depth", type=int, default=None,
                    help="recorder queue_depth (default: config/recorder.yaml)")
    ap.add_argument("--bag", default=None, help="bag folder (default: a temporary one)")
    ap.add_argument("--verbose", action="store_true",
                    help="progress every second and the recorder's whole log")
    args = ap.parse_args()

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
        "plant_sim": {"scenario": str(ROOT / "config" / "scenarios" / "paper_tc1.yaml"),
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
