"""Parameter schemas for the ROS 2 nodes: one `Schema` per node, checked at start and on every set.

Pure Python (no rclpy): the nodes hand their schema to `boom_ros_toolkit.ros_params.declare_schema`,
which declares the ROS parameters from it and refuses invalid values with the messages built
here. The same schema generates the node's config file (`Schema.to_yaml`) and is documented in
docs/PARAMETERS.md.

The kind of a parameter follows from the type of its default: bool, int, float, str, or a tuple
of floats (a ROS double array). Rules:

- bool is not a number (True is refused for an int or float parameter, 1 for a bool one);
- ints are accepted for float parameters and converted to float (`Param.normalize`);
- NaN and ±Inf are refused everywhere;
- a string must be one of `choices` when they are given;
- an array is a tuple or list of finite numbers, of `length` elements when given, each within
  `min`/`max`.

Every message has the form ``"<node>.<name> = <value!r>: <what is allowed>"``, e.g.
``"arc_controller.arc.k1 = -3.0: must be a finite number > 0 [1/s]"``.

The same rules check documents: nested mappings read from a file, such as a scenario
(boom_plant_sim.scenario). A document schema is a `Record` of `Key` entries whose specs are
`Value` (a leaf, checked by the code that checks a `Param`), `Record`, `ListOf` (a list with a
bounded length) or `OneOf` (a mapping whose ``kind`` selects its record); a `Check` is a joint
rule of a record, and a `Ref` takes a bound or a default from a value checked before it. Every
problem raises one `DocumentError` in the style of the parameters, with the full key path:
``"platform.roll.frequency_hz = 50: must be a finite number in [0.01, 35] [Hz]"``.
"""

from __future__ import annotations

import difflib
import json
import math
import re
import textwrap
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeAlias

__all__ = [
    "Check",
    "CrossCheck",
    "DocumentError",
    "Key",
    "ListOf",
    "OneOf",
    "Param",
    "ParamValue",
    "Record",
    "Ref",
    "Schema",
    "Spec",
    "Value",
    "format_value",
    "greater_than",
    "topic_name_problem",
    "valid_topic_names",
]

ParamValue = bool | int | float | str | tuple[float, ...]
CrossCheck = Callable[[Mapping[str, Any]], str | None]

# ROS parameter names: tokens of [A-Za-z0-9_] separated by dots, not starting with a digit.
_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


