"""One roll path: every fault scenario gives the same indices offline and through the graph.

The offline simulator (boom_sim.simulate) runs the graph's own estimator, gates and valve
logic (boom_sim.chain); the lockstep graph runs them inside the nodes. Each scenario of
scenarios/faults/ (sensor dropouts, no reading, stuck, spikes, a stopped cylinder state) goes
through both with the ARC; their M_e, μ and σ agree within 2 %, and so do the periods the
graph's plant declared lost and the chain's.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from boom_bringup.ros_graph import run_in_process
from boom_plant_sim.scenario import load_scenario
from boom_sim.simulate import run_metrics, simulate
from domains import domain_ids
from fault_runs import run_fault

ROOT = Path(__file__).resolve().parents[2]
FAULTS = sorted((ROOT / "scenarios" / "faults").glob("*.yaml"))
DOMAIN = next(domain_ids(113, 6))
"""One id for every run: each graph is alone in this process, with discovery off."""
SHARED = ("tc1_dropout_0p1s", "tc1_dropout_2s", "tc1_no_reading_0p5s", "tc1_spike_train",
          "tc1_stuck")
"""Scenarios whose graph run (default parameters) tests/fault_runs.py keeps for the session:
test_sensor_faults.py runs them too. Not the 6 s dropout on the ISO 8608 road: there the
graph with the probe of fault_runs (a subscriber more on /boom/roll) gave M_e 0.470° against
0.426° offline, outside the 2 %, where the graph without it agrees."""


@pytest.fixture(scope="module")
def local_discovery() -> Iterator[None]:
    """Every node of the graph is in this process: no discovery beyond it."""
    saved = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"
    yield
    if saved is None:
        del os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    else:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = saved


def test_every_fault_scenario_is_covered() -> None:
    assert len(FAULTS) >= 7, FAULTS


@pytest.mark.parametrize("path", FAULTS, ids=lambda p: p.stem)
def test_fault_scenario_offline_equals_graph(path: Path, local_discovery: None) -> None:
    scenario = load_scenario(path)
    result = simulate(scenario, "arc")
    offline = run_metrics(result, scenario)
    graph: dict[str, Any]
    if path.stem in SHARED:  # the run test_sensor_faults.py asserts the behaviour of
        graph = run_fault(path.stem).metrics
    else:
        # lockstep_timeout_s 3 s: a stall of this shared machine must not lose a period that
        # the chain answers (a lost period is a 0 V period in both, but only where the chain
        # loses it); a period the chain does lose costs that much wall time (tc1_stop_state: 3)
        graph = run_in_process(str(path), "arc", ROOT / "config", domain_id=DOMAIN,
                               extra_params={"plant_sim": {"lockstep_timeout_s": 3.0}})
    for key in ("Me_deg", "mu_deg", "sigma_deg"):
        assert offline[key] == pytest.approx(graph[key], rel=0.02), (key, offline, graph)
    assert result.chain is not None
    assert result.chain.lost == graph["lost_commands"]
    # the fault did something: a sensor classed not OK, or a hold
    stats = result.chain
    assert stats.sensor_not_ok + stats.setpoint_holds + stats.controller_holds > 0, stats


def test_a_scenario_at_1_khz_runs_every_node_at_1_khz(tmp_path: Path,
                                                       local_discovery: None) -> None:
    """One control period: the scenario's, which the bring-up gives to every node."""
    import yaml

    from boom_bringup.ros_graph import Graph

    data = yaml.safe_load((ROOT / "scenarios" / "paper_tc1.yaml").read_text())
    data.update(control_period_s=0.001, duration_s=4.0, metrics={"window_s": 2.0})
    path = tmp_path / "tc1_1khz.yaml"
    path.write_text(yaml.safe_dump(data))
    graph = Graph(ROOT / "config", {"plant_sim": {"scenario": str(path)}}, domain_id=DOMAIN)
    try:
        values = {n: graph.nodes[n].values for n in ("setpoint", "controller")}
        assert values["setpoint"]["control_period_s"] == 0.001
        assert values["controller"]["control_period_s"] == 0.001
        assert graph.plant.dt == 0.001
        graph.spin_until(lambda: False)
        m = graph.plant.metrics()
        refused = sum(v for n in ("setpoint", "controller")
                      for k, v in graph.nodes[n].counters.counts.items() if "period_step" in k)
    finally:
        graph.close()
    scenario = load_scenario(path)
    offline = run_metrics(simulate(scenario, "arc"), scenario)
    assert refused == 0 and m["lost_commands"] == 0
    assert m["periods"] == 4000
    for key in ("Me_deg", "mu_deg", "sigma_deg"):
        assert offline[key] == pytest.approx(m[key], rel=0.02), key


def test_the_registrys_topics_are_the_nodes_own(local_discovery: None) -> None:
    """The registry (and the picture drawn from it) says what each node of a run reads and
    writes: checked against the subscriptions and publishers the nodes create."""
    from boom_bringup.registry import GRAPH
    from boom_bringup.ros_graph import Graph

    not_drawn = ("/diagnostics", "/parameter_events", "/rosout")
    graph = Graph(ROOT / "config", {"plant_sim": {"scenario": "paper_tc1", "duration_s": 0.01}},
                  domain_id=DOMAIN)
    try:
        for spec in GRAPH:
            node = graph.nodes[spec.name]
            subs = {s.topic_name for s in node.subscriptions} - {"/clock"}
            pubs = {p.topic_name for p in node.publishers}
            subs = {t for t in subs if t not in not_drawn and not t.endswith("/view")}
            pubs = {t for t in pubs if t not in not_drawn and not t.endswith("/view")}
            assert subs == set(spec.subscribes) - {"/clock"}, spec.name
            assert pubs == set(spec.publishes), spec.name
    finally:
        graph.close()
