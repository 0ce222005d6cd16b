"""Health of each boom height sensor, and the roll estimate built from the good ones.

Pure Python, no ROS: `roll_estimator_node` converts sensor_msgs/Range into `RawReading` and
calls `HealthEstimator.step` once per control period (one stamp).

Each period every sensor gets one class, the fault classes of the commercial boom height
systems (codes as the SENSOR_* constants of boom_msgs/RollEstimate), checked in this order:

- INVALID: a malformed message: wrong frame id, a NaN or inverted [min_range, max_range], or a
  stamp more than ``stamp_future_tolerance_s`` ahead of the node clock or more than
  ``stamp_max_age_s`` behind it (checked once the clock runs; a sim clock at 0 has not started);
- NO_COMMUNICATION: no message for longer than ``sensor_timeout_s`` (a period without a message
  but within the timeout reuses the sensor's last good reading, sample-and-hold);
- NO_READING: the range is NaN or +Inf (REP-117: no echo);
- OUT_OF_RANGE: outside the message's [min_range, max_range] or the parameters'
  [min_height_m, max_height_m] (a negative or absurd height, −Inf = too close);
- STUCK: within ``stuck_band_m`` of one value for longer than ``stuck_time_s``. A boom held
  level over flat ground does read a constant *true* height, but a working sensor adds its noise
  (σ = ``height_noise_std_m``; the simulated laser: 0.5 mm on 0.1 mm quantisation steps): a
  reading lands within ±0.1 mm of an earlier one with probability about 0.17, N in a row with
  roughly 0.2^(N−1), so 0.1 s at 2 kHz never trips it (docs/SAFETY.md: a 100 Hz sensor should
  use 0.3 s). A noise-free sensor needs ``stuck_time_s: 0`` (check off);
- SPIKE: a jump from the last good reading larger than physically possible,
  ``(|y| max_roll_rate_rad_s + max_height_rate_m_s) Δt + 8 √2 σ + stuck_band_m`` (Δt since the
  last good reading, at least ``sensor_update_period_s`` for a sensor that holds its output
  between updates), or, with three
  or more candidate sensors, a residual of the least-squares line beyond ``outlier_residual_m``;
- OK.

Estimate: the least-squares roll through the OK sensors (paper eq. 1 for two). With one OK
sensor left, the roll comes from it and the centre height of the last fit through two or more
(single-sensor mode, for at most ``single_sensor_max_s`` since that fit): the distances lie on
h_i = h_c + y_i tan β, so tan β = (h_j − h_c)/y_j, with an error of Δh_c / y_j rad when the
centre height has changed by Δh_c since (heave of the vehicle, the target's height under the
boom centre). With no usable sensor, or after that, the last good roll is held,
``held_for_s`` counts up, and the estimate stays valid for at most ``hold_max_s``; then
``valid = False`` (the controller holds the valve at null).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from boom_sensors.roll_estimation import roll_from_heights

__all__ = [
    "CLASS_NAMES",
    "INVALID",
    "NO_COMMUNICATION",
    "NO_READING",
    "OK",
    "OUT_OF_RANGE",
    "SINGLE_SENSOR_MIN_LEVER",
    "SPIKE",
    "SPIKE_NOISE_SIGMAS",
    "STUCK",
    "EstimateSample",
    "HealthConfig",
    "HealthEstimator",
    "RawReading",
    "SensorTrack",
    "diagnostic_reports",
]

OK, NO_COMMUNICATION, NO_READING, OUT_OF_RANGE, STUCK, SPIKE, INVALID = range(7)
CLASS_NAMES = ("OK", "NO_COMMUNICATION", "NO_READING", "OUT_OF_RANGE", "STUCK", "SPIKE",
               "INVALID")
"""Names of the classes, indexed by code (the SENSOR_* constants of RollEstimate.msg)."""

SPIKE_NOISE_SIGMAS = 8.0
"""Noise allowance of the jump test in σ of a difference of two readings (√2 σ): a false
alarm probability of 1e-15 per reading for Gaussian noise."""

_NS = 1e-9


@dataclass(frozen=True)
class HealthConfig:
    """Thresholds of the health checks (the roll_estimator parameters of the same names).

    Attributes:
        sensor_timeout_s: No message for longer than this: NO_COMMUNICATION (s).
        hold_max_s: Longest hold of the last good roll before valid = False (s).
        min_height_m: Lowest plausible reading (m).
        max_height_m: Highest plausible reading (m).
        height_noise_std_m: Noise σ of a working sensor (m).
        max_roll_rate_rad_s: Fastest physically possible boom roll relative to the target (rad/s).
        max_height_rate_m_s: Fastest possible common height change (heave of boom or target, m/s).
        stuck_time_s: Constant for longer than this: STUCK (s); 0 = check off.
        stuck_band_m: "Constant": within this band (m), also the quantisation allowance.
        outlier_residual_m: Largest residual of the line fit with >= 3 sensors (m).
        stamp_future_tolerance_s: Largest stamp lead over the node clock (s).
        stamp_max_age_s: Largest stamp lag behind the node clock (s).
        single_sensor_max_s: Longest single-sensor estimate after the last fit through two or
            more sensors (s); 0 = off (fewer than two sensors: hold, then invalid).
        sensor_update_period_s: Interval between the sensors' new readings (s) when they
            update more slowly than they are read (an analogue output held between updates);
            a jump after a held reading has had this long to build up. 0: a new reading every
            period.
    """

    sensor_timeout_s: float = 0.01
    hold_max_s: float = 0.2
    min_height_m: float = 0.05
    max_height_m: float = 4.0
    height_noise_std_m: float = 0.5e-3
    max_roll_rate_rad_s: float = 1.0
    max_height_rate_m_s: float = 1.0
    stuck_time_s: float = 0.1
    stuck_band_m: float = 1e-4
    outlier_residual_m: float = 0.05
    stamp_future_tolerance_s: float = 0.02
    stamp_max_age_s: float = 0.2
    single_sensor_max_s: float = 5.0
    sensor_update_period_s: float = 0.0

    def spike_allowance_m(self, position_m: float, dt_s: float) -> float:
        """Largest jump from the last good reading, ``dt_s`` after it, that is not a SPIKE.

        ``dt_s`` is floored at the sensors' update period: a reading held since the last
        update stands for a boom that has been moving all along.
        """
        dt = max(dt_s, self.sensor_update_period_s)
        return ((abs(position_m) * self.max_roll_rate_rad_s + self.max_height_rate_m_s) * dt
                + SPIKE_NOISE_SIGMAS * math.sqrt(2.0) * self.height_noise_std_m
                + self.stuck_band_m)


SINGLE_SENSOR_MIN_LEVER = 0.5
"""Single-sensor mode only with a sensor at least this fraction of the largest sensor lever
|y| out: the error Δh_c / y_j grows as the lever shrinks (a sensor near the centre sees almost
no roll)."""


@dataclass(frozen=True)
class RawReading:
    """One sensor message, as far as the health checks need it.

    Attributes:
        range_m: The reading (m); NaN/±Inf allowed (they are classified).
        min_range_m: The message's min_range (m).
        max_range_m: The message's max_range (m).
        frame_ok: header.frame_id is the sensor's expected frame.
        stamp_ns: header.stamp (ns).
    """

    range_m: float
    min_range_m: float
    max_range_m: float
    frame_ok: bool = True
    stamp_ns: int = 0


@dataclass
class SensorTrack:
    """State and counters of one sensor."""

    status: int = OK
    status_since_ns: int | None = None
    last_msg_ns: int | None = None
    good_m: float | None = None
    good_ns: int | None = None
    shown_m: float = 0.0
    stuck_ref_m: float | None = None
    stuck_since_ns: int = 0
    counts: list[int] = field(default_factory=lambda: [0] * len(CLASS_NAMES))
    window: list[int] = field(default_factory=lambda: [0] * len(CLASS_NAMES))

    def set_status(self, status: int, t_ns: int) -> None:
        """Record this period's class."""
        if status != self.status or self.status_since_ns is None:
            self.status_since_ns = t_ns
        self.status = status
        self.counts[status] += 1
        self.window[status] += 1


