"""The one module that talks to rerun (rerun-sdk 0.41.0, pinned): every ``rerun`` call is here.

:class:`RerunAdapter` owns a private ``rerun.RecordingStream`` (never the global one, so two
adapters in one process, e.g. tests, do not mix) and writes to an ``.rrd`` file (headless), a
spawned viewer, a running viewer, or a file and a viewer at once. It logs channels of
boom_tools.traces (SI units) as time series on the ``sim_time`` timeline (the messages' stamps)
with ``send_columns`` (one call per entity and batch, for bags and for the live node's
batches alike), the 3D scene of boom_tools.boom_scene, and the layout (blueprint), which it
sends to the stream and saves as ``.rbl`` next to the ``.rrd``.

Entity paths: boom_tools.live_view.SERIES_PATHS and SCENE_PATHS. :func:`read_rrd` reads a
written recording back (entity path -> component -> values), for tests and inspection.
"""

from __future__ import annotations

import math
import sys
import time
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from boom_tools.boom_scene import BoomScene
from boom_tools.live_view import SERIES_PATHS, TIMELINE, LiveSample, samples_to_channels
from boom_tools.traces import PLATFORM_DOFS, BoomTrace, Channel

__all__ = ["DEFAULT_URL", "RerunAdapter", "blueprint", "read_rrd", "viewer_executable"]

DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
SERIES_STYLE: dict[str, tuple[str, tuple[int, int, int]]] = {
    "roll_to_target_rad": ("roll to target", (31, 119, 180)),
    "roll_measured_rad": ("roll measured", (255, 127, 14)),
    "stroke_m": ("cylinder position y", (31, 119, 180)),
    "setpoint_m": ("setpoint y_d", (214, 39, 40)),
    "valve_v": ("valve applied", (44, 160, 44)),
    "load_pressure_pa": ("load pressure", (148, 103, 189)),
    "load_force_n": ("cylinder force", (140, 86, 75)),
}


