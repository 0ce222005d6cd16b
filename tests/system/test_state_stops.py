"""Fault injection, launch-free and in lockstep: the plant's CylinderState stops for 0.5 s.

The paper's test condition 1 input (3° platform roll at 0.1 Hz) runs 7 s through
roll_estimator → setpoint → controller → valve_driver → plant_sim with the real config files
(ARC); the scenario fault ``stop_state`` (boom_plant_sim.scenario) stops the plant's
``/boom/cylinder/state`` at t = 5 s for 0.5 s: the plant sends nothing on that topic, the rest
of the period (clock, heights, truth) goes on.

Expected behaviour, stated and checked here:

- the valve: at 0 V from the first periods of the stop to its end. The first periods of the stop
  nobody answers: the plant waits for them (lockstep) until the valve driver's watchdog (2 ms of
  node clock, config/valve_driver.yaml) or the plant's lockstep timeout releases them, at 0 V;
  once the state is ``state_timeout_s`` = 5 ms old, setpoint and controller hold by themselves
  and the command is 0 V with ``enabled = false`` every period;
- ``/boom/controller/status``: ``holding`` with the reason "state stale" during the stop, not
  holding after it; ``/diagnostics`` (controller: input guard) goes WARN "holding: state stale"
  and back to OK-or-WARN "running", with one hold and one re-engagement counted;
- re-engage: the setpoint starts at the measured cylinder position and hands over to the roll
  target in 0.5 s (C³ blend; the filter kept running on the roll and the last stroke), the
  command starts at 0 V; measured 0.22 V per period at most, below steady ARC operation;
- the boom: the valve at null for 0.5 s lets the platform roll through the locked cylinder;
  the largest roll to target in the stop and the 1.5 s after it stays inside the safe envelope
  |β| ≤ 1.6° (docs/SAFETY.md: the 14 m boom tip keeps ≥ 0.1 m of its 0.5 m clearance);
  measured 0.48° at t = 6.05 s (0.03° before the stop), 3 lost lockstep periods.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from boom_arc_controller.controller_node import RELIABLE
from boom_bringup.ros_graph import Graph
from boom_msgs.msg import ControllerStatus, CylinderSetpoint, ValveCommand
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
_domains = domain_ids(50, 6)


def _subscribe(node: Node, msg_type: Any, topic: str, fn: Callable[[Any], None],
               qos: Any = RELIABLE) -> None:
    """create_subscription with an untyped callback (the message classes have no stubs)."""
    node.create_subscription(msg_type, topic, fn, qos)

DT = 0.0005
STOP_S, STOP_LEN_S, DURATION_S = 5.0, 0.5, 7.0
SAFE_ROLL_DEG = 1.6  # docs/SAFETY.md
STATE_TIMEOUT_S = 0.005  # config/controller.yaml, config/setpoint.yaml


def _scenario(path: Path) -> Path:
    tc1 = yaml.safe_load((ROOT / "scenarios" / "paper_tc1.yaml").read_text())
    tc1.update(name="tc1_state_stops", duration_s=DURATION_S, metrics={"window_s": DURATION_S},
               faults=[{"kind": "stop_state", "sensor": "state", "start_s": STOP_S,
                        "duration_s": STOP_LEN_S}])
    path.write_text(yaml.safe_dump(tc1))
    return path


@dataclass
class Run:
    roll_deg: np.ndarray
    valve_v: np.ndarray
    lost: int
    commands: dict[float, tuple[float, bool]] = field(default_factory=dict)
    setpoints: dict[float, tuple[float, bool]] = field(default_factory=dict)
    status: list[tuple[float, bool, str, str]] = field(default_factory=list)
    diags: list[tuple[float, int, str, dict[str, str]]] = field(default_factory=list)

    def window(self, a: np.ndarray, t0: float, t1: float) -> np.ndarray:
        return a[round(t0 / DT):round(t1 / DT)]


def _t(msg: Any) -> float:
    return float(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    scenario = _scenario(tmp_path_factory.mktemp("state_stops") / "tc1_state_stops.yaml")
    graph = Graph(CONFIG, {"controller": {"controller": "arc"},
                           "plant_sim": {"scenario": str(scenario)}}, domain_id=next(_domains))
    rec = Run(np.zeros(0), np.zeros(0), 0)

    def on_status(m: ControllerStatus) -> None:
        rec.status.append((_t(m), m.holding, m.hold_reason, m.mode))

    def on_diag(m: DiagnosticArray) -> None:
        for s in m.status:
            if s.name == "controller: input guard":
                rec.diags.append((_t(m), s.level[0], s.message,
                                  {kv.key: kv.value for kv in s.values}))

    probe = Node("state_stops_probe", context=graph.context)
    _subscribe(probe, ControllerStatus, "/boom/controller/status", on_status, RELIABLE)
    _subscribe(probe, DiagnosticArray, "/diagnostics", on_diag, 100)
    _subscribe(probe, ValveCommand, "/boom/valve/command",
        lambda m: rec.commands.__setitem__(round(_t(m), 4), (m.voltage_v, m.enabled)), RELIABLE)
    _subscribe(probe, CylinderSetpoint, "/boom/cylinder/setpoint",
        lambda m: rec.setpoints.__setitem__(round(_t(m), 4), (m.position_m, m.valid)), RELIABLE)
    graph.executor.add_node(probe)
    try:
        graph.spin_until(lambda: False)
        plant = graph.plant
        assert not plant.failed, plant.failed
        rec.roll_deg = np.degrees(np.asarray(plant.roll_trace()))
        rec.valve_v = np.asarray(plant.valve_trace)
        rec.lost = plant.lost
    finally:
        probe.destroy_node()
        graph.close()
    return rec


def test_the_valve_is_null_while_the_state_is_missing(run: Run) -> None:
    assert run.roll_deg.size == round(DURATION_S / DT)
    assert np.all(np.isfinite(run.valve_v))
    # before the stop the ARC drives the valve
    assert np.max(np.abs(run.window(run.valve_v, 1.0, STOP_S))) > 0.1
    # the periods nobody could answer are released at 0 V (watchdog or lockstep timeout);
    # one period after the stop began the valve is at 0 V until the stop ends
    assert np.all(run.window(run.valve_v, STOP_S + DT, STOP_S + STOP_LEN_S) == 0.0)
    assert run.lost <= round(STATE_TIMEOUT_S / DT)  # at most the periods before "stale"
    # from state_timeout_s on, the controller itself commands the hold every period
    k0 = STOP_S + STATE_TIMEOUT_S + DT
    holds = [run.commands[round(k0 + i * DT, 4)]
             for i in range(round((STOP_LEN_S - STATE_TIMEOUT_S) / DT) - 1)]
    assert all(v == 0.0 and not en for v, en in holds)
    assert all(not run.setpoints[round(k0 + i * DT, 4)][1] for i in range(100))


def test_status_and_diagnostics_say_why(run: Run) -> None:
    during = [s for s in run.status if STOP_S + 0.01 <= s[0] < STOP_S + STOP_LEN_S]
    assert during and all(h and r == "state stale" and m == "hold" for _, h, r, m in during)
    after = [s for s in run.status if s[0] >= STOP_S + STOP_LEN_S + 0.01]
    assert after and not any(h for _, h, _, _ in after)
    entering = [d for d in run.diags if STOP_S <= d[0] < STOP_S + 0.01]
    assert entering and entering[0][1] == 1 and entering[0][2].startswith("holding: state stale")
    final = run.diags[-1]
    assert final[3]["holding"] == "False" and final[3]["holds"] == "1"
    assert final[3]["reengages"] == "1"


def test_reengage_after_the_stop_is_bumpless(run: Run) -> None:
    # the first period with a state again may still be answered with a hold (its roll came
    # before its state); the first command that drives the valve again is 0 V
    t_back = min(t for t, (_, en) in run.commands.items() if t >= STOP_S and en)
    assert STOP_S + STOP_LEN_S <= t_back <= STOP_S + STOP_LEN_S + 2 * DT
    assert run.commands[round(t_back, 4)] == (0.0, True)
    # the setpoint starts at the cylinder and moves on without a step: y_d per period
    ys = [run.setpoints[round(t_back + i * DT, 4)][0] for i in range(1000)]
    dy = max(abs(b - a) for a, b in itertools.pairwise(ys))
    u = run.window(run.valve_v, t_back, t_back + 0.5)
    du = np.abs(np.diff(u))
    normal = float(np.max(np.abs(np.diff(run.window(run.valve_v, 2.0, STOP_S)))))
    first_10ms = float(np.max(np.abs(u[:20])))
    print(f"re-engage at t = {t_back:.4f} s: |u| <= {first_10ms:.3f} V over the first 10 ms, "
          f"max |du| {du.max():.3f} V/period over 0.5 s (ARC before the stop: {normal:.3f}), "
          f"max |dy_d| {dy * 1e6:.1f} um/period")
    # measured: 0.62 V over the first 10 ms, 0.22 V per period at most (below the 0.27 V of
    # steady ARC operation), 37 µm per period of y_d (the 0.5 s C³ blend)
    assert first_10ms < 1.0
    assert du.max() < max(3.0 * normal, 0.05)  # the bumpless rule of tests/system/test_graph.py
    assert dy < 1e-4


def test_the_boom_stays_inside_the_safe_envelope(run: Run) -> None:
    before = float(np.max(np.abs(run.window(run.roll_deg, 1.0, STOP_S))))
    worst = float(np.max(np.abs(run.window(run.roll_deg, STOP_S, DURATION_S))))
    k = int(np.argmax(np.abs(run.window(run.roll_deg, STOP_S, DURATION_S))))
    print(f"largest roll to target: {before:.3f} deg before the stop, {worst:.3f} deg in the "
          f"stop and the {DURATION_S - STOP_S - STOP_LEN_S:g} s after it (at "
          f"t = {STOP_S + k * DT:.4f} s); lost periods {run.lost}")
    assert worst < SAFE_ROLL_DEG
    assert worst > before  # the hold costs something: the valve was at null
