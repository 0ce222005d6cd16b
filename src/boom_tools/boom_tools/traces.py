"""Time traces of one run, from the offline simulator or from a rosbag2 bag, and back to a bag.

A :class:`BoomTrace` holds named channels, each with its own time base (the topics of the
graph come at different rates: 2 kHz for the control chain, 100 Hz for the controller status
and the platform). Times are the messages' ``header.stamp`` in seconds, i.e. simulated time in
lockstep runs. Channels (SI units, REP-103, as on the wire):

    roll_to_target_rad   /sim/truth roll_to_target_rad (the controlled error; from /boom/roll
                         when a bag has no /sim/truth, e.g. from a sprayer)
    roll_measured_rad    /boom/roll roll_rad (estimate from the height sensors)
    boom_roll_rad        /sim/truth boom_roll_rad (absolute roll)
    target_roll_rad      /sim/truth target_roll_rad
    stroke_m             /sim/truth stroke_m (else /boom/cylinder/state position_m)
    setpoint_m           /boom/cylinder/setpoint position_m
    valve_v              /boom/valve/applied voltage_v (else /sim/truth valve_voltage_v)
    load_pressure_pa     /boom/cylinder/state load_pressure_pa
    load_force_n         /sim/truth load_force_n
    theta_hat            /boom/controller/status theta_hat, (n, 4) [B/m, A_f/m, d_n, C_t]
    platform_<dof>       /platform/motion: roll_rad, pitch_rad, yaw_rad, surge_m, sway_m, heave_m
    height_left_m, height_right_m   /boom/height/{left,right} range (+Inf: no reading)

No ROS import: bags are read and written with rosbags and the type store of
``boom_tools.typestore``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from boom_model.metrics import Indices, indices, window_mask

__all__ = [
    "DEFAULT_WINDOW_S",
    "PLATFORM_DOFS",
    "TOPICS",
    "BoomTrace",
    "Channel",
    "TraceError",
    "from_bag",
    "from_simulation",
    "write_bag",
]

FloatArray = npt.NDArray[np.float64]
Bounds = tuple[tuple[float, ...], tuple[float, ...]]
"""Projection bounds of the ARC's θ̂: (theta_min, theta_max), four values each."""
PLATFORM_DOFS = ("roll_rad", "pitch_rad", "yaw_rad", "surge_m", "sway_m", "heave_m")
TOPICS: dict[str, str] = {
    "/sim/truth": "boom_msgs/msg/PlantTruth",
    "/boom/roll": "boom_msgs/msg/RollEstimate",
    "/boom/cylinder/state": "boom_msgs/msg/CylinderState",
    "/boom/cylinder/setpoint": "boom_msgs/msg/CylinderSetpoint",
    "/boom/valve/applied": "boom_msgs/msg/ValveCommand",
    "/boom/controller/status": "boom_msgs/msg/ControllerStatus",
    "/platform/motion": "boom_msgs/msg/PlatformMotion",
    "/boom/height/left": "sensor_msgs/msg/Range",
    "/boom/height/right": "sensor_msgs/msg/Range",
}
"""The topics a trace is read from and written to, with their types."""

DEFAULT_WINDOW_S = 20.0
"""The metrics window of a run without one of its own (a bag): the last 20 s, two cycles of
the paper's test 1."""

STATUS_EVERY = 20
"""write_bag: /boom/controller/status and /platform/motion every 20 periods (100 Hz at the
0.5 ms period), as the graph publishes them."""


class TraceError(ValueError):
    """A bag or trace that cannot be analysed (missing topic, empty, unreadable)."""


@dataclass(frozen=True)
class Channel:
    """One signal: sample times (s) and values ((n,) or (n, k))."""

    t_s: FloatArray
    values: FloatArray

    def __post_init__(self) -> None:
        if self.t_s.ndim != 1 or self.values.shape[:1] != self.t_s.shape:
            raise ValueError(f"channel with {self.t_s.shape} times and {self.values.shape} values")


