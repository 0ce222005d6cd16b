"""Scenario files: what the rig does during one simulated test run.

A scenario is a YAML file (schema: ``docs/SCENARIOS.md``) that sets the motion
of the 6-DOF motion platform under the sprayer, the roll of the target surface
the boom must stay parallel to, the offsets of the true plant from the
controller's nominal parameters, the sensor imperfections, and the window over
which performance indices are computed.

:func:`load_scenario` reads and validates a file; :func:`parse_scenario` does the
same for an already-loaded mapping.  Every problem is reported as one
:class:`~boom_plant_sim.errors.ScenarioError` whose message names the file, the
full key path (e.g. ``platform.roll.frequency_hz``), the bad value and what is
allowed.

Units: SI everywhere in code (rad, m, s, Pa).  Degrees appear only in YAML keys
that end in ``_deg``; they are converted to radians on parsing.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final, Literal, NoReturn

import numpy as np
import numpy.typing as npt
import yaml

from boom_plant_sim.errors import ScenarioError
from boom_plant_sim.profiles import (
    ISO8608_GD_N0_M3,
    BoundedProfile,
    Csv,
    Iso8608Heave,
    Iso8608Roll,
    Multisine,
    PaperTC2,
    Profile,
    Sine,
    ZeroProfile,
)

__all__ = [
    "CONTROL_PERIOD_RANGE_S",
    "DEFAULT_CONTROL_PERIOD_S",
    "DEFAULT_METRICS_CYCLES",
    "DEFAULT_METRICS_WINDOW_S",
    "DOF_NAMES",
    "FAULT_KINDS",
    "LIMIT_CHECK_STEP_S",
    "MAX_DURATION_S",
    "PLANT_SCALE_NAMES",
    "PLANT_SCALE_RANGE",
    "PLATFORM_BAND_HZ",
    "PLATFORM_MAX_ROTATION_DEG",
    "PLATFORM_MAX_ROTATION_RAD",
    "PLATFORM_MAX_TRANSLATION_M",
    "ROTATION_DOFS",
    "TRANSLATION_DOFS",
    "Dropout",
    "Fault",
    "MetricsWindow",
    "PlatformMotion",
    "Scenario",
    "SensorConfig",
    "check_profile_limits",
    "load_scenario",
    "parse_scenario",
]

# --------------------------------------------------------------------------- rig limits

PLATFORM_MAX_ROTATION_DEG: Final = 10.0
"""Largest rotation of the 6-DOF motion platform about any axis, deg (MODEL.md section 1)."""

PLATFORM_MAX_ROTATION_RAD: Final = math.radians(PLATFORM_MAX_ROTATION_DEG)
"""Largest rotation of the 6-DOF motion platform about any axis, rad."""

PLATFORM_MAX_TRANSLATION_M: Final = 0.4
"""Largest translation of the 6-DOF motion platform along any axis, m (MODEL.md section 1)."""

PLATFORM_BAND_HZ: Final = (0.01, 35.0)
"""Frequency range of the 6-DOF motion platform, Hz (MODEL.md section 1)."""

ROTATION_DOFS: Final = ("roll", "pitch", "yaw")
"""Rotational platform DOFs (REP-103: about x forward, y left, z up), in rad."""

TRANSLATION_DOFS: Final = ("surge", "sway", "heave")
"""Translational platform DOFs (REP-103: along x forward, y left, z up), in m."""

DOF_NAMES: Final = ROTATION_DOFS + TRANSLATION_DOFS
"""All six platform DOFs, in the order of :class:`PlatformMotion`'s fields."""

MAX_DURATION_S: Final = 3600.0
"""Longest allowed scenario, s."""

DEFAULT_CONTROL_PERIOD_S: Final = 0.0005
"""Control period of the paper's rig computer (0.5 ms, 2 kHz), s."""

CONTROL_PERIOD_RANGE_S: Final = (1e-4, 0.01)
"""Allowed control period, s."""

PLANT_SCALE_NAMES: Final = (
    "bulk_modulus_scale",
    "leakage_scale",
    "viscous_friction_scale",
    "coulomb_friction_scale",
    "disturbance_force_scale",
    "flow_gain_scale",
    "moving_mass_scale",
    "boom_inertia_scale",
    "suspension_stiffness_scale",
    "suspension_damping_scale",
)
"""Names of the plant scale factors (true plant value / controller nominal value)."""

PLANT_SCALE_RANGE: Final = (0.2, 5.0)
"""Allowed range of every plant scale factor."""

DEFAULT_METRICS_CYCLES: Final = 2
"""Cycles in the default metrics window (the paper's indices use the last two cycles)."""

DEFAULT_METRICS_WINDOW_S: Final = 10.0
"""Default metrics window when no input is periodic, s (clipped to the duration)."""

LIMIT_CHECK_STEP_S: Final = 1e-3
"""Step of the time grid over which the parser checks the rig limits, s."""

_REL_TOL: Final = 1e-9
"""Relative slack on combined-peak and sampled limit checks (rounding of deg/rad conversions)."""

_SENSOR_NAMES: Final = ("left", "right")
_PROFILE_KINDS: Final = ("zero", "sine", "paper_tc2", "multisine", "iso8608", "csv")
_PAPER_TC2_MAX_FREQUENCY_HZ: Final = PLATFORM_BAND_HZ[1] / 5.0
_MULTISINE_MAX_COMPONENTS: Final = 100
_MAX_DROPOUTS: Final = 1000
_MAX_FAULTS: Final = 1000
_FAULT_TARGETS: Final = ("left", "right", "state")
_STUCK_VALUE_LIMIT_M: Final = 100.0
_SPIKE_AMPLITUDE_LIMIT_M: Final = 10.0

FAULT_KINDS: Final = ("dropout", "no_reading", "stuck", "spike", "stop_state")
"""Injected faults (docs/SCENARIOS.md, faults): a height sensor publishes nothing (dropout),
publishes +Inf (no_reading), repeats one value (stuck), or adds a spike train (spike); the
plant's CylinderState stops (stop_state)."""
_ISO_SPEED_RANGE_MPS: Final = (0.5, 15.0)
_ISO_TRACK_RANGE_M: Final = (0.5, 30.0)
_UNIT_SUFFIXES: Final = ("_deg", "_m", "_rad", "_mm", "_cm", "_mrad")
_SEED_MAX: Final = 2**63 - 1


# --------------------------------------------------------------------------- limit checks


def _format_number(x: float) -> str:
    """Format a number compactly for a message."""
    return f"{x:.6g}"


