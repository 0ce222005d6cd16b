"""The decimated <topic>/view copies (boom_ros_toolkit.ros_view): sent by stamp time, only while
subscribed, at the rate each node's view_rate_hz sets at start and at run time."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import pytest
from builtin_interfaces.msg import Time
from rclpy.context import Context
from rclpy.parameter import Parameter

from boom_msgs.msg import RollEstimate, ViewBatch
from boom_ros_toolkit.decimation import VIEW_FIELDS, batch_rows, field_reader
from boom_ros_toolkit.ros_qos import PUBLISH_QOS
from boom_ros_toolkit.ros_view import VIEW_QOS, ViewedPublisher, flush_views
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[2]
_domains = domain_ids(109, 2)


class FakePublisher:
    def __init__(self, topic: str) -> None:
        self.topic = self.topic_name = topic
        self.sent: list[Any] = []
        self.readers = 0

    def publish(self, msg: Any) -> None:
        self.sent.append(msg)

    def get_subscription_count(self) -> int:
        return self.readers


class FakeContext:
    """Stands in for an rclpy Context: the in-process bus of ros_intra hangs on it."""


class FakeNode:
    def __init__(self) -> None:
        self.pubs: dict[str, tuple[FakePublisher, Any]] = {}
        self.context = FakeContext()

    def create_publisher(self, msg_type: Any, topic: str, qos: Any) -> FakePublisher:
        del msg_type
        pub = FakePublisher(topic)
        self.pubs[topic] = (pub, qos)
        return pub


def _ns(t: Time) -> int:
    return int(t.sec) * 10**9 + int(t.nanosec)


def _msg(stamp_ns: int) -> RollEstimate:
    """A roll estimate whose roll (rad) is its stamp (s), so a copy's values show its source."""
    m = RollEstimate(roll_rad=stamp_ns * 1e-9, roll_rate_rad_s=1.0)
    m.header.stamp = Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    return m


def _samples(batch: ViewBatch) -> list[int]:
    """Stamps (ns) of a batch's samples, which must be the roll of RollEstimates (_msg)."""
    assert batch.msg_type == "boom_msgs/msg/RollEstimate" and batch.fields == ["roll_rad"]
    stamps = list(batch.stamps_ns)
    assert list(batch.values) == [t * 1e-9 for t in stamps]
    return stamps


def test_copy_goes_out_by_stamp_time_in_batches_and_only_while_subscribed() -> None:
    node = FakeNode()
    pub = ViewedPublisher(node, RollEstimate, "/boom/roll", PUBLISH_QOS, 50.0)
    full, view = node.pubs["/boom/roll"][0], node.pubs["/boom/roll/view"][0]
    assert node.pubs["/boom/roll/view"][1] is VIEW_QOS
    assert node.pubs["/boom/roll"][1] is PUBLISH_QOS
    for k in range(400):  # 0.2 s at 2 kHz, nobody on the view
        pub.publish(_msg(k * 500_000))
    assert len(full.sent) == 400 and view.sent == [] and pub.view_sent == 0
    view.readers = 1
    for k in range(400, 4400):  # 2 s more, now subscribed: 50 Hz of stamp time
        pub.publish(_msg(k * 500_000))
        if k == 755:  # 0.3775 s: the block 0.2-0.4 s is still being collected
            assert view.sent == [] and pub._batcher.pending == 9
    # one batch per 0.2 s block, sent with the block's last sample (its stamp on the header)
    assert [_samples(b) for b in view.sent] == [
        [200_000_000 * (j + 1) + 20_000_000 * i for i in range(10)] for j in range(10)]
    assert [_ns(b.header.stamp) for b in view.sent] == [
        200_000_000 * (j + 1) + 180_000_000 for j in range(10)]
    assert pub.view_sent == 100 and pub.view_batches == 10 and len(full.sent) == 4400
    # a state change (the valve driver's last 0 V) in an interval already sent: forced, and
    # its batch goes at once
    pub.publish(_msg(4399 * 500_000), force_view=True)
    assert pub.view_sent == 101 and _samples(view.sent[-1]) == [4399 * 500_000]
    view.readers = 0
    pub.publish(_msg(4399 * 500_000), force_view=True)  # nobody listens: still nothing
    assert pub.view_sent == 101
    view.readers = 1
    pub.set_view_rate(0.0)  # off at run time
    for k in range(4400, 4800):
        pub.publish(_msg(k * 500_000))
    assert pub.view_sent == 101
    pub.publish(_msg(4800 * 500_000), force_view=True)  # off: not even forced
    assert pub.view_sent == 101
    pub.set_view_rate(10.0)
    pub.publish(_msg(4801 * 500_000))  # 2.4005 s: due, its block (to 2.6 s) not complete
    pub.publish(_msg(4802 * 500_000))  # same 0.1 s interval: not due
    assert pub.view_sent == 101 and pub._batcher.pending == 1
    pub.set_view_rate(5.0)  # a new rate: the batch begun at the old one goes first
    assert pub.view_sent == 102 and _samples(view.sent[-1]) == [4801 * 500_000]
    pub.publish(_msg(5000 * 500_000))  # 2.5 s: due on the 0.2 s grid, its block not complete
    flush_views(node)  # the node's end: what is pending goes out
    assert pub.view_sent == 103 and _samples(view.sent[-1]) == [5000 * 500_000]
    flush_views(node)  # nothing pending: nothing sent
    pub.publish(_msg(5400 * 500_000))  # 2.7 s: pending again
    pub.set_view_rate(0.0)  # off: the pending batch goes, nothing after it
    pub.publish(_msg(5800 * 500_000), force_view=True)
    flush_views(node)
    assert pub.view_sent == 104 and pub.view_batches == len(view.sent) == 14


