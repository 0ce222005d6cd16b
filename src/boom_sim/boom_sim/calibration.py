"""The calibration figures the simulated plant must keep (docs/MODEL.md), measured on the plant.

Each function runs the truth plant (default parameters, no scenario offsets) the way the paper
obtained its figure; ``boom-sim calibrate`` prints them all and tests/boom_sim/test_calibration.py
asserts them.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from boom_arc_controller.controllers import PiConfig, PiController
from boom_arc_controller.setpoint import SetpointSample
from boom_model.array_ops import SCALAR_OPS
from boom_model.nominal_model import DEG, SuspensionModel
from boom_plant_sim.plant import PlantParams, initial_state, make_step
from boom_plant_sim.scenario import load_scenario
from boom_sim.simulate import simulate

__all__ = ["drive_boom", "no_load_speed_m_s", "passive_test_1_deg", "working_range_force_n"]

DT_S = 0.0005


def drive_boom(frequency_hz: float, roll_amplitude_deg: float = 6.0,
               params: PlantParams | None = None) -> tuple[float, float]:
    """Drive the boom to ±roll_amplitude_deg with the platform still.

    The paper's PI servo drives the cylinder with a sine of amplitude
    roll_amplitude_deg / |G(j 2π f)| so that the boom rolls about ±roll_amplitude_deg.

    Returns:
        (boom roll amplitude in deg, largest |A (P_A − P_B)| in N) over one period after 12 s
        of settling (five time constants of the roll mode).
    """
    p = params or PlantParams()
    amp_m = roll_amplitude_deg * DEG / abs(SuspensionModel().frequency_response_rad_m(frequency_hz))
    w = 2.0 * math.pi * frequency_hz
    step = make_step(p, SCALAR_OPS, DT_S)
    state = initial_state(p)
    servo = PiController(PiConfig(), DT_S, SCALAR_OPS)
    n0 = round(12.0 / DT_S)
    n = n0 + round(1.0 / frequency_hz / DT_S)
    u_hold = 0.0
    roll_max = force_max = 0.0
    for k in range(n):
        t = k * DT_S
        sp = SetpointSample(amp_m * math.sin(w * t), amp_m * w * math.cos(w * t), 0.0, 0.0, 0.0)
        u = servo.step(sp, state[2], state[3], state[4] - state[5])
        state = step(state, u_hold, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        u_hold = u
        if k >= n0:
            roll_max = max(roll_max, abs(state[0]))
            force_max = max(force_max, abs(p.area_m2 * (state[4] - state[5])))
    return roll_max / DEG, force_max


def working_range_force_n(
    frequencies_hz: tuple[float, ...] = (0.05, 0.1, 0.15, 0.2)
) -> dict[float, float]:
    """Largest cylinder force for ±6° boom roll at each frequency (paper: 8697 N max)."""
    return {f: drive_boom(f)[1] for f in frequencies_hz}


def no_load_speed_m_s(params: PlantParams | None = None) -> float:
    """Steady piston speed at +10 V with the suspension path removed (paper: about 0.41 m/s)."""
    p = replace(params or PlantParams(), spring_n_m_rad=0.0, relative_damping_n_m_s_rad=0.0)
    step = make_step(p, SCALAR_OPS, DT_S)
    state = initial_state(p)
    v = []
    for k in range(round(0.2 / DT_S)):
        state = step(state, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if k * DT_S >= 0.1:
            v.append(state[3])
    return float(np.mean(v))


def passive_test_1_deg(scenario_path: Path) -> float:
    """Boom roll amplitude to target of the paper's test 1 with the valve closed (3.21°)."""
    scenario = load_scenario(scenario_path)
    tr = simulate(scenario, "passive").trace.data
    t0, t1 = scenario.metrics.resolve(scenario.duration_s)
    sel = (tr["t_s"] >= t0) & (tr["t_s"] < t1)
    return float(np.max(np.abs(tr["roll_to_target_rad"][sel]))) / DEG


def report(scenario_dir: Path) -> tuple[str, dict[str, Any]]:
    """All calibration figures against their targets: (markdown table, JSON data)."""
    from boom_sim.identify import identify

    ident = identify()
    forces = working_range_force_n()
    speed = no_load_speed_m_s()
    passive = passive_test_1_deg(scenario_dir / "paper_tc1.yaml")
    paper = SuspensionModel()
    f = np.logspace(-2, 0, 50)
    gerr = max(
        abs(
            abs(ident.model.frequency_response_rad_m(x)) / abs(paper.frequency_response_rad_m(x))
            - 1
        )
        for x in f
    )
    rows = [
        ("roll natural frequency (identified)", f"{ident.model.natural_frequency_hz:.4f} Hz",
         "0.225 Hz ± 5 %"),
        ("roll damping ratio (identified)", f"{ident.model.damping_ratio:.4f}", "0.295 ± 20 %"),
        ("max \\|G_fit/G_paper − 1\\| over 0.01–1 Hz", f"{100 * gerr:.2f} %", "≤ 15 %"),
        ("identification fit", f"{ident.fit_percent:.2f} %", "paper 97.4 %"),
        ("passive test 1, boom roll amplitude", f"{passive:.3f} deg", "3.21 deg ± 5 %"),
        ("largest cylinder force, ±6° at 0.05/0.1/0.15/0.2 Hz",
         " / ".join(f"{v / 1e3:.2f}" for v in forces.values()) + " kN", "8.7 kN ± 15 % (max)"),
        ("10 V no-load speed", f"{speed:.3f} m/s", "0.41 m/s ± 10 %"),
    ]
    text = "| quantity | this plant | target |\n|---|---|---|\n" + "\n".join(
        f"| {a} | {b} | {c} |" for a, b, c in rows)
    data = {"identified": ident.to_json(), "max_g_error": gerr, "passive_tc1_deg": passive,
            "working_range_force_n": {str(k): v for k, v in forces.items()},
            "no_load_speed_m_s": speed}
    return text, data
