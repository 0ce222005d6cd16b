"""Tests of the boom-sim command line (boom_sim.cli.main), run in-process."""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import pytest

from boom_sim.cli import main

SHORT_SCENARIO = """\
name: cli_short
description: shortened paper test 1 for the CLI tests
duration_s: 4.0
control_period_s: 0.0005
seed: 3
platform:
  roll:
    kind: sine
    amplitude_deg: 3.0
    frequency_hz: 0.5
metrics:
  window_s: 2.0
"""

METRICS_KEYS = {
    "Me_deg", "mu_deg", "sigma_deg", "window_s", "max_cylinder_travel_m", "max_abs_valve_V",
    "max_load_N", "theta_hat_final", "realtime_factor",
}


@pytest.fixture
def scenario_file(tmp_path: Path) -> Path:
    path = tmp_path / "cli_short.yaml"
    path.write_text(SHORT_SCENARIO)
    return path


def _assert_nothing_written(out: Path) -> None:
    assert not out.exists() or not any(out.iterdir()), f"files left in {out}"
    leftovers = [p.name for p in out.parent.iterdir() if ".partial-" in p.name]
    assert not leftovers, f"staging folders left behind: {leftovers}"


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, f"expected one error line, got {lines}"
    assert lines[0].startswith("boom-sim: error:")
    return lines[0]


# ------------------------------------------------------------------ run


def test_run_writes_metrics_and_trace(
    tmp_path: Path, scenario_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    rc = main(["run", "--scenario", str(scenario_file), "--controller", "arc", "--out", str(out)])
    assert rc == 0
    assert sorted(p.name for p in out.iterdir()) == ["imu.csv", "metrics.json", "trace.csv"]
    metrics = json.loads((out / "metrics.json").read_text())
    missing = METRICS_KEYS - set(metrics)
    assert not missing, missing
    assert metrics["window_s"] == [2.0, 4.0]
    assert metrics["controller"] == "arc"
    assert metrics["scenario"] == "cli_short"
    assert metrics["seed"] == 3
    assert len(metrics["theta_hat_final"]) == 4
    assert metrics["theta_hat_within_bounds"] is True
    assert metrics["all_finite"] is True
    for key in ("Me_deg", "mu_deg", "sigma_deg", "max_cylinder_travel_m", "max_abs_valve_V",
                "max_load_N", "realtime_factor"):
        assert isinstance(metrics[key], float) and math.isfinite(metrics[key]) and metrics[key] >= 0
    assert metrics["max_abs_valve_V"] <= 10.0
    assert metrics["max_cylinder_travel_m"] <= 0.1

    with (out / "trace.csv").open() as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[0] == "t_s"
    assert header[:10] == [
        "t_s", "roll_to_target_rad", "roll_measured_rad", "stroke_m", "setpoint_m", "valve_v",
        "load_pressure_pa", "cylinder_force_n", "platform_roll_rad", "target_roll_rad",
    ]
    assert len(header) == 14  # + the four ARC estimates
    # every 4th of 8000 samples (the default --trace-every 4)
    assert len(rows) - 1 == 2000
    assert all(len(r) == len(header) for r in rows[1:])
    assert float(rows[2][0]) == pytest.approx(4 * 0.0005)
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]
    assert "| arc |" in capsys.readouterr().out


