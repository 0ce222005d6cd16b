"""Print the parameter table of a node from its schema, in docs/PARAMETERS.md's format.

    .venv/bin/python tools/param_tables.py boom_arc_controller.controller_node
    .venv/bin/python tools/param_tables.py --update docs/PARAMETERS.md

``--update`` rewrites the table of every ``## <node> (<package>)`` section of the file from
the node's schema (prose around the tables is kept) and appends a section for a node that has
none yet.
"""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

TYPES = {bool: "bool", int: "integer", float: "double", str: "string", tuple: "double[]"}


def table(module: str) -> str:
    schema = importlib.import_module(module).SCHEMA
    lines = ["| name | type | default | unit | range | description |", "|---|---|---|---|---|---|"]
    for p in schema.params:
        d = p.default
        default = (f'"{d}"' if isinstance(d, str) else ("true" if d is True else "false")
                   if isinstance(d, bool) else (f"[{', '.join(f'{x:g}' for x in d)}]"
                                                if isinstance(d, tuple) else f"{d!r}"))
        allowed = p.allowed(with_unit=False).removeprefix("a finite number in ").removeprefix(
            "an integer in ")
        desc = p.description.replace("|", "\\|")
        if desc[0].isascii():
            desc = desc[0].upper() + desc[1:]
        desc = desc + ("" if desc.endswith(".") else ".") + (" Read-only." if p.read_only else "")
        lines.append(f"| `{p.name}` | {TYPES[type(d)]} | `{default}` | {p.unit or '—'} | "
                     f"{allowed} | {desc} |")
    return "\n".join(lines)


# node name -> (package, module holding its SCHEMA), in the order of docs/PARAMETERS.md
NODES = {
    "roll_estimator": ("boom_sensors", "boom_sensors.roll_estimator_node"),
    "height_sensor": ("boom_sensors", "boom_sensors.height_sensor_node"),
    "cylinder_sensor": ("boom_sensors", "boom_sensors.cylinder_sensor_node"),
    "valve_driver": ("boom_arc_controller", "boom_arc_controller.valve_driver"),
    "setpoint": ("boom_arc_controller", "boom_arc_controller.setpoint_node"),
    "controller": ("boom_arc_controller", "boom_arc_controller.controller_node"),
    "command_mux": ("boom_arc_controller", "boom_arc_controller.command_mux_node"),
    "plant_sim": ("boom_plant_sim", "boom_plant_sim.plant_sim_node"),
    "recorder": ("boom_tools", "boom_tools.recorder"),
    "replay": ("boom_tools", "boom_tools.replay"),
    "rerun_view": ("boom_tools", "boom_tools.live_view"),
}


def update(path: Path) -> list[str]:
    """Rewrite every node's table in ``path``; return the names of the sections appended."""
    text = path.read_text(encoding="utf-8")
    appended = []
    for node, (pkg, module) in NODES.items():
        try:
            new = table(module)
        except (ImportError, AttributeError):
            continue  # a node that does not exist (yet) in this checkout
        head = f"## {node} ({pkg})"
        if head not in text:
            text = (text.rstrip("\n") + f"\n\n{head}\n\n`ros2 run {pkg} {node} --ros-args "
                    f"--params-file config/{node}.yaml`.\n\n{new}\n")
            appended.append(node)
            continue
        start = text.index(head)
        end = text.find("\n## ", start + len(head))
        end = len(text) if end < 0 else end
        section = re.sub(r"(?m)^\| name \| type .*\n(?:^\|.*\n?)*", new + "\n",
                         text[start:end], count=1)
        text = text[:start] + section + text[end:]
    path.write_text(text, encoding="utf-8")
    return appended


if __name__ == "__main__":
    if sys.argv[1:2] == ["--update"]:
        target = Path(sys.argv[2] if len(sys.argv) > 2 else "docs/PARAMETERS.md")
        added = update(target)
        print(f"param_tables: updated {target}" + (f"; appended {', '.join(added)}" if added
                                                    else ""))
    else:
        for m in sys.argv[1:]:
            print(table(m))
            print()
