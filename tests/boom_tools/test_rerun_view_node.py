"""The rerun live view: one adapter owns rerun, the .rrd holds the expected entities and values,
the node decimates and hands off without blocking, bad parameters stop it with one line."""

from __future__ import annotations

import itertools
import math
import re
from array import array
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter

from boom_msgs.msg import CylinderSetpoint, PlantTruth, PlatformMotion, ViewBatch
from boom_plant_sim.plant_sim_node import stamp_of, time_msg
from boom_plant_sim.scenario import load_scenario
from boom_ros_toolkit.decimation import VIEW_FIELDS, GridDecimator, field_reader, period_ns_of
from boom_ros_toolkit.ros_view import VIEW_QOS, ViewedPublisher, batch_message, type_name
from boom_sim.simulate import simulate
from boom_tools.boom_scene import BoomScene
from boom_tools.live_view import (
    SCENE_PATHS,
    SERIES_PATHS,
    BackgroundLogger,
    LiveSample,
    view_topics,
)
from boom_tools.report_cli import main as report_main
from boom_tools.rerun_adapter import read_rrd
from boom_tools.rerun_view_node import (
    FIELDS,
    RerunViewNode,
    main,
    sample_from_messages,
    sample_from_values,
)
from boom_tools.rerun_view_params import SCHEMA
from boom_tools.traces import from_simulation, write_bag
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[2]
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
_domains = itertools.chain(itertools.islice(domain_ids(95, 8), 8), domain_ids(111, 2))
RERUN_IMPORT = re.compile(r"^\s*(?:import|from)\s+rerun(?:[.\s]|$)", re.MULTILINE)


def test_only_the_adapter_imports_rerun() -> None:
    files = [*(ROOT / "src").rglob("*.py"), *(ROOT / "tools").rglob("*.py")]
    importers = sorted(str(p.relative_to(ROOT)) for p in files
                       if RERUN_IMPORT.search(p.read_text(encoding="utf-8")))
    assert importers == ["src/boom_tools/boom_tools/rerun_adapter.py"]


@pytest.fixture(scope="module")
def arc_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    scenario = load_scenario(TC1, {"duration_s": 2.0, "metrics": None})
    trace = from_simulation(simulate(scenario, "arc"), scenario, "arc")
    bag = tmp_path_factory.mktemp("bag") / "arc_bag"
    write_bag(bag, trace)
    return bag, trace


def test_bag_to_rrd_has_every_entity_and_the_values(
    arc_bag: tuple[Path, object], tmp_path: Path
) -> None:
    bag, trace = arc_bag
    rrd = tmp_path / "run.rrd"
    assert report_main(["to-rrd", str(bag), "--out", str(rrd)]) == 0
    assert rrd.with_suffix(".rbl").stat().st_size > 0
    data = read_rrd(rrd)
    assert set(SERIES_PATHS.values()) | set(SCENE_PATHS) <= set(data)
    # 50 Hz: every 40th period of the 2 kHz trace, on the stamp timeline
    roll = data["series/roll/to_target_rad"]
    assert len(roll["sim_time"]) == 100
    assert roll["sim_time"][50] == pytest.approx(1.0)
    truth = trace.channels["roll_to_target_rad"]  # type: ignore[attr-defined]
    assert roll["Scalars:scalars"][50] == [pytest.approx(float(truth.values[2000]), abs=0)]
    theta = data["series/theta_hat/theta1"]["Scalars:scalars"]
    assert theta[0][0] == pytest.approx(
        float(trace.channels["theta_hat"].values[0, 0]))  # type: ignore[attr-defined]
    # the scene: boom 0.5 m over the target, 56 nozzles every 0.5 m, sensors at ±13 m
    boom = data["world/boom"]
    assert boom["Transform3D:translation"][0] == [[0.0, 0.0, 0.5]]
    nozzles = np.array(data["world/boom/nozzles"]["Points3D:positions"][0])
    assert nozzles.shape == (56, 3)
    assert np.allclose(np.diff(nozzles[:, 1]), 0.5)
    assert np.allclose(nozzles[[0, -1], 1], [-13.75, 13.75])
    sensors = np.array(data["world/boom/sensors"]["Points3D:positions"][0])
    assert sorted(sensors[:, 1]) == [-13.0, 13.0]


