"""The rerun_view node's parameter schema and the topic sets of its ``sources`` (no ROS)."""

from __future__ import annotations

from boom_ros_toolkit.schema import Param, Schema

__all__ = ["SCHEMA", "SOURCES"]

SOURCES: dict[str, tuple[str, ...]] = {
    "all": ("/sim/truth", "/boom/roll", "/boom/cylinder/state", "/boom/cylinder/setpoint",
            "/boom/valve/applied", "/boom/controller/status", "/platform/motion"),
    "truth": ("/sim/truth", "/boom/cylinder/setpoint", "/boom/controller/status",
              "/platform/motion"),
    "measured": ("/boom/roll", "/boom/cylinder/state", "/boom/cylinder/setpoint",
                 "/boom/valve/applied", "/boom/controller/status", "/platform/motion"),
}
"""Topic sets of the ``sources`` parameter: ``truth`` needs the fewest topics on the simulated
graph, ``measured`` works on a sprayer (no /sim/truth)."""

SCHEMA = Schema(
    node="rerun_view",
    params=(
        Param("rate_hz", 50.0, "samples logged per second of stamp time, at most (the first "
              "sample in each 1/rate_hz interval of stamp time; 50 Hz is smooth for the eye, "
              "docs/LIVE_VIEW.md has the cost; above the nodes' view_rate_hz it logs at theirs)",
              unit="Hz", min=0.01, max=1000.0),
        Param("poll_hz", 10.0, "polls per second of wall time when reading the batched "
              "/view copies (decimated): each poll takes every batch that came; at 10 Hz a "
              "batch (0.2 s of stamp time) is taken 0.2 to 0.3 s after its first sample, and "
              "batch_size adds up to 0.5 s before rerun shows it (the poll of the topics "
              "themselves, decimated = false, runs at 2 x rate_hz)",
              unit="Hz", min=1.0, max=1000.0),
        Param("queue_size", 256, "bound of the queue to the logging thread; a sample offered "
              "to a full queue is dropped and counted", min=1, max=1_000_000),
        Param("batch_size", 25, "samples the logging thread collects before one send to rerun "
              "(0.5 s at 50 Hz)", min=1, max=100_000),
        Param("flush_after_s", 0.5, "wall time after which a partial batch is sent anyway",
              unit="s", min=0.01, max=60.0, read_only=True),
        Param("sources", "all", "topics to show: all, truth (simulator: /sim/truth, setpoint, "
              "status, platform) or measured (a sprayer: no /sim/truth)",
              choices=tuple(SOURCES), read_only=True),
        Param("decimated", True, "read the decimated <topic>/view copies that the nodes "
              "publish (view_rate_hz, 50 Hz, in batches of 0.2 s) instead of the graph's "
              "topics, so that the view puts no reader on a topic of the graph; false for a "
              "replayed bag (the replay publishes the recorded topics only)", read_only=True),
        Param("rrd_path", "out/rerun_view.rrd", "write the recording to this .rrd file ('' = "
              "no file; relative paths from the working directory; its folder is made); the "
              "layout goes next to it as .rbl", read_only=True),
        Param("viewer", "none", "none (headless), spawn (start a rerun viewer) or connect "
              "(to a running viewer at connect_url)", choices=("none", "spawn", "connect"),
              read_only=True),
        Param("connect_url", "rerun+http://127.0.0.1:9876/proxy", "viewer address for "
              "viewer = connect (rerun's default gRPC proxy)", read_only=True),
        Param("application_id", "boom_roll", "rerun application id (the saved layout "
              "applies to recordings of the same id)", read_only=True),
    ),
    cross_checks=(
        lambda v: None if v["rrd_path"] or v["viewer"] != "none" else
        "rrd_path = '' with viewer = 'none': the view would go nowhere; set rrd_path "
        "(headless) or viewer to spawn or connect",
        lambda v: None if not v["rrd_path"] or str(v["rrd_path"]).endswith(".rrd") else
        f"rrd_path = {v['rrd_path']!r}: the recording file must end in .rrd",
    ),
)
