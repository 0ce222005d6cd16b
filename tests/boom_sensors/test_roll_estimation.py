"""Tests of boom_sensors.roll_estimation (paper eq. 1 and its N-sensor least-squares form) and
boom_sensors.sensor_health (per-sensor fault classes, bounded hold)."""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from boom_model.array_ops import SCALAR_OPS
from boom_plant_sim.sensor_models import SensorLayout, boom_distances
from boom_sensors.roll_estimation import RollEstimate, roll_from_heights, roll_from_two_heights
from boom_sensors.sensor_health import (
    INVALID,
    NO_COMMUNICATION,
    NO_READING,
    OK,
    OUT_OF_RANGE,
    SPIKE,
    STUCK,
    HealthConfig,
    HealthEstimator,
    RawReading,
    diagnostic_reports,
)

DEG = math.pi / 180.0


# ------------------------------------------------------------------ two sensors (paper eq. 1)


@pytest.mark.parametrize(
    ("left", "right", "spacing"),
    [(0.6, 0.4, 26.0), (0.4, 0.6, 26.0), (0.5, 0.5, 26.0), (1.3, 0.2, 10.0), (0.0, -2.0, 4.0)],
)
def test_two_sensor_formula_is_atan_of_height_difference_over_spacing(
    left: float, right: float, spacing: float
) -> None:
    assert roll_from_two_heights(left, right, spacing) == pytest.approx(
        math.atan((left - right) / spacing), abs=1e-15
    )


def test_two_sensor_sign_left_higher_is_positive_roll() -> None:
    # REP-103: positive roll about +x lifts the LEFT tip (sensor at +y), so the left sensor
    # reads the larger distance to the target.
    assert roll_from_two_heights(0.7, 0.5, 26.0) > 0.0
    assert roll_from_two_heights(0.5, 0.7, 26.0) < 0.0
    assert roll_from_two_heights(0.5, 0.5, 26.0) == 0.0


def test_least_squares_with_two_sensors_equals_eq1() -> None:
    est = roll_from_heights([13.0, -13.0], [0.62, 0.41])
    assert est.roll_rad == pytest.approx(roll_from_two_heights(0.62, 0.41, 26.0), abs=1e-15)
    assert est.n_used == 2
    assert est.residual_rms_m == pytest.approx(0.0, abs=1e-15)
    assert est.centre_height_m == pytest.approx(0.5 * (0.62 + 0.41), abs=1e-15)


def test_least_squares_sign_left_higher_is_positive_roll() -> None:
    # left sensor (+y) higher above the target than the right one: positive roll
    est = roll_from_heights([13.0, 4.0, -4.0, -13.0], [0.8, 0.6, 0.4, 0.2])
    assert est.roll_rad > 0.0


# ------------------------------------------------------------------ N sensors


@pytest.mark.parametrize("roll_deg", [-15.0, -6.0, -0.3, 0.0, 0.7, 3.0, 12.0])
def test_least_squares_recovers_known_roll_for_heights_on_a_line(roll_deg: float) -> None:
    positions = [13.0, 9.5, 4.0, 0.0, -3.0, -8.0, -13.0]
    h_c = 0.55
    slope = math.tan(roll_deg * DEG)
    heights = [h_c + y * slope for y in positions]
    est = roll_from_heights(positions, heights)
    assert isinstance(est, RollEstimate)
    assert est.roll_rad == pytest.approx(roll_deg * DEG, abs=1e-14)
    assert est.centre_height_m == pytest.approx(h_c, abs=1e-14)
    assert est.residual_rms_m == pytest.approx(0.0, abs=1e-14)
    assert est.n_used == len(positions)


