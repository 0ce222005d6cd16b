"""Scenario files: the schema of a scenario, and loading one into a :class:`Scenario`.

A scenario is a YAML file (``docs/SCENARIOS.md``) that sets the motion of the 6-DOF motion
platform under the sprayer, the roll of the target surface the boom must stay parallel to, the
offsets of the true plant from the controller's nominal parameters, the sensor imperfections,
the injected faults, and the window over which performance indices are computed.

The file format is declared as data, :data:`SCENARIO_SCHEMA`, in the validation language of
the node parameters (:mod:`boom_ros_toolkit.schema`): the same checks and the same messages.
:func:`load_scenario` reads a file, :func:`parse_scenario` takes an already-loaded mapping;
both check it against the schema, turn the checked values into the dataclasses of
:mod:`boom_plant_sim.scenario_model` (re-exported here), and check the result against the
rig's limits.  Every problem is one :class:`~boom_plant_sim.errors.ScenarioError` whose
message names the file, the full key path (e.g. ``platform.roll.frequency_hz``), the bad
value and what is allowed.

Units: SI everywhere in code (rad, m, s, Pa).  Degrees appear only in YAML keys that end in
``_deg``; the schema converts them to radians.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import fields, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final, Literal, NoReturn

import numpy as np
import yaml

from boom_plant_sim.errors import ScenarioError
from boom_plant_sim.height_sensors import HEIGHT_SENSOR_KINDS, HEIGHT_TARGETS
from boom_plant_sim.profiles import (
    ISO8608_GD_N0_M3,
    Csv,
    Iso8608Heave,
    Iso8608Roll,
    Multisine,
    PaperTC2,
    Profile,
    Sine,
    ZeroProfile,
    read_limited,
)
from boom_plant_sim.rig_presets import (
    PRESET_SENSORS,
    PRESETS,
    RIG_PARAMETER_NAMES,
    Distribution,
    check_rig,
)
from boom_plant_sim.scenario_model import (
    CONTROL_PERIOD_RANGE_S,
    DEFAULT_CONTROL_PERIOD_S,
    DEFAULT_METRICS_CYCLES,
    DEFAULT_METRICS_WINDOW_S,
    DOF_NAMES,
    FAULT_KINDS,
    HEIGHT_SENSORS,
    LIMIT_CHECK_STEP_S,
    LIMIT_REL_TOL,
    MAX_DURATION_S,
    PLANT_SCALE_NAMES,
    PLANT_SCALE_RANGE,
    PLATFORM_BAND_HZ,
    PLATFORM_LIMIT_WHAT,
    PLATFORM_MAX_ROTATION_DEG,
    PLATFORM_MAX_ROTATION_RAD,
    PLATFORM_MAX_TRANSLATION_M,
    ROTATION_DOFS,
    TARGET_LIMIT_WHAT,
    TRANSLATION_DOFS,
    Dropout,
    Fault,
    MetricsWindow,
    PlatformMotion,
    Scenario,
    SensorConfig,
    check_profile_limits,
)
from boom_ros_toolkit.schema import (
    Check,
    DocumentError,
    Key,
    ListOf,
    OneOf,
    Record,
    Ref,
    Value,
)

__all__ = [
    "CONTROL_PERIOD_RANGE_S",
    "DEFAULT_CONTROL_PERIOD_S",
    "DEFAULT_METRICS_CYCLES",
    "DEFAULT_METRICS_WINDOW_S",
    "DOF_NAMES",
    "FAULT_KINDS",
    "HEIGHT_SENSORS",
    "LIMIT_CHECK_STEP_S",
    "LIMIT_REL_TOL",
    "MAX_DURATION_S",
    "MAX_SCENARIO_BYTES",
    "MAX_YAML_DEPTH",
    "PLANT_SCALE_NAMES",
    "PLANT_SCALE_RANGE",
    "PLATFORM_BAND_HZ",
    "PLATFORM_LIMIT_WHAT",
    "PLATFORM_MAX_ROTATION_DEG",
    "PLATFORM_MAX_ROTATION_RAD",
    "PLATFORM_MAX_TRANSLATION_M",
    "ROTATION_DOFS",
    "SCENARIO_SCHEMA",
    "TARGET_LIMIT_WHAT",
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

# --------------------------------------------------------------------------- limits of the format

_PAPER_TC2_MAX_FREQUENCY_HZ: Final = PLATFORM_BAND_HZ[1] / 5.0
_MULTISINE_MAX_COMPONENTS: Final = 100
_MAX_DROPOUTS: Final = 1000
_MAX_FAULTS: Final = 1000
_STUCK_VALUE_LIMIT_M: Final = 100.0
_SPIKE_AMPLITUDE_LIMIT_M: Final = 10.0
_ISO_SPEED_RANGE_MPS: Final = (0.5, 15.0)
_ISO_TRACK_RANGE_M: Final = (0.5, 30.0)
_UNIT_SUFFIXES: Final = ("_deg", "_m", "_rad", "_mm", "_cm", "_mrad")
_SEED_MAX: Final = 2**63 - 1
_MAX_NAME_LENGTH: Final = 200

MAX_SCENARIO_BYTES: Final = 1 << 20
"""Largest scenario file read, bytes (1 MiB).