@dataclass
class BoomTrace:
    """The channels of one run (see the module docstring for their names).

    Attributes:
        label: Name of the run in reports, usually the controller ("arc", "pi", "passive").
        controller: Controller that ran ("" when unknown).
        source: Where the trace came from (a bag path or "simulator: <scenario>").
        channels: Channel name -> Channel.
        window_s: Default metrics window (t_start, t_end) in s, e.g. the scenario's; None: the
            report's choice.
        scenario: Name of the scenario that ran ("" when unknown, e.g. a sprayer's bag).
        theta_bounds: The ARC's projection bounds (theta_min, theta_max), four values each in
            the units of theta_hat; None when unknown.
    """

    label: str
    controller: str
    source: str
    channels: dict[str, Channel] = field(default_factory=dict)
    window_s: tuple[float, float] | None = None
    scenario: str = ""
    theta_bounds: Bounds | None = None

    def has(self, name: str) -> bool:
        """Whether the channel exists and holds at least one sample."""
        return name in self.channels and self.channels[name].t_s.size > 0

    def __getitem__(self, name: str) -> Channel:
        try:
            return self.channels[name]
        except KeyError:
            raise TraceError(
                f"{self.source}: no {name!r} channel (has: {', '.join(sorted(self.channels))})"
            ) from None

    @property
    def duration_s(self) -> float:
        """Time of the last sample of the roll channel (s)."""
        t = self["roll_to_target_rad"].t_s
        return float(t[-1]) if t.size else 0.0

    def extent_s(self) -> tuple[float, float]:
        """Start and end of the run (s): the first roll sample and one period past the last.

        Raises:
            TraceError: Fewer than two roll samples.
        """
        t = self["roll_to_target_rad"].t_s
        if t.size < 2:
            raise TraceError(f"{self.source}: fewer than two roll samples")
        return float(t[0]), float(t[-1]) + float(np.median(np.diff(t)))

    def resolve_window(self, window: str | float | None) -> tuple[float, float]:
        """The metrics window of this trace.

        Args:
            window: None (the trace's own window, else the last DEFAULT_WINDOW_S of the run,
                or the whole run when it is shorter), a length W in s (the last W s of the
                run) or "T0:T1" (s).

        Raises:
            TraceError: A malformed or empty window, or a given window (W or T0:T1) that does
                not lie inside the run: it is refused, not cut to the run.
        """
        start, end = self.extent_s()
        t = self["roll_to_target_rad"].t_s
        slack = end - float(t[-1])  # one period: a window may be off by one sample
        if window is None:
            if self.window_s is not None:
                return self.window_s
            return max(start, end - DEFAULT_WINDOW_S), end
        run = (f"{self.source} runs from t = {start:g} to {end:g} s "
               f"({end - start:g} s)")
        if isinstance(window, str) and ":" in window:
            try:
                t0, t1 = (float(x) for x in window.split(":", 1))
            except ValueError:
                raise TraceError(f"window {window!r}: expected W or T0:T1 in seconds") from None
            if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
                raise TraceError(f"window {window!r}: need finite T0 < T1")
            if t0 < start - slack or t1 > end + slack:
                raise TraceError(f"window {window!r} reaches outside the run: {run}; give "
                                 f"T0:T1 within {start:g}:{end:g}")
            return t0, t1
        try:
            length = float(window)
        except ValueError:
            raise TraceError(f"window {window!r}: expected W or T0:T1 in seconds") from None
        if not (math.isfinite(length) and length > 0.0):
            raise TraceError(f"window {window!r}: the length must be a finite number > 0 s")
        if length > end - start + slack:
            raise TraceError(f"window {window!r}: {length:g} s is longer than the run: {run}; "
                             f"give at most {end - start:g} s")
        return max(start, end - length), end

    def default_window_cut(self, window: str | float | None) -> str | None:
        """Why the window is shorter than asked: the default one in a run shorter than it.

        Returns:
            A sentence naming the run and the window used when ``window`` is None, the trace
            has no window of its own and lasts less than DEFAULT_WINDOW_S; None otherwise.
        """
        if window is not None or self.window_s is not None:
            return None
        start, end = self.extent_s()
        if end - start >= DEFAULT_WINDOW_S:
            return None
        return (f"{self.source} lasts {end - start:g} s, less than the default "
                f"{DEFAULT_WINDOW_S:g} s window: the indices are over the whole run, t = "
                f"{start:g} to {end:g} s (give --window-s to choose)")

    def roll_indices(self, window_s: tuple[float, float]) -> Indices:
        """M_e, μ, σ of the roll to target over the window, in rad (boom_model.metrics)."""
        ch = self["roll_to_target_rad"]
        sel = window_mask(ch.t_s, *window_s)
        if not np.any(sel):
            raise TraceError(
                f"{self.source}: no roll samples in the window {window_s[0]:g}-{window_s[1]:g} s "
                f"(run from {ch.t_s[0]:g} to {ch.t_s[-1]:g} s)")
        return indices(ch.values[sel])

    def tracking_error(self) -> Channel | None:
        """The servo error y − y_d (m) on the setpoint's time base, None without both channels."""
        if not (self.has("stroke_m") and self.has("setpoint_m")):
            return None
        sp = self["setpoint_m"]
        y = self["stroke_m"]
        return Channel(sp.t_s, np.interp(sp.t_s, y.t_s, y.values) - sp.values)