def test_least_squares_is_invariant_to_sensor_order() -> None:
    rng = random.Random(1234)
    positions = [13.0, 9.5, 4.0, 0.0, -3.0, -8.0, -13.0]
    # not exactly on a line: the order invariance must hold for a real fit too
    heights = [0.5 + 0.03 * y + 0.002 * rng.uniform(-1.0, 1.0) for y in positions]
    ref = roll_from_heights(positions, heights)
    for _ in range(10):
        order = list(range(len(positions)))
        rng.shuffle(order)
        est = roll_from_heights([positions[i] for i in order], [heights[i] for i in order])
        assert est.roll_rad == pytest.approx(ref.roll_rad, abs=1e-14)
        assert est.centre_height_m == pytest.approx(ref.centre_height_m, abs=1e-14)
        assert est.residual_rms_m == pytest.approx(ref.residual_rms_m, abs=1e-14)
        assert est.n_used == ref.n_used


def test_invalid_sensors_are_left_out() -> None:
    positions = [13.0, 6.0, 0.0, -6.0, -13.0]
    slope = math.tan(2.0 * DEG)
    heights = [0.5 + y * slope for y in positions]
    # corrupt sensor 1 with a wild reading and flag it invalid: the estimate must ignore it
    corrupted = list(heights)
    corrupted[1] = 7.0
    est = roll_from_heights(positions, corrupted, valid=[True, False, True, True, True])
    assert est.n_used == 4
    assert est.roll_rad == pytest.approx(2.0 * DEG, abs=1e-14)
    assert est.residual_rms_m == pytest.approx(0.0, abs=1e-14)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_readings_are_left_out(bad: float) -> None:
    positions = [13.0, 6.0, 0.0, -6.0, -13.0]
    slope = math.tan(-4.0 * DEG)
    heights = [0.5 + y * slope for y in positions]
    heights[3] = bad
    est = roll_from_heights(positions, heights)
    assert est.n_used == 4
    assert est.roll_rad == pytest.approx(-4.0 * DEG, abs=1e-14)


def test_non_finite_position_is_left_out() -> None:
    positions = [13.0, math.nan, 0.0, -13.0]
    heights = [0.5 + y * 0.01 for y in (13.0, 6.0, 0.0, -13.0)]
    est = roll_from_heights(positions, heights)
    assert est.n_used == 3
    assert est.roll_rad == pytest.approx(math.atan(0.01), abs=1e-14)


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize(
    ("positions", "heights", "valid"),
    [
        ([], [], None),
        ([13.0], [0.5], None),
        ([13.0, -13.0], [0.5, math.nan], None),
        ([13.0, -13.0], [0.5, 0.6], [True, False]),
        ([13.0, 0.0, -13.0], [math.nan, math.inf, 0.4], None),
        ([13.0, 0.0, -13.0], [0.5, 0.5, 0.5], [False, False, False]),
    ],
)
def test_fewer_than_two_usable_sensors_raises(
    positions: list[float], heights: list[float], valid: list[bool] | None
) -> None:
    with pytest.raises(ValueError, match=r"at least 2 valid sensors"):
        roll_from_heights(positions, heights, valid)


@pytest.mark.parametrize(
    ("positions", "heights", "valid"),
    [
        ([13.0, -13.0], [0.5], None),
        ([13.0], [0.5, 0.6], None),
        ([13.0, -13.0], [0.5, 0.6], [True]),
        ([13.0, -13.0], [0.5, 0.6], [True, True, True]),
    ],
)
def test_length_mismatch_raises(
    positions: list[float], heights: list[float], valid: list[bool] | None
) -> None:
    with pytest.raises(ValueError, match=r"must have the same length") as info:
        roll_from_heights(positions, heights, valid)
    assert "positions_m" in str(info.value)
    assert "heights_m" in str(info.value)


@pytest.mark.parametrize(
    ("positions", "heights", "valid"),
    [
        ([2.0, 2.0], [0.5, 0.6], None),
        ([2.0, 2.0, 2.0], [0.5, 0.6, 0.7], None),
        # the usable ones coincide once the invalid sensor is left out
        ([13.0, 2.0, 2.0], [0.5, 0.6, 0.7], [False, True, True]),
    ],
)
def test_coincident_positions_raise(
    positions: list[float], heights: list[float], valid: list[bool] | None
) -> None:
    with pytest.raises(ValueError, match=r"share one lateral position") as info:
        roll_from_heights(positions, heights, valid)
    assert "undefined" in str(info.value)