The largest valid scenario (1000 faults, 1000 dropouts, six 100-component multisines) is
about 200 kB of YAML; the cap leaves room for comments and keeps the pure-Python parse short.
"""

MAX_YAML_DEPTH: Final = 32
"""Deepest nesting of mappings and sequences in a scenario file.

A valid scenario nests 5 deep (``platform.roll.components[i]``); 32 leaves room for mistakes
that the schema then names, and stays far below the depth at which PyYAML's recursive
composer reaches Python's recursion limit. It is checked on the parser's events, which do not
recurse, before any node is built.
"""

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

_QUANTIZATION_WHY: Final = "a step far below the noise, e.g. 1e-9, makes it negligible"
_SENSOR_DEFAULTS: Final = MappingProxyType({f.name: f.default for f in fields(SensorConfig)})


# --------------------------------------------------------------------------- the schema

_BAND_LO_HZ, _BAND_HI_HZ = PLATFORM_BAND_HZ
_FREQUENCY: Final = Value(
    float, "Hz", min=_BAND_LO_HZ, max=_BAND_HI_HZ, why="the motion platform's band"
)
_PHASE: Final = Value(float, "deg", min=-360.0, max=360.0, convert=math.radians)
_SEED: Final = Value(int, min=0, max=_SEED_MAX)


def _peak_within(amp_key: str, off_key: str, limit: float, unit: str, what: str) -> Check:
    """A sine's amplitude plus |offset| within the limit (user units)."""

    def test(values: Mapping[str, Any]) -> str | None:
        amp, off = values[amp_key], abs(values[off_key])
        if amp + off <= limit * (1.0 + LIMIT_REL_TOL):
            return None
        return (
            f"<= {limit:g} - |{off_key}| = {limit - off:g} [{unit}] ({amp_key} + |{off_key}|"
            f" = {amp + off:g} {unit} exceeds {what})"
        )

    return Check(test, key=amp_key)


