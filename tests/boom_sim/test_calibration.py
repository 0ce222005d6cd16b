"""The calibration the simulated plant must keep (MODEL.md sections 1-3 and 6).

These tests pin the plant to the paper's published figures. They must FAIL when the plant
drifts; do not loosen the tolerances.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from boom_model.array_ops import SCALAR_OPS
from boom_model.nominal_model import (
    DEG,
    HydraulicModel,
    SuspensionModel,
    calibrate_suspension,
)
from boom_plant_sim.plant import PlantParams, initial_state, make_step
from boom_plant_sim.scenario import load_scenario
from boom_sim.calibration import drive_boom
from boom_sim.identify import IdentificationResult, identify
from boom_sim.simulate import simulate

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"

PAPER_NATURAL_FREQUENCY_HZ = 0.225
PAPER_DAMPING_RATIO = 0.295
PAPER_PASSIVE_ROLL_DEG = 3.21
PAPER_MAX_LOAD_N = 8697.0
DT = 0.0005
F_GRID = np.logspace(math.log10(0.01), math.log10(1.0), 50)


def _physical_g_rad_m(p: PlantParams, f_hz: np.ndarray) -> np.ndarray:
    """G(s) = (c_r s + k_s) / (lever (I s^2 + (c_r + c_a) s + k_s + k_g)) in rad/m."""
    s = 2j * np.pi * np.asarray(f_hz)
    num = p.relative_damping_n_m_s_rad * s + p.spring_n_m_rad
    den = p.lever_m * (
        p.boom_inertia_kg_m2 * s * s
        + (p.relative_damping_n_m_s_rad + p.absolute_damping_n_m_s_rad) * s
        + p.spring_n_m_rad
        + p.gravity_n_m_rad
    )
    return num / den


def _paper_g_rad_m(model: SuspensionModel, f_hz: np.ndarray) -> np.ndarray:
    return np.array([model.frequency_response_rad_m(float(f)) for f in f_hz])


# ------------------------------------------------------------------ (a) calibrate_suspension


def test_plant_params_use_the_calibration() -> None:
    cal = calibrate_suspension()
    p = PlantParams()
    assert p.lever_m == cal.lever_m
    assert p.spring_n_m_rad == cal.spring_n_m_rad
    assert p.relative_damping_n_m_s_rad == cal.relative_damping_n_m_s_rad
    assert p.gravity_n_m_rad == cal.gravity_n_m_rad
    assert p.absolute_damping_n_m_s_rad == cal.absolute_damping_n_m_s_rad
    # every coefficient is physical
    for value in (cal.lever_m, cal.spring_n_m_rad, cal.relative_damping_n_m_s_rad,
                  cal.gravity_n_m_rad, cal.absolute_damping_n_m_s_rad, cal.pendulum_length_m):
        assert math.isfinite(value) and value > 0.0


def test_physical_model_reproduces_the_papers_g_within_0p1_percent() -> None:
    g_phys = _physical_g_rad_m(PlantParams(), F_GRID)
    g_paper = _paper_g_rad_m(SuspensionModel(), F_GRID)
    rel = np.abs(g_phys - g_paper) / np.abs(g_paper)
    assert rel.max() < 1e-3, f"max relative deviation {rel.max():.2e}"


def test_physical_model_is_exactly_the_papers_g_without_c2() -> None:
    # with the (dropped) c2 s^2 term removed the match is exact to rounding
    g_phys = _physical_g_rad_m(PlantParams(), F_GRID)
    g_paper = _paper_g_rad_m(replace(SuspensionModel(), c2=0.0), F_GRID)
    rel = np.abs(g_phys - g_paper) / np.abs(g_paper)
    assert rel.max() < 1e-9, f"max relative deviation {rel.max():.2e}"


def test_passive_ratio_at_0p1_hz_is_the_papers() -> None:
    # cylinder locked: boom roll / platform roll T = lever G; |T(j 2 pi 0.1)| = 3.21 / 3.
    # The lever is fixed with the full G (c2 included), the physical model drops c2: the
    # ratio then differs by ~1e-5.
    p = PlantParams()
    t = p.lever_m * _physical_g_rad_m(p, np.array([0.1]))[0]
    assert abs(t) == pytest.approx(PAPER_PASSIVE_ROLL_DEG / 3.0, rel=1e-4)
    t_full = p.lever_m * SuspensionModel().frequency_response_rad_m(0.1)
    assert abs(t_full) == pytest.approx(PAPER_PASSIVE_ROLL_DEG / 3.0, rel=1e-12)


def test_papers_model_natural_frequency_and_damping() -> None:
    m = SuspensionModel()
    assert m.natural_frequency_hz == pytest.approx(PAPER_NATURAL_FREQUENCY_HZ, rel=0.05)
    assert m.damping_ratio == pytest.approx(PAPER_DAMPING_RATIO, rel=0.20)
    # the same figures from the physical plant's characteristic polynomial
    p = PlantParams()
    k = p.spring_n_m_rad + p.gravity_n_m_rad
    c = p.relative_damping_n_m_s_rad + p.absolute_damping_n_m_s_rad
    wn = math.sqrt(k / p.boom_inertia_kg_m2)
    zeta = c / (2.0 * math.sqrt(k * p.boom_inertia_kg_m2))
    assert wn / (2.0 * math.pi) == pytest.approx(PAPER_NATURAL_FREQUENCY_HZ, rel=0.05)
    assert zeta == pytest.approx(PAPER_DAMPING_RATIO, rel=0.20)


# ------------------------------------------------------------------ (b) identification


@pytest.fixture(scope="module")
def identified() -> IdentificationResult:
    return identify()


def test_identification_recovers_the_roll_mode(identified: IdentificationResult) -> None:
    m = identified.model
    assert m.natural_frequency_hz == pytest.approx(PAPER_NATURAL_FREQUENCY_HZ, rel=0.05), (
        f"identified natural frequency {m.natural_frequency_hz:.4f} Hz"
    )
    assert m.damping_ratio == pytest.approx(PAPER_DAMPING_RATIO, rel=0.20), (
        f"identified damping ratio {m.damping_ratio:.4f}"
    )


def test_identified_magnitude_matches_the_papers_g(identified: IdentificationResult) -> None:
    g_fit = _paper_g_rad_m(identified.model, F_GRID)
    g_paper = _paper_g_rad_m(SuspensionModel(), F_GRID)
    rel = np.abs(np.abs(g_fit) - np.abs(g_paper)) / np.abs(g_paper)
    assert rel.max() < 0.15, f"max |G| deviation {rel.max():.3f} at {F_GRID[rel.argmax()]:.3f} Hz"


def test_identification_fit_percent(identified: IdentificationResult) -> None:
    assert identified.fit_percent > 90.0
    assert np.all(np.isfinite(identified.response_deg_m))


# ------------------------------------------------------------------ (c) passive test 1


def test_passive_test_condition_1_gives_the_papers_boom_roll() -> None:
    scenario = load_scenario(SCENARIOS / "paper_tc1.yaml")
    result = simulate(scenario, "passive")
    tr = result.trace.data
    t0, t1 = scenario.metrics.resolve(scenario.duration_s)
    sel = (tr["t_s"] >= t0) & (tr["t_s"] < t1)
    assert sel.sum() > 0
    peak_deg = float(np.max(np.abs(tr["roll_to_target_rad"][sel]))) / DEG
    assert peak_deg == pytest.approx(PAPER_PASSIVE_ROLL_DEG, rel=0.05), (
        f"passive boom roll amplitude {peak_deg:.3f} deg"
    )
    # the valve stays closed in the passive case
    assert np.all(tr["valve_v"] == 0.0)


# ------------------------------------------------------------------ (d) largest cylinder force


def test_largest_cylinder_force_over_the_working_range() -> None:
    freqs = (0.05, 0.1, 0.15, 0.2)
    forces = {}
    for f in freqs:
        roll_deg, force = drive_boom(f)
        assert roll_deg == pytest.approx(6.0, rel=0.10), f"{f} Hz: boom roll {roll_deg:.2f} deg"
        forces[f] = force
    worst = max(forces, key=lambda f: forces[f])
    assert worst == 0.2, f"forces by frequency {forces}"
    assert forces[worst] == pytest.approx(PAPER_MAX_LOAD_N, rel=0.15), f"forces {forces}"
    # and within what the paper's cylinder can give: A x 10 MPa = 9048 N
    assert forces[worst] < HydraulicModel().area_m2 * HydraulicModel().supply_pressure_pa


# ------------------------------------------------------------------ (e), (f) no-load speed


def test_no_load_speed_at_10_v() -> None:
    p = replace(PlantParams(), spring_n_m_rad=0.0, relative_damping_n_m_s_rad=0.0)
    step = make_step(p, SCALAR_OPS, DT)
    state = initial_state(p)
    velocities = []
    for k in range(round(0.2 / DT)):  # 0.2 s: 80 mm at 0.4 m/s, before the end stop
        state = step(state, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if k * DT >= 0.1:
            velocities.append(state[3])
    v = np.array(velocities)
    assert np.ptp(v) < 1e-3 * abs(v.mean()), "not yet at a steady velocity"
    assert float(v.mean()) == pytest.approx(0.41, rel=0.10), f"steady velocity {v.mean():.4f} m/s"
    assert state[2] < p.stroke_half_m


def test_no_load_speed_of_the_nominal_model() -> None:
    h = HydraulicModel()
    assert h.no_load_speed_m_s == pytest.approx(0.411, abs=1e-3)
    dp = h.supply_pressure_pa - h.return_pressure_pa
    expected = h.flow_gain * 10.0 * math.sqrt(dp) / h.area_m2
    assert h.no_load_speed_m_s == pytest.approx(expected, rel=1e-12)
