"""Tests of the boom-sim command line (boom_sim.cli.main), run in-process."""

from __future__ import annotations

import csv
import json
import math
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
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "trace.csv"]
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