def _profile_schema(
    path: str, rotational: bool, iso_role: Literal["roll", "heave"] | None, what: str
) -> OneOf:
    """The profile spec of the DOF at ``path`` (``docs/SCENARIOS.md``, profiles).

    The checked values carry the field names of the profile classes, in SI units
    (``amplitude``, ``frequency_hz``, ``phase_rad``, ``offset``, ...).

    Args:
        path: Key path of the spec, e.g. ``platform.roll``.
        rotational: A rotation (``_deg`` keys, converted to rad), else a translation (``_m``).
        iso_role: ``"roll"`` or ``"heave"`` where ``kind: iso8608`` is valid, else None.
        what: Whose limit applies, for messages.
    """
    suffix, unit = ("_deg", "deg") if rotational else ("_m", "m")
    limit = PLATFORM_MAX_ROTATION_DEG if rotational else PLATFORM_MAX_TRANSLATION_M
    to_si = math.radians if rotational else None
    amp_key, off_key = f"amplitude{suffix}", f"offset{suffix}"
    nature = "a rotation, in degrees" if rotational else "a translation, in metres"

    def unit_hints(*bases: str) -> dict[str, str]:
        """A message for each unit-bearing key written without its suffix or with another."""
        hints = {}
        for base in bases:
            use = f"use {base}{suffix} ({path} is {nature})"
            hints[base] = f"a unit suffix is required: {use}"
            hints.update({base + other: f"wrong unit suffix: {use}"
                          for other in _UNIT_SUFFIXES if other != suffix})
        return hints

    amplitude = Key(amp_key, Value(float, unit, min=0.0, max=limit, why=what, convert=to_si),
                    required=True, store_as="amplitude")
    frequency = Key("frequency_hz", _FREQUENCY, required=True)
    phase = Key("phase_deg", _PHASE, default=0.0, store_as="phase_rad")
    offset = Key(off_key, Value(float, unit, min=-limit, max=limit, why=what, convert=to_si),
                 default=0.0, store_as="offset")
    tc2_amplitude = Value(
        float, unit, min=0.0, max=limit * 4.0 / math.pi, convert=to_si,
        why=f"the peak {amp_key} * pi/4 must stay within {what}, +-{limit:g} {unit}",
    )
    tc2_frequency = Value(
        float, "Hz", min=_BAND_LO_HZ, max=_PAPER_TC2_MAX_FREQUENCY_HZ,
        why=f"its 5th harmonic must stay within the motion platform's band,"
        f" {_BAND_LO_HZ:g}-{_BAND_HI_HZ:g} Hz",
    )
    component = Record((amplitude, frequency, phase), hints=unit_hints("amplitude"))
    track = Value(float, "m", *_ISO_TRACK_RANGE_M,
                  why="wheel track, or height sensor spacing for a target")
    variants = {
        "zero": Record(()),
        "sine": Record(
            (amplitude, frequency, phase, offset,
             _peak_within(amp_key, off_key, limit, unit, what)),
            hints=unit_hints("amplitude", "offset"),
        ),
        "paper_tc2": Record(
            (Key(amp_key, tc2_amplitude, required=True, store_as="amplitude"),
             Key("frequency_hz", tc2_frequency, required=True)),
            hints=unit_hints("amplitude"),
        ),
        "multisine": Record((
            Key("components", ListOf(component, min_length=1, max_length=_MULTISINE_MAX_COMPONENTS,
                                     noun="components"), required=True),
        )),
        "iso8608": Record((
            Key("road_class", Value(str, choices=tuple(ISO8608_GD_N0_M3)), required=True),
            Key("speed_mps", Value(float, "m/s", *_ISO_SPEED_RANGE_MPS, why="sprayer field speeds"),
                required=True),
            # a heave accepts track_m and does not use it
            Key("track_m", track, required=iso_role == "roll",
                default=None if iso_role == "roll" else 1.0),
            Key("seed", _SEED, default=Ref("seed")),
        )),
        "csv": Record((
            Key("path", Value(Path, why="a CSV file; a relative path is relative to the scenario"
                              " file"), required=True),
        )),
    }
    why = "{kind: zero} is a still DOF"
    if iso_role is None:
        del variants["iso8608"]
        why += "; iso8608 is only valid for platform.roll, platform.heave and target.roll"
    return OneOf(variants, why=why)


def _iso_role(dof: str) -> Literal["roll", "heave"] | None:
    """What an ISO 8608 road gives a platform DOF: its roll, its heave, or nothing."""
    return "roll" if dof == "roll" else "heave" if dof == "heave" else None


def _within_run(what: str) -> tuple[Key, Key]:
    """``start_s`` and ``duration_s`` of an interval that lies within the run."""
    return (
        Key("start_s", Value(float, "s", min=0.0, max=Ref("duration_s"), exclusive_max=True,
                             why="within the run"), required=True),
        Key("duration_s", Value(float, "s", min=0.0, exclusive_min=True,
                                max=Ref("duration_s", minus="start_s"),
                                why=f"the {what} must end within the run"), required=True),
    )