# ------------------------------------------------------------------ consistency with the plant


@settings(max_examples=300, deadline=None)
@given(
    roll_deg=st.floats(-20.0, 20.0, allow_nan=False),
    target_deg=st.floats(-10.0, 10.0, allow_nan=False),
    heave=st.floats(-0.3, 0.3, allow_nan=False),
    left=st.floats(0.5, 14.0, allow_nan=False),
    right=st.floats(-14.0, -0.5, allow_nan=False),
    height=st.floats(0.2, 3.0, allow_nan=False),
)
def test_estimate_from_simulated_distances_recovers_relative_roll(
    roll_deg: float, target_deg: float, heave: float, left: float, right: float, height: float
) -> None:
    layout = SensorLayout(left_position_m=left, right_position_m=right, nominal_height_m=height)
    roll, target = roll_deg * DEG, target_deg * DEG
    d_left, d_right = boom_distances(SCALAR_OPS, layout, roll, target, heave)
    expected = roll - target
    two = roll_from_two_heights(d_left, d_right, layout.spacing_m)
    assert abs(two - expected) <= 1e-12
    est = roll_from_heights([left, right], [d_left, d_right])
    assert abs(est.roll_rad - expected) <= 1e-12
    assert est.n_used == 2


# ------------------------------------------------------------------ sensor health (sensor_health)

POS2 = (13.0, -13.0)
MS = 1_000_000  # ns


def rd(h: float, t_ns: int = 0, lo: float = 0.05, hi: float = 12.0, frame: bool = True
       ) -> RawReading:
    return RawReading(h, lo, hi, frame, t_ns)


def test_health_two_good_sensors_give_paper_eq1() -> None:
    est = HealthEstimator(2)
    s = est.step(0, [rd(0.7), rd(0.5)], POS2)
    assert s.valid and s.state == "fresh" and s.sensor_status == (OK, OK)
    assert s.roll_rad == pytest.approx(roll_from_two_heights(0.7, 0.5, 26.0), abs=1e-15)
    assert s.sensor_used == (True, True) and s.held_for_s == 0.0