def check_profile_limits(
    profile: Profile,
    t_s: npt.ArrayLike,
    *,
    label: str,
    rotational: bool,
    what: str = "the motion platform's range",
) -> None:
    """Check one profile against the motion platform's envelope.

    The band check applies to non-constant profiles: the profile's
    ``frequency_band_hz`` must lie within 0.01-35 Hz.  The amplitude check
    accepts the profile at once when its ``peak_abs_bound`` (if it has one) is
    within the limit; otherwise it samples the profile over ``t_s``.

    Args:
        profile: The profile (rad for a rotation, m for a translation).
        t_s: Time grid in s over which to sample the value.
        label: Key path naming the DOF in messages, e.g. ``"platform.roll"``.
        rotational: True for a rotation (limit 10 deg), False for a translation
            (limit 0.4 m).
        what: Phrase naming whose limit it is, for messages.

    Raises:
        ScenarioError: The band or the amplitude is out of range; the message
            names the DOF, the measured value and the limit.
    """
    lo, hi = profile.frequency_band_hz
    band_lo, band_hi = PLATFORM_BAND_HZ
    if (lo, hi) != (0.0, 0.0) and (
        lo < band_lo * (1.0 - _REL_TOL) or hi > band_hi * (1.0 + _REL_TOL)
    ):
        raise ScenarioError(
            f"{label}: frequency content {_format_number(lo)}-{_format_number(hi)} Hz"
            f" ({profile.describe()}) is outside {what}; allowed: {band_lo:g} to {band_hi:g} Hz"
        )
    limit = PLATFORM_MAX_ROTATION_RAD if rotational else PLATFORM_MAX_TRANSLATION_M
    if isinstance(profile, BoundedProfile) and profile.peak_abs_bound <= limit * (1.0 + _REL_TOL):
        return
    t = np.asarray(t_s, dtype=np.float64).reshape(-1)
    if t.size == 0:
        return
    value = profile.sample(t)[0]
    if not np.all(np.isfinite(value)):
        k = int(np.argmin(np.isfinite(value)))
        raise ScenarioError(
            f"{label}: the profile is not finite at t = {_format_number(float(t[k]))} s"
            f" ({profile.describe()})"
        )
    k = int(np.argmax(np.abs(value)))
    peak = abs(float(value[k]))
    if peak <= limit * (1.0 + _REL_TOL):
        return
    hint = ""
    if isinstance(profile, Csv) and rotational:
        hint = " (CSV values are in rad, not degrees)"
    if rotational:
        measured = f"{math.degrees(peak):.4g} deg ({peak:.4g} rad)"
        allowed = f"|{label.rsplit('.', 1)[-1]}| <= {PLATFORM_MAX_ROTATION_DEG:g} deg"
    else:
        measured = f"{peak:.4g} m"
        allowed = f"|{label.rsplit('.', 1)[-1]}| <= {PLATFORM_MAX_TRANSLATION_M:g} m"
    raise ScenarioError(
        f"{label}: |value| reaches {measured} at t = {_format_number(float(t[k]))} s{hint},"
        f" beyond {what}; allowed: {allowed}"
    )


# --------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True)
class PlatformMotion:
    """Motion of the 6-DOF motion platform under the sprayer (REP-103 axes).

    Axes: x forward, y left, z up; roll about +x (positive lifts the left side),
    pitch about +y, yaw about +z.  Every DOF defaults to :class:`ZeroProfile`.

    Attributes:
        roll: Roll profile, rad.
        pitch: Pitch profile, rad.
        yaw: Yaw profile, rad.
        surge: Surge (x) profile, m.
        sway: Sway (y) profile, m.
        heave: Heave (z) profile, m.
    """

    roll: Profile = field(default_factory=ZeroProfile)
    pitch: Profile = field(default_factory=ZeroProfile)
    yaw: Profile = field(default_factory=ZeroProfile)
    surge: Profile = field(default_factory=ZeroProfile)
    sway: Profile = field(default_factory=ZeroProfile)
    heave: Profile = field(default_factory=ZeroProfile)

    def profiles(self) -> dict[str, Profile]:
        """Return the DOF name -> profile mapping, in :data:`DOF_NAMES` order."""
        return {name: getattr(self, name) for name in DOF_NAMES}

    def check_limits(self, t_s: npt.ArrayLike) -> None:
        """Check every DOF against the motion platform's envelope.

        Limits (MODEL.md section 1): ``|rotation| <= 10 deg``,
        ``|translation| <= 0.4 m`` (sampled over ``t_s`` unless the profile's
        peak bound already proves it), and a frequency band within 0.01-35 Hz
        for every non-constant profile.

        Args:
            t_s: Time grid in s.

        Raises:
            ScenarioError: A DOF is out of range; the message names the DOF
                (``platform.<dof>``), the measured value and the limit.
        """
        for name, profile in self.profiles().items():
            check_profile_limits(
                profile, t_s, label=f"platform.{name}", rotational=name in ROTATION_DOFS
            )