def test_boom_quaternion_is_the_boom_roll(arc_bag: tuple[Path, object], tmp_path: Path) -> None:
    bag, trace = arc_bag
    rrd = tmp_path / "run.rrd"
    assert report_main(["to-rrd", str(bag), "--out", str(rrd)]) == 0
    q = np.array([row[0] for row in read_rrd(rrd)["world/boom"]["Transform3D:quaternion"]])
    roll = trace.channels["boom_roll_rad"].values[::40]  # type: ignore[attr-defined]
    assert np.allclose(2.0 * np.arctan2(q[:, 0], q[:, 3]), roll, atol=1e-6)


def test_scene_nozzles_cover_the_boom() -> None:
    scene = BoomScene()
    y = scene.nozzle_positions_m()
    assert len(y) == 56 and y.max() + 0.25 == pytest.approx(14.0)
    assert scene.nozzle_heights_m(0.0, 0.5) == pytest.approx(np.full(56, 0.5))


def test_decimator_passes_one_stamp_per_period_and_restarts() -> None:
    dec = GridDecimator(period_ns_of(50.0))
    stamps = [k * 500_000 for k in range(2000)]  # 1 s at 2 kHz
    passed = [s for s in stamps if dec.due(s)]
    assert passed == [k * 20_000_000 for k in range(50)]  # the absolute 20 ms grid
    assert dec.due(0)  # the stamps went back (a bag replayed again): start over
    assert not dec.due(500_000)
    # another start: the same grid points, so two nodes decimate onto the same stamps
    late = GridDecimator(20_000_000)
    assert [s for s in stamps[7:] if late.due(s)] == [3_500_000, *passed[1:]]
    # a new period starts a new grid; setting the same one keeps it
    again = GridDecimator(20_000_000)
    assert again.due(100_000_000)  # interval 5
    again.period_ns = 20_000_000
    assert not again.due(105_000_000)
    again.period_ns = 25_000_000
    assert again.due(125_000_000)  # interval 5 of the new grid: passes after the reset
    off = GridDecimator(period_ns_of(0.0))  # rate 0: nothing passes
    assert not any(off.due(s) for s in stamps)
    off.period_ns = 20_000_000
    assert off.due(stamps[-1])
    with pytest.raises(ValueError, match=r"rate_hz = -1\.0: must be a finite number >= 0"):
        period_ns_of(-1.0)
    # polled at twice the rate with jitter: still one per period, on the grid
    grid = GridDecimator(20_000_000)
    jitter = [0, 900_000, -700_000, 300_000, -900_000]
    polls = [k * 10_000_000 + jitter[k % 5] for k in range(100)]
    assert sum(grid.due(s) for s in polls) == 50


def test_full_queue_drops_and_counts_without_blocking() -> None:
    got: list[LiveSample] = []
    log = BackgroundLogger(lambda i: LiveSample(float(i)), got.extend, queue_size=4,
                           batch_size=3, start=False)
    accepted = [log.offer(i) for i in range(10)]
    assert accepted == [True] * 4 + [False] * 6
    assert log.close()
    assert [s.t_s for s in got] == [0.0, 1.0, 2.0, 3.0]
    assert dict(log.counters()) == {"offered": 10, "dropped": 6, "logged": 4, "errors": 0}


def test_a_failing_sink_is_counted_not_raised() -> None:
    def sink(_: object) -> None:
        raise RuntimeError("viewer gone")

    log = BackgroundLogger(lambda i: LiveSample(float(i)), sink, batch_size=1, start=False)
    log.offer(1)
    assert log.close()
    assert log.errors == 1 and log.first_error == "RuntimeError: viewer gone"


