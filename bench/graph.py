"""Speed of the node graph, with this machine's floors measured in the same run.

    .venv/bin/python -m bench.graph [--repeats 3] [--lockstep-s 10] [--realtime-s 60] [--quick]

1. Lockstep, whole graph, 0.5 ms period, all nodes in one process on one EventsExecutor:
   periods per second per repeat (target >= 3000, i.e. 1.5x real time), with the in-process
   bus (boom_ros_toolkit.ros_intra, the default), with every message through DDS
   (``intra_process=False``) and with the bus and the process pinned to one CPU
   (``--pin-cpu``), the three alternated within each repeat; their ratios per repeat.
2. Lockstep, each node its own process: periods per second (target >= 2000, 1x real time),
   each repeat beside its floor: one message passed round a ring of five processes
   (bench.floor.ring_floor), the ceiling of a period that crosses five processes in sequence.
   Resident memory of each node process.
3. Real-time mode: plant timer lateness after each period boundary (p99; p50 and max in the
   result's raw part), missed deadlines (periods without a tick; target at 2 kHz in one
   process: p99 <= 200 us, <= 0.1 % missed) and late commands (ticks at which the chain had
   not yet answered the previous sample), at 2 kHz with the second core idle and with it busy,
   and at 1 kHz; with all nodes in one process (with and without the bus, and pinned) and with
   one process per node. Before the graph's runs of a repeat, under the same load, the floors
   of each case (bench.floor): a loop that only sleeps to each period boundary and a bare
   rclpy timer; the graph's p99 and missed periods minus the bare timer's are given too.

``--only one-process`` skips the per-node-process cases (and the ring). ``--quick``: one
repeat of 1 s lockstep runs, 2 s real-time runs and 1 s floors.
"""

from __future__ import annotations

import argparse
import functools
import os
import subprocess
import sys
from collections.abc import Callable
from typing import Any

from bench import stats
from bench.domains import Domains
from bench.floor import ring_floor, sleep_floor, timer_floor
from bench.machine import ROOT
from bench.result import Record, parse, parser
from boom_bringup.ros_graph import run_in_process, run_in_processes
from boom_ros_toolkit.ros_params import cpu_set, pin_to_cpus

CONFIG = ROOT / "config"
TC1 = str(ROOT / "scenarios" / "paper_tc1.yaml")
# ROS domains 20-39, one per run in turn: below the test slices (tests/domains.py, 100 and
# up), so a benchmark and a test run on the same machine do not discover each other
_dom = Domains(range(20, 40))

CASES = (("2khz_idle", "2 kHz, second core idle", 0.0005, False),
         ("2khz_busy", "2 kHz, second core busy", 0.0005, True),
         ("1khz_idle", "1 kHz, second core idle", 0.001, False))
"""(key, label, control period in s, a busy loop on the other core)."""

Runner = Callable[..., dict[str, Any]]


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


