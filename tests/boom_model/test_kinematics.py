"""Tests of boom_model.kinematics (closed-chain suspension kinematics, paper eq. 2/5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from boom_model.kinematics import SuspensionGeometry
from boom_plant_sim.plant import PlantParams

DEG = math.pi / 180.0


def test_rigid_chain_gives_the_papers_working_range() -> None:
    # paper: boom rotation +-6 deg needs cylinder motion +-81 mm
    g = SuspensionGeometry()
    assert g.stroke_rigid_m(6.0 * DEG) == pytest.approx(0.081, abs=1e-4)
    assert g.stroke_rigid_m(-6.0 * DEG) == pytest.approx(-0.081, abs=1e-4)
    assert g.stroke_rigid_m(0.0) == pytest.approx(0.0, abs=1e-15)


def test_roll_rad_inverts_stroke_m_over_plus_minus_10_deg() -> None:
    g = SuspensionGeometry()
    for roll in np.linspace(-10.0 * DEG, 10.0 * DEG, 81):
        y = g.stroke_m(float(roll))
        assert g.roll_rad(y) == pytest.approx(float(roll), abs=1e-9)


def test_stroke_m_inverts_roll_rad_over_the_cylinder_stroke() -> None:
    g = SuspensionGeometry()
    for y in np.linspace(-0.1, 0.1, 41):
        assert g.stroke_m(g.roll_rad(float(y))) == pytest.approx(float(y), abs=1e-9)


def test_effective_lever_is_the_slope_of_stroke_m_at_zero() -> None:
    g = SuspensionGeometry()
    h = 1e-6
    slope = (g.stroke_m(h) - g.stroke_m(-h)) / (2.0 * h)
    assert g.effective_lever_m == pytest.approx(slope, abs=1e-6)


def test_effective_lever_equals_the_plants_lever() -> None:
    # the plant's linear roll model and the linkage must agree on dy/dbeta
    assert SuspensionGeometry().effective_lever_m == pytest.approx(PlantParams().lever_m, abs=1e-6)
    assert PlantParams().geometry.effective_lever_m == pytest.approx(
        PlantParams().lever_m, abs=1e-6
    )


def test_effective_lever_is_smaller_than_the_rigid_lever() -> None:
    # the swinging rod (eq. 5) makes the effective lever smaller than the rigid-chain one
    g = SuspensionGeometry()
    h = 1e-6
    rigid_slope = (g.stroke_rigid_m(h) - g.stroke_rigid_m(-h)) / (2.0 * h)
    assert g.effective_lever_m < rigid_slope


def test_stroke_is_strictly_monotonic_in_roll() -> None:
    g = SuspensionGeometry()
    rolls = np.linspace(-30.0 * DEG, 30.0 * DEG, 601)
    strokes = np.array([g.stroke_m(float(r)) for r in rolls])
    assert np.all(np.diff(strokes) > 0.0)
    rigid = np.array([g.stroke_rigid_m(float(r)) for r in rolls])
    assert np.all(np.diff(rigid) > 0.0)


def test_roll_rad_is_strictly_monotonic_in_stroke() -> None:
    g = SuspensionGeometry()
    strokes = np.linspace(-0.2, 0.2, 201)
    rolls = np.array([g.roll_rad(float(y)) for y in strokes])
    assert np.all(np.diff(rolls) > 0.0)


@pytest.mark.parametrize("stroke", [1.0, -1.0, 0.5, -0.4])
def test_roll_rad_out_of_range_raises(stroke: float) -> None:
    with pytest.raises(ValueError, match=r"outside the linkage's range"):
        SuspensionGeometry().roll_rad(stroke)


@pytest.mark.parametrize("stroke", [math.nan, math.inf, -math.inf])
def test_roll_rad_non_finite_raises(stroke: float) -> None:
    with pytest.raises(ValueError, match=r"stroke_m = .*must be finite"):
        SuspensionGeometry().roll_rad(stroke)


@pytest.mark.parametrize("field", ["rod_length_m", "lever_m", "mid_length_m"])
@pytest.mark.parametrize("value", [math.nan, math.inf, 0.0, -0.5])
def test_geometry_rejects_bad_lengths(field: str, value: float) -> None:
    pattern = rf"SuspensionGeometry\.{field} = .*must be finite and > 0"
    with pytest.raises(ValueError, match=pattern):
        SuspensionGeometry(**{field: value})


@pytest.mark.parametrize("field", ["a1", "a2"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_geometry_rejects_non_finite_rod_coefficients(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=r"a1 and a2 must be finite"):
        SuspensionGeometry(**{field: value})