def _arr(x: Iterable[float] | npt.ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def from_simulation(
    result: Any, scenario: Any, controller: str, label: str | None = None,
    duration_s: float | None = None,
    theta_bounds: tuple[Sequence[float], Sequence[float]] | None = None,
) -> BoomTrace:
    """Trace of an offline run (boom_sim.simulate.simulate's RunResult).

    The simulator's trace has one row per control period; the platform's pitch, yaw and
    translations are sampled from the scenario's profiles on the same grid. ``theta_bounds``
    (theta_min, theta_max) are the projection bounds of the ARC that ran, when known.
    """
    d = result.trace.data
    t = _arr(d["t_s"])
    ch: dict[str, Channel] = {}
    for name in ("roll_to_target_rad", "roll_measured_rad", "stroke_m", "setpoint_m", "valve_v",
                 "load_pressure_pa", "target_roll_rad"):
        ch[name] = Channel(t, _arr(d[name]))
    ch["load_force_n"] = Channel(t, _arr(d["cylinder_force_n"]))
    ch["boom_roll_rad"] = Channel(t, _arr(d["roll_to_target_rad"]) + _arr(d["target_roll_rad"]))
    ch["platform_roll_rad"] = Channel(t, _arr(d["platform_roll_rad"]))
    plat = scenario.platform
    for dof in PLATFORM_DOFS[1:]:
        profile = getattr(plat, dof.rsplit("_", 1)[0])
        ch[f"platform_{dof}"] = Channel(t, _arr(profile.sample(t)[0]))
    if result.trace.theta_hat is not None:
        ch["theta_hat"] = Channel(t, _arr(result.trace.theta_hat))
    dur = scenario.duration_s if duration_s is None else duration_s
    t0, t1 = scenario.metrics.resolve(dur)
    bounds = (None if theta_bounds is None else
              (tuple(float(x) for x in theta_bounds[0]), tuple(float(x) for x in theta_bounds[1])))
    return BoomTrace(label or controller, controller, f"simulator: {scenario.name}", ch,
                     (float(t0), float(t1)), scenario=str(scenario.name), theta_bounds=bounds)


# --- bags --------------------------------------------------------------------------------------

def _stamp_s(msg: Any) -> float:
    return float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)