_SPIKE_KEYS: Final = (
    Key("amplitude_m", Value(float, "m", min=-_SPIKE_AMPLITUDE_LIMIT_M,
                             max=_SPIKE_AMPLITUDE_LIMIT_M, nonzero=True,
                             why="signed, added to the reading"), required=True),
    Key("period_s", Value(float, "s", min=Ref("control_period_s"), max=Ref("duration_s"),
                          why="from the control period to the run's length"), required=True),
    Key("width_s", Value(float, "s", min=0.0, max=Ref("period_s", sibling=True),
                         exclusive_max=True, why="shorter than period_s; 0 = one control period"),
        default=0.0),
)
_STUCK_KEYS: Final = (
    Key("value_m", Value(float, "m", min=-_STUCK_VALUE_LIMIT_M, max=_STUCK_VALUE_LIMIT_M,
                         why="any reading a faulty sensor could send; omit it to freeze the last"
                         " one"), nullable=True),
)
_FAULT_EXTRA_KEYS: Final[Mapping[str, tuple[Key, ...]]] = MappingProxyType(
    {"dropout": (), "no_reading": (), "stuck": _STUCK_KEYS, "spike": _SPIKE_KEYS, "stop_state": ()}
)
_FAULT: Final = OneOf({
    kind: Record((
        Key("sensor", Value(str, choices=("state",) if kind == "stop_state" else HEIGHT_SENSORS),
            required=True),
        *_within_run("fault"),
        *_FAULT_EXTRA_KEYS[kind],
    ))
    for kind in FAULT_KINDS
})

_DROPOUT: Final = Record((
    Key("sensor", Value(str, choices=HEIGHT_SENSORS), required=True),
    *_within_run("dropout"),
))
_SENSORS: Final = Record((
    *(
        Key(name, Value(float, unit, min=0.0, max=hi, exclusive_min="quantization" in name,
                        why=_QUANTIZATION_WHY if "quantization" in name else ""),
            default=None if name == "height_noise_std_m" else _SENSOR_DEFAULTS[name],
            nullable=name == "height_noise_std_m")
        for name, (hi, unit) in _SENSOR_RANGES.items()
    ),
    Key("dropouts", ListOf(_DROPOUT, max_length=_MAX_DROPOUTS, noun="dropouts"), default=[],
        nullable=True),
    # the sensor kind and the target (default: the paper's laser on soil); None takes the
    # kind's figures
    Key("height_sensor", Value(str, choices=tuple(HEIGHT_SENSOR_KINDS)), nullable=True),
    Key("height_target", Value(str, choices=HEIGHT_TARGETS), nullable=True),
    Key("height_update_hz", Value(float, "Hz", min=0.0, max=2000.0,
                                  why="0 is every control period"), nullable=True),
    Key("height_response_s", Value(float, "s", min=0.0, max=2.0), nullable=True),
    Key("height_dropout_probability", Value(float, min=0.0, max=0.9), nullable=True),
    Key("height_footprint_m", Value(float, "m", min=0.0, max=2.0), nullable=True),
    Key("canopy_std_m", Value(float, "m", min=0.0, max=0.5), default=0.05),
    Key("canopy_correlation_m", Value(float, "m", min=0.1, max=1000.0), default=5.0),
    Key("ground_speed_m_s", Value(float, "m/s", min=0.1, max=15.0), default=3.0),
))


def _period_within_duration(values: Mapping[str, Any]) -> str | None:
    """The control period fits in the run."""
    if values["control_period_s"] <= values["duration_s"]:
        return None
    return f"<= duration_s = {values['duration_s']:g} [s] (a run holds at least one period)"


def _window_alone(values: Mapping[str, Any]) -> str | None:
    """metrics.window_s excludes last_cycles and period_s."""
    if values["window_s"] is None:
        return None
    for other in ("last_cycles", "period_s"):
        if values[other] is not None:
            return (
                f"window_s = {values['window_s']!r} cannot be combined with"
                f" {other} = {values[other]!r}; set window_s, or last_cycles with period_s"
            )
    return None


_METRICS: Final = Record((
    Key("window_s", Value(float, "s", min=0.0, exclusive_min=True, max=Ref("duration_s"),
                          why="at most duration_s")),
    Key("last_cycles", Value(int, min=1, max=10000)),
    Key("period_s", Value(float, "s", min=0.0, exclusive_min=True, max=MAX_DURATION_S)),
    Check(_window_alone),
))
_PLATFORM: Final = Record(tuple(
    Key(dof, _profile_schema(f"platform.{dof}", dof in ROTATION_DOFS, _iso_role(dof),
                             PLATFORM_LIMIT_WHAT), default={"kind": "zero"})
    for dof in DOF_NAMES
))
_TARGET: Final = Record((
    Key("roll", _profile_schema("target.roll", True, "roll", TARGET_LIMIT_WHAT),
        default={"kind": "zero"}),
))
_PLANT: Final = Record(tuple(
    Key(name, Value(float, min=PLANT_SCALE_RANGE[0], max=PLANT_SCALE_RANGE[1],
                    why="true plant / controller nominal"), default=1.0)
    for name in PLANT_SCALE_NAMES
))

