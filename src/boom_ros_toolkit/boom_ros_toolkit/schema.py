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
"""

from __future__ import annotations

import json
import math
import re
import textwrap
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = [
    "CrossCheck",
    "Param",
    "ParamValue",
    "Schema",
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


def _fmt_bound(x: float) -> str:
    """A bound for a message: 10.0 → '10', 0.5 → '0.5'."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(float(x))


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
        if self.min is not None and (x <= self.min if self.exclusive_min else x < self.min):
            return False
        return self.max is None or x <= self.max

    def _range_text(self) -> str:
        """'in [-50, 50]', '> 0', 'in (0, 10]', '<= 5' or ''."""
        lo, hi = self.min, self.max
        if lo is not None and hi is not None:
            left = "(" if self.exclusive_min else "["
            return f"in {left}{_fmt_bound(lo)}, {_fmt_bound(hi)}]"
        if lo is not None:
            return f"{'>' if self.exclusive_min else '>='} {_fmt_bound(lo)}"
        if hi is not None:
            return f"<= {_fmt_bound(hi)}"
        return ""

    def allowed(self, with_unit: bool = True) -> str:
        """What is allowed, in words: 'a finite number in [-50, 50] [m]'."""
        unit = f" [{self.unit}]" if self.unit and with_unit else ""
        rng = self._range_text()
        rng = f" {rng}" if rng else ""
        if self.kind is bool:
            return "true or false"
        if self.kind is int:
            return f"an integer{rng}{unit}"
        if self.kind is float:
            return f"a finite number{rng}{unit}"
        if self.kind is str:
            if self.choices is not None:
                return "one of " + ", ".join(repr(c) for c in self.choices)
            return "a string"
        n = f"{self.length} " if self.length is not None else ""
        each = f", each {self._range_text()}" if rng else ""
        return f"a list of {n}finite numbers{each}{unit}"

    def _ok(self, value: object) -> bool:
        if self.kind is bool:
            return isinstance(value, bool)
        if self.kind is int:
            return isinstance(value, int) and not isinstance(value, bool) and self._in_bounds(value)
        if self.kind is float:
            return _is_number(value) and math.isfinite(value) and self._in_bounds(value)  # type: ignore[arg-type]
        if self.kind is str:
            return isinstance(value, str) and (self.choices is None or value in self.choices)
        if not isinstance(value, tuple | list):
            return False
        if self.length is not None and len(value) != self.length:
            return False
        return all(_is_number(x) and math.isfinite(x) and self._in_bounds(x) for x in value)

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
