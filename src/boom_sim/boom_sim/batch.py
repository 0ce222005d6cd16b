"""Batch mode: N independent plant/controller pairs stepped together with numpy arrays.

Every run of the batch has its own plant parameters (scale factors) and its own noise seed;
they share the scenario's input profiles and the controller configuration. The loop is
boom_sim.simulate.run_loop, the fault-free chain with numpy arrays, so each member
reproduces its single run through the graph's chain (to rounding of the library maths;
tests/boom_sim/test_simulate.py checks it) for as long as the chain passes it through
unchanged. `ChainScreen` watches every member for the first period in which it would not (a
height sensor not OK, an input the gates reject, a command the valve logic changes); a member
that gets there before its boom is lost is run again on its own through the chain, and its row
is the single run's. A member that trips only once lost keeps the batch row: its verdict, time
and reason are the single run's, and ``chain_trip_s`` says from when on its indices are those
of a chain without those checks.

Scenarios with faults or sensor dropouts are refused: their holds and health decisions
differ per member and run one plant at a time. The metrics are accumulated on line, so
memory does not grow with N x duration.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from types import SimpleNamespace
from typing import Any

import numpy as np

from boom_arc_controller.input_guards import InputBounds
from boom_model.array_ops import ARRAY_OPS
from boom_model.metrics import LossMonitor
from boom_plant_sim.height_sensors import HEIGHT_SENSOR_KINDS
from boom_plant_sim.plant import PlantParams
from boom_plant_sim.rig_presets import nominal_rig, truth_params
from boom_plant_sim.run_stats import STRIKE_ROLL_RAD
from boom_plant_sim.scenario import Scenario
from boom_sensors.roll_estimator_params import health_config
from boom_sensors.sensor_health import HealthConfig
from boom_sim.simulate import (
    ControlConfig,
    ProgressFn,
    input_signals,
    run_loop,
    run_metrics,
    sensor_chain_params,
    simulate,
)

__all__ = ["TRIP_REASONS", "BatchMember", "ChainScreen", "run_batch", "stack_params"]


TRIP_REASONS = ("height sensor not OK", "soft stroke limit", "non-finite command",
                "roll estimate out of bounds", "cylinder state out of bounds",
                "beyond the valve's voltage limit", "valve slew limit")
"""Why the chain would leave the batch path (``chain_trip_why``)."""


class ChainScreen:
    """The first period in which the graph's chain would not pass a batch member through.

    The batch path is the chain with both height sensors OK and every command passed to the
    valve unchanged. For N runs of fault-free inputs, this finds per run the first period
    where that stops holding, with the chain's own arithmetic:

    - the roll estimator (`boom_sensors.sensor_health.HealthEstimator`) would class a height
      reading not OK: OUT_OF_RANGE (the message's range and the parameters'), STUCK, or a
      jump from the previous period's reading beyond the spike allowance (every earlier
      period was OK, so that was the last good reading);
    - the setpoint and controller gates (`boom_arc_controller.input_guards`) would reject
      an input: the roll or its rate (the estimator's difference over at least the update
      period) beyond `InputBounds`, or a cylinder state outside them (the setpoint bounds
      lie 6-11x above anything the generator produces and are not checked);
    - the valve logic (`boom_drivers.valve_logic.ValveLogic`) would refuse or change the
      command: it drives further out within ``soft_limit_m`` of an end stop, it is not
      finite, it lies beyond ``max_voltage_v`` (clipped), or a slew limit is set.

    ``trip_k`` is -1 for a run that never tripped, ``why`` the index into TRIP_REASONS.
    """

    def __init__(self, config: HealthConfig, positions_m: Sequence[float],
                 range_limits_m: tuple[float, float], valve: Mapping[str, Any], n: int,
                 dt_ns: int) -> None:
        self.config = config
        lo32, hi32 = (float(np.float32(v)) for v in range_limits_m)
        self._lo = max(lo32, config.min_height_m)
        self._hi = min(hi32, config.max_height_m)
        self._allow = [config.spike_allowance_m(p, dt_ns * 1e-9) for p in positions_m]
        soft = float(valve["soft_limit_m"])
        self._max_v = float(valve["max_voltage_v"])
        self._slew = float(valve["slew_rate_v_s"]) > 0.0
        self._edge = float(valve["end_stop_m"]) - soft if soft > 0.0 else None
        self._dt_ns = dt_ns
        self.dt_s = dt_ns * 1e-9
        self.trip_k = np.full(n, -1, dtype=np.int64)
        self.why = np.zeros(n, dtype=np.int64)
        self._ref = [np.full(n, np.nan) for _ in positions_m]
        self._since = [np.zeros(n, dtype=np.int64) for _ in positions_m]
        self._prev = [np.full(n, np.nan) for _ in positions_m]
        self._bounds = InputBounds()
        self._rate_dt_s = max(self.dt_s, config.sensor_update_period_s)
        self._roll = np.full(n, np.nan)

    def _trip(self, k: int, bad: np.ndarray, why: int) -> None:
        new = bad & (self.trip_k < 0)
        self.trip_k[new] = k
        self.why[new] = why

    def heights(self, k: int, heights: Sequence[np.ndarray], roll_rad: np.ndarray) -> None:
        """Period k's height readings and the roll estimated from them.

        The readings as the wire carries them (float32 values), one array per sensor.
        """
        c = self.config
        t_ns = k * self._dt_ns
        bad = np.zeros(self.trip_k.shape, dtype=bool)
        for i, h in enumerate(heights):
            bad |= ~((h >= self._lo) & (h <= self._hi))  # NaN too
            if c.stuck_time_s > 0.0:
                band = np.abs(h - self._ref[i]) <= c.stuck_band_m
                bad |= band & ((t_ns - self._since[i]) * 1e-9 > c.stuck_time_s)
                self._ref[i] = np.where(band, self._ref[i], h)
                self._since[i] = np.where(band, self._since[i], t_ns)
            bad |= np.abs(h - self._prev[i]) > self._allow[i]
            self._prev[i] = h
        self._trip(k, bad, 0)
        b = self._bounds
        rate = (roll_rad - self._roll) / self._rate_dt_s if k > 0 else np.zeros_like(roll_rad)
        self._roll = roll_rad
        self._trip(k, ~((np.abs(roll_rad) <= b.roll_abs_max_rad)
                        & (np.abs(rate) <= b.roll_rate_abs_max_rad_s)), 3)

    def state(self, k: int, stroke_m: np.ndarray, pressure_a_pa: np.ndarray,
              pressure_b_pa: np.ndarray) -> None:
        """Period k's measured cylinder state, as the gates check it."""
        b = self._bounds
        pl = b.load_pressure_abs_max_pa
        ok = ((np.abs(stroke_m) <= b.stroke_abs_max_m)
              & (pressure_a_pa >= b.pressure_min_pa) & (pressure_a_pa <= b.pressure_max_pa)
              & (pressure_b_pa >= b.pressure_min_pa) & (pressure_b_pa <= b.pressure_max_pa)
              & (np.abs(pressure_a_pa - pressure_b_pa) <= pl))
        self._trip(k, ~ok, 4)

    def command(self, k: int, stroke_m: np.ndarray, voltage_v: np.ndarray) -> None:
        """Period k's command and the measured stroke the valve logic holds when it comes."""
        self._trip(k, ~np.isfinite(voltage_v), 2)
        if self._edge is not None:
            e = self._edge
            out = ((stroke_m >= e) & (voltage_v > 0.0)) | ((stroke_m <= -e) & (voltage_v < 0.0))
            self._trip(k, out | (~np.isfinite(stroke_m) & (voltage_v != 0.0)), 1)
        # the valve clips to its limit and limits the slew: either changes the command
        self._trip(k, np.abs(voltage_v) > self._max_v, 5)
        if self._slew:
            self._trip(k, np.ones(self.trip_k.shape, dtype=bool), 6)


