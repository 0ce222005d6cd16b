"""The rerun live view: one adapter owns rerun, the .rrd holds the expected entities and values,
the node decimates and hands off without blocking, bad parameters stop it with one line."""

from __future__ import annotations

import re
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

from boom_msgs.msg import CylinderSetpoint, PlantTruth, PlatformMotion
from boom_plant_sim.plant_sim_node import time_msg
from boom_plant_sim.scenario import load_scenario
from boom_plant_sim.simulate import simulate
from boom_sensors.decimation import GridDecimator, period_ns_of
from boom_tools.boom_scene import BoomScene
from boom_tools.live_view import (
    SCENE_PATHS,
    SCHEMA,
    SERIES_PATHS,
    BackgroundLogger,
    LiveSample,
    view_topics,
)
from boom_tools.report_cli import main as report_main
from boom_tools.rerun_adapter import read_rrd
from boom_tools.rerun_view_node import RerunViewNode, main, stamp_ns
from boom_tools.traces import from_simulation, write_bag
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[2]
TC1 = ROOT / "config" / "scenarios" / "paper_tc1.yaml"
_domains = domain_ids(95, 8)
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


def _latest_ns(view: RerunViewNode, topic: str) -> int:
    raw = view._latest.get(topic)
    return -1 if raw is None else stamp_ns(raw)


@pytest.mark.parametrize("decimated", [True, False])
def test_node_logs_decimated_samples_to_rrd(ctx: Context, tmp_path: Path,
                                            decimated: bool) -> None:
    """Polled by hand (start_polling=False): which samples are logged depends on stamps only.

    decimated (the default): the view reads the /view copies of every topic, the 100 Hz
    platform motion's too; false: the topics themselves (a replayed bag)."""
    wire = {t: w for w, t in view_topics("all", decimated).items()}
    assert (wire["/sim/truth"], wire["/platform/motion"]) == (
        ("/sim/truth/view", "/platform/motion/view") if decimated else
        ("/sim/truth", "/platform/motion"))
    rrd = tmp_path / "live.rrd"
    view = RerunViewNode(context=ctx, start_polling=False, cli_args=[
        "--ros-args", "--params-file", str(ROOT / "config" / "rerun_view.yaml")],
        parameter_overrides=[Parameter("rrd_path", value=str(rrd)),
                             Parameter("rate_hz", value=100.0),
                             Parameter("decimated", value=decimated)])
    pub = rclpy.create_node("fake_graph", context=ctx)
    ex = EventsExecutor(context=ctx)
    try:
        p_truth = pub.create_publisher(PlantTruth, wire["/sim/truth"], 10)
        p_sp = pub.create_publisher(CylinderSetpoint, wire["/boom/cylinder/setpoint"], 10)
        p_pm = pub.create_publisher(PlatformMotion, wire["/platform/motion"], 10)
        ex.add_node(pub)  # the view is in no executor: it polls
        pubs = (p_truth, p_sp, p_pm)
        for _ in range(500):
            if min(p.get_subscription_count() for p in pubs) == 1:
                break
            ex.spin_once(timeout_sec=0.01)
        assert min(p.get_subscription_count() for p in pubs) == 1
        offered = []
        for k in range(400):  # 0.2 s at 2 kHz; polled every 5th period; 100 Hz -> 20 samples
            stamp = time_msg(k * 0.0005)
            if k % 20 == 0:
                pm = PlatformMotion(roll_rad=1e-3 * k)
                pm.header.stamp = stamp
                p_pm.publish(pm)
            sp = CylinderSetpoint(position_m=1e-4 * k)
            sp.header.stamp = stamp
            p_sp.publish(sp)
            tr = PlantTruth(step=k, roll_to_target_rad=1e-5 * k, stroke_m=2e-4 * k)
            tr.header.stamp = stamp
            p_truth.publish(tr)
            if k % 5 == 0:
                got = False
                for _ in range(500):  # bounded: until this period's samples were taken
                    got = view.poll_once() or got
                    if all(_latest_ns(view, t) == k * NS for t in (
                            "/sim/truth", "/boom/cylinder/setpoint")):
                        break
                assert _latest_ns(view, "/sim/truth") == k * NS
                if got:
                    offered.append(k)
        counters = view.close()
    finally:
        ex.shutdown()
        view.destroy_node()
        pub.destroy_node()
    assert offered == list(range(0, 400, 20))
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


def _fake_graph(ctx: Context, topics: Sequence[tuple[str, Any]]) -> tuple[Any, Any, list[Any]]:
    """A node publishing ``topics`` (name, type) on its executor; returns once each publisher
    has one reader (the view's; bounded)."""
    node = rclpy.create_node("fake_graph", context=ctx)
    ex = EventsExecutor(context=ctx)
    pubs = [node.create_publisher(t, name, 10) for name, t in topics]
    ex.add_node(node)
    for _ in range(500):
        if min(p.get_subscription_count() for p in pubs) == 1:
            break
        ex.spin_once(timeout_sec=0.01)
    return node, ex, pubs