@dataclass(frozen=True)
class EstimateSample:
    """One period's estimate: the RollEstimate message's fields (rad, rad/s, m, s)."""

    roll_rad: float
    roll_rate_rad_s: float
    heights_m: tuple[float, ...]
    sensor_used: tuple[bool, ...]
    sensor_status: tuple[int, ...]
    valid: bool
    held_for_s: float
    n_used: int
    centre_height_m: float = math.nan
    """Distance to the target at y = 0 (m): this period's fit, or in single-sensor mode the
    held one of the last fit; NaN before any fit."""
    single_for_s: float = 0.0
    """Single-sensor mode: time since the last fit through two or more sensors (s); 0 when
    not in it."""

    @property
    def state(self) -> str:
        """The estimate's state: 'fresh', 'single', 'held' or 'invalid'.

        'single': one sensor and the held centre height; 'held': valid, the last good roll;
        'invalid': the controller must hold.
        """
        if not self.valid:
            return "invalid"
        if self.held_for_s > 0.0:
            return "held"
        return "single" if self.single_for_s > 0.0 else "fresh"


class HealthEstimator:
    """Classifies every sensor each period and estimates the roll from the good ones.

    Args:
        n_sensors: Number of sensors (>= 2).
        config: Thresholds.
    """

    def __init__(self, n_sensors: int, config: HealthConfig | None = None) -> None:
        if n_sensors < 2:
            raise ValueError(f"n_sensors = {n_sensors}: the roll needs at least 2 sensors")
        self.config = config or HealthConfig()
        self.tracks = [SensorTrack() for _ in range(n_sensors)]
        self.periods = self.held = self.invalid = self.single = 0
        self.window_periods = self.window_held = self.window_invalid = self.window_single = 0
        self.restart()

    def restart(self) -> None:
        """Forget everything that keeps time, keep the counters (a backward clock jump).

        Each sensor's class, last good reading, stuck and spike references, the rate, the
        good-estimate hold and the centre height start again as at construction; the counts
        (also those of the diagnostics window) go on.
        """
        for i, tr in enumerate(self.tracks):
            self.tracks[i] = SensorTrack(counts=tr.counts, window=tr.window)
        self.roll_rad = 0.0
        self._rate_ns: int | None = None
        self._good_ns: int | None = None
        self._centre_m: float | None = None
        self._centre_ns: int | None = None
        self._source: int | None = None

    def reset_rate(self) -> None:
        """Forget the previous roll for the rate (e.g. after the sensor positions changed)."""
        self._rate_ns = None

    def reset_window(self) -> None:
        """Start a new counting window (after a diagnostics report)."""
        self.window_periods = self.window_held = self.window_invalid = self.window_single = 0
        for tr in self.tracks:
            tr.window = [0] * len(CLASS_NAMES)

    # --- classification ---------------------------------------------------------------------

    def _classify(
        self, tr: SensorTrack, r: RawReading | None, t_ns: int, clock_ns: int | None,
        position_m: float,
    ) -> tuple[int, float | None]:
        """(class, height to use or None) of one sensor; updates its detectors."""
        c = self.config
        if r is None:
            if tr.last_msg_ns is None or (t_ns - tr.last_msg_ns) * _NS > c.sensor_timeout_s:
                return NO_COMMUNICATION, None
            if tr.status == OK and tr.good_m is not None:
                return OK, tr.good_m  # sample-and-hold within the timeout
            return tr.status, None
        tr.last_msg_ns = t_ns
        lo, hi, h = r.min_range_m, r.max_range_m, r.range_m
        if not r.frame_ok or not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            return INVALID, None
        if clock_ns:  # 0/None: the clock has not started (sim time before the first /clock)
            lead_s = (r.stamp_ns - clock_ns) * _NS
            if lead_s > c.stamp_future_tolerance_s or -lead_s > c.stamp_max_age_s:
                return INVALID, None
        if math.isnan(h) or h == math.inf:
            return NO_READING, None
        if not (lo <= h <= hi and c.min_height_m <= h <= c.max_height_m):
            return OUT_OF_RANGE, None
        if c.stuck_time_s > 0.0:
            if tr.stuck_ref_m is not None and abs(h - tr.stuck_ref_m) <= c.stuck_band_m:
                if (t_ns - tr.stuck_since_ns) * _NS > c.stuck_time_s:
                    return STUCK, None
            else:
                tr.stuck_ref_m, tr.stuck_since_ns = h, t_ns
        if tr.good_m is not None and tr.good_ns is not None:
            allowed = c.spike_allowance_m(position_m, max(t_ns - tr.good_ns, 0) * _NS)
            if abs(h - tr.good_m) > allowed:
                return SPIKE, None
        return OK, h

    def _reject_outliers(
        self, ok: list[int], heights: dict[int, float], positions: Sequence[float]
    ) -> list[int]:
        """With >= 3 candidates: drop the worst residual while it exceeds the threshold.

        With three sensors the residuals have one degree of freedom, so their studentised
        values are equal in size whichever sensor is off: the tie is broken by the jump from
        each sensor's last good reading. Returns the rejected sensor indices.
        """
        rejected: list[int] = []
        limit = self.config.outlier_residual_m
        while len(ok) >= 3:
            ys = [positions[i] for i in ok]
            hs = [heights[i] for i in ok]
            n = len(ok)
            ym = sum(ys) / n
            syy = sum((y - ym) ** 2 for y in ys)
            if syy <= 0.0:
                break
            fit = roll_from_heights(ys, hs)
            slope = math.tan(fit.roll_rad)
            res = [h - fit.centre_height_m - slope * y for y, h in zip(ys, hs, strict=True)]
            if max(abs(x) for x in res) <= limit:
                break
            stud = [abs(x) / math.sqrt(max(1.0 - 1.0 / n - (y - ym) ** 2 / syy, 1e-12))
                    for x, y in zip(res, ys, strict=True)]
            top = max(stud)
            ties = [j for j, s in enumerate(stud) if s >= top * (1.0 - 1e-6)]

            goods = [self.tracks[i].good_m for i in ok]
            jumps = [abs(h - g) if g is not None else 0.0 for h, g in zip(hs, goods, strict=True)]
            worst = ok[max(ties, key=jumps.__getitem__)]
            rejected.append(worst)
            ok = [i for i in ok if i != worst]
        return rejected

    # --- one period -------------------------------------------------------------------------

    def step(
        self, t_ns: int, readings: Sequence[RawReading | None], positions_m: Sequence[float],
        clock_ns: int | None = None,
    ) -> EstimateSample:
        """Classify one period's readings (None: no message this period) and estimate the roll.

        Args:
            t_ns: The period's stamp (ns).
            readings: One per sensor, in sensor order.
            positions_m: Lateral sensor positions (m, +y left).
            clock_ns: The node clock (ns) for the stamp checks; None or 0: not running.
        """
        if len(readings) != len(self.tracks) or len(positions_m) != len(self.tracks):
            raise ValueError(f"{len(readings)} readings and {len(positions_m)} positions for "
                             f"{len(self.tracks)} sensors")
        status: list[int] = []
        heights: dict[int, float] = {}
        for i, (tr, r) in enumerate(zip(self.tracks, readings, strict=True)):
            s, h = self._classify(tr, r, t_ns, clock_ns, positions_m[i])
            status.append(s)
            if s == OK and h is not None:
                heights[i] = h
        ok = sorted(heights)
        for i in self._reject_outliers(ok, heights, positions_m):
            status[i] = SPIKE
            del heights[i]
        for i, tr in enumerate(self.tracks):
            tr.set_status(status[i], t_ns)
            if i in heights and readings[i] is not None:  # fresh good reading
                tr.good_m, tr.good_ns = heights[i], t_ns
            if tr.good_m is not None:
                tr.shown_m = tr.good_m
        used = sorted(heights)
        ys = [positions_m[i] for i in used]
        spread = len(used) >= 2 and max(ys) > min(ys)
        self.periods += 1
        self.window_periods += 1
        single_s = 0.0
        centre = math.nan
        if spread:
            self._switch_source(-1)
            fit = roll_from_heights(ys, [heights[i] for i in used])
            rate_out = self._rate(fit.roll_rad, t_ns)
            self.roll_rad, self._rate_ns, self._good_ns = fit.roll_rad, t_ns, t_ns
            self._centre_m, self._centre_ns = fit.centre_height_m, t_ns
            held_s, valid, centre = 0.0, True, fit.centre_height_m
        elif len(used) == 1 and self._single_usable(positions_m[used[0]], positions_m, t_ns):
            j = used[0]
            self._switch_source(j)
            centre_m, centre_ns = self._centre_m or 0.0, self._centre_ns or 0  # set: usable
            roll = math.atan((heights[j] - centre_m) / positions_m[j])
            rate_out = self._rate(roll, t_ns)
            self.roll_rad, self._rate_ns, self._good_ns = roll, t_ns, t_ns
            held_s, valid, centre = 0.0, True, centre_m
            single_s = max((t_ns - centre_ns) * _NS, _NS)
            self.single += 1
            self.window_single += 1
        else:
            used = []
            if self._good_ns is None:
                held_s, valid = 0.0, False
            else:
                held_s = max(t_ns - self._good_ns, 0) * _NS
                valid = held_s <= self.config.hold_max_s
            rate_out = 0.0
            if valid:
                self.held += 1
                self.window_held += 1
        if not valid:
            self.invalid += 1
            self.window_invalid += 1
        return EstimateSample(
            self.roll_rad, rate_out, tuple(tr.shown_m for tr in self.tracks),
            tuple(i in used for i in range(len(self.tracks))), tuple(status), valid, held_s,
            len(used), centre, single_s,
        )

    def _switch_source(self, source: int) -> None:
        """The estimate comes from `source` (-1: a fit, j: sensor j alone) this period.

        A change of source (fit ↔ single sensor, or another single sensor) restarts the rate:
        the two estimates differ by the centre height's error over the lever (Δh_c / y_j), and
        that step within one period would be a rate of several rad/s.
        """
        if source != self._source:
            self._source = source
            self._rate_ns = None

    def clear_centre(self) -> None:
        """Forget the held centre height; single-sensor mode waits for the next fit.

        For a change of the sensor positions: the centre height was fitted with the old ones.
        """
        self._centre_m = self._centre_ns = None

    def _rate(self, roll_rad: float, t_ns: int) -> float:
        """Finite difference to the previous good roll (rad/s); 0 for the first.

        Over at least the sensors' update period: a roll read from held readings changes
        in steps, each the motion of a whole update period.
        """
        if self._rate_ns is not None and t_ns > self._rate_ns:
            dt = max((t_ns - self._rate_ns) * _NS, self.config.sensor_update_period_s)
            return (roll_rad - self.roll_rad) / dt
        return 0.0

    def _single_usable(self, position_m: float, positions_m: Sequence[float], t_ns: int) -> bool:
        """Whether single-sensor mode may run with the sensor at `position_m`.

        It must be on, have a centre height from a recent enough fit, and the sensor must be
        far enough out (SINGLE_SENSOR_MIN_LEVER).
        """
        c = self.config
        if c.single_sensor_max_s <= 0.0 or self._centre_m is None or self._centre_ns is None:
            return False
        if (t_ns - self._centre_ns) * _NS > c.single_sensor_max_s:
            return False
        lever = max(abs(y) for y in positions_m)
        return abs(position_m) >= SINGLE_SENSOR_MIN_LEVER * lever > 0.0


