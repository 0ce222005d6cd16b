"""What this machine gives any loop, measured beside the graph. Not a test: numbers.

    .venv/bin/python -m bench.floor [--duration-s 10] [--ring-size 5] [--repeats 1] [--quick]

The speed targets of the graph (docs/GRAPH.md) are only meaningful against what the machine,
DDS and rclpy give a loop that does no work. Three floors, each with the metrics of the
graph's own benchmark (bench.graph, which calls these functions in the same run); none has a
target of its own (reported):

- ``sleep_floor``: a loop that only sleeps to each period boundary (``clock_nanosleep`` with an
  absolute deadline, bench.machine.sleep_until_ns, 1 ns timer slack) and reads the clock. Its
  lateness and missed periods are the kernel's and the virtual machine's, not ROS's (a C
  loop doing the same does no better here; a busy-waiting loop is not measured). Real-time
  priority (``--sched-fifo 50 --cpus 1``) does not bring it below 0.1 % missed at 2 kHz
  here: most of what the loop loses is the virtual machine's (KVM), not another process's
  (docs/GRAPH.md).
- ``timer_floor``: one rclpy timer with an empty callback on the EventsExecutor, spun as the
  graph is (``spin_once`` in a loop). Lateness as the plant measures it (its due time from
  rcl's schedule); the missed periods are those rcl skipped.
- ``ring_floor``: ``n`` processes, each one node on an EventsExecutor, that pass one
  ``std_msgs/UInt64`` round a ring over DDS (reliable, keep-last 10), each forwarding at once.
  Laps per second is the ceiling of a lockstep graph whose period crosses ``n`` processes in
  sequence, as the one-process-per-node graph does (plant, roll estimator, setpoint,
  controller, valve driver: five).

Lateness is measured after each period boundary; a tick later than one period counts the
periods it skipped as missed. The sleep loop takes its lateness after the last boundary
passed, so it stays below a period. The timer, like ``boom_plant_sim.plant_sim_node``, takes
the boundary from rcl's schedule, which moves on when rcl hands the timer to the executor,
not when its callback runs: a callback that waited in the executor's queue can be more than a
period late with no period missed (the graph's max lateness above 0.5 ms at 2 kHz).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from typing import Any

from bench import stats
from bench.domains import lock_given
from bench.machine import ROOT, sleep_until_ns
from bench.result import Record, parse, parser

_RING_QOS_DEPTH = 10


def sleep_floor(period_s: float, duration_s: float) -> dict[str, Any]:
    """Sleep to each period boundary for ``duration_s``; lateness and missed periods."""
    from boom_ros_toolkit.ros_params import reduce_timer_slack

    if period_s <= 0.0 or duration_s < 10 * period_s:
        raise ValueError(f"sleep_floor: period_s {period_s} must be > 0 and duration_s "
                         f"{duration_s} at least 10 periods")
    reduce_timer_slack()
    dt_ns = round(period_s * 1e9)
    t0 = time.monotonic_ns()
    n = round(duration_s / period_s)
    late: list[float] = []
    missed = 0
    k = 1
    while k <= n:
        due = t0 + k * dt_ns
        sleep_until_ns(due)
        behind = max(time.monotonic_ns() - due, 0)
        skipped = behind // dt_ns
        missed += skipped
        k += 1 + skipped
        late.append((behind - skipped * dt_ns) * 1e-9)
    return stats.lateness(late, missed)


def timer_floor(period_s: float, duration_s: float, domain_id: int) -> dict[str, Any]:
    """One rclpy timer with an empty callback on the EventsExecutor; lateness, missed, CPU."""
    import rclpy
    from rclpy.experimental import EventsExecutor

    from boom_ros_toolkit.ros_params import reduce_timer_slack

    if period_s <= 0.0 or duration_s < 10 * period_s:
        raise ValueError(f"timer_floor: period_s {period_s} must be > 0 and duration_s "
                         f"{duration_s} at least 10 periods")
    reduce_timer_slack()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = rclpy.create_node("timer_floor", context=context)
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        late: list[float] = []
        state: dict[str, Any] = {"prev": None, "missed": 0}
        n = round(duration_s / period_s)

        def tick() -> None:
            now = time.perf_counter()
            due = now + timer.time_until_next_call() * 1e-9 - period_s
            if state["prev"] is not None:
                late.append(now - due)
                state["missed"] += max(round((due - state["prev"]) / period_s) - 1, 0)
            state["prev"] = due

        timer = node.create_timer(period_s, tick)
        cpu0, wall0 = time.process_time(), time.perf_counter()
        while len(late) + state["missed"] < n:
            executor.spin_once(timeout_sec=0.1)
        cpu = (time.process_time() - cpu0) / (time.perf_counter() - wall0)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    out: dict[str, Any] = stats.lateness(late, int(state["missed"] or 0))
    out["cpu_fraction"] = cpu
    return out


def _ring_member(index: int, size: int, duration_s: float) -> None:
    """One process of the ring (run by `ring_floor`); member 0 prints the result as JSON."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt64

    from boom_ros_toolkit.ros_params import reduce_timer_slack

    reduce_timer_slack()
    rclpy.init()
    node = rclpy.create_node(f"ring_floor_{index}")
    qos = QoSProfile(depth=_RING_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(UInt64, f"/ring_floor/n{(index + 1) % size}", qos)
    lap = {"token": 1, "laps": 0, "t0": 0.0, "done": False}

    def forward(msg: Any) -> None:
        if index != 0:
            pub.publish(UInt64(data=msg.data))
            return
        if msg.data != lap["token"] or lap["done"]:
            return  # a kick-off sent before the ring was matched, come round late: dropped
        now = time.perf_counter()
        if lap["laps"] == 0:
            lap["t0"] = now
        elif now - lap["t0"] >= duration_s:
            print(json.dumps({"laps_per_s": lap["laps"] / (now - lap["t0"]),
                              "laps": lap["laps"]}), flush=True)
            lap["done"] = True
            return
        lap["laps"] += 1
        pub.publish(UInt64(data=msg.data))

    node.create_subscription(UInt64, f"/ring_floor/n{index}", forward, qos)
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        if index == 0:
            # kick off until one lap came round (discovery of the whole ring is not known
            # here); each kick-off has its own token, so one token circulates
            next_kick = time.perf_counter() + 1.0
            while not lap["done"]:
                if lap["laps"] == 0 and time.perf_counter() > next_kick:
                    lap["token"] += 1
                    pub.publish(UInt64(data=lap["token"]))
                    next_kick = time.perf_counter() + 0.5
                executor.spin_once(timeout_sec=0.05)
        else:
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # SIGINT from ring_floor: rclpy's handler shut the context down
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


def ring_floor(size: int, duration_s: float, domain_id: int) -> dict[str, Any]:
    """Laps per second of one message passed round ``size`` processes (module docstring)."""
    if size < 2:
        raise ValueError(f"ring_floor: size {size} must be >= 2 processes")
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    procs = [subprocess.Popen([sys.executable, "-m", "bench.floor", "--ring-member", str(i),
                               "--ring-size", str(size), "--duration-s", str(duration_s)],
                              env=env, cwd=ROOT, stdout=subprocess.PIPE if i == 0 else None)
             for i in range(size)]
    try:
        limit = time.monotonic() + 60.0 + 2.0 * duration_s
        while procs[0].poll() is None:  # supervising the members, not synchronising data
            dead = [(i, p.returncode) for i, p in enumerate(procs) if p.poll() is not None]
            if dead or time.monotonic() > limit:
                raise RuntimeError(
                    f"ring_floor: members (index, exit status) {dead} ended before the ring "
                    f"finished" if dead else f"ring_floor: no result within "
                    f"{60.0 + 2.0 * duration_s:.0f} s")
            time.sleep(0.2)
        out = procs[0].stdout.read() if procs[0].stdout is not None else b""
        if procs[0].returncode != 0:
            raise RuntimeError(f"ring_floor: member 0 exited with status {procs[0].returncode}")
        return dict(json.loads(out.decode().strip().splitlines()[-1]))
    finally:
        for p in procs[1:]:
            p.send_signal(signal.SIGINT)  # the member leaves its spin loop
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def floor_line(label: str, m: dict[str, Any]) -> str:
    """One printed line of a `sleep_floor` or `timer_floor` result."""
    return (f"{label}: lateness p50 {m['lateness_p50_us']:.0f} us, "
            f"p99 {m['lateness_p99_us']:.0f} us, max {m['lateness_max_us']:.0f} us; "
            f"missed {m['missed']} ({100 * m['missed_fraction']:.3f} %)"
            + (f"; CPU {100 * m['cpu_fraction']:.1f} % of a core" if "cpu_fraction" in m else ""))


def _set_scheduling(cpus: str, fifo_priority: int) -> None:
    """Pin this process and/or make it SCHED_FIFO (children inherit both); one clear error."""
    from boom_ros_toolkit.ros_params import pin_to_cpus

    if cpus:
        try:
            pin_to_cpus(cpus)
        except ValueError as exc:
            raise SystemExit(f"bench.floor: --cpus: {exc}") from None
    if fifo_priority:
        lo, hi = (os.sched_get_priority_min(os.SCHED_FIFO),
                  os.sched_get_priority_max(os.SCHED_FIFO))
        if not lo <= fifo_priority <= hi:
            raise SystemExit(f"bench.floor: --sched-fifo {fifo_priority}: a SCHED_FIFO "
                             f"priority is {lo} to {hi}")
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo_priority))
        except PermissionError:
            raise SystemExit("bench.floor: --sched-fifo: not permitted here (needs root or "
                             "CAP_SYS_NICE, and an RLIMIT_RTPRIO of at least "
                             f"{fifo_priority})") from None
    if cpus or fifo_priority:
        policy = "SCHED_FIFO " + str(fifo_priority) if fifo_priority else "normal priority"
        print(f"floors on CPUs {sorted(os.sched_getaffinity(0))}, {policy}", flush=True)


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    ap = parser("bench.floor", __doc__)
    ap.add_argument("--duration-s", type=float, default=10.0)
    ap.add_argument("--ring-size", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=1,
                    help="measurements of each floor, one after another (default 1)")
    ap.add_argument("--domain-id", type=int, default=40,
                    help="ROS domain of the timer and the ring (default 40: below the "
                         "tests' 100 and up)")
    ap.add_argument("--cpus", default="",
                    help="run the floors (and the ring's processes) only on these CPUs, e.g. 1 "
                         "(sched_setaffinity, as boom_graph --cpus; default: any)")
    ap.add_argument("--sched-fifo", type=int, default=0, metavar="PRIO",
                    help="run the floors (and the ring's processes) at real-time priority "
                         "PRIO, 1-99 (SCHED_FIFO; needs root or CAP_SYS_NICE; default 0: "
                         "normal priority)")
    ap.add_argument("--ring-member", type=int, default=-1, help=argparse.SUPPRESS)
    args, argv = parse(ap, argv, {"duration_s": 1.0, "repeats": 1})
    if args.ring_member >= 0:  # a process of the ring: its parent holds the domain's lock
        _ring_member(args.ring_member, args.ring_size, args.duration_s)
        return 0
    lock_given(args.domain_id, "bench.floor")
    if args.repeats < 1 or args.ring_size < 2:
        ap.error("--repeats must be >= 1 and --ring-size >= 2")
    _set_scheduling(args.cpus, args.sched_fifo)
    rec = Record("floor", "bench.floor", argv, args)
    where = (f" on CPUs {args.cpus}" if args.cpus else "") + (
        f", SCHED_FIFO {args.sched_fifo}" if args.sched_fifo else "")
    sizes = sorted({2, args.ring_size})
    got: dict[str, list[dict[str, Any]]] = {}
    for rep in range(args.repeats):
        for hz in (2000, 1000):
            for kind, m in (("sleep", sleep_floor(1.0 / hz, args.duration_s)),
                            ("timer", timer_floor(1.0 / hz, args.duration_s, args.domain_id))):
                got.setdefault(f"{kind}_{hz}", []).append(m)
                print(f"[{rep + 1}] " + floor_line(f"{kind} {hz} Hz{where}", m), flush=True)
        for size in sizes:
            r = ring_floor(size, args.duration_s, args.domain_id)
            got.setdefault(f"ring_{size}", []).append(r)
            print(f"[{rep + 1}] ring of {size} processes{where}: {r['laps_per_s']:.0f} laps/s",
                  flush=True)
    rec.raw["floors"] = got
    for hz in (2000, 1000):
        for kind, label in (("sleep", "sleep loop"), ("timer", "bare rclpy timer")):
            ms = got[f"{kind}_{hz}"]
            name = f"{label}, {hz // 1000} kHz{where}"
            rec.add(f"{kind}_{hz}_p99_us", f"{name}: lateness p99", "µs",
                    [m["lateness_p99_us"] for m in ms])
            rec.add(f"{kind}_{hz}_max_us", f"{name}: lateness max", "µs",
                    [m["lateness_max_us"] for m in ms])
            rec.add(f"{kind}_{hz}_missed_pct", f"{name}: missed", "%",
                    [100 * m["missed_fraction"] for m in ms])
        rec.add(f"timer_{hz}_cpu_pct", f"bare rclpy timer, {hz // 1000} kHz{where}: CPU",
                "% of a core", [100 * m["cpu_fraction"] for m in got[f"timer_{hz}"]])
    for size in sizes:
        rec.add(f"ring_{size}_laps_per_s", f"ring of {size} processes{where}", "laps/s",
                [r["laps_per_s"] for r in got[f"ring_{size}"]])
    return rec.finish(args.out, args.fail_on_miss)


if __name__ == "__main__":
    sys.exit(main())
