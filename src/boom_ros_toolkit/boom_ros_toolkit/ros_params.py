"""rclpy glue for `boom_ros_toolkit.schema`: declare parameters, refuse invalid sets, run a node.

- `declare_schema` validates the initial values (params files, ``parameter_overrides``) with
  the schema *before* declaring anything, so a bad file gives every problem at once, in the
  schema's words; then it declares each parameter with a descriptor built from the schema and
  registers the three set callbacks: pre-set (ints → floats for float parameters), on-set
  (`Schema.validate_update`, refusal with the reason: nothing changes) and post-set
  (`on_apply` with the new full values, only for accepted changes).
- `run_node` is the body of every node's ``main()``: init, construct, spin, shut down; exit
  status 2 with one line per problem for invalid parameters.

Note on message precedence: rclpy applies a descriptor's own checks (read-only, type, and
``floating_point_range`` / ``integer_range``) before any on-set callback. A run-time set that
violates one of those is refused with rclpy's reason (it names the parameter, the range and
the value); every other refusal carries the schema's message.
"""

from __future__ import annotations

import array
import contextlib
import sys
import weakref
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from boom_ros_toolkit.link_auth import LinkKeys
from boom_ros_toolkit.schema import Param, Schema

__all__ = [
    "STOP_DEADLINE_S",
    "ParameterError",
    "cpu_set",
    "declare_schema",
    "declare_schema_or_destroy",
    "descriptor_for",
    "diagnostics_message",
    "init_ros",
    "link_keys_or_destroy",
    "make_node",
    "noted_signals",
    "param_values",
    "params_files_of",
    "pin_to_cpus",
    "register_params_files",
    "run_node",
]

_N = TypeVar("_N", bound=Node)

_INT64_MIN = -(2**63)
_INT64_MAX = 2**63 - 1


class ParameterError(ValueError):
    """Invalid initial parameter values of a node; one message per problem.

    Attributes:
        node: Node name (the schema's).
        problems: The messages, each naming the parameter, the value and what is allowed.
    """

    def __init__(self, node: str, problems: Sequence[str]) -> None:
        self.node = node
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


def _from_ros(value: Any) -> Any:
    """A parameter value as the schema sees it: arrays as tuples."""
    if isinstance(value, array.array | list):
        return tuple(value)
    return value


def _to_ros(value: Any) -> Any:
    """A schema value as rclpy takes it: tuples as lists."""
    return list(value) if isinstance(value, tuple) else value


def descriptor_for(param: Param) -> ParameterDescriptor:
    """The ROS ParameterDescriptor of a schema parameter.

    The range goes into ``floating_point_range`` / ``integer_range`` (scalars only: rclpy does
    not apply ranges to arrays), with the unbounded side at ±inf (or the int64 limits); what a
    range cannot express (exclusive minimum, array length and bounds, choices) is in
    ``additional_constraints``.
    """
    d = ParameterDescriptor(
        description=param.describe(),
        read_only=param.read_only,
    )
    bounded = param.min is not None or param.max is not None
    if param.kind is float and bounded:
        d.floating_point_range = [
            FloatingPointRange(
                from_value=float(param.min) if param.min is not None else float("-inf"),
                to_value=float(param.max) if param.max is not None else float("inf"),
                step=0.0,
            )
        ]
    elif param.kind is int and bounded:
        d.integer_range = [
            IntegerRange(
                from_value=int(param.min) if param.min is not None else _INT64_MIN,
                to_value=int(param.max) if param.max is not None else _INT64_MAX,
                step=0,
            )
        ]
    needs_words = (
        param.exclusive_min
        or param.kind is tuple
        or (param.kind is str and param.choices is not None)
    )
    if needs_words:
        d.additional_constraints = f"must be {param.allowed(with_unit=False)}"
    return d


def param_values(node: Node, schema: Schema) -> dict[str, Any]:
    """The node's current values of the schema's parameters, normalized (floats, tuples)."""
    return {
        p.name: p.normalize(_from_ros(node.get_parameter(p.name).value)) for p in schema.params
    }


def _initial_overrides(node: Node) -> dict[str, Any]:
    # rclpy has no public accessor for the initial values a node received (params files,
    # -p name:=value, parameter_overrides) before a parameter is declared. Node's
    # _parameter_overrides (name -> Parameter) has held them since Foxy and still does in
    # Jazzy (rclpy 7.1); tests/boom_ros_toolkit/test_ros_params.py catches a change.
    overrides: dict[str, Parameter] = getattr(node, "_parameter_overrides", {})
    return {name: _from_ros(p.value) for name, p in overrides.items()}


