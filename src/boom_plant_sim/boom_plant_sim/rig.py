"""The simulated rig, one control period at a time: truth plant, platform inputs and sensors.

Used by the offline loop (boom_sim.simulate) and by the plant simulator node, so both
produce the same samples from the same scenario and seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np

from boom_model.array_ops import SCALAR_OPS, Ops
from boom_plant_sim.flexible_boom import mode_shape
from boom_plant_sim.height_sensors import HEIGHT_SENSOR_KINDS, HeightSensorModel
from boom_plant_sim.plant import initial_state, make_step
from boom_plant_sim.scenario import SensorConfig
from boom_plant_sim.sensor_models import (
    N_NOISE_CHANNELS,
    NOISE_BLOCK,
    NoiseSource,
    SensorLayout,
    boom_distances,
)
from boom_plant_sim.signals import InputSignals

__all__ = ["RigSample", "SimulatedRig"]


HEIGHT_SEED_TAG = 0x484549
"""The height sensors' canopy and dropout draws: generators per run seeded [seed, this tag]
(the canopy) and [seed, this tag, 1] (the lost echoes), so the noise block of every other
sensor is the same with or without them."""


def _height_model(sensors: SensorConfig, signals: InputSignals, layout: SensorLayout,
                  seeds: Sequence[int], zeros: Any) -> HeightSensorModel:
    kind = replace(HEIGHT_SENSOR_KINDS[sensors.height_sensor],
                   update_hz=sensors.height_update_hz, response_s=sensors.height_response_s,
                   noise_std_m=sensors.height_noise_std_m,
                   dropout_probability=sensors.height_dropout_probability,
                   footprint_m=sensors.height_footprint_m)
    canopy = None
    if sensors.height_target == "canopy":
        canopy = (sensors.canopy_std_m, sensors.canopy_correlation_m, sensors.ground_speed_m_s)
    start = boom_distances(SCALAR_OPS, layout, 0.0, float(signals.target_roll_rad[0]),
                           float(signals.heave_m[0]))
    rngs = [np.random.default_rng([int(s), HEIGHT_SEED_TAG]) for s in seeds]
    drops = [np.random.default_rng([int(s), HEIGHT_SEED_TAG, 1]) for s in seeds]
    return HeightSensorModel(kind, signals.dt_s, sensors.height_quantization_m, canopy, rngs,
                             zeros, start, drops)


def _shape_at(position_m: float, half_span_m: Any) -> Any:
    """φ(y / l) for one or a batch of boom half-spans."""
    if isinstance(half_span_m, np.ndarray):
        return np.array([mode_shape(position_m / float(h)) for h in half_span_m])
    return mode_shape(position_m / float(half_span_m))


class RigSample(NamedTuple):
    """Everything sampled at t_k (SI units). Heights are NaN while a sensor gives no reading.

    ``left_sent``/``right_sent``/``state_sent`` are False while an injected fault keeps that
    message from being published (scenario ``faults``: dropout, stop_state).
    """

    k: int
    height_left_m: Any
    height_right_m: Any
    left_ok: bool
    right_ok: bool
    stroke_meas_m: Any
    pressure_a_meas_pa: Any
    pressure_b_meas_pa: Any
    # truth
    roll_to_target_rad: Any
    boom_roll_rad: Any
    target_roll_rad: float
    platform_roll_rad: float
    stroke_m: Any
    velocity_m_s: Any
    load_pressure_pa: Any
    left_sent: bool = True
    right_sent: bool = True
    state_sent: bool = True


class SimulatedRig:
    """Truth plant + sensor models stepping through an InputSignals grid.

    Args:
        ops: SCALAR_OPS for one run, ARRAY_OPS for a batch.
        signals: boom_plant_sim.signals.InputSignals of the scenario.
        params: PlantParams (or a namespace of per-run arrays for a batch).
        sensors: Noise, quantisation and dropouts.
        seeds: One noise seed per run.
        layout: Sensor positions.
        zeros: 0.0, or np.zeros(N) for a batch.
    """

    def __init__(
        self, ops: Ops, signals: InputSignals, params: Any, sensors: SensorConfig,
        seeds: Sequence[int], layout: SensorLayout, zeros: Any = 0.0,
    ) -> None:
        self._ops = ops
        self.signals = signals
        self.params = params
        self.layout = layout
        self._batch = not isinstance(zeros, float)
        self._step = make_step(params, ops, signals.dt_s)
        # the bending mode's deflection at each height sensor, per metre of left-tip q
        self._phi = [_shape_at(pos, params.boom_half_span_m)
                     for pos in (layout.left_position_m, layout.right_position_m)]
        self.state = [zeros + v for v in initial_state(params)]
        self._sources = [NoiseSource(s) for s in seeds]
        self._q = (sensors.height_quantization_m, sensors.position_quantization_m,
                   sensors.pressure_quantization_pa)
        self._s = (sensors.height_noise_std_m, sensors.position_noise_std_m,
                   sensors.pressure_noise_std_pa)
        self._psi = signals.platform_roll_half_rad.tolist()
        self._dpsi = signals.platform_rate_half_rad_s.tolist()
        self._target = signals.target_roll_rad.tolist()
        self._heave = signals.heave_m.tolist()
        self._left_ok = signals.left_ok.tolist()
        self._right_ok = signals.right_ok.tolist()
        self._faults = signals.faults
        self._zeros = zeros
        self._last_h: list[Any] = [self._nan_init(zeros), self._nan_init(zeros)]
        self._blk: Any = None
        self._nan = zeros + np.nan if self._batch else float("nan")
        self.k = 0
        self._heights: HeightSensorModel | None = None
        if not sensors.paper_laser:
            self._heights = _height_model(sensors, signals, layout, seeds, zeros)

    @staticmethod
    def _nan_init(zeros: Any) -> Any:
        return zeros + np.nan if not isinstance(zeros, float) else float("nan")

    @property
    def n_steps(self) -> int:
        """Number of control periods in the run."""
        return int(self.signals.n_steps)

    @property
    def done(self) -> bool:
        """True once every period of the run has been advanced."""
        return self.k >= self.signals.n_steps

    def measure(self) -> RigSample:
        """Sample every sensor at t_k (noise drawn in fixed blocks per run)."""
        k = self.k
        j = k % NOISE_BLOCK
        if j == 0:
            if self._batch:
                # (B, C, N): row j is a (C, N) block whose channels are contiguous arrays
                if self._blk is None:
                    self._blk = np.empty((NOISE_BLOCK, N_NOISE_CHANNELS, len(self._sources)))
                for i, src in enumerate(self._sources):
                    self._blk[:, :, i] = src.block()
            else:
                self._blk = self._sources[0].block().tolist()
        row = self._blk[j]
        rint = self._ops.rint
        q_h, q_y, q_p = self._q
        s_h, s_y, s_p = self._s
        st = self.state
        psi_b, y, pa, pb = st[0], st[2], st[4], st[5]
        target = self._target[k]
        d_left, d_right = boom_distances(self._ops, self.layout, psi_b, target, self._heave[k])
        d_left = d_left + self._phi[0] * st[8]
        d_right = d_right + self._phi[1] * st[8]
        lok, rok = self._left_ok[k], self._right_ok[k]
        if self._heights is None:
            hl = rint((d_left + s_h * row[0]) / q_h) * q_h if lok else self._nan
            hr = rint((d_right + s_h * row[1]) / q_h) * q_h if rok else self._nan
        else:
            hl, hr = self._heights.read(k, d_left, d_right, (row[0], row[1]))
            hl = hl if lok else self._nan
            hr = hr if rok else self._nan
        sent = (True, True, True)
        if self._faults is not None:
            hl, hr, sent = self._apply_faults(k, hl, hr)
        return RigSample(
            k, hl, hr, lok, rok,
            rint((y + s_y * row[2]) / q_y) * q_y,
            rint((pa + s_p * row[3]) / q_p) * q_p,
            rint((pb + s_p * row[4]) / q_p) * q_p,
            psi_b - target, psi_b, target, self._psi[2 * k], y, st[3], pa - pb, *sent,
        )

    def _apply_faults(self, k: int, hl: Any, hr: Any) -> tuple[Any, Any, tuple[bool, bool, bool]]:
        """Stuck readings replace, spikes add to the measured heights of period k."""
        f = self._faults
        assert f is not None
        out = [hl, hr]
        for i in (0, 1):
            if f.stuck[i][k]:
                v = float(f.stuck_m[i][k])
                out[i] = self._last_h[i] if v != v else self._zeros + v  # NaN: frozen
            else:
                out[i] = out[i] + float(f.spike_m[i][k])
                self._last_h[i] = out[i]
        return out[0], out[1], (bool(f.sent[0][k]), bool(f.sent[1][k]), bool(f.state_sent[k]))

    def advance(self, valve_v: Any) -> None:
        """Integrate the plant over [t_k, t_k+1] with valve_v held; k += 1."""
        i2 = 2 * self.k
        p, dp = self._psi, self._dpsi
        self.state = self._step(
            self.state, valve_v, p[i2], dp[i2], p[i2 + 1], dp[i2 + 1], p[i2 + 2], dp[i2 + 2]
        )
        self.k += 1