@pytest.fixture
def ctx(monkeypatch: pytest.MonkeyPatch) -> Iterator[Context]:
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    context = Context()
    rclpy.init(args=[], context=context, domain_id=next(_domains))
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


NS = 500_000  # 0.5 ms period in ns


def _batch(msgs: Sequence[Any]) -> ViewBatch:
    """``msgs`` as one ViewBatch: their view fields, the way a node's ViewedPublisher sends
    its copy."""
    name = type_name(type(msgs[0]))
    read = field_reader(VIEW_FIELDS[name])
    return batch_message(name, list(VIEW_FIELDS[name]),
                         array("q", [stamp_of(m.header.stamp) for m in msgs]),
                         array("d", [x for m in msgs for x in read(m)]))


def _send_batch(pub: Any, msgs: Sequence[Any]) -> None:
    """Publish ``msgs`` as one ViewBatch (_batch)."""
    pub.publish(_batch(msgs))


def _poll_until(view: RerunViewNode, stamps: dict[str, float]) -> int:
    """Poll (bounded) until the newest sample of each topic is stamped as given (s); returns
    the samples queued."""
    got = 0
    for _ in range(500):
        got += view.poll_once()
        if all(view.newest_ns(t) == round(t_s * 1e9) for t, t_s in stamps.items()):
            return got
    raise AssertionError(f"never arrived: {stamps}, newest "
                         f"{ {t: view.newest_ns(t) for t in stamps} }")


@pytest.mark.parametrize("decimated", [True, False])
def test_node_logs_decimated_samples_to_rrd(ctx: Context, tmp_path: Path,
                                            decimated: bool) -> None:
    """Polled by hand (start_polling=False): which samples are logged depends on stamps only.

    decimated (the default): the view reads the batched /view copies of every topic, the
    100 Hz platform motion's too (here sent by the nodes' ViewedPublisher, at 100 Hz); false:
    the topics themselves (a replayed bag), polled every 5th period."""
    wire = {t: w for w, t in view_topics("all", decimated).items()}
    assert (wire["/sim/truth"], wire["/platform/motion"]) == (
        ("/sim/truth/view", "/platform/motion/view") if decimated else
        ("/sim/truth", "/platform/motion"))
    rrd = tmp_path / "live.rrd"
    view = _polled_view(ctx, rrd, rate_hz=100.0, decimated=decimated)
    pub = rclpy.create_node("fake_graph", context=ctx)
    ex = EventsExecutor(context=ctx)
    try:
        kinds = (("/sim/truth", PlantTruth), ("/boom/cylinder/setpoint", CylinderSetpoint),
                 ("/platform/motion", PlatformMotion))
        vp = {t: ViewedPublisher(pub, k, t, VIEW_QOS, 100.0, intra=False) for t, k in kinds}
        ex.add_node(pub)  # the view is in no executor: it polls
        pubs = [p.view if decimated else p.full for p in vp.values()]
        for _ in range(500):
            if min(p.get_subscription_count() for p in pubs) == 1:
                break
            ex.spin_once(timeout_sec=0.01)
        assert min(p.get_subscription_count() for p in pubs) == 1
        offered = 0
        for k in range(400):  # 0.2 s at 2 kHz; 100 Hz -> 20 samples
            stamp = time_msg(k * 0.0005)
            if k % 20 == 0:
                pm = PlatformMotion(roll_rad=1e-3 * k)
                pm.header.stamp = stamp
                vp["/platform/motion"].publish(pm)
            sp = CylinderSetpoint(position_m=1e-4 * k)
            sp.header.stamp = stamp
            vp["/boom/cylinder/setpoint"].publish(sp)
            tr = PlantTruth(step=k, roll_to_target_rad=1e-5 * k, stroke_m=2e-4 * k)
            tr.header.stamp = stamp
            vp["/sim/truth"].publish(tr)
            if not decimated and k % 5 == 0:  # until this period's samples were taken
                offered += _poll_until(view, {"/sim/truth": k * 0.0005,
                                              "/boom/cylinder/setpoint": k * 0.0005})
        if decimated:  # the block 0-0.2 s went out with its last samples, at 0.19 s
            assert [p.view_batches for p in vp.values()] == [1, 1, 1]
            offered += _poll_until(view, {"/sim/truth": 0.19, "/boom/cylinder/setpoint": 0.19,
                                          "/platform/motion": 0.19})
        counters = view.close()
    finally:
        ex.shutdown()
        view.destroy_node()
        pub.destroy_node()
    assert offered == 20
    assert counters == {"offered": 20, "dropped": 0, "logged": 20, "errors": 0}
    data = read_rrd(rrd)
    assert {"series/roll/to_target_rad", "series/cylinder/setpoint_m",
            "series/cylinder/position_m", "series/platform/roll_rad", "world/boom",
            "world/platform", "view/status"} <= set(data)
    roll = data["series/roll/to_target_rad"]
    assert roll["sim_time"] == pytest.approx([0.01 * i for i in range(20)])
    assert [v[0] for v in roll["Scalars:scalars"]] == pytest.approx(
        [1e-5 * 20 * i for i in range(20)])
    assert [v[0] for v in data["series/cylinder/setpoint_m"]["Scalars:scalars"]] == (
        pytest.approx([1e-4 * 20 * i for i in range(20)]))
    assert [v[0] for v in data["series/platform/roll_rad"]["Scalars:scalars"]] == (
        pytest.approx([1e-3 * 20 * i for i in range(20)]))