_RIG_BOUNDS: Final[Mapping[str, tuple[float, float, str]]] = MappingProxyType({
    **{name: (*PLANT_SCALE_RANGE, "") for name in PLANT_SCALE_NAMES},
    "bending_frequency_hz": (0.0, 20.0, "Hz"),
    "bending_damping_ratio": (0.0, 1.0, ""),
    "valve_dead_band_v": (0.0, 5.0, "V"),
    "valve_hysteresis_v": (0.0, 5.0, "V"),
    "valve_null_bias_v": (-5.0, 5.0, "V"),
})
"""Bounds of every rig parameter's nominal value and range: a scale as in ``plant``, the rest
physical (0 Hz: a rigid boom)."""


def _rig_parameter(name: str) -> Record:
    lo, hi, unit = _RIG_BOUNDS[name]
    number = Value(float, unit, min=lo, max=hi)

    def spread(values: Mapping[str, Any]) -> str | None:
        rng = values.get("range")
        if rng is not None:
            a, b = rng
            if not a <= values["nominal"] <= b:
                return (f"a range [low, high] around the nominal value {values['nominal']:g}, "
                        f"got [{a:g}, {b:g}]")
        return None

    return Record((
        Key("nominal", number, required=True),
        Key("range", ListOf(number, min_length=2, max_length=2, noun="ends")),
        Key("sigma", Value(float, unit, min=0.0, max=hi - lo)),
        Key("source", Value(str, non_blank=True, max_length=2000), required=True),
        Check(spread, key="range"),
    ))


_RIG: Final = Record((
    Key("preset", Value(str, choices=tuple(PRESETS)), default="ideal"),
    Key("parameters", Record(tuple(Key(name, _rig_parameter(name), nullable=True)
                                   for name in RIG_PARAMETER_NAMES)),
        default={}, nullable=True),
))

SCENARIO_SCHEMA: Final = Record((
    Key("name", Value(str, non_blank=True, one_line=True, max_length=_MAX_NAME_LENGTH),
        required=True),
    Key("description", Value(str), default=""),
    Key("duration_s", Value(float, "s", min=0.0, exclusive_min=True, max=MAX_DURATION_S),
        required=True),
    Key("control_period_s", Value(float, "s", *CONTROL_PERIOD_RANGE_S),
        default=DEFAULT_CONTROL_PERIOD_S),
    Check(_period_within_duration, key="control_period_s"),
    Key("seed", _SEED, default=0),
    # optional sections: absent or null is every default
    Key("platform", _PLATFORM, default={}, nullable=True),
    Key("target", _TARGET, default={}, nullable=True),
    Key("plant", _PLANT, default={}, nullable=True),
    Key("rig", _RIG, default={}, nullable=True),
    Key("sensors", _SENSORS, default={}, nullable=True),
    Key("metrics", _METRICS, default={}, nullable=True),
    Key("faults", ListOf(_FAULT, max_length=_MAX_FAULTS, noun="faults"), default=[],
        nullable=True),
))
"""The scenario file format (``docs/SCENARIOS.md``), in the language of the node parameters.

The name is required here; :func:`load_scenario` and :func:`parse_scenario` give it the file
stem (or their ``name``) when the file has none.  The checked values are in SI units (``_deg``
keys are stored as ``*_rad`` or as the profile's SI field) and become a :class:`Scenario` in
those two functions.
"""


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


def _check_depth(text: str, path: Path) -> None:
    """Refuse nesting deeper than MAX_YAML_DEPTH, from the parser's events (no recursion).

    The scan stops at the first collection that is too deep: PyYAML's scanner slows down
    with the depth, so the rest of a deeply nested file is never parsed.
    """
    depth = 0
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                mark = event.start_mark
                raise ScenarioError(
                    f"{path} line {mark.line + 1}, column {mark.column + 1}: nesting depth"
                    f" exceeds {MAX_YAML_DEPTH}; allowed at most {MAX_YAML_DEPTH} nested"
                    " mappings and lists"
                )
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def _load_yaml(path: Path) -> Any:
    """Read a YAML file, wrapping every failure in a ScenarioError naming file and line.

    The file is read with the limits of :data:`MAX_SCENARIO_BYTES` (a regular file only) and
    :data:`MAX_YAML_DEPTH`.
    """
    try:
        raw = read_limited(path, MAX_SCENARIO_BYTES, "scenario file")
    except OSError as exc:
        raise ScenarioError(
            f"{path}: cannot read the scenario file ({exc.strerror or exc})"
        ) from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text ({exc.reason})") from exc
    try:
        _check_depth(text, path)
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


