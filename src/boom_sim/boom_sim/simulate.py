"""Offline closed-loop simulation: rig -> estimator -> setpoint -> controller -> valve -> plant.

A single run (`simulate`) goes through the node graph's own chain (boom_sim.chain: the
roll estimator with its sensor health, the setpoint and controller gates, the valve logic),
so a scenario, faults included, gives what the lockstep graph gives. The batch of N runs
(boom_sim.batch) steps the fault-free chain with numpy arrays (`run_loop`) on the same noise
samples; each member equals its single run.

Timing per control period k (sample-and-hold at the control period, paper: 0.5 ms):
sample every sensor at t_k, estimate the roll, advance the setpoint generator, compute the
valve command, and hold the command over [t_k + d h, t_k + (d+1) h) where d is the
computation delay in periods (default 1: the command computed from the sample at t_k goes
out at t_(k+1), as on a real-time controller that writes its D/A at the next tick).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from boom_arc_controller.bumpless_switch import LawConfig
from boom_arc_controller.controllers import (
    CONTROLLER_NAMES,
    ArcConfig,
    PiConfig,
    VelocityObserver,
    make_controller,
)
from boom_arc_controller.setpoint import SetpointConfig, SetpointGenerator
from boom_model.array_ops import SCALAR_OPS, Ops
from boom_model.nominal_model import SuspensionModel
from boom_plant_sim.height_sensors import HEIGHT_SENSOR_KINDS, update_every
from boom_plant_sim.plant import PlantParams
from boom_plant_sim.rig import SimulatedRig
from boom_plant_sim.rig_presets import nominal_rig, truth_params
from boom_plant_sim.run_stats import STRIKE_ROLL_RAD
from boom_plant_sim.scenario import Scenario, SensorConfig
from boom_plant_sim.sensor_models import LASER_MAX_RANGE_M, LASER_MIN_RANGE_M, SensorLayout
from boom_plant_sim.signals import InputSignals, input_signals
from boom_sensors.roll_estimator_params import SCHEMA as ESTIMATOR_SCHEMA
from boom_sensors.sensor_health import HealthConfig
from boom_sim.chain import ChainParams, ChainStats, OfflineChain, float32

__all__ = [
    "CONTROLLER_NAMES",
    "STUCK_READINGS",
    "ControlConfig",
    "RunResult",
    "Trace",
    "chain_for",
    "estimator_parameters",
    "run_chain",
    "run_loop",
    "sensor_chain_params",
    "simulate",
]

ProgressFn = Callable[[float], None]


@dataclass(frozen=True)
class ControlConfig:
    """Everything on the controller's side of a run."""

    arc: ArcConfig = field(default_factory=ArcConfig)
    pi: PiConfig = field(default_factory=PiConfig)
    setpoint: SetpointConfig = field(default_factory=SetpointConfig)
    observer: VelocityObserver = field(default_factory=VelocityObserver)
    layout: SensorLayout = field(default_factory=SensorLayout)
    compute_delay_steps: int = 1

    def __post_init__(self) -> None:
        if self.compute_delay_steps not in (0, 1):
            raise ValueError(
                f"compute_delay_steps = {self.compute_delay_steps!r}: allowed 0 or 1"
            )


@dataclass
class Trace:
    """Time trace of a run, one row per control period (SI units)."""

    COLUMNS = (
        "t_s",
        "roll_to_target_rad",
        "roll_measured_rad",
        "stroke_m",
        "setpoint_m",
        "valve_v",
        "load_pressure_pa",
        "cylinder_force_n",
        "platform_roll_rad",
        "target_roll_rad",
    )
    data: dict[str, np.ndarray]
    theta_hat: np.ndarray | None
    """(n, 4) ARC parameter estimates [B/m, A_f/m, d_n, C_t], None for other controllers."""


@dataclass
class RunResult:
    """Outcome of one run."""

    trace: Trace
    wall_time_s: float
    final_state: list[float]
    chain: ChainStats | None = None
    """The graph chain's counts (lost and watchdog periods, holds); None for a batch member."""


