"""Every config/<node>.yaml of the registry's nodes holds exactly its node's schema parameters,
all valid, and docs/PARAMETERS.md has one table row per parameter with its default."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
import yaml

from boom_bringup.registry import NODES as REGISTRY
from boom_bringup.registry import config_file

ROOT = Path(__file__).resolve().parents[2]
NODES = {n.name: n.params_module for n in REGISTRY}
"""Node name -> the module of its schema, from the node registry."""
# The shipped files are the sprayer's: no node follows /clock (boom_graph sets use_sim_time
# for a simulated run itself). Without the line: the time sources (plant_sim, replay).
NO_CLOCK_LINE = {"plant_sim", "replay"}
# one line per file that shows the unit and range comment is written
COMMENTED_LINE = {
    "roll_estimator": "sensor_positions_m: [13.0, -13.0]  # [m], each in [-50, 50]",
    "valve_driver": "max_voltage_v: 10.0  # [V], in (0, 10]",
    "setpoint": "stroke_limit_m: 0.095  # [m], in [0.001, 0.1]",
    "controller": "arc.k1: 50.0  # [1/s], in (0, 10000]",
    "command_mux": "failover_s: 0.001  # [s], in (0, 1]",
    "plant_sim": "lockstep_timeout_s: 1.0  # [s], in [0.001, 60]",
    "rerun_view": "rate_hz: 50.0  # [Hz], in [0.01, 1000]",
    "height_sensor": "sim_distance_m: 1.0  # [m], in [0, 100]",
    "cylinder_sensor": "sim_position_m: 0.0  # [m], in [-0.1, 0.1]",
    "recorder": "max_bag_size_mb: 0.0  # [MiB], in [0, 1000000], read-only",
    "replay": "rate: 1.0  # in (0, 1000], read-only",
}


@pytest.mark.parametrize("node", sorted(NODES))
def test_config_file_matches_schema(node: str) -> None:
    schema = importlib.import_module(NODES[node]).SCHEMA
    text = config_file(node).read_text()
    data = yaml.safe_load(text)
    assert list(data) == [node]
    params = data[node]["ros__parameters"]
    assert params.pop("use_sim_time", None) is (None if node in NO_CLOCK_LINE else False)
    assert list(params) == list(schema.names())
    assert schema.validate(params) == []
    assert COMMENTED_LINE[node] in text


@pytest.mark.parametrize("node", sorted(NODES))
def test_docs_table_lists_every_parameter_with_its_default(node: str) -> None:
    """docs/PARAMETERS.md has one row per parameter: | `name` | type | `default` | ..."""
    schema = importlib.import_module(NODES[node]).SCHEMA
    doc = (ROOT / "docs" / "PARAMETERS.md").read_text()
    section = doc.split(f"## {node} (")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    assert [r.split("`")[1] for r in rows] == list(schema.names())
    for row, p in zip(rows, schema.params, strict=True):
        shown = yaml.safe_load(row.split("|")[3].strip().strip("`"))
        expected = list(p.default) if isinstance(p.default, tuple) else p.default
        if isinstance(shown, list):
            shown = [float(x) for x in shown]
        assert shown == expected, (p.name, shown, expected)


def test_every_config_file_belongs_to_a_node_of_the_registry() -> None:
    """No stale config file: each <node>.yaml in the config folder is a registry node's."""
    folder = config_file("controller").parent
    assert sorted(p.stem for p in folder.glob("*.yaml")) == sorted(NODES)


def test_registry_names_real_nodes_and_executables() -> None:
    """Each entry's class, schema and console script exist as the registry says."""
    import importlib.metadata

    scripts = {(ep.dist.name if ep.dist else "", ep.name): ep.value
               for ep in importlib.metadata.entry_points(group="console_scripts")}
    for n in REGISTRY:
        module = importlib.import_module(n.node_module)
        assert hasattr(module, n.node_class), n
        assert importlib.import_module(n.params_module).SCHEMA.node == n.name
        assert scripts[(n.package, n.executable)] == f"{n.node_module}:main", n


def test_every_topic_a_graph_node_reads_has_a_publisher_in_the_graph() -> None:
    """The registry's topic table is the graph: nothing subscribed is left without a source
    (but the operator's manual command, which comes from outside the simulated run)."""
    from boom_bringup.registry import GRAPH

    published = {t for n in GRAPH for t in n.publishes}
    orphans = {t for n in GRAPH for t in n.subscribes} - published
    assert orphans == {"/boom/valve/manual"}


def test_the_graph_picture_has_one_lane_per_topic_and_its_subscribers(tmp_path: Path) -> None:
    from boom_bringup.graph_picture import draw, edges, lanes
    from boom_bringup.registry import GRAPH

    assert ("valve_driver", "plant_sim", "/boom/valve/applied") in edges(GRAPH)
    assert ("plant_sim", "roll_estimator", "/boom/height/left") in edges(GRAPH)
    by_topics = {topics: (pub, set(subs)) for topics, pub, subs in lanes(GRAPH)}
    assert by_topics["/boom/cylinder/state"] == (
        "plant_sim", {"setpoint", "controller", "valve_driver"})
    assert by_topics["/boom/height/left, /boom/height/right"] == (
        "plant_sim", {"roll_estimator"})
    assert not any("/clock" in topics for topics in by_topics)
    out = tmp_path / "graph.svg"
    draw(GRAPH, out)
    # the README's picture is this one (python -m boom_bringup.graph_picture --out ...)
    assert out.read_bytes() == (ROOT / "docs" / "node_graph.svg").read_bytes()


def test_the_graph_picture_replaces_a_file_only_with_force(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from boom_bringup.graph_picture import main

    mine = tmp_path / "mine.svg"
    mine.write_text("the user's own picture")
    assert main(["--out", str(mine)]) == 2
    assert "exists" in capsys.readouterr().err and mine.read_text() == "the user's own picture"
    link = tmp_path / "link.svg"
    link.symlink_to(mine)
    assert main(["--out", str(link), "--force"]) == 2  # never through a link
    assert mine.read_text() == "the user's own picture"
    assert main(["--out", str(mine), "--force"]) == 0
    assert mine.read_bytes().startswith(b"<?xml")
