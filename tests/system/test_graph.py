"""Launch-free integration tests of the node graph: lockstep equivalence with the offline
simulator, determinism, bumpless switching, run-time parameter validation.

Every graph gets its own rclpy Context and ROS domain; all spins are bounded.
"""

from __future__ import annotations

import os
import re
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from sensor_msgs.msg import Imu

from boom_bringup.ros_graph import Graph, run_in_process
from boom_plant_sim.imu_model import ImuConfig, scenario_imu
from boom_plant_sim.scenario import load_scenario
from boom_sim.simulate import run_metrics, simulate
from domains import domain_ids
from subprocs import start, stop_when_ready

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
_domains = domain_ids(0, 20)
_signal_domains = domain_ids(86, 4)  # the signal tests: boom_graph in a child process


def _graph(controller: str = "arc", duration_s: float = 2.0,
           intra_process: bool = True) -> Graph:
    return Graph(CONFIG, {
        "controller": {"controller": controller},
        "plant_sim": {"scenario": str(TC1), "duration_s": duration_s},
    }, domain_id=next(_domains), intra_process=intra_process)


TC1_GRAPH_S = 12.0
"""Test condition 1's first 12 s (1.2 cycles; the indices over the default window of a run
that short, the same offline): the equivalence holds for any length, and the full 40 s of
the paper's figures go through the graph in `make demo` and docs/RESULTS.md."""


@pytest.fixture(scope="module")
def tc1_graph_and_offline() -> dict[str, tuple[dict, dict]]:
    """Paper test condition 1 (TC1_GRAPH_S) through the graph and offline, per controller."""
    # plant_sim drops the scenario's window for a shorter run (the default rule), as here
    scenario = load_scenario(TC1, {"duration_s": TC1_GRAPH_S, "metrics": None})
    out = {}
    for c in ("arc", "pi", "passive"):
        graph = run_in_process(str(TC1), c, CONFIG, duration_s=TC1_GRAPH_S,
                               domain_id=next(_domains))
        offline = run_metrics(simulate(scenario, c), scenario)
        out[c] = (graph, offline)
    return out


@pytest.mark.parametrize("controller", ["arc", "pi", "passive"])
@pytest.mark.parametrize("index", ["Me_deg", "mu_deg", "sigma_deg"])
def test_graph_reproduces_offline_tc1_within_2_percent(
    tc1_graph_and_offline: dict, controller: str, index: str
) -> None:
    graph, offline = tc1_graph_and_offline[controller]
    assert graph["lost_commands"] == 0
    assert graph["window_s"] == offline["window_s"]
    assert graph[index] == pytest.approx(offline[index], rel=0.02)


def test_lockstep_is_deterministic_bit_for_bit() -> None:
    traces = []
    for _ in range(2):
        g = _graph("arc", 1.0)
        try:
            g.spin_until(lambda: False)
            traces.append((g.plant.roll_trace(), list(g.plant.valve_trace)))
        finally:
            g.close()
    assert len(traces[0][0]) == 2000
    assert traces[0] == traces[1]


def test_the_in_process_bus_carries_the_chain_and_changes_no_bit() -> None:
    """boom_ros_toolkit.ros_intra: with the bus (the default) every message between the five
    nodes goes by function call, /clock included; without it, all through DDS; the traces
    are identical (the float32 of sensor_msgs/Range rounded as on the wire)."""
    runs = {}
    for intra in (True, False):
        g = _graph("arc", 1.0, intra_process=intra)
        try:
            g.spin_until(lambda: False)
            bus = g.executor.bus
            runs[intra] = (g.plant.roll_trace(), list(g.plant.valve_trace),
                           bus.published_direct, bus.published_dds, g.plant.lost)
        finally:
            g.close()
    (roll_b, u_b, direct_b, dds_b, lost_b), (roll_d, u_d, direct_d, dds_d, lost_d) = \
        runs[True], runs[False]
    assert len(u_b) == 2000 and lost_b == lost_d == 0
    assert u_b == u_d and roll_b == roll_d
    # clock, two heights, state, roll, setpoint, command, applied: 8 a period, none to DDS
    assert dds_b == 0 and direct_b == 8 * 2000
    assert direct_d == 0 and dds_d == 8 * 2000


