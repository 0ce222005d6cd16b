"""The real rig: the boom's bending mode, the valve's imperfections, the rig presets, lost runs.

Checked: the ideal rig is the rigid, ideal-valve plant (the new states stay exactly 0); the
bending mode has the frequency asked and leaves the roll mode and the paper's G(s) in place
(15 % over 0.01-0.5 Hz); the tip sensors see the deflection; dead band, null bias and
hysteresis act on the valve's input as documented; the rig section of a scenario merges its
parameters over the preset and names what is wrong; a run is lost at the first tip strike,
end stop, long saturation or non-finite sample, the same online and on a whole trace; and a
batch of drawn field-rig plants equals its single runs.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from boom_model.array_ops import SCALAR_OPS
from boom_model.metrics import LossMonitor, loss_of_trace
from boom_model.nominal_model import SuspensionModel
from boom_plant_sim.errors import ScenarioError
from boom_plant_sim.flexible_boom import CENTRE_SLOPE, bending_terms, mode_shape
from boom_plant_sim.plant import PlantParams, initial_state, make_step
from boom_plant_sim.rig_presets import PRESETS, draw_rig, nominal_rig, truth_params
from boom_plant_sim.scenario import load_scenario
from boom_sim.batch import BatchMember, run_batch
from boom_sim.calibration import FIT_BAND_HZ, rig_response_rad_m
from boom_sim.simulate import run_metrics, simulate

ROOT = Path(__file__).resolve().parents[2]
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
DT = 0.0005


def _terms(p: PlantParams) -> Any:
    return bending_terms(p.boom_inertia_kg_m2, p.spring_n_m_rad, p.relative_damping_n_m_s_rad,
                         p.gravity_n_m_rad, p.bending_frequency_hz, p.bending_damping_ratio,
                         p.boom_half_span_m)


def _run(p: PlantParams, n: int, u: Any = 0.0, state: list[float] | None = None) -> list[Any]:
    step = make_step(p, SCALAR_OPS, DT)
    s = state or initial_state(p)
    out = []
    for k in range(n):
        s = step(s, u(k) if callable(u) else u, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        out.append(s)
    return out


# ------------------------------------------------------------------ the bending mode


def test_the_ideal_rig_keeps_the_new_states_at_exactly_zero() -> None:
    states = _run(PlantParams(), 4000, u=lambda k: 2.0 * math.sin(k * 0.01))
    assert all(s[8] == 0.0 and s[9] == 0.0 for s in states)
    assert [s[10] for s in states[:3]] == [2.0 * math.sin(k * 0.01) for k in range(3)]


def test_the_mode_has_the_frequency_asked_and_leaves_the_roll_mode() -> None:
    p0 = PlantParams()
    wn_rigid = math.sqrt((p0.spring_n_m_rad + p0.gravity_n_m_rad) / p0.boom_inertia_kg_m2)
    for f in (1.5, 2.0, 3.0):
        t = _terms(PlantParams(bending_frequency_hz=f))
        a, th = t.spring_n_m_rad, t.centre_slope_rad_m
        k = np.array([[a + p0.gravity_n_m_rad, a * th], [a * th, t.stiffness_n_m + a * th * th]])
        m = np.diag([p0.boom_inertia_kg_m2, t.modal_mass_kg])
        low, high = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(m, k)).real))
        assert high / (2 * math.pi) == pytest.approx(f, rel=1e-9)
        assert low == pytest.approx(wn_rigid, rel=0.05)  # undamped; 4.4 % lower at 1.5 Hz
    assert _terms(p0) == (p0.spring_n_m_rad, p0.relative_damping_n_m_s_rad, 1.0, 0.0, 0.0, 0.0)
    assert pytest.approx(-2.7002, abs=1e-4) == CENTRE_SLOPE
    assert mode_shape(1.0) == pytest.approx(1.0)
    assert mode_shape(-0.5) == pytest.approx(-mode_shape(0.5), abs=1e-12)  # odd
    assert mode_shape(0.5) < 0.0 < mode_shape(0.9)  # a node between: the free-free shape


def test_too_low_a_bending_frequency_names_the_lowest() -> None:
    with pytest.raises(ValueError, match=r"bending_frequency_hz = 0.8: .* lowest for this boom "
                                         r"is 1\.\d+ Hz, or 0 \(rigid\)"):
        _terms(PlantParams(bending_frequency_hz=0.8))


@pytest.mark.parametrize("bending_hz", [1.5, 2.0, 3.0])
def test_the_flexible_plant_keeps_the_papers_g_within_15_percent(bending_hz: float) -> None:
    f = np.logspace(math.log10(FIT_BAND_HZ[0]), math.log10(FIT_BAND_HZ[1]), 80)
    paper = np.array([SuspensionModel().frequency_response_rad_m(float(x)) for x in f])
    g = rig_response_rad_m(PlantParams(bending_frequency_hz=bending_hz), f)
    err = np.max(np.abs(np.abs(g) / np.abs(paper) - 1.0))
    print(f"bending {bending_hz} Hz: max |G/G_paper - 1| = {100 * err:.1f} %")
    assert err <= 0.15


def test_a_deflected_boom_rings_at_its_mode_and_the_tip_sensors_see_it() -> None:
    """Valve closed, tip released from 20 mm: q rings near the mode and decays."""
    p = PlantParams(bending_frequency_hz=2.0, bending_damping_ratio=0.02)
    s0 = initial_state(p)
    s0[8] = 0.02
    states = _run(p, 8000, state=s0)  # 4 s
    q = np.array([s[8] for s in states])
    q = q - q.mean()
    spectrum = np.abs(np.fft.rfft(q * np.hanning(q.size), n=1 << 17))
    f = np.fft.rfftfreq(1 << 17, DT)
    band = (f > 1.0) & (f < 5.0)
    f_seen = float(f[band][np.argmax(spectrum[band])])
    print(f"released tip rings at {f_seen:.3f} Hz (mode 2 Hz on a free suspension; the closed "
          "valve's oil column holds the piston)")
    assert f_seen == pytest.approx(2.0, rel=0.06)
    assert np.max(np.abs(q[-800:])) < 0.01  # it decays
    from boom_plant_sim.rig import _shape_at
    assert _shape_at(13.0, 14.0) == pytest.approx(0.7196, abs=1e-4)


def test_the_passive_boom_and_the_peak_force_hold_on_the_field_rig() -> None:
    from boom_sim.calibration import drive_boom

    scenario = load_scenario(TC1, {"rig": {"preset": "field_rig"}})
    tr = simulate(scenario, "passive").trace.data
    sel = tr["t_s"] >= 20.0
    passive = float(np.max(np.abs(tr["roll_to_target_rad"][sel]))) * 180 / math.pi
    force = drive_boom(0.2, params=truth_params({}, nominal_rig(PRESETS["field_rig"])))[1]
    print(f"field_rig: passive {passive:.3f} deg (3.21 +- 5 %), force at 0.2 Hz "
          f"{force / 1e3:.2f} kN (8.7 +- 15 %)")
    assert passive == pytest.approx(3.21, rel=0.05)
    assert force == pytest.approx(8697.0, rel=0.15)


# ------------------------------------------------------------------ the valve


def _spool_after(p: PlantParams, u: float, n: int = 400) -> float:
    return float(_run(p, n, u)[-1][6])


def test_dead_band_null_bias_and_hysteresis_act_on_the_valve_input() -> None:
    db = PlantParams(valve_dead_band_v=0.4)
    assert _spool_after(db, 0.19) == 0.0  # inside the band: no flow
    # outside it the valve sees the input less half the band
    assert _spool_after(db, 1.0) == pytest.approx(_spool_after(PlantParams(), 0.8), rel=1e-12)
    bias = PlantParams(valve_null_bias_v=0.2)
    assert _spool_after(bias, 0.0) == pytest.approx(_spool_after(PlantParams(), 0.2), rel=1e-12)
    # a ramp up to 1 V and back to 0.5 V with 0.4 V of play: the input lags 0.2 V behind on
    # the way up (0.8 V at the top), holds until the command is 0.2 V below it, then follows
    hyst = PlantParams(valve_hysteresis_v=0.4)
    ramp = [min(k, 100) / 100 if k <= 100 else 1.0 - min(k - 100, 50) / 100 for k in range(200)]
    held = _run(hyst, 200, u=lambda k: ramp[k])
    assert held[100][10] == pytest.approx(0.8)
    assert held[120][10] == pytest.approx(0.8)  # command 0.8 V: still held
    assert held[-1][10] == pytest.approx(0.7)  # command 0.5 V
    assert held[20][10] == 0.0  # the first 0.2 V take up the play


def test_a_negative_null_bias_is_allowed_and_other_negatives_are_not() -> None:
    PlantParams(valve_null_bias_v=-0.1)
    with pytest.raises(ValueError, match=r"valve_dead_band_v = -0\.1: must be finite and >= 0"):
        PlantParams(valve_dead_band_v=-0.1)


# ------------------------------------------------------------------ the rig section


def test_a_rig_section_merges_its_parameters_over_the_preset() -> None:
    sc = load_scenario(TC1, {"rig": {"preset": "field_rig", "parameters": {
        "valve_dead_band_v": {"nominal": 0.5, "range": [0.2, 0.8], "source": "bench test"}}}})
    assert sc.rig_preset == "field_rig"
    assert sc.rig["valve_dead_band_v"].nominal == 0.5
    assert sc.rig["valve_dead_band_v"].source == "bench test"
    assert sc.rig["flow_gain_scale"] == PRESETS["field_rig"]["flow_gain_scale"]
    p = truth_params(sc.plant_scales, nominal_rig(sc.rig))
    assert p.valve_dead_band_v == 0.5 and p.bending_frequency_hz == 1.5
    # the scenario's plant offsets multiply the rig's draw
    q = truth_params({"flow_gain_scale": 2.0}, {"flow_gain_scale": 0.5})
    assert q.flow_gain == pytest.approx(PlantParams().flow_gain)
    assert load_scenario(TC1).rig_preset == "ideal" and not load_scenario(TC1).rig


@pytest.mark.parametrize(("rig", "message"), [
    ({"preset": "feild_rig"}, "rig.preset = 'feild_rig': must be one of 'ideal', 'paper_rig', "
                              "'field_rig'"),
    ({"parameters": {"valve_dead_band_v": {"nominal": 1.0, "range": [0.2, 0.5],
                                           "source": "x"}}},
     "rig.parameters.valve_dead_band_v.range"),
    ({"parameters": {"valve_dead_band_v": {"nominal": 0.1}}},
     "rig.parameters.valve_dead_band_v.source: missing"),
    ({"parameters": {"bending_frequency_hz": {"nominal": 2.0, "range": [0.9, 3.0],
                                              "source": "x"}}},
     "rig: parameters.bending_frequency_hz: bending_frequency_hz = 0.9"),
    ({"parameters": {"valve_deadband_v": {"nominal": 0.1, "source": "x"}}},
     "did you mean valve_dead_band_v?"),
])
def test_a_bad_rig_section_gets_one_clear_message(rig: dict[str, Any], message: str) -> None:
    with pytest.raises(ScenarioError, match=None) as info:
        load_scenario(TC1, {"rig": rig})
    assert message in str(info.value)


def test_draws_are_seeded_and_within_their_ranges() -> None:
    rig = PRESETS["field_rig"]
    a, b = draw_rig(rig, 50, seed=3), draw_rig(rig, 50, seed=3)
    assert a == b and a != draw_rig(rig, 50, seed=4)
    for name, d in rig.items():
        values = [m[name] for m in a]
        assert d.low is not None and d.high is not None
        assert min(values) >= d.low and max(values) <= d.high
        assert len(set(values)) == 50  # a real spread, not the nominal value


# ------------------------------------------------------------------ lost runs


def test_loss_is_the_first_of_its_reasons_online_and_on_a_trace() -> None:
    n = 4000
    e = np.zeros((3, n))
    y = np.zeros((3, n))
    u = np.zeros((3, n))
    e[0, 1000:] = 0.04  # tip strike at 0.5 s (2.05 deg)
    y[1, 1500] = 0.2  # end stop at 0.75 s
    u[2, 200:3000] = 10.0  # saturated from 0.1 s: lost at its 2000th sample, 1.0995 s
    mon = LossMonitor(3, DT, math.radians(2.0), 0.1, 10.0)
    for k in range(n):
        mon.update(k, e[:, k], y[:, k], u[:, k])
    online = [mon.report(i) for i in range(3)]
    whole = [loss_of_trace(DT, e[i], y[i], u[i], math.radians(2.0), 0.1, 10.0) for i in range(3)]
    assert online == whole
    assert [(r["lost_why"], r["lost_at_s"]) for r in whole] == [
        ("tip strike", 0.5), ("end stop", 0.75), ("valve saturated", pytest.approx(1.0995))]
    ok = loss_of_trace(DT, np.zeros(n), np.zeros(n), np.full(n, 9.9), 0.03, 0.1, 10.0)
    assert ok == {"lost": False, "lost_at_s": None, "lost_why": None}
    # one saturated sample is no loss, online or on a trace; a NaN is, at once
    one = loss_of_trace(DT, [0.0], [0.0], [10.0], 0.03, 0.1, 10.0)
    assert one["lost"] is False
    nan = loss_of_trace(DT, [0.0, float("nan")], [0.0, 0.0], [0.0, 0.0], 0.03, 0.1, 10.0)
    assert (nan["lost_why"], nan["lost_at_s"]) == ("non-finite", DT)


def test_a_lost_field_rig_run_is_reported_with_when_and_why() -> None:
    sc = load_scenario(TC1, {"rig": {"preset": "field_rig"}, "duration_s": 6.0,
                             "metrics": {"window_s": 2.0}})
    m = run_metrics(simulate(sc, "arc"), sc)
    print(f"field_rig, ARC, 6 s of test 1: lost {m['lost']} at {m['lost_at_s']} s "
          f"({m['lost_why']}); M_e {m['Me_deg']:.3f} deg true, {m['Me_measured_deg']:.3f} "
          "measured")
    assert m["lost"] and m["lost_why"] == "tip strike" and 0.0 < m["lost_at_s"] < 6.0
    ideal = load_scenario(TC1, {"duration_s": 6.0, "metrics": {"window_s": 2.0}})
    mi = run_metrics(simulate(ideal, "arc"), ideal)
    assert not mi["lost"] and mi["Me_measured_deg"] > mi["Me_deg"] > 0.0


# ------------------------------------------------------------------ batch = single


def _members(sc: Any, n: int) -> list[BatchMember]:
    return [BatchMember(dict(sc.plant_scales), 5 + i, rig)
            for i, rig in enumerate(draw_rig(sc.rig, n, seed=11))]


def _single(sc: Any, controller: str, m: BatchMember) -> dict[str, Any]:
    assert m.rig is not None
    return run_metrics(simulate(sc, controller, params=truth_params(m.plant_scales, m.rig),
                                seed=m.seed), sc)


@pytest.mark.parametrize("controller", ["pi", "arc"])
def test_a_batch_of_drawn_field_rig_plants_equals_its_single_runs(controller: str) -> None:
    """Every tolerance drawn, the bending mode at 3 Hz (where both loops hold)."""
    sc = load_scenario(TC1, {"rig": {"preset": "field_rig", "parameters": {
        "bending_frequency_hz": {"nominal": 3.0, "source": "the stiff end of the range"}}},
        "duration_s": 3.0, "metrics": {"window_s": 1.0}})
    members = _members(sc, 3)
    rows = run_batch(sc, controller, members)
    for m, row in zip(members, rows, strict=True):
        single = _single(sc, controller, m)
        for key in ("Me_deg", "mu_deg", "sigma_deg", "Me_measured_deg", "mu_measured_deg",
                    "max_load_N", "max_cylinder_travel_m"):
            assert row[key] == pytest.approx(single[key], rel=1e-9, abs=1e-12), key
        assert not row["lost"] and not single["lost"]
        assert row["rig"] == m.rig
    assert len({round(r["Me_deg"], 9) for r in rows}) == 3


def test_lost_batch_members_are_lost_as_their_single_runs() -> None:
    """With its mode at 1.5 Hz the paper's rig loses the boom under the ARC. Before it is lost
    the roll estimator sees a jump no boom makes (SPIKE): from there the graph's chain and the
    batch path part, so the batch runs those members again on their own, and every row is
    the single run's."""
    sc = load_scenario(TC1, {"rig": {"preset": "paper_rig"}, "duration_s": 4.0,
                             "metrics": {"window_s": 1.0}})
    members = [BatchMember(dict(sc.plant_scales), 5 + i, {**rig, "bending_frequency_hz": 1.5})
               for i, rig in enumerate(draw_rig(sc.rig, 2, seed=11))]
    rows = run_batch(sc, "arc", members)
    for m, row in zip(members, rows, strict=True):
        single = _single(sc, "arc", m)
        assert row["lost"] and single["lost"]
        assert (row["lost_why"], row["lost_at_s"]) == (single["lost_why"], single["lost_at_s"])
        assert row["Me_deg"] == single["Me_deg"]
        assert row["single_run"]
        assert row["chain_trip_why"] == "height sensor not OK"
        assert row["chain_trip_s"] < row["lost_at_s"]