def test_a_due_sample_waits_for_the_other_topics_of_its_stamp(ctx: Context,
                                                             tmp_path: Path) -> None:
    """Real time: /sim/truth/view goes out in the plant's tick, the chain's copies of the same
    period later. A poll in between holds the sample back (at most COHERENCE_POLLS polls)
    instead of logging truth of one interval with the setpoint of the one before."""
    from boom_tools.live_view import COHERENCE_POLLS

    view = _polled_view(ctx, tmp_path / "c.rrd")
    pub, ex, (p_truth, p_sp) = _fake_graph(ctx, [("/sim/truth/view", PlantTruth), (
        "/boom/cylinder/setpoint/view", CylinderSetpoint)])
    try:
        def send(pub_: Any, msg: Any, t_s: float) -> None:
            msg.header.stamp = time_msg(t_s)
            pub_.publish(msg)

        def poll_until_taken(topic: str, t_s: float) -> bool:
            got = False
            for _ in range(500):  # bounded: until the message was taken
                got = view.poll_once() or got
                if _latest_ns(view, topic) == round(t_s * 1e9):
                    return got
            raise AssertionError(f"{topic} at {t_s} s never arrived")

        send(p_sp, CylinderSetpoint(position_m=0.001), 0.0)
        send(p_truth, PlantTruth(stroke_m=0.001), 0.0)
        assert poll_until_taken("/sim/truth", 0.0)  # both at 0.0: offered at once
        send(p_truth, PlantTruth(stroke_m=0.002), 0.02)  # the setpoint's 0.02 s not yet
        assert not poll_until_taken("/sim/truth", 0.02)
        assert view.waits >= 1
        send(p_sp, CylinderSetpoint(position_m=0.002), 0.02)
        assert poll_until_taken("/boom/cylinder/setpoint", 0.02)  # now the pair is complete
        # a setpoint that stops: the next samples go out after COHERENCE_POLLS polls each
        send(p_truth, PlantTruth(stroke_m=0.003), 0.04)
        poll_until_taken("/sim/truth", 0.04)
        polls = [view.poll_once() for _ in range(COHERENCE_POLLS)]
        assert sum(polls) == 1 and view.waits >= 1 + COHERENCE_POLLS
        counters = view.close()
    finally:
        ex.shutdown()
        view.destroy_node()
        pub.destroy_node()
    assert counters["offered"] == 3 and counters["logged"] == 3
    data = read_rrd(tmp_path / "c.rrd")
    assert [v[0] for v in data["series/cylinder/setpoint_m"]["Scalars:scalars"]] == (
        pytest.approx([0.001, 0.002, 0.002]))
    assert [v[0] for v in data["series/cylinder/position_m"]["Scalars:scalars"]] == (
        pytest.approx([0.001, 0.002, 0.003]))


def test_a_slower_platform_copy_holds_no_sample_back(ctx: Context, tmp_path: Path) -> None:
    """Only the 2 kHz topics are waited for (live_view.CONTROL_RATE): /platform/motion comes
    every platform_every periods, and at 25 Hz its newest copy lies in an earlier interval of
    the 50 Hz grid every second sample; the sample goes out at once with that copy."""
    view = _polled_view(ctx, tmp_path / "p.rrd", sources="truth")
    pub, ex, (p_truth, p_pm) = _fake_graph(ctx, [("/sim/truth/view", PlantTruth), (
        "/platform/motion/view", PlatformMotion)])
    try:
        pm = PlatformMotion(roll_rad=0.01)
        pm.header.stamp = time_msg(0.0)
        p_pm.publish(pm)
        for i, t_s in enumerate((0.0, 0.02)):
            tr = PlantTruth(stroke_m=0.001 * (i + 1))
            tr.header.stamp = time_msg(t_s)
            p_truth.publish(tr)
            got = False
            for _ in range(500):  # bounded: until both messages were taken
                got = view.poll_once() or got
                if (_latest_ns(view, "/sim/truth") == round(t_s * 1e9)
                        and "/platform/motion" in view._latest):
                    break
            assert got, f"the sample at {t_s} s was held back"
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
    without the view (bit for bit), and the recording holds the graph's entities."""
    from boom_plant_sim.ros_graph import Graph

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    traces, counters = [], {}
    reader_counts: list[dict[str, int]] = []
    for with_view in (False, True):
        graph = Graph(ROOT / "config", {"controller": {"controller": "arc"},
                                        "plant_sim": {"scenario": str(TC1), "duration_s": 0.5}},
                      domain_id=next(_domains))
        view = None
        try:
            if with_view:
                view = RerunViewNode(context=graph.context, cli_args=[
                    "--ros-args", "--params-file", str(ROOT / "config" / "rerun_view.yaml")],
                    parameter_overrides=[Parameter("rrd_path", value=str(tmp_path / "g.rrd"))])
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
            copies = [plant.pub_truth.view_sent, plant.pub_state.view_sent,
                      n["roll_estimator"]._pub.view_sent, n["setpoint"].pub.view_sent,
                      n["valve_driver"]._pub.view_sent, plant.pub_platform.view_sent,
                      n["controller"].pub_status.view_sent]
            if view is not None:
                # 0.5 s at 50 Hz: one copy per 20 ms of stamp time once the view was matched
                assert all(20 <= c <= 25 for c in copies), copies
                counters = view.close()
            else:
                assert copies == [0] * 7  # nobody subscribes: no copy is sent
        finally:
            if view is not None:
                view.destroy_node()
            graph.close()
    assert traces[0] == traces[1] and len(traces[0]) == 1000
    assert reader_counts[0] == reader_counts[1]  # the view added no reader to these
    assert reader_counts[0]["/sim/truth"] == 0  # so the plant built no full-rate truth
    assert counters["offered"] >= 1 and counters["errors"] == 0
    assert counters["logged"] == counters["offered"] - counters["dropped"]
    data = read_rrd(tmp_path / "g.rrd")
    assert {"series/roll/to_target_rad", "series/roll/measured_rad", "series/valve/applied_v",
            "series/load/pressure_pa", "series/cylinder/setpoint_m", "world/boom"} <= set(data)
