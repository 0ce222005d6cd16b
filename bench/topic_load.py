"""Load generator: the graph's reliable topics at their real rates, from a process of their own.

    .venv/bin/python -m bench.topic_load [--duration-s 60] [--rate-hz 2000] [--domain-id 50]
        [--wait-subscribers 1] [--json result.json]

The load generator of the recorder benchmark (bench.record --source load), not a benchmark
itself.

Publishes what the five graph nodes publish, with their message types and publisher QoS
(boom_ros_toolkit.ros_qos.PUBLISH_QOS: reliable, keep last 200, volatile; ``--depth`` to try
another; topics as boom_tools.bag_io.GRAPH_TOPICS), on a wall-clock schedule: period k starts
at the absolute deadline t0 + k / rate_hz (bench.machine.sleep_until_ns: CLOCK_MONOTONIC,
``clock_nanosleep`` with TIMER_ABSTIME; timer slack 1 ns). Per period: /clock,
/boom/height/left, /boom/height/right, /boom/cylinder/state, /sim/truth, /boom/roll,
/boom/cylinder/setpoint, /boom/valve/command, /boom/valve/applied; every 20th period
/boom/controller/status and /platform/motion; every 2000th period one /diagnostics report from
each of four publishers (roll_estimator, setpoint, controller, valve_driver, as in the graph).
Every stamp is k / rate_hz (simulated time, as plant_sim's), so a recording can be checked
message by message.

A period that starts late is not skipped: the schedule keeps its absolute deadlines and the
periods that fell behind are sent back to back (a catch-up burst). Reported honestly: the
lateness of each period's start (p50/p99/max, bench.stats.percentile), how many periods
started more than one period late, the longest burst, the achieved rate (periods over the wall
time from the first deadline to the end of the last period) and the lowest rate in any 1 s
window. Every publish is counted per topic. Before the first period it waits (bounded) until
every publisher has at least ``--wait-subscribers`` matched subscriptions; after the last one
it waits until every subscription acknowledged every sample (``Publisher.wait_for_all_acked``),
so nothing is still in flight when the process exits.

Importable: ``TopicLoad(context, rate_hz)`` builds the node; ``run(duration_s)`` returns the
counts and timing (a dict, as written by ``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from array import array
from collections import Counter
from pathlib import Path
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Range

from bench import stats
from bench.machine import sleep_until_ns
from boom_msgs.msg import (
    ControllerStatus,
    CylinderSetpoint,
    CylinderState,
    PlantTruth,
    PlatformMotion,
    RollEstimate,
    ValveCommand,
)
from boom_ros_toolkit.ros_params import diagnostics_message, reduce_timer_slack
from boom_ros_toolkit.ros_qos import PUBLISH_DEPTH, PUBLISH_QOS

__all__ = ["EVERY_PERIOD", "QOS", "SLOW", "TopicLoad", "main"]

QOS = PUBLISH_QOS
"""The graph's publisher QoS (boom_ros_toolkit.ros_qos)."""
EVERY_PERIOD = ("/clock", "/boom/height/left", "/boom/height/right", "/boom/cylinder/state",
                "/sim/truth", "/boom/roll", "/boom/cylinder/setpoint", "/boom/valve/command",
                "/boom/valve/applied")
"""Topics published in every control period, in the graph's order within a period."""
SLOW = {"/boom/controller/status": 20, "/platform/motion": 20}
"""Topic → every how many periods (controller status_every, plant_sim platform_every)."""
DIAG_EVERY = 2000
DIAG_SOURCES = ("roll_estimator", "setpoint", "controller", "valve_driver")
"""The graph's nodes that report on /diagnostics every 2000 periods (config/*.yaml)."""