@dataclass(frozen=True)
class BatchMember:
    """One run of a batch: the truth plant's scale factors, the noise seed and its rig.

    ``rig``: the member's rig parameter values (`rig_presets.draw_rig`); None: the
    scenario's nominal rig, as a single run of the scenario has.
    """

    plant_scales: Mapping[str, float]
    seed: int
    rig: Mapping[str, float] | None = None


def stack_params(params: Sequence[PlantParams]) -> SimpleNamespace:
    """PlantParams of N runs as one namespace of (N,) arrays (same field names)."""
    return SimpleNamespace(
        **{f.name: np.array([getattr(p, f.name) for p in params]) for f in fields(PlantParams)}
    )


def run_batch(
    scenario: Scenario,
    controller: str,
    members: Sequence[BatchMember],
    control: ControlConfig | None = None,
    duration_s: float | None = None,
    progress: ProgressFn | None = None,
    rerun: bool = True,
    jobs: int = 1,
    on_rerun: RerunFn | None = None,
) -> list[dict[str, Any]]:
    """Run every member; return per-member metrics (the keys of simulate.run_metrics).

    ``rerun``: run a member that trips the chain's checks before its boom is lost again on
    its own (`ChainScreen`); False keeps its batch row (``chain_trip_s`` says from when on it
    is not the chain's). ``jobs``: worker processes (forked: only from a process without
    ROS threads, as the boom-sim command line is) for the batch, in slices of at least
    MIN_CHUNK members, and for those single runs; ``on_rerun(done, total)`` reports them.
    """
    if not members:
        raise ValueError("a batch needs at least one member")
    if scenario.faults or scenario.sensors.dropouts:
        raise ValueError(f"scenario {scenario.name}: the batch path runs fault-free scenarios; "
                         "one with faults or sensor dropouts runs one plant at a time "
                         "(boom-sim run), through the estimator, gates and valve logic")
    control = control or ControlConfig()
    start = time.perf_counter()
    chunks = _chunks(len(members), jobs)
    if len(chunks) == 1:
        rows = _batch_rows(scenario, controller, members, control, duration_s, progress)
    else:
        rows = [row for part in _forked(_batch_rows, [
            (scenario, controller, members[lo:hi], control, duration_s,
             progress if lo == 0 else None) for lo, hi in chunks], len(chunks)) for row in part]
    nominal = nominal_rig(scenario.rig)
    # a trip acts on the next period's voltage (the command is held one period); without
    # that delay on the same period's, so a trip in the period of the loss counts too
    slack = 1e-12 if control.compute_delay_steps == 1 else -1e-12
    again = [i for i, row in enumerate(rows) if rerun and row["chain_trip_s"] is not None
             and (row["lost_at_s"] is None or row["chain_trip_s"] < row["lost_at_s"] - slack)]
    tasks = [(scenario, controller, control, members[i],
              truth_params(members[i].plant_scales,
                           nominal if members[i].rig is None else members[i].rig),
              duration_s, rows[i]) for i in again]
    for i, row in zip(again, _single_rows(tasks, jobs, on_rerun), strict=True):
        rows[i] = row
    wall = time.perf_counter() - start
    dur = rows[0]["simulated_s"]
    for row in rows:
        row["wall_time_s"] = wall
        row["realtime_factor"] = len(rows) * dur / wall if wall > 0 else float("inf")
    return rows


