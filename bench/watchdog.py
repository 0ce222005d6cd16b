"""Watchdog reaction time of the valve driver in real time (wall clock).

    .venv/bin/python -m bench.watchdog [--trials 30] [--executor events|single] [--quick]
    .venv/bin/python -m bench.watchdog --callbacks     (cost of the callbacks per period)

One process, one executor: the valve_driver node (wall clock, config/valve_driver.yaml values
but use_sim_time false) and a commander node whose wall-clock timer publishes a command every
control period, as the controller does. Each trial sends commands for --run-s, stops, and
waits for the driver's null output. Measured per trial, against the deadline expiry
(arrival time of the last command + deadline_s, on the driver's own clock):

- trip: when the driver's deadline timer (restarted by every command) fired and tripped the
  watchdog (its clock);
- valve write: when 0 V was written to the backend (the valve output on hardware);
- null: when the commander received the applied 0 V message (system clock, same host).

Target (docs/DRIVERS.md): the null within one control period (0.5 ms) after the deadline, in
every trial (the result ``watchdog``: its figures are the samples of all trials).
``--callbacks`` (result ``watchdog-callbacks``): the median time of the driver's callback
bodies, called directly (no executor), reported. ``--quick``: 3 trials; 2 x 500 calls.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from bench import stats
from bench.machine import ROOT
from bench.result import Record, parse, parser
from boom_drivers.valve_driver_node import QOS, ValveDriverNode
from boom_msgs.msg import CylinderState, ValveCommand


class Commander(Node):
    """Publishes a command every period while `sending`; records the first null after a stop."""

    def __init__(self, period_s: float, **kwargs: Any) -> None:
        super().__init__("watchdog_bench_commander", **kwargs)
        self.sending = False
        self.nulls_ns: list[int] = []
        self._pub = self.create_publisher(ValveCommand, "/boom/valve/command", QOS)
        self.create_subscription(ValveCommand, "/boom/valve/applied", self._on_applied, QOS)
        self.create_timer(period_s, self._tick)

    def _tick(self) -> None:
        if self.sending:
            msg = ValveCommand(voltage_v=1.0, enabled=True)
            msg.header.stamp = self.get_clock().now().to_msg()
            self._pub.publish(msg)

    def _on_applied(self, msg: ValveCommand) -> None:
        if not self.sending and not msg.enabled:
            self.nulls_ns.append(time.time_ns())

    def null_after(self, t_ns: int) -> int | None:
        """Arrival (system clock, ns) of the first null received at or after t_ns."""
        return next((t for t in self.nulls_ns if t >= t_ns), None)


def time_callbacks(driver: ValveDriverNode, reps: int = 15, n: int = 5000
                   ) -> dict[str, list[float]]:
    """Median time of the driver's callback bodies (called directly, no executor)."""
    cmd = ValveCommand(voltage_v=1.0, enabled=True)
    state = CylinderState(position_m=0.01)
    calls = {"_on_command": lambda: driver._on_command(cmd), "_on_tick": driver._on_tick,
             "_on_state": lambda: driver._on_state(state)}
    times: dict[str, list[float]] = {k: [] for k in calls}
    for _ in range(reps):
        for name, f in calls.items():
            t0 = time.perf_counter()
            for _ in range(n):
                f()
            times[name].append((time.perf_counter() - t0) / n * 1e6)
    print(f"valve_driver callback bodies, median of {reps} x {n} calls (load average "
          f"{os.getloadavg()[0]:.1f}):")
    for name, xs in times.items():
        print(f"  {name}: {stats.median(xs):.1f} us (min {min(xs):.1f} us)")
    return times


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring. Exit status 1 when a trial got no null."""
    ap = parser("bench.watchdog", __doc__)
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--run-s", type=float, default=0.05, help="commands per trial (s)")
    ap.add_argument("--executor", choices=("events", "single"), default="events")
    ap.add_argument("--domain-id", type=int, default=59,
                    help="ROS domain (default 59: below the tests' 100 and up)")
    ap.add_argument("--verbose", action="store_true", help="one line per trial")
    ap.add_argument("--callbacks", action="store_true",
                    help="only time the driver's callback bodies (cost per period)")
    ap.add_argument("--reps", type=int, default=15, help="--callbacks: repeats (default 15)")
    ap.add_argument("--calls", type=int, default=5000,
                    help="--callbacks: calls per repeat (default 5000)")
    args, argv = parse(ap, argv, {"trials": 3, "reps": 2, "calls": 500})
    if args.trials < 1 or args.reps < 1 or args.calls < 1:
        ap.error("--trials, --reps and --calls must be >= 1")
    rec = Record("watchdog-callbacks" if args.callbacks else "watchdog", "bench.watchdog",
                 argv, args)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=args.domain_id, args=[])
    driver = ValveDriverNode(
        context=ctx, cli_args=["--ros-args", "--params-file", str(ROOT / "config" /
                                                                  "valve_driver.yaml")],
        # --callbacks: simulated time without /clock, so the clock stands still and the
        # watchdog never trips (the cost of a normal period); else the wall clock
        parameter_overrides=[] if args.callbacks else [Parameter("use_sim_time", value=False)])
    if args.callbacks:
        try:
            times = time_callbacks(driver, args.reps, args.calls)
        finally:
            driver.destroy_node()
            rclpy.try_shutdown(context=ctx)
        for name, xs in times.items():
            rec.add(f"{name.strip('_')}_us", f"valve_driver {name}, per call ({args.calls} "
                    "calls a sample)", "µs", xs)
        return rec.finish(args.out, args.fail_on_miss)
    period_s = driver.values["watchdog_period_s"]
    deadline_ns = driver.logic.deadline_ns
    cmd = Commander(period_s, context=ctx)
    # the backend write is the valve output on hardware: record when 0 V is written
    writes_ns: list[int] = []
    backend = driver.backend
    assert backend is not None
    write = backend.write

    def timed_write(voltage_v: float) -> None:
        write(voltage_v)
        if voltage_v == 0.0 and not cmd.sending:
            writes_ns.append(time.time_ns())

    backend.write = timed_write  # type: ignore[method-assign]
    ex = (EventsExecutor if args.executor == "events" else SingleThreadedExecutor)(context=ctx)
    ex.add_node(driver)
    ex.add_node(cmd)
    trip_us: list[float] = []
    write_us: list[float] = []
    early_trips = skipped = 0
    null_us: list[float] = []
    try:
        t_end = time.perf_counter() + 5.0
        while cmd.count_subscribers("/boom/valve/command") < 1 and time.perf_counter() < t_end:
            ex.spin_once(timeout_sec=0.01)
        lg = driver.logic

        def done() -> bool:
            """Tripped after the last command, and that trip's null received."""
            last, trip = lg.last_command_ns, lg.stats.last_trip_ns
            return (lg.tripped and last is not None and trip is not None and trip > last
                    and cmd.null_after(trip) is not None)

        attempts = 0
        while len(null_us) < args.trials and attempts < 3 * args.trials:
            attempts += 1
            cmd.sending = True
            cmd.nulls_ns = []
            writes_ns.clear()
            trips = driver.logic.stats.trips
            t_stop = time.perf_counter() + args.run_s
            while time.perf_counter() < t_stop:
                ex.spin_once(timeout_sec=0.001)
            cmd.sending = False
            stop_ns = time.time_ns()
            early_trips += driver.logic.stats.trips - trips
            t_give_up = time.perf_counter() + 2.0
            while not done() and time.perf_counter() < t_give_up:
                ex.spin_once(timeout_sec=0.001)
            if not done():
                print("trial without a null output within 2 s", file=sys.stderr)
                return 1
            last, trip = lg.last_command_ns, lg.stats.last_trip_ns
            assert last is not None and trip is not None
            null = cmd.null_after(trip)
            assert null is not None
            if trip < stop_ns:  # tripped in a gap of the commands before the stop: no trial
                skipped += 1
                continue
            expiry = last + deadline_ns
            trip_us.append((trip - expiry) * 1e-3)
            write_us.append((next(t for t in writes_ns if t >= trip) - expiry) * 1e-3)
            null_us.append((null - expiry) * 1e-3)
            if args.verbose:
                print(f"trial {len(null_us)}: trip {trip_us[-1]:.0f} us, null {null_us[-1]:.0f} "
                      f"us")
    finally:
        ex.shutdown()
        cmd.destroy_node()
        driver.destroy_node()
        rclpy.try_shutdown(context=ctx)
    if not null_us:
        print(f"no trial in {3 * args.trials} runs of commands: each tripped before the stop",
              file=sys.stderr)
        return 1
    print(f"valve_driver watchdog, real time, {args.executor} executor, {len(null_us)} trials "
          f"({skipped} skipped: tripped before the stop), "
          f"deadline {deadline_ns * 1e-6:g} ms, check period {period_s * 1e3:g} ms; trips while "
          f"commands were still sent (a gap > deadline): {early_trips}; load average "
          f"{os.getloadavg()[0]:.1f}", flush=True)
    rec.raw.update(skipped=skipped, early_trips=early_trips, deadline_s=deadline_ns * 1e-9,
                   period_s=period_s)
    limit_us = period_s * 1e6
    for key, name, xs in (("trip_us", "trip (the driver's deadline timer after the deadline)",
                           trip_us),
                          ("write_us", "valve write (0 V to the backend after the deadline)",
                           write_us),
                          ("null_us", "null (applied 0 V received after the deadline)",
                           null_us)):
        rec.add(key, name, "µs", xs)
    for key, name, xs in (("write_within_period", "valve writes", write_us),
                          ("null_within_period", "null messages", null_us)):
        rec.add(key, f"{name} within one period ({limit_us:.0f} µs), of {len(xs)}", "trials",
                [stats.count_at_most(xs, limit_us)])
    return rec.finish(args.out, args.fail_on_miss)


if __name__ == "__main__":
    sys.exit(main())