def test_controller_switch_at_run_time_is_bumpless() -> None:
    g = _graph("arc", 2.0)
    try:
        plant, ctrl = g.plant, g.nodes["controller"]
        g.spin_until(lambda: plant.rig.k >= 1500)
        res = ctrl.set_parameters([Parameter("controller", value="pi")])
        assert res[0].successful
        g.spin_until(lambda: plant.rig.k >= 2500)
        res = ctrl.set_parameters(
            [Parameter("arc.k1", value=80.0), Parameter("controller", value="arc")]
        )
        assert all(r.successful for r in res)
        g.spin_until(lambda: False)
        u = np.asarray(plant.valve_trace)
    finally:
        g.close()
    du = np.abs(np.diff(u))
    normal = float(np.max(du[500:1450]))  # steady ARC operation before any switch
    around = float(np.max(du[1450:3000]))  # both hand-overs
    # the hand-over may add at most the normal per-period change plus a small offset step
    assert around < max(3.0 * normal, 0.02), (normal, around)
    assert ctrl.law.switches == 2


def test_invalid_set_parameters_is_rejected_and_nothing_changes() -> None:
    g = _graph("arc", 0.1)
    try:
        ctrl = g.nodes["controller"]
        before = ctrl.get_parameter("arc.k1").value
        res = ctrl.set_parameters([Parameter("arc.k1", value=-5.0)])
        assert not res[0].successful
        assert "arc.k1" in res[0].reason
        assert ctrl.get_parameter("arc.k1").value == before
        res = ctrl.set_parameters([Parameter("controller", value="lqr")])
        assert not res[0].successful and "arc" in res[0].reason
        res = ctrl.set_parameters([Parameter("arc.theta_min", value=[0.0, 0.0, 80.0, 0.0])])
        assert not res[0].successful and "theta" in res[0].reason
        sp = g.nodes["setpoint"]
        res = sp.set_parameters([Parameter("stroke_limit_m", value=0.5)])
        assert not res[0].successful and "stroke_limit_m" in res[0].reason
        res = g.plant.set_parameters([Parameter("mode", value="realtime")])
        assert not res[0].successful  # read-only
    finally:
        g.close()


def test_invalid_params_file_refuses_to_start(tmp_path: Path) -> None:
    from boom_ros_toolkit.ros_params import ParameterError

    bad = tmp_path / "controller.yaml"
    text = (CONFIG / "controller.yaml").read_text().replace("arc.k1: 50.0", "arc.k1: .nan")
    bad.write_text(text)
    for f in ("roll_estimator", "setpoint", "valve_driver", "plant_sim"):
        (tmp_path / f"{f}.yaml").write_text((CONFIG / f"{f}.yaml").read_text())
    with pytest.raises(ParameterError, match=r"arc\.k1"):
        Graph(tmp_path, {"plant_sim": {"scenario": str(TC1)}}, domain_id=next(_domains))


def test_nodes_follow_the_simulated_clock() -> None:
    g = _graph("arc", 1.0)
    try:
        g.spin_until(lambda: g.plant.rig.k >= 1000)
        k = g.plant.rig.k  # a drain of the in-process bus may stop a few periods further
        assert 1000 <= k <= 1010
        for name in ("roll_estimator", "setpoint", "controller", "valve_driver"):
            node = g.nodes[name]
            assert node.get_parameter("use_sim_time").value is True
            # /clock of the latest published period t_k (or t_k-1: its /clock still queued)
            assert node.get_clock().now().nanoseconds in (500_000 * (k - 1), 500_000 * k), name
    finally:
        g.close()


def test_lost_commands_are_counted_and_the_valve_is_held_at_zero() -> None:
    g = Graph(CONFIG, {"plant_sim": {"scenario": str(TC1), "duration_s": 0.05,
                                     "lockstep_timeout_s": 0.01}}, domain_id=next(_domains))
    try:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

        plant = g.plant
        reports: list[tuple[int, str, dict[str, str]]] = []
        probe = rclpy.create_node("diagnostics_probe", context=g.context)
        def on_diag(msg: DiagnosticArray) -> None:
            reports.extend((int.from_bytes(st.level, "little"), st.message,
                            {kv.key: kv.value for kv in st.values})
                           for st in msg.status if st.name == "plant_sim: lockstep")

        probe.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
        g.executor.add_node(probe)
        g.spin_until(lambda: plant.rig.k >= 20)
        # the valve driver stops answering: every later period times out
        g.executor.remove_node(g.nodes["valve_driver"])
        g.spin_until(lambda: False, max_spins=100_000)
        assert plant.finished
        assert plant.lost > 0
        assert plant.metrics()["lost_commands"] == plant.lost
        # each lost period is reported when it is lost, not only at the end of the run
        for _ in range(10_000):  # bounded; spin_until stops at once: the plant finished
            if len(reports) >= plant.lost + 1:
                break
            g.executor.spin_once(timeout_sec=0.01)
        lost_reports = [r for r in reports if "lost," in r[1]]
        assert [int(r[2]["lost_periods"]) for r in lost_reports] == list(
            range(1, plant.lost + 1))
        assert all(r[0] == int.from_bytes(DiagnosticStatus.WARN, "little")
                   for r in lost_reports)
        assert reports[-1][1] == f"run finished, {plant.lost} lost periods"
        u = plant.valve_trace
        # the period after each lost one is applied with 0 V
        assert all(v == 0.0 for v in u[-plant.lost + 1:])
    finally:
        g.close()