_PARAM_FILES: weakref.WeakKeyDictionary[Context, list[Path]] = weakref.WeakKeyDictionary()
"""--params-file files given for a Context: where `declare_schema` looks for unknown names."""


def params_files_of(args: Sequence[str]) -> list[Path]:
    """The ``--params-file`` files of a command line (after ``--ros-args``)."""
    out, ros = [], False
    it = iter(args)
    for a in it:
        if a == "--ros-args":
            ros = True
        elif a == "--":
            ros = False
        elif ros and a == "--params-file":
            f = next(it, None)
            if f is not None:
                out.append(Path(f))
    return out


def register_params_files(context: Context, files: Sequence[str | Path]) -> None:
    """Record the params files the nodes of `context` are started with (run_node, Graph).

    Replaces what was registered for it before: a re-initialised default Context starts
    afresh.
    """
    out: list[Path] = []
    for f in files:
        p = Path(f).resolve()
        if p not in out:
            out.append(p)
    _PARAM_FILES[context] = out


def _sections(data: Any, path: tuple[str, ...] = ()) -> Iterator[tuple[str, dict[str, Any]]]:
    """(node key, ros__parameters) of every section, nested namespaces included.

    The key is the namespaces and the name joined by /, without a leading /.
    """
    if not isinstance(data, dict):
        return
    for key, value in data.items():
        if not isinstance(value, dict):
            continue
        here = (*path, str(key).strip("/"))
        params = value.get("ros__parameters")
        if isinstance(params, dict):
            yield "/".join(here), params
        yield from _sections({k: v for k, v in value.items() if k != "ros__parameters"}, here)


def _own_sections(node: Node, files: Sequence[Path]) -> list[tuple[Path, str, dict[str, Any]]]:
    """(file, section key, parameters) of every section of `files` that names this node.

    A section names the node when its key (namespaces joined by /) is the node's fully
    qualified name, or its bare name for a node in the root namespace. Sections with
    wildcards (``/**``) may serve several nodes, and other nodes' sections are not its own:
    a name there that it does not have may be another node's.
    """
    import yaml

    fqn = node.get_fully_qualified_name().strip("/")
    out = []
    for f in files:
        try:
            data = yaml.safe_load(f.read_text())
        except (OSError, yaml.YAMLError):
            continue  # rcl parsed it already, or refused it before the node existed
        for key, params in _sections(data):
            if key == fqn:  # a name has no wildcards: /** and the like never match
                out.append((f, key, _flatten(params)))
    return out


