"""Tests of boom_sim.simulate / batch / metrics: determinism, batch = single, the paper."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from boom_arc_controller.controllers import ArcConfig
from boom_model.metrics import indices, window_mask
from boom_plant_sim.plant import PlantParams
from boom_plant_sim.scenario import Scenario, load_scenario
from boom_sim.batch import BatchMember, run_batch, stack_params
from boom_sim.simulate import RunResult, Trace, run_metrics, simulate

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
DEG = math.pi / 180.0

PAPER_ARC_ME_TC1_DEG = 0.176


def _tc1(**overrides: Any) -> Scenario:
    return load_scenario(SCENARIOS / "paper_tc1.yaml", overrides or None)


# ------------------------------------------------------------------ metrics


def test_indices_on_a_known_signal() -> None:
    e = np.array([1.0, -1.0, 3.0, -3.0])
    ix = indices(e)
    assert ix.max_abs == 3.0
    assert ix.mean_abs == 2.0
    assert ix.std_abs == pytest.approx(1.0)
    assert ix.scaled(2.0).max_abs == 6.0


@pytest.mark.parametrize("bad", [[], [0.0, math.nan], [math.inf]])
def test_indices_reject_empty_or_non_finite(bad: list[float]) -> None:
    with pytest.raises(ValueError):
        indices(np.array(bad))


def test_window_mask_is_half_open() -> None:
    t = np.arange(10, dtype=np.float64) * 0.5
    m = window_mask(t, 1.0, 3.0)
    assert t[m].tolist() == [1.0, 1.5, 2.0, 2.5]


# ------------------------------------------------------------------ (a) determinism


@pytest.fixture(scope="module")
def tc1_short() -> Scenario:
    return _tc1(duration_s=22.0)


def _assert_identical(a: RunResult, b: RunResult) -> None:
    for col in Trace.COLUMNS:
        assert np.array_equal(a.trace.data[col], b.trace.data[col]), col
    if a.trace.theta_hat is None:
        assert b.trace.theta_hat is None
    else:
        assert b.trace.theta_hat is not None
        assert np.array_equal(a.trace.theta_hat, b.trace.theta_hat)
    assert a.final_state == b.final_state


def test_same_scenario_and_seed_give_bit_identical_traces(tc1_short: Scenario) -> None:
    # 6 s: past the second block of noise samples (4096 periods each)
    first = simulate(tc1_short, "arc", duration_s=6.0)
    second = simulate(tc1_short, "arc", duration_s=6.0)
    assert len(first.trace.data["t_s"]) == round(6.0 / tc1_short.control_period_s)
    _assert_identical(first, second)
    # a freshly loaded copy of the scenario gives the same run too
    _assert_identical(first, simulate(_tc1(duration_s=22.0), "arc", duration_s=6.0))


def test_a_different_seed_gives_a_different_trace(tc1_short: Scenario) -> None:
    a = simulate(tc1_short, "arc", duration_s=4.0)
    b = simulate(tc1_short, "arc", duration_s=4.0, seed=tc1_short.seed + 1)
    c = simulate(_tc1(duration_s=22.0, seed=tc1_short.seed + 1), "arc", duration_s=4.0)
    assert not np.array_equal(a.trace.data["roll_measured_rad"], b.trace.data["roll_measured_rad"])
    assert not np.array_equal(a.trace.data["stroke_m"], b.trace.data["stroke_m"])
    # the seed argument and the scenario's seed are the same thing
    _assert_identical(b, c)
    # but the exogenous inputs do not depend on the seed
    for col in ("t_s", "platform_roll_rad", "target_roll_rad"):
        assert np.array_equal(a.trace.data[col], b.trace.data[col])


# ------------------------------------------------------------------ (b) batch = single run


BATCH_KEYS = ("Me_deg", "mu_deg", "sigma_deg", "max_load_N", "max_cylinder_travel_m")


@pytest.fixture(scope="module")
def batch_scenario() -> Scenario:
    return _tc1(duration_s=4.0, metrics={"window_s": 2.0})


@pytest.fixture(scope="module")
def members(batch_scenario: Scenario) -> list[BatchMember]:
    base = dict(batch_scenario.plant_scales)
    return [
        BatchMember(base, 1),
        BatchMember({**base, "bulk_modulus_scale": 0.9, "flow_gain_scale": 1.1}, 7),
        BatchMember({**base, "leakage_scale": 3.0, "suspension_damping_scale": 0.8,
                     "moving_mass_scale": 1.2}, 42),
    ]


@pytest.mark.parametrize("controller", ["pi", "arc"])
def test_batch_members_equal_single_runs(
    batch_scenario: Scenario, members: list[BatchMember], controller: str
) -> None:
    rows = run_batch(batch_scenario, controller, members)
    assert len(rows) == len(members)
    singles = []
    for member, row in zip(members, rows, strict=True):
        result = simulate(
            batch_scenario, controller, params=PlantParams.from_scales(member.plant_scales),
            seed=member.seed,
        )
        single = run_metrics(result, batch_scenario)
        singles.append(single)
        for key in BATCH_KEYS:
            assert row[key] == pytest.approx(single[key], rel=1e-9), (member.seed, key)
        assert row["window_s"] == single["window_s"]
        assert row["all_finite"] and single["all_finite"]
        assert row["seed"] == member.seed
        if controller == "arc":
            assert row["theta_hat_final"] == pytest.approx(single["theta_hat_final"], rel=1e-9)
        else:
            assert row["theta_hat_final"] is None
    # the members really differ (the batch did not run one plant three times)
    assert len({round(s["Me_deg"], 12) for s in singles}) == len(members)


def test_stack_params_shapes() -> None:
    p = stack_params([PlantParams(), PlantParams.from_scales({"leakage_scale": 2.0})])
    assert p.leakage_m3_s_pa.shape == (2,)
    assert p.leakage_m3_s_pa[1] == pytest.approx(2.0 * p.leakage_m3_s_pa[0])


def test_batch_needs_a_member(batch_scenario: Scenario) -> None:
    with pytest.raises(ValueError, match="at least one member"):
        run_batch(batch_scenario, "pi", [])


# ------------------------------------------------------------------ (c) the paper's tests


@pytest.fixture(scope="module")
def paper_runs() -> dict[tuple[str, str], tuple[Scenario, RunResult, dict[str, Any]]]:
    out = {}
    for name in ("paper_tc1", "paper_tc2"):
        scenario = load_scenario(SCENARIOS / f"{name}.yaml")
        for controller in ("arc", "pi"):
            result = simulate(scenario, controller)
            out[(name, controller)] = (scenario, result, run_metrics(result, scenario))
    return out


def _theta_in_bounds(result: RunResult) -> bool:
    cfg = ArcConfig()
    th = result.trace.theta_hat
    assert th is not None
    return bool(np.all(th >= np.array(cfg.theta_min)) and np.all(th <= np.array(cfg.theta_max)))


def _all_finite(result: RunResult) -> bool:
    return all(bool(np.all(np.isfinite(v))) for v in result.trace.data.values())


def test_paper_tc1_arc_reaches_the_papers_max_error(paper_runs: dict) -> None:
    _, result, m = paper_runs[("paper_tc1", "arc")]
    assert m["window_s"] == [20.0, 40.0]
    assert m["Me_deg"] <= PAPER_ARC_ME_TC1_DEG, f"ARC M_e {m['Me_deg']:.4f} deg"
    assert _all_finite(result) and m["all_finite"]
    assert np.max(np.abs(result.trace.data["stroke_m"])) <= 0.1
    assert _theta_in_bounds(result)
    assert np.all(np.abs(result.trace.data["valve_v"]) <= 10.0)


def test_paper_tc1_arc_beats_pi(paper_runs: dict) -> None:
    _, _, arc = paper_runs[("paper_tc1", "arc")]
    _, pi_result, pi = paper_runs[("paper_tc1", "pi")]
    assert _all_finite(pi_result)
    assert arc["Me_deg"] < pi["Me_deg"], (arc["Me_deg"], pi["Me_deg"])


@pytest.mark.parametrize("controller", ["arc", "pi"])
def test_paper_tc2_is_finite_and_within_the_stroke(paper_runs: dict, controller: str) -> None:
    _, result, m = paper_runs[("paper_tc2", controller)]
    assert m["window_s"] == [20.0, 30.0]
    assert _all_finite(result) and m["all_finite"]
    assert np.max(np.abs(result.trace.data["stroke_m"])) <= 0.1
    assert np.all(np.abs(result.trace.data["valve_v"]) <= 10.0)
    assert math.isfinite(m["Me_deg"]) and m["Me_deg"] > 0.0
    if controller == "arc":
        assert _theta_in_bounds(result)


def test_run_metrics_match_the_trace(paper_runs: dict) -> None:
    scenario, result, m = paper_runs[("paper_tc1", "arc")]
    tr = result.trace.data
    sel = window_mask(tr["t_s"], *scenario.metrics.resolve(scenario.duration_s))
    e = np.abs(tr["roll_to_target_rad"][sel]) / DEG
    assert m["Me_deg"] == pytest.approx(float(e.max()), rel=1e-12)
    assert m["mu_deg"] == pytest.approx(float(e.mean()), rel=1e-12)
    assert m["max_load_N"] == pytest.approx(float(np.max(np.abs(tr["cylinder_force_n"]))))