def _recorded_context(bag: Path) -> tuple[str, Bounds | None]:
    """The scenario's name and the ARC's projection bounds recorded with the bag, when there.

    The name is the file name (without suffix) of plant_sim's ``scenario`` parameter, the
    bounds the controller's ``arc.theta_min`` and ``arc.theta_max``.
    """
    import yaml

    from boom_tools.bag_io import BagError, read_parameters

    try:
        params = read_parameters(bag)
    except (BagError, yaml.YAMLError, AttributeError):  # custom data of another tool
        return "", None
    scenario = params.get("plant_sim", {}).get("scenario", "")
    name = Path(scenario).stem if isinstance(scenario, str) and scenario else ""
    ctrl = params.get("controller", {})
    lo: Any = ctrl.get("arc.theta_min")
    hi: Any = ctrl.get("arc.theta_max")
    try:
        bounds = (tuple(float(x) for x in lo), tuple(float(x) for x in hi))
    except (TypeError, ValueError):
        return name, None
    return name, (bounds if len(bounds[0]) == len(bounds[1]) == 4 else None)


def from_bag(path: str | Path, label: str | None = None) -> BoomTrace:
    """Read a rosbag2 bag (MCAP or sqlite3) of the graph's topics into a trace.

    Times are the header stamps. The bag needs a roll source: /sim/truth or /boom/roll. The
    bag is refused when one of the topics read here (TOPICS) has another type, a type this
    stack does not know or a definition that differs from ours (bag_io.check_bag_types);
    the bag's other topics are not read and not checked. The scenario's name and the ARC's
    projection bounds come from the node parameters recorded with the bag, when there.

    Raises:
        TraceError: The bag cannot be opened, has a read topic of a wrong or mismatched type
            (the message names the topic and the type) or holds no roll topic.
    """
    from boom_tools.bag_io import BagError, check_bag_types, read_messages, read_topics
    from boom_tools.typestore import typestore

    bag = Path(path)
    cols: dict[str, tuple[list[float], list[Any]]] = {}
    controller = ""

    def put(name: str, t: float, v: Any) -> None:
        c = cols.setdefault(name, ([], []))
        c[0].append(t)
        c[1].append(v)

    try:
        problems = check_bag_types(bag, TOPICS, topics=TOPICS)
    except BagError as exc:
        reason = str(exc).removeprefix(f"{bag}: ")
        raise TraceError(f"{bag}: not a readable rosbag2 bag: {reason}") from None
    if problems:
        raise TraceError(f"{bag}: refused: " + "; ".join(problems))
    # Decoded with this stack's definitions (the check above: the bag's are the same), not
    # with the bag's own, so a foreign topic the trace does not read plays no part.
    store = typestore()
    try:
        bag_topics = sorted(read_topics(bag))
        for msg in read_messages(bag, list(TOPICS)):
            try:
                m: Any = store.deserialize_cdr(msg.data, msg.msgtype)
            except Exception as exc:  # truncated or corrupt CDR: rosbags raises several kinds
                raise TraceError(f"{bag}: a {msg.msgtype} message on {msg.topic} cannot be "
                                 f"decoded: {exc}") from None
            t = _stamp_s(m)
            topic = msg.topic
            if topic == "/sim/truth":
                put("roll_to_target_rad", t, m.roll_to_target_rad)
                put("boom_roll_rad", t, m.boom_roll_rad)
                put("target_roll_rad", t, m.target_roll_rad)
                put("truth_platform_roll_rad", t, m.platform_roll_rad)
                put("stroke_m", t, m.stroke_m)
                put("load_force_n", t, m.load_force_n)
                put("truth_valve_v", t, m.valve_voltage_v)
            elif topic == "/boom/roll":
                put("roll_measured_rad", t, m.roll_rad)
            elif topic == "/boom/cylinder/state":
                put("position_m", t, m.position_m)
                put("load_pressure_pa", t, m.load_pressure_pa)
            elif topic == "/boom/cylinder/setpoint":
                put("setpoint_m", t, m.position_m)
            elif topic == "/boom/valve/applied":
                put("valve_v", t, m.voltage_v)
            elif topic == "/boom/controller/status":
                controller = controller or str(m.controller)
                th = np.asarray(m.theta_hat, dtype=np.float64)
                if th.size == 4:
                    put("theta_hat", t, th)
            elif topic == "/platform/motion":
                for dof in PLATFORM_DOFS:
                    put(f"platform_{dof}", t, getattr(m, dof))
            else:
                put("height_left_m" if topic.endswith("left") else "height_right_m", t, m.range)
    except BagError as exc:
        reason = str(exc).removeprefix(f"{bag}: ")
        raise TraceError(f"{bag}: not a readable rosbag2 bag: {reason}") from None
    ch = {name: Channel(_arr(ts), _arr(vs)) for name, (ts, vs) in cols.items()}
    # fall-backs for bags of a real sprayer (no /sim/truth)
    for name, alt in (("roll_to_target_rad", "roll_measured_rad"), ("stroke_m", "position_m"),
                      ("valve_v", "truth_valve_v"), ("platform_roll_rad",
                                                     "truth_platform_roll_rad")):
        if name not in ch and alt in ch:
            ch[name] = ch[alt]
    ch.pop("truth_valve_v", None)
    ch.pop("truth_platform_roll_rad", None)
    if "roll_to_target_rad" not in ch:
        raise TraceError(f"{bag}: no /sim/truth or /boom/roll messages: nothing to analyse "
                         f"(topics: {', '.join(bag_topics) or 'none'})")
    if controller == "" and "theta_hat" in ch:
        controller = "arc"
    scenario, bounds = _recorded_context(bag)
    return BoomTrace(label or controller or bag.name, controller, str(bag), ch,
                     scenario=scenario, theta_bounds=bounds)