def _flatten(params: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in params.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _unknown_in_own_sections(node: Node, schema: Schema, ignored: Sequence[str]) -> list[str]:
    """Problems for the ignored names that the node's own params-file section sets."""
    import difflib

    files = _PARAM_FILES.get(node.context, [])
    problems = []
    for f, key, params in _own_sections(node, files):
        for name in ignored:
            if name in params:
                close = difflib.get_close_matches(name, schema.names(), n=1)
                hint = f" (did you mean {close[0]}?)" if close else ""
                problems.append(
                    f"{schema.node}.{name} = {params[name]!r} (in {f}, section {key}): not a "
                    f"parameter of {schema.node}{hint}; its parameters: "
                    f"{', '.join(schema.names())}")
    return problems


def declare_schema(
    node: Node,
    schema: Schema,
    on_apply: Callable[[dict[str, Any]], None],
) -> dict[str, Any]:
    """Declare every parameter of `schema` on `node` and keep them valid from then on.

    Args:
        node: The node; its initial values come from ``--ros-args --params-file`` / ``-p``
            and its ``parameter_overrides``.
        schema: The node's schema.
        on_apply: Called with the new full (normalized) values after every accepted change
            of a schema parameter; not called for the initial values (they are returned).

    ``use_sim_time`` is read-only from then on: a node keeps the time base it started with.

    Returns:
        The validated initial values, normalized (ints of float parameters as floats, arrays
        as tuples).

    Raises:
        ParameterError: Some initial value is invalid; nothing was declared. The caller
            should destroy the node.
    """
    overrides = _initial_overrides(node)
    initial = {p.name: overrides.get(p.name, p.default) for p in schema.params}
    problems = schema.validate(initial)
    if problems:
        raise ParameterError(schema.node, problems)
    values = schema.normalize(initial)

    known = set(schema.names())
    ignored = sorted(
        n
        for n in overrides
        if n not in known and not node.has_parameter(n) and not n.startswith("qos_overrides.")
    )
    if ignored:
        # A name in this node's own section of a params file it was started with is a typo
        # or a stale name: refused. Elsewhere (a /** section, -p, parameter_overrides) it may
        # be another node's: a warning.
        problems = _unknown_in_own_sections(node, schema, ignored)
        if problems:
            raise ParameterError(schema.node, problems)
        node.get_logger().warning(
            f"ignoring parameters that {schema.node} does not have: {', '.join(ignored)}"
        )

    for p in schema.params:
        node.declare_parameter(p.name, _to_ros(values[p.name]), descriptor_for(p), True)
    sim_time = bool(node.get_parameter("use_sim_time").value)

    def coerce(params: list[Parameter]) -> list[Parameter]:
        out = []
        for prm in params:
            if prm.name in known:
                kind = schema[prm.name].kind
                if kind is float and prm.type_ == Parameter.Type.INTEGER:
                    prm = Parameter(prm.name, Parameter.Type.DOUBLE, float(prm.value))
                elif kind is tuple and prm.type_ == Parameter.Type.INTEGER_ARRAY:
                    prm = Parameter(
                        prm.name, Parameter.Type.DOUBLE_ARRAY, [float(x) for x in prm.value]
                    )
            out.append(prm)
        return out

    def validate(params: list[Parameter]) -> SetParametersResult:
        # the node's time base is chosen at start: switching it at run time would move every
        # deadline and watchdog of the node at once (docs/SECURITY.md)
        for p in params:
            if p.name == "use_sim_time" and _from_ros(p.value) != sim_time:
                return SetParametersResult(
                    successful=False,
                    reason=f"{schema.node}.use_sim_time = {_from_ros(p.value)!r}: read-only "
                           f"at run time (the node started with {sim_time!r})")
        # Other parameters of the node (qos overrides, ...) are not ours to refuse.
        changes = {p.name: _from_ros(p.value) for p in params if p.name in known}
        if not changes:
            return SetParametersResult(successful=True)
        problem = schema.validate_update(param_values(node, schema), changes)
        if problem is not None:
            return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    def apply(params: list[Parameter]) -> None:
        if any(p.name in known for p in params):
            on_apply(param_values(node, schema))

    node.add_pre_set_parameters_callback(coerce)
    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(apply)
    return values


def link_keys_or_destroy(node: Node, schema: Schema, values: Mapping[str, Any]) -> LinkKeys:
    """The node's `LinkKeys` from its ``link_key_file`` (boom_ros_toolkit.link_auth).

    A node without a key says once, as a warning, that its links are not authenticated.

    Raises:
        ParameterError: The key file is missing, not a regular file, readable by others or
            not a key (the node is destroyed first).
    """
    path = str(values["link_key_file"])
    try:
        keys = LinkKeys(path)
    except ValueError as exc:
        node.destroy_node()
        raise ParameterError(schema.node, [f"{schema.node}.link_key_file = {path!r}: {exc}"]
                             ) from None
    if not keys.authenticated:
        node.get_logger().warning(
            "link_key_file is empty: the links of this node to the valve are not "
            "authenticated, so any node on the domain can send what it takes "
            "(docs/SECURITY.md)")
    return keys


def declare_schema_or_destroy(
    node: Node,
    schema: Schema,
    on_apply: Callable[[dict[str, Any]], None],
) -> dict[str, Any]:
    """`declare_schema`, destroying ``node`` before the ParameterError propagates.

    What a node's constructor calls first, so that a node refused at start leaves nothing
    behind in its context.
    """
    try:
        return declare_schema(node, schema, on_apply)
    except ParameterError:
        node.destroy_node()
        raise


def reduce_timer_slack() -> bool:
    """Set this thread's timer slack to 1 ns (Linux prctl PR_SET_TIMERSLACK).

    The default 50 µs slack lengthens every short wait of the executor by about 50 µs, on each
    hop of the control chain (docs/GRAPH.md). Threads created afterwards (the DDS receive
    threads) inherit it. Returns False where prctl is not available.
    """
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return int(libc.prctl(29, 1, 0, 0, 0)) == 0  # PR_SET_TIMERSLACK = 29
    except (OSError, AttributeError):
        return False


def cpu_set(cpus: str) -> set[int]:
    """CPU numbers from "1" or "0,1"; ValueError naming the value and the CPUs allowed here.

    Allowed: the CPUs this process may run on now (``os.sched_getaffinity``).
    """
    import os

    allowed = sorted(os.sched_getaffinity(0))
    try:
        want = {int(x) for x in cpus.split(",")}
    except ValueError:
        raise ValueError(f"CPU list {cpus!r}: comma-separated CPU numbers expected (e.g. 1 or "
                         f"0,1); allowed here: {allowed}") from None
    if not want <= set(allowed):
        raise ValueError(f"CPU list {cpus!r}: not CPUs of this process; allowed here: {allowed}")
    return want


def pin_to_cpus(cpus: str) -> set[int]:
    """Let this thread, and the threads and processes it starts later, run only on ``cpus``.

    ``cpus`` as for `cpu_set` (Linux sched_setaffinity). On one core the real-time graph
    missed about half as many 2 kHz deadlines here (docs/GRAPH.md, "Pinned to one core").
    Call it before ``rclpy.init`` so the DDS threads inherit it. Threads that exist already
    keep their CPUs. Returns the set applied.
    """
    import os

    want = cpu_set(cpus)
    os.sched_setaffinity(0, want)
    return want


STOP_DEADLINE_S = 10.0
"""The longest a node process takes to end after SIGINT or SIGTERM (`run_node`): its clean
shutdown takes well under a second; this bounds a teardown that hangs."""


@contextlib.contextmanager
def noted_signals(into: list[int] | None = None, *, interrupt_on_second: bool = False,
                  ignore_after_a_signal: bool = False,
                  end_within_s: float | None = None) -> Iterator[list[int]]:
    """SIGINT and SIGTERM only noted (appended to the list yielded) while the block runs.

    For a main loop that must stop at a safe point and then clean up (drain and close a bag)
    instead of being interrupted wherever the signal lands, and that rclpy's handlers would
    not let clean up (they shut the context down first). ``interrupt_on_second``: a second
    signal raises KeyboardInterrupt, so that a cleanup that hangs can still be stopped. The
    previous handlers come back afterwards; with ``ignore_after_a_signal``, once a signal was
    noted, both are ignored instead (a process that is ending: Python's exit keeps an ignored
    signal ignored, where a handler would die of the next one). Outside the main thread (where
    handlers cannot be set) nothing is installed and the list stays empty.

    ``end_within_s``: the first signal also arms SIGALRM (default action: the process ends)
    that many seconds later, so that a process asked to stop ends even when its clean-up
    hangs (a DDS teardown waiting on peers that died with it); a clean end comes first.
    """
    import signal
    import threading

    noted = into if into is not None else []

    def on_signal(signum: int, _frame: Any) -> None:
        noted.append(signum)
        if end_within_s is not None and len(noted) == 1:
            signal.signal(signal.SIGALRM, signal.SIG_DFL)
            signal.setitimer(signal.ITIMER_REAL, end_within_s)
        if interrupt_on_second and len(noted) > 1:
            raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield noted
        return
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield noted
    finally:
        ignore = ignore_after_a_signal and bool(noted)
        for s, h in previous.items():
            signal.signal(s, signal.SIG_IGN if ignore else h)


def init_ros(args: Sequence[str] | None, *, context: Context | None = None,
             signal_handler_options: Any = None) -> bool:
    """The start of a node's ``main``: timer slack, ``rclpy.init``, its params files noted.

    ``args``: the command line (None: sys.argv). The ``--params-file`` files are registered
    for the context, so that `declare_schema` refuses a name the node lacks in its own
    section. False, with one line on stderr, when ROS cannot start (an unreadable params
    file, an unknown ROS argument).
    """
    reduce_timer_slack()
    try:
        rclpy.init(args=list(args) if args is not None else None, context=context,
                   signal_handler_options=signal_handler_options)
    except RuntimeError as exc:  # RCLError, UnknownROSArgsError
        print(f"{Path(sys.argv[0]).name}: cannot start ROS: {exc}", file=sys.stderr)
        return False
    register_params_files(context if context is not None else rclpy.get_default_context(),
                          params_files_of(list(args) if args is not None else sys.argv))
    return True


def make_node(factory: Callable[[], _N], context: Context | None = None) -> _N | None:
    """``factory()``; for invalid parameters one line per problem on stderr and None.

    A node being built when Ctrl-C (or SIGTERM) shuts its context down fails inside rclpy
    (a publisher or node of a shut-down context); that is an interruption, not an error:
    KeyboardInterrupt, which the node's main ends on with status 0.
    """
    try:
        return factory()
    except ParameterError as exc:
        for problem in exc.problems:
            print(f"{exc.node}: invalid parameters: {problem}", file=sys.stderr)
        return None
    except Exception:
        if (context if context is not None else rclpy.get_default_context()).ok():
            raise
        raise KeyboardInterrupt from None


def run_node(
    node_factory: Callable[..., Node],
    args: Sequence[str] | None = None,
    *,
    executor_factory: Callable[..., Executor] = EventsExecutor,
    context: Context | None = None,
) -> int:
    """Init ROS, construct the node, spin it until shutdown; the body of a node's ``main()``.

    Args:
        node_factory: Builds the node, e.g. the Node subclass. Called without arguments, or
            with ``context=`` when `context` is given.
        args: Command line (None: sys.argv), including ``--ros-args ...``.
        executor_factory: Executor class or factory taking ``context=``
            (default rclpy.experimental.EventsExecutor: a tenth of the stock executor's
            overhead per callback in these wheels, docs/GRAPH.md; or SingleThreadedExecutor).
        context: Context to use instead of the default one (tests).

    Returns:
        Exit status: 0 after a normal end, Ctrl-C (SIGINT), SIGTERM or an external shutdown,
        however many signals arrive; 2 when ROS cannot start (unreadable params file, unknown
        ROS argument) or the parameters are invalid, with one line per problem on stderr:
        ``"<node>: invalid parameters: <problem>"``.

    Signals: from before ``rclpy.init`` until the node, the executor and the context are shut
    down, SIGINT and SIGTERM are only noted (`noted_signals`, without rclpy's handlers, which
    shut the context down from under a callback that is publishing): the first ends the spin
    at its next turn (within 0.1 s) and the node shuts down in order. A second one cannot land
    in that shutdown, where a KeyboardInterrupt inside rclpy's C++ destructors ends the process
    with "terminate called ... Aborted". On the default context (the node's own process) a run
    ended by a signal leaves both signals ignored afterwards: the process is ending, and the
    interpreter's exit (the DDS teardown) would otherwise die of the next one, and the
    process ends at the latest STOP_DEADLINE_S after the first signal (SIGALRM), whatever
    its clean-up does: a valve driver has nulled its output by then (its destroy_node comes
    first), and a node whose parent died (boom_graph's parent-death signal) cannot linger.
    """
    from rclpy.signals import SignalHandlerOptions

    with noted_signals(ignore_after_a_signal=context is None,
                       end_within_s=STOP_DEADLINE_S if context is None else None) as signals:
        if not init_ros(args, context=context, signal_handler_options=SignalHandlerOptions.NO):
            return 2
        node: Node | None = None
        executor: Executor | None = None
        try:
            node = make_node(node_factory if context is None
                             else lambda: node_factory(context=context), context)
            if node is None:
                return 2
            executor = executor_factory(context=context)
            executor.add_node(node)
            # Not executor.spin(): EventsExecutor.spin() of the Jazzy wheels (rclpy 7.1.6)
            # keeps the GIL and never runs a callback; spin_once works for both executors.
            running = context if context is not None else rclpy.get_default_context()
            while running.ok() and not signals:
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass  # KeyboardInterrupt: outside the main thread, where signals are not noted
        finally:
            if executor is not None:
                executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
    return 0


def diagnostics_message(
    stamp: Any,
    name: str,
    hardware_id: str,
    level: int,
    message: str,
    values: Mapping[str, object],
) -> DiagnosticArray:
    """A DiagnosticArray with one DiagnosticStatus, for the nodes' counted /diagnostics reports.

    Args:
        stamp: header.stamp (builtin_interfaces/Time): the stamp of the period that triggered
            the report, so that lockstep runs stay deterministic.
        name: Status name, e.g. "roll_estimator: roll estimate".
        hardware_id: What the status is about.
        level: 0 OK, 1 WARN, 2 ERROR, 3 STALE.
        message: One line of text.
        values: Key → value (shown with str()).
    """
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    status = DiagnosticStatus(
        level=bytes([level]), name=name, message=message, hardware_id=hardware_id
    )
    status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    msg.status = [status]
    return msg
