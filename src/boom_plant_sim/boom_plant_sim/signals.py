"""The scenario's exogenous signals on the control grid: platform motion, target, faults.

Sampled once per run from a scenario (`input_signals`) and shared by the offline loop, the
batch path and the plant simulator node, so that all of them drive the rig with the same
samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from boom_plant_sim.scenario import Fault, Scenario

__all__ = ["FaultSignals", "InputSignals", "fault_signals", "input_signals"]


@dataclass(frozen=True)
class InputSignals:
    """Exogenous signals on the run's time grid (shared by every run of a batch)."""

    dt_s: float
    n_steps: int
    platform_roll_half_rad: np.ndarray
    """Platform roll at t = 0, h/2, h, ...: 2 n + 1 samples."""
    platform_rate_half_rad_s: np.ndarray
    target_roll_rad: np.ndarray
    heave_m: np.ndarray
    left_ok: np.ndarray
    right_ok: np.ndarray
    faults: FaultSignals | None = None
    """Per-period fault masks (None: the scenario injects no fault)."""


@dataclass(frozen=True)
class FaultSignals:
    """The scenario's injected faults on the control grid, one entry per period.

    Per height sensor (index 0 left, 1 right): ``sent`` False where its message is not
    published (dropout), ``stuck`` True where the reading is replaced by ``stuck_m`` (NaN:
    frozen at the sensor's last reading), ``spike_m`` added to the reading. ``state_sent``
    False where the plant's CylinderState is not published (stop_state). Readings that are
    not sent, and no_reading periods, are also cleared in InputSignals.left_ok / right_ok.
    """

    sent: tuple[np.ndarray, np.ndarray]
    stuck: tuple[np.ndarray, np.ndarray]
    stuck_m: tuple[np.ndarray, np.ndarray]
    spike_m: tuple[np.ndarray, np.ndarray]
    state_sent: np.ndarray


def fault_signals(
    faults: Sequence[Fault], t_s: np.ndarray, dt_s: float, ok: tuple[np.ndarray, np.ndarray]
) -> FaultSignals | None:
    """Apply ``faults`` to the grid ``t_s``; clears ``ok`` (in place) where no reading goes out."""
    if not faults:
        return None
    n = t_s.size
    sent = (np.ones(n, dtype=bool), np.ones(n, dtype=bool))
    stuck = (np.zeros(n, dtype=bool), np.zeros(n, dtype=bool))
    stuck_m = (np.full(n, np.nan), np.full(n, np.nan))
    spike_m = (np.zeros(n), np.zeros(n))
    state_sent = np.ones(n, dtype=bool)
    for f in faults:
        sel = f.active(t_s)
        if f.kind == "stop_state":
            state_sent[sel] = False
            continue
        i = 0 if f.sensor == "left" else 1
        if f.kind == "dropout":
            sent[i][sel] = False
            ok[i][sel] = False
        elif f.kind == "no_reading":
            ok[i][sel] = False
        elif f.kind == "stuck":
            stuck[i][sel] = True
            stuck_m[i][sel] = np.nan if f.value_m is None else f.value_m
        else:  # spike
            spike_m[i][f.spike_mask(t_s, dt_s)] += f.amplitude_m
    return FaultSignals(sent, stuck, stuck_m, spike_m, state_sent)


def input_signals(scenario: Scenario, duration_s: float | None = None) -> InputSignals:
    """Sample the scenario's profiles on the control grid (and half steps for RK4)."""
    dt = scenario.control_period_s
    dur = scenario.duration_s if duration_s is None else duration_s
    n = round(dur / dt)
    t_half = np.arange(2 * n + 1) * (0.5 * dt)
    t = np.arange(n) * dt
    roll, droll, _ = scenario.platform.roll.sample(t_half)
    target, _, _ = scenario.target_roll.sample(t)
    heave, _, _ = scenario.platform.heave.sample(t)
    left_ok = np.ones(n, dtype=bool)
    right_ok = np.ones(n, dtype=bool)
    for d in scenario.sensors.dropouts:
        sel = (t >= d.start_s) & (t < d.start_s + d.duration_s)
        (left_ok if d.sensor == "left" else right_ok)[sel] = False
    faults = fault_signals(scenario.faults, t, dt, (left_ok, right_ok))
    return InputSignals(
        dt, n, np.asarray(roll, float), np.asarray(droll, float), np.asarray(target, float),
        np.asarray(heave, float), left_ok, right_ok, faults,
    )