def _polled_view(ctx: Context, rrd: Path, **params: Any) -> RerunViewNode:
    """The view with config/rerun_view.yaml plus ``params``, polled by hand (no thread)."""
    return RerunViewNode(context=ctx, start_polling=False, cli_args=[
        "--ros-args", "--params-file", str(ROOT / "config" / "rerun_view.yaml")],
        parameter_overrides=[Parameter("rrd_path", value=str(rrd)),
                             *(Parameter(k, value=v) for k, v in params.items())])


def _fake_graph(ctx: Context, topics: Sequence[str]) -> tuple[Any, Any, list[Any]]:
    """A node publishing ViewBatch on ``topics`` on its executor; returns once each publisher
    has one reader (the view's; bounded)."""
    node = rclpy.create_node("fake_graph", context=ctx)
    ex = EventsExecutor(context=ctx)
    pubs = [node.create_publisher(ViewBatch, name, VIEW_QOS) for name in topics]
    ex.add_node(node)
    for _ in range(500):
        if min(p.get_subscription_count() for p in pubs) == 1:
            break
        ex.spin_once(timeout_sec=0.01)
    return node, ex, pubs


def _truth(stroke_m: float, t_s: float) -> PlantTruth:
    m = PlantTruth(stroke_m=stroke_m)
    m.header.stamp = time_msg(t_s)
    return m


def _setpoint(position_m: float, t_s: float) -> CylinderSetpoint:
    m = CylinderSetpoint(position_m=position_m)
    m.header.stamp = time_msg(t_s)
    return m


def _feed(view: RerunViewNode, topic: str, msgs: Sequence[Any]) -> None:
    """Hand ``msgs`` to the view as one batch of ``topic``'s copy, without DDS: as if the
    last poll had taken it (deterministic order across topics)."""
    view._receive(topic, _batch(msgs))