# ------------------------------------------------------------------ field recordings


def _recording(tmp_path: Path, rig: str | None) -> Path:
    """A 120 s field recording: chassis roll (0.05 and 0.7 Hz) and a 12 deg slope step of the
    target (its content reaches down to 0.0083 Hz: below the motion platform's band)."""
    t = np.arange(0.0, 120.0, 0.01)
    roll = 0.03 * np.sin(2 * np.pi * 0.05 * t) + 0.01 * np.sin(2 * np.pi * 0.7 * t)
    (tmp_path / "roll.csv").write_text("t_s,value\n" + "".join(
        f"{a:.3f},{b:.6f}\n" for a, b in zip(t, roll, strict=True)))
    (tmp_path / "slope.csv").write_text("t_s,value\n0,0\n60,0\n61,0.2094\n120,0.2094\n")
    rig_line = "" if rig is None else f"rig: {{preset: {rig}}}\n"
    path = tmp_path / "field.yaml"
    path.write_text("name: field\nduration_s: 120\n" + rig_line +
                    "platform:\n  roll: {kind: csv, path: roll.csv}\n"
                    "target:\n  roll: {kind: csv, path: slope.csv}\n")
    return path


def test_a_field_recording_of_any_length_runs_on_the_field_rig(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="frequency content"):
        load_scenario(_recording(tmp_path, None))  # the ideal rig: the paper's platform
    field = load_scenario(_recording(tmp_path, "field_rig"))
    assert field.warnings == ()
    paper = load_scenario(_recording(tmp_path, "paper_rig"))
    (warning,) = paper.warnings  # the target's slope step; the roll is within the envelope
    assert "target.roll: frequency content 0.00826" in warning
    assert "paper_rig: the paper's motion platform could not do this" in warning
    (tmp_path / "roll.csv").write_text("t_s,value\n0,0\n1,nan\n")
    with pytest.raises(ScenarioError, match="not a finite number"):
        load_scenario(_recording_path(tmp_path))


