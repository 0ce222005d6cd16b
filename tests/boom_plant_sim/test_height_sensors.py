"""Height sensors as sprayers carry them: update rate, response, dropped echoes, the canopy.

The model alone (boom_plant_sim.height_sensors), its place in the scenario (kind and target
from the rig preset unless the file names them, the kind's figures unless the file sets them)
and in the rig (a batch of ultrasonic runs over canopy equals its single runs).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from boom_plant_sim.errors import ScenarioError
from boom_plant_sim.height_sensors import HEIGHT_SENSOR_KINDS, HeightSensorModel
from boom_plant_sim.scenario import load_scenario
from boom_sim.batch import BatchMember, run_batch
from boom_sim.simulate import run_metrics, simulate

ROOT = Path(__file__).resolve().parents[2]
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
DT = 0.0005
US = HEIGHT_SENSOR_KINDS["ultrasonic"]


def _model(kind: Any = US, canopy: tuple[float, float, float] | None = None,
           seed: int = 1) -> HeightSensorModel:
    return HeightSensorModel(kind, DT, 1e-9, canopy, [np.random.default_rng(seed)], 0.0,
                             (0.5, 0.5))


def _readings(m: HeightSensorModel, d: Any, n: int, noise: float = 0.0) -> np.ndarray:
    out = []
    for k in range(n):
        dk = d(k) if callable(d) else d
        out.append(m.read(k, dk, dk, (noise, noise)))
    return np.array(out)


def test_an_ultrasonic_sensor_reads_at_10_hz_through_its_filter() -> None:
    quiet = replace(US, dropout_probability=0.0)
    r = _readings(_model(quiet), lambda k: 0.5 if k < 1000 else 0.6, 4000)[:, 0]
    changes = np.flatnonzero(np.diff(r)) + 1
    assert set(changes % 200) == {0}  # a new reading every 200 periods (10 Hz at 2 kHz)
    # a 0.1 m step at t = 0.5 s, read through the 0.12 s filter: 63 % after one time constant
    at = {round(float(k) * DT, 3): float(r[k]) for k in changes}
    # the reading at 0.6 s has been through 201 filter steps of the step (periods 1000-1200)
    assert at[0.6] == pytest.approx(0.5 + 0.1 * (1 - math.exp(-201 * DT / 0.12)), rel=1e-9)
    assert r[-1] == pytest.approx(0.6, abs=1e-6)


def test_dropped_echoes_repeat_the_last_reading_at_their_rate() -> None:
    lossy = replace(US, dropout_probability=0.25, update_hz=2000.0, response_s=0.0)
    m = _model(lossy)
    noise = np.random.default_rng(5).standard_normal(20_000)
    r = np.array([m.read(k, 0.5, 0.5, (noise[k], noise[k])) for k in range(20_000)])[:, 0]
    repeated = np.mean(np.diff(r) == 0.0)
    assert repeated == pytest.approx(0.25, abs=0.02)


def test_the_canopy_is_a_correlated_field_along_the_track_seen_through_the_footprint() -> None:
    sigma, corr, speed = 0.05, 5.0, 3.0
    spot = replace(US, update_hz=2000.0, response_s=0.0, dropout_probability=0.0,
                   footprint_m=0.0)
    m = _model(spot, (sigma, corr, speed))
    n = 400_000  # 200 s: 600 m of track, 120 correlation lengths
    r = 0.5 - _readings(m, 0.5, n)
    left, right = r[:, 0], r[:, 1]
    assert np.std(left) == pytest.approx(sigma, rel=0.15)
    # a quarter of the correlation length: its estimate from 480 such lengths scatters by
    # about 0.03 (seeds 1-3: 0.75-0.80 per track); at a whole length it would scatter by 0.1
    lag = round(0.25 * corr / speed / DT)
    rho = np.mean([np.corrcoef(x[:-lag], x[lag:])[0, 1] for x in (left, right)])
    assert rho == pytest.approx(math.exp(-0.25), abs=0.05)
    assert abs(np.corrcoef(left, right)[0, 1]) < 0.15  # each boom end its own track
    # the 0.3 m beam averages the field: less variance between neighbouring periods
    wide = _readings(_model(replace(spot, footprint_m=0.3), (sigma, corr, speed)), 0.5, 20_000)
    assert np.std(np.diff(wide[:, 0])) < 0.5 * np.std(np.diff(left[:20_000]))


def test_the_file_chooses_the_sensors_and_the_kind_fills_their_figures() -> None:
    assert load_scenario(TC1).sensors.paper_laser
    us = load_scenario(TC1, {"sensors": {"height_sensor": "ultrasonic",
                                         "height_target": "canopy"}}).sensors
    assert (us.height_sensor, us.height_target) == ("ultrasonic", "canopy")
    assert us.height_update_hz == US.update_hz and us.height_noise_std_m == US.noise_std_m
    assert not us.paper_laser
    own = load_scenario(TC1, {"sensors": {"height_sensor": "radar",
                                          "height_noise_std_m": 0.01}}).sensors
    assert (own.height_sensor, own.height_target) == ("radar", "soil")
    assert own.height_noise_std_m == 0.01
    assert own.height_update_hz == HEIGHT_SENSOR_KINDS["radar"].update_hz
    field = load_scenario(TC1, {"rig": {"preset": "field_rig"}}).sensors
    assert (field.height_sensor, field.height_target) == ("ultrasonic", "canopy")
    laser_field = load_scenario(TC1, {"rig": {"preset": "field_rig"},
                                      "sensors": {"height_sensor": "laser"}}).sensors
    assert (laser_field.height_sensor, laser_field.height_target) == ("laser", "canopy")
    with pytest.raises(ScenarioError, match=r"sensors\.height_sensor = 'sonar': must be one "
                                            r"of 'laser', 'ultrasonic', 'radar'"):
        load_scenario(TC1, {"sensors": {"height_sensor": "sonar"}})


def test_a_batch_of_slow_sensors_over_canopy_equals_its_single_runs() -> None:
    """Each member its own canopy and lost echoes, drawn in blocks as the single run draws."""
    sc = load_scenario(TC1, {"duration_s": 3.0, "metrics": {"window_s": 1.0}, "sensors": {
        "height_sensor": "ultrasonic", "height_target": "canopy"}})
    members = [BatchMember(dict(sc.plant_scales), s) for s in (3, 4)]
    rows = run_batch(sc, "pi", members)
    singles = [run_metrics(simulate(sc, "pi", seed=m.seed), sc) for m in members]
    for row, single in zip(rows, singles, strict=True):
        for key in ("Me_deg", "Me_measured_deg", "mu_measured_deg", "max_load_N"):
            assert row[key] == pytest.approx(single[key], rel=1e-9, abs=1e-12), key
        assert row["chain_trip_s"] is None and not row["single_run"]
    a, b = singles
    assert a["Me_measured_deg"] != b["Me_measured_deg"]  # each seed its own canopy
    assert a["Me_measured_deg"] > 0.05  # far from the laser's


def test_the_estimator_is_set_for_the_sensors_it_reads() -> None:
    """A 10 Hz sensor read every period holds its reading: with the lasers' settings the
    estimator takes the steps for spikes and the holds for stuck sensors; with the
    settings for the kind (update period, stuck time, noise) a working sensor stays OK."""
    from boom_plant_sim.rig_presets import nominal_rig, truth_params
    from boom_plant_sim.signals import input_signals
    from boom_sim.chain import ChainParams
    from boom_sim.simulate import ControlConfig, run_chain, sensor_chain_params

    sc = load_scenario(TC1, {"duration_s": 2.0, "metrics": {"window_s": 1.0}, "sensors": {
        "height_sensor": "ultrasonic", "height_target": "canopy"}})
    est = sensor_chain_params(sc.sensors, sc.control_period_s).estimator
    assert (est["sensor_update_period_s"], est["stuck_time_s"]) == pytest.approx((0.1, 1.0))
    assert est["height_noise_std_m"] == US.noise_std_m
    params = truth_params(sc.plant_scales, nominal_rig(sc.rig))
    not_ok = {}
    for name, chain_params in (("kind", None), ("laser", ChainParams())):
        _, chain = run_chain(input_signals(sc), params, "pi", ControlConfig(), sc.sensors, 3,
                             lambda *a: None, chain_params=chain_params)
        not_ok[name] = chain.stats.sensor_not_ok
    assert not_ok["kind"] == 0
    assert not_ok["laser"] >= 10


def test_the_range_messages_say_what_the_sensor_is() -> None:
    from sensor_msgs.msg import Range

    from boom_plant_sim.plant_sim_node import _range_msg

    r = _range_msg("boom_height_left", US)
    assert r.radiation_type == Range.ULTRASOUND
    assert (r.min_range, r.max_range) == pytest.approx((0.23, 3.05))
    assert _range_msg("x").radiation_type == Range.INFRARED


def test_the_estimator_settings_follow_the_sensors_real_update_interval() -> None:
    from boom_sim.simulate import estimator_parameters

    # a reading every period (0, or at least the control rate): the defaults, but the noise
    assert estimator_parameters(0.0, 0.5e-3, DT) == {}
    assert estimator_parameters(2000.0, 0.5e-3, DT) == {}
    assert estimator_parameters(5000.0, 3e-3, DT) == {"height_noise_std_m": 3e-3}
    # 20 Hz read at 2 kHz: a new reading every 100 periods; ten readings of stuck time
    radar = estimator_parameters(20.0, 5e-3, DT)
    assert radar == pytest.approx({"sensor_update_period_s": 0.05, "stuck_time_s": 0.5,
                                   "height_noise_std_m": 5e-3})
    # 700 Hz at 2 kHz: every 3 periods (the model's interval, not 1/700 s); the stuck time
    # never below the default 0.1 s
    fast = estimator_parameters(700.0, 1e-3, DT)
    assert fast["sensor_update_period_s"] == pytest.approx(3 * DT)
    assert fast["stuck_time_s"] == 0.1