def test_a_reader_that_left_gets_no_old_samples_when_it_comes_back() -> None:
    node = FakeNode()
    pub = ViewedPublisher(node, RollEstimate, "/boom/roll", PUBLISH_QOS, 50.0)
    view = node.pubs["/boom/roll/view"][0]
    view.readers = 1
    for k in range(0, 200):  # 0.1 s: five samples pending in the block 0-0.2 s
        pub.publish(_msg(k * 500_000))
    assert pub._batcher.pending == 5
    view.readers = 0
    for k in range(200, 2000):  # the view went away
        pub.publish(_msg(k * 500_000))
    view.readers = 1
    for k in range(2000, 2400):  # back at 1.0 s: the block 1.0-1.2 s only
        pub.publish(_msg(k * 500_000))
    assert [_samples(b) for b in view.sent] == [
        [1_000_000_000 + 20_000_000 * i for i in range(10)]]


def test_a_costly_message_is_built_only_for_a_reader_or_a_due_copy() -> None:
    """wanted/add_view (the 100 Hz status and platform motion, the truth): nothing to build
    while nobody reads the topic and no copy is due; the copy gets numbers, not a message;
    its grid and forcing as for publish."""
    node = FakeNode()
    pub = ViewedPublisher(node, RollEstimate, "/platform/motion", PUBLISH_QOS, 50.0,
                          intra=False)
    full, view = node.pubs["/platform/motion"][0], node.pubs["/platform/motion/view"][0]
    assert pub.wanted(0) == (False, False)  # nobody: the node builds nothing
    full.readers = 1
    assert pub.wanted(10_000_000) == (True, False)
    view.readers = 1
    assert pub.wanted(20_000_000) == (True, True)  # the first of its 20 ms interval
    pub.add_view(20_000_000, [20_000_000 * 1e-9])
    assert pub.wanted(30_000_000) == (True, False)  # that interval was sent
    assert pub.wanted(30_000_000, force_view=True) == (True, True)  # a hold: forced
    full.readers = 0
    assert pub.wanted(40_000_000) == (False, True)  # only the view: numbers, no message
    assert pub._batcher.pending == 1 and view.sent == []
    pub.add_view(30_000_000, {"roll_rad": 30_000_000 * 1e-9, "other": 5.0},
                 force_view=True)  # by name
    assert pub.view_sent == 2 and [_samples(b) for b in view.sent] == [[20_000_000,
                                                                        30_000_000]]
    with pytest.raises(KeyError, match="roll_rad"):
        pub.add_view(50_000_000, {"roll": 0.05})
    with pytest.raises(ValueError, match="2 values; this copy's samples have 1"):
        pub.add_view(50_000_000, [0.05, 0.0])
    assert pub._batcher.pending == 0 and pub.view_sent == 2


