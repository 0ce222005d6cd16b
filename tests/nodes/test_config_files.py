"""Every config/<node>.yaml holds exactly its node's schema parameters, all valid, and
docs/PARAMETERS.md has one table row per parameter with its default."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
NODES = {
    "roll_estimator": "boom_sensors.roll_estimator_node",
    "setpoint": "boom_arc_controller.setpoint_node",
    "controller": "boom_arc_controller.controller_node",
    "command_mux": "boom_arc_controller.command_mux_node",
    "valve_driver": "boom_arc_controller.valve_driver",
    "plant_sim": "boom_plant_sim.plant_sim_node",
    "rerun_view": "boom_tools.live_view",
    "height_sensor": "boom_sensors.height_sensor_node",
    "cylinder_sensor": "boom_sensors.cylinder_sensor_node",
    "recorder": "boom_tools.recorder",
    "replay": "boom_tools.replay",
}
# Not on /clock: the time source itself, and the live view (a /clock subscription would add a
# 2 kHz callback to the control executor; it stamps its samples with the messages' stamps).
# The hardware drivers stamp with the computer's clock: they are the sensors.
# replay is a time source (it publishes the bag's /clock).
WALL_CLOCK_NODES = {"plant_sim", "replay", "rerun_view", "height_sensor", "cylinder_sensor"}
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
    text = (ROOT / "config" / f"{node}.yaml").read_text()
    data = yaml.safe_load(text)
    assert list(data) == [node]
    params = data[node]["ros__parameters"]
    assert params.pop("use_sim_time", False) is (node not in WALL_CLOCK_NODES)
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