@dataclass(frozen=True)
class Dropout:
    """An interval during which one boom height sensor returns no reading.

    Attributes:
        sensor: ``"left"`` or ``"right"`` height sensor.
        start_s: Start of the dropout, s from the start of the run (>= 0).
        duration_s: Length of the dropout, s (> 0).
    """

    sensor: Literal["left", "right"]
    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        """Validate the fields."""
        if self.sensor not in _SENSOR_NAMES:
            raise ScenarioError(
                f"dropout sensor: {self.sensor!r} is not a height sensor; allowed: left, right"
            )
        for name in ("start_s", "duration_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ScenarioError(f"dropout {name}: {value!r} is not a number")
            if not math.isfinite(value):
                raise ScenarioError(f"dropout {name}: {value!r} is not a finite number")
            object.__setattr__(self, name, float(value))
        if self.start_s < 0.0:
            raise ScenarioError(f"dropout start_s: {self.start_s!r} must be >= 0 s")
        if self.duration_s <= 0.0:
            raise ScenarioError(f"dropout duration_s: {self.duration_s!r} must be > 0 s")

    @property
    def end_s(self) -> float:
        """End of the dropout, s (exclusive)."""
        return self.start_s + self.duration_s

    def active(self, t_s: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Return True where ``start_s <= t < end_s``.

        Args:
            t_s: Times in s, any shape.

        Returns:
            Boolean array with the shape of ``t_s``.
        """
        t = np.asarray(t_s, dtype=np.float64)
        return (t >= self.start_s) & (t < self.end_s)


@dataclass(frozen=True)
class Fault:
    """One injected fault (the scenario's ``faults`` list; docs/SCENARIOS.md).

    Attributes:
        kind: One of :data:`FAULT_KINDS`.
        sensor: ``"left"`` or ``"right"`` (height sensor faults), ``"state"`` (stop_state).
        start_s: Start, s from the start of the run (>= 0).
        duration_s: Length, s (> 0); the fault is active on [start_s, start_s + duration_s).
        value_m: stuck: the reading it is stuck at, m; None: frozen at its last reading.
        amplitude_m: spike: added to the reading during each spike, m (signed, non-zero).
        period_s: spike: time from one spike's start to the next, s.
        width_s: spike: length of each spike, s; 0 = one control period.
    """

    kind: str
    sensor: str
    start_s: float
    duration_s: float
    value_m: float | None = None
    amplitude_m: float = 0.0
    period_s: float = 0.0
    width_s: float = 0.0

    @property
    def end_s(self) -> float:
        """End of the fault, s (exclusive)."""
        return self.start_s + self.duration_s

    def active(self, t_s: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """True where ``start_s <= t < end_s``."""
        t = np.asarray(t_s, dtype=np.float64)
        return (t >= self.start_s) & (t < self.end_s)

    def spike_mask(self, t_s: npt.ArrayLike, control_period_s: float) -> npt.NDArray[np.bool_]:
        """spike: True in the periods that carry a spike (each at least one period long).

        Spike j covers [start_s + j period_s, start_s + j period_s + width), width = width_s
        or one control period when width_s is 0; times are matched on the control grid with
        a half-period tolerance so that rounding does not drop a spike.
        """
        t = np.asarray(t_s, dtype=np.float64)
        width = self.width_s if self.width_s > 0.0 else control_period_s
        phase = (t - self.start_s + 0.5 * control_period_s) % self.period_s
        return self.active(t) & (phase < width)


@dataclass(frozen=True)
class SensorConfig:
    """Imperfections of the simulated sensors.

    Noise is zero-mean Gaussian with the given standard deviation; quantisation
    rounds to the given step (0 disables it).  Defaults and their sources are in
    ``docs/SCENARIOS.md``.

    Attributes:
        height_noise_std_m: Laser height sensor noise, m.  Banner LTF12
            repeatability +-1 mm taken as 2 sigma.
        height_quantization_m: Laser height sensor quantisation step, m
            (0.1 mm: a round value above the 16-bit A/D step over a 3-6 m taught
            analogue window, and 5 times below the noise).
        position_noise_std_m: Cylinder position sensor noise, m.  MTS
            magnetostrictive +-2.5 um accuracy class taken as 2 sigma.
        position_quantization_m: Cylinder position sensor quantisation step, m
            (1 um digital resolution).
        pressure_noise_std_pa: Pressure sensor noise, Pa.  +-1 bar repeatability
            taken as 2 sigma.
        pressure_quantization_pa: Pressure quantisation step, Pa (200 bar span
            over the 16-bit A/D of the PCI-1716: 2e7 Pa / 65536).
        dropouts: Height sensor dropouts.
    """

    height_noise_std_m: float = 0.5e-3
    height_quantization_m: float = 0.1e-3
    position_noise_std_m: float = 1.25e-6
    position_quantization_m: float = 1e-6
    pressure_noise_std_pa: float = 0.5e5
    pressure_quantization_pa: float = 305.0
    dropouts: tuple[Dropout, ...] = ()

    def dropout_mask(
        self, sensor: Literal["left", "right"], t_s: npt.ArrayLike
    ) -> npt.NDArray[np.bool_]:
        """Return True where ``sensor`` is in a dropout.

        Args:
            sensor: ``"left"`` or ``"right"``.
            t_s: Times in s, any shape.

        Returns:
            Boolean array with the shape of ``t_s``.
        """
        t = np.asarray(t_s, dtype=np.float64)
        mask = np.zeros(t.shape, dtype=np.bool_)
        for dropout in self.dropouts:
            if dropout.sensor == sensor:
                mask |= dropout.active(t)
        return mask


_SENSOR_RANGES: Final[Mapping[str, tuple[float, str]]] = MappingProxyType(
    {
        "height_noise_std_m": (0.05, "m"),
        "height_quantization_m": (0.05, "m"),
        "position_noise_std_m": (1e-3, "m"),
        "position_quantization_m": (1e-3, "m"),
        "pressure_noise_std_pa": (1e6, "Pa"),
        "pressure_quantization_pa": (1e6, "Pa"),
    }
)
"""Upper bound and unit of each numeric SensorConfig field.

Lower bound: 0 for a noise standard deviation (no noise); a quantisation step must
be > 0 (the measurement model divides by it).
"""


@dataclass(frozen=True)
class MetricsWindow:
    """The interval at the end of the run over which performance indices are computed.

    Set either ``window_s`` (the last ``window_s`` seconds) or ``last_cycles``
    with ``period_s`` (the last ``last_cycles * period_s`` seconds).  With
    neither, :meth:`resolve` uses the last ``min(10 s, duration)``; the scenario
    parser instead fills in the last 2 cycles of the slowest periodic input when
    there is one (see ``docs/SCENARIOS.md``).

    Attributes:
        window_s: Window length, s.
        last_cycles: Number of cycles.
        period_s: Period of one cycle, s.
    """

    window_s: float | None = None
    last_cycles: int | None = None
    period_s: float | None = None

    def length_s(self, duration_s: float) -> float:
        """Return the window length in s, before checking it against the duration.

        Args:
            duration_s: Duration of the run, s.

        Raises:
            ScenarioError: The fields are inconsistent.
        """
        if self.window_s is not None:
            if self.last_cycles is not None or self.period_s is not None:
                raise ScenarioError(
                    "metrics: window_s excludes last_cycles and period_s; set one or the other"
                )
            return float(self.window_s)
        if self.last_cycles is not None:
            if self.period_s is None:
                raise ScenarioError("metrics: last_cycles needs period_s (s)")
            return self.last_cycles * float(self.period_s)
        if self.period_s is not None:
            raise ScenarioError("metrics: period_s needs last_cycles")
        return min(DEFAULT_METRICS_WINDOW_S, float(duration_s))

    def resolve(self, duration_s: float) -> tuple[float, float]:
        """Return the metrics interval ``(t_start_s, t_end_s)``; it ends at ``duration_s``.

        Args:
            duration_s: Duration of the run, s (> 0).

        Returns:
            Start and end time of the window, s.

        Raises:
            ScenarioError: The fields are inconsistent, or the window is not
                positive or is longer than the run.
        """
        length = self.length_s(duration_s)
        if not math.isfinite(length) or length <= 0.0:
            raise ScenarioError(f"metrics: window length {length!r} s must be > 0")
        if length > duration_s * (1.0 + _REL_TOL):
            raise ScenarioError(
                f"metrics: the window ({_format_number(length)} s) is longer than duration_s"
                f" ({_format_number(duration_s)} s); allowed: window <= duration_s"
            )
        return (max(0.0, float(duration_s) - length), float(duration_s))


@dataclass(frozen=True)
class Scenario:
    """One validated test run.

    Attributes:
        name: Scenario name (default: the file stem).
        duration_s: Length of the run, s, in (0, 3600].
        control_period_s: Controller sample period, s, in [1e-4, 0.01]
            (default 0.5 ms, the paper's).
        seed: Seed of every random source of the run (sensor noise, and ISO 8608
            roads that set no seed of their own), >= 0.
        platform: Motion of the 6-DOF motion platform.
        target_roll: Roll (rad) of the target surface (ground or canopy) the boom
            must stay parallel to.
        plant_scales: True plant / controller nominal parameter ratios, one per
            name of :data:`PLANT_SCALE_NAMES` (1.0 when not set).
        sensors: Sensor imperfections.
        metrics: Metrics window.
        description: Free text.
        faults: Injected faults (sensor dropouts, stuck readings, spikes, a stopped
            cylinder state), in file order.
    """

    name: str
    duration_s: float
    control_period_s: float
    seed: int
    platform: PlatformMotion
    target_roll: Profile
    plant_scales: Mapping[str, float]
    sensors: SensorConfig
    metrics: MetricsWindow
    description: str = ""
    faults: tuple[Fault, ...] = ()

    def metrics_interval_s(self) -> tuple[float, float]:
        """Return ``metrics.resolve(duration_s)``: the metrics interval in s."""
        return self.metrics.resolve(self.duration_s)

    def check_limits(self, t_s: npt.ArrayLike) -> None:
        """Check the platform motion and the target roll against the rig envelope.

        Args:
            t_s: Time grid in s.

        Raises:
            ScenarioError: A profile is out of range.
        """
        self.platform.check_limits(t_s)
        check_profile_limits(
            self.target_roll,
            t_s,
            label="target.roll",
            rotational=True,
            what=_TARGET_LIMIT_WHAT,
        )

    def describe(self) -> str:
        """Return a multi-line human-readable summary."""
        start, end = self.metrics_interval_s()
        lines = [
            f"scenario {self.name}: {self.duration_s:g} s, control period "
            f"{self.control_period_s * 1e3:g} ms, seed {self.seed}",
        ]
        for dof, profile in self.platform.profiles().items():
            lines.append(f"  platform.{dof}: {profile.describe()}")
        lines.append(f"  target.roll: {self.target_roll.describe()}")
        scaled = {k: v for k, v in self.plant_scales.items() if v != 1.0}
        lines.append(f"  plant (truth/nominal): {scaled or 'nominal'}")
        lines.append(f"  metrics window: {start:g}-{end:g} s")
        for f in self.faults:
            lines.append(f"  fault: {f.kind} on {f.sensor}, {f.start_s:g}-{f.end_s:g} s")
        return "\n".join(lines)


# --------------------------------------------------------------------------- YAML loading


class _Loader(yaml.SafeLoader):
    """Safe YAML loader that rejects duplicate keys and reads ``5e-4`` as a float."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    """Build a mapping, raising on a duplicate key."""
    loader.flatten_mapping(node)
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            first = seen.get(key)
        except TypeError:
            continue  # unhashable: construct_mapping reports it
        if first is not None:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"duplicate key {key!r} (first defined on line {first + 1})",
                key_node.start_mark,
            )
        seen[key] = key_node.start_mark.line
    mapping: dict[Any, Any] = loader.construct_mapping(node, deep=True)
    return mapping


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _load_yaml(path: Path) -> Any:
    """Read a YAML file, wrapping every failure in a ScenarioError naming file and line."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(
            f"{path}: cannot read the scenario file ({exc.strerror or exc})"
        ) from exc
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text ({exc.reason})") from exc
    try:
        return yaml.load(text, Loader=_Loader)  # _Loader is a SafeLoader
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = " ".join(p for p in (exc.context, exc.problem) if p)
        started = exc.context_mark
        if started is not None and mark is not None and started.line != mark.line:
            problem += f" (the construct started on line {started.line + 1})"
        raise ScenarioError(f"{path}{where}: YAML syntax error: {problem}") from exc
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: YAML error: {exc}") from exc


# --------------------------------------------------------------------------- parsing


def _join(path: str, key: str) -> str:
    """Join a key path and a key."""
    return f"{path}.{key}" if path else key


def _kind_of(value: object) -> str:
    """Name the YAML type of a value for a message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {value!r}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, int):
        return f"integer {value!r}"
    if isinstance(value, float):
        return f"number {value!r}"
    if isinstance(value, Mapping):
        return "mapping"
    if isinstance(value, (list, tuple)):
        return "list"
    return type(value).__name__


def _range_text(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool, unit: str) -> str:
    """Describe an allowed range."""
    suffix = f" {unit}" if unit else ""
    if lo is not None and hi is not None and not lo_open and not hi_open:
        return f"{lo:g} to {hi:g}{suffix}"
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    return " and ".join(parts) + suffix


_TARGET_LIMIT_WHAT: Final = "the target roll range (the motion platform's envelope)"


@dataclass(frozen=True)
class _Dof:
    """What the parser needs to know about the DOF a profile spec drives.

    Attributes:
        path: Key path of the spec, e.g. ``platform.roll``.
        rotational: True for a rotation (keys ``*_deg``), False for a translation
            (keys ``*_m``).
        iso_role: ``"roll"`` or ``"heave"`` where ``kind: iso8608`` is valid, else None.
        default_seed: Seed of an ISO 8608 road that sets none (the scenario seed).
        limit_what: Phrase naming whose limit applies, for messages.
    """

    path: str
    rotational: bool
    iso_role: Literal["roll", "heave"] | None
    default_seed: int
    limit_what: str

    @property
    def suffix(self) -> str:
        """Unit suffix of the amplitude and offset keys."""
        return "_deg" if self.rotational else "_m"

    @property
    def unit(self) -> str:
        """User unit of amplitudes: deg or m."""
        return "deg" if self.rotational else "m"

    @property
    def limit(self) -> float:
        """Largest |value| in user units: 10 deg or 0.4 m."""
        return PLATFORM_MAX_ROTATION_DEG if self.rotational else PLATFORM_MAX_TRANSLATION_M

    def to_si(self, value: float) -> float:
        """Convert a value in user units to SI (deg to rad; m stays m)."""
        return math.radians(value) if self.rotational else float(value)


class _Parser:
    """Validating parser of one scenario mapping."""

    def __init__(self, source: str, base_dir: Path) -> None:
        self.source = source
        self.base_dir = base_dir

    # ---- primitives

    def fail(self, path: str, message: str) -> NoReturn:
        """Raise a ScenarioError naming the source and key path."""
        where = path if path else "top level"
        raise ScenarioError(f"{self.source}: {where}: {message}")

    def mapping(self, value: object, path: str) -> Mapping[str, Any]:
        """Return ``value`` as a mapping with string keys."""
        if not isinstance(value, Mapping):
            self.fail(path, f"expected a mapping, got {_kind_of(value)}")
        for key in value:
            if not isinstance(key, str):
                self.fail(path, f"key {key!r} is not a string")
        return value

    def check_keys(
        self,
        m: Mapping[str, Any],
        path: str,
        allowed: Sequence[str],
        required: Sequence[str] = (),
    ) -> None:
        """Fail on an unknown key (listing the allowed ones) or a missing required key."""
        for key in m:
            if key not in allowed:
                self.fail(
                    _join(path, key),
                    f"unknown key; allowed keys {'in ' + path if path else 'at the top level'}:"
                    f" {', '.join(allowed)}",
                )
        for key in required:
            if key not in m:
                self.fail(
                    _join(path, key),
                    f"is required; allowed keys {'in ' + path if path else 'at the top level'}:"
                    f" {', '.join(allowed)}",
                )

    def number(
        self,
        value: object,
        path: str,
        *,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
        unit: str = "",
        why: str = "",
    ) -> float:
        """Return ``value`` as a finite float within the range."""
        allowed = _range_text(lo, hi, lo_open, hi_open, unit) + (f" ({why})" if why else "")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, f"expected a number, got {_kind_of(value)}; allowed: {allowed}")
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            self.fail(path, f"{value!r} is not a finite number; allowed: {allowed}")
        if (lo is not None and (x < lo or (lo_open and x == lo))) or (
            hi is not None and (x > hi or (hi_open and x == hi))
        ):
            self.fail(path, f"{value!r} is out of range; allowed: {allowed}")
        return x

    def integer(self, value: object, path: str, *, lo: int, hi: int, why: str = "") -> int:
        """Return ``value`` as an int within ``[lo, hi]``."""
        allowed = f"an integer from {lo} to {hi}" + (f" ({why})" if why else "")
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, f"expected an integer, got {_kind_of(value)}; allowed: {allowed}")
        if value < lo or value > hi:
            self.fail(path, f"{value!r} is out of range; allowed: {allowed}")
        return value

    def string(self, value: object, path: str, *, choices: Sequence[str] | None = None) -> str:
        """Return ``value`` as a string, optionally one of ``choices``."""
        allowed = f"one of {', '.join(choices)}" if choices is not None else "a string"
        if not isinstance(value, str):
            self.fail(path, f"expected a string, got {_kind_of(value)}; allowed: {allowed}")
        if choices is not None and value not in choices:
            self.fail(path, f"{value!r} is not allowed; allowed: {allowed}")
        return value

    def optional_section(self, m: Mapping[str, Any], key: str) -> Mapping[str, Any]:
        """Return an optional top-level section (absent or null: empty)."""
        value = m.get(key)
        if value is None:
            return {}
        return self.mapping(value, key)

    # ---- profiles

    def check_units(self, m: Mapping[str, Any], path: str, bases: Sequence[str], dof: _Dof) -> None:
        """Fail on a unit-bearing key without suffix or with the wrong suffix."""
        nature = "a rotation, in degrees" if dof.rotational else "a translation, in metres"
        for base in bases:
            if base in m:
                self.fail(
                    _join(path, base),
                    f"a unit suffix is required: use {base}{dof.suffix} ({dof.path} is {nature})",
                )
            for suffix in _UNIT_SUFFIXES:
                if suffix != dof.suffix and base + suffix in m:
                    self.fail(
                        _join(path, base + suffix),
                        f"wrong unit suffix: use {base}{dof.suffix} ({dof.path} is {nature})",
                    )

    def amplitude(self, value: object, path: str, dof: _Dof, hi: float, why: str) -> float:
        """Parse an amplitude in user units (deg or m), in ``[0, hi]``."""
        return self.number(value, path, lo=0.0, hi=hi, unit=dof.unit, why=why)

    def frequency(
        self, value: object, path: str, hi: float = PLATFORM_BAND_HZ[1], why: str = ""
    ) -> float:
        """Parse a frequency in Hz within the motion platform's band (or a lower ``hi``)."""
        return self.number(
            value,
            path,
            lo=PLATFORM_BAND_HZ[0],
            hi=hi,
            unit="Hz",
            why=why or "the motion platform's band",
        )

    def phase(self, value: object, path: str) -> float:
        """Parse a phase in degrees within [-360, 360] and return it in rad."""
        return math.radians(self.number(value, path, lo=-360.0, hi=360.0, unit="deg"))

    def profile(self, spec: object, dof: _Dof) -> Profile:
        """Parse one profile spec for the DOF ``dof``."""
        path = dof.path
        kinds = ", ".join(_PROFILE_KINDS)
        if spec is None:
            self.fail(
                path,
                f"expected a profile mapping, got null; allowed kinds: {kinds}"
                " (use {kind: zero} for a still DOF)",
            )
        m = self.mapping(spec, path)
        kind_path = _join(path, "kind")
        if "kind" not in m:
            self.fail(kind_path, f"is required; allowed kinds: {kinds}")
        kind = self.string(m["kind"], kind_path, choices=_PROFILE_KINDS)
        if kind == "zero":
            self.check_keys(m, path, ["kind"], ["kind"])
            return ZeroProfile()
        if kind == "sine":
            return self.sine(m, dof)
        if kind == "paper_tc2":
            return self.paper_tc2(m, dof)
        if kind == "multisine":
            return self.multisine(m, dof)
        if kind == "iso8608":
            return self.iso8608(m, dof)
        return self.csv(m, dof)

    def sine(self, m: Mapping[str, Any], dof: _Dof) -> Sine:
        """Parse a ``kind: sine`` spec."""
        path = dof.path
        amp_key, off_key = f"amplitude{dof.suffix}", f"offset{dof.suffix}"
        self.check_units(m, path, ["amplitude", "offset"], dof)
        self.check_keys(
            m,
            path,
            ["kind", amp_key, "frequency_hz", "phase_deg", off_key],
            ["kind", amp_key, "frequency_hz"],
        )
        amp = self.amplitude(m[amp_key], _join(path, amp_key), dof, dof.limit, dof.limit_what)
        freq = self.frequency(m["frequency_hz"], _join(path, "frequency_hz"))
        phase = self.phase(m.get("phase_deg", 0.0), _join(path, "phase_deg"))
        offset = self.number(
            m.get(off_key, 0.0),
            _join(path, off_key),
            lo=-dof.limit,
            hi=dof.limit,
            unit=dof.unit,
            why=dof.limit_what,
        )
        peak = amp + abs(offset)
        if peak > dof.limit * (1.0 + _REL_TOL):
            self.fail(
                _join(path, amp_key),
                f"{amp_key} {amp:g} + |{off_key}| {abs(offset):g} = {peak:g} {dof.unit} exceeds"
                f" {dof.limit_what}; allowed: {amp_key} + |{off_key}| <= {dof.limit:g} {dof.unit}",
            )
        return Sine(dof.to_si(amp), freq, phase, dof.to_si(offset))

    def paper_tc2(self, m: Mapping[str, Any], dof: _Dof) -> PaperTC2:
        """Parse a ``kind: paper_tc2`` spec."""
        path = dof.path
        amp_key = f"amplitude{dof.suffix}"
        self.check_units(m, path, ["amplitude"], dof)
        keys = ["kind", amp_key, "frequency_hz"]
        self.check_keys(m, path, keys, keys)
        amp = self.amplitude(
            m[amp_key],
            _join(path, amp_key),
            dof,
            dof.limit * 4.0 / math.pi,
            f"the peak {amp_key} * pi/4 must stay within {dof.limit_what},"
            f" +-{dof.limit:g} {dof.unit}",
        )
        band_lo, band_hi = PLATFORM_BAND_HZ
        freq = self.frequency(
            m["frequency_hz"],
            _join(path, "frequency_hz"),
            _PAPER_TC2_MAX_FREQUENCY_HZ,
            f"its 5th harmonic must stay within the motion platform's band,"
            f" {band_lo:g}-{band_hi:g} Hz",
        )
        return PaperTC2(dof.to_si(amp), freq)

    def multisine(self, m: Mapping[str, Any], dof: _Dof) -> Multisine:
        """Parse a ``kind: multisine`` spec."""
        path = dof.path
        self.check_keys(m, path, ["kind", "components"], ["kind", "components"])
        comps_path = _join(path, "components")
        raw = m["components"]
        if not isinstance(raw, list):
            self.fail(comps_path, f"expected a list of components, got {_kind_of(raw)}")
        if not 1 <= len(raw) <= _MULTISINE_MAX_COMPONENTS:
            self.fail(
                comps_path,
                f"has {len(raw)} components; allowed: 1 to {_MULTISINE_MAX_COMPONENTS}",
            )
        amp_key = f"amplitude{dof.suffix}"
        comps: list[tuple[float, float, float]] = []
        for i, item in enumerate(raw):
            cpath = f"{comps_path}[{i}]"
            c = self.mapping(item, cpath)
            self.check_units(c, cpath, ["amplitude"], dof)
            self.check_keys(
                c, cpath, [amp_key, "frequency_hz", "phase_deg"], [amp_key, "frequency_hz"]
            )
            amp = self.amplitude(c[amp_key], _join(cpath, amp_key), dof, dof.limit, dof.limit_what)
            freq = self.frequency(c["frequency_hz"], _join(cpath, "frequency_hz"))
            phase = self.phase(c.get("phase_deg", 0.0), _join(cpath, "phase_deg"))
            comps.append((dof.to_si(amp), freq, phase))
        return Multisine(tuple(comps))

    def iso8608(self, m: Mapping[str, Any], dof: _Dof) -> Iso8608Roll | Iso8608Heave:
        """Parse a ``kind: iso8608`` spec."""
        path = dof.path
        if dof.iso_role is None:
            self.fail(
                _join(path, "kind"),
                "'iso8608' is only valid for platform.roll, platform.heave and target.roll",
            )
        required = ["kind", "road_class", "speed_mps"]
        if dof.iso_role == "roll":
            required.append("track_m")
        self.check_keys(m, path, ["kind", "road_class", "speed_mps", "track_m", "seed"], required)
        road_class = self.string(
            m["road_class"], _join(path, "road_class"), choices=tuple(ISO8608_GD_N0_M3)
        )
        speed = self.number(
            m["speed_mps"],
            _join(path, "speed_mps"),
            lo=_ISO_SPEED_RANGE_MPS[0],
            hi=_ISO_SPEED_RANGE_MPS[1],
            unit="m/s",
            why="sprayer field speeds",
        )
        track = 1.0
        if "track_m" in m:
            track = self.number(
                m["track_m"],
                _join(path, "track_m"),
                lo=_ISO_TRACK_RANGE_M[0],
                hi=_ISO_TRACK_RANGE_M[1],
                unit="m",
                why="wheel track, or height sensor spacing for a target",
            )
        seed = self.integer(
            m.get("seed", dof.default_seed), _join(path, "seed"), lo=0, hi=_SEED_MAX
        )
        if dof.iso_role == "roll":
            return Iso8608Roll(road_class, speed, track, seed)
        return Iso8608Heave(road_class, speed, seed)

    def csv(self, m: Mapping[str, Any], dof: _Dof) -> Csv:
        """Parse a ``kind: csv`` spec and read the file."""
        path = _join(dof.path, "path")
        self.check_keys(m, dof.path, ["kind", "path"], ["kind", "path"])
        raw_path = self.string(m["path"], path)
        if not raw_path.strip():
            self.fail(path, "is empty; allowed: a CSV file path relative to the scenario file")
        csv_path = Path(raw_path)
        if not csv_path.is_absolute():
            csv_path = self.base_dir / csv_path
        try:
            return Csv(csv_path)
        except ScenarioError as exc:
            self.fail(path, str(exc))

    # ---- sections

    def platform(self, section: Mapping[str, Any], seed: int) -> PlatformMotion:
        """Parse the ``platform`` section."""
        self.check_keys(section, "platform", DOF_NAMES)
        profiles: dict[str, Profile] = {}
        for name, spec in section.items():
            iso_role: Literal["roll", "heave"] | None = (
                "roll" if name == "roll" else "heave" if name == "heave" else None
            )
            dof = _Dof(
                path=f"platform.{name}",
                rotational=name in ROTATION_DOFS,
                iso_role=iso_role,
                default_seed=seed,
                limit_what="the motion platform's range",
            )
            profiles[name] = self.profile(spec, dof)
        return PlatformMotion(**profiles)

    def target(self, section: Mapping[str, Any], seed: int) -> Profile:
        """Parse the ``target`` section."""
        self.check_keys(section, "target", ["roll"])
        if "roll" not in section:
            return ZeroProfile()
        dof = _Dof(
            path="target.roll",
            rotational=True,
            iso_role="roll",
            default_seed=seed,
            limit_what=_TARGET_LIMIT_WHAT,
        )
        return self.profile(section["roll"], dof)

    def plant(self, section: Mapping[str, Any]) -> Mapping[str, float]:
        """Parse the ``plant`` section."""
        self.check_keys(section, "plant", PLANT_SCALE_NAMES)
        scales = {name: 1.0 for name in PLANT_SCALE_NAMES}
        lo, hi = PLANT_SCALE_RANGE
        for name, value in section.items():
            scales[name] = self.number(
                value, f"plant.{name}", lo=lo, hi=hi, why="true plant / controller nominal"
            )
        return MappingProxyType(scales)

    def sensors(self, section: Mapping[str, Any], duration_s: float) -> SensorConfig:
        """Parse the ``sensors`` section."""
        allowed = [f.name for f in fields(SensorConfig)]
        self.check_keys(section, "sensors", allowed)
        values: dict[str, Any] = {}
        for name, (hi, unit) in _SENSOR_RANGES.items():
            if name in section:
                quantization = "quantization" in name
                values[name] = self.number(
                    section[name],
                    f"sensors.{name}",
                    lo=0.0,
                    lo_open=quantization,
                    hi=hi,
                    unit=unit,
                    why="a step far below the noise, e.g. 1e-9, makes it negligible"
                    if quantization
                    else "",
                )
        raw = section.get("dropouts", [])
        if raw is None:
            raw = []
        if not isinstance(raw, list):
            self.fail("sensors.dropouts", f"expected a list of dropouts, got {_kind_of(raw)}")
        if len(raw) > _MAX_DROPOUTS:
            self.fail(
                "sensors.dropouts", f"has {len(raw)} entries; allowed: at most {_MAX_DROPOUTS}"
            )
        dropouts: list[Dropout] = []
        for i, item in enumerate(raw):
            dpath = f"sensors.dropouts[{i}]"
            d = self.mapping(item, dpath)
            keys = ["sensor", "start_s", "duration_s"]
            self.check_keys(d, dpath, keys, keys)
            sensor: Literal["left", "right"] = (
                "left"
                if self.string(d["sensor"], _join(dpath, "sensor"), choices=_SENSOR_NAMES) == "left"
                else "right"
            )
            start = self.number(
                d["start_s"],
                _join(dpath, "start_s"),
                lo=0.0,
                hi=duration_s,
                hi_open=True,
                unit="s",
                why="within the run",
            )
            length = self.number(
                d["duration_s"],
                _join(dpath, "duration_s"),
                lo=0.0,
                lo_open=True,
                hi=duration_s - start,
                unit="s",
                why="the dropout must end within the run",
            )
            dropouts.append(Dropout(sensor, start, length))
        values["dropouts"] = tuple(dropouts)
        return SensorConfig(**values)

    def faults(self, raw: object, duration_s: float, control_period_s: float) -> tuple[Fault, ...]:
        """Parse the ``faults`` list (docs/SCENARIOS.md)."""
        if raw is None:
            return ()
        if not isinstance(raw, list):
            self.fail("faults", f"expected a list of faults, got {_kind_of(raw)}")
        if len(raw) > _MAX_FAULTS:
            self.fail("faults", f"has {len(raw)} entries; allowed: at most {_MAX_FAULTS}")
        common = ["kind", "sensor", "start_s", "duration_s"]
        extra = {
            "dropout": [], "no_reading": [], "stop_state": [],
            "stuck": ["value_m"], "spike": ["amplitude_m", "period_s", "width_s"],
        }
        required = {"spike": ["amplitude_m", "period_s"]}
        out: list[Fault] = []
        for i, item in enumerate(raw):
            fpath = f"faults[{i}]"
            f = self.mapping(item, fpath)
            if "kind" not in f:
                self.fail(_join(fpath, "kind"),
                          f"is required; allowed: one of {', '.join(FAULT_KINDS)}")
            kind = self.string(f["kind"], _join(fpath, "kind"), choices=FAULT_KINDS)
            self.check_keys(f, fpath, common + extra[kind], common + required.get(kind, []))
            targets = ("state",) if kind == "stop_state" else _SENSOR_NAMES
            sensor = self.string(f["sensor"], _join(fpath, "sensor"), choices=targets)
            start = self.number(
                f["start_s"], _join(fpath, "start_s"), lo=0.0, hi=duration_s, hi_open=True,
                unit="s", why="within the run",
            )
            length = self.number(
                f["duration_s"], _join(fpath, "duration_s"), lo=0.0, lo_open=True,
                hi=duration_s - start, unit="s", why="the fault must end within the run",
            )
            value: float | None = None
            amplitude = period = width = 0.0
            if kind == "stuck" and f.get("value_m") is not None:
                value = self.number(
                    f["value_m"], _join(fpath, "value_m"), lo=-_STUCK_VALUE_LIMIT_M,
                    hi=_STUCK_VALUE_LIMIT_M, unit="m",
                    why="any reading a faulty sensor could send; omit it to freeze the last one",
                )
            if kind == "spike":
                amplitude = self.number(
                    f["amplitude_m"], _join(fpath, "amplitude_m"), lo=-_SPIKE_AMPLITUDE_LIMIT_M,
                    hi=_SPIKE_AMPLITUDE_LIMIT_M, unit="m", why="signed, added to the reading",
                )
                if amplitude == 0.0:
                    self.fail(_join(fpath, "amplitude_m"),
                              "0 is not a spike; allowed: a non-zero number from -10 to 10 m")
                period = self.number(
                    f["period_s"], _join(fpath, "period_s"), lo=control_period_s,
                    hi=duration_s, unit="s", why="from the control period to the run's length",
                )
                width = self.number(
                    f.get("width_s", 0.0), _join(fpath, "width_s"), lo=0.0, hi=period,
                    hi_open=True, unit="s", why="shorter than period_s; 0 = one control period",
                )
            out.append(Fault(kind, sensor, start, length, value, amplitude, period, width))
        return tuple(out)

    def metrics(
        self,
        section: Mapping[str, Any] | None,
        duration_s: float,
        inputs: Sequence[Profile],
    ) -> MetricsWindow:
        """Parse the ``metrics`` section and fill in the default window."""
        slowest = _slowest_period_s(inputs)
        if not section:
            window = _default_metrics_window(duration_s, slowest)
            self.resolve_metrics(window, duration_s, "metrics")
            return window
        self.check_keys(section, "metrics", ["window_s", "last_cycles", "period_s"])
        if "window_s" in section:
            for other in ("last_cycles", "period_s"):
                if other in section:
                    self.fail(
                        f"metrics.{other}",
                        "cannot be combined with metrics.window_s; set window_s, or last_cycles"
                        " with period_s",
                    )
            win = self.number(
                section["window_s"],
                "metrics.window_s",
                lo=0.0,
                lo_open=True,
                hi=duration_s,
                unit="s",
                why="at most duration_s",
            )
            window = MetricsWindow(window_s=win)
            self.resolve_metrics(window, duration_s, "metrics.window_s")
            return window
        cycles = DEFAULT_METRICS_CYCLES
        if "last_cycles" in section:
            cycles = self.integer(section["last_cycles"], "metrics.last_cycles", lo=1, hi=10000)
        if "period_s" in section:
            period = self.number(
                section["period_s"],
                "metrics.period_s",
                lo=0.0,
                lo_open=True,
                hi=MAX_DURATION_S,
                unit="s",
            )
        elif slowest is not None:
            period = slowest
        elif "last_cycles" in section:
            self.fail(
                "metrics.period_s",
                "is required with last_cycles when no input is periodic (sine, paper_tc2,"
                " multisine)",
            )
        else:
            window = _default_metrics_window(duration_s, None)
            self.resolve_metrics(window, duration_s, "metrics")
            return window
        window = MetricsWindow(last_cycles=cycles, period_s=period)
        self.resolve_metrics(
            window, duration_s, "metrics.period_s" if "period_s" in section else "metrics"
        )
        return window

    def resolve_metrics(self, window: MetricsWindow, duration_s: float, path: str) -> None:
        """Check that the window fits in the run."""
        try:
            window.resolve(duration_s)
        except ScenarioError as exc:
            message = str(exc).removeprefix("metrics: ")
            self.fail(path, message)

    # ---- top level

    def scenario(self, data: object, default_name: str) -> Scenario:
        """Parse a whole scenario mapping."""
        m = self.mapping(data, "")
        self.check_keys(
            m,
            "",
            [
                "name",
                "description",
                "duration_s",
                "control_period_s",
                "seed",
                "platform",
                "target",
                "plant",
                "sensors",
                "metrics",
                "faults",
            ],
            ["duration_s"],
        )
        name = self.string(m.get("name", default_name), "name")
        if not name.strip() or "\n" in name or len(name) > 200:
            self.fail("name", f"{name!r} is not allowed; allowed: a non-empty one-line string")
        description = self.string(m.get("description", ""), "description")
        duration = self.number(
            m["duration_s"], "duration_s", lo=0.0, lo_open=True, hi=MAX_DURATION_S, unit="s"
        )
        period = self.number(
            m.get("control_period_s", DEFAULT_CONTROL_PERIOD_S),
            "control_period_s",
            lo=CONTROL_PERIOD_RANGE_S[0],
            hi=CONTROL_PERIOD_RANGE_S[1],
            unit="s",
        )
        if period > duration:
            self.fail(
                "control_period_s",
                f"{period:g} s is longer than duration_s {duration:g} s; allowed: <= duration_s",
            )
        seed = self.integer(m.get("seed", 0), "seed", lo=0, hi=_SEED_MAX)
        platform = self.platform(self.optional_section(m, "platform"), seed)
        target_roll = self.target(self.optional_section(m, "target"), seed)
        plant = self.plant(self.optional_section(m, "plant"))
        sensors = self.sensors(self.optional_section(m, "sensors"), duration)
        metrics_raw = m.get("metrics")
        metrics_section = None if metrics_raw is None else self.mapping(metrics_raw, "metrics")
        metrics = self.metrics(
            metrics_section, duration, [*platform.profiles().values(), target_roll]
        )
        scenario = Scenario(
            name=name,
            duration_s=duration,
            control_period_s=period,
            seed=seed,
            platform=platform,
            target_roll=target_roll,
            plant_scales=plant,
            sensors=sensors,
            metrics=metrics,
            description=description,
            faults=self.faults(m.get("faults"), duration, period),
        )
        n = math.ceil(duration / LIMIT_CHECK_STEP_S) + 1
        grid = np.linspace(0.0, duration, n)
        try:
            scenario.check_limits(grid)
        except ScenarioError as exc:
            raise ScenarioError(f"{self.source}: {exc}") from None
        return scenario


def _default_metrics_window(duration_s: float, slowest_period_s: float | None) -> MetricsWindow:
    """The metrics window used when the scenario sets none.

    The last 2 cycles of the slowest periodic input (the paper's indices use the
    last two cycles); when fewer than 2 but at least 1 whole cycle fits in the
    run, the last whole cycle; when not even one fits, the whole run.  With no
    periodic input: the last ``min(10 s, duration_s)``.

    Args:
        duration_s: Duration of the run, s.
        slowest_period_s: Period of the slowest periodic input, s, if any.

    Returns:
        The window.
    """
    if slowest_period_s is None:
        return MetricsWindow(window_s=min(DEFAULT_METRICS_WINDOW_S, duration_s))
    fitting = math.floor(duration_s / slowest_period_s * (1.0 + _REL_TOL))
    if fitting < 1:
        return MetricsWindow(window_s=duration_s)
    return MetricsWindow(
        last_cycles=min(DEFAULT_METRICS_CYCLES, fitting), period_s=slowest_period_s
    )


def _slowest_period_s(profiles: Sequence[Profile]) -> float | None:
    """Period (s) of the slowest periodic input (sine, paper_tc2, multisine), if any."""
    freqs: list[float] = []
    for profile in profiles:
        if isinstance(profile, (Sine, PaperTC2, Multisine)):
            lo, _ = profile.frequency_band_hz
            if lo > 0.0:
                freqs.append(lo)
    if not freqs:
        return None
    return 1.0 / min(freqs)


def _apply_overrides(data: object, overrides: Mapping[str, Any] | None, source: str) -> object:
    """Return ``data`` with ``overrides`` applied (a copy; ``data`` is not modified).

    A key replaces the top-level key of that name; a dotted key such as
    ``"plant.leakage_scale"`` replaces a nested value, creating mappings on the way.
    """
    if not overrides:
        return data
    if not isinstance(overrides, Mapping):
        raise ScenarioError(f"{source}: overrides: expected a mapping, got {_kind_of(overrides)}")
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: top level: expected a mapping, got {_kind_of(data)}")
    result: dict[str, Any] = dict(data)
    for key, value in overrides.items():
        if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
            raise ScenarioError(
                f"{source}: overrides: key {key!r} is not allowed; allowed: a top-level key or a"
                " dotted key path such as 'plant.leakage_scale'"
            )
        parts = key.split(".")
        node = result
        for depth, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = {}
            elif not isinstance(child, Mapping):
                raise ScenarioError(
                    f"{source}: overrides: {key}: {'.'.join(parts[: depth + 1])} is not a mapping"
                )
            copied = dict(child)
            node[part] = copied
            node = copied
        node[parts[-1]] = value
    return result


def parse_scenario(
    data: Mapping[str, Any],
    *,
    base_dir: Path,
    name: str,
    overrides: Mapping[str, Any] | None = None,
) -> Scenario:
    """Validate an already-loaded scenario mapping.

    Args:
        data: The scenario mapping (as from YAML).
        base_dir: Directory that relative CSV paths are resolved against.
        name: Scenario name used when ``data`` has no ``name``; also the label
            of error messages.
        overrides: Values that replace top-level keys (or dotted key paths) of
            ``data`` before validation, e.g. ``{"duration_s": 20, "seed": 3}``.

    Returns:
        The validated scenario.

    Raises:
        ScenarioError: Anything invalid (one error, naming the key path).
    """
    source = f"scenario {name!r}"
    merged = _apply_overrides(data, overrides, source)
    return _Parser(source, Path(base_dir)).scenario(merged, name)


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario YAML file.

    Args:
        path: The YAML file.  Relative CSV paths inside it are resolved against
            its directory; its stem is the default scenario name.
        overrides: Values that replace top-level keys (or dotted key paths) of
            the file before validation, e.g. ``{"duration_s": 20, "seed": 3}``.

    Returns:
        The validated scenario.

    Raises:
        ScenarioError: The file is unreadable, is not valid YAML (the message
            names the line), or is not a valid scenario (the message names the
            key path).
    """
    file_path = Path(path)
    source = str(file_path)
    data = _load_yaml(file_path)
    merged = _apply_overrides(data, overrides, source)
    return _Parser(source, file_path.absolute().parent).scenario(merged, file_path.stem)
