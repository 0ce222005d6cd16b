"""Repeat the paper's identification on the simulated plant.

The paper drove the cylinder in ADAMS with a sine sweep (0.01-10 Hz, 10 mm) and fitted
G(s) = (c2 s² + c1 s + c0)/(s² + b1 s + b0) (β in degrees, l_d in m) by nonlinear least
squares in the frequency domain. Here the cylinder of the simulated plant, under the paper's
PI position servo, follows a periodic multisine (Schroeder phases, harmonics of 0.02 Hz from
0.02 to 5 Hz, amplitudes capped by a 50 mm/s velocity budget), the roll to target is measured
by the two height sensors with their noise, and after two settling periods the frequency
response at each harmonic is the ratio of the DFTs of the measured roll and the measured
cylinder position over whole periods. A periodic multisine gives every frequency at once and
has no leakage; using the measured position makes the servo's own accuracy irrelevant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from boom_arc_controller.controllers import PiConfig, PiController
from boom_arc_controller.setpoint import SetpointSample
from boom_model.array_ops import SCALAR_OPS
from boom_model.nominal_model import DEG, SuspensionModel
from boom_plant_sim.plant import PlantParams, initial_state, make_step
from boom_plant_sim.scenario import SensorConfig
from boom_plant_sim.sensor_models import NOISE_BLOCK, NoiseSource, SensorLayout, boom_distances

__all__ = ["IdentificationResult", "fit_model", "identify", "measure_frequency_response"]


@dataclass(frozen=True)
class IdentificationResult:
    """Measured frequency response and the fitted model."""

    frequency_hz: np.ndarray
    response_deg_m: np.ndarray
    """Measured G(j 2π f) in degrees per metre (complex)."""
    model: SuspensionModel
    fit_percent: float

    def to_json(self) -> dict[str, Any]:
        """identified.json content (docs/OUTPUTS.md)."""
        m = self.model
        return {
            "c0": m.c0, "c1": m.c1, "c2": m.c2, "b0": m.b0, "b1": m.b1,
            "natural_frequency_hz": m.natural_frequency_hz,
            "damping_ratio": m.damping_ratio,
            "fit_percent": self.fit_percent,
            "frequencies_hz": self.frequency_hz.tolist(),
            "measured_magnitude_deg_m": np.abs(self.response_deg_m).tolist(),
            "measured_phase_deg": np.degrees(np.angle(self.response_deg_m)).tolist(),
        }


def _harmonics(base_hz: float, f_max_hz: float, count: int) -> np.ndarray:
    k = np.unique(np.round(np.logspace(0.0, math.log10(f_max_hz / base_hz), count)).astype(int))
    return k


def measure_frequency_response(
    params: PlantParams | None = None,
    sensors: SensorConfig | None = None,
    base_hz: float = 0.02,
    f_max_hz: float = 5.0,
    n_lines: int = 30,
    amplitude_m: float = 0.010,
    velocity_budget_m_s: float = 0.05,
    periods: int = 3,
    dt_s: float = 0.0005,
    seed: int = 0,
    progress: Callable[[float], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Frequency response of roll to target over cylinder position (deg/m, complex).

    The first ``periods - 1`` periods settle; the last one is analysed.
    """
    params = params or PlantParams()
    sensors = sensors or SensorConfig()
    layout = SensorLayout()
    harm = _harmonics(base_hz, f_max_hz, n_lines)
    freqs = harm * base_hz
    # per-line amplitude: the paper's 10 mm shared out, capped by the velocity budget
    amp = np.minimum(
        amplitude_m / math.sqrt(len(harm)),
        velocity_budget_m_s / (2 * math.pi * freqs) / len(harm) ** 0.5,
    )
    phases = -np.pi * np.arange(len(harm)) * (np.arange(len(harm)) + 1) / len(harm)  # Schroeder
    period_s = 1.0 / base_hz
    n_per = round(period_s / dt_s)
    n = n_per * periods
    step = make_step(params, SCALAR_OPS, dt_s)
    state = initial_state(params)
    servo = PiController(PiConfig(), dt_s, SCALAR_OPS)
    noise = NoiseSource(seed)
    w = 2.0 * math.pi * freqs
    t_all = np.arange(n) * dt_s
    ref = np.zeros(n)
    dref = np.zeros(n)
    for a, wi, ph in zip(amp, w, phases, strict=True):
        ref += a * np.sin(wi * t_all + ph)
        dref += a * wi * np.cos(wi * t_all + ph)
    ref_l, dref_l = ref.tolist(), dref.tolist()
    y_rec = np.empty(n_per)
    b_rec = np.empty(n_per)
    rint = SCALAR_OPS.rint
    u_hold = 0.0
    rows: list[list[float]] = []
    for k in range(n):
        j = k % NOISE_BLOCK
        if j == 0:
            rows = noise.block().tolist()
        row = rows[j]
        dl, dr = boom_distances(SCALAR_OPS, layout, state[0], 0.0, 0.0)
        hl = rint(
            (dl + sensors.height_noise_std_m * row[0]) / sensors.height_quantization_m
        ) * sensors.height_quantization_m
        hr = rint(
            (dr + sensors.height_noise_std_m * row[1]) / sensors.height_quantization_m
        ) * sensors.height_quantization_m
        y_m = rint(
            (state[2] + sensors.position_noise_std_m * row[2]) / sensors.position_quantization_m
        ) * sensors.position_quantization_m
        beta = math.atan((hl - hr) / layout.spacing_m)
        if k >= n - n_per:
            y_rec[k - (n - n_per)] = y_m
            b_rec[k - (n - n_per)] = beta
        sp = SetpointSample(ref_l[k], dref_l[k], 0.0, 0.0, 0.0)
        u = servo.step(sp, y_m, 0.0, 0.0)
        state = step(state, u_hold, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        u_hold = u
        if progress is not None and k % 20000 == 0:
            progress(k / n)
    yf = np.fft.rfft(y_rec)[harm]
    bf = np.fft.rfft(b_rec)[harm]
    return freqs, bf / yf / DEG


def _model_response(x: np.ndarray, f_hz: np.ndarray) -> np.ndarray:
    c2, c1, c0, b1, b0 = x
    s = 2j * np.pi * f_hz
    g: np.ndarray = (c2 * s * s + c1 * s + c0) / (s * s + b1 * s + b0)
    return g


def fit_model(
    f_hz: np.ndarray, g_deg_m: np.ndarray, x0: SuspensionModel | None = None
) -> tuple[SuspensionModel, float]:
    """Nonlinear least squares on the paper's structure; residuals relative to |G_meas|.

    Returns:
        The fitted model and the fit in percent, 100 (1 − ‖G_fit − G‖ / ‖G − mean(G)‖)
        (MATLAB's normalised-root-mean-square "fit", on the complex response).
    """
    start = x0 or SuspensionModel(c0=100.0, c1=30.0, c2=0.0, b0=1.0, b1=0.5)
    x_init = np.array([start.c2, start.c1, start.c0, start.b1, start.b0])
    weight = 1.0 / np.abs(g_deg_m)

    def resid(x: np.ndarray) -> np.ndarray:
        e = (_model_response(x, f_hz) - g_deg_m) * weight
        return np.concatenate([e.real, e.imag])

    sol = least_squares(resid, x_init, method="lm", xtol=1e-12, ftol=1e-12, max_nfev=20000)
    c2, c1, c0, b1, b0 = (float(v) for v in sol.x)
    model = SuspensionModel(c0=c0, c1=c1, c2=c2, b0=b0, b1=b1)
    g_fit = _model_response(sol.x, f_hz)
    fit = 100.0 * (
        1.0 - np.linalg.norm(g_fit - g_deg_m) / np.linalg.norm(g_deg_m - np.mean(g_deg_m))
    )
    return model, float(fit)


def identify(
    params: PlantParams | None = None,
    seed: int = 0,
    progress: Callable[[float], None] | None = None,
    **kwargs: Any,
) -> IdentificationResult:
    """Measure the frequency response of the simulated plant and fit the paper's model."""
    f, g = measure_frequency_response(params, seed=seed, progress=progress, **kwargs)
    model, fit = fit_model(f, g)
    return IdentificationResult(f, g, model, fit)


def bode_plot(
    result: IdentificationResult, path: Path, paper: SuspensionModel | None = None
) -> None:
    """Bode plot of the measured response, the fitted model and the paper's model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paper = paper or SuspensionModel()
    f_dense = np.logspace(math.log10(0.01), math.log10(10.0), 400)
    x_fit = [result.model.c2, result.model.c1, result.model.c0, result.model.b1, result.model.b0]
    x_pap = [paper.c2, paper.c1, paper.c0, paper.b1, paper.b0]
    g_fit = _model_response(np.array(x_fit), f_dense)
    g_pap = _model_response(np.array(x_pap), f_dense)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
    ax1.loglog(result.frequency_hz, np.abs(result.response_deg_m), "o", ms=4,
               label="simulated plant (measured)")
    ax1.loglog(f_dense, np.abs(g_fit), "-", label=f"fitted model ({result.fit_percent:.1f} % fit)")
    ax1.loglog(f_dense, np.abs(g_pap), "--", label="paper's identified model")
    ax1.set_ylabel("|β / l_d|  (deg/m)")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()
    ax2.semilogx(result.frequency_hz, np.degrees(np.angle(result.response_deg_m)), "o", ms=4)
    ax2.semilogx(f_dense, np.degrees(np.angle(g_fit)), "-")
    ax2.semilogx(f_dense, np.degrees(np.angle(g_pap)), "--")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (Hz)")
    ax2.grid(True, which="both", alpha=0.3)
    fig.suptitle("Boom roll per cylinder displacement: identification on the simulated plant")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