def _batch_rows(scenario: Scenario, controller: str, members: Sequence[BatchMember],
                control: ControlConfig, duration_s: float | None,
                progress: ProgressFn | None) -> list[dict[str, Any]]:
    """The batch path's rows of ``members`` (no reruns, no timing)."""
    nominal = nominal_rig(scenario.rig)
    plist = [truth_params(m.plant_scales, nominal if m.rig is None else m.rig) for m in members]
    params = stack_params(plist)
    signals = input_signals(scenario, duration_s)
    dur = signals.n_steps * signals.dt_s
    t0, t1 = scenario.metrics.resolve(scenario.duration_s if duration_s is None else duration_s)
    n = len(members)
    zeros = np.zeros(n)
    acc: dict[str, Any] = {
        "e_max": np.zeros(n), "e_sum": np.zeros(n), "e_sq": np.zeros(n), "count": 0,
        "y_max": np.zeros(n), "u_max": np.zeros(n), "f_max": np.zeros(n),
        "finite": np.ones(n, dtype=bool),
        "m_max": np.zeros(n), "m_sum": np.zeros(n), "m_sq": np.zeros(n),
    }
    dt = signals.dt_s
    area = params.area_m2
    loss = LossMonitor(n, dt, STRIKE_ROLL_RAD, params.stroke_half_m, params.max_voltage_v)

    def on_step(k: int, err: Any, meas: Any, y: Any, sp: Any, u: Any, pl: Any, ctrl: Any) -> None:
        t = k * dt
        if t >= t0 - 1e-12 and t < t1 - 1e-12:
            a = np.abs(err)
            np.maximum(acc["e_max"], a, out=acc["e_max"])
            acc["e_sum"] += a
            acc["e_sq"] += a * a
            acc["count"] += 1
            b = np.abs(meas)
            np.maximum(acc["m_max"], b, out=acc["m_max"])
            acc["m_sum"] += b
            acc["m_sq"] += b * b
        loss.update(k, err, y, u)
        np.maximum(acc["y_max"], np.abs(y), out=acc["y_max"])
        np.maximum(acc["u_max"], np.abs(u), out=acc["u_max"])
        np.maximum(acc["f_max"], np.abs(area * pl), out=acc["f_max"])
        acc["finite"] &= np.isfinite(err) & np.isfinite(y) & np.isfinite(u)

    sensors = scenario.sensors
    kind = HEIGHT_SENSOR_KINDS[sensors.height_sensor]
    lay = control.layout
    chain_params = sensor_chain_params(sensors, dt)
    screen = ChainScreen(health_config(chain_params.estimator),
                         (lay.left_position_m, lay.right_position_m),
                         (kind.min_range_m, kind.max_range_m), chain_params.valve, n,
                         round(dt * 1e9))
    with np.errstate(invalid="ignore", over="ignore"):
        _, ctrl = run_loop(
            ARRAY_OPS, signals, params, controller, control, sensors,
            [m.seed for m in members], on_step, zeros, progress, screen,
        )
    return _rows(acc, loss, ctrl, members, nominal, (t0, t1), dur, screen)