def blueprint() -> Any:
    """The saved layout: time series on the left, the 3D boom on the right."""
    series = [
        rrb.TimeSeriesView(origin="series/roll", name="roll to target / measured [rad]"),
        rrb.TimeSeriesView(origin="series/cylinder", name="setpoint vs cylinder position [m]"),
        rrb.TimeSeriesView(origin="series/valve", name="valve applied [V]"),
        rrb.TimeSeriesView(origin="series/load", name="load pressure [Pa], force [N]"),
        rrb.TimeSeriesView(origin="series/theta_hat", name="ARC θ̂"),
        rrb.TimeSeriesView(origin="series/platform", name="platform DOFs [rad, m]"),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Grid(*series),
            rrb.Spatial3DView(origin="world", name="boom over the target"),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def viewer_executable() -> str | None:
    """The rerun viewer installed beside this interpreter (``.venv/bin/rerun``), if any.

    rerun-sdk looks the viewer up on PATH, which lacks ``.venv/bin`` when a tool is started as
    ``.venv/bin/rerun_view`` without activating the venv; None: let rerun-sdk search PATH.
    """
    beside = Path(sys.executable).parent / "rerun"
    return str(beside) if beside.is_file() else None


class RerunAdapter:
    """A rerun recording of the boom graph.

    Args:
        rrd_path: Write the recording here (headless); None: no file.
        viewer: "none", "spawn" (start a viewer and stream to it) or "connect" (to connect_url).
        connect_url: The viewer's gRPC proxy for viewer = "connect".
        application_id: rerun application id; the saved layout applies to it.
        recording_name: Shown in the viewer's recording list.
        blueprint_path: Where to save the layout; None: rrd_path with suffix .rbl (no file
            without rrd_path).
        scene: Dimensions of the 3D view.
        yield_between_sends: Release the GIL after each entity's send (time.sleep(0)), so
            that a control thread in the same process waits for the GIL at most one send
            instead of a whole batch (the live node sets it).

    Raises:
        ValueError: Neither a file nor a viewer, or an unknown viewer mode.
    """

    def __init__(self, rrd_path: str | Path | None = None, viewer: str = "none",
                 connect_url: str = DEFAULT_URL, application_id: str = "boom_roll",
                 recording_name: str = "", blueprint_path: str | Path | None = None,
                 scene: BoomScene | None = None, yield_between_sends: bool = False) -> None:
        if viewer not in ("none", "spawn", "connect"):
            raise ValueError(f"viewer {viewer!r}: allowed none, spawn, connect")
        if rrd_path is None and viewer == "none":
            raise ValueError("no rrd_path and viewer 'none': the recording would go nowhere")
        self.scene = scene or BoomScene()
        self._yield = yield_between_sends
        self.application_id = application_id
        self.rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
        # only the stamp timeline: the viewer shows simulated time, files are reproducible
        self.rec.set_log_tick_enabled(False)
        self.rec.set_log_time_enabled(False)
        layout = blueprint()
        sinks: list[Any] = []
        if rrd_path is not None:
            sinks.append(rr.FileSink(str(rrd_path)))
        if viewer == "spawn":
            rr.spawn(port=9876, connect=False, recording=self.rec,
                     executable_path=viewer_executable())
            sinks.append(rr.GrpcSink(DEFAULT_URL))
        elif viewer == "connect":
            sinks.append(rr.GrpcSink(connect_url))
        self.rec.set_sinks(*sinks)
        self.rec.send_blueprint(layout)
        if recording_name:
            self.rec.send_recording_name(recording_name)
        bp_path = blueprint_path if blueprint_path is not None else (
            Path(rrd_path).with_suffix(".rbl") if rrd_path is not None else None)
        if bp_path is not None:
            layout.save(application_id, str(bp_path))
        self.blueprint_path = None if bp_path is None else Path(bp_path)
        self._log_static()
        # build (not send) one column of each kind now: their lazy imports then happen here,
        # not in the first live batch, where they would hold the GIL for tens of ms
        rr.TimeColumn(TIMELINE, duration=np.zeros(1))
        rr.Scalars.columns(scalars=np.zeros(1))
        rr.Transform3D.columns(translation=np.zeros((1, 3)),
                               quaternion=np.array([[0.0, 0.0, 0.0, 1.0]]))
        self._closed = False

    def _log_static(self) -> None:
        rec, sc = self.rec, self.scene
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("world/ground/surface", rr.Boxes3D(
            half_sizes=[[3.0, 0.5 * sc.boom_width_m + 2.0, 0.005]], centers=[[0.0, 0.0, -0.005]],
            colors=[(110, 160, 90)], fill_mode="solid"), static=True)
        rec.log("world/platform/body", rr.Boxes3D(
            half_sizes=[[0.5 * s for s in sc.chassis_size_m]],
            centers=[[sc.chassis_offset_m[0], sc.chassis_offset_m[1], 0.3]],
            colors=[(200, 120, 40)]), static=True)
        rec.log("world/platform/rod", rr.LineStrips3D(
            [[[0.0, 0.0, 0.0], [0.0, 0.0, -sc.rod_length_m]]], colors=[(60, 60, 60)]),
            static=True)
        rec.log("world/boom/beam", rr.Boxes3D(
            half_sizes=[[0.075, 0.5 * sc.boom_width_m, 0.075]], colors=[(180, 180, 190)],
            fill_mode="solid"), static=True)
        rec.log("world/boom/nozzles", rr.Points3D(
            sc.nozzle_points(), radii=0.04, colors=[(30, 90, 220)]), static=True)
        rec.log("world/boom/sensors", rr.Points3D(
            sc.sensor_points(), radii=0.09, colors=[(220, 30, 30)],
            labels=[f"height sensor y = {y:g} m" for y in sc.sensor_positions_m]),
            static=True)
        for name, path in SERIES_PATHS.items():
            label, color = SERIES_STYLE.get(name, (name, (90, 90, 90)))
            rec.log(path, rr.SeriesLines(names=label, colors=[color], widths=1.5),
                    static=True)

    # --- time series and scene from channels
    def _series(self, name: str, ch: Channel) -> None:
        ok = np.isfinite(ch.values)
        if not np.any(ok):
            return
        self.rec.send_columns(
            SERIES_PATHS[name],
            indexes=[rr.TimeColumn(TIMELINE, duration=ch.t_s[ok])],
            columns=rr.Scalars.columns(scalars=ch.values[ok]),
        )
        if self._yield:
            time.sleep(0)  # let a waiting control thread have the GIL

    def log_channels(self, channels: Mapping[str, Channel]) -> None:
        """Time series of every known channel plus the 3D scene on the roll's time base."""
        for name, ch in channels.items():
            if ch.t_s.size == 0:
                continue
            if name == "theta_hat":
                for i in range(min(4, ch.values.shape[1])):
                    self._series(f"theta_hat{i + 1}", Channel(ch.t_s, ch.values[:, i]))
            elif name in SERIES_PATHS:
                self._series(name, ch)
        self._scene(channels)

    def _scene(self, channels: Mapping[str, Channel]) -> None:
        base = channels.get("boom_roll_rad") or channels.get("roll_to_target_rad")
        if base is None or base.t_s.size == 0:
            return
        t = base.t_s

        def at(name: str, default: float = 0.0) -> np.ndarray:
            ch = channels.get(name)
            if ch is None or ch.t_s.size == 0:
                return np.full(t.shape, default)
            ok = np.isfinite(ch.values)
            if not np.any(ok):
                return np.full(t.shape, default)
            return np.interp(t, ch.t_s[ok], ch.values[ok])

        target = at("target_roll_rad")
        boom = at("boom_roll_rad") if "boom_roll_rad" in channels else (
            at("roll_to_target_rad") + target)
        plat = {dof: at(f"platform_{dof}") for dof in PLATFORM_DOFS}
        times = [rr.TimeColumn(TIMELINE, duration=t)]
        for path, (trans, quat) in (
            ("world/ground", self.scene.ground_poses(target)),
            ("world/platform", self.scene.platform_poses(
                plat["roll_rad"], plat["pitch_rad"], plat["yaw_rad"], plat["surge_m"],
                plat["sway_m"], plat["heave_m"])),
            ("world/boom", self.scene.boom_poses(boom, plat["surge_m"], plat["sway_m"],
                                                 plat["heave_m"])),
        ):
            self.rec.send_columns(path, indexes=times, columns=rr.Transform3D.columns(
                translation=trans, quaternion=quat))
            if self._yield:
                time.sleep(0)

    def log_samples(self, samples: Sequence[LiveSample]) -> None:
        """A batch of the live node's samples."""
        if samples:
            self.log_channels(samples_to_channels(samples))

    def log_trace(self, trace: BoomTrace, rate_hz: float = 50.0) -> None:
        """A whole trace (bag, simulator run), each channel decimated to at most rate_hz.

        The time series keep every sample up to 2 kHz when rate_hz is large; 50 Hz keeps the
        recording at a few MB per minute while every cycle of the paper's tests is drawn with
        hundreds of points.
        """
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz = {rate_hz!r}: must be a finite number > 0")
        out: dict[str, Channel] = {}
        for name, ch in trace.channels.items():
            if ch.t_s.size < 2:
                out[name] = ch
                continue
            dt = float(np.median(np.diff(ch.t_s)))
            step = max(1, math.floor(1.0 / (rate_hz * dt) + 1e-9)) if dt > 0 else 1
            out[name] = Channel(ch.t_s[::step], ch.values[::step])
        self.log_channels(out)

    def log_counters(self, t_s: float, counters: Mapping[str, int]) -> None:
        """The live node's queue counters as a text line (dropped samples, errors)."""
        self.rec.set_time(TIMELINE, duration=t_s)
        self.rec.log("view/status", rr.TextLog(", ".join(f"{k} {v}" for k, v in
                                                         counters.items())))

    def close(self, timeout_s: float = 10.0) -> str:
        """Flush everything to the sinks and disconnect (the .rrd is complete after this).

        Returns:
            "" or what went wrong (e.g. a viewer that cannot be reached); never raises, so a
            viewer problem cannot take a node down at shutdown.
        """
        if self._closed:
            return ""
        self._closed = True
        problem = ""
        try:
            self.rec.flush(timeout_sec=timeout_s)
        except RuntimeError as exc:  # rerun reports sink failures (gRPC unreachable) here
            problem = str(exc)
        self.rec.disconnect()
        return problem


def read_rrd(path: str | Path) -> dict[str, dict[str, list[Any]]]:
    """Entity path (without the leading "/") -> component column -> values, in file order.

    Temporal and static rows are concatenated; the ``sim_time`` column holds seconds.
    """
    out: dict[str, dict[str, list[Any]]] = {}
    for chunk in RrdReader(str(path)).stream():
        batch = chunk.to_record_batch()
        entity = chunk.entity_path.lstrip("/")
        cols = out.setdefault(entity, {})
        for name in batch.schema.names:
            if name.startswith("rerun.controls"):
                continue
            col = batch.column(name)
            if name == TIMELINE:
                values: list[Any] = [x / 1e9 for x in col.cast("int64").to_pylist()]
            else:
                values = col.to_pylist()
            cols.setdefault(name, []).extend(values)
    return out
