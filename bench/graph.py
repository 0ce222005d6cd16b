"""Speed of the node graph (issue 3). Not a test: numbers to report.

    .venv/bin/python tools/bench_graph.py [--repeats 3] [--lockstep-s 10] [--realtime-s 60]

1. Lockstep, whole graph, 0.5 ms period, all nodes in one process on one EventsExecutor:
   cycles per second (median over repeats; target >= 3000, i.e. 1.5x real time), with the
   in-process bus (boom_ros_toolkit.ros_intra, the default), with every message through DDS
   (``intra_process=False``) and with the bus and the process pinned to one CPU
   (``--pin-cpu``), the three alternated within each repeat.
2. Lockstep, each node its own process: cycles per second (target >= 2000, 1x real time).
3. Real-time mode: plant timer lateness after each period boundary (p50/p99/max) and missed
   deadlines (periods without a tick), at 2 kHz with the second core idle and with it busy,
   and at 1 kHz; with all nodes in one process (one executor thread, so one core does all
   the work and the second is idle; with and without the bus, and with the bus and the process
   pinned to one CPU, ``--pin-cpu``, as ``boom_graph --cpus``) and with one process per node.
   Resident memory of each node process. Also the command deadline: ticks at which the
   chain had not yet answered the previous sample (``late_commands``).
4. Beside them, in the same run and under the same load, what the machine gives a loop that
   does no work (tools/bench_floor.py): a ring of five processes passing one message (the
   ceiling of case 2), a loop that only sleeps to each period boundary and a bare rclpy timer
   (the floor of case 3), ``--floor-s`` long each.

``--only one-process`` skips the per-node-process cases (and the ring).
"""

from __future__ import annotations

import argparse
import functools
import itertools
import os
import statistics
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bench_floor import floor_line, ring_floor, sleep_floor, timer_floor
from boom_bringup.ros_graph import run_in_process, run_in_processes
from boom_ros_toolkit.ros_params import cpu_set, pin_to_cpus

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
TC1 = str(ROOT / "scenarios" / "paper_tc1.yaml")
# ROS domains from 100, one per run (2 x repeats + 6): below the test slices (tests/domains.py, 120
# and up), so a benchmark and a test run on the same machine do not discover each other
_dom = itertools.count(100)


def _busy() -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def _pinned(cpus: str, *args: Any, **kwargs: Any) -> dict[str, Any]:
    """`run_in_process` with this thread on ``cpus`` (as ``boom_graph --cpus``), then back.

    The graph's context and its DDS threads are made inside, so they run on ``cpus``; threads
    this process already had keep their CPUs (``boom_graph --cpus`` pins a fresh process).
    """
    saved = os.sched_getaffinity(0)
    pin_to_cpus(cpus)
    try:
        return run_in_process(*args, **kwargs)
    finally:
        os.sched_setaffinity(0, saved)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--lockstep-s", type=float, default=10.0)
    ap.add_argument("--realtime-s", type=float, default=60.0)
    ap.add_argument("--skip-lockstep", action="store_true")
    ap.add_argument("--only", choices=("all", "one-process"), default="all")
    ap.add_argument("--pin-cpu", default="1",
                    help="CPU of the pinned one-process case (boom_graph --cpus; default 1)")
    ap.add_argument("--floor-s", type=float, default=20.0,
                    help="duration of each floor measurement (default 20 s)")
    args = ap.parse_args()
    try:
        cpu_set(args.pin_cpu)
    except ValueError as exc:
        raise SystemExit(f"bench_graph: --pin-cpu: {exc}") from None
    one: tuple[tuple[str, Callable[..., dict[str, Any]]], ...] = (
        ("one process, in-process bus", run_in_process),
        ("one process, all through DDS", functools.partial(run_in_process, intra_process=False)),
        (f"one process, in-process bus, pinned to CPU {args.pin_cpu}",
         functools.partial(_pinned, args.pin_cpu)))
    per_node: tuple[tuple[str, Callable[..., dict[str, Any]]], ...] = (
        () if args.only == "one-process" else (("one process per node", run_in_processes),))
    if not args.skip_lockstep:
        rates: dict[str, list[float]] = {label: [] for label, _ in one}
        for _ in range(args.repeats):  # the two one-process variants side by side
            for label, runner in one:
                m = runner(TC1, "arc", CONFIG, duration_s=args.lockstep_s, domain_id=next(_dom))
                rates[label].append(m["cycles_per_s"])
        for label, runner in per_node:
            rates[label] = []
            ring = [ring_floor(5, args.floor_s, next(_dom))["laps_per_s"]
                    for _ in range(args.repeats)]
            print(f"floor: one message round a ring of 5 processes: median "
                  f"{statistics.median(ring):.0f} laps/s "
                  f"(runs: {', '.join(f'{x:.0f}' for x in ring)})", flush=True)
            for _ in range(args.repeats):
                m = runner(TC1, "arc", CONFIG, duration_s=args.lockstep_s, domain_id=next(_dom))
                rates[label].append(m["cycles_per_s"])
            print("  resident memory (MB): " + ", ".join(
                f"{k} {v:.0f}" for k, v in m["rss_mb"].items()), flush=True)
        for label, r in rates.items():
            print(f"lockstep, {label}: median {statistics.median(r):.0f} cycles/s = "
                  f"{statistics.median(r) * 0.0005:.2f}x real time "
                  f"(runs: {', '.join(f'{x:.0f}' for x in r)})", flush=True)
        a, b, c = (rates[label] for label, _ in one)
        print(f"  bus / DDS, paired per repeat: "
              f"{', '.join(f'{x / y:.2f}' for x, y in zip(a, b, strict=True))}; pinned / "
              f"not: {', '.join(f'{z / x:.2f}' for x, z in zip(a, c, strict=True))}", flush=True)
    cases = (("2 kHz, second core idle", 0.0005, False),
             ("2 kHz, second core busy", 0.0005, True),
             ("1 kHz, second core idle", 0.001, False))
    for label, period, busy in cases:  # the floors first, under the same load
        hog = _busy() if busy else None
        try:
            print(floor_line(f"floor: sleep loop, {label}", sleep_floor(period, args.floor_s)),
                  flush=True)
            print(floor_line(f"floor: bare rclpy timer, {label}",
                              timer_floor(period, args.floor_s, next(_dom))), flush=True)
        finally:
            if hog is not None:
                hog.kill()
                hog.wait()
    for where, runner in one + per_node:
        for label, period, busy in cases:
            hog = _busy() if busy else None
            try:
                extra = {"plant_sim": {"control_period_s": period},
                         "setpoint": {"control_period_s": period},
                         "controller": {"control_period_s": period}}
                m = runner(TC1, "arc", CONFIG, duration_s=args.realtime_s, domain_id=next(_dom),
                           mode="realtime", extra_params=extra)
            finally:
                if hog is not None:
                    hog.kill()
                    hog.wait()
            print(f"realtime {where}, {label}: tick lateness "
                  f"p50 {m['tick_lateness_p50_us']:.0f} us, "
                  f"p99 {m['tick_lateness_p99_us']:.0f} us, "
                  f"max {m['tick_lateness_max_us']:.0f} us; "
                  f"missed deadlines {m['missed_deadlines']} ({100 * m['missed_fraction']:.3f} %); "
                  f"late commands {100 * m['late_command_fraction']:.3f} %; "
                  f"M_e {m['Me_deg']:.4f} deg", flush=True)


if __name__ == "__main__":
    main()