def test_a_due_sample_waits_for_the_other_topics_of_its_stamp(ctx: Context,
                                                             tmp_path: Path) -> None:
    """Real time: the nodes send their batches of one block within a millisecond or so, and a
    poll in between sees only some. A sample whose interval another control-rate topic has not
    reached is held back (at most COHERENCE_POLLS polls from the one that took it) instead of
    being logged with the setpoint of the interval before."""
    from boom_tools.live_view import COHERENCE_POLLS

    view = _polled_view(ctx, tmp_path / "c.rrd")
    try:
        _feed(view, "/boom/cylinder/setpoint", [_setpoint(0.001, 0.0)])
        _feed(view, "/sim/truth", [_truth(0.001, 0.0)])
        assert view.poll_once() == 1
        _feed(view, "/sim/truth", [_truth(0.002, 0.02)])  # the setpoint's 0.02 s not yet
        assert view.poll_once() == 0 and view.waits == 1
        _feed(view, "/boom/cylinder/setpoint", [_setpoint(0.002, 0.02)])
        assert view.poll_once() == 1  # the pair is complete
        # a setpoint that stops: the truth batch waits its polls once, then goes out whole
        _feed(view, "/sim/truth", [_truth(0.003, 0.04), _truth(0.004, 0.06)])
        polls = [view.poll_once() for _ in range(COHERENCE_POLLS)]
        assert polls == [0] * (COHERENCE_POLLS - 1) + [2]
        assert view.waits == 1 + COHERENCE_POLLS - 1
        counters = view.close()
    finally:
        view.destroy_node()
    assert counters["offered"] == 4 and counters["logged"] == 4
    data = read_rrd(tmp_path / "c.rrd")
    assert [v[0] for v in data["series/cylinder/setpoint_m"]["Scalars:scalars"]] == (
        pytest.approx([0.001, 0.002, 0.002, 0.002]))
    assert [v[0] for v in data["series/cylinder/position_m"]["Scalars:scalars"]] == (
        pytest.approx([0.001, 0.002, 0.003, 0.004]))


def test_each_sample_goes_with_the_other_topics_of_its_interval(ctx: Context,
                                                                tmp_path: Path) -> None:
    """Batches bring many samples per poll: each trigger sample is logged with the other
    topics' newest samples up to its own grid interval, not with the newest that came; a
    batch that goes back in time (a loop) does not leave the samples from before it stuck."""
    view = _polled_view(ctx, tmp_path / "j.rrd")
    try:
        _feed(view, "/boom/cylinder/setpoint",
              [_setpoint(0.01 * (i + 1), 0.02 * i) for i in range(5)])
        _feed(view, "/sim/truth", [_truth(0.1 * (i + 1), 0.02 * i) for i in range(3)])
        assert view.poll_once() == 3
        assert view.newest_ns("/boom/cylinder/setpoint") == 80_000_000  # 0.06, 0.08 s wait
        _feed(view, "/boom/cylinder/setpoint", [_setpoint(0.5, 0.0)])  # a loop: back to 0
        _feed(view, "/sim/truth", [_truth(0.9, 0.0)])
        assert view.poll_once() == 1
        counters = view.close()
    finally:
        view.destroy_node()
    assert counters["offered"] == 4 and counters["errors"] == 0
    sp = read_rrd(tmp_path / "j.rrd")["series/cylinder/setpoint_m"]  # in time order
    pairs = sorted(zip(sp["sim_time"], (v[0] for v in sp["Scalars:scalars"]), strict=True))
    assert [(round(t, 9), round(v, 9)) for t, v in pairs] == [
        (0.0, 0.01), (0.0, 0.5), (0.02, 0.02), (0.04, 0.03)]


def test_a_batch_of_the_wrong_type_is_refused_and_counted(ctx: Context,
                                                          tmp_path: Path) -> None:
    view = _polled_view(ctx, tmp_path / "w.rrd")
    pub, ex, (p_truth,) = _fake_graph(ctx, ["/sim/truth/view"])
    try:
        _send_batch(p_truth, [_setpoint(0.001, 0.0)])  # a setpoint on the truth's copy
        for _ in range(500):  # bounded: until the batch came
            view.poll_once()
            if view.rejected:
                break
        assert view.rejected == 1 and view.received["/sim/truth"] == 0
        counters = view.close()
        error = view.logger.first_error
    finally:
        ex.shutdown()
        view.destroy_node()
        pub.destroy_node()
    assert counters == {"offered": 0, "dropped": 0, "logged": 0, "errors": 1}
    assert error == ("refused a batch of 'boom_msgs/msg/CylinderSetpoint' on /sim/truth/view; "
                     "it carries boom_msgs/msg/PlantTruth")