def test_realtime_mode_runs_on_the_wall_clock() -> None:
    m = run_in_process(str(TC1), "pi", CONFIG, duration_s=0.2, domain_id=next(_domains),
                       mode="realtime")
    assert m["mode"] == "realtime"
    assert m["periods"] == 400
    # on the wall-clock timer 400 periods take at least 399 of them (missed ticks: longer);
    # lockstep would run the 0.2 s in far less
    assert m["loop_wall_s"] >= 399 * 0.0005
    assert m["tick_lateness_p50_us"] <= m["tick_lateness_p99_us"] <= m["tick_lateness_max_us"]
    assert 0 <= m["late_commands"] <= m["periods"]
    assert 0.0 <= m["late_command_fraction"] <= 1.0
    assert np.isfinite(m["Me_deg"])


def test_realtime_mode_counts_a_tick_that_came_before_the_command() -> None:
    # the plant's ticks by hand (its wall-clock timer cancelled): deterministic
    g = Graph(CONFIG, {"controller": {"controller": "pi"},
                       "plant_sim": {"scenario": str(TC1), "duration_s": 1.0,
                                     "mode": "realtime"}}, domain_id=next(_domains))
    try:
        plant = g.plant
        plant._rt_timer.cancel()
        plant._on_realtime_tick()  # sample 0 out
        plant._on_realtime_tick()  # sample 1 out before the chain ran: sample 0 unanswered
        assert plant.late_commands == 1
        g.spin_until(lambda: plant._applied_ns == plant._stamp_ns, max_spins=1000)
        plant._on_realtime_tick()  # sample 1 answered in time
        assert plant.late_commands == 1
    finally:
        g.close()


def test_switch_to_passive_and_gain_change_alone_are_bumpless() -> None:
    g = _graph("pi", 1.5)
    try:
        plant, ctrl = g.plant, g.nodes["controller"]
        g.spin_until(lambda: plant.rig.k >= 1000)
        assert ctrl.set_parameters([Parameter("pi.kp_v_m", value=3000.0)])[0].successful
        g.spin_until(lambda: plant.rig.k >= 2000)
        assert ctrl.set_parameters([Parameter("controller", value="passive")])[0].successful
        g.spin_until(lambda: False)
        u = np.asarray(plant.valve_trace)
    finally:
        g.close()
    du = np.abs(np.diff(u))
    normal = float(np.max(du[400:990]))
    assert float(np.max(du[990:1100])) < max(3.0 * normal, 0.02)
    assert float(np.max(du[1990:2100])) < max(3.0 * normal, 0.02)
    assert abs(u[-1]) < 0.05 * max(abs(u[1990]), 1e-3) + 1e-9  # decayed to 0 V


