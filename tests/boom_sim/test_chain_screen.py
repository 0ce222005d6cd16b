"""The batch path's screen finds the period the graph's chain would leave it, as the chain does.

`boom_sim.batch.ChainScreen` repeats, vectorised, the checks of the roll estimator and the
gates that fault-free readings can fail. Here it is held against the estimator itself
(`HealthEstimator`, run one reading at a time) on seeded readings with a spike, a stuck
sensor, a reading out of range and a held (slow) sensor, and against the valve logic's soft
stroke limits.
"""

from __future__ import annotations

import numpy as np
import pytest

from boom_arc_controller.input_guards import InputBounds
from boom_drivers.valve_driver_params import SCHEMA as VALVE_SCHEMA
from boom_drivers.valve_logic import ValveLogic
from boom_sensors.sensor_health import OK, HealthConfig, HealthEstimator, RawReading
from boom_sim.batch import TRIP_REASONS, ChainScreen

DT_NS = 500_000
POS = (13.0, -13.0)
LIMITS = (0.05, 12.0)
K = 600


def _readings(seed: int, hold: int) -> np.ndarray:
    """(K, 2, 6) float32-valued heights of six runs: a slow roll, noise, and one event each.

    Run 0 is clean; 1 spikes by 5 cm at k = 200; 2 sticks from k = 100; 3 leaves the range
    at k = 300; 4 jumps by a roll rate no boom has; 5 is clean. ``hold``: every reading is
    held for this many periods (a slow sensor read every period).
    """
    rng = np.random.default_rng(seed)
    k = np.arange(K)[:, None]
    roll = 0.01 * np.sin(2 * np.pi * k * 5e-4 * np.linspace(0.5, 1.5, 6)[None, :])
    h = np.empty((K, 2, 6))
    for i, y in enumerate(POS):
        h[:, i, :] = 0.5 + y * np.tan(roll) + 0.5e-3 * rng.standard_normal((K, 6))
    h = np.round(h / 1e-4) * 1e-4
    h[200:, 0, 1] += 0.05
    h[100:, 1, 2] = h[100, 1, 2]
    h[300:, 0, 3] = 13.0
    h[400:, 0, 4] += 0.02
    h[400:, 1, 4] -= 0.02
    if hold > 1:
        h = h[(np.arange(K) // hold) * hold]
    return h.astype(np.float32).astype(np.float64)


def _first_not_ok(config: HealthConfig, h: np.ndarray, run: int) -> int:
    est = HealthEstimator(2, config)
    b = InputBounds()
    for k in range(K):
        t = k * DT_NS
        s = est.step(t, [RawReading(float(h[k, i, run]), *LIMITS, True, t) for i in (0, 1)],
                     POS, t)
        if any(c != OK for c in s.sensor_status) or abs(s.roll_rate_rad_s) > \
                b.roll_rate_abs_max_rad_s or abs(s.roll_rad) > b.roll_abs_max_rad:
            return k
    return -1


@pytest.mark.parametrize(("hold", "config"), [
    (1, HealthConfig(stuck_time_s=0.02)),
    (20, HealthConfig(stuck_time_s=0.1, sensor_update_period_s=0.01, height_noise_std_m=2e-3)),
])
def test_the_screen_trips_where_the_estimator_first_classes_a_sensor(
        hold: int, config: HealthConfig) -> None:
    h = _readings(7, hold)
    screen = ChainScreen(config, POS, LIMITS, VALVE_SCHEMA.defaults(), 6, DT_NS)
    for k in range(K):
        left, right = h[k, 0], h[k, 1]
        screen.heights(k, (left, right), np.arctan((left - right) / (POS[0] - POS[1])))
    expected = [_first_not_ok(config, h, r) for r in range(6)]
    assert screen.trip_k.tolist() == expected
    assert expected[0] == expected[5] == -1  # clean runs never trip
    assert sum(k > 0 for k in expected) >= 2  # the stuck sensor and the range at least
    assert {TRIP_REASONS[w] for w, k in zip(screen.why, expected, strict=True) if k >= 0} <= {
        "height sensor not OK", "roll estimate out of bounds"}


def test_the_screen_trips_where_the_valve_logic_refuses_a_command() -> None:
    values = VALVE_SCHEMA.defaults()
    logic = ValveLogic(values)
    logic.active = True
    logic.reset_watchdog()
    strokes = np.array([0.0, 0.0969, 0.0971, -0.0971, -0.0971, np.nan])
    volts = np.array([5.0, 5.0, 5.0, 5.0, -5.0, 1.0])
    screen = ChainScreen(HealthConfig(), POS, LIMITS, values, 6, DT_NS)
    screen.command(0, strokes, volts)
    refused = []
    for y, u in zip(strokes, volts, strict=True):
        logic.position(float(y))
        refused.append(logic.command(float(u), True, 0).mode == "soft_limit")
    assert (screen.trip_k == 0).tolist() == refused == [False, False, True, False, True, True]
    assert {TRIP_REASONS[w] for w in screen.why[screen.trip_k == 0]} == {"soft stroke limit"}


def test_the_cases_trip_as_designed() -> None:
    """The readings above do what their docstring says (else the comparison proves little)."""
    fast = _readings(7, 1)
    trips = [_first_not_ok(HealthConfig(stuck_time_s=0.02), fast, r) for r in range(6)]
    assert trips[1] == 200 and trips[3] == 300 and trips[4] == 400
    assert 100 < trips[2] <= 100 + 0.02 / (DT_NS * 1e-9) + 1


def test_a_command_the_valve_would_clip_or_slew_leaves_the_batch_path() -> None:
    values = VALVE_SCHEMA.defaults()
    screen = ChainScreen(HealthConfig(), POS, LIMITS, values, 3, DT_NS)
    screen.command(0, np.zeros(3), np.array([9.9, -10.5, np.nan]))
    assert screen.trip_k.tolist() == [-1, 0, 0]
    assert [TRIP_REASONS[w] for w in screen.why[1:]] == [
        "beyond the valve's voltage limit", "non-finite command"]
    slewed = ChainScreen(HealthConfig(), POS, LIMITS, {**values, "slew_rate_v_s": 100.0}, 2,
                         DT_NS)
    slewed.command(4, np.zeros(2), np.zeros(2))
    assert slewed.trip_k.tolist() == [4, 4]
