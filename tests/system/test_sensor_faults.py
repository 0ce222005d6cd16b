"""Fault injection through the whole node graph, launch-free and in lockstep.

The paper's test condition 1 input (3° platform roll at 0.1 Hz, scenarios/faults/*.yaml,
10 s, the fault at t = 5 s) runs through roll_estimator → setpoint → controller → valve_driver →
plant_sim with the real config files. A probe node records /boom/roll and /diagnostics; the
plant records the true roll to target and the voltage applied in every period
(``valve_trace``). Each test states what the valve does, what /diagnostics says and the largest
roll to target, against the safe envelope of docs/SAFETY.md (|roll to target| ≤ 1.6°: the
14 m boom tip keeps ≥ 0.1 m of its 0.5 m nominal clearance). With one sensor lost the estimator
goes on with the other and the centre height of the last two-sensor fit (single-sensor mode,
``single_sensor_max_s`` 5 s): every fault here stays inside the envelope. Without that mode
(``single_sensor_max_s: 0``: hold, then invalid, the valve at null) the locked boom follows the
platform and leaves the envelope after about 1.5 s of null valve; two tests keep that path and
say so with the measured figures. One field-like run (ISO 8608 class C road: roll and heave)
shows what the heave costs the single-sensor estimate and what happens after 5 s of it.

The valve-at-null assertions depend on the controller's hold on ``valid = false``
(CylinderSetpoint.valid, ControllerStatus.holding), built at the same time as this file.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from boom_sensors.sensor_health import CLASS_NAMES
from fault_runs import Run, run_fault

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"

DT = 0.0005
FAULT_START_S = 5.0
HOLD_MAX_S = 0.2  # config/roll_estimator.yaml
SENSOR_TIMEOUT_S = 0.01  # config/roll_estimator.yaml: the hold starts after it
SAFE_ROLL_DEG = 1.6  # docs/SAFETY.md
LEFT, RIGHT = 0, 1
OK, NO_COMMUNICATION, NO_READING, STUCK, SPIKE = (
    CLASS_NAMES.index(n) for n in ("OK", "NO_COMMUNICATION", "NO_READING", "STUCK", "SPIKE"))


def _assert_common(run: Run) -> None:
    assert run.roll_deg.size == 20000 and run.lost == 0
    assert np.all(np.isfinite(run.roll_deg)) and np.all(np.isfinite(run.valve_v))
    assert len(run.est) == 20000  # one estimate per period, also without a sensor
    assert run.max_roll_deg(1.0, FAULT_START_S) < 0.1  # ARC before the fault: ~0.02°


def _single_sensor(run: Run, t0: float, t1: float, lost: int) -> None:
    """Every estimate in [t0, t1) comes from the other sensor alone, valid, not held, and close
    to the true roll to target (test 1 has no heave: the held centre height stays right)."""
    during = run.est_between(t0, t1)
    assert during and all(e[1] and e[2] == 0.0 and e[5] == 1 and e[3][1 - lost] == OK
                          for e in during)
    err = [abs(math.degrees(e[4]) - run.roll_deg[run.k(e[0])]) for e in during]
    # measured 0.009–0.010°: the laser noise over the 13 m lever (σ 0.5 mm / 13 m = 0.0022°)
    assert max(err) < 0.02


def _estimate_warns_single(run: Run, t0: float, t1: float, sensor: str) -> None:
    est = run.diag("roll estimate", t0, t1)
    assert est and all(lv == 1 and msg.startswith(f"single sensor {sensor}, centre height")
                       for lv, msg, _ in est)


# --- dropout 0.1 s and 2 s: single-sensor mode --------------------------------------------------


@pytest.fixture(scope="module")
def dropout_short() -> Run:
    return run_fault("tc1_dropout_0p1s")


def test_short_dropout_goes_on_with_the_other_sensor(dropout_short: Run) -> None:
    run = dropout_short
    _assert_common(run)
    during = run.est_between(FAULT_START_S, FAULT_START_S + 0.1)
    # within sensor_timeout_s (10 ms) the left sensor's last reading is reused; then it is
    # NO_COMMUNICATION, the right one stays OK
    statuses = [e[3] for e in during]
    assert statuses[0] == (OK, OK) and statuses[-1] == (NO_COMMUNICATION, OK)
    assert sum(s[LEFT] == NO_COMMUNICATION for s in statuses) == pytest.approx(180, abs=2)
    _single_sensor(run, FAULT_START_S + SENSOR_TIMEOUT_S + DT, FAULT_START_S + 0.1, LEFT)
    after = run.est_between(FAULT_START_S + 0.1, 10.0)
    assert all(e[1] and e[3] == (OK, OK) and e[5] == 2 for e in after)
    assert run.zero_v(FAULT_START_S, FAULT_START_S + 0.2) == 0  # the valve keeps working
    # the largest roll to target: measured 0.017° (docs/SAFETY.md), as without the fault
    assert run.max_roll_deg(FAULT_START_S, 10.0) < 0.1 < SAFE_ROLL_DEG


def test_short_dropout_diagnostics(dropout_short: Run) -> None:
    run = dropout_short
    left = run.diag("height sensor left", FAULT_START_S, FAULT_START_S + 0.1)
    assert any(lv == 2 and msg.startswith("NO_COMMUNICATION for") for lv, msg, _ in left)
    _estimate_warns_single(run, FAULT_START_S + SENSOR_TIMEOUT_S, FAULT_START_S + 0.1, "right")
    assert not any(lv == 2 for lv, _, _ in run.diag("roll estimate", 1.0, 10.0))
    back = run.diag("height sensor left", FAULT_START_S + 0.1, FAULT_START_S + 0.2)
    assert back and back[0][0] == 1 and back[0][1].startswith("OK;")  # OK after faults: WARN
    final = run.diag("height sensor left", 9.0, 10.0)[-1][2]
    assert int(final["no_communication"]) == pytest.approx(180, abs=2)


def test_long_dropout_stays_in_the_envelope_on_one_sensor() -> None:
    run = run_fault("tc1_dropout_2s")
    _assert_common(run)
    _single_sensor(run, FAULT_START_S + SENSOR_TIMEOUT_S + DT, FAULT_START_S + 2.0, LEFT)
    _estimate_warns_single(run, FAULT_START_S + SENSOR_TIMEOUT_S, FAULT_START_S + 2.0, "right")
    left = run.diag("height sensor left", FAULT_START_S, FAULT_START_S + 2.0)
    assert left and all(lv == 2 and msg.startswith("NO_COMMUNICATION") for lv, msg, _ in left)
    assert run.zero_v(FAULT_START_S, 10.0) == 0
    # measured 0.017°; with the valve at null instead (next test) 2.03° by 7 s
    assert run.max_roll_deg(FAULT_START_S, 10.0) < 0.1


# --- dropout 2 s without single-sensor mode: hold, invalid, null, out of the envelope ----------


def test_long_dropout_without_single_sensor_mode_parks_the_valve_and_leaves_the_envelope(
) -> None:
    """single_sensor_max_s 0: held for hold_max_s, then valid = false → the controller holds →
    0 V applied until the sensor is back. With the valve at null the cylinder is locked and the
    boom follows the platform roll (test 1: 1.9°/s at t = 5 s): it stays in the envelope for
    about 1.5 s of null valve and then leaves it (docs/SAFETY.md). A few periods of latency
    through the chain are allowed after the estimate turns invalid.
    """
    run = run_fault("tc1_dropout_2s", {"single_sensor_max_s": 0.0})
    _assert_common(run)
    t_inv = FAULT_START_S + SENSOR_TIMEOUT_S + HOLD_MAX_S
    held = run.est_between(FAULT_START_S, t_inv)
    assert all(e[1] for e in held)
    assert all(e[5] == 0 for e in held if e[3][LEFT] == NO_COMMUNICATION)
    invalid = run.est_between(t_inv + DT, FAULT_START_S + 2.0)
    assert invalid and all(not e[1] for e in invalid)
    assert invalid[-1][2] == pytest.approx(2.0 - SENSOR_TIMEOUT_S, abs=2 * DT)
    est = run.diag("roll estimate", t_inv, FAULT_START_S + 2.0)
    assert est and est[0][0] == 2 and est[0][1].startswith("invalid: held")
    k0, k1 = run.k(t_inv) + 10, run.k(FAULT_START_S + 2.0)
    assert np.all(run.valve_v[k0:k1] == 0.0), np.count_nonzero(run.valve_v[k0:k1])
    assert run.max_roll_deg(FAULT_START_S, t_inv + 1.0) < SAFE_ROLL_DEG
    # until the sensor is back at 7 s: measured 2.03° (first beyond 1.6° at t = 6.74 s),
    # outside the envelope, below the 3.27° passive amplitude of test 1
    peak = run.max_roll_deg(FAULT_START_S, FAULT_START_S + 2.0)
    assert SAFE_ROLL_DEG < peak < 3.27
    # the sensor is back at 7 s, but the boom has rolled so far that the left tip is closer
    # than the laser's 0.05 m near limit: OUT_OF_RANGE (in the field: ground contact)
    back = run.diag("height sensor left", FAULT_START_S + 2.0, 10.0)
    assert any(lv == 2 and msg.startswith("OUT_OF_RANGE") for lv, msg, _ in back)
    # whenever both sensors are OK again the estimate is fresh (how fast the boom comes back
    # is the controller's re-engagement, docs/SAFETY.md "Controller hold and re-engage")
    after = [e for e in run.est_between(FAULT_START_S + 2.0, 10.0) if e[3] == (OK, OK)]
    assert all(e[1] and e[2] == 0.0 for e in after)


# --- stuck sensor -------------------------------------------------------------------------------


def test_stuck_sensor_is_detected_after_stuck_time_and_left_out() -> None:
    run = run_fault("tc1_stuck")
    _assert_common(run)
    stuck = [e for e in run.est_between(FAULT_START_S, FAULT_START_S + 2.0) if e[3][RIGHT] == STUCK]
    assert stuck
    # detected after stuck_time_s = 0.1 s of one constant value (used until then: the roll
    # error grows with the true roll's change over those 0.1 s)
    assert stuck[0][0] == pytest.approx(FAULT_START_S + 0.1, abs=3 * DT)
    assert all(e[3][RIGHT] == STUCK for e in run.est_between(stuck[0][0], FAULT_START_S + 2.0))
    _single_sensor(run, stuck[0][0], FAULT_START_S + 2.0, RIGHT)
    right = run.diag("height sensor right", FAULT_START_S, FAULT_START_S + 2.0)
    assert any(lv == 2 and msg.startswith("STUCK for") for lv, msg, _ in right)
    _estimate_warns_single(run, stuck[0][0], FAULT_START_S + 2.0, "left")
    assert run.zero_v(FAULT_START_S, 10.0) == 0
    # measured 0.017°; at null (single_sensor_max_s 0) 1.7° by 7 s
    assert run.max_roll_deg(FAULT_START_S, 10.0) < 0.1


# --- spike train --------------------------------------------------------------------------------


def test_spike_train_is_rejected_and_control_continues() -> None:
    run = run_fault("tc1_spike_train")
    _assert_common(run)
    during = run.est_between(FAULT_START_S, FAULT_START_S + 2.0)
    spikes = [e for e in during if e[3][LEFT] == SPIKE]
    assert len(spikes) == 40  # every spike (one period each, every 50 ms) is caught
    assert all(e[1] and e[2] == 0.0 for e in during)  # always valid, never held
    assert all(e[5] == 1 for e in spikes)  # each a one-period single-sensor estimate
    # the 0.15 m spikes would be 0.33° of roll each: the estimate never sees them
    assert max(abs(e[4]) for e in during) < math.radians(0.1)
    assert run.zero_v(FAULT_START_S, FAULT_START_S + 2.0) == 0
    assert run.max_roll_deg(FAULT_START_S, 10.0) < 0.1
    left = run.diag("height sensor left", FAULT_START_S, FAULT_START_S + 2.0)
    assert any(lv == 1 and msg.startswith("SPIKE for") for lv, msg, _ in left)
    final = run.diag("height sensor left", 9.0, 10.0)[-1][2]
    assert final["spike"] == "40"


# --- no reading (+Inf) for 0.5 s ----------------------------------------------------------------


def test_no_reading_goes_on_with_the_other_sensor_at_once() -> None:
    run = run_fault("tc1_no_reading_0p5s")
    _assert_common(run)
    during = run.est_between(FAULT_START_S, FAULT_START_S + 0.5)
    assert all(e[3] == (OK, NO_READING) for e in during)  # no sample-and-hold: at once
    _single_sensor(run, FAULT_START_S, FAULT_START_S + 0.5, RIGHT)
    right = run.diag("height sensor right", FAULT_START_S, FAULT_START_S + 0.5)
    assert right and right[0][0] == 2 and right[0][1].startswith("NO_READING for")
    assert run.zero_v(FAULT_START_S, 10.0) == 0
    assert run.max_roll_deg(FAULT_START_S, 10.0) < 0.1


def test_no_reading_without_single_sensor_mode_holds_then_parks_the_valve() -> None:
    run = run_fault("tc1_no_reading_0p5s", {"single_sensor_max_s": 0.0})
    _assert_common(run)
    during = run.est_between(FAULT_START_S, FAULT_START_S + 0.5)
    t_inv = FAULT_START_S - DT + HOLD_MAX_S  # held since the last good period, 4.9995 s
    assert all(e[1] for e in during if e[0] < t_inv + DT / 2)
    assert all(not e[1] for e in during if e[0] > t_inv + DT / 2)
    k0, k1 = run.k(t_inv) + 10, run.k(FAULT_START_S + 0.5)
    assert np.all(run.valve_v[k0:k1] == 0.0), np.count_nonzero(run.valve_v[k0:k1])
    # 0.3 s of null valve: inside the envelope (measured 0.03°; 0.99° in the swing after)
    assert run.max_roll_deg(FAULT_START_S, FAULT_START_S + 0.6) < SAFE_ROLL_DEG


# --- field-like motion with heave: the cost of a held centre height, and its time limit --------


def test_field_dropout_single_sensor_then_hold_then_null_stays_in_the_envelope() -> None:
    """ISO 8608 class C road at 4 m/s (roll 1.4° r.m.s., heave 22 mm r.m.s.), left sensor
    silent 3–9 s: single-sensor mode to 8.01 s (single_sensor_max_s 5 s after the last fit at
    3.01 s), held to 8.21 s (hold_max_s), invalid and 0 V until the sensor is back."""
    run = run_fault("iso8608c_dropout_6s")
    assert run.roll_deg.size == 20000 and run.lost == 0 and len(run.est) == 20000
    t0 = 3.0 + SENSOR_TIMEOUT_S  # the last two-sensor fit
    single = run.est_between(t0 + DT, t0 + 5.0)
    assert single and all(e[1] and e[2] == 0.0 and e[5] == 1 for e in single)
    # the heave moved the centre height by up to 37 mm since the fit: the estimate is off by
    # Δh_c / 13 m, measured 0.167° against the truth
    err = [abs(math.degrees(e[4]) - run.roll_deg[run.k(e[0])]) for e in single]
    assert 0.02 < max(err) < 0.3
    held = run.est_between(t0 + 5.0 + DT, t0 + 5.0 + HOLD_MAX_S)
    assert held and all(e[1] and e[2] > 0.0 for e in held)
    invalid = run.est_between(t0 + 5.0 + HOLD_MAX_S + DT, 9.0)
    assert invalid and all(not e[1] for e in invalid)
    k0, k1 = run.k(t0 + 5.0 + HOLD_MAX_S) + 10, run.k(9.0)
    assert np.all(run.valve_v[k0:k1] == 0.0), np.count_nonzero(run.valve_v[k0:k1])
    assert run.zero_v(0.5, t0 + 5.0 + HOLD_MAX_S) == 0
    # measured: 0.05° before the fault, 0.16° single-sensor, 0.32° at null, 0.43° after; with
    # single_sensor_max_s 0 (5.8 s at null) 1.68°, beyond the envelope from 7.32 s
    assert run.max_roll_deg(0.5, 3.0) < 0.1
    assert run.max_roll_deg(3.0, 10.0) < SAFE_ROLL_DEG
