"""The scenarios this package ships (``scenarios/`` in its share), and finding one by name.

find_scenario("paper_tc1")                   -> <share>/scenarios/paper_tc1.yaml
find_scenario("faults/tc1_stuck")            -> <share>/scenarios/faults/tc1_stuck.yaml
find_scenario("my/own.yaml")                 -> my/own.yaml (a path that exists wins)
"""

from __future__ import annotations

from pathlib import Path

from boom_plant_sim.errors import ScenarioError
from boom_ros_toolkit.share import package_share

__all__ = ["find_scenario", "scenario_dir"]


def scenario_dir() -> Path:
    """The folder of the shipped scenarios (paper_tc1.yaml, examples/, faults/)."""
    return package_share("boom_plant_sim") / "scenarios"


def find_scenario(name_or_path: str | Path) -> Path:
    """A scenario file: the path itself when it exists, else a shipped scenario of that name.

    Raises:
        ScenarioError: Neither exists; the message names both places looked at.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = scenario_dir() / path
    for candidate in (shipped, shipped.with_name(shipped.name + ".yaml")):
        if candidate.is_file():
            return candidate
    raise ScenarioError(f"{name_or_path}: no such scenario file, and no shipped scenario of that "
                        f"name in {scenario_dir()}")