class TopicLoad:
    """One node with the graph's publishers and reusable messages (module docstring).

    Args:
        context: rclpy context (initialised by the caller).
        rate_hz: Control rate; the stamp of period k is k / rate_hz.
        depth: Publisher history depth (keep last; the graph's nodes: PUBLISH_DEPTH).
    """

    def __init__(self, context: Any, rate_hz: float = 2000.0, depth: int = PUBLISH_DEPTH
                 ) -> None:
        qos = QoSProfile(reliability=QoSReliabilityPolicy.RELIABLE,
                         history=QoSHistoryPolicy.KEEP_LAST, depth=depth,
                         durability=QoSDurabilityPolicy.VOLATILE)
        self.rate_hz = rate_hz
        self.period_ns = round(1e9 / rate_hz)
        self.node = Node("topic_load", context=context, start_parameter_services=False)
        n = self.node
        self.pubs: dict[str, Any] = {
            "/clock": n.create_publisher(Clock, "/clock", qos),
            "/boom/height/left": n.create_publisher(Range, "/boom/height/left", qos),
            "/boom/height/right": n.create_publisher(Range, "/boom/height/right", qos),
            "/boom/cylinder/state": n.create_publisher(CylinderState, "/boom/cylinder/state",
                                                       qos),
            "/sim/truth": n.create_publisher(PlantTruth, "/sim/truth", qos),
            "/boom/roll": n.create_publisher(RollEstimate, "/boom/roll", qos),
            "/boom/cylinder/setpoint": n.create_publisher(CylinderSetpoint,
                                                          "/boom/cylinder/setpoint", qos),
            "/boom/valve/command": n.create_publisher(ValveCommand, "/boom/valve/command", qos),
            "/boom/valve/applied": n.create_publisher(ValveCommand, "/boom/valve/applied", qos),
            "/boom/controller/status": n.create_publisher(ControllerStatus,
                                                          "/boom/controller/status", qos),
            "/platform/motion": n.create_publisher(PlatformMotion, "/platform/motion", qos),
        }
        self.diag_pubs = [n.create_publisher(DiagnosticArray, "/diagnostics", qos)
                          for _ in DIAG_SOURCES]
        self.published: Counter[str] = Counter()
        self._make_messages()

    def _make_messages(self) -> None:
        self.clock = Clock()
        self.left, self.right = Range(), Range()
        for r, frame in ((self.left, "boom_height_left"), (self.right, "boom_height_right")):
            r.header.frame_id = frame
            r.radiation_type = Range.INFRARED
            r.field_of_view = 0.002
            r.min_range, r.max_range = 0.05, 12.0
        self.state = CylinderState()
        self.state.header.frame_id = "boom_cylinder"
        self.state.velocity_m_s = math.nan
        self.truth = PlantTruth()
        self.roll = RollEstimate()
        self.roll.header.frame_id = "boom"
        self.roll.sensor_positions_m = [9.0, -9.0]
        self.roll.sensor_valid = [True, True]
        self.roll.sensor_status = [0, 0]
        self.roll.valid = True
        self.setpoint = CylinderSetpoint()
        self.setpoint.header.frame_id = "boom_cylinder"
        self.setpoint.valid = True
        self.command = ValveCommand()
        self.command.header.frame_id = "boom_valve"
        self.command.enabled = True
        self.applied = ValveCommand()
        self.applied.header.frame_id = "boom_valve"
        self.applied.enabled = True
        self.status = ControllerStatus()
        self.status.controller = "arc"
        self.status.mode = "control"
        self.platform = PlatformMotion()
        self.platform.header.frame_id = "platform"

    def wait_for_subscribers(self, n: int, timeout_s: float) -> bool:
        """Wait (bounded) until every publisher has at least `n` matched subscriptions."""
        pubs = [*self.pubs.values(), *self.diag_pubs]
        deadline = time.monotonic() + timeout_s
        while any(p.get_subscription_count() < n for p in pubs):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def publish_period(self, k: int) -> None:
        """Fill and publish period k's messages (values vary, as a run's would)."""
        sec, nsec = divmod(k * self.period_ns, 1_000_000_000)
        stamp = Time(sec=sec, nanosec=nsec)
        t = k / self.rate_hz
        a = 0.02 * math.sin(1.3 * t)
        b = 0.01 * math.sin(0.7 * t + 0.4)
        c = self.published
        self.clock.clock = stamp
        self.pubs["/clock"].publish(self.clock)
        self.left.header.stamp = stamp
        self.left.range = 1.0 + 9.0 * a
        self.pubs["/boom/height/left"].publish(self.left)
        self.right.header.stamp = stamp
        self.right.range = 1.0 - 9.0 * a
        self.pubs["/boom/height/right"].publish(self.right)
        st = self.state
        st.header.stamp = stamp
        st.position_m = b
        st.pressure_a_pa = 8e6 + 1e5 * a
        st.pressure_b_pa = 6e6 - 1e5 * b
        st.load_pressure_pa = st.pressure_a_pa - st.pressure_b_pa
        self.pubs["/boom/cylinder/state"].publish(st)
        tr = self.truth
        tr.header.stamp = stamp
        tr.step = k
        tr.roll_to_target_rad, tr.boom_roll_rad, tr.target_roll_rad = a, a + b, b
        tr.platform_roll_rad, tr.stroke_m, tr.velocity_m_s = 0.5 * b, b, 0.7 * a
        tr.load_force_n, tr.valve_voltage_v = 1e3 * a, 10.0 * b
        self.pubs["/sim/truth"].publish(tr)
        ro = self.roll
        ro.header.stamp = stamp
        ro.roll_rad, ro.roll_rate_rad_s = a, 1.3 * b
        ro.heights_m = [self.left.range, self.right.range]
        self.pubs["/boom/roll"].publish(ro)
        sp = self.setpoint
        sp.header.stamp = stamp
        sp.position_m, sp.velocity_m_s, sp.acceleration_m_s2, sp.jerk_m_s3 = b, a, -b, -a
        self.pubs["/boom/cylinder/setpoint"].publish(sp)
        self.command.header.stamp = stamp
        self.command.voltage_v = 10.0 * b
        self.pubs["/boom/valve/command"].publish(self.command)
        self.applied.header.stamp = stamp
        self.applied.voltage_v = 10.0 * b
        self.pubs["/boom/valve/applied"].publish(self.applied)
        for topic in EVERY_PERIOD:
            c[topic] += 1
        if k % 20 == 0:
            s = self.status
            s.header.stamp = stamp
            s.z1_m, s.z2_m_s, s.z3, s.control_v = a, b, a * b, 10.0 * b
            s.theta_hat = [1.0 + a, 2.0 + b, 3.0, 4.0]
            self.pubs["/boom/controller/status"].publish(s)
            c["/boom/controller/status"] += 1
            pm = self.platform
            pm.header.stamp = stamp
            pm.roll_rad, pm.pitch_rad, pm.yaw_rad = 0.5 * b, 0.1 * a, 0.0
            pm.surge_m, pm.sway_m, pm.heave_m = t, 0.01 * a, 0.02 * b
            self.pubs["/platform/motion"].publish(pm)
            c["/platform/motion"] += 1
        if k % DIAG_EVERY == 0:
            for name, pub in zip(DIAG_SOURCES, self.diag_pubs, strict=True):
                pub.publish(diagnostics_message(stamp, f"{name}: load", name, 0, "OK",
                                                {"periods": k, "load": "topic_load"}))
                c["/diagnostics"] += 1

    def run(self, duration_s: float, ack_timeout_s: float = 30.0) -> dict[str, Any]:
        """Publish round(duration_s * rate_hz) periods on the wall schedule; counts and timing."""
        periods = round(duration_s * self.rate_hz)
        late = array("q", bytes(8 * periods))
        cpu0 = time.process_time()
        t0 = time.monotonic_ns() + 20_000_000  # first deadline 20 ms ahead
        dt = self.period_ns
        for k in range(periods):
            deadline = t0 + k * dt
            now = time.monotonic_ns()
            if now < deadline:
                sleep_until_ns(deadline)
                now = time.monotonic_ns()
            late[k] = now - deadline
            self.publish_period(k)
        end = time.monotonic_ns()
        cpu = time.process_time() - cpu0
        ack0 = time.monotonic()
        acked = all(p.wait_for_all_acked(Duration(seconds=ack_timeout_s))
                    for p in [*self.pubs.values(), *self.diag_pubs])
        ack_s = time.monotonic() - ack0
        wall_s = (end - t0) / 1e9
        # periods started in each 1 s window of the schedule's wall time
        windows: Counter[int] = Counter((k * dt + late[k]) // 1_000_000_000
                                        for k in range(periods))
        full = [windows[w] for w in range(int(wall_s))]  # complete windows only
        per_s = round(self.rate_hz)
        # max lateness (us) of the periods whose deadline falls in each second of the schedule
        late_by_s = [max(late[i:i + per_s]) / 1e3 for i in range(0, periods, per_s)]
        burst = longest = 0
        for x in late:
            burst = burst + 1 if x > dt else 0
            longest = max(longest, burst)
        return {
            "rate_hz": self.rate_hz,
            "periods": periods,
            "wall_s": wall_s,
            "achieved_periods_per_s": periods / wall_s if wall_s > 0 else float("nan"),
            "min_periods_in_1s_window": min(full) if full else None,
            "max_periods_in_1s_window": max(full) if full else None,
            "lateness_p50_us": stats.percentile(late, 50.0) / 1e3 if periods else math.nan,
            "lateness_p99_us": stats.percentile(late, 99.0) / 1e3 if periods else math.nan,
            "lateness_max_us": max(late) / 1e3 if periods else math.nan,
            "lateness_max_at_s": (max(range(periods), key=late.__getitem__) * dt / 1e9
                                  if periods else float("nan")),
            "periods_late_over_1_period_first_1s": sum(
                1 for x in late[:round(self.rate_hz)] if x > dt),
            "periods_late_over_1_period": sum(1 for x in late if x > dt),
            "longest_catch_up_burst_periods": longest,
            "max_lateness_us_by_second": late_by_s,
            "periods_started_by_wall_second": [windows[w] for w in range(int(wall_s) + 1)],
            "cpu_s": cpu,
            "all_acked": acked,
            "ack_wait_s": ack_s,
            "start_monotonic_s": t0 / 1e9,
            "end_monotonic_s": end / 1e9,
            "published": dict(self.published),
            "published_total": sum(self.published.values()),
        }

    def destroy(self) -> None:
        """Destroy the node."""
        self.node.destroy_node()


