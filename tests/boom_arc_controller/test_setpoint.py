"""Tests of boom_arc_controller.setpoint (IMC setpoint generator, x1d in C^3)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from boom_arc_controller.setpoint import SetpointConfig, SetpointGenerator, SetpointSample
from boom_model.array_ops import ARRAY_OPS, SCALAR_OPS
from boom_model.nominal_model import DEG, SuspensionModel

DT = 0.0005


def _closed_on_own_model(gen: SetpointGenerator, d: float, steps: int) -> list[SetpointSample]:
    """Feed roll_meas = d + G_m y (the generator's own model), stroke_meas = last position."""
    y = 0.0
    out = []
    for _ in range(steps):
        s = gen.step(d + gen.model_roll_rad(), y)
        y = s.position_m
        out.append(s)
    return out


@pytest.mark.parametrize("d_deg", [1.0, -2.5, 0.3])
def test_unit_dc_gain_position_converges_to_minus_d_over_gm0(d_deg: float) -> None:
    d = d_deg * DEG
    gen = SetpointGenerator(DT, SCALAR_OPS)
    target = -d / SuspensionModel().dc_gain_rad_m
    assert abs(target) < gen.config.stroke_limit_m
    out = _closed_on_own_model(gen, d, round(8.0 / DT))
    final = out[-1]
    assert final.position_m == pytest.approx(target, rel=0.01)
    # the disturbance estimate is d exactly: the model part cancels
    assert final.disturbance_rad == pytest.approx(d, rel=1e-12)
    # and settled: derivatives ~ 0
    assert abs(final.velocity_m_s) < 1e-4 * abs(target)


def test_zero_input_gives_zero_trajectory() -> None:
    gen = SetpointGenerator(DT, SCALAR_OPS)
    for _ in range(100):
        s = gen.step(0.0, 0.0)
        assert (s.position_m, s.velocity_m_s, s.acceleration_m_s2, s.jerk_m_s3) == (0, 0, 0, 0)


def test_no_feed_through_first_output_is_zero() -> None:
    # relative degree 4: the first sample after a reset cannot react to the input yet
    gen = SetpointGenerator(DT, SCALAR_OPS)
    s = gen.step(5.0 * DEG, 0.0)
    assert (s.position_m, s.velocity_m_s, s.acceleration_m_s2, s.jerk_m_s3) == (0, 0, 0, 0)
    assert s.disturbance_rad == pytest.approx(5.0 * DEG)


def test_reset_restores_the_initial_state() -> None:
    gen = SetpointGenerator(DT, SCALAR_OPS)
    first = [gen.step(1.0 * DEG * math.sin(k * DT), 0.001).position_m for k in range(500)]
    gen.reset()
    second = [gen.step(1.0 * DEG * math.sin(k * DT), 0.001).position_m for k in range(500)]
    assert first == second


@pytest.fixture(scope="module")
def smooth_run() -> np.ndarray:
    """Outputs for a smooth input: 1 deg roll at 0.2 Hz (the paper's test 2 frequency)."""
    gen = SetpointGenerator(DT, SCALAR_OPS)
    w = 2.0 * math.pi * 0.2
    rows = []
    for k in range(round(10.0 / DT)):
        s = gen.step(1.0 * DEG * math.sin(w * k * DT), 0.0)
        rows.append((s.position_m, s.velocity_m_s, s.acceleration_m_s2, s.jerk_m_s3))
    x = np.array(rows)
    assert np.all(np.abs(x[:, 0]) < gen.config.stroke_limit_m)  # never clamped
    return x


@pytest.mark.parametrize(
    ("order", "name"), [(1, "velocity"), (2, "acceleration"), (3, "jerk")]
)
def test_derivative_outputs_match_finite_differences(
    smooth_run: np.ndarray, order: int, name: str
) -> None:
    # central difference of output (order - 1) against output (order), after the start
    # transient (second half of the run); error relative to the signal's amplitude
    x = smooth_run
    fd = (x[2:, order - 1] - x[:-2, order - 1]) / (2.0 * DT)
    ref = x[1:-1, order]
    sel = slice(len(ref) // 2, None)
    rel = float(np.max(np.abs(fd[sel] - ref[sel])) / np.max(np.abs(ref[sel])))
    assert rel < 0.02, f"{name}: finite difference differs by {100 * rel:.2f} % of its amplitude"


def test_stroke_limit_clamps_position_and_zeros_derivatives() -> None:
    gen = SetpointGenerator(DT, SCALAR_OPS)
    lim = gen.config.stroke_limit_m
    # 10 deg of roll needs -10/87.4 m = -114 mm > the 95 mm limit
    clamped = []
    for _ in range(round(3.0 / DT)):
        s = gen.step(10.0 * DEG, 0.0)
        assert -lim <= s.position_m <= lim
        if abs(s.position_m) == lim:
            clamped.append(s)
            assert s.velocity_m_s == 0.0
            assert s.acceleration_m_s2 == 0.0
            assert s.jerk_m_s3 == 0.0
    assert clamped, "the position never reached the limit"
    assert clamped[-1].position_m == -lim


@pytest.mark.parametrize("limit", [0.005, 0.02])
def test_custom_stroke_limit(limit: float) -> None:
    gen = SetpointGenerator(DT, SCALAR_OPS, config=SetpointConfig(stroke_limit_m=limit))
    for _ in range(round(2.0 / DT)):
        s = gen.step(-3.0 * DEG, 0.0)
        assert abs(s.position_m) <= limit
    assert s.position_m == limit  # negative roll to target: the cylinder extends
    assert (s.velocity_m_s, s.acceleration_m_s2, s.jerk_m_s3) == (0.0, 0.0, 0.0)


def test_batch_generator_equals_scalar_runs() -> None:
    inputs = [0.5 * DEG, -1.0 * DEG, 2.0 * DEG]
    batch = SetpointGenerator(DT, ARRAY_OPS, zeros=np.zeros(3))
    scalars = [SetpointGenerator(DT, SCALAR_OPS) for _ in inputs]
    for k in range(2000):
        u = np.array([a * math.sin(0.002 * k) for a in inputs])
        sb = batch.step(u, 0.001 * u)
        for i, g in enumerate(scalars):
            ss = g.step(float(u[i]), float(0.001 * u[i]))
            assert sb.position_m[i] == pytest.approx(ss.position_m, rel=1e-12, abs=1e-18)
            assert sb.jerk_m_s3[i] == pytest.approx(ss.jerk_m_s3, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"filter_time_constant_s": 0.0}, "filter_time_constant_s"),
        ({"filter_time_constant_s": 5e-4}, "filter_time_constant_s"),
        ({"filter_time_constant_s": 1.5}, "filter_time_constant_s"),
        ({"filter_time_constant_s": -0.03}, "filter_time_constant_s"),
        ({"filter_time_constant_s": math.nan}, "filter_time_constant_s"),
        ({"filter_time_constant_s": math.inf}, "filter_time_constant_s"),
        ({"stroke_limit_m": 0.0}, "stroke_limit_m"),
        ({"stroke_limit_m": -0.05}, "stroke_limit_m"),
        ({"stroke_limit_m": 0.15}, "stroke_limit_m"),
        ({"stroke_limit_m": math.nan}, "stroke_limit_m"),
        ({"stroke_limit_m": math.inf}, "stroke_limit_m"),
    ],
)
def test_setpoint_config_rejects_out_of_range(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ValueError, match=rf"{field} = .*allowed"):
        SetpointConfig(**kwargs)


