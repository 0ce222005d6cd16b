"""Fault scenarios through the lockstep graph, each run once per test session.

`run_fault` runs scenarios/faults/<name>.yaml through the one-process graph (ARC) with a probe on
/boom/roll and /diagnostics and keeps what both fault test files read: the true roll and the
applied voltage per period, the estimates, the estimator's reports and the plant's metrics
(tests/system/test_sensor_faults.py asserts the behaviour, tests/system/test_offline_graph.py
the equality with the offline chain). A run with the same scenario and estimator parameters is
taken from the cache: each costs 10 s of simulated graph time.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from boom_bringup.ros_graph import Graph
from boom_msgs.msg import RollEstimate
from boom_sensors.roll_estimator_node import QOS
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
FAULTS = ROOT / "scenarios" / "faults"
_domains = domain_ids(20, 10)
DT = 0.0005
_RUNS: dict[tuple[str, tuple[tuple[str, Any], ...]], Run] = {}


@dataclass
class Run:
    """What one faulted run produced."""

    roll_deg: np.ndarray  # true roll to target per period
    valve_v: np.ndarray  # applied voltage per period
    est: list[tuple[float, bool, float, tuple[int, ...], float, int]] = field(
        default_factory=list)
    """(t_s, valid, held_for_s, sensor_status, roll_rad, n_used) per /boom/roll message."""
    diags: list[tuple[float, str, int, str, dict[str, str]]] = field(default_factory=list)
    """(t_s, name, level, message, values) per roll_estimator DiagnosticStatus."""
    lost: int = 0
    metrics: dict[str, Any] = field(default_factory=dict)
    """The plant's metrics of the run (as boom_graph writes them)."""

    def k(self, t_s: float) -> int:
        return round(t_s / DT)

    def max_roll_deg(self, t0: float, t1: float) -> float:
        return float(np.max(np.abs(self.roll_deg[self.k(t0):self.k(t1)])))

    def est_between(self, t0: float, t1: float) -> list[tuple[float, bool, float, tuple[int, ...],
                                                         float, int]]:
        return [e for e in self.est if t0 <= e[0] < t1]

    def zero_v(self, t0: float, t1: float) -> int:
        """Periods with exactly 0 V applied in [t0, t1)."""
        return int(np.count_nonzero(self.valve_v[self.k(t0):self.k(t1)] == 0.0))

    def diag(self, name_part: str, t0: float, t1: float) -> list[tuple[int, str, dict[str, str]]]:
        return [(lv, msg, v) for t, name, lv, msg, v in self.diags
                if name_part in name and t0 <= t < t1]


def run_fault(scenario: str, estimator: dict[str, Any] | None = None) -> Run:
    """Run scenarios/faults/<scenario>.yaml through the lockstep graph (ARC), once a session.

    ``estimator``: roll_estimator parameter overrides (e.g. ``{"single_sensor_max_s": 0.0}``).
    """
    key = (scenario, tuple(sorted((estimator or {}).items())))
    if key not in _RUNS:
        _RUNS[key] = _run(scenario, estimator)
    return _RUNS[key]


def _run(scenario: str, estimator: dict[str, Any] | None) -> Run:
    # lockstep_timeout_s 10 s: on this shared 2-core machine a 1 s stall of the process
    # happens; a lost period would put 0 V on the valve for reasons that are not the fault.
    # Discovery limited to this process (all five nodes are in it): another graph on the
    # machine that happens to use the same domain cannot cross-talk.
    saved = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"
    try:
        graph = Graph(CONFIG, {"controller": {"controller": "arc"},
                               "roll_estimator": dict(estimator or {}),
                               "plant_sim": {"scenario": str(FAULTS / f"{scenario}.yaml"),
                                             "lockstep_timeout_s": 10.0}},
                      domain_id=next(_domains))
    finally:
        if saved is None:
            del os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = saved
    est: list[Any] = []
    diags: list[Any] = []

    def on_roll(m: RollEstimate) -> None:
        est.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.valid, m.held_for_s,
                    tuple(m.sensor_status), m.roll_rad, sum(m.sensor_valid)))

    def on_diag(m: DiagnosticArray) -> None:
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        for s in m.status:
            if s.name.startswith("roll_estimator"):
                diags.append((t, s.name, s.level[0], s.message,
                              {kv.key: kv.value for kv in s.values}))

    probe = Node("fault_probe", context=graph.context)
    probe.create_subscription(RollEstimate, "/boom/roll", on_roll, QOS)
    probe.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
    graph.executor.add_node(probe)
    try:
        graph.spin_until(lambda: False)
        plant = graph.plant
        assert not plant.failed, plant.failed
        run = Run(np.degrees(np.asarray(plant.roll_trace())), np.asarray(plant.valve_trace),
                  lost=plant.lost, metrics=dict(plant.metrics()))
    finally:
        probe.destroy_node()
        graph.close()
    # the lockstep start-up republishes period 0: keep one estimate per stamp
    seen: set[float] = set()
    for e in est:
        if e[0] not in seen:
            seen.add(e[0])
            run.est.append(e)
    run.diags = diags
    return run


