"""The rosbags type store of the boom graph: ROS 2 Jazzy's types plus boom_msgs.

rosbags (pure Python, on PyPI; rosbag2 itself is not) serialises CDR from message definitions,
not from the generated rosidl classes. The boom_msgs definitions are read from the installed
``share/boom_msgs/msg/*.msg`` (the files rosidl generated the classes from), or from
``src/boom_msgs/msg`` in a source checkout, so the bag and the live graph cannot disagree.
"""

from __future__ import annotations

import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ["BOOM_MSGS", "boom_msg_dir", "typestore"]

BOOM_MSGS = ("ControllerStatus", "CylinderSetpoint", "CylinderState", "PlantTruth",
             "PlatformMotion", "RollEstimate", "ValveCommand", "ViewBatch")


def boom_msg_dir() -> Path:
    """Folder of the boom_msgs ``.msg`` files: the installed share dir, else the source tree.

    Raises:
        FileNotFoundError: Neither exists (boom_msgs is not built: run ``make bootstrap``).
    """
    candidates = [Path(sys.prefix) / "share" / "boom_msgs" / "msg",
                  Path(__file__).resolve().parents[2] / "boom_msgs" / "msg"]
    for c in candidates:
        if all((c / f"{name}.msg").is_file() for name in BOOM_MSGS):
            return c
    raise FileNotFoundError(
        "boom_msgs message definitions not found in " + " or ".join(map(str, candidates))
        + "; run `make bootstrap`")


@lru_cache(maxsize=1)
def typestore() -> Any:
    """The ROS 2 Jazzy type store with every boom_msgs message registered (cached)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    folder = boom_msg_dir()
    types: dict[str, Any] = {}
    for name in BOOM_MSGS:
        text = (folder / f"{name}.msg").read_text(encoding="utf-8")
        types.update(get_types_from_msg(text, f"boom_msgs/msg/{name}"))
    store.register(types)
    return store