NODES: dict[str, tuple[str, str, dict[str, Any], tuple[str, ...]]] = {
    "roll_estimator": ("boom_sensors.roll_estimator_node", "RollEstimatorNode", {}, ("_pub",)),
    "setpoint": ("boom_arc_controller.setpoint_node", "SetpointNode", {}, ("pub",)),
    "valve_driver": ("boom_drivers.valve_driver_node", "ValveDriverNode", {}, ("_pub",)),
    "controller": ("boom_arc_controller.controller_node", "ControllerNode", {},
                   ("pub_status",)),
    "cylinder_sensor": ("boom_drivers.cylinder_sensor_node", "CylinderSensorNode",
                        {"autostart": False}, ("_pub",)),
    "plant_sim": ("boom_plant_sim.plant_sim_node", "PlantSimNode",
                  {"scenario": str(ROOT / "scenarios" / "paper_tc1.yaml"),
                   "duration_s": 0.01}, ("pub_state", "pub_truth", "pub_platform")),
}


@pytest.mark.parametrize("name", sorted(NODES))
def test_view_rate_is_set_at_start_and_at_run_time(ctx: Context, name: str) -> None:
    module, cls, overrides, attrs = NODES[name]
    node = getattr(importlib.import_module(module), cls)(
        context=ctx,
        cli_args=["--ros-args", "--params-file", str(ROOT / "config" / f"{name}.yaml")],
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
    try:
        pubs = [getattr(node, a) for a in attrs]
        assert [p._grid.period_ns for p in pubs] == [20_000_000] * len(pubs)  # 50 Hz
        (ok,) = node.set_parameters([Parameter("view_rate_hz", value=10.0)])
        assert ok.successful
        assert [p._grid.period_ns for p in pubs] == [100_000_000] * len(pubs)
        (bad,) = node.set_parameters([Parameter("view_rate_hz", value=-1.0)])
        # rclpy's own range check (the descriptor's floating_point_range) answers first
        assert not bad.successful and "view_rate_hz" in bad.reason and "-1.0" in bad.reason
        assert [p._grid.period_ns for p in pubs] == [100_000_000] * len(pubs)  # unchanged
    finally:
        node.destroy_node()


@pytest.mark.parametrize("name", sorted(NODES))
def test_a_node_sends_its_pending_batches_when_destroyed(
        ctx: Context, name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each node with a view copy calls ros_view.flush_views on destroy_node, so a view that
    outlives the graph gets the last block of the run."""
    module, cls, overrides, _ = NODES[name]
    mod = importlib.import_module(module)
    flushed: list[Any] = []
    # the sensor drivers' shared base (PolledSensorNode) does it for the cylinder sensor
    monkeypatch.setattr(importlib.import_module(
        "boom_drivers.ros_polled_sensor" if name == "cylinder_sensor" else module),
        "flush_views", flushed.append)
    node = getattr(mod, cls)(
        context=ctx,
        cli_args=["--ros-args", "--params-file", str(ROOT / "config" / f"{name}.yaml")],
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
    assert flushed == []
    node.destroy_node()
    assert flushed[-1:] == [node]


def test_a_remapped_topic_sends_its_copy_beside_its_own_name(ctx: Context) -> None:
    """The hot-standby controller's status is remapped (ros_graph.standby_setup): its copy
    goes to <remapped topic>/view, not onto the primary's /boom/controller/status/view."""
    import rclpy

    node = rclpy.create_node("standby", context=ctx, cli_args=[
        "--ros-args", "-r", "/boom/controller/status:=/boom/controller_standby/status"])
    try:
        pub = ViewedPublisher(node, RollEstimate, "/boom/controller/status", PUBLISH_QOS, 50.0)
        assert pub.full.topic_name == "/boom/controller_standby/status"
        assert pub.view.topic_name == "/boom/controller_standby/status/view"
    finally:
        node.destroy_node()


def test_every_view_field_is_a_float64_field_of_its_message() -> None:
    """The copies' columns (VIEW_FIELDS) exist in the generated messages: a renamed field
    fails here, not in the view."""
    for type_name, fields in VIEW_FIELDS.items():
        pkg, _, name = type_name.split("/")
        cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
        types = cls.get_fields_and_field_types()
        for f in fields:
            kind = types.get(f.split("[", 1)[0], "")
            ok = (kind.startswith(("sequence<double>", "double[")) if "[" in f
                  else kind == "double")
            assert ok, (type_name, f, kind)
        values = field_reader(fields)(cls())
        assert len(values) == len(fields)


_MOVING_PLATFORM = """\
description: The platform rolls, pitches and heaves; yaw, surge and sway are still (test).
duration_s: 0.3
seed: 0
platform:
  roll: {kind: sine, amplitude_deg: 4.0, frequency_hz: 0.2, phase_deg: 90.0, offset_deg: 1.0}
  pitch: {kind: sine, amplitude_deg: 2.0, frequency_hz: 1.0}
  heave: {kind: sine, amplitude_m: 0.02, frequency_hz: 1.5}
"""


def test_the_plants_copies_carry_the_values_of_its_messages(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The plant gives its truth and platform copies their numbers without building the
    messages (ViewedPublisher.add_view by field name; a still DOF is 0 without sampling it).
    In lockstep, with a reader of both topics and both copies: each truth copy sample equals
    the truth message of its stamp, field by field, and each platform copy sample is the
    truth's platform roll and the scenario's own profiles sampled at its time."""
    import numpy as np
    import rclpy
    from rclpy.qos import QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

    from boom_bringup.ros_graph import Graph
    from boom_msgs.msg import PlantTruth, PlatformMotion
    from boom_ros_toolkit.ros_qos import SUBSCRIBE_QOS

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    scenario = tmp_path / "moving_platform.yaml"
    scenario.write_text(_MOVING_PLATFORM, encoding="utf-8")
    graph = Graph(ROOT / "config", {
        "plant_sim": {"scenario": str(scenario), "duration_s": 0.3, "truth_every": 1}},
        domain_id=next(_domains))
    try:
        reader = rclpy.create_node("copy_reader", context=graph.context)
        deep = QoSProfile(reliability=QoSReliabilityPolicy.BEST_EFFORT,
                          history=QoSHistoryPolicy.KEEP_LAST, depth=50)
        truths: dict[int, PlantTruth] = {}
        batches: dict[str, list[ViewBatch]] = {"/sim/truth": [], "/platform/motion": []}
        def keep(m: PlantTruth) -> None:
            truths[_ns(m.header.stamp)] = m

        reader.create_subscription(PlantTruth, "/sim/truth", keep, SUBSCRIBE_QOS)
        for topic in batches:
            reader.create_subscription(ViewBatch, topic + "/view", batches[topic].append, deep)
        # /platform/motion has a reader too: the plant builds the message and the copy alike
        reader.create_subscription(PlatformMotion, "/platform/motion", _unused, SUBSCRIBE_QOS)
        graph.executor.add_node(reader)
        graph.spin_until(lambda: False, max_spins=2_000_000)
        plant = graph.plant
        assert plant.lost == 0
        sent = {"/sim/truth": plant.pub_truth.view_sent,
                "/platform/motion": plant.pub_platform.view_sent}

        def rows(topic: str, width: int) -> list[tuple[int, tuple[float, ...]]]:
            return [(t, tuple(v)) for b in batches[topic]
                    for t, v in batch_rows(width, b.stamps_ns, b.values)]

        def came() -> list[int]:
            return [sum(len(b.stamps_ns) for b in batches[t]) for t in sent]

        for _ in range(500):  # bounded: until the batches sent when the run ended came
            if came() == list(sent.values()):
                break
            graph.executor.spin_once(timeout_sec=0.01)
        truth_fields = VIEW_FIELDS["boom_msgs/msg/PlantTruth"]
        got_truth = rows("/sim/truth", len(truth_fields))
        got_platform = rows("/platform/motion", 6)
        assert (len(got_truth), len(got_platform)) == tuple(sent.values())
        assert len(got_truth) >= 14 and len(got_platform) >= 14  # 50 Hz over 0.3 s
        read = field_reader(truth_fields)
        assert all(row == read(truths[t]) for t, row in got_truth)
        assert all(b.fields == list(truth_fields) for b in batches["/sim/truth"])
        assert all(b.fields == list(VIEW_FIELDS["boom_msgs/msg/PlatformMotion"])
                   for b in batches["/platform/motion"])
        plat = plant.scenario.platform
        for t_ns, row in got_platform:
            tt = np.array([round(t_ns / 500_000) * plant.dt])  # the plant's own time of k
            want = (truths[t_ns].platform_roll_rad,
                    *(float(p.sample(tt)[0][0]) for p in (plat.pitch, plat.yaw, plat.surge,
                                                           plat.sway, plat.heave)))
            assert row == want, (t_ns, row, want)
        assert min(abs(r[1]) for _, r in got_platform[1:]) > 1e-4  # the pitch moves
        assert all(r[2:5] == (0.0, 0.0, 0.0) for _, r in got_platform)  # yaw, surge, sway
        reader.destroy_node()
    finally:
        graph.close()


def _unused(_: Any) -> None:
    """A callback that keeps nothing (the subscription only makes the topic read)."""