def _level_of(tr: SensorTrack) -> int:
    if tr.status == OK:
        return 0 if sum(tr.window[1:]) == 0 else 1
    return 1 if tr.status == SPIKE else 2


def diagnostic_reports(
    est: HealthEstimator, names: Sequence[str], sample: EstimateSample, t_ns: int,
    extra: dict[str, int] | None = None,
) -> list[tuple[int, str, str, dict[str, object]]]:
    """(level, sensor name or '', message, key → value) per sensor, then the estimator's own.

    Sensor level: OK when it is OK and was OK all window; WARN when OK now after faults in the
    window, or SPIKE now (outliers are rejected, the sensor is otherwise working); ERROR for
    any other current fault. Estimator level: OK fresh, WARN single-sensor or held, ERROR
    invalid.
    """
    out: list[tuple[int, str, str, dict[str, object]]] = []
    for name, tr in zip(names, est.tracks, strict=True):
        since = 0.0 if tr.status_since_ns is None else max(t_ns - tr.status_since_ns, 0) * _NS
        faults = sum(tr.window[1:])
        if tr.status == OK:
            msg = "OK" if faults == 0 else f"OK; {faults} faulty periods in the last " \
                f"{est.window_periods}"
        else:
            msg = f"{CLASS_NAMES[tr.status]} for {since:.4f} s"
        values: dict[str, object] = {"status": CLASS_NAMES[tr.status]}
        for code, cname in enumerate(CLASS_NAMES):
            values[cname.lower()] = tr.counts[code]
        values["faulty_in_window"] = faults
        values["last_good_m"] = "none" if tr.good_m is None else f"{tr.good_m:.6f}"
        out.append((_level_of(tr), name, msg, values))
    state = sample.state
    level = {"fresh": 0, "single": 1, "held": 1, "invalid": 2}[state]
    if state == "fresh":
        msg = f"fresh, {sample.n_used} of {len(names)} sensors used"
    elif state == "single":
        name = next(n for n, u in zip(names, sample.sensor_used, strict=True) if u)
        msg = (f"single sensor {name}, centre height {sample.centre_height_m:.4f} m held for "
               f"{sample.single_for_s:.4f} s (single_sensor_max_s "
               f"{est.config.single_sensor_max_s:g} s)")
    elif state == "held":
        msg = f"held for {sample.held_for_s:.4f} s (hold_max_s {est.config.hold_max_s:g} s)"
    elif est._good_ns is None:
        msg = "invalid: no good roll yet; the controller must hold"
    else:
        msg = (f"invalid: held {sample.held_for_s:.4f} s > hold_max_s "
               f"{est.config.hold_max_s:g} s; the controller must hold")
    values = {"periods": est.periods, "periods_held": est.held, "periods_invalid": est.invalid,
              "window_periods": est.window_periods, "window_held": est.window_held,
              "window_invalid": est.window_invalid, "periods_single": est.single,
              "window_single": est.window_single, "held_for_s": f"{sample.held_for_s:.4f}",
              "single_for_s": f"{sample.single_for_s:.4f}",
              **(extra or {})}
    out.append((level, "", msg, values))
    return out