def _chunks(n: int, jobs: int) -> list[tuple[int, int]]:
    """[lo, hi) slices of n members for ``jobs`` processes (at least MIN_CHUNK members each)."""
    parts = max(1, min(jobs, n // MIN_CHUNK))
    edges = [round(i * n / parts) for i in range(parts + 1)]
    return list(itertools.pairwise(edges))


MIN_CHUNK = 50
"""Fewest members a worker process of the batch takes: below it the per-period overhead of
the Python loop outweighs what a second core gives."""


RerunFn = Callable[[int, int], None]
_TASKS: list[tuple[Any, ...]] = []


def _run_task(i: int) -> Any:
    fn, args = _TASKS[i]
    return fn(*args)


def _forked(fn: Callable[..., Any], tasks: list[tuple[Any, ...]], jobs: int) -> Any:
    """``fn(*task)`` for every task on ``jobs`` forked processes, yielded in order.

    The workers inherit the tasks (fork): a Scenario does not pickle. Only from a process
    without ROS threads, as the boom-sim command line and the benchmarks are.
    """
    import multiprocessing

    _TASKS[:] = [(fn, t) for t in tasks]
    try:
        with multiprocessing.get_context("fork").Pool(min(jobs, len(tasks))) as pool:
            yield from pool.imap(_run_task, range(len(tasks)))
    finally:
        _TASKS.clear()


def _single_rows(tasks: list[tuple[Any, ...]], jobs: int,
                 on_rerun: RerunFn | None) -> list[dict[str, Any]]:
    """The members' rows run one at a time, on ``jobs`` forked worker processes (1: here)."""
    out: list[dict[str, Any]] = []
    if on_rerun is not None and tasks:
        on_rerun(0, len(tasks))
    rows = (itertools.starmap(_single_row, tasks) if jobs <= 1 or len(tasks) < 2
            else _forked(_single_row, tasks, jobs))
    for row in rows:
        out.append(row)
        if on_rerun is not None:
            on_rerun(len(out), len(tasks))
    return out


_BATCH_KEYS = ("Me_deg", "mu_deg", "sigma_deg", "Me_measured_deg", "mu_measured_deg",
               "sigma_measured_deg", "window_s", "lost", "lost_at_s", "lost_why",
               "max_cylinder_travel_m", "max_abs_valve_V", "max_load_N", "theta_hat_final",
               "all_finite", "simulated_s")


def _single_row(scenario: Scenario, controller: str, control: ControlConfig,
                member: BatchMember, params: PlantParams, duration_s: float | None,
                batch_row: Mapping[str, Any]) -> dict[str, Any]:
    """The row of one member run on its own through the graph's chain (`simulate`)."""
    result = simulate(scenario, controller, control, params, duration_s, member.seed)
    m = run_metrics(result, scenario, duration_s)
    return {**{k: m[k] for k in _BATCH_KEYS}, "seed": member.seed,
            "plant_scales": dict(batch_row["plant_scales"]), "rig": dict(batch_row["rig"]),
            "chain_trip_s": batch_row["chain_trip_s"],
            "chain_trip_why": batch_row["chain_trip_why"], "single_run": True}


def _rows(acc: Mapping[str, Any], loss: LossMonitor, ctrl: Any,
          members: Sequence[BatchMember], nominal: Mapping[str, float],
          window: tuple[float, float], dur: float,
          screen: ChainScreen) -> list[dict[str, Any]]:
    """The batch's per-member rows from its accumulators."""
    t0, t1 = window
    n = len(members)
    count = max(int(acc["count"]), 1)
    mu = acc["e_sum"] / count
    var = np.maximum(acc["e_sq"] / count - mu * mu, 0.0)
    mu_m = acc["m_sum"] / count
    var_m = np.maximum(acc["m_sq"] / count - mu_m * mu_m, 0.0)
    deg = 180.0 / math.pi
    theta = getattr(ctrl, "theta_hat", None)
    trip = screen.trip_k
    dur_step = screen.dt_s
    out = []
    for i in range(n):
        out.append({
            "Me_deg": float(acc["e_max"][i] * deg),
            "mu_deg": float(mu[i] * deg),
            "sigma_deg": float(math.sqrt(var[i]) * deg),
            "Me_measured_deg": float(acc["m_max"][i] * deg),
            "mu_measured_deg": float(mu_m[i] * deg),
            "sigma_measured_deg": float(math.sqrt(var_m[i]) * deg),
            "window_s": [t0, t1],
            **loss.report(i),
            "max_cylinder_travel_m": float(acc["y_max"][i]),
            "max_abs_valve_V": float(acc["u_max"][i]),
            "max_load_N": float(acc["f_max"][i]),
            "theta_hat_final": None if theta is None else [float(th[i]) for th in theta],
            "all_finite": bool(acc["finite"][i]),
            "simulated_s": dur,
            "seed": members[i].seed,
            "plant_scales": dict(members[i].plant_scales),
            "rig": dict(members[i].rig or nominal),
            "chain_trip_s": float(trip[i] * dur_step) if trip[i] >= 0 else None,
            "chain_trip_why": TRIP_REASONS[screen.why[i]] if trip[i] >= 0 else None,
            "single_run": False,
        })
    return out