def test_processes_bring_up_exits_non_zero_when_a_node_dies(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    from boom_bringup.ros_graph import main

    for f in ("roll_estimator", "controller", "valve_driver", "plant_sim"):
        (tmp_path / f"{f}.yaml").write_text((CONFIG / f"{f}.yaml").read_text())
    bad = (CONFIG / "setpoint.yaml").read_text().replace(
        "stroke_limit_m: 0.095", "stroke_limit_m: 0.5"
    )
    (tmp_path / "setpoint.yaml").write_text(bad)
    code = main(["run", "--scenario", str(TC1), "--duration-s", "0.5", "--processes",
                 "--config-dir", str(tmp_path), "--domain-id", str(next(_domains))])
    assert code == 2  # the node refused its parameter file: bad input
    # the supervisor saw the setpoint die (not the plant giving up on a silent chain)
    err = capfd.readouterr().err
    assert "boom_graph: error: node setpoint exited with status 2" in err


def test_cpus_option_pins_the_run_and_refuses_what_is_not_a_cpu_here(
        capfd: pytest.CaptureFixture[str]) -> None:
    from boom_bringup.ros_graph import main

    for bad, why in (("99999", "not CPUs of this process"), ("one", "comma-separated")):
        assert main(["run", "--scenario", str(TC1), "--cpus", bad]) == 2
        err = capfd.readouterr().err
        assert f"--cpus: CPU list {bad!r}: {why}" in err and "allowed here: [" in err
    saved = os.sched_getaffinity(0)
    cpu = max(saved)
    try:
        assert main(["run", "--scenario", str(TC1), "--duration-s", "0.1", "--cpus", str(cpu),
                     "--domain-id", str(next(_domains))]) == 0
        assert os.sched_getaffinity(0) == {cpu}
    finally:
        os.sched_setaffinity(0, saved)


@pytest.mark.parametrize("processes", [False, True], ids=["one-process", "processes"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_record_run_stopped_by_a_signal_leaves_a_closed_complete_bag(
        tmp_path: Path, sig: int, processes: bool) -> None:
    """boom_graph run --record, stopped mid-run: exit 128+signal, the bag closed and readable,
    every message the recorder counted in it (nothing received is lost)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rosbags.rosbag2 import Reader

    domain = next(_signal_domains)
    bag = tmp_path / "run"
    cmd = [sys.executable, "-m", "boom_bringup.ros_graph", "run", "--scenario", str(TC1),
           "--duration-s", "60", "--record", str(bag), "--domain-id", str(domain),
           *(["--processes"] if processes else [])]
    proc = start(cmd, tmp_path, tmp_path)
    status: dict[str, str] = {}

    def on_status(msg: DiagnosticArray) -> None:
        status.update({kv.key: kv.value for kv in msg.status[0].values})

    def ready(probe: Any) -> Callable[[], bool]:
        probe.create_subscription(DiagnosticArray, "/recorder/status", on_status, 10)
        return lambda: int(status.get("received", "0")) >= 2000

    _, err = stop_when_ready(proc, tmp_path, domain, ready, sig, max_spins=6000)  # <= 10 min
    assert proc.returncode == 128 + sig, err
    assert f"boom_graph: interrupted ({signal.Signals(sig).name})" in err
    assert (bag / "metadata.yaml").is_file(), err
    m = re.search(r"recorder: \S+: (\d+) messages on (\d+) topics", err)
    assert m, err
    reader = Reader(bag)
    reader.open()
    try:
        read = sum(1 for _ in reader.messages())
        counted = sum(c.msgcount for c in reader.connections)
    finally:
        reader.close()
    assert read == counted == int(m.group(1)) >= 2000


def test_the_plant_publishes_the_offline_imu_readings() -> None:
    """The chassis IMU as an IMU driver publishes it: sensor_msgs/Imu on /boom/chassis/imu at
    100 Hz, the readings of boom_plant_sim.imu_model.scenario_imu."""
    g = Graph(CONFIG, {"controller": {"controller": "arc"},
                       "plant_sim": {"scenario": str(TC1), "duration_s": 1.0}},
              domain_id=next(_domains))
    got: list[Any] = []
    try:
        g.plant.create_subscription(Imu, "/boom/chassis/imu", got.append,
                                    QoSProfile(depth=1000,
                                               reliability=QoSReliabilityPolicy.RELIABLE))
        g.spin_until(lambda: g.plant.rig.k >= 1000 and len(got) >= 50)
    finally:
        g.close()
    want = scenario_imu(load_scenario(TC1), duration_s=1.0)
    assert len(got) >= 50
    # the graph's start-up publishes period 0 before this subscription exists: from the
    # first reading seen, every one in order
    first = round((got[0].header.stamp.sec + got[0].header.stamp.nanosec * 1e-9) / 0.0005)
    i0 = int(np.searchsorted(want.step, first))
    assert i0 <= 2, first
    for i, msg in enumerate(got[:45], start=i0):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        assert abs(stamp - want.step[i] * 0.0005) < 1e-9
        assert msg.header.frame_id == "chassis_imu"
        assert msg.orientation_covariance[0] == -1.0
        gyro = [msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z]
        acc = [msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z]
        assert np.array_equal(gyro, want.gyro_rad_s[i])
        assert np.array_equal(acc, want.accel_m_s2[i])
        assert msg.angular_velocity_covariance[0] == ImuConfig().gyro_sigma_rad_s ** 2