def test_each_topics_fields_reach_the_sample_by_name() -> None:
    """The channels a sample gets from each topic's view fields (rerun_view_node.FIELDS): a
    field name that does not match the message would show as NaN here."""
    from rclpy.serialization import serialize_message

    from boom_msgs.msg import ControllerStatus, CylinderState, RollEstimate, ValveCommand

    msgs = {
        "/sim/truth": PlantTruth(roll_to_target_rad=0.01, boom_roll_rad=0.02,
                                 target_roll_rad=0.03, stroke_m=0.04, load_force_n=50.0,
                                 valve_voltage_v=0.6, platform_roll_rad=9.0, velocity_m_s=9.0),
        "/boom/roll": RollEstimate(roll_rad=0.07, roll_rate_rad_s=9.0),
        "/boom/cylinder/state": CylinderState(position_m=0.08, load_pressure_pa=9e5,
                                              pressure_a_pa=9.0),
        "/boom/cylinder/setpoint": CylinderSetpoint(position_m=0.1, velocity_m_s=9.0),
        "/boom/valve/applied": ValveCommand(voltage_v=1.1),
        "/platform/motion": PlatformMotion(roll_rad=0.12, pitch_rad=0.13, yaw_rad=0.14,
                                           surge_m=0.15, sway_m=0.16, heave_m=0.17),
        "/boom/controller/status": ControllerStatus(theta_hat=[1.0, 2.0, 3.0, 4.0]),
    }
    raws = {t: serialize_message(m) for t, m in msgs.items()}
    got = sample_from_messages(5_000_000, raws)
    assert got.t_s == 0.005 and got.theta_hat == (1.0, 2.0, 3.0, 4.0)
    assert got.values == {
        "roll_to_target_rad": 0.01, "boom_roll_rad": 0.02, "target_roll_rad": 0.03,
        "stroke_m": 0.04, "load_force_n": 50.0, "valve_v": 1.1, "roll_measured_rad": 0.07,
        "load_pressure_pa": 9e5, "setpoint_m": 0.1, "platform_roll_rad": 0.12,
        "platform_pitch_rad": 0.13, "platform_yaw_rad": 0.14, "platform_surge_m": 0.15,
        "platform_sway_m": 0.16, "platform_heave_m": 0.17}
    # the copies' samples (numbers by field) give the same sample
    by_field = {t: dict(zip(FIELDS[t], field_reader(FIELDS[t])(m), strict=True))
                for t, m in msgs.items()}
    assert sample_from_values(5_000_000, by_field) == got
    # without the truth (a sprayer): the measured roll and stroke stand in
    alone = sample_from_messages(0, {t: raws[t] for t in ("/boom/roll", "/boom/cylinder/state")})
    assert alone.values == {"roll_measured_rad": 0.07, "roll_to_target_rad": 0.07,
                            "load_pressure_pa": 9e5, "stroke_m": 0.08}
    # a controller without θ̂ (PI): none in the sample; by number, NaN as its copy sends it
    assert sample_from_messages(0, {"/boom/controller/status": serialize_message(
        ControllerStatus())}).theta_hat == ()
    nan_theta = {"/boom/controller/status": dict.fromkeys(FIELDS["/boom/controller/status"],
                                                          math.nan)}
    assert sample_from_values(0, nan_theta).theta_hat == ()