@pytest.mark.parametrize(("reading", "status"), [
    (rd(math.nan), NO_READING), (rd(math.inf), NO_READING), (rd(-math.inf), OUT_OF_RANGE),
    (rd(-0.2), OUT_OF_RANGE), (rd(0.01), OUT_OF_RANGE), (rd(13.0), OUT_OF_RANGE),
    (rd(4.5), OUT_OF_RANGE),  # within the laser's range, above max_height_m
    (rd(0.5, frame=False), INVALID), (rd(0.5, lo=math.nan), INVALID),
    (rd(0.5, lo=2.0, hi=1.0), INVALID),
])
def test_health_classes_of_one_bad_reading(reading: RawReading, status: int) -> None:
    est = HealthEstimator(2)
    est.step(0, [rd(0.5), rd(0.5)], POS2)
    s = est.step(MS // 2, [reading, rd(0.5)], POS2)
    assert s.sensor_status == (status, OK)
    # the right sensor and the last fit's centre height carry on (single-sensor mode)
    assert s.valid and s.state == "single" and s.held_for_s == 0.0
    assert s.sensor_used == (False, True) and s.roll_rad == 0.0 and s.roll_rate_rad_s == 0.0
    assert s.centre_height_m == 0.5 and s.single_for_s == pytest.approx(5e-4)
    assert est.tracks[0].counts[status] == 1
    off = HealthEstimator(2, HealthConfig(single_sensor_max_s=0.0))
    off.step(0, [rd(0.5), rd(0.5)], POS2)
    h = off.step(MS // 2, [reading, rd(0.5)], POS2)
    assert h.valid and h.state == "held" and h.held_for_s == pytest.approx(5e-4)
    assert h.sensor_used == (False, False) and h.roll_rate_rad_s == 0.0


def test_health_stamp_checks_use_the_node_clock() -> None:
    est = HealthEstimator(2)
    t = 10_000 * MS
    ok = est.step(t, [rd(0.5, t), rd(0.5, t)], POS2, clock_ns=t - 19 * MS)
    assert ok.sensor_status == (OK, OK)  # 19 ms ahead: within 20 ms
    t2 = t + MS
    ahead = est.step(t2, [rd(0.5, t2), rd(0.5, t2)], POS2, clock_ns=t2 - 21 * MS)
    assert ahead.sensor_status == (INVALID, INVALID)
    t3 = t + 2 * MS
    old = est.step(t3, [rd(0.5, t3), rd(0.5, t3)], POS2, clock_ns=t3 + 201 * MS)
    assert old.sensor_status == (INVALID, INVALID)
    t4 = t + 3 * MS
    assert est.step(t4, [rd(0.5, t4), rd(0.5, t4)], POS2, clock_ns=0).sensor_status == (OK, OK)


def test_health_hold_is_bounded_by_hold_max_s() -> None:
    est = HealthEstimator(2, HealthConfig(hold_max_s=0.2, stuck_time_s=0.0,  # noise-free
                                          single_sensor_max_s=0.0))
    assert not est.step(0, [rd(math.nan), rd(0.5)], POS2).valid  # no good roll yet
    good = est.step(MS, [rd(0.6), rd(0.5)], POS2)
    samples = [est.step(MS + k * MS // 2, [rd(math.nan), rd(0.5)], POS2) for k in range(1, 402)]
    assert all(s.valid and s.roll_rad == good.roll_rad for s in samples[:400])
    assert samples[399].held_for_s == pytest.approx(0.2)
    assert not samples[400].valid and samples[400].state == "invalid"
    back = est.step(MS + 402 * MS // 2, [rd(0.6), rd(0.5)], POS2)
    assert back.valid and back.held_for_s == 0.0
    assert est.held == 400 and est.invalid == 2


def test_health_timeout_reuses_the_last_reading_then_no_communication() -> None:
    est = HealthEstimator(2, HealthConfig(sensor_timeout_s=0.01))
    est.step(0, [rd(0.6), rd(0.5)], POS2)
    within = est.step(10 * MS, [None, rd(0.5)], POS2)
    assert within.sensor_status == (OK, OK) and within.state == "fresh"
    assert within.roll_rad == pytest.approx(roll_from_two_heights(0.6, 0.5, 26.0))
    beyond = est.step(10 * MS + MS // 2, [None, rd(0.5)], POS2)
    assert beyond.sensor_status == (NO_COMMUNICATION, OK) and beyond.state == "single"
    never = HealthEstimator(2).step(0, [None, rd(0.5)], POS2)
    assert never.sensor_status == (NO_COMMUNICATION, OK) and not never.valid


def test_health_spike_is_a_jump_faster_than_physics() -> None:
    cfg = HealthConfig()
    est = HealthEstimator(2, cfg)
    est.step(0, [rd(0.5), rd(0.5)], POS2)
    # allowed per 0.5 ms at y = 13 m: (13 * 1 + 1) * 5e-4 + 8 sqrt(2) 0.5e-3 + 1e-4 = 12.8 mm
    allowed = (13.0 + 1.0) * 5e-4 + 8.0 * math.sqrt(2.0) * 0.5e-3 + 1e-4
    ok = est.step(MS // 2, [rd(0.5 + allowed - 1e-4), rd(0.5)], POS2)
    assert ok.sensor_status == (OK, OK)
    spike = est.step(MS, [rd(0.5 + allowed - 1e-4 + 0.1), rd(0.5)], POS2)
    assert spike.sensor_status == (SPIKE, OK) and spike.state == "single"
    # a new level that persists is accepted once it is physically reachable (~7 ms for 0.1 m)
    t = MS
    status = SPIKE
    while status == SPIKE:
        t += MS // 2
        status = est.step(t, [rd(0.5 + allowed + 0.1), rd(0.5)], POS2).sensor_status[0]
    assert status == OK and (t - MS) * 1e-9 == pytest.approx(0.0065, abs=1e-3)


def _line(roll_rad: float, centre_m: float, positions: tuple[float, ...]) -> list[float]:
    """Distances of a flat target: h_i = h_c + y_i tan(roll)."""
    return [centre_m + y * math.tan(roll_rad) for y in positions]


@pytest.mark.parametrize("lost", [0, 1])
def test_single_sensor_follows_the_roll_while_the_centre_height_holds(lost: int) -> None:
    est = HealthEstimator(2, HealthConfig(stuck_time_s=0.0))
    est.step(0, [rd(h) for h in _line(0.01, 0.55, POS2)], POS2)
    rolls = [0.01 + 0.0001 * k for k in range(1, 200)]  # 0.2 rad/s: no SPIKE
    for k, roll in enumerate(rolls, start=1):
        hs = _line(roll, 0.55, POS2)
        hs[lost] = math.nan  # no echo from one sensor
        s = est.step(k * MS // 2, [rd(h) for h in hs], POS2)
        assert s.state == "single" and s.valid and s.n_used == 1
        assert s.sensor_used == tuple(i != lost for i in range(2))
        assert s.roll_rad == pytest.approx(roll, abs=1e-12)
        assert s.centre_height_m == 0.55 and s.single_for_s == pytest.approx(k * 5e-4)
    assert s.roll_rate_rad_s == pytest.approx(0.0001 / 5e-4, rel=1e-6)
    assert est.single == len(rolls) and est.held == 0


def test_single_sensor_error_is_the_centre_height_change_over_the_lever() -> None:
    est = HealthEstimator(2, HealthConfig(stuck_time_s=0.0))
    est.step(0, [rd(h) for h in _line(0.0, 0.5, POS2)], POS2)
    for k, dh in enumerate((0.001, 0.002, 0.004), start=1):  # the boom heaves up
        hs = _line(0.0, 0.5 + dh, POS2)
        s = est.step(k * MS // 2, [rd(math.nan), rd(hs[1])], POS2)  # right sensor at -13 m
        assert s.roll_rad == pytest.approx(math.atan(dh / -13.0), rel=1e-9)  # not 0


def test_single_sensor_mode_ends_after_single_sensor_max_s_then_holds() -> None:
    est = HealthEstimator(2, HealthConfig(stuck_time_s=0.0, single_sensor_max_s=0.1,
                                          hold_max_s=0.05))
    est.step(0, [rd(0.6), rd(0.5)], POS2)
    states = [est.step(k * MS // 2, [rd(math.nan), rd(0.5)], POS2).state for k in range(1, 400)]
    assert states[:200] == ["single"] * 200  # up to 0.1 s after the fit
    assert states[200:300] == ["held"] * 100  # then the usual hold of hold_max_s
    assert states[300:] == ["invalid"] * 99
    fresh = est.step(400 * MS // 2, [rd(0.6), rd(0.5)], POS2)
    assert fresh.state == "fresh"
    assert est.step(401 * MS // 2, [rd(math.nan), rd(0.5)], POS2).state == "single"


def test_single_sensor_needs_a_fit_first_and_a_sensor_far_out() -> None:
    assert not HealthEstimator(2).step(0, [rd(math.nan), rd(0.5)], POS2).valid
    pos3 = (13.0, 2.0, -13.0)  # a sensor near the centre sees almost no roll
    est = HealthEstimator(3, HealthConfig(stuck_time_s=0.0))
    est.step(0, [rd(h) for h in _line(0.0, 0.5, pos3)], pos3)
    near = est.step(MS // 2, [rd(math.nan), rd(0.5), rd(math.nan)], pos3)
    assert near.state == "held" and near.sensor_used == (False, False, False)
    far = est.step(MS, [rd(0.5), rd(0.5), rd(math.nan)], pos3)
    assert far.state == "fresh" and far.n_used == 2  # two are a fit, not single-sensor mode
    assert est.step(3 * MS // 2, [rd(math.nan), rd(math.nan), rd(0.5)], pos3).state == "single"


def test_single_sensor_diagnostics_warn() -> None:
    est = HealthEstimator(2, HealthConfig(stuck_time_s=0.0))
    est.step(0, [rd(0.6), rd(0.5)], POS2)
    s = est.step(MS // 2, [rd(0.6), rd(math.inf)], POS2)
    level, name, msg, values = diagnostic_reports(est, ("left", "right"), s, MS // 2)[-1]
    assert (level, name) == (1, "")
    assert msg == ("single sensor left, centre height 0.5500 m held for 0.0005 s "
                   "(single_sensor_max_s 5 s)")
    assert values["periods_single"] == 1 and values["single_for_s"] == "0.0005"


def test_health_stuck_after_stuck_time_s_and_off_at_zero() -> None:
    est = HealthEstimator(2, HealthConfig(stuck_time_s=0.1))
    rng = random.Random(4)
    statuses = []
    for k in range(400):
        noisy = round((0.5 + rng.gauss(0.0, 0.5e-3)) / 1e-4) * 1e-4
        statuses.append(est.step(k * MS // 2, [rd(0.5), rd(noisy)], POS2).sensor_status)
    first = next(k for k, s in enumerate(statuses) if s[0] == STUCK)
    assert first == 201  # 0.1005 s after the value first appeared
    assert all(s[1] == OK for s in statuses)  # the noisy, level one never is
    off = HealthEstimator(2, HealthConfig(stuck_time_s=0.0))
    assert all(off.step(k * MS, [rd(0.5), rd(0.5)], POS2).sensor_status == (OK, OK)
               for k in range(1000))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), height=st.floats(0.2, 3.0))
def test_health_simulated_noise_of_a_level_boom_never_trips_stuck_or_spike(
    seed: int, height: float
) -> None:
    """The simulated laser (σ 0.5 mm, 0.1 mm steps) over flat ground, 2 s at 2 kHz."""
    rng = random.Random(seed)
    est = HealthEstimator(2)
    for k in range(4000):
        hs = [round((height + rng.gauss(0.0, 0.5e-3)) / 1e-4) * 1e-4 for _ in range(2)]
        s = est.step(k * MS // 2, [rd(h) for h in hs], POS2)
        assert s.sensor_status == (OK, OK), k


def test_health_three_sensors_outlier_by_residual_and_fewer_used() -> None:
    pos = (13.0, 0.0, -13.0)
    est = HealthEstimator(3, HealthConfig(max_roll_rate_rad_s=100.0))  # only the residual test
    est.step(0, [rd(0.5), rd(0.5), rd(0.5)], pos)
    # the centre 0.2 m off (residuals 0.13 / 0.07 m > 0.05 m): the one that jumped is dropped
    s = est.step(MS, [rd(0.5), rd(0.7), rd(0.5)], pos)
    assert s.sensor_status == (OK, SPIKE, OK) and s.n_used == 2 and s.roll_rad == 0.0
    s2 = est.step(2 * MS, [rd(0.9), rd(0.5), rd(0.5)], pos)  # the left end 0.4 m off
    assert s2.sensor_status == (SPIKE, OK, OK) and s2.roll_rad == pytest.approx(0.0, abs=1e-15)
    s3 = est.step(3 * MS, [rd(0.5), rd(math.nan), rd(0.63)], pos)  # two left: no residual test
    assert s3.sensor_status == (OK, NO_READING, OK) and s3.valid and s3.n_used == 2
    assert s3.roll_rad == pytest.approx(math.atan(-0.13 / 26.0))


def test_health_four_sensors_slow_bias_is_rejected_by_residual() -> None:
    pos = (13.0, 4.0, -4.0, -13.0)
    est = HealthEstimator(4)
    for k in range(200):  # the second sensor drifts 1 mm per period: no spike, but a bias
        s = est.step(k * MS // 2, [rd(0.5), rd(0.5 + 1e-3 * k), rd(0.5), rd(0.5)], pos)
    assert s.sensor_status == (OK, SPIKE, OK, OK) and s.roll_rad == pytest.approx(0.0, abs=1e-15)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True)),
                          st.floats(allow_nan=True, allow_infinity=True), st.booleans()),
                min_size=1, max_size=40))
def test_health_any_input_gives_finite_output(
    seq: list[tuple[float | None, float, bool]]
) -> None:
    est = HealthEstimator(2)
    for k, (a, b, frame) in enumerate(seq):
        left = None if a is None else rd(a, frame=frame)
        s = est.step(k * MS // 2, [left, rd(b)], POS2)
        assert math.isfinite(s.roll_rad) and math.isfinite(s.roll_rate_rad_s)
        assert all(math.isfinite(h) for h in s.heights_m) and math.isfinite(s.held_for_s)
        assert s.valid <= (s.state != "invalid")


def test_health_needs_two_sensors() -> None:
    with pytest.raises(ValueError, match="at least 2 sensors"):
        HealthEstimator(1)


def test_single_sensor_source_changes_restart_the_rate() -> None:
    """Fit → single → fit while the boom heaves 40 mm up (level): the single-sensor roll drifts
    to -40 mm / 13 m, and the fit that comes back steps to 0 in one period. The rate restarts
    at each change of source (0) instead of showing that step as 6 rad/s."""
    est = HealthEstimator(2, HealthConfig(stuck_time_s=0.0))
    est.step(0, [rd(h) for h in _line(0.0, 0.5, POS2)], POS2)
    single = []
    for k in range(1, 41):  # 1 mm per period: no SPIKE
        hs = _line(0.0, 0.5 + 0.001 * k, POS2)
        single.append(est.step(k * MS // 2, [rd(math.nan), rd(hs[1])], POS2))
    assert all(x.state == "single" for x in single)
    assert single[0].roll_rate_rad_s == 0.0  # fit → single
    assert single[-1].roll_rad == pytest.approx(math.atan(0.04 / -13.0), rel=1e-9)
    back = est.step(41 * MS // 2, [rd(h) for h in hs], POS2)
    assert back.state == "fresh" and back.roll_rad == pytest.approx(0.0, abs=1e-12)
    assert back.roll_rate_rad_s == 0.0  # not (0 - atan(0.04 / -13)) / 0.5 ms = 6.2 rad/s
    other = est.step(42 * MS // 2, [rd(hs[0]), rd(math.nan)], POS2)  # the other sensor alone
    assert other.state == "single" and other.roll_rate_rad_s == 0.0


def test_new_sensor_positions_forget_the_centre_height() -> None:
    est = HealthEstimator(2, HealthConfig(stuck_time_s=0.0))
    est.step(0, [rd(0.6), rd(0.5)], POS2)
    est.clear_centre()
    assert est.step(MS // 2, [rd(math.nan), rd(0.5)], POS2).state == "held"


def test_leftover_filter_drops_the_old_pass_per_input_until_its_new_pass_begins() -> None:
    from boom_ros_toolkit.clock_jump import LeftoverFilter

    ms = 1_000_000
    tol = 20 * ms
    f = LeftoverFilter(2)
    assert f.admit(0, 900 * ms, 0, tol)  # no jump yet: everything passes
    f.jumped(1000 * ms)  # the clock went back from 1 s to 0
    assert not f.admit(0, 990 * ms, 1 * ms, tol)  # queued before the jump: dropped
    assert not f.admit(1, 995 * ms, 1 * ms, tol)
    assert f.admit(0, 1 * ms, 1 * ms, tol)  # input 0's new pass begins
    assert f.admit(0, 999 * ms, 2 * ms, tol)  # then input 0 is judged by the stamp checks
    assert not f.admit(1, 999 * ms, 2 * ms, tol)  # input 1 still sends the old pass
    assert f.admit(1, 1010 * ms, 1000 * ms, tol)  # the clock is back where it jumped from
    assert f.dropped == 3
    f.jumped(500 * ms)  # a second, shorter loop: waits for the later of the two points
    assert not f.admit(0, 800 * ms, 600 * ms, tol)
    assert f.admit(1, 800 * ms, 1000 * ms, tol)