# --------------------------------------------------------------------------- from checked values


def _fail(source: str, path: str, message: str) -> NoReturn:
    """Raise a ScenarioError naming the source and the key path."""
    raise ScenarioError(f"{source}: {path}: {message}")


def _profile(spec: Mapping[str, Any], path: str, source: str) -> Profile:
    """The profile of a checked profile spec (``kind`` and the SI fields of that kind)."""
    kind = spec["kind"]
    args = {k: v for k, v in spec.items() if k != "kind"}
    if kind == "zero":
        return ZeroProfile()
    if kind == "sine":
        return Sine(**args)
    if kind == "paper_tc2":
        return PaperTC2(**args)
    if kind == "multisine":
        return Multisine(
            tuple((c["amplitude"], c["frequency_hz"], c["phase_rad"]) for c in args["components"])
        )
    if kind == "iso8608":
        if path.endswith(".heave"):  # the schema allows iso8608 on a roll or on the heave
            return Iso8608Heave(args["road_class"], args["speed_mps"], args["seed"])
        return Iso8608Roll(**args)
    try:
        return Csv(args["path"])
    except ScenarioError as exc:
        _fail(source, f"{path}.path", str(exc))


def _metrics(
    section: Mapping[str, Any], duration_s: float, inputs: Sequence[Profile], source: str
) -> MetricsWindow:
    """The metrics window of the checked ``metrics`` section, with the default rule filled in."""

    def resolved(window: MetricsWindow, path: str) -> MetricsWindow:
        try:
            window.resolve(duration_s)
        except ScenarioError as exc:
            _fail(source, path, str(exc).removeprefix("metrics: "))
        return window

    slowest = _slowest_period_s(inputs)
    window_s, cycles, period = section["window_s"], section["last_cycles"], section["period_s"]
    if window_s is not None:
        return resolved(MetricsWindow(window_s=window_s), "metrics.window_s")
    if cycles is None and period is None:
        return resolved(_default_metrics_window(duration_s, slowest), "metrics")
    if period is None:
        if slowest is None:
            _fail(
                source,
                "metrics.period_s",
                "missing; must be given with last_cycles when no input is periodic (sine,"
                " paper_tc2, multisine)",
            )
        window = MetricsWindow(last_cycles=cycles, period_s=slowest)
        return resolved(window, "metrics")
    cycles = DEFAULT_METRICS_CYCLES if cycles is None else cycles
    window = MetricsWindow(last_cycles=cycles, period_s=period)
    return resolved(window, "metrics.period_s")


def _resolved_sensors(values: Mapping[str, Any], preset: str) -> dict[str, Any]:
    """Fill every None of the sensors section.

    The kind and target default to the rig preset's (`rig_presets.PRESET_SENSORS`), else to
    the laser on soil; then the kind's figures fill the rest (the noise too, when the file
    leaves it out).
    """
    sensors = dict(values)
    sensors["dropouts"] = tuple(Dropout(**d) for d in sensors["dropouts"])
    carried = PRESET_SENSORS[preset]
    for key, fallback in (("height_sensor", "laser"), ("height_target", "soil")):
        if sensors[key] is None:
            sensors[key] = carried.get(key, fallback)
    kind = HEIGHT_SENSOR_KINDS[sensors["height_sensor"]]
    for key, figure in (("height_noise_std_m", kind.noise_std_m),
                        ("height_update_hz", kind.update_hz),
                        ("height_response_s", kind.response_s),
                        ("height_dropout_probability", kind.dropout_probability),
                        ("height_footprint_m", kind.footprint_m)):
        if sensors[key] is None:
            sensors[key] = figure
    return sensors


def _rig(values: Mapping[str, Any]) -> Mapping[str, Distribution]:
    """The preset's distributions with the file's parameters on top."""
    merged = dict(PRESETS[values["preset"]])
    for name, spec in values["parameters"].items():
        if spec is None:
            continue
        low, high = spec["range"] if spec.get("range") is not None else (None, None)
        if spec.get("sigma") is not None and low is None:  # a normal draw cut at the bounds
            low, high = _RIG_BOUNDS[name][:2]
        merged[name] = Distribution(spec["nominal"], spec["source"], low, high, spec.get("sigma"))
    return MappingProxyType(merged)