def _recording_path(tmp_path: Path) -> Path:
    return tmp_path / "field.yaml"


def test_a_normal_spread_is_cut_at_the_parameters_bounds_and_must_stay_a_boom() -> None:
    sc = load_scenario(TC1, {"rig": {"preset": "field_rig", "parameters": {
        "valve_dead_band_v": {"nominal": 0.05, "sigma": 0.2, "source": "wide on purpose"}}}})
    draws = [d["valve_dead_band_v"] for d in draw_rig(sc.rig, 500, seed=1)]
    assert min(draws) == 0.0 and max(draws) > 0.3  # cut at 0 V, not negative
    with pytest.raises(ScenarioError, match=r"bending_frequency_hz = 0\.001: .* the lowest "
                                            r"for this boom is 1\.\d+ Hz"):
        load_scenario(TC1, {"rig": {"parameters": {"bending_frequency_hz": {
            "nominal": 2.0, "sigma": 0.3, "source": "a normal spread reaches 0"}}}})


def test_a_nan_command_reaches_the_spool_as_nan() -> None:
    """The play operator must not swallow a non-finite command on the scalar path."""
    s = _run(PlantParams(), 2, u=float("nan"))[-1]
    assert math.isnan(s[6]) and math.isnan(s[10])


def test_the_montecarlo_summary_ranks_a_diverged_run_last() -> None:
    from boom_sim.montecarlo import summary

    def row(me: float, lost: bool) -> dict[str, Any]:
        return {"Me_deg": me, "Me_measured_deg": me, "lost": lost,
                "lost_why": "non-finite" if lost else None}

    rows = {"arc": [row(0.1, False), row(float("nan"), True), row(0.2, False)],
            "pi": [row(0.2, False), row(0.3, False), row(0.1, False)]}
    s = summary(rows)
    arc = s["controllers"]["arc"]
    assert arc["Me_deg_median"] == 0.2 and arc["Me_deg_p95"] == math.inf
    assert arc["lost"] == 1 and arc["lost_why"] == {"non-finite": 1}
    pair = s["pairs"]["pi/arc"]
    assert pair["plants_compared"] == 2 and pair["Me_ratio_median"] in (0.5, 2.0)