def test_a_batch_whose_values_or_fields_do_not_fit_is_refused(ctx: Context,
                                                              tmp_path: Path) -> None:
    """A batch with values not one per field and stamp, or without a field the view shows
    (a node of another version), is refused and counted, not shown as NaN."""
    view = _polled_view(ctx, tmp_path / "f.rrd")
    try:
        short = _batch([_truth(0.001, 0.0), _truth(0.002, 0.02)])
        short.values = array("d", list(short.values)[:-1])
        view._receive("/sim/truth", short)
        renamed = _batch([_truth(0.001, 0.0)])
        renamed.fields = [("stroke" if f == "stroke_m" else f) for f in renamed.fields]
        view._receive("/sim/truth", renamed)
        assert view.rejected == 2 and view.received["/sim/truth"] == 0
        counters = view.close()
        error = view.logger.first_error
    finally:
        view.destroy_node()
    assert counters == {"offered": 0, "dropped": 0, "logged": 0, "errors": 2}
    assert error == ("refused /sim/truth/view: a view batch of 2 stamps and 11 values for 6 "
                     "fields: each sample must have one value per field")


def test_a_slower_platform_copy_holds_no_sample_back(ctx: Context, tmp_path: Path) -> None:
    """Only the 2 kHz topics are waited for (live_view.CONTROL_RATE): /platform/motion comes
    every platform_every periods, and at 25 Hz its newest copy lies in an earlier interval of
    the 50 Hz grid every second sample; the sample goes out at once with that copy."""
    view = _polled_view(ctx, tmp_path / "p.rrd", sources="truth")
    pub, ex, (p_truth, p_pm) = _fake_graph(ctx, ["/sim/truth/view", "/platform/motion/view"])
    try:
        pm = PlatformMotion(roll_rad=0.01)
        pm.header.stamp = time_msg(0.0)
        _send_batch(p_pm, [pm])
        _send_batch(p_truth, [_truth(0.001, 0.0), _truth(0.002, 0.02)])
        assert _poll_until(view, {"/sim/truth": 0.02, "/platform/motion": 0.0}) == 2
        assert view.waits == 0
        counters = view.close()
    finally:
        ex.shutdown()
        view.destroy_node()
        pub.destroy_node()
    assert counters["offered"] == 2 and counters["logged"] == 2


def test_config_file_holds_the_schema_defaults() -> None:
    text = (ROOT / "config" / "rerun_view.yaml").read_text()
    assert "rate_hz: 50.0  # [Hz], in [0.01, 1000]" in text
    params = yaml.safe_load(text)["rerun_view"]["ros__parameters"]
    assert params.pop("use_sim_time") is False
    assert params == SCHEMA.defaults()