def _scenario(values: Mapping[str, Any], source: str) -> Scenario:
    """The scenario of checked values, checked against the rig's limits."""
    duration = values["duration_s"]
    platform = PlatformMotion(
        **{
            dof: _profile(spec, f"platform.{dof}", source)
            for dof, spec in values["platform"].items()
        }
    )
    target_roll = _profile(values["target"]["roll"], "target.roll", source)
    sensors = _resolved_sensors(values["sensors"], values["rig"]["preset"])
    scenario = Scenario(
        name=values["name"],
        duration_s=duration,
        control_period_s=values["control_period_s"],
        seed=values["seed"],
        platform=platform,
        target_roll=target_roll,
        plant_scales=MappingProxyType(dict(values["plant"])),
        sensors=SensorConfig(**sensors),
        metrics=_metrics(
            values["metrics"], duration, [*platform.profiles().values(), target_roll], source
        ),
        description=values["description"],
        faults=tuple(Fault(**f) for f in values["faults"]),
        rig_preset=values["rig"]["preset"],
        rig=_rig(values["rig"]),
    )
    try:
        check_rig(scenario)
    except ValueError as exc:
        raise ScenarioError(f"{source}: rig: {exc}") from None
    n = math.ceil(duration / LIMIT_CHECK_STEP_S) + 1
    t = np.linspace(0.0, duration, n)
    if scenario.rig_preset == "ideal":
        try:
            scenario.check_limits(t)
        except ScenarioError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
        return scenario
    problems = _envelope_problems(scenario, t, source)
    if scenario.rig_preset == "paper_rig" and problems:
        return replace(scenario, warnings=tuple(
            f"{p} (paper_rig: the paper's motion platform could not do this; it is simulated "
            "as asked)" for p in problems))
    return scenario


def _envelope_problems(scenario: Scenario, t: np.ndarray, source: str) -> list[str]:
    """List every profile outside the motion platform's envelope, one message each.

    A profile that is not finite is refused (ScenarioError) whatever the rig.
    """
    checks = [(f"platform.{name}", p, name in ROTATION_DOFS, PLATFORM_LIMIT_WHAT)
              for name, p in scenario.platform.profiles().items()]
    checks.append(("target.roll", scenario.target_roll, True, TARGET_LIMIT_WHAT))
    problems = []
    for label, profile, rotational, what in checks:
        try:
            check_profile_limits(profile, t, label=label, rotational=rotational, what=what)
        except ScenarioError as exc:
            if "is not finite" in str(exc):
                raise ScenarioError(f"{source}: {exc}") from None
            problems.append(f"{source}: {exc}")
    return problems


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
    fitting = math.floor(duration_s / slowest_period_s * (1.0 + LIMIT_REL_TOL))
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
    ``"plant.leakage_scale"`` replaces a nested value, creating mappings on the way.  Data
    that is not a mapping is returned as it is (the schema refuses it); null is an empty
    mapping.
    """
    if not overrides:
        return data
    if not isinstance(overrides, Mapping):
        raise ScenarioError(
            f"{source}: overrides = {overrides!r}: must be a mapping of keys or dotted key"
            " paths to values"
        )
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        return data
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


def _check(data: object, default_name: str, source: str, base_dir: Path) -> Scenario:
    """Check ``data`` against the schema and build the scenario (the name defaults to the stem).

    A top level that is neither a mapping nor empty (e.g. another kind of file read as a
    scenario) is refused without showing its content.
    """
    if data is not None and not isinstance(data, Mapping):
        raise ScenarioError(
            f"{source}: top level is a {'list' if isinstance(data, list) else 'single value'},"
            f" not shown; must be {SCENARIO_SCHEMA.allowed()}"
        )
    if isinstance(data, Mapping) and "name" not in data:
        data = {**data, "name": default_name}
    try:
        values = SCENARIO_SCHEMA.validate(data, base_dir=base_dir)
    except DocumentError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return _scenario(values, source)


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
    return _check(merged, name, source, Path(base_dir))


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
    return _check(merged, file_path.stem, source, file_path.absolute().parent)
