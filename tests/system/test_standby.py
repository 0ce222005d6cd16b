"""Hot standby: the primary controller node dies mid-run and the standby takes over.

The graph with ``standby=True`` (boom_bringup.ros_graph.standby_setup): a second controller
(``controller_standby``, the same law and parameters) computes every period from the same
inputs and publishes on /boom/valve/command_standby; the command_mux passes the primary's
commands to the valve driver and, from the first standby command stamped more than
``failover_s`` (1 ms, config/command_mux.yaml) after the primary's newest, the standby's.
Compare tests/system/test_controller_killed.py: the same kill without a standby nulls the valve
and the boom rides the platform, out of the 1.6° envelope of docs/SAFETY.md.

Expected: the two periods between the primary's last command and the failover have no command
(the lockstep plant counts them lost and holds 0 V itself), the valve gets the standby's
commands from then on, the standby's law has run in the shadow all along (its commands equal
the primary's to the last bit while both ran), /diagnostics gets one ERROR from the mux, and
the roll to target stays inside the envelope.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter

from boom_bringup.ros_graph import Graph
from boom_msgs.msg import ValveCommand
from boom_ros_toolkit.stamp_pairing import stamp_ns
from boom_sensors.roll_estimator_node import QOS
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
_domains = domain_ids(91, 4)

DT = 0.0005
KILL_K = 5000  # t = 2.5 s, as tests/system/test_controller_killed.py
END_S = 6.5
SAFE_ROLL_DEG = 1.6  # docs/SAFETY.md


def keep(into: dict[int, float]) -> Any:
    """A subscription callback that keeps the first command voltage of each stamp."""
    def on_command(m: Any) -> None:
        into.setdefault(stamp_ns(m), float(m.voltage_v))

    return on_command


def test_standby_takes_over_from_a_killed_controller_and_keeps_the_boom_in_the_envelope(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # discovery limited to this process (all nodes are in it); lockstep_timeout_s 10 s: a stall
    # of this shared machine must not lose a period (0 V) for reasons that are not the fault;
    # only the two periods the kill costs wait 0.5 s each (set around the kill below)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    graph = Graph(CONFIG, {
        "controller": {"controller": "arc"},
        "plant_sim": {"scenario": str(TC1), "duration_s": END_S, "lockstep_timeout_s": 10.0},
    }, domain_id=next(_domains), standby=True)
    probe = Node("standby_probe", context=graph.context)
    primary: dict[int, float] = {}
    standby: dict[int, float] = {}
    diags: list[Any] = []

    def on_diag(m: Any) -> None:
        diags.extend((stamp_ns(m), s) for s in m.status)

    probe.create_subscription(ValveCommand, "/boom/valve/command", keep(primary), QOS)
    probe.create_subscription(ValveCommand, "/boom/valve/command_standby", keep(standby), QOS)
    probe.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
    graph.executor.add_node(probe)
    try:
        plant, mux = graph.plant, graph.nodes["command_mux"].mux
        driver = graph.nodes["valve_driver"]
        assert driver.values["command_topic"] == "/boom/valve/command_selected"
        graph.spin_until(lambda: plant.rig.k >= KILL_K)
        lost_before = plant.lost
        plant.set_parameters([Parameter("lockstep_timeout_s", value=0.5)])
        controller = graph.nodes.pop("controller")
        graph.executor.remove_node(controller)
        controller.destroy_node()
        graph.spin_until(lambda: mux.active == "standby")
        plant.set_parameters([Parameter("lockstep_timeout_s", value=10.0)])
        graph.spin_until(lambda: False)
        for _ in range(20):  # the last messages in flight
            graph.executor.spin_once(timeout_sec=0.01)
        assert plant.finished and not plant.failed

        # the standby was a bit-exact shadow while both ran: every period the probe received
        # from both (it joins after the plant's first samples)
        assert mux.primary_ns is not None
        k_last = mux.primary_ns // 500_000  # the primary's last command
        both = sorted(set(primary) & set(standby))
        assert len(both) >= k_last + 1 - 50
        diff = [(k * 1e-9, primary[k], standby[k]) for k in both if primary[k] != standby[k]]
        assert not diff, (len(diff), diff[:5], diff[-3:])
        # failover: the first standby command more than 1 ms after the primary's last
        assert mux.active == "standby" and mux.counters.failovers == 1
        assert mux.counters.failover_ns == (k_last + 3) * 500_000
        assert plant.lost - lost_before >= 2  # periods k_last+1, k_last+2 had no command
        assert driver.logic.stats.trips == 0  # the 2 ms deadline never passed
        # the valve: the standby's commands from the failover on (applied one period later)
        u = np.asarray(plant.valve_trace)
        assert len(u) == round(END_S / DT)
        k_fail = k_last + 3
        later = [(k // 500_000, v) for k, v in sorted(standby.items())
                 if k_fail <= k // 500_000 < len(u) - 1]
        assert len(later) == len(u) - 1 - k_fail
        assert all(u[k + 1] == v for k, v in later)
        assert np.count_nonzero(u[k_fail + 1:] == 0.0) == 0
        reports = [(t, s) for t, s in diags if s.name == "command_mux: command source"]
        first_error = next(i for i, (_, s) in enumerate(reports) if s.level == b"\x02")
        assert all(s.level == b"\x00" for _, s in reports[:first_error])
        assert reports[first_error][0] == mux.counters.failover_ns  # at once, then every 1 s
        assert all(s.level == b"\x02" and s.message.startswith("standby in command since")
                   for _, s in reports[first_error:])
        # the boom: inside the envelope all along (measured: see docs/SAFETY.md "Hot standby")
        roll_deg = np.degrees(np.abs(plant.roll_trace()))
        assert roll_deg[round(1.0 / DT):].max() < 0.1
        print(f"\nkilled at k={k_last}, failover at k={k_fail}, lost {plant.lost}; largest roll "
              f"to target after the kill {roll_deg[k_last:].max():.4f} deg, before "
              f"{roll_deg[round(1.0 / DT):k_last].max():.4f} deg")
        assert roll_deg[k_last:].max() < SAFE_ROLL_DEG
    finally:
        graph.executor.remove_node(probe)
        probe.destroy_node()
        graph.close()


def _gain_change_run(follow: bool) -> tuple[Any, Any, dict[int, float], dict[int, float]]:
    """1.5 s with the standby; at 0.5 s the primary's arc.k1 goes 50 -> 80 at run time."""
    overrides: dict[str, dict[str, Any]] = {
        "controller": {"controller": "arc"},
        "plant_sim": {"scenario": str(TC1), "duration_s": 1.5, "lockstep_timeout_s": 10.0}}
    if not follow:
        overrides["controller_standby"] = {"follow_node": ""}
    graph = Graph(CONFIG, overrides, domain_id=next(_domains), standby=True)
    probe = Node("standby_probe", context=graph.context)
    primary: dict[int, float] = {}
    standby: dict[int, float] = {}
    probe.create_subscription(ValveCommand, "/boom/valve/command", keep(primary), QOS)
    probe.create_subscription(ValveCommand, "/boom/valve/command_standby", keep(standby), QOS)
    graph.executor.add_node(probe)
    try:
        primary_node, standby_node = graph.nodes["controller"], graph.nodes["controller_standby"]

        def at_a_period_boundary() -> bool:
            # both controllers have computed the same periods: with the in-process bus a spin
            # may end between their two computations of one period, and a gain set there
            # would take effect a period apart on the two
            last = primary_node.gate.last_out_ns
            return bool(graph.plant.rig.k >= 1000 and last == standby_node.gate.last_out_ns)

        graph.spin_until(at_a_period_boundary)
        (ok,) = primary_node.set_parameters([Parameter("arc.k1", value=80.0)])
        assert ok.successful
        graph.spin_until(lambda: False)
        for _ in range(20):  # the last messages in flight
            graph.executor.spin_once(timeout_sec=0.01)
        values = dict(graph.nodes["controller_standby"].values)
        followed = graph.nodes["controller_standby"].followed
        return values, followed, primary, standby
    finally:
        graph.executor.remove_node(probe)
        probe.destroy_node()
        graph.close()


def test_standby_copies_the_primarys_run_time_parameter_changes(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """follow_node (set by standby_setup): a gain set on the primary at run time reaches the
    standby, so a failover later hands the valve to the same law; without it they drift."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    values, followed, primary, standby = _gain_change_run(follow=True)
    assert values["follow_node"] == "/controller"
    assert values["arc.k1"] == 80.0 and followed == 1
    late = [k for k in sorted(set(primary) & set(standby)) if k >= 1_000 * 500_000]
    assert len(late) >= 1900
    gap = max(abs(primary[k] - standby[k]) for k in late)
    values0, followed0, primary0, standby0 = _gain_change_run(follow=False)
    assert values0["arc.k1"] == 50.0 and followed0 == 0
    gap0 = max(abs(primary0[k] - standby0[k]) for k in late if k in primary0 and k in standby0)
    print(f"\nlargest |u_primary - u_standby| after the change: {gap:.3g} V following, "
          f"{gap0:.3g} V not following")
    assert gap == 0.0
    assert gap0 > 0.01