def test_run_pi_trace_has_no_theta_columns(tmp_path: Path, scenario_file: Path) -> None:
    out = tmp_path / "pi"
    rc = main(["run", "--scenario", str(scenario_file), "--controller", "pi", "--out", str(out),
               "--trace-every", "40", "--duration-s", "2.0"])
    assert rc == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["theta_hat_final"] is None
    header = (out / "trace.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t_s" and len(header) == 10


# ------------------------------------------------------------------ bad scenarios


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("seed: 3\n", "seed: 3\nbogus_key: 1\n", "bogus_key"),
        ("duration_s: 4.0", "duration_s: .nan", "duration_s"),
        ("frequency_hz: 0.5", "frequency_hz: .nan", "platform.roll.frequency_hz"),
        ("frequency_hz: 0.5", "frequency_hz: 500.0", "platform.roll.frequency_hz"),
        ("control_period_s: 0.0005", "control_period_s: 0.5", "control_period_s"),
        ("window_s: 2.0", "window_s: 9.0", "metrics.window_s"),
        ("    kind: sine\n", "    kind: sine\n    phase: 1\n", "platform.roll"),
    ],
)
def test_bad_scenario_returns_2_with_one_line_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, key: str
) -> None:
    assert old in SHORT_SCENARIO
    path = tmp_path / "bad.yaml"
    path.write_text(SHORT_SCENARIO.replace(old, new, 1))
    out = tmp_path / "out"
    rc = main(["run", "--scenario", str(path), "--controller", "arc", "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    line = _one_error_line(err)
    assert key in line, line
    _assert_nothing_written(out)


def test_bad_scenario_keeps_an_existing_out_dir_untouched(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    path = tmp_path / "bad.yaml"
    path.write_text(SHORT_SCENARIO.replace("seed: 3\n", "seed: 3\nbogus_key: 1\n"))
    assert main(["run", "--scenario", str(path), "--controller", "pi", "--out", str(out)]) == 2
    _one_error_line(capsys.readouterr().err)
    assert list(out.iterdir()) == []
    _assert_nothing_written(out)


def test_missing_scenario_file_returns_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    rc = main(["run", "--scenario", str(tmp_path / "nope.yaml"), "--controller", "arc",
               "--out", str(out)])
    assert rc == 2
    assert "nope.yaml" in _one_error_line(capsys.readouterr().err)
    _assert_nothing_written(out)


# ------------------------------------------------------------------ sweep


def test_sweep_writes_one_row_per_run(
    tmp_path: Path, scenario_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sweep"
    rc = main(["sweep", "--scenario", str(scenario_file), "--controller", "pi", "--n", "4",
               "--vary", "bulk_modulus_scale=0.8:1.2", "--out", str(out)])
    assert rc == 0
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
    assert list(rows[0])[:3] == ["seed", "bulk_modulus_scale", "Me_deg"]
    for row in rows:
        assert 0.8 <= float(row["bulk_modulus_scale"]) <= 1.2
        assert math.isfinite(float(row["Me_deg"]))
    assert [int(r["seed"]) for r in rows] == [3, 4, 5, 6]
    assert len(json.loads((out / "sweep.json").read_text())) == 4
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]
    assert "4 runs of cli_short" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("vary", "needle"),
    [
        ("nonsense_scale=0.8:1.2", "nonsense_scale"),
        ("bulk_modulus_scale=1.2", "NAME=LO:HI"),
        ("bulk_modulus_scale", "NAME=LO:HI"),
        ("bulk_modulus_scale=a:b", "NAME=LO:HI"),
        ("bulk_modulus_scale=1.2:0.8", "LO <= HI"),
        ("bulk_modulus_scale=0.1:1.0", "0.2 <= LO"),
        ("bulk_modulus_scale=nan:1.0", "finite"),
        ("bulk_modulus_scale=1.0:inf", "finite"),
    ],
)
def test_sweep_bad_vary_returns_2(
    tmp_path: Path, scenario_file: Path, capsys: pytest.CaptureFixture[str], vary: str, needle: str
) -> None:
    out = tmp_path / "sweep"
    rc = main(["sweep", "--scenario", str(scenario_file), "--controller", "pi", "--n", "4",
               "--vary", vary, "--out", str(out)])
    assert rc == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "--vary" in line and needle in line, line
    _assert_nothing_written(out)


@pytest.mark.parametrize("n", ["0", "-3", "100001"])
def test_sweep_bad_n_returns_2(
    tmp_path: Path, scenario_file: Path, capsys: pytest.CaptureFixture[str], n: str
) -> None:
    out = tmp_path / "sweep"
    rc = main(["sweep", "--scenario", str(scenario_file), "--controller", "pi", "--n", n,
               "--out", str(out)])
    assert rc == 2
    assert "--n" in _one_error_line(capsys.readouterr().err)
    _assert_nothing_written(out)


# ------------------------------------------------------------------ tables, exit statuses


def _cells(line: str) -> list[str]:
    """The cells of a Markdown table row: split at the pipes that are not escaped."""
    import re

    return re.split(r"(?<!\\)\|", line.strip())[1:-1]


def test_table_escapes_the_pipes_of_its_headers(
    tmp_path: Path, scenario_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["run", "--scenario", str(scenario_file), "--controller", "pi", "--out",
               str(tmp_path / "o"), "--duration-s", "2.0", "--trace-every", "40"])
    assert rc == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("|")]
    assert "| max \\|u\\| (V) |" in lines[0]
    assert len(lines) == 3 and {len(_cells(ln)) for ln in lines} == {9}


def test_a_short_duration_warns_which_window_the_indices_cover(
    tmp_path: Path, scenario_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The README's kind of sweep: a run shorter than the scenario's window says so."""
    rc = main(["sweep", "--scenario", str(scenario_file), "--controller", "pi", "--n", "2",
               "--duration-s", "1.0", "--out", str(tmp_path / "s")])
    assert rc == 0
    assert capsys.readouterr().err.strip() == (
        "boom-sim: warning: --duration-s 1 is shorter than the scenario's metrics window "
        "(2 s, t = 2 to 4 s): the indices are over t = 0 to 1 s (the default window rule, "
        "docs/SCENARIOS.md), not comparable with the scenario's")
    assert json.loads((tmp_path / "s" / "sweep.json").read_text())[0]["window_s"] == [0.0, 1.0]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["identify", "--seed", "-1", "--out", "o"], "--seed -1: allowed an integer >= 0"),
        (["sweep", "--controller", "pi", "--n", "2", "--sweep-seed", "-2", "--out", "o"],
         "--sweep-seed -2: allowed an integer >= 0"),
        (["run", "--controller", "pi", "--out", "afile"],
         "--out 'afile': exists and is not a folder"),
        (["run", "--controller", "pi", "--out", "afile/o"], "--out 'afile/o': cannot write there"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(
    tmp_path: Path, scenario_file: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str], args: list[str], words: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder\n")
    if args[0] != "identify":
        args = [args[0], "--scenario", str(scenario_file), *args[1:]]
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(args) == 2
    assert words in _one_error_line(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_run_that_fails_writing_exits_1_with_one_line(
    tmp_path: Path, scenario_file: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import errno

    import boom_sim.cli

    def full(path: Path, obj: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(boom_sim.cli, "_dump", full)
    out = tmp_path / "out"
    rc = main(["run", "--scenario", str(scenario_file), "--controller", "pi", "--out", str(out),
               "--duration-s", "2.0"])
    assert rc == 1
    assert "No space left on device" in _one_error_line(capsys.readouterr().err)
    _assert_nothing_written(out)


def test_help_states_the_exit_statuses(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "exit status:" in text and "  2    bad input" in text and "  1    the run failed" in text


def test_a_closed_output_pipe_ends_quietly(tmp_path: Path, scenario_file: Path) -> None:
    """boom-sim ... | head -1: no BrokenPipeError traceback, the status of SIGPIPE."""
    import os
    import subprocess
    import sys

    args = ["run", "--scenario", str(scenario_file), "--controller", "passive", "--duration-s",
            "2.0", "--trace-every", "40", "--out", str(tmp_path / "r")]
    read, write = os.pipe()
    os.close(read)
    try:
        proc = subprocess.run([sys.executable, "-m", "boom_sim.cli", *args], stdout=write,
                              stderr=subprocess.PIPE, text=True, timeout=300, check=False)
    finally:
        os.close(write)
    assert (proc.returncode, proc.stderr) == (141, "")
    assert json.loads((tmp_path / "r" / "metrics.json").read_text())["controller"] == "passive"


# ------------------------------------------------------------ inputs and outputs, checked first


@pytest.fixture
def no_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if a simulation starts: the refusals below come before the run."""
    import boom_sim.cli

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("the simulation started")

    monkeypatch.setattr(boom_sim.cli, "simulate", never)


@pytest.mark.usefixtures("no_run")
@pytest.mark.parametrize("command", ["run", "compare"])
def test_a_non_empty_out_is_refused_before_the_run_and_kept(
    tmp_path: Path, scenario_file: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    out = tmp_path / "out"
    (out / "arc").mkdir(parents=True)
    (out / "arc" / "notes.txt").write_text("the user's\n")
    args = [command, "--scenario", str(scenario_file), "--out", str(out)]
    assert main(args + (["--controller", "arc"] if command == "run" else [])) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert f"--out {str(out)!r}: the folder is not empty" in line and "--force" in line, line
    assert [p.name for p in out.rglob("*")] == ["arc", "notes.txt"]
    assert (out / "arc" / "notes.txt").read_text() == "the user's\n"


def test_force_replaces_only_the_files_boom_sim_writes(
    tmp_path: Path, scenario_file: Path
) -> None:
    """The issue's case: compare --out DIR deleted a file the user had in DIR/arc."""
    out = tmp_path / "out"
    (out / "arc").mkdir(parents=True)
    (out / "arc" / "notes.txt").write_text("the user's\n")
    (out / "arc" / "metrics.json").write_text("{}\n")
    (out / "README").write_text("the user's too\n")
    args = ["compare", "--scenario", str(scenario_file), "--duration-s", "2.0",
            "--trace-every", "40", "--out", str(out), "--force"]
    assert main(args) == 0
    assert (out / "arc" / "notes.txt").read_text() == "the user's\n"
    assert (out / "README").read_text() == "the user's too\n"
    assert json.loads((out / "arc" / "metrics.json").read_text())["controller"] == "arc"
    assert sorted(p.name for p in out.iterdir()) == [
        "README", "arc", "compare.json", "compare.md", "passive", "pi"]
    assert sorted(p.name for p in (out / "arc").iterdir()) == [
        "metrics.json", "notes.txt", "trace.csv"]
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


@pytest.mark.usefixtures("no_run")
@pytest.mark.parametrize(
    ("out", "words"),
    [
        ("afile", "--out 'afile': exists and is not a folder"),
        ("afile/o", "--out 'afile/o': cannot write there"),
        pytest.param("/proc/boom-out", "--out '/proc/boom-out': cannot write there (/proc:",
                     marks=pytest.mark.skipif(not sys.platform.startswith("linux"),
                                              reason="no one can create a file in Linux's /proc")),
    ],
)
def test_an_unusable_out_is_refused_in_one_line_before_the_run(
    tmp_path: Path, scenario_file: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str], out: str, words: str,
) -> None:
    """Root ignores permission bits: a path under a file and /proc stop every user."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder\n")
    args = ["compare", "--scenario", str(scenario_file), "--out", out, "--force"]
    assert main(args) == 2
    assert words in _one_error_line(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "cli_short.yaml"]


@pytest.mark.usefixtures("no_run")
@pytest.mark.parametrize(
    ("scenario", "words"),
    [
        ("/dev/zero", "/dev/zero: cannot read the scenario file: it is a character device"),
        ("csv_device.yaml", "platform.heave.path: /dev/urandom: cannot read the CSV file: it is"
                            " a character device"),
        ("deep.yaml", "deep.yaml line 1, column 3"),
        ("deep.yaml", "nesting depth exceeds 32"),
        ("passwd.yaml", "passwd.yaml: top level is a single value, not shown"),
        ("csv_passwd.yaml", "passwd.csv line 1: missing header"),
    ],
)
def test_a_bad_input_file_is_refused_in_one_line_without_its_content(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], scenario: str, words: str
) -> None:
    passwd = "root:x:0:0:MARKER-7f3a:/root:/bin/bash\nbin:x:1:1:MARKER-7f3a:/bin:/sbin/nologin\n"
    (tmp_path / "passwd.yaml").write_text(passwd)
    (tmp_path / "passwd.csv").write_text(passwd)
    heave = "duration_s: 4.0\nplatform:\n  heave: {{kind: csv, path: {}}}\n"
    (tmp_path / "csv_device.yaml").write_text(heave.format("/dev/urandom"))
    (tmp_path / "csv_passwd.yaml").write_text(heave.format("passwd.csv"))
    (tmp_path / "deep.yaml").write_text("a: " + "[" * 100_000 + "]" * 100_000 + "\n")
    path = scenario if scenario.startswith("/") else str(tmp_path / scenario)
    out = tmp_path / "out"
    assert main(["run", "--scenario", path, "--controller", "pi", "--out", str(out)]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert words in line and "MARKER-7f3a" not in line, line
    _assert_nothing_written(out)


@pytest.mark.usefixtures("no_run")
@pytest.mark.parametrize(("command", "values"), [("run", 100), ("compare", 124)])
def test_a_long_fine_step_run_is_refused_with_its_estimate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, values: int
) -> None:
    from boom_sim.cli import MAX_RUN_BYTES

    path = tmp_path / "long.yaml"
    path.write_text(SHORT_SCENARIO.replace("duration_s: 4.0", "duration_s: 3600.0")
                    .replace("control_period_s: 0.0005", "control_period_s: 0.0001"))
    out = tmp_path / "out"
    args = [command, "--scenario", str(path), "--out", str(out)]
    assert main(args + (["--controller", "arc"] if command == "run" else [])) == 2
    line = _one_error_line(capsys.readouterr().err)
    need = 36_000_000 * values * 8
    assert (f"scenario {path}: 36000000 control periods (3600 s at 0.0001 s) x {values} values"
            f" x 8 bytes = {need} bytes") in line, line
    assert f"exceeds the limit of {MAX_RUN_BYTES} bytes (8 GiB)" in line, line
    _assert_nothing_written(out)


def test_the_memory_estimate_covers_what_a_run_holds() -> None:
    """The values a period (_RUN_VALUES) bound what simulate allocates per period (tracemalloc).

    The fixed cost (imports, caches) is taken out by differencing two run lengths.
    """
    import tracemalloc

    from boom_plant_sim.scenario import load_scenario
    from boom_sim.cli import _RUN_VALUES
    from boom_sim.simulate import simulate

    tc1 = Path(__file__).resolve().parents[2] / "scenarios" / "paper_tc1.yaml"
    for controller in ("arc", "pi"):
        peaks = []
        for duration in (0.05, 0.5, 1.0):  # the first run loads what later runs reuse
            scenario = load_scenario(tc1, {"duration_s": duration, "metrics": None})
            tracemalloc.start()
            try:
                simulate(scenario, controller)
                peaks.append(tracemalloc.get_traced_memory()[1])
            finally:
                tracemalloc.stop()
        per_period = (peaks[2] - peaks[1]) / 1000  # 0.5 s more at 0.5 ms
        assert 0.7 * 8 * _RUN_VALUES[controller] < per_period <= 8 * _RUN_VALUES[controller], (
            controller, per_period)


def test_montecarlo_runs_every_controller_on_the_same_drawn_plants(
    tmp_path: Path, scenario_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mc"
    rc = main(["montecarlo", "--scenario", str(scenario_file), "--rig", "paper_rig", "--n", "3",
               "--controllers", "pi,arc", "--duration-s", "1.0", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    data = json.loads((out / "montecarlo.json").read_text())
    runs = data["runs"]
    assert set(runs) == {"pi", "arc"} and len(runs["pi"]) == 3
    # paired: the same plants (rig draws) and noise seeds for both controllers
    assert [r["rig"] for r in runs["pi"]] == [r["rig"] for r in runs["arc"]]
    assert len({r["rig"]["flow_gain_scale"] for r in runs["pi"]}) == 3
    assert data["summary"]["rig"] == "paper_rig"
    with (out / "montecarlo.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and "bending_frequency_hz" in rows[0] and "lost_why" in rows[0]
    assert (out / "report.png").stat().st_size > 10_000
    assert "report.png" in (out / "report.html").read_text()
    printed = capsys.readouterr().out
    assert "pi: 3 plants of cli_short on paper_rig" in printed and "arc/pi" in printed


@pytest.mark.parametrize(("flags", "needle"), [
    (["--controllers", "pi,lqr"], "--controllers 'pi,lqr'"),
    (["--controllers", "pi,pi"], "distinct"),
    (["--n", "0"], "--n 0: allowed 1 to 100000"),
])
def test_montecarlo_bad_flags_return_2(tmp_path: Path, scenario_file: Path,
                                       capsys: pytest.CaptureFixture[str], flags: list[str],
                                       needle: str) -> None:
    out = tmp_path / "mc"
    argv = ["montecarlo", "--scenario", str(scenario_file), "--n", "2", "--out", str(out),
            *flags]
    assert main(argv) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert needle in line, line
    _assert_nothing_written(out)
