"""The roll error floor of the setpoint generator alone: (1 - Q) applied to each test's input.

    .venv/bin/python -m bench.analysis.imc_floor

An analysis of the model, not a benchmark (no timing).

With a perfect servo and a perfect model, the IMC setpoint leaves the residual (1 - Q(s)) d(t)
of the disturbance roll d: for test 1 the passive roll (platform roll through the suspension,
3.21° at 0.1 Hz), for test 2 the target roll trajectory. Printed as M_e over the scenario's
metrics window, computed by FFT over whole periods of the steady-state input.
"""

from __future__ import annotations

import math

import numpy as np

from bench.machine import ROOT
from boom_arc_controller.setpoint import SetpointConfig
from boom_plant_sim.scenario import load_scenario


def one_minus_q(f_hz: np.ndarray, tau: float, n: int = 6) -> np.ndarray:
    """1 - Q(j 2 pi f) of the setpoint's filter Q = (n tau s + 1) / (tau s + 1)^n."""
    s = 2j * np.pi * f_hz
    return 1.0 - (n * tau * s + 1.0) / (tau * s + 1.0) ** n


def main() -> None:
    """Print both tests' floors (module docstring)."""
    tau = SetpointConfig().filter_time_constant_s
    deg = 180.0 / math.pi
    dt = 1e-3
    # test 1: the disturbance at the boom is the passive roll, a 0.1 Hz sine of 3.21°
    f1 = 0.1
    print(f"tau = {tau} s")
    print(f"test 1: |1 - Q| at 0.1 Hz = {abs(one_minus_q(np.array([f1]), tau))[0]:.4f} -> "
          f"floor M_e = {3.21 * abs(one_minus_q(np.array([f1]), tau))[0]:.4f} deg")
    # test 2: the target roll itself; steady state (the 1 - exp(-t) ramp has died out)
    sc = load_scenario(ROOT / "scenarios" / "paper_tc2.yaml")
    period = 1.0 / 0.2
    t = 20.0 + np.arange(round(2 * period / dt)) * dt
    d, _, _ = sc.target_roll.sample(t)
    spec = np.fft.rfft(d)
    f = np.fft.rfftfreq(len(d), dt)
    resid = np.fft.irfft(spec * one_minus_q(f, tau), len(d))
    print(f"test 2: floor M_e = {np.max(np.abs(resid)) * deg:.4f} deg "
          f"(target roll peak {np.max(np.abs(d)) * deg:.3f} deg)")


if __name__ == "__main__":
    main()