def _is_number(value: object) -> bool:
    """True for int and float, but not bool (bool is a subclass of int)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_finite_number(value: object) -> bool:
    """A number that is not NaN or ±Inf (an int too large for a float is not finite either)."""
    if not _is_number(value):
        return False
    try:
        return math.isfinite(value)  # type: ignore[arg-type]
    except OverflowError:
        return False


def _fmt_bound(x: float) -> str:
    """A bound for a message: 10.0 → '10', 0.5 → '0.5'; an int as it is."""
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(float(x))


def _in_bounds(
    x: float, lo: float | None, hi: float | None, exclusive_min: bool, exclusive_max: bool
) -> bool:
    """True if lo <= x <= hi, either end open when its flag is set; None is no bound."""
    if lo is not None and (x <= lo if exclusive_min else x < lo):
        return False
    return hi is None or (x < hi if exclusive_max else x <= hi)


def _range_text(
    lo: float | None, hi: float | None, exclusive_min: bool, exclusive_max: bool
) -> str:
    """'in [-50, 50]', '> 0', 'in (0, 10]', 'in [0, 10)', '<= 5', '< 5' or ''."""
    if lo is not None and hi is not None:
        left = "(" if exclusive_min else "["
        right = ")" if exclusive_max else "]"
        return f"in {left}{_fmt_bound(lo)}, {_fmt_bound(hi)}{right}"
    if lo is not None:
        return f"{'>' if exclusive_min else '>='} {_fmt_bound(lo)}"
    if hi is not None:
        return f"{'<' if exclusive_max else '<='} {_fmt_bound(hi)}"
    return ""


def _number_text(kind: type, rng: str, unit: str, nonzero: bool = False) -> str:
    """'a finite number in [0, 1] [m]', 'an integer >= 1', 'a non-zero finite number ...'."""
    rng = f" {rng}" if rng else ""
    unit = f" [{unit}]" if unit else ""
    if kind is int:
        return f"{'a non-zero' if nonzero else 'an'} integer{rng}{unit}"
    return f"a {'non-zero ' if nonzero else ''}finite number{rng}{unit}"


def _choices_text(choices: tuple[str, ...]) -> str:
    return "one of " + ", ".join(repr(c) for c in choices)


def format_value(value: object) -> str:
    """The value as it appears in messages: repr, with tuples and lists shown alike."""
    if isinstance(value, list):
        value = tuple(value)
    return repr(value)


@dataclass(frozen=True)
class Param:
    """One ROS parameter: name, default, unit, and the values it may take.

    Attributes:
        name: ROS parameter name; may contain dots ("arc.k1").
        default: Default value; its type sets the parameter's kind.
        description: What the parameter is, without the unit (that goes in `unit`).
        unit: SI unit ("m", "rad", "V", "1/s"); "" for dimensionless values and strings.
        min: Inclusive lower bound for numbers (each element for arrays).
        max: Inclusive upper bound for numbers (each element for arrays).
        exclusive_min: Make `min` exclusive (e.g. gains > 0).
        choices: Allowed values of a string parameter.
        length: Required number of elements of an array parameter.
        read_only: May only be set at start (topic names, backends, modes).
    """

    name: str
    default: ParamValue
    description: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    exclusive_min: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    read_only: bool = False

    @property
    def kind(self) -> type:
        """bool, int, float, str or tuple: the type of the default (bool before int)."""
        for kind in (bool, int, float, str, tuple):
            if isinstance(self.default, kind):
                return kind
        raise TypeError(f"{self.name}: unsupported default type {type(self.default).__name__}")

    def __post_init__(self) -> None:
        if not _NAME_RE.fullmatch(self.name):
            raise ValueError(f"invalid parameter name {self.name!r}")
        d = self.default
        kind = self.kind
        if not self.description.strip():
            raise ValueError(f"{self.name}: a description is required")
        numeric = kind in (int, float, tuple)
        if (self.min is not None or self.max is not None or self.exclusive_min) and not numeric:
            raise ValueError(f"{self.name}: min/max only apply to numbers and arrays")
        if self.exclusive_min and self.min is None:
            raise ValueError(f"{self.name}: exclusive_min needs min")
        for bound in (self.min, self.max):
            if bound is not None and not (_is_number(bound) and math.isfinite(bound)):
                raise ValueError(f"{self.name}: bounds must be finite numbers, got {bound!r}")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"{self.name}: min {self.min} > max {self.max}")
        if self.choices is not None and (kind is not str or not self.choices):
            raise ValueError(f"{self.name}: choices need a str parameter and at least one choice")
        if self.length is not None and (kind is not tuple or self.length < 1):
            raise ValueError(f"{self.name}: length applies to array parameters, and is >= 1")
        if kind is tuple and not d:
            raise ValueError(f"{self.name}: an array default must not be empty (ROS cannot "
                             "infer the element type of [])")
        problem = self.check(d)
        if problem is not None:
            raise ValueError(f"default refused by its own schema: {problem}")

    # --- checking -------------------------------------------------------------------------

    def _in_bounds(self, x: float) -> bool:
        return _in_bounds(x, self.min, self.max, self.exclusive_min, False)

    def _range_text(self) -> str:
        """'in [-50, 50]', '> 0', 'in (0, 10]', '<= 5' or ''."""
        return _range_text(self.min, self.max, self.exclusive_min, False)

    def allowed(self, with_unit: bool = True) -> str:
        """What is allowed, in words: 'a finite number in [-50, 50] [m]'."""
        unit = self.unit if with_unit else ""
        rng = self._range_text()
        if self.kind is bool:
            return "true or false"
        if self.kind in (int, float):
            return _number_text(self.kind, rng, unit)
        if self.kind is str:
            return "a string" if self.choices is None else _choices_text(self.choices)
        n = f"{self.length} " if self.length is not None else ""
        each = f", each {rng}" if rng else ""
        unit = f" [{unit}]" if unit else ""
        return f"a list of {n}finite numbers{each}{unit}"

    def _ok(self, value: object) -> bool:
        if self.kind is bool:
            return isinstance(value, bool)
        if self.kind is int:
            return isinstance(value, int) and not isinstance(value, bool) and self._in_bounds(value)
        if self.kind is float:
            return _is_finite_number(value) and self._in_bounds(value)  # type: ignore[arg-type]
        if self.kind is str:
            return isinstance(value, str) and (self.choices is None or value in self.choices)
        if not isinstance(value, tuple | list):
            return False
        if self.length is not None and len(value) != self.length:
            return False
        return all(_is_finite_number(x) and self._in_bounds(x) for x in value)

    def check(self, value: object, node: str = "") -> str | None:
        """None if `value` is allowed, else one message naming the parameter, value and rule.

        Args:
            value: Proposed value.
            node: Node name to prefix the parameter name with ("<node>.<name>").
        """
        if self._ok(value):
            return None
        return f"{self.qualified(node)} = {format_value(value)}: must be {self.allowed()}"

    def qualified(self, node: str = "") -> str:
        """'<node>.<name>', or the bare name without a node."""
        return f"{node}.{self.name}" if node else self.name

    def normalize(self, value: Any) -> ParamValue:
        """The value in canonical form; call after `check` passed.

        Float parameters give a float (ints are converted), arrays a tuple of floats.
        """
        if self.kind is float:
            return float(value)
        if self.kind is tuple:
            return tuple(float(x) for x in value)
        return value  # type: ignore[no-any-return]

    def describe(self) -> str:
        """Description, unit and allowed values, for the ROS ParameterDescriptor."""
        text = self.description.rstrip(".")
        if self.unit:
            text += f" [{self.unit}]"
        text += f"; allowed: {self.allowed(with_unit=False)}."
        if self.read_only:
            text += " Read-only: set at start only."
        return text


@dataclass(frozen=True)
class Schema:
    """All parameters of one node, plus joint constraints between them.

    Attributes:
        node: ROS node name (the top key of its params file).
        params: The parameters, in declaration (and documentation) order.
        cross_checks: Joint constraints; each gets the full, normalized values and returns None
            or one message that names the parameters and their values.
    """

    node: str
    params: tuple[Param, ...]
    cross_checks: tuple[CrossCheck, ...] = ()

    def __post_init__(self) -> None:
        names = [p.name for p in self.params]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"{self.node}: duplicate parameter names {dup}")
        bad = [c(self.defaults()) for c in self.cross_checks]
        if any(bad):
            raise ValueError(f"{self.node}: defaults fail a cross-check: {[b for b in bad if b]}")

    def __getitem__(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    def names(self) -> tuple[str, ...]:
        """Parameter names in declaration order."""
        return tuple(p.name for p in self.params)

    def defaults(self) -> dict[str, Any]:
        """Name → default value."""
        return {p.name: p.default for p in self.params}

    def normalize(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """Canonical form of valid values (see `Param.normalize`); unknown names are dropped."""
        return {p.name: p.normalize(values[p.name]) for p in self.params if p.name in values}

    def _unknown(self, name: str) -> str:
        return f"{self.node}.{name}: unknown parameter; known: {', '.join(self.names())}"

    def validate(self, values: Mapping[str, Any]) -> list[str]:
        """Every problem of a full set of values, one message each; [] when all is well.

        Cross-checks run only when every single value is valid.
        """
        known = set(self.names())
        problems = [self._unknown(n) for n in values if n not in known]
        for p in self.params:
            if p.name not in values:
                problems.append(f"{p.qualified(self.node)}: missing; must be {p.allowed()}")
                continue
            problem = p.check(values[p.name], self.node)
            if problem is not None:
                problems.append(problem)
        if problems:
            return problems
        normalized = self.normalize(values)
        for cross in self.cross_checks:
            problem = cross(normalized)
            if problem is not None:
                problems.append(f"{self.node}: {problem}")
        return problems

    def validate_update(
        self, current: Mapping[str, Any], changes: Mapping[str, Any]
    ) -> str | None:
        """The first problem of applying `changes` on top of `current`, or None.

        Unknown names and changes of read-only parameters are refused, even to the same value.
        """
        known = set(self.names())
        for name, value in changes.items():
            if name not in known:
                return self._unknown(name)
            p = self[name]
            if p.read_only:
                return (
                    f"{p.qualified(self.node)} = {format_value(value)}: read-only, "
                    "may only be set at start (--ros-args --params-file)"
                )
        problems = self.validate({**current, **changes})
        return problems[0] if problems else None

    def to_yaml(self) -> str:
        """The node's params file with every default.

        Each parameter's description is a comment line above it; its unit, range and
        read-only flag follow the value.
        """
        lines = [f"{self.node}:", "  ros__parameters:"]
        for p in self.params:
            lines += textwrap.wrap(
                p.description.rstrip(".") + ".",
                width=100,
                initial_indent="    # ",
                subsequent_indent="    # ",
            )
            notes = []
            if p.unit:
                notes.append(f"[{p.unit}]")
            if p.kind is str and p.choices is not None:
                notes.append("one of " + ", ".join(p.choices))
            elif p._range_text():
                notes.append(("each " if p.kind is tuple else "") + p._range_text())
            if p.read_only:
                notes.append("read-only")
            comment = f"  # {', '.join(notes)}" if notes else ""
            lines.append(f"    {p.name}: {_yaml_scalar(p.default)}{comment}")
        return "\n".join(lines) + "\n"


def _yaml_float(x: float) -> str:
    text = repr(float(x))
    # YAML 1.1 (PyYAML) reads "1e-05" as a string: write "1.0e-05".
    if "e" in text and "." not in text.split("e")[0]:
        mant, exp = text.split("e")
        text = f"{mant}.0e{exp}"
    return text


def _yaml_scalar(value: ParamValue) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _yaml_float(value)
    if isinstance(value, str):
        return json.dumps(value)  # a double-quoted YAML string
    return "[" + ", ".join(_yaml_float(x) for x in value) + "]"


# --- reusable checks -------------------------------------------------------------------------

# ROS 2 topic name rules (design article "Topic and Service name mapping"), for absolute,
# relative and private (~) names; substitutions ({node}) are not supported here.
_TOPIC_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def topic_name_problem(name: str) -> str | None:
    """None if `name` is a valid ROS 2 topic name, else what is wrong with it."""
    if not name:
        return "must not be empty"
    body = name
    if body.startswith("~"):
        body = body[1:]
        if body and not body.startswith("/"):
            return "'~' must be followed by '/'"
        body = body[1:]
        if not body:
            return None
    elif body.startswith("/"):
        body = body[1:]
    if not body:
        return "must name a topic, not only '/'"
    for token in body.split("/"):
        if not _TOPIC_TOKEN.fullmatch(token):
            return (
                "tokens between '/' must be non-empty, of letters, digits and '_', "
                "not starting with a digit"
            )
    return None


def valid_topic_names(*names: str) -> CrossCheck:
    """Cross-check: each of the named string parameters is a valid topic name, and they differ."""

    def check(values: Mapping[str, Any]) -> str | None:
        for n in names:
            problem = topic_name_problem(values[n])
            if problem is not None:
                return f"{n} = {values[n]!r}: not a valid topic name: {problem}"
        seen: dict[str, str] = {}
        for n in names:
            if values[n] in seen:
                return f"{seen[values[n]]} and {n} are both {values[n]!r}: topics must differ"
            seen[values[n]] = n
        return None

    return check


def greater_than(larger: str, smaller: str, why: str) -> CrossCheck:
    """Cross-check: values[larger] > values[smaller]; `why` says what the constraint means."""

    def check(values: Mapping[str, Any]) -> str | None:
        if values[larger] > values[smaller]:
            return None
        return (
            f"{larger} = {values[larger]!r}, {smaller} = {values[smaller]!r}: "
            f"{larger} must be greater than {smaller} ({why})"
        )

    return check


# --- documents: nested mappings read from a file ------------------------------------------


class DocumentError(ValueError):
    """A document breaks its schema: one message naming the key path, the value and the rule."""


@dataclass(frozen=True)
class Ref:
    """A bound or a default taken from a value checked before the one it applies to.

    Attributes:
        key: A top-level key of the document ("duration_s"), or with `sibling` a key declared
            earlier in the same record ("period_s").
        sibling: Read `key` in the same record instead of at the top level.
        minus: A key declared earlier in the same record whose value is subtracted
            (``Ref("duration_s", minus="start_s")``: the time left in the run).
    """

    key: str
    sibling: bool = False
    minus: str | None = None

    def resolve(self, record: Mapping[str, Any], top: Mapping[str, Any]) -> Any:
        """The value, from the record's values so far and the document's top-level values."""
        value = (record if self.sibling else top)[self.key]
        if self.minus is not None:
            value = value - record[self.minus]
        return value

    def siblings(self) -> tuple[str, ...]:
        """The keys of the same record this reference reads."""
        own = (self.key,) if self.sibling else ()
        return own + ((self.minus,) if self.minus is not None else ())


Bound: TypeAlias = float | Ref
"""A number, or a `Ref` to a number checked before."""


@dataclass(frozen=True)
class _At:
    """Where a document value sits: its key path and the values checked so far around it."""

    path: str
    top: dict[str, Any] | None
    record: Mapping[str, Any]
    base_dir: Path | None

    @property
    def where(self) -> str:
        return self.path or "top level"

    def key(self, name: str, record: Mapping[str, Any], top: dict[str, Any]) -> _At:
        return _At(f"{self.path}.{name}" if self.path else name, top, record, self.base_dir)

    def item(self, index: int) -> _At:
        return _At(f"{self.path}[{index}]", self.top, {}, self.base_dir)


def _shown(value: object) -> str:
    """A document value in a message: its repr, with long lists and mappings summarised."""
    try:
        text = repr(value)
    except ValueError:  # an int beyond the interpreter's digit limit
        return "<an integer too large to print>"
    if len(text) <= 80:
        return text
    if isinstance(value, Mapping):
        return f"<a mapping of {len(value)} keys>"
    if isinstance(value, list | tuple):
        return f"<a list of {len(value)} entries>"
    return text


_VALUE_KINDS: tuple[type, ...] = (bool, int, float, str, Path)


@dataclass(frozen=True)
class Value:
    """A leaf of a document, checked by the rules of a `Param` and described in its words.

    Attributes:
        kind: bool, int, float, str, or Path (a non-blank string; a relative path is joined to
            the base folder given to `Record.validate`). Ints are accepted for floats.
        unit: Unit of a number, in messages ("s", "deg", "m/s").
        min: Lower bound of a number: a number or a `Ref`.
        max: Upper bound of a number: a number or a `Ref`.
        exclusive_min: Make `min` exclusive.
        exclusive_max: Make `max` exclusive.
        choices: Allowed values of a string.
        nonzero: Refuse 0 (a signed number that must have an effect).
        non_blank: A string must hold a character other than white space.
        one_line: A string must not hold a line break.
        max_length: Longest string, in characters.
        why: Reason for the rule, shown in brackets after what is allowed.
        convert: Applied to the value once its record is checked (``math.radians`` for a
            ``_deg`` key); the record's joint checks see the value before it.
    """

    kind: type
    unit: str = ""
    min: Bound | None = None
    max: Bound | None = None
    exclusive_min: bool = False
    exclusive_max: bool = False
    choices: tuple[str, ...] | None = None
    nonzero: bool = False
    non_blank: bool = False
    one_line: bool = False
    max_length: int | None = None
    why: str = ""
    convert: Callable[[Any], Any] | None = None

    def __post_init__(self) -> None:
        if self.kind not in _VALUE_KINDS:
            raise TypeError(f"unsupported value kind {self.kind!r}; allowed: bool, int, float, "
                            "str, Path")
        numeric = self.kind in (int, float)
        bounds = (self.min, self.max)
        if not numeric and (any(b is not None for b in bounds) or self.exclusive_min
                            or self.exclusive_max or self.nonzero or self.unit):
            raise ValueError("min, max, unit and nonzero only apply to numbers")
        if (self.exclusive_min and self.min is None) or (self.exclusive_max and self.max is None):
            raise ValueError("an exclusive bound needs the bound")
        for bound in bounds:
            if bound is not None and not isinstance(bound, Ref) and not _is_finite_number(bound):
                raise ValueError(f"bounds must be finite numbers or Refs, got {bound!r}")
        lo, hi = bounds
        if not isinstance(lo, Ref | None) and not isinstance(hi, Ref | None) and lo > hi:
            raise ValueError(f"min {lo} > max {hi}")
        text_rules = self.non_blank or self.one_line or self.max_length is not None
        if self.kind is not str and (self.choices is not None or text_rules):
            raise ValueError("choices, non_blank, one_line and max_length only apply to strings")
        if self.choices is not None and (not self.choices or text_rules):
            raise ValueError("choices need at least one choice and no other string rule")

    def siblings(self) -> tuple[str, ...]:
        """The keys of the same record the bounds read."""
        return tuple(k for b in (self.min, self.max) if isinstance(b, Ref) for k in b.siblings())

    def _bounds(self, at: _At) -> tuple[float | None, float | None]:
        top = at.top if at.top is not None else {}
        lo, hi = (b.resolve(at.record, top) if isinstance(b, Ref) else b
                  for b in (self.min, self.max))
        return lo, hi

    def allowed(self, at: _At) -> str:
        """What is allowed, in words, with the bounds that apply at `at`."""
        lo, hi = self._bounds(at)
        why = f" ({self.why})" if self.why else ""
        if self.kind in (int, float):
            rng = _range_text(lo, hi, self.exclusive_min, self.exclusive_max)
            return _number_text(self.kind, rng, self.unit, self.nonzero) + why
        if self.kind is bool:
            return "true or false" + why
        if self.kind is Path:
            return "a non-empty path" + why
        if self.choices is not None:
            return _choices_text(self.choices) + why
        words = ("non-empty " if self.non_blank else "") + ("one-line " if self.one_line else "")
        most = f" of at most {self.max_length} characters" if self.max_length is not None else ""
        return f"a {words}string{most}{why}"

    def _ok(self, value: object, lo: float | None, hi: float | None) -> bool:
        if self.kind is bool:
            return isinstance(value, bool)
        if self.kind in (int, float):
            if self.kind is int:
                if not isinstance(value, int) or isinstance(value, bool):
                    return False
            elif not _is_finite_number(value):
                return False
            x: float = value  # type: ignore[assignment]
            return (not self.nonzero or x != 0) and _in_bounds(
                x, lo, hi, self.exclusive_min, self.exclusive_max
            )
        if not isinstance(value, str):
            return False
        if self.kind is Path or self.non_blank:
            return bool(value.strip()) and (self.kind is Path or self._text_ok(value))
        return self._text_ok(value)

    def _text_ok(self, text: str) -> bool:
        return (
            (self.choices is None or text in self.choices)
            and not (self.one_line and "\n" in text)
            and (self.max_length is None or len(text) <= self.max_length)
        )

    def check(self, value: object, at: _At) -> Any:
        """The value in canonical form (before `convert`); raises DocumentError if refused."""
        lo, hi = self._bounds(at)
        if not self._ok(value, lo, hi):
            raise DocumentError(f"{at.where} = {_shown(value)}: must be {self.allowed(at)}")
        if self.kind is float:
            return float(value)  # type: ignore[arg-type]
        if self.kind is Path:
            path = Path(value)  # type: ignore[arg-type]
            if at.base_dir is not None and not path.is_absolute():
                path = at.base_dir / path
            return path
        return value


@dataclass(frozen=True)
class Check:
    """A joint rule of a record, run where it stands among the record's keys.

    Attributes:
        test: Gets the record's values checked so far (before `Value.convert`); returns None,
            or what is allowed. With `key`, the message reads
            ``"<path>.<key> = <value>: must be <what test returned>"``, else
            ``"<path>: <what test returned>"``.
        key: The key the message is about (an earlier key of the record), or "".
    """

    test: Callable[[Mapping[str, Any]], str | None]
    key: str = ""


@dataclass(frozen=True)
class Key:
    """One key of a record: its name, what its value must be, and what absence means.

    Attributes:
        name: The key.
        spec: What the value must be: a `Value`, `Record`, `ListOf` or `OneOf`.
        required: Absence is an error.
        default: The value when absent, checked like a given one (a `Ref` reads it from a value
            checked before); None leaves None in the result.
        nullable: A null value means absent.
        store_as: Name of the value in the checked result; default `name` (e.g. "phase_rad"
            for "phase_deg" with ``convert=math.radians``).
    """

    name: str
    spec: Spec
    required: bool = False
    default: Any = None
    nullable: bool = False
    store_as: str = ""

    def __post_init__(self) -> None:
        if not _NAME_RE.fullmatch(self.name) or "." in self.name:
            raise ValueError(f"invalid key {self.name!r}")
        if self.required and self.default is not None:
            raise ValueError(f"{self.name}: a required key has no default")


def _mapping(value: object, at: _At, allowed: str, known: tuple[str, ...]) -> Mapping[str, Any]:
    """`value` as a mapping with string keys, else DocumentError."""
    if not isinstance(value, Mapping):
        raise DocumentError(f"{at.where} = {_shown(value)}: must be {allowed}")
    for key in value:
        if not isinstance(key, str):
            raise DocumentError(
                f"{at.where}: key {_shown(key)} is not a string; known: {', '.join(known)}"
            )
    return value


@dataclass(frozen=True)
class Record:
    """A mapping with known keys, checked in declaration order.

    Unknown keys are refused first (with the closest known key, or the record's hint for that
    key); then each entry in turn: a `Key` checks its value (or reports it missing, or takes
    its default), a `Check` runs on the values so far. The result maps each key (or its
    `store_as`) to its checked value, after `Value.convert`.

    Attributes:
        entries: Keys and joint checks, in order.
        hints: Message for a known mistake, by unknown key (e.g. a unit suffix:
            ``{"amplitude": "a unit suffix is required: use amplitude_deg"}``).
    """

    entries: tuple[Key | Check, ...]
    hints: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "hints", MappingProxyType(dict(self.hints)))
        seen: list[str] = []
        stored: set[str] = set()
        for entry in self.entries:
            if isinstance(entry, Check):
                if entry.key and entry.key not in seen:
                    raise ValueError(f"check on {entry.key!r} before that key")
                continue
            if entry.name in seen or (entry.store_as or entry.name) in stored:
                raise ValueError(f"duplicate key {entry.name!r}")
            needs = entry.spec.siblings() if isinstance(entry.spec, Value) else ()
            if isinstance(entry.default, Ref):
                needs += entry.default.siblings()
            missing = [k for k in needs if k not in seen]
            if missing:
                raise ValueError(f"{entry.name}: refers to {missing}, not declared before it")
            seen.append(entry.name)
            stored.add(entry.store_as or entry.name)
        clash = set(self.hints) & set(seen)
        if clash:
            raise ValueError(f"hints for known keys {sorted(clash)}")

    def all_keys(self) -> tuple[Key, ...]:
        """The keys, in order."""
        return tuple(e for e in self.entries if isinstance(e, Key))

    def names(self) -> tuple[str, ...]:
        """The key names, in order."""
        return tuple(k.name for k in self.all_keys())

    def allowed(self, at: _At | None = None) -> str:
        """What is allowed, in words."""
        names = self.names()
        return f"a mapping with keys {', '.join(names)}" if names else "an empty mapping"

    def validate(self, data: object, *, base_dir: Path | None = None) -> dict[str, Any]:
        """Check a whole document; the checked, converted values.

        Args:
            data: The document (as loaded from YAML).
            base_dir: Folder that relative `Path` values are joined to.

        Raises:
            DocumentError: The first problem, naming its key path (top-level keys bare,
                nested ones joined with dots, list items as ``key[index]``).
        """
        return self.check(data, _At("", None, {}, base_dir))

    def check(self, value: object, at: _At) -> dict[str, Any]:
        """The checked values of a mapping at `at`."""
        return self.check_mapping(_mapping(value, at, self.allowed(), self.names()), at)

    def check_mapping(
        self, m: Mapping[str, Any], at: _At, tag: str | None = None
    ) -> dict[str, Any]:
        """Check a mapping already known to have string keys; `tag` is a further known key."""
        names = self.names()
        known = ((tag,) if tag is not None else ()) + names
        for key in m:
            if key not in known:
                raise DocumentError(self._unknown(key, at, known))
        values: dict[str, Any] = {}
        top = values if at.top is None else at.top
        for entry in self.entries:
            if isinstance(entry, Check):
                problem = entry.test(values)
                if problem is None:
                    continue
                if entry.key:
                    where = at.key(entry.key, values, top).where
                    raise DocumentError(f"{where} = {_shown(values[entry.key])}: must be {problem}")
                raise DocumentError(f"{at.where}: {problem}")
            sub = at.key(entry.name, values, top)
            given = m.get(entry.name)
            if entry.name in m and not (given is None and entry.nullable):
                values[entry.name] = entry.spec.check(given, sub)
            elif entry.required:
                raise DocumentError(f"{sub.where}: missing; must be {entry.spec.allowed(sub)}")
            elif entry.default is None:
                values[entry.name] = None
            else:
                default = entry.default
                if isinstance(default, Ref):
                    default = default.resolve(values, top)
                values[entry.name] = entry.spec.check(default, sub)
        out: dict[str, Any] = {}
        for k in self.all_keys():
            checked = values[k.name]
            convert = k.spec.convert if isinstance(k.spec, Value) else None
            if convert is not None and checked is not None:
                checked = convert(checked)
            out[k.store_as or k.name] = checked
        return out

    def _unknown(self, key: str, at: _At, known: tuple[str, ...]) -> str:
        where = f"{at.path}.{key}" if at.path else key
        hint = self.hints.get(key)
        if hint is not None:
            hint = f"; {hint}"
        else:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
        return f"{where}: unknown key{hint}; known: {', '.join(known)}"


@dataclass(frozen=True)
class ListOf:
    """A list of at most `max_length` (and at least `min_length`) items of one spec.

    Attributes:
        item: What each item must be.
        max_length: Most items.
        min_length: Fewest items.
        noun: What the items are, in messages ("faults").
    """

    item: Spec
    max_length: int
    min_length: int = 0
    noun: str = "entries"

    def __post_init__(self) -> None:
        if not 0 <= self.min_length <= self.max_length:
            raise ValueError(f"need 0 <= min_length <= max_length, got {self.min_length}, "
                             f"{self.max_length}")

    def allowed(self, at: _At | None = None) -> str:
        """What is allowed, in words."""
        if self.min_length:
            return f"a list of {self.min_length} to {self.max_length} {self.noun}"
        return f"a list of at most {self.max_length} {self.noun}"

    def check(self, value: object, at: _At) -> tuple[Any, ...]:
        """The checked items, as a tuple."""
        if not isinstance(value, list) or not self.min_length <= len(value) <= self.max_length:
            raise DocumentError(f"{at.where} = {_shown(value)}: must be {self.allowed()}")
        out = []
        for i, item in enumerate(value):
            checked = self.item.check(item, at.item(i))
            convert = self.item.convert if isinstance(self.item, Value) else None
            out.append(convert(checked) if convert is not None else checked)
        return tuple(out)


@dataclass(frozen=True)
class OneOf:
    """A mapping whose `tag` key (e.g. ``kind``) names the record that checks its other keys.

    The result is the chosen record's result with the tag in front.

    Attributes:
        variants: Record by tag value, in the order messages list them.
        tag: The key that selects the record.
        why: Reason or hint, shown after the allowed tag values.
    """

    variants: Mapping[str, Record]
    tag: str = "kind"
    why: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "variants", MappingProxyType(dict(self.variants)))
        if not self.variants:
            raise ValueError("a OneOf needs at least one variant")
        for name, record in self.variants.items():
            if self.tag in record.names():
                raise ValueError(f"variant {name!r} declares the tag key {self.tag!r}")

    def _tag_value(self) -> Value:
        return Value(str, choices=tuple(self.variants), why=self.why)

    def allowed(self, at: _At | None = None) -> str:
        """What is allowed, in words."""
        why = f" ({self.why})" if self.why else ""
        return f"a mapping with {self.tag} {_choices_text(tuple(self.variants))}{why}"

    def check(self, value: object, at: _At) -> dict[str, Any]:
        """The checked values of the mapping, tag first."""
        m = _mapping(value, at, self.allowed(), (self.tag,))
        tag_at = at.key(self.tag, {}, at.top if at.top is not None else {})
        tag_value = self._tag_value()
        if self.tag not in m:
            raise DocumentError(f"{tag_at.where}: missing; must be {tag_value.allowed(tag_at)}")
        kind = tag_value.check(m[self.tag], tag_at)
        return {self.tag: kind, **self.variants[kind].check_mapping(m, at, tag=self.tag)}


Spec: TypeAlias = Value | Record | ListOf | OneOf
"""What a document value must be."""