def _float32_array(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def run_loop(
    ops: Ops,
    signals: InputSignals,
    params: Any,
    controller: str,
    control: ControlConfig,
    sensors: SensorConfig,
    seeds: Sequence[int],
    on_step: Callable[..., None],
    zeros: Any = 0.0,
    progress: ProgressFn | None = None,
    screen: Any = None,
) -> tuple[list[Any], Any]:
    """The vectorised closed loop of the batch path: ``zeros`` is np.zeros(N) for N runs.

    The fault-free chain with numpy arrays: the roll from the two heights as the estimator
    computes it with both sensors good (float32 heights, as sensor_msgs/Range carries them),
    the setpoint generator, the velocity observer and the control law, the valve command
    held over the next period. With healthy sensors and inputs the gates and the valve logic
    pass every period through unchanged, so a batch member gives the single run's trace
    (`run_chain`; tests/boom_sim/test_simulate.py holds them to 1e-9); scenarios with faults
    or sensor dropouts need the single run (`boom_sim.batch.run_batch` refuses them).
    ``zeros`` 0.0 runs the same loop with floats. ``screen``
    (`boom_sim.batch.ChainScreen`: where the chain would leave this path) gets each period's
    heights as the wire carries them with the roll (``heights(k, (left, right), roll)``), the
    measured cylinder state (``state(k, stroke, p_a, p_b)``) and the command with the
    measured stroke (``command(k, stroke, voltage)``).

    ``on_step(k, roll_err, roll_meas, stroke, setpoint, u, p_load, ctrl)`` is called after
    each control period with the true and measured signals of that period.

    Returns:
        The final plant state and the controller object.
    """
    dt = signals.dt_s
    n = signals.n_steps
    spacing = control.layout.spacing_m
    rig = SimulatedRig(ops, signals, params, sensors, seeds, control.layout, zeros)
    setpoint = SetpointGenerator(dt, ops, config=control.setpoint, zeros=zeros)
    observer = control.observer.make(dt, zeros)
    ctrl = make_controller(controller, dt, ops, zeros, arc=control.arc, pi=control.pi)
    atan = ops.atan
    wire = float32 if isinstance(zeros, float) else _float32_array
    delayed = control.compute_delay_steps == 1
    u_hold = zeros * 0.0
    roll_meas = zeros * 0.0
    next_report = time.perf_counter() + 0.5
    for k in range(n):
        m = rig.measure()
        # roll estimate: paper eq. 1 on the heights as the wire carries them; without a
        # reading the last estimate is held (the batch path runs no such scenario)
        if m.left_ok and m.right_ok:
            h_left, h_right = wire(m.height_left_m), wire(m.height_right_m)
            roll_meas = atan((h_left - h_right) / spacing)
            if screen is not None:
                screen.heights(k, (h_left, h_right), roll_meas)
        y_m = m.stroke_meas_m
        if screen is not None:
            screen.state(k, y_m, m.pressure_a_meas_pa, m.pressure_b_meas_pa)
        v_hat = observer.update(y_m)
        sp = setpoint.step(roll_meas, y_m)
        u_cmd = ctrl.step(sp, y_m, v_hat, m.pressure_a_meas_pa - m.pressure_b_meas_pa)
        if screen is not None:
            screen.command(k, y_m, u_cmd)
        u_now = u_hold if delayed else u_cmd
        u_hold = u_cmd
        on_step(k, m.roll_to_target_rad, roll_meas, m.stroke_m, sp.position_m, u_now,
                m.load_pressure_pa, ctrl)
        rig.advance(u_now)
        if progress is not None and (k & 1023) == 0 and time.perf_counter() >= next_report:
            progress(k / n)
            next_report = time.perf_counter() + 0.5
    state = rig.state
    return state, ctrl


def chain_for(control: ControlConfig, controller: str, dt_s: float,
              params: ChainParams | None = None,
              sensors: SensorConfig | None = None) -> OfflineChain:
    """The graph's chain (estimator, gates, valve logic) for ``control`` and ``controller``.

    ``sensors``: the rig's height sensors; their kind sets the messages' measuring range, and
    the estimator's parameters for their update rate and noise where ``params`` gives none
    (`sensor_chain_params`). None: the paper's lasers.
    """
    law = LawConfig(controller=controller, arc=control.arc, pi=control.pi,
                    observer=control.observer)
    lay = control.layout
    limits = (LASER_MIN_RANGE_M, LASER_MAX_RANGE_M)
    if sensors is not None:
        kind = HEIGHT_SENSOR_KINDS[sensors.height_sensor]
        limits = (kind.min_range_m, kind.max_range_m)
        params = params or sensor_chain_params(sensors, dt_s)
    return OfflineChain(dt_s, law, SuspensionModel(), control.setpoint,
                        (lay.left_position_m, lay.right_position_m), params, limits)


STUCK_READINGS = 10
"""The roll estimator's stuck time, in readings, for a sensor slower than the control rate. A
reading repeats when its echo is lost (the kinds' dropout probabilities, at most 2 %) or when
a new one lands in the 0.1 mm stuck band of the last (about 3 % at the ultrasonic's 2 mm
noise): about 5 % per reading, so ten in a row come about 5e-12 per reading, once in
several thousand years of 10 Hz readings; a sensor that really sticks is caught after 1 s
(ultrasonic) or 0.5 s (radar)."""


def estimator_parameters(update_hz: float, noise_std_m: float,
                         dt_s: float) -> dict[str, float]:
    """The roll_estimator parameters for height sensors of this update rate and noise.

    ``dt_s``: the control period the sensors are read at. A sensor with a new reading every
    period (``update_hz`` 0 or at least the control rate, the lasers) keeps the node's
    defaults, but for a noise σ other than the default's; a slower sensor holds its output
    between updates (every `height_sensors.update_every` periods), so the estimator is told
    that update period (the spike test's shortest Δt), the stuck time is ``STUCK_READINGS``
    readings (never below the default) and the noise σ is the sensor's.
    """
    default = HealthConfig()
    out: dict[str, float] = {}
    if noise_std_m != default.height_noise_std_m:
        out["height_noise_std_m"] = noise_std_m
    every = update_every(update_hz, dt_s)
    if every <= 1:
        return out
    period = every * dt_s
    return {**out, "sensor_update_period_s": period,
            "stuck_time_s": max(STUCK_READINGS * period, default.stuck_time_s),
            "height_noise_std_m": noise_std_m}


def sensor_chain_params(sensors: SensorConfig, dt_s: float) -> ChainParams:
    """The nodes' default parameters with the roll estimator set for the rig's height sensors.

    The values `estimator_parameters` gives for the sensors' update rate and noise at the
    control period ``dt_s`` (none for the paper's lasers), as the graph's bring-up sets them.
    """
    est = estimator_parameters(sensors.height_update_hz, sensors.height_noise_std_m, dt_s)
    if not est:
        return ChainParams()
    return ChainParams(estimator={**ESTIMATOR_SCHEMA.defaults(), **est})


def run_chain(
    signals: InputSignals,
    params: Any,
    controller: str,
    control: ControlConfig,
    sensors: SensorConfig,
    seed: int,
    on_step: Callable[..., None],
    progress: ProgressFn | None = None,
    chain_params: ChainParams | None = None,
) -> tuple[list[float], OfflineChain]:
    """One run through the graph's chain (boom_sim.chain): the single-run loop.

    Each period the rig is sampled, the sample goes through the chain as the lockstep graph
    sends it (a sensor dropout sends no message, no reading sends +Inf, stop_state sends no
    cylinder state), and the voltage the chain applies is held over the next period
    (``compute_delay_steps`` 1, as the graph's plant does) or this one (0).
    ``on_step(k, roll_err, roll_meas, stroke, setpoint, u, p_load, ctrl)`` as in `run_loop`.

    Returns:
        The final plant state and the chain (its counts in ``chain.stats``).
    """
    n = signals.n_steps
    rig = SimulatedRig(SCALAR_OPS, signals, params, sensors, [seed], control.layout, 0.0)
    chain = chain_for(control, controller, signals.dt_s, chain_params, sensors)
    law = chain.controller.stage.law
    gate = chain.setpoint
    delayed = control.compute_delay_steps == 1
    inf = math.inf
    u_hold = 0.0
    next_report = time.perf_counter() + 0.5
    for k in range(n):
        m = rig.measure()
        left = (m.height_left_m if m.left_ok else inf) if m.left_sent else None
        right = (m.height_right_m if m.right_ok else inf) if m.right_sent else None
        state = ((m.stroke_meas_m, m.pressure_a_meas_pa, m.pressure_b_meas_pa)
                 if m.state_sent else None)
        u_cmd = chain.step(k, left, right, state)
        u_now = u_hold if delayed else u_cmd
        u_hold = u_cmd
        on_step(k, m.roll_to_target_rad, chain.roll_rad, m.stroke_m, gate.last.position_m,
                u_now, m.load_pressure_pa, law.controller)
        rig.advance(u_now)
        if progress is not None and (k & 1023) == 0 and time.perf_counter() >= next_report:
            progress(k / n)
            next_report = time.perf_counter() + 0.5
    return rig.state, chain


def simulate(
    scenario: Scenario,
    controller: str,
    control: ControlConfig | None = None,
    params: PlantParams | None = None,
    duration_s: float | None = None,
    seed: int | None = None,
    progress: ProgressFn | None = None,
) -> RunResult:
    """One closed-loop run with plain floats; returns the full trace."""
    control = control or ControlConfig()
    params = params or truth_params(scenario.plant_scales, nominal_rig(scenario.rig))
    signals = input_signals(scenario, duration_s)
    n = signals.n_steps
    dt = signals.dt_s
    cols: dict[str, list[float]] = {k: [] for k in Trace.COLUMNS if k != "t_s"}
    thetas: list[list[float]] = []
    area = params.area_m2
    c_err, c_meas, c_y, c_sp, c_u, c_p, c_f = (
        cols["roll_to_target_rad"].append,
        cols["roll_measured_rad"].append,
        cols["stroke_m"].append,
        cols["setpoint_m"].append,
        cols["valve_v"].append,
        cols["load_pressure_pa"].append,
        cols["cylinder_force_n"].append,
    )
    want_theta = controller == "arc"

    def on_step(k: int, err: float, meas: float, y: float, sp: float, u: float, pl: float,
                ctrl: Any) -> None:
        c_err(err)
        c_meas(meas)
        c_y(y)
        c_sp(sp)
        c_u(u)
        c_p(pl)
        c_f(area * pl)
        if want_theta:
            thetas.append(ctrl.theta_hat)

    t0 = time.perf_counter()
    final, chain = run_chain(signals, params, controller, control, scenario.sensors,
                             scenario.seed if seed is None else seed, on_step, progress)
    wall = time.perf_counter() - t0
    data = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    data["t_s"] = np.arange(n) * dt
    data["platform_roll_rad"] = signals.platform_roll_half_rad[: 2 * n : 2].copy()
    data["target_roll_rad"] = signals.target_roll_rad.copy()
    theta = np.asarray(thetas, dtype=float) if want_theta else None
    return RunResult(Trace(data, theta), wall, final, chain.stats)



def run_metrics(
    result: RunResult, scenario: Scenario, duration_s: float | None = None
) -> dict[str, Any]:
    """The metrics.json content of one run (schema in docs/OUTPUTS.md)."""
    from boom_model.metrics import indices, loss_of_trace, window_mask

    tr = result.trace.data
    dur = scenario.duration_s if duration_s is None else duration_s
    t0, t1 = scenario.metrics.resolve(dur)
    sel = window_mask(tr["t_s"], t0, t1)
    # a run that diverged is lost ("non-finite", below): its indices are of the finite samples
    err = tr["roll_to_target_rad"][sel]
    ix = indices(err[np.isfinite(err)] if np.isfinite(err).any() else [0.0]).scaled(
        180.0 / np.pi)
    meas = tr["roll_measured_rad"][sel]
    meas = meas[np.isfinite(meas)]
    mx = indices(meas).scaled(180.0 / np.pi) if meas.size else None
    theta = result.trace.theta_hat
    n = len(tr["t_s"])
    sim_s = n * scenario.control_period_s
    return {
        "Me_deg": ix.max_abs,
        "mu_deg": ix.mean_abs,
        "sigma_deg": ix.std_abs,
        "Me_measured_deg": None if mx is None else mx.max_abs,
        "mu_measured_deg": None if mx is None else mx.mean_abs,
        "sigma_measured_deg": None if mx is None else mx.std_abs,
        "window_s": [t0, t1],
        **loss_of_trace(scenario.control_period_s, tr["roll_to_target_rad"], tr["stroke_m"],
                        tr["valve_v"],
                        STRIKE_ROLL_RAD, PlantParams.stroke_half_m, PlantParams.max_voltage_v),
        "max_tracking_error_m": float(np.max(np.abs(tr["stroke_m"][sel] - tr["setpoint_m"][sel]))),
        "max_cylinder_travel_m": float(np.max(np.abs(tr["stroke_m"]))),
        "max_abs_valve_V": float(np.max(np.abs(tr["valve_v"]))),
        "max_load_N": float(np.max(np.abs(tr["cylinder_force_n"]))),
        "theta_hat_final": None if theta is None else [float(x) for x in theta[-1]],
        "theta_hat_within_bounds": None,
        "all_finite": bool(all(np.all(np.isfinite(v)) for v in tr.values())),
        "simulated_s": sim_s,
        "wall_time_s": result.wall_time_s,
        "realtime_factor": sim_s / result.wall_time_s if result.wall_time_s > 0 else float("inf"),
    }
