"""boom-report: a simulator run through a bag gives the simulator's indices; the report has
every file, a self-contained HTML page, and bad input exits 2 with one line: a bag with a wrong
type on a topic the report reads is refused, a foreign topic it does not read is ignored."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from boom_plant_sim.scenario import load_scenario
from boom_sim.simulate import run_metrics, simulate
from boom_tools.report import index_rows
from boom_tools.report_cli import main
from boom_tools.traces import STATUS_EVERY, TraceError, from_bag, from_simulation, write_bag
from foreign_bags import OLD_VALVE, UNKNOWN_TOPIC, foreign_bag

ROOT = Path(__file__).resolve().parents[2]
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
DEG = 180.0 / math.pi


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, dict[str, Any]]]:
    """ARC and passive, 3 s of test 1, each as a bag, with boom-sim's metrics of the run."""
    scenario = load_scenario(TC1, {"duration_s": 3.0, "metrics": None})
    out = {}
    for c in ("arc", "passive"):
        result = simulate(scenario, c)
        bag = tmp_path_factory.mktemp("bags") / f"{c}_bag"
        write_bag(bag, from_simulation(result, scenario, c))
        out[c] = (bag, run_metrics(result, scenario))
    return out


def test_bag_gives_the_simulators_indices(runs: dict[str, tuple[Path, dict[str, Any]]]) -> None:
    for c, (bag, metrics) in runs.items():
        trace = from_bag(bag)
        assert trace.controller == c
        w = (float(metrics["window_s"][0]), float(metrics["window_s"][1]))
        ix = trace.roll_indices(w).scaled(DEG)
        assert (ix.max_abs, ix.mean_abs, ix.std_abs) == pytest.approx(
            (metrics["Me_deg"], metrics["mu_deg"], metrics["sigma_deg"]), rel=1e-12)
        assert trace["roll_to_target_rad"].t_s.size == 6000
        if c == "arc":
            assert trace["theta_hat"].values.shape == (6000 // STATUS_EVERY, 4)
        (row,) = index_rows([trace], f"{w[0]}:{w[1]}")
        assert row.max_tracking_error_m == pytest.approx(metrics["max_tracking_error_m"])


def test_report_from_bags_writes_every_file(
    runs: dict[str, tuple[Path, dict[str, Any]]], tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "rep"
    bags = [str(runs[c][0]) for c in ("arc", "passive")]
    assert main(["report", *bags, "--window-s", "1", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"report.png", "roll_to_target.png", "passive_roll.png", "theta_hat.png",
                     "tracking_error.png", "report.html", "indices.json", "indices.csv"}
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = json.loads((out / "indices.json").read_text())
    assert [r["controller"] for r in rows] == ["arc", "passive"]
    assert all(r["window_s"] == pytest.approx([2.0, 3.0]) for r in rows)
    direct = index_rows([from_bag(b) for b in bags], 1.0)
    assert [r["Me_deg"] for r in rows] == [d.Me_deg for d in direct]
    assert len((out / "indices.csv").read_text().splitlines()) == 3
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 5
    assert "http" not in page.replace("http-equiv", "") and "<link" not in page
    assert "| arc | arc | 2–3 |" in capsys.readouterr().out


def test_report_from_a_scenario_matches_boom_sim(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    assert main(["report", "--scenario", str(TC1), "--controllers", "pi", "--duration-s", "2",
                 "--out", str(out)]) == 0
    scenario = load_scenario(TC1, {"duration_s": 2.0, "metrics": None})
    m = run_metrics(simulate(scenario, "pi"), scenario)
    (row,) = json.loads((out / "indices.json").read_text())
    assert row["window_s"] == m["window_s"]
    assert (row["Me_deg"], row["mu_deg"], row["sigma_deg"]) == pytest.approx(
        (m["Me_deg"], m["mu_deg"], m["sigma_deg"]), rel=1e-12)
    # no passive run, no Fig. 11 and no θ̂ figure; the page says so
    assert not (out / "passive_roll.png").exists() and not (out / "theta_hat.png").exists()
    assert "Not drawn (no run with the data): passive_roll, theta_hat." in (
        out / "report.html").read_text()


def test_sim_bag_command_writes_a_bag_once(tmp_path: Path) -> None:
    bag = tmp_path / "b"
    args = ["sim-bag", "--scenario", str(TC1), "--controller", "passive", "--duration-s", "0.5",
            "--every", "2", "--out", str(bag)]
    assert main(args) == 0
    trace = from_bag(bag)
    assert trace["roll_to_target_rad"].t_s.size == 500
    assert np.all(np.diff(trace["roll_to_target_rad"].t_s) == pytest.approx(0.001))
    assert main(args) == 2


@pytest.mark.parametrize(("args", "words"), [
    (["report", "--out", "X"], "give one or more bags, or --scenario FILE"),
    (["report", "NOPE", "--out", "X"], "NOPE: not a readable rosbag2 bag"),
    (["report", "--scenario", str(TC1), "--controllers", "arc,lqr", "--out", "X"],
     "--controllers 'arc,lqr': allowed a comma-separated list of arc, pi, passive"),
    (["report", "--scenario", str(TC1), "--controllers", "arc", "--duration-s", "0.5",
      "--window-s", "abc", "--out", "X"], "window 'abc': expected W or T0:T1 in seconds"),
    (["report", "--scenario", str(TC1), "--controllers", "arc", "--duration-s", "0.5",
      "--window-s", "5:6", "--out", "X"], "no roll samples in the window 5-6 s"),
    (["to-rrd", "--out", "X.rrd"], "give a bag, or --scenario FILE --controller C"),
])
def test_bad_input_exits_2_with_one_line_and_no_output(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
    args: list[str], words: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("boom-report: error: ") and words in line
    assert [p.name for p in tmp_path.iterdir()] == []


@pytest.mark.parametrize("command", ["report", "to-rrd"])
@pytest.mark.parametrize(("topic", "msgtype", "msgdef", "words"), [
    ("/boom/roll", "std_msgs/msg/Float64", "float64 data\n",
     "topic /boom/roll has type std_msgs/msg/Float64 in the bag, but this stack uses "
     "boom_msgs/msg/RollEstimate on it"),
    ("/boom/valve/applied", "boom_msgs/msg/ValveCommand", OLD_VALVE,
     "topic /boom/valve/applied type boom_msgs/msg/ValveCommand: the bag's definition differs"),
])
def test_bag_with_a_wrong_type_on_a_read_topic_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
    command: str, topic: str, msgtype: str, msgdef: str, words: str,
) -> None:
    """A bag from another source: one error line naming the topic and the type, exit 2."""
    bag = foreign_bag(tmp_path / "foreign", topic, msgtype, msgdef, "RIHS01_" + "1" * 64)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    out = "X.rrd" if command == "to-rrd" else "X"
    assert main([command, str(bag), "--out", out]) == 2
    captured = capsys.readouterr()
    (line,) = captured.err.strip().splitlines()
    assert line.startswith(f"boom-report: error: {bag}: refused: {words}"), line
    assert "Traceback" not in captured.err and captured.out == ""
    assert list(work.iterdir()) == []


def test_bag_with_an_unrelated_foreign_topic_gives_the_report(
    runs: dict[str, tuple[Path, dict[str, Any]]], tmp_path: Path,
) -> None:
    """A topic the report does not read, of a type this stack does not know, is ignored."""
    base = runs["arc"][0]
    bag = foreign_bag(tmp_path / "extra", *UNKNOWN_TOPIC, base=base)
    out = tmp_path / "rep"
    assert main(["report", str(bag), "--window-s", "1", "--out", str(out)]) == 0
    (row,) = json.loads((out / "indices.json").read_text())
    (direct,) = index_rows([from_bag(base)], 1.0)
    assert (row["controller"], row["Me_deg"]) == ("arc", direct.Me_deg)
    assert main(["to-rrd", str(bag), "--out", str(tmp_path / "extra.rrd")]) == 0
    assert (tmp_path / "extra.rrd").stat().st_size > 0


def test_trace_without_roll_is_refused(tmp_path: Path) -> None:
    from boom_tools.traces import BoomTrace

    with pytest.raises(TraceError, match="no 'roll_to_target_rad' channel"):
        BoomTrace("x", "", "test").resolve_window(None)
