"""The recorder node's parameter schema and the topics its ``topics`` value names (no ROS)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from boom_ros_toolkit.schema import Param, Schema, topic_name_problem
from boom_tools.bag_io import GRAPH_TOPICS, TopicSpec
from boom_tools.typestore import typestore

__all__ = ["DEFAULT_PARAMETER_NODES", "SCHEMA", "parse_topics"]

DEFAULT_PARAMETER_NODES = "roll_estimator setpoint controller valve_driver plant_sim"


def parse_topics(text: str) -> list[TopicSpec]:
    """Topics of the ``topics`` parameter: "all", or names separated by spaces or commas.

    A name of the graph (bag_io.GRAPH_TOPICS) needs no type; any other topic is given as
    ``/name:pkg/msg/Type``. Raises ValueError naming the entry that is wrong.
    """
    entries = [e for e in text.replace(",", " ").split() if e]
    if entries == ["all"]:
        return [TopicSpec(n, t) for n, t in GRAPH_TOPICS.items()]
    if not entries:
        raise ValueError("no topic given; 'all' or topic names separated by spaces")
    store = typestore()
    out: list[TopicSpec] = []
    for e in entries:
        name, _, msgtype = e.partition(":")
        problem = topic_name_problem(name)
        if problem is not None or not name.startswith("/"):
            raise ValueError(f"{e!r}: not an absolute topic name"
                             + (f" ({problem})" if problem else ""))
        msgtype = msgtype or GRAPH_TOPICS.get(name, "")
        if not msgtype:
            raise ValueError(f"{e!r}: not a topic of the graph; give its type as "
                             f"{name}:pkg/msg/Type")
        if msgtype not in store.fielddefs:
            raise ValueError(f"{e!r}: message type {msgtype} is unknown "
                             "(ROS 2 Jazzy's types and boom_msgs are known)")
        if any(t.name == name for t in out):
            raise ValueError(f"{e!r}: topic given twice")
        out.append(TopicSpec(name, msgtype))
    return out


def _topics_ok(v: Mapping[str, Any]) -> str | None:
    try:
        parse_topics(v["topics"])
    except ValueError as exc:
        return f"topics = {v['topics']!r}: {exc}"
    return None


def _split_ok(v: Mapping[str, Any]) -> str | None:
    if v["compression"] == "storage" and v["storage"] != "mcap":
        return (f"compression = 'storage' (MCAP chunk compression) needs storage = 'mcap', "
                f"not {v['storage']!r}")
    return None


SCHEMA = Schema(
    node="recorder",
    params=(
        Param("bag", "", "bag folder to create; '' = rosbag2_<UTC date and time> in the "
              "working directory (ros2 bag record's default name)", read_only=True),
        Param("topics", "all", "topics to record: 'all' (every topic of the graph) or names "
              "separated by spaces; other topics as /name:pkg/msg/Type", read_only=True),
        Param("storage", "mcap", "rosbag2 storage plugin", choices=("mcap", "sqlite3"),
              read_only=True),
        Param("compression", "none", "zstd compression: none, file (each finished file), "
              "message (each message), storage (MCAP chunks)",
              choices=("none", "file", "message", "storage"), read_only=True),
        Param("max_bag_size_mb", 0.0, "start a new file of the bag after this many MiB of "
              "messages; 0 = one file", unit="MiB", min=0.0, max=1e6, read_only=True),
        Param("max_bag_duration_s", 0.0, "start a new file after this much receive time; "
              "0 = one file", unit="s", min=0.0, max=1e6, read_only=True),
        Param("queue_depth", 10000, "subscription history depth (reliable, keep last): what "
              "DDS holds while the recorder is not scheduled; 10000 messages = 5 s of a 2 kHz "
              "topic (RSS unchanged at 89 MB, measured)", min=1, max=1000000, read_only=True),
        Param("poll_period_s", 0.001, "take the messages that arrived this often (wall "
              "time); queue_depth must hold what one topic receives meanwhile", unit="s",
              exclusive_min=True, min=0.0, max=1.0, read_only=True),
        Param("min_free_space_mb", 100.0, "refuse to start when the bag's file system has "
              "less free space than this (all topics of the graph at 2 kHz write about 1.9 "
              "MiB/s, measured: 100 MiB is about 50 s)", unit="MiB", min=0.0, max=1e7,
              read_only=True),
        Param("parameters_from", DEFAULT_PARAMETER_NODES, "nodes whose parameters are stored "
              "in the bag metadata (names separated by spaces; '' = none)", read_only=True),
        Param("parameters_timeout_s", 30.0, "give up fetching a node's parameters after this "
              "long (wall time; the node may not run; as plant_sim's startup_timeout_s)",
              unit="s", min=0.0, max=3600.0),
        Param("status_period_s", 0.5, "publish ~/status (counts, lost) this often (wall time; "
              "a rate for people and scripts, not for control)",
              unit="s", exclusive_min=True, min=0.0, max=3600.0),
    ),
    cross_checks=(_topics_ok, _split_ok),
)
