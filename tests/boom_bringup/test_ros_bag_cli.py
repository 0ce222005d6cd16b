"""boom-bag and boom_graph --record: a recorded lockstep run, its info, the type check and the
replay test from the command line, and the exit statuses for bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin

from boom_bringup import ros_graph
from boom_bringup.ros_bag_cli import main
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[2]
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
_domains = domain_ids(82, 4)


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """boom_graph run --record: 0.25 s of test condition 1 with PI, four topics recorded."""
    out = tmp_path_factory.mktemp("graph") / "pi_run"
    rc = ros_graph.main(["run", "--scenario", str(TC1), "--controller", "pi", "--duration-s",
                         "0.25", "--domain-id", str(next(_domains)), "--record", str(out),
                         "--record-topics", "/boom/cylinder/setpoint /boom/cylinder/state "
                         "/boom/valve/command /boom/roll"])
    assert rc == 0
    return out


def test_info_lists_topics_counts_and_parameters(bag: Path,
                                                 capfd: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(bag)]) == 0
    out = capfd.readouterr().out
    assert "storage:    mcap, metadata version 9" in out
    assert "/boom/valve/command" in out and "boom_msgs/msg/ValveCommand" in out
    assert "/sim/truth" not in out  # only the chosen topics
    assert "parameters: " in out and "controller (" in out
    assert ("lost:       0 while recording (per topic the larger of: reported by DDS 0, gaps in "
            "the publication sequence numbers 0)") in out
    assert "refused" not in out


def test_check_accepts_own_bag_and_refuses_a_foreign_one(
        bag: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(bag)]) == 0
    foreign = tmp_path / "foreign"
    with Writer(foreign, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection("/boom/cylinder/state", "other_msgs/msg/State", msgdef="float64 x\n",
                         rihs01="RIHS01_" + "0" * 64)
    capfd.readouterr()
    assert main(["check", str(foreign)]) == 1
    err = capfd.readouterr().err
    assert ("topic /boom/cylinder/state has type other_msgs/msg/State in the bag, but this "
            "stack uses boom_msgs/msg/CylinderState") in err
    assert main(["replay-test", str(foreign), "--out", str(tmp_path / "r")]) == 2
    assert "other_msgs/msg/State" in capfd.readouterr().err
    assert main(["info", str(tmp_path / "nothing")]) == 2


def test_replay_test_cli_bit_for_bit_then_other_controller(
        bag: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    dom = str(next(_domains))
    assert main(["replay-test", str(bag), "--out", str(tmp_path / "same"),
                 "--domain-id", dom]) == 0
    report = json.loads((tmp_path / "same" / "report.json").read_text())
    assert report["bit_for_bit"] and report["periods"] == 500
    assert main(["replay-test", str(bag), "--out", str(tmp_path / "arc"), "--controller", "arc",
                 "--set", "arc.k1=60", "--domain-id", dom]) == 0
    report = json.loads((tmp_path / "arc" / "report.json").read_text())
    assert not report["bit_for_bit"] and report["max_abs_diff_v"] > 0.0
    assert "set controller/arc.k1" in (tmp_path / "arc" / "report.md").read_text()
    capfd.readouterr()
    assert main(["replay-test", str(bag), "--out", str(tmp_path / "x"), "--set", "k1"]) == 2
    assert "expected [node/]name=value" in capfd.readouterr().err
    assert main(["replay-test", str(bag), "--out", str(tmp_path / "x"),
                 "--set", "setpoint/model.c0=1"]) == 2
    assert "not in chain 'setpoint'" in capfd.readouterr().err


def test_record_with_an_unwritable_bag_exits_2_naming_the_parameter(tmp_path: Path) -> None:
    env = dict(os.environ, ROS_DOMAIN_ID="0", ROS_AUTOMATIC_DISCOVERY_RANGE="OFF")
    proc = subprocess.run([sys.executable, "-m", "boom_bringup.ros_bag_cli", "record",
                           "/sys/boom_test_bag"], capture_output=True, text=True, timeout=120,
                          env=env, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "recorder: invalid parameters: bag = '/sys/boom_test_bag'" in proc.stderr
    assert "not writable" in proc.stderr


def test_offered_qos_in_the_bag_is_the_graphs_publisher_qos(bag: Path) -> None:
    import yaml

    from boom_ros_toolkit.ros_qos import PUBLISH_DEPTH
    from boom_tools.bag_io import PUBLISH_DEPTH as BAG_DEPTH

    assert BAG_DEPTH == PUBLISH_DEPTH
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    for t in meta["topics_with_message_count"]:
        (qos,) = t["topic_metadata"]["offered_qos_profiles"]
        assert (qos["history"], qos["depth"], qos["reliability"], qos["durability"]) == (
            "keep_last", PUBLISH_DEPTH, "reliable", "volatile"), t



def _one_error_line(err: str) -> str:
    (line,) = err.strip().splitlines()
    assert line.startswith("boom-bag: error: "), line
    return line


def test_an_unknown_set_name_is_refused_with_the_nearest_one(
        bag: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    assert main(["replay-test", str(bag), "--out", str(out), "--set", "arc.k1x=60"]) == 2
    line = _one_error_line(capfd.readouterr().err)
    assert line.startswith("boom-bag: error: --set controller/arc.k1x: controller has no "
                           "parameter 'arc.k1x'; did you mean arc.k1? (its parameters: "), line
    assert main(["replay-test", str(bag), "--out", str(out), "--from", "roll",
                 "--set", "setpoint/filter_time_constant=0.02"]) == 2
    assert "did you mean setpoint/filter_time_constant_s?" in _one_error_line(
        capfd.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize(("args", "words"), [
    (["replay-test", "{bag}", "--out", "{tmp}/r", "--domain-id", "500"],
     "--domain-id 500: allowed 0 to 232"),
    (["replay-test", "{bag}", "--out", "{tmp}/afile"],
     "--out '{tmp}/afile': exists and is not a folder"),
    (["info", "{tmp}/broken"], "{tmp}/broken: cannot open the bag: Could not load YAML"),
    (["info", "{tmp}/keyless"], "{tmp}/keyless: cannot open the bag: A metadata key is missing"),
    (["check", "{tmp}/broken"], "{tmp}/broken: cannot open the bag: Could not load YAML"),
])
def test_bad_input_exits_2_with_one_line(
        bag: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str], args: list[str],
        words: str) -> None:
    (tmp_path / "afile").write_text("not a folder\n")
    for name, text in (("broken", "a: [\n"), ("keyless", "a: 1\n")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metadata.yaml").write_text(text)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main([a.format(bag=bag, tmp=tmp_path) for a in args]) == 2
    assert words.format(tmp=tmp_path) in _one_error_line(capfd.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_help_states_the_exit_statuses(capfd: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capfd.readouterr().out
    assert "exit status:" in text and "  1    the run failed" in text
    assert "  2    bad input" in text


@pytest.mark.parametrize("command", ["info", "check"])
def test_a_closed_output_pipe_ends_quietly(bag: Path, command: str) -> None:
    """boom-bag info BAG | head -1: no BrokenPipeError traceback, the status of SIGPIPE."""
    read, write = os.pipe()
    os.close(read)
    try:
        proc = subprocess.run([sys.executable, "-m", "boom_bringup.ros_bag_cli", command,
                               str(bag)], stdout=write, stderr=subprocess.PIPE, text=True,
                              timeout=120, check=False)
    finally:
        os.close(write)
    assert (proc.returncode, proc.stderr) == (141, "")