def main() -> int:
    """Command line: see the module docstring.

    Exit status 0; 1 when not all was acknowledged; 2 when no subscriber matched in time.
    """
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration-s", type=float, default=60.0)
    ap.add_argument("--rate-hz", type=float, default=2000.0)
    ap.add_argument("--domain-id", type=int,
                    default=int(os.environ.get("ROS_DOMAIN_ID", "50")))
    ap.add_argument("--wait-subscribers", type=int, default=1,
                    help="matched subscriptions every publisher needs before the start")
    ap.add_argument("--wait-timeout-s", type=float, default=60.0)
    ap.add_argument("--ack-timeout-s", type=float, default=30.0)
    ap.add_argument("--depth", type=int, default=PUBLISH_DEPTH,
                    help=f"publisher history depth (keep last; default {PUBLISH_DEPTH}, the "
                         f"graph's nodes')")
    ap.add_argument("--json", default=None, help="write the result here")
    args = ap.parse_args()
    reduce_timer_slack()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=args.domain_id)
    try:
        load = TopicLoad(ctx, args.rate_hz, args.depth)
        if not load.wait_for_subscribers(args.wait_subscribers, args.wait_timeout_s):
            print(f"topic_load: not every publisher had {args.wait_subscribers} subscription(s) "
                  f"within {args.wait_timeout_s} s", file=sys.stderr)
            return 2
        res = load.run(args.duration_s, args.ack_timeout_s)
        load.destroy()
    finally:
        rclpy.try_shutdown(context=ctx)
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    print(f"topic_load: {res['periods']} periods in {res['wall_s']:.2f} s = "
          f"{res['achieved_periods_per_s']:.1f} periods/s (target {args.rate_hz:g}; 1 s windows "
          f"{res['min_periods_in_1s_window']}-{res['max_periods_in_1s_window']}); lateness p50 "
          f"{res['lateness_p50_us']:.0f} us, p99 {res['lateness_p99_us']:.0f} us, max "
          f"{res['lateness_max_us']:.0f} us; {res['periods_late_over_1_period']} periods more "
          f"than one period late (longest burst {res['longest_catch_up_burst_periods']}); "
          f"published {res['published_total']}; CPU {res['cpu_s']:.1f} s; all acknowledged "
          f"{res['all_acked']} after {res['ack_wait_s']:.2f} s", file=sys.stderr)
    return 0 if res["all_acked"] else 1


if __name__ == "__main__":
    sys.exit(main())