def _under_load(busy: bool, run: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    hog = _busy() if busy else None
    try:
        return run()
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()


def _lockstep(rec: Record, args: argparse.Namespace, one: list[tuple[str, str, Runner]],
              per_node: list[tuple[str, str, Runner]]) -> None:
    rates: dict[str, list[float]] = {key: [] for key, _, _ in one}
    for rep in range(args.repeats):  # the one-process variants side by side
        for key, label, runner in one:
            m = runner(TC1, "arc", CONFIG, duration_s=args.lockstep_s, domain_id=next(_dom))
            rates[key].append(m["cycles_per_s"])
            print(f"[{rep + 1}] lockstep, {label}: {m['cycles_per_s']:.0f} periods/s", flush=True)
    for key, label, _ in one:
        rec.add(f"lockstep_{key}", f"lockstep, {label}", "periods/s", rates[key])
    rec.add("bus_over_dds", "lockstep, bus over all through DDS, per repeat", "x",
            stats.paired_ratios(rates["bus"], rates["dds"]))
    rec.add("pinned_over_bus", "lockstep, pinned over not pinned, per repeat", "x",
            stats.paired_ratios(rates["pinned"], rates["bus"]))
    for key, label, runner in per_node:
        ring: list[float] = []
        rate: list[float] = []
        rss: dict[str, list[float]] = {}
        for rep in range(args.repeats):  # the ring floor beside each repeat
            ring.append(ring_floor(5, args.floor_s, next(_dom))["laps_per_s"])
            m = runner(TC1, "arc", CONFIG, duration_s=args.lockstep_s, domain_id=next(_dom))
            rate.append(m["cycles_per_s"])
            for node, mb in m["rss_mb"].items():
                rss.setdefault(node, []).append(mb)
            print(f"[{rep + 1}] lockstep, {label}: {rate[-1]:.0f} periods/s; floor: ring of 5 "
                  f"processes {ring[-1]:.0f} laps/s", flush=True)
        rec.add("ring5_laps_per_s", "floor: one message round a ring of 5 processes",
                "laps/s", ring)
        rec.add(f"lockstep_{key}", f"lockstep, {label}", "periods/s", rate)
        rec.add(f"lockstep_{key}_over_ring", f"lockstep, {label}, over the ring floor, "
                "per repeat", "x", stats.paired_ratios(rate, ring))
        for node, mbs in rss.items():
            rec.add(f"rss_mb_{node}", f"resident memory, {node} process", "MB", mbs)


def _realtime(rec: Record, args: argparse.Namespace,
              runners: list[tuple[str, str, Runner]]) -> None:
    floors: dict[str, list[dict[str, Any]]] = {}
    runs: dict[str, list[dict[str, Any]]] = {}
    for rep in range(args.realtime_repeats):
        for case, label, period, busy in CASES:  # the floors first, under the same load
            s = _under_load(busy, functools.partial(sleep_floor, period, args.floor_s))
            t = _under_load(busy, functools.partial(timer_floor, period, args.floor_s,
                                                    next(_dom)))
            floors.setdefault(f"sleep_{case}", []).append(s)
            floors.setdefault(f"timer_{case}", []).append(t)
            print(f"[{rep + 1}] floor, {label}: sleep loop p99 {s['lateness_p99_us']:.0f} us, "
                  f"{100 * s['missed_fraction']:.3f} % missed; bare rclpy timer p99 "
                  f"{t['lateness_p99_us']:.0f} us, {100 * t['missed_fraction']:.3f} %",
                  flush=True)
        for where, where_label, runner in runners:
            for case, label, period, busy in CASES:
                extra = {"plant_sim": {"control_period_s": period},
                         "setpoint": {"control_period_s": period},
                         "controller": {"control_period_s": period}}
                m = _under_load(busy, functools.partial(
                    runner, TC1, "arc", CONFIG, duration_s=args.realtime_s,
                    domain_id=next(_dom), mode="realtime", extra_params=extra))
                m.pop("rss_mb", None)
                runs.setdefault(f"{where}_{case}", []).append(m)
                print(f"[{rep + 1}] realtime {where_label}, {label}: tick lateness "
                      f"p50 {m['tick_lateness_p50_us']:.0f} us, "
                      f"p99 {m['tick_lateness_p99_us']:.0f} us, "
                      f"max {m['tick_lateness_max_us']:.0f} us; missed deadlines "
                      f"{m['missed_deadlines']} ({100 * m['missed_fraction']:.3f} %); late "
                      f"commands {100 * m['late_command_fraction']:.3f} %; M_e "
                      f"{m['Me_deg']:.4f} deg", flush=True)
    rec.raw["floors"] = floors
    rec.raw["realtime"] = runs
    for case, label, _, _ in CASES:
        for kind, kind_label in (("sleep", "sleep loop"), ("timer", "bare rclpy timer")):
            ms = floors[f"{kind}_{case}"]
            rec.add(f"floor_{kind}_{case}_p99_us", f"floor: {kind_label}, {label}: lateness p99",
                    "µs", [m["lateness_p99_us"] for m in ms])
            rec.add(f"floor_{kind}_{case}_missed_pct", f"floor: {kind_label}, {label}: missed",
                    "%", [100 * m["missed_fraction"] for m in ms])
    for where, where_label, _ in runners:
        for case, label, _, _ in CASES:
            ms = runs[f"{where}_{case}"]
            key, name = f"rt_{where}_{case}", f"real time, {where_label}, {label}"
            rec.add(f"{key}_p99_us", f"{name}: tick lateness p99", "µs",
                    [m["tick_lateness_p99_us"] for m in ms])
            rec.add(f"{key}_missed_pct", f"{name}: missed deadlines", "%",
                    [100 * m["missed_fraction"] for m in ms])
            rec.add(f"{key}_late_commands_pct", f"{name}: late commands", "%",
                    [100 * m["late_command_fraction"] for m in ms])
            rec.add(f"{key}_Me_deg", f"{name}: M_e", "deg", [m["Me_deg"] for m in ms])
            if where != "bus":
                continue
            timer = floors[f"timer_{case}"]
            rec.add(f"{key}_p99_minus_timer_us", f"{name}: p99 minus the bare timer's", "µs",
                    stats.paired_differences([m["tick_lateness_p99_us"] for m in ms],
                                             [t["lateness_p99_us"] for t in timer]))
            rec.add(f"{key}_missed_minus_timer_pts", f"{name}: missed minus the bare timer's",
                    "points", stats.paired_differences(
                        [100 * m["missed_fraction"] for m in ms],
                        [100 * t["missed_fraction"] for t in timer]))


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    ap = parser("bench.graph", __doc__)
    ap.add_argument("--repeats", type=int, default=3, help="lockstep repeats (default 3)")
    ap.add_argument("--lockstep-s", type=float, default=10.0)
    ap.add_argument("--realtime-s", type=float, default=60.0)
    ap.add_argument("--realtime-repeats", type=int, default=1,
                    help="runs of each real-time case, each after its floors (default 1)")
    ap.add_argument("--skip-lockstep", action="store_true")
    ap.add_argument("--only", choices=("all", "one-process"), default="all")
    ap.add_argument("--pin-cpu", default="1",
                    help="CPU of the pinned one-process case (boom_graph --cpus; default 1)")
    ap.add_argument("--floor-s", type=float, default=20.0,
                    help="duration of each floor measurement (default 20 s)")
    args, argv = parse(ap, argv, {"repeats": 1, "realtime_repeats": 1, "lockstep_s": 1.0,
                                  "realtime_s": 2.0, "floor_s": 1.0})
    if args.repeats < 1 or args.realtime_repeats < 1:
        ap.error("--repeats and --realtime-repeats must be >= 1")
    try:
        cpu_set(args.pin_cpu)
    except ValueError as exc:
        ap.error(f"--pin-cpu: {exc}")
    rec = Record("graph", "bench.graph", argv, args)
    one: list[tuple[str, str, Runner]] = [
        ("bus", "one process, in-process bus", run_in_process),
        ("dds", "one process, all through DDS",
         functools.partial(run_in_process, intra_process=False)),
        ("pinned", f"one process, in-process bus, pinned to CPU {args.pin_cpu}",
         functools.partial(_pinned, args.pin_cpu))]
    per_node: list[tuple[str, str, Runner]] = (
        [] if args.only == "one-process" else [("per_node", "one process per node",
                                                run_in_processes)])
    if not args.skip_lockstep:
        _lockstep(rec, args, one, per_node)
    _realtime(rec, args, one + per_node)
    return rec.finish(args.out, args.fail_on_miss)


if __name__ == "__main__":
    sys.exit(main())