@pytest.mark.parametrize(("args", "line"), [
    (["-p", "rate_hz:=0.0"], "rerun_view: invalid parameters: rerun_view.rate_hz = 0.0: "
                             "must be a finite number in [0.01, 1000] [Hz]"),
    (["-p", "rrd_path:=''"], "rerun_view: invalid parameters: rerun_view: rrd_path = '' with "
                             "viewer = 'none': the view would go nowhere; set rrd_path "
                             "(headless) or viewer to spawn or connect"),
    (["-p", "viewer:=web"], "rerun_view: invalid parameters: rerun_view.viewer = 'web': must be "
                            "one of 'none', 'spawn', 'connect'"),
])
def test_main_exits_2_with_one_line(monkeypatch: pytest.MonkeyPatch,
                                    capsys: pytest.CaptureFixture[str], args: list[str],
                                    line: str) -> None:
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    assert main(["rerun_view", "--ros-args", *args]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [line]


def test_view_beside_the_lockstep_graph_leaves_the_run_unchanged(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The whole graph in lockstep with the view in its process: the plant's trace is the one
    without the view (bit for bit), and the recording holds the graph's entities up to the
    run's last sample (the plant sends every node's pending batch when the run ends)."""
    import gc
    import weakref

    from boom_bringup.ros_graph import Graph

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    traces, counters = [], {}
    reader_counts: list[dict[str, int]] = []
    plants = []  # weak: a closed graph's nodes must be freed (the copies' registry is weak)
    for with_view in (False, True):
        graph = Graph(ROOT / "config", {"controller": {"controller": "arc"},
                                        "plant_sim": {"scenario": str(TC1), "duration_s": 0.5}},
                      domain_id=next(_domains))
        view = None
        try:
            if with_view:
                # polled by hand after the run: its history (64 batches) holds the 0.5 s
                view = _polled_view(graph.context, tmp_path / "g.rrd")
                graph.executor.add_node(view)
            graph.spin_until(lambda: False, max_spins=2_000_000)
            assert graph.plant.lost == 0
            traces.append(graph.plant.roll_trace())
            # the view reads the /view copies: no reader of its own on a topic of the graph
            plant, n = graph.plant, graph.nodes
            readers = {"/sim/truth": plant.pub_truth.get_subscription_count(),
                       "/boom/cylinder/state": plant.pub_state.get_subscription_count(),
                       "/boom/roll": n["roll_estimator"]._pub.get_subscription_count(),
                       "/boom/cylinder/setpoint": n["setpoint"].pub.get_subscription_count(),
                       "/boom/valve/applied": n["valve_driver"]._pub.get_subscription_count(),
                       "/platform/motion": plant.pub_platform.get_subscription_count(),
                       "/boom/controller/status":
                           n["controller"].pub_status.get_subscription_count()}
            reader_counts.append(readers)
            vps = [plant.pub_truth, plant.pub_state, n["roll_estimator"]._pub,
                   n["setpoint"].pub, n["valve_driver"]._pub, plant.pub_platform,
                   n["controller"].pub_status]
            # the plant sent the last batches of every node in its process when the run ended
            assert [p._batcher.pending for p in vps] == [0] * 7
            copies = [p.view_sent for p in vps]
            if view is not None:
                # 0.5 s at 50 Hz: one copy per 20 ms of stamp time once the view was matched,
                # in 3 batches (0-0.2, 0.2-0.4 s and the end)
                assert all(20 <= c <= 25 for c in copies), copies
                assert all(p.view_batches == 3 for p in vps), [p.view_batches for p in vps]
                for _ in range(500):  # bounded: until the run's last batches came
                    view.poll_once()
                    if min(view.newest_ns(t) for t in view.topics.values()) >= 480_000_000:
                        break
                counters = view.close()
            else:
                assert copies == [0] * 7  # nobody subscribes: no copy is sent
        finally:
            if view is not None:
                view.destroy_node()
            graph.close()
        plants.append(weakref.ref(graph.plant))
    del graph, plant, n, vps, view
    gc.collect()
    assert [p() for p in plants] == [None, None]
    assert traces[0] == traces[1] and len(traces[0]) == 1000
    assert reader_counts[0] == reader_counts[1]  # the view added no reader to these
    assert reader_counts[0]["/sim/truth"] == 0  # so the plant built no full-rate truth
    assert counters["offered"] >= 1 and counters["errors"] == 0
    assert counters["logged"] == counters["offered"] - counters["dropped"]
    # every truth sample the plant sent was logged, to the run's last (0.48 s at 50 Hz)
    assert counters["offered"] == counters["logged"] == copies[0] >= 20
    data = read_rrd(tmp_path / "g.rrd")
    assert {"series/roll/to_target_rad", "series/roll/measured_rad", "series/valve/applied_v",
            "series/load/pressure_pa", "series/cylinder/setpoint_m", "world/boom"} <= set(data)
    assert data["series/cylinder/setpoint_m"]["sim_time"][-1] == pytest.approx(0.48)
    # the values are the plant's and the controller's own (numbers by field, not messages)
    roll = data["series/roll/to_target_rad"]
    assert len(roll["sim_time"]) == copies[0]
    assert all(v == [traces[1][round(t_s / 0.0005)]]
               for t_s, v in zip(roll["sim_time"], roll["Scalars:scalars"], strict=True))
    theta = [v[0] for v in data["series/theta_hat/theta1"]["Scalars:scalars"]]
    assert len(theta) == copies[0] and all(np.isfinite(theta))  # the ARC's θ̂
