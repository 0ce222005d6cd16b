"""The valve driver's modes in the lockstep graph: monitor-only runs the whole chain with the
valve at exactly 0 V, and the lockstep does not stall (the driver answers every command)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node

from boom_bringup.ros_graph import Graph
from boom_msgs.msg import ValveCommand
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
_domains = domain_ids(66, 4)


def test_monitor_only_graph_computes_but_never_drives_the_valve() -> None:
    graph = Graph(CONFIG, {
        "valve_driver": {"monitor_only": True},
        "plant_sim": {"scenario": str(TC1), "duration_s": 1.0},
    }, domain_id=next(_domains))
    probe = Node("monitor_probe", context=graph.context)
    commands: list[float] = []
    applied: list[tuple[float, bool]] = []

    def on_command(m: Any) -> None:
        commands.append(float(m.voltage_v))

    def on_applied(m: Any) -> None:
        applied.append((float(m.voltage_v), bool(m.enabled)))

    probe.create_subscription(ValveCommand, "/boom/valve/command", on_command, 10)
    probe.create_subscription(ValveCommand, "/boom/valve/applied", on_applied, 10)
    graph.executor.add_node(probe)
    try:
        graph.spin_until(lambda: False)
        for _ in range(20):
            graph.executor.spin_once(timeout_sec=0.01)
        plant, driver = graph.plant, graph.nodes["valve_driver"]
        assert plant.finished and not plant.failed
        u = np.asarray(plant.valve_trace)
        assert len(u) == 2000 and np.all(u == 0.0)
        assert driver.mode == "monitor_only" and driver.logic.stats.trips == 0
        # the controller ran and asked for a voltage; none of it was applied
        assert len(commands) > 1000 and any(v != 0.0 for v in commands)
        assert applied and all(a == (0.0, False) for a in applied)
    finally:
        graph.executor.remove_node(probe)
        probe.destroy_node()
        graph.close()
