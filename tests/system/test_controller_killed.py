"""Fault injection, launch-free and in lockstep: the controller node dies mid-run.

Expected behaviour (docs/DRIVERS.md):

- the valve driver's watchdog trips at the first tick at or after t_last + deadline_s
  (t_last: when the last command arrived; deadline 2 ms = 4 periods), i.e. 4 periods after the
  last command; the three periods in between have no command and the plant counts them lost,
  holding the valve at 0 V itself (a machine that stalls the process for longer than
  lockstep_timeout_s loses more periods; they are held at 0 V too);
- from the trip on the driver answers every period with 0 V (enabled false), so the lockstep
  plant runs on at full speed: the valve gets the last command for one period (the command
  computed at t_k is applied over [t_k+1, t_k+2)) and exactly 0 V from then to the end;
- /diagnostics gets one ERROR status from valve_driver, mode watchdog, stamped at the trip;
- the closed valve locks the cylinder (its position creeps by leakage only) so the boom rides
  the platform like a passive boom with the stroke frozen at its last position: the stroke stays
  inside the soft limits and the roll to target below the passive boom's (the bound below), but
  the boom leaves the 1.6° safe envelope of docs/SAFETY.md (measured 5.06°). A dead controller
  is covered by the hot standby instead (tests/system/test_standby.py: 0.029°).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from boom_bringup.ros_graph import Graph
from boom_msgs.msg import PlantTruth
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
_domains = domain_ids(62, 4)

DT = 0.0005
KILL_K = 5000          # t = 2.5 s: platform roll at its +3 deg peak, the controller's largest
END_S = 6.5            # compensation; 4 s after the kill, down through the platform's -3 deg
DEADLINE_PERIODS = 4   # config/valve_driver.yaml deadline_s 0.002 / control period 0.0005
PASSIVE_AMPLITUDE_DEG = 3.21
"""Paper TC1 passive boom roll amplitude (deg)."""


def test_controller_killed_mid_run_nulls_the_valve_and_keeps_the_boom_safe() -> None:
    graph = Graph(CONFIG, {
        "controller": {"controller": "arc"},
        # a lost period waits 0.5 s of wall time here instead of 1 s (the test's run time)
        "plant_sim": {"scenario": str(TC1), "duration_s": END_S, "lockstep_timeout_s": 0.5},
    }, domain_id=next(_domains))
    probe = Node("fault_probe", context=graph.context)
    diags: list[DiagnosticArray] = []
    truth: dict[int, PlantTruth] = {}
    probe.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)

    def on_truth(m: Any) -> None:
        truth[int(m.step)] = m

    probe.create_subscription(PlantTruth, "/sim/truth", on_truth, 10)
    graph.executor.add_node(probe)
    try:
        plant, driver = graph.plant, graph.nodes["valve_driver"]
        graph.spin_until(lambda: plant.rig.k >= KILL_K)
        lost_before = plant.lost  # periods a stalled machine may lose (none on a quiet one)
        controller = graph.nodes.pop("controller")
        graph.executor.remove_node(controller)
        controller.destroy_node()
        graph.spin_until(lambda: False)  # to the end of the run
        for _ in range(20):  # the last messages in flight
            graph.executor.spin_once(timeout_sec=0.01)

        assert plant.finished and not plant.failed
        assert driver.logic.stats.trips == 1
        t_last_ns = driver.logic.last_command_ns
        t_trip_ns = driver.logic.stats.last_trip_ns
        assert t_last_ns is not None and t_trip_ns is not None
        k_last = round(t_last_ns * 1e-9 / DT)
        k_trip = round(t_trip_ns * 1e-9 / DT)
        assert KILL_K - 2 <= k_last <= KILL_K + 2
        # the null comes exactly at the deadline (within one period is the requirement)
        assert k_trip - k_last == DEADLINE_PERIODS
        # the periods between the last command and the trip had no command: lost (a machine
        # stalled past lockstep_timeout_s can lose more, never fewer)
        assert plant.lost - lost_before >= DEADLINE_PERIODS - 1

        u = np.asarray(plant.valve_trace)
        n = round(END_S / DT)
        assert len(u) == n
        assert np.any(u[: k_last + 2] != 0.0)  # the controller was driving the valve
        assert np.all(u[k_last + 2:] == 0.0)   # exactly 0 V from the period after its last

        errors = [
            (d.header.stamp, s) for d in diags for s in d.status
            if s.name.startswith("valve_driver") and s.level == b"\x02"
        ]
        assert len(errors) == 1
        stamp, status = errors[0]
        values = {kv.key: kv.value for kv in status.values}
        assert values["mode"] == "watchdog" and values["watchdog_tripped"] == "True"
        assert stamp.sec * 1_000_000_000 + stamp.nanosec == t_trip_ns

        # the boom after the kill
        steps = range(k_last, n)
        stroke = np.array([truth[k].stroke_m for k in steps if k in truth])
        roll_deg = np.degrees(np.abs(plant.roll_trace()[k_last:]))
        assert len(stroke) > 0.95 * len(steps)
        y_kill = stroke[0]
        creep_m = float(np.max(np.abs(stroke - y_kill)))
        platform_kill_deg = 3.0 * abs(math.sin(0.2 * math.pi * k_last * DT))
        bound_deg = 1.1 * (PASSIVE_AMPLITUDE_DEG + platform_kill_deg)
        print(f"\nkilled at k={k_last} (t={k_last * DT:.4f} s, stroke {1e3 * y_kill:.2f} mm), "
              f"watchdog trip at k={k_trip}, lost {plant.lost}; after the kill: largest roll "
              f"to target {roll_deg.max():.3f} deg (bound {bound_deg:.2f}), stroke creep "
              f"{1e3 * creep_m:.3f} mm, largest |stroke| {1e3 * np.max(np.abs(stroke)):.2f} mm")
        assert creep_m < 1.0e-3                        # the closed valve holds the cylinder
        assert np.max(np.abs(stroke)) < 0.097          # inside the soft limits
        assert roll_deg.max() < bound_deg
        assert roll_deg.max() > 1.6  # out of the safe envelope: why the standby exists
    finally:
        graph.executor.remove_node(probe)
        probe.destroy_node()
        graph.close()