def test_setpoint_config_accepts_the_range_ends() -> None:
    SetpointConfig(filter_time_constant_s=1e-3)
    SetpointConfig(filter_time_constant_s=1.0)
    SetpointConfig(stroke_limit_m=0.1)


@pytest.mark.parametrize("y0", [-0.05, 0.0, 0.03])
def test_reinitialise_starts_at_the_cylinder_and_converges_smoothly(y0: float) -> None:
    g = SetpointGenerator(0.0005, SCALAR_OPS)
    for _ in range(200):
        g.step(0.02, 0.0)  # some history
    g.reinitialise(y0, model_at_rest=True)
    first = g.step(0.0, y0)
    assert first.position_m == pytest.approx(y0, abs=1e-12)
    assert abs(first.velocity_m_s) < 1e-9 and abs(first.acceleration_m_s2) < 1e-6
    # roll to target 0 with the cylinder at y0: d̂ = -G_m(0) y0 pushes y_d smoothly towards 0?
    # no: β = 0 while the model says y0 causes G_m y0, so the target is y0 - y0 = 0 only when
    # the cylinder follows; here the stroke is held at y0, so y_d settles at -d̂/G_m(0) = y0
    pos = [first.position_m] + [g.step(0.0, y0).position_m for _ in range(4000)]
    steps = [abs(b - a) for a, b in itertools.pairwise(pos)]
    assert max(steps) < 2e-5  # m per period: no jump (20 µm at 2 kHz is 4 cm/s)
    assert all(math.isfinite(p) for p in pos)