def _resample(ch: Channel | None, t: FloatArray, default: float = math.nan) -> FloatArray:
    if ch is None or ch.t_s.size == 0:
        return np.full(t.shape, default)
    return np.interp(t, ch.t_s, ch.values)


def write_bag(
    path: str | Path, trace: BoomTrace, every: int = 1, storage: str = "mcap",
    period_s: float | None = None,
) -> int:
    """Write a trace as a rosbag2 bag with the graph's topics and types ("simulator run → bag").

    The 2 kHz topics (/sim/truth, /boom/roll, /boom/cylinder/state, /boom/cylinder/setpoint,
    /boom/valve/applied) get every ``every``-th period; /boom/controller/status and
    /platform/motion every STATUS_EVERY periods as in the graph. Fields the offline simulator
    does not record are NaN (chamber pressures, rates, setpoint derivatives). Bag times are the
    header stamps (simulated time), so the bag is the same on every run.

    Returns:
        The number of messages written.

    Raises:
        ValueError: every < 1 or an unknown storage.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    from boom_tools.typestore import typestore

    if every < 1:
        raise ValueError(f"every = {every}: must be >= 1")
    plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
    if storage not in plugins:
        raise ValueError(f"storage {storage!r}: allowed {', '.join(plugins)}")
    store = typestore()
    T = store.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    roll = trace["roll_to_target_rad"]
    t_all = roll.t_s
    dt = period_s if period_s is not None else float(np.median(np.diff(t_all)))
    steps = np.rint(t_all / dt).astype(np.int64)
    g = {name: _resample(trace.channels.get(name), t_all) for name in (
        "roll_measured_rad", "boom_roll_rad", "target_roll_rad", "platform_roll_rad",
        "stroke_m", "setpoint_m", "valve_v", "load_pressure_pa", "load_force_n")}
    g["roll_to_target_rad"] = roll.values
    vel = np.gradient(g["stroke_m"], dt) if t_all.size > 1 else np.zeros_like(t_all)
    plat = {dof: _resample(trace.channels.get(f"platform_{dof}"), t_all, 0.0)
            for dof in PLATFORM_DOFS}
    theta = trace.channels.get("theta_hat")
    controller = trace.controller or trace.label
    nan = math.nan
    written = 0
    with Writer(Path(path), version=9, storage_plugin=plugins[storage]) as writer:
        conns = {topic: writer.add_connection(topic, msgtype, typestore=store)
                 for topic, msgtype in TOPICS.items() if not topic.startswith("/boom/height")}

        def emit(topic: str, msg: Any, ns: int) -> None:
            nonlocal written
            writer.write(conns[topic], ns, store.serialize_cdr(msg, TOPICS[topic]))
            written += 1

        for i in range(t_all.size):
            k = int(steps[i])
            ns = round(float(t_all[i]) * 1e9)
            stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            if k % every == 0:
                emit("/sim/truth", T["boom_msgs/msg/PlantTruth"](
                    header=Header(stamp=stamp, frame_id=""), step=k,
                    roll_to_target_rad=float(g["roll_to_target_rad"][i]),
                    boom_roll_rad=float(g["boom_roll_rad"][i]),
                    target_roll_rad=float(g["target_roll_rad"][i]),
                    platform_roll_rad=float(g["platform_roll_rad"][i]),
                    stroke_m=float(g["stroke_m"][i]), velocity_m_s=float(vel[i]),
                    load_force_n=float(g["load_force_n"][i]),
                    valve_voltage_v=float(g["valve_v"][i])), ns)
                emit("/boom/roll", T["boom_msgs/msg/RollEstimate"](
                    header=Header(stamp=stamp, frame_id="boom"),
                    roll_rad=float(g["roll_measured_rad"][i]), roll_rate_rad_s=nan,
                    heights_m=np.zeros(0), sensor_positions_m=np.zeros(0),
                    sensor_valid=np.zeros(0, dtype=bool), valid=True,
                    sensor_status=np.zeros(0, dtype=np.uint8), held_for_s=0.0,
                    sequence=0, tag=0), ns)
                emit("/boom/cylinder/state", T["boom_msgs/msg/CylinderState"](
                    header=Header(stamp=stamp, frame_id="boom_cylinder"),
                    position_m=float(g["stroke_m"][i]), velocity_m_s=nan, pressure_a_pa=nan,
                    pressure_b_pa=nan, load_pressure_pa=float(g["load_pressure_pa"][i]),
                    sequence=0, tag=0), ns)
                emit("/boom/cylinder/setpoint", T["boom_msgs/msg/CylinderSetpoint"](
                    header=Header(stamp=stamp, frame_id="boom_cylinder"),
                    position_m=float(g["setpoint_m"][i]), velocity_m_s=nan,
                    acceleration_m_s2=nan, jerk_m_s3=nan, valid=True, sequence=0, tag=0), ns)
                emit("/boom/valve/applied", T["boom_msgs/msg/ValveCommand"](
                    header=Header(stamp=stamp, frame_id="boom_valve"),
                    voltage_v=float(g["valve_v"][i]), saturated=False, enabled=True,
                    sequence=0, tag=0), ns)  # a simulated trace carries no link tag
            if k % STATUS_EVERY == 0:
                th = (np.asarray(_theta_at(theta, float(t_all[i])), dtype=np.float64)
                      if theta is not None else np.zeros(0))
                emit("/boom/controller/status", T["boom_msgs/msg/ControllerStatus"](
                    header=Header(stamp=stamp, frame_id=""), controller=controller,
                    mode="running", z1_m=nan, z2_m_s=nan, z3=nan, theta_hat=th,
                    control_v=float(g["valve_v"][i]), holding=False, hold_reason=""), ns)
                emit("/platform/motion", T["boom_msgs/msg/PlatformMotion"](
                    header=Header(stamp=stamp, frame_id="platform"),
                    **{dof: float(plat[dof][i]) for dof in PLATFORM_DOFS}), ns)
    return written


def _theta_at(theta: Channel, t: float) -> Sequence[float]:
    i = int(np.searchsorted(theta.t_s, t, side="right")) - 1
    return [float(x) for x in theta.values[max(i, 0)]]
