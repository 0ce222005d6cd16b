"""boom_graph: bring the whole node graph up from config/, run a scenario, report the indices.

ros2 launch is not installable from PyPI, so this is the bring-up command:

    boom_graph run     --scenario scenarios/paper_tc1.yaml --controller arc [--processes]
    boom_graph compare --scenario scenarios/paper_tc1.yaml        (ARC vs PI vs passive)
    boom_graph run     --scenario ... --record runs/tc1 [--record-topics "/boom/roll ..."]
    boom_graph run     --scenario ... --standby      (a hot-standby controller, docs/SAFETY.md)

Nodes (boom_bringup.registry): roll_estimator (boom_sensors), setpoint, controller
(boom_arc_controller), valve_driver (boom_drivers), plant_sim (boom_plant_sim); each gets
``--params-file config/<node>.yaml``, and the scenario's control period (`with_control_period`:
one period for every node). By default all five run in this process on one rclpy
EventsExecutor, and the messages between them go by function call where only they read a topic
(boom_ros_toolkit.ros_intra, docs/GRAPH.md; ``--no-intra-process`` sends everything through
DDS); ``--processes`` starts each as its own process (the console scripts ros2 run would
start), stops them all on Ctrl-C and exits non-zero if a node dies. The graph runs on
``ROS_DOMAIN_ID`` (or ``--domain-id``), with discovery kept to this machine unless
``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise. ``--record BAG`` adds the recorder
(boom_tools) with ``config/recorder.yaml``: in one process it is created before the other
nodes, so the bag holds
the run from period 0 (docs/RECORDING.md). ``--standby`` adds a second controller
(``controller_standby``: the controller executable renamed and remapped, with
``config/controller.yaml``'s values) and the command_mux in front of the valve driver
(``config/command_mux.yaml``; the driver then listens to the mux): if the primary controller
dies, the standby's commands take over (docs/SAFETY.md "Hot standby").
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from rclpy.signals import SignalHandlerOptions

from boom_arc_controller.controllers import CONTROLLER_NAMES
from boom_bringup import registry
from boom_plant_sim.scenario_files import find_scenario
from boom_plant_sim.scenario_model import MAX_DURATION_S
from boom_ros_toolkit.cli_exit import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    quiet_when_output_closed,
)
from boom_sim.paper_tables import PAPER_FIGURES

__all__ = [
    "EXIT_STATUS",
    "GRAPH_NODES",
    "MAX_DOMAIN_ID",
    "STANDBY_NODES",
    "Graph",
    "main",
    "run_in_process",
    "run_in_processes",
    "standby_setup",
]

MAX_DOMAIN_ID = 232
"""Largest ROS domain id Fast DDS maps to UDP ports."""
GRAPH_NODES = tuple((n.name, n.node_module, n.node_class) for n in registry.GRAPH)
"""(name, module, class) of the graph's nodes, in creation order (boom_bringup.registry)."""


_SIGNALLED: list[int] = []
"""SIGINT/SIGTERM that `main` received; the run loops stop at their next turn (`_stop_check`).

A handler that only notes the signal, so that no KeyboardInterrupt lands in the middle of a
callback (a bag write), and SIGTERM stops a run as Ctrl-C does: the loop ends, the graph is
closed, the recorder takes what is queued and closes its bag (tests/system/test_graph.py)."""


def _stop_check() -> None:
    if _SIGNALLED:
        raise KeyboardInterrupt


STANDBY_NODES = tuple((n.name, n.node_module, n.node_class) for n in registry.STANDBY)
"""What ``standby=True`` adds: a second controller and the command mux."""


def standby_setup(
    config_dir: Path, overrides: dict[str, dict[str, Any]] | None = None
) -> tuple[dict[str, list[str]], dict[str, dict[str, Any]]]:
    """ROS arguments and parameter values of the hot-standby set-up.

    Returns ``(remaps, params)``: per node name the ``-r`` remapping arguments, and
    ``overrides`` with the set-up's values added. The standby controller is the ``controller``
    executable renamed ``controller_standby`` with its command and status topics remapped; its
    parameters are ``config/controller.yaml``'s values (that file's key is ``controller``, so
    it does not apply to the renamed node by itself), then the primary's overrides (the same
    law), ``follow_node: /controller`` (it copies the primary's run-time parameter changes),
    then its own. The valve driver listens to the mux.
    """
    from boom_arc_controller.command_mux_params import SCHEMA as MUX

    given = overrides or {}
    mux = {**MUX.defaults(), **_file_values(config_dir, "command_mux")}
    mux.update(given.get("command_mux", {}))
    if mux["primary_topic"] != "/boom/valve/command":
        raise ValueError(f"command_mux.primary_topic = {mux['primary_topic']!r}: with "
                         f"--standby it must be the controller's '/boom/valve/command'")
    remaps = {"controller_standby": [
        "-r", "__node:=controller_standby",
        "-r", f"/boom/valve/command:={mux['standby_topic']}",
        "-r", "/boom/controller/status:=/boom/controller_standby/status"]}
    params = _merge({"valve_driver": {"command_topic": mux["output_topic"]}}, given)
    params["controller_standby"] = {**_file_values(config_dir, "controller"),
                                    **given.get("controller", {}),
                                    "follow_node": "/controller",
                                    **given.get("controller_standby", {})}
    return remaps, params


PERIOD_PARAMS = (("setpoint", "control_period_s"), ("controller", "control_period_s"),
                 ("controller_standby", "control_period_s"),
                 ("valve_driver", "watchdog_period_s"))
"""The parameters the bring-up sets to the run's control period."""
MIN_TIMEOUT_PERIODS = 3
"""An input timeout of the setpoint or controller node must span this many control periods,
or every period would find an input stale."""


SIM_CLOCK_NODES = ("roll_estimator", "setpoint", "controller", "controller_standby",
                   "valve_driver", "command_mux")
"""The nodes a simulated run puts on plant_sim's /clock (the shipped config files are the
sprayer's, on its own clock)."""
KEYED_NODES = ("roll_estimator", "setpoint", "controller", "controller_standby", "command_mux",
               "valve_driver", "plant_sim")
"""The nodes on the authenticated links to the valve (boom_ros_toolkit.link_auth)."""
LOCKSTEP_MONOTONIC_MARGIN_S = 1.0
"""In lockstep the valve's monotonic command deadline lies this far beyond the longest wall
time the chain may go without a command while the plant still runs (`lockstep_monotonic_s`)."""


def lockstep_monotonic_s(deadline_s: float, period_s: float, wait_s: float) -> float:
    """The valve's monotonic command deadline for a lockstep run (s).

    In lockstep, simulated time moves one period per plant step, and the plant waits up to
    ``wait_s`` (its ``lockstep_timeout_s``) of wall time for a period's command before it
    counts the period lost and steps on, as the offline chain does. The node-clock deadline
    ``deadline_s`` spans ceil(deadline_s / period_s) periods, so the chain may go up to that
    many waits, plus the one that trips, without a command and still be running as lockstep
    defines it. The monotonic deadline lies `LOCKSTEP_MONOTONIC_MARGIN_S` beyond: it trips
    only when the plant itself has stopped (a dead or stalled plant, a lost /clock).
    """
    periods = math.ceil(deadline_s / period_s - 1e-9)
    return (periods + 1) * wait_s + LOCKSTEP_MONOTONIC_MARGIN_S


def simulated_run(config_dir: Path, overrides: dict[str, dict[str, Any]], key_file: Path
                  ) -> dict[str, dict[str, Any]]:
    """``overrides`` with what a simulated run sets itself.

    Where the overrides do not say otherwise: ``use_sim_time`` on every node of
    `SIM_CLOCK_NODES`, the run's key file on every node of `KEYED_NODES`, and in lockstep the
    valve's monotonic deadline beyond what the plant may wait (`lockstep_monotonic_s`).
    """
    out = {k: dict(v) for k, v in overrides.items()}
    for node in SIM_CLOCK_NODES:
        out.setdefault(node, {}).setdefault("use_sim_time", True)
    for node in KEYED_NODES:
        out.setdefault(node, {}).setdefault("link_key_file", str(key_file))
    plant = {**_file_values(config_dir, "plant_sim"), **out.get("plant_sim", {})}
    if plant.get("mode", "lockstep") == "lockstep":
        from boom_drivers.valve_driver_params import SCHEMA as VALVE
        from boom_plant_sim.plant_sim_params import SCHEMA as PLANT

        plant = {**PLANT.defaults(), **plant}
        valve = {**VALVE.defaults(), **_file_values(config_dir, "valve_driver"),
                 **out["valve_driver"]}
        out["valve_driver"].setdefault("monotonic_deadline_s", lockstep_monotonic_s(
            float(valve["deadline_s"]), float(valve["watchdog_period_s"]),
            float(plant["lockstep_timeout_s"])))
    return out


def run_key(folder: Path) -> Path:
    """A new key file for one run's links, ``folder/link.key`` (mode 0600)."""
    from boom_ros_toolkit.link_auth import write_key

    return write_key(folder / "link.key")


def _file_values(config_dir: Path, node: str) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node`` in ``config_dir/<node>.yaml`` ({} without one).

    Raises:
        ValueError: The file is not YAML of that form (naming the file and the problem).
    """
    import yaml

    path = registry.config_file(node, config_dir)
    if not path.is_file():
        return {}
    try:
        data = yaml.safe_load(path.read_text()) or {}
        section = data.get(node) or {}
        values = section.get("ros__parameters") or {}
        if not isinstance(values, dict):
            raise TypeError("ros__parameters is not a mapping")
    except (OSError, UnicodeDecodeError, yaml.YAMLError, AttributeError, TypeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(f"{path}: not a parameter file of node {node} ({first})") from None
    return dict(values)


def _schema_defaults(node: str) -> dict[str, Any]:
    import importlib

    return dict(importlib.import_module(registry.node_spec(node).params_module)
                .SCHEMA.defaults())


def control_period_s(config_dir: Path, overrides: dict[str, dict[str, Any]]) -> float:
    """The run's control period: plant_sim's ``control_period_s`` override, else the scenario's.

    The scenario is plant_sim's ``scenario`` (the override, else its config file's).
    """
    plant = {**_file_values(config_dir, "plant_sim"), **overrides.get("plant_sim", {})}
    if float(plant.get("control_period_s", 0.0) or 0.0) > 0.0:
        return float(plant["control_period_s"])
    if not plant.get("scenario"):
        raise ValueError("plant_sim.scenario is not set: no scenario, no control period")
    from boom_plant_sim.scenario import load_scenario

    return float(load_scenario(find_scenario(plant["scenario"])).control_period_s)


def with_control_period(config_dir: Path, overrides: dict[str, dict[str, Any]]
                        ) -> dict[str, dict[str, Any]]:
    """``overrides`` with the run's control period given to every node that runs on it.

    One control period: the scenario's (or plant_sim's override of it) goes to the setpoint
    and controller nodes' ``control_period_s`` (the standby controller's too) and the valve
    driver's watchdog tick, whatever their config files say. Refused, with a ValueError
    naming the parameter: an override that sets one of these to another value, a valve
    command deadline not longer than the period (the watchdog would null the valve between
    two commands), an input timeout of the setpoint or controller shorter than
    `MIN_TIMEOUT_PERIODS` periods. The nodes refuse input stamps that step otherwise.
    """
    period = control_period_s(config_dir, overrides)
    out = {k: dict(v) for k, v in overrides.items()}
    values = {n: {**_schema_defaults(n), **_file_values(config_dir, n), **out.get(n, {})}
              for n in ("valve_driver", "setpoint", "controller")}
    deadline = float(values["valve_driver"]["deadline_s"])
    if deadline <= period:
        raise ValueError(f"valve_driver.deadline_s = {deadline!r}: not longer than the run's "
                         f"control period {period:g} s, so the watchdog would null the valve "
                         "between two commands; set it above the period")
    for node in ("setpoint", "controller"):
        for name, value in values[node].items():
            if name.endswith("_timeout_s") and float(value) < MIN_TIMEOUT_PERIODS * period:
                raise ValueError(
                    f"{node}.{name} = {value!r}: shorter than {MIN_TIMEOUT_PERIODS} of the "
                    f"run's control periods ({period:g} s), so the input would be stale "
                    "between two messages; set it to several periods")
    for node, name in PERIOD_PARAMS:
        given = out.get(node, {}).get(name)
        if given is not None and abs(float(given) - period) > 1e-12:
            raise ValueError(f"{node}.{name} = {given!r}: the run's control period is "
                             f"{period:g} s (the scenario's control_period_s, or plant_sim's "
                             "override of it); the bring-up gives it to every node")
        if node != "controller_standby" or node in out:  # the standby copies the controller
            out.setdefault(node, {})[name] = period
    return out


def _scenario_overrides(
    scenario: str, duration_s: float | None, metrics_out: str, mode: str
) -> dict[str, dict[str, Any]]:
    """plant_sim's scenario, and the roll estimator's settings for the scenario's sensors.

    Height sensors slower than the control rate get the estimator parameters
    `boom_sim.simulate.estimator_parameters` gives them (the offline chain
    uses the same, boom_sim.simulate.sensor_chain_params); extra parameters override them.
    """
    from boom_plant_sim.scenario import load_scenario
    from boom_sim.simulate import estimator_parameters

    path = find_scenario(scenario).resolve()
    plant: dict[str, Any] = {"scenario": str(path), "metrics_out": metrics_out, "mode": mode}
    if duration_s is not None:
        plant["duration_s"] = float(duration_s)
    loaded = load_scenario(path)
    sensors = loaded.sensors
    out = {"plant_sim": plant}
    est = estimator_parameters(sensors.height_update_hz, sensors.height_noise_std_m,
                               loaded.control_period_s)
    if est:
        out["roll_estimator"] = est
    return out


class Graph:
    """All five nodes in one rclpy context on one EventsExecutor (tests and in-process runs).

    Args:
        config_dir: Folder with ``<node>.yaml`` parameter files.
        overrides: Per node name, parameter values that replace the file's.
        domain_id: ROS domain of the private context.
        recorder: Parameter overrides of a boom_tools recorder node created first (with
            ``config_dir/recorder.yaml``), or None for no recorder.
        standby: Add the hot-standby controller and the command mux (`standby_setup`);
            ``overrides`` may then name ``controller_standby`` and ``command_mux`` too.
        intra_process: Deliver messages between the nodes by function call where only they
            read a topic (`boom_ros_toolkit.ros_intra`; docs/GRAPH.md); False: everything via DDS.
    """

    def __init__(self, config_dir: Path, overrides: dict[str, dict[str, Any]] | None = None,
                 domain_id: int | None = None, recorder: dict[str, Any] | None = None,
                 standby: bool = False, intra_process: bool = True) -> None:
        import importlib

        from rclpy.parameter import Parameter

        from boom_ros_toolkit.ros_intra import BusExecutor
        from boom_ros_toolkit.ros_params import reduce_timer_slack, register_params_files

        # as every node's own main does: the 50 us default slack lengthens each short wait of
        # the executor (and of the DDS threads started below, which inherit it); measured
        # here, real time at 2 kHz in one process: tick lateness p50 166 -> 106 us
        reduce_timer_slack()
        self.context = rclpy.Context()
        # no rclpy signal handlers (rclpy's default for a non-default Context, made explicit):
        # they would shut the context down on Ctrl-C before the recorder took what DDS still
        # holds for it; boom_graph's main stops the run itself (_SIGNALLED)
        rclpy.init(context=self.context,
                   domain_id=default_domain_id() if domain_id is None else domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        order = GRAPH_NODES[:-1] + (STANDBY_NODES if standby else ()) + GRAPH_NODES[-1:]
        # a name in a node's own section of the config file it gets that it lacks is refused
        names = [n for n, _, _ in order] + (["recorder"] if recorder is not None else [])
        register_params_files(self.context, [config_dir / f"{n}.yaml" for n in names
                                             if (config_dir / f"{n}.yaml").is_file()])
        self.nodes: dict[str, Any] = {}
        self.recorder: Any = None
        self._key_dir = tempfile.TemporaryDirectory(prefix="boom-graph-key-")
        # the executor first, each node added as it is made: the plant publishes its first
        # sample while it is constructed, and the other nodes must already take it from
        # the executor (by function call on the in-process bus)
        self.executor: Any = BusExecutor(context=self.context, intra_process=intra_process)
        try:
            if recorder is not None:
                from boom_tools.recorder_node import RecorderNode

                self.recorder = RecorderNode(
                    context=self.context,
                    cli_args=["--ros-args", "--params-file", str(config_dir / "recorder.yaml")],
                    parameter_overrides=[Parameter(k, value=v) for k, v in
                                         {"use_sim_time": True, **recorder}.items()])
                self.executor.add_node(self.recorder)
            remaps: dict[str, list[str]] = {}
            values = simulated_run(config_dir,
                                   with_control_period(config_dir, dict(overrides or {})),
                                   run_key(Path(self._key_dir.name)))
            if standby:
                remaps, values = standby_setup(config_dir, values)
            for name, module, cls in order:  # the plant last: it publishes its first sample
                node_cls = getattr(importlib.import_module(module), cls)
                params = [Parameter(k, value=v) for k, v in values.get(name, {}).items()]
                args = ["--ros-args", *remaps.get(name, [])]
                if (config_dir / f"{name}.yaml").is_file():
                    args += ["--params-file", str(config_dir / f"{name}.yaml")]
                self.nodes[name] = node_cls(
                    context=self.context, cli_args=args, parameter_overrides=params)
                self.executor.add_node(self.nodes[name])
        except BaseException:
            self.close()
            raise

    @property
    def plant(self) -> Any:
        """The plant_sim node."""
        return self.nodes["plant_sim"]

    def spin_until(self, done: Any, max_spins: int = 10_000_000) -> None:
        """spin_once until ``done()`` is true or the plant finished; bounded."""
        for _ in range(max_spins):
            if done() or self.plant.finished:
                return
            self.executor.spin_once(timeout_sec=0.1)
        raise RuntimeError(f"graph did not reach its condition within {max_spins} spins")

    def drain_recorder(self, max_spins: int = 200) -> None:
        """After the run, let the recorder catch up (no-op without a recorder).

        Spins until the recorder has the nodes' parameters and no message came in during the
        last spin (0.05 s), at most `max_spins` spins.
        """
        rec = self.recorder
        if rec is None:
            return
        last = -1
        for _ in range(max_spins):
            now = sum(rec.counters.received.values())
            if now == last and all(f.done for f in rec._fetches):
                return
            last = now
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        """Destroy the nodes (the recorder last: it closes its bag) and shut the context down."""
        for n in getattr(self, "nodes", {}).values():
            n.destroy_node()
        if getattr(self, "recorder", None) is not None:
            self.recorder.destroy_node()
        if getattr(self, "executor", None) is not None:
            self.executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=self.context)
        if getattr(self, "_key_dir", None) is not None:
            self._key_dir.cleanup()


def _merge(
    base: dict[str, dict[str, Any]], extra: dict[str, dict[str, Any]] | None
) -> dict[str, dict[str, Any]]:
    out = {k: dict(v) for k, v in base.items()}
    for k, v in (extra or {}).items():
        out.setdefault(k, {}).update(v)
    return out


def run_in_process(
    scenario: str, controller: str, config_dir: Path, duration_s: float | None = None,
    domain_id: int | None = None, mode: str = "lockstep", metrics_out: str = "",
    progress: bool = False, extra_params: dict[str, dict[str, Any]] | None = None,
    max_wall_s: float | None = None, record: dict[str, Any] | None = None,
    standby: bool = False, intra_process: bool = True,
) -> dict[str, Any]:
    """All nodes in this process on one EventsExecutor; returns the plant's metrics.

    ``max_wall_s`` bounds the run (default: 60 s plus 20x the simulated duration); past it the
    run fails with RuntimeError instead of hanging. ``record``: recorder parameter overrides
    (e.g. ``{"bag": "runs/r1"}``) to record the run, None for no recording.
    """
    graph = Graph(config_dir, _merge({"controller": {"controller": controller},
                                      **_scenario_overrides(scenario, duration_s,
                                                            metrics_out, mode)},
                                     extra_params), domain_id, recorder=record,
                  standby=standby, intra_process=intra_process)
    try:
        plant = graph.plant
        last = start = time.perf_counter()
        limit = max_wall_s if max_wall_s is not None else (
            60.0 + 20.0 * plant.rig.n_steps * plant.dt)
        while not plant.finished:
            if time.perf_counter() - start > limit:
                raise RuntimeError(f"the graph run exceeded its {limit:.0f} s wall-time bound")
            graph.executor.spin_once(timeout_sec=0.1)
            _stop_check()
            if progress and time.perf_counter() - last > 0.5:
                last = time.perf_counter()
                sys.stderr.write(
                    f"\r{controller}: {100.0 * plant.rig.k / plant.rig.n_steps:5.1f} %"
                )
        if progress:
            sys.stderr.write("\r" + " " * 40 + "\r")
        if plant.failed:
            raise RuntimeError(plant.failed)
        graph.drain_recorder()
        return dict(plant.metrics())
    finally:
        graph.close()


def _rss_mb(pid: int) -> float:
    """Resident set size of a process (MB), from /proc."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0.0
    for line in text.splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def _death(name: str, status: int) -> str:
    """'node X died (SIGKILL)' or 'node X exited with status N'."""
    if status < 0:
        try:
            return f"node {name} died ({signal.Signals(-status).name})"
        except ValueError:
            return f"node {name} died (signal {-status})"
    return f"node {name} exited with status {status}"


def _node_exit(name: str, status: int) -> Exception:
    """A node process ended early: its refusal of its input (status 2) is bad input."""
    what = _death(name, status)
    if status == EXIT_BAD_INPUT:
        return ValueError(f"{what}: it refused its parameters or scenario (its message above)")
    return RuntimeError(what)


def _die_with_parent() -> None:
    """In a node process, before exec: SIGTERM when boom_graph ends, however it ends.

    prctl(PR_SET_PDEATHSIG): a boom_graph killed with SIGKILL (which runs no clean-up) takes
    its node processes with it, instead of leaving a controller and a valve driver running on
    the domain for the next run to meet.
    """
    import ctypes

    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM)


class _Supervisor:
    """What `run_in_processes` does when a node process (not the plant) ends during the run.

    In order: a node that refused its parameters (status 2) ends the run as bad input; a node
    with restarts left is started again with the same command line (`restart` per node); with
    the hot standby, one controller may die while the other runs (the command mux switches to
    the one alive: docs/SAFETY.md); anything else ends the run (status 1). Each death is one
    line on stderr. The valve needs nothing from here: without commands the driver's watchdog
    nulls it (in lockstep the plant holds it at 0 V from the first period without one).
    """

    def __init__(self, restart: int, standby: bool) -> None:
        self.restart = restart
        self.standby = standby
        self.restarts: dict[str, int] = {}
        self.dead: set[str] = set()

    def on_exit(self, name: str, status: int, procs: dict[str, Any]) -> bool:
        """Decide for the ended node ``name``; True when ``procs[name]`` must be started again.

        Raises:
            ValueError: It refused its input.
            RuntimeError: The run cannot go on without it.
        """
        if status == EXIT_BAD_INPUT or self.restarts.get(name, 0) >= self.restart:
            pair = {"controller": "controller_standby", "controller_standby": "controller"}
            other = pair.get(name) if self.standby else None
            if (status != EXIT_BAD_INPUT and other is not None and other not in self.dead
                    and procs[other].poll() is None):
                self.dead.add(name)
                keeper = "the standby controller" if name == "controller" else "the primary"
                print(f"boom_graph: {_death(name, status)}; {keeper} keeps control",
                      file=sys.stderr)
                return False
            raise _node_exit(name, status)
        n = self.restarts[name] = self.restarts.get(name, 0) + 1
        print(f"boom_graph: {_death(name, status)}; restarting it (restart {n} of "
              f"{self.restart})", file=sys.stderr)
        return True


def run_in_processes(
    scenario: str, controller: str, config_dir: Path, duration_s: float | None = None,
    domain_id: int | None = None, mode: str = "lockstep", metrics_out: str = "",
    extra_params: dict[str, dict[str, Any]] | None = None, record: dict[str, Any] | None = None,
    standby: bool = False, restart: int = 0,
) -> dict[str, Any]:
    """Each node in its own process, as ros2 run would start it; returns the plant's metrics.

    With ``record`` (recorder parameter overrides) the recorder is started first and stopped
    (SIGINT, it closes its bag) after the plant; DDS discovery between processes is not
    waited for, so the bag may miss the first periods (docs/RECORDING.md). A node process
    that ends during the run is reported and, up to ``restart`` times per node, started
    again (`_Supervisor`); the metrics then say how often (``restarts``, per node).
    """
    env = dict(os.environ,
               ROS_DOMAIN_ID=str(default_domain_id() if domain_id is None else domain_id))
    with tempfile.TemporaryDirectory() as tmp:
        out = metrics_out or str(Path(tmp) / "metrics.json")
        extra = simulated_run(config_dir, with_control_period(config_dir, _merge(
            {"controller": {"controller": controller},
             **_scenario_overrides(scenario, duration_s, out, mode)}, extra_params)),
            run_key(Path(tmp)))
        procs: dict[str, subprocess.Popen[bytes]] = {}
        nodes = list(GRAPH_NODES)
        remaps: dict[str, list[str]] = {}
        if record is not None:
            rec = registry.node_spec("recorder")
            nodes.insert(0, (rec.name, rec.node_module, rec.node_class))
            extra = _merge(extra, {"recorder": {"use_sim_time": True, **record}})
        if standby:
            remaps, extra = standby_setup(config_dir, extra)
            at = nodes.index(GRAPH_NODES[-1])  # before the plant, as Graph
            nodes[at:at] = STANDBY_NODES
        supervisor = _Supervisor(restart, standby)
        try:
            cmds: dict[str, list[str]] = {}
            for name, module, _ in nodes:
                cmd = [sys.executable, "-m", module, "--ros-args", *remaps.get(name, [])]
                if (config_dir / f"{name}.yaml").is_file():
                    cmd += ["--params-file", str(config_dir / f"{name}.yaml")]
                for k, v in extra.get(name, {}).items():
                    cmd += ["-p", f"{k}:={json.dumps(v) if isinstance(v, str) else v}"]
                cmds[name] = cmd
                procs[name] = subprocess.Popen(cmd, env=env, preexec_fn=_die_with_parent)
            plant = procs["plant_sim"]
            rss: dict[str, float] = {}
            while plant.poll() is None:
                _stop_check()  # first: on Ctrl-C the nodes get the signal and exit too
                for name, p in procs.items():
                    if p.poll() is None:
                        rss[name] = max(rss.get(name, 0.0), _rss_mb(p.pid))
                    elif name not in ("plant_sim", "recorder") and name not in supervisor.dead:
                        _stop_check()  # a node that ended on the same Ctrl-C: not a death
                        if supervisor.on_exit(name, p.returncode, procs):
                            procs[name] = subprocess.Popen(cmds[name], env=env,
                                                      preexec_fn=_die_with_parent)
                time.sleep(0.1)  # supervising child processes, not synchronising data
            _stop_check()
            if plant.returncode != 0:
                raise _node_exit("plant_sim", plant.returncode)
            result = json.loads(Path(out).read_text())
            result["rss_mb"] = rss
            result["restarts"] = dict(supervisor.restarts)
            return dict(result)
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            for p in procs.values():
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


def _table(rows: Sequence[dict[str, Any]], scenario: str) -> str:
    """The indices per controller, with the paper's figure beside them where it has one."""
    lines = ["| controller | paper (deg) | M_e (deg) | mu (deg) | sigma (deg) | max travel (mm) "
             "| max \\|u\\| (V) | lost periods | real time x |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        paper = PAPER_FIGURES.get((scenario, r["controller"]), "—")
        lines.append(
            f"| {r['controller']} | {paper} | {r['Me_deg']:.4f} | {r['mu_deg']:.4f} "
            f"| {r['sigma_deg']:.4f} | {1e3 * r['max_cylinder_travel_m']:.1f} "
            f"| {r['max_abs_valve_V']:.2f} | {r['lost_commands']} | {r['realtime_factor']:.2f} |"
        )
    return "\n".join(lines)


def _legend(scenario_arg: str, out: str | None, window: Sequence[float]) -> str:
    """What the table's columns mean, where the JSON went, and how to get a report."""
    where = (f"the plant's metrics per controller: {out}/<controller>.json" if out else
             "--out DIR writes the plant's metrics per controller as DIR/<controller>.json")
    report = f"{out}_report" if out else "out/report"
    return "\n".join((
        f"M_e: largest |roll to target| over t = {window[0]:g}-{window[1]:g} s; mu, sigma: mean "
        "and standard deviation",
        "of |roll to target| (deg; lower is better). The paper's figures are for its own rig",
        "(flexible arms, sensor lag, valve nonlinearity). Lost periods: lockstep periods that no",
        "command answered (the valve held at 0 V).",
        f"JSON: {where}.",
        "Figures and an HTML page of the same runs (offline: the graph's chain, the same "
        "indices):",
        f"  .venv/bin/boom-report report --scenario {scenario_arg} --out {report}",
        f"  then open {report}/report.html",
    ))


EXIT_STATUS = """\
exit status:
  0    done: the indices are printed
  1    the run failed (a node died or its start-up failed, the wall-time bound was exceeded,
       the ROS domain is held by another run on this machine)
  2    bad input: arguments, the scenario, a config file or a parameter value; one line says what
  130  interrupted (Ctrl-C; 143 for SIGTERM): a --record bag is closed first
  141  the output was closed early (e.g. piped into head); nothing more is printed
"""


def _duration(text: str) -> float:
    """--duration-s: a finite number of seconds in (0, MAX_DURATION_S]."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value <= MAX_DURATION_S):
        raise argparse.ArgumentTypeError(
            f"{text!r}: must be a finite number of seconds in (0, {MAX_DURATION_S:g}] "
            "(leave it out for the scenario's duration_s)")
    return value


def _int_in(text: str, top: int, what: str) -> int:
    """An integer argument in [0, top]; argparse's error naming the range and what it is."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= top:
        raise argparse.ArgumentTypeError(f"{text!r}: must be an integer in [0, {top}] ({what})")
    return value


MAX_RESTARTS = 100
"""--restart at most: a node that dies a hundred times in one run has a fault to fix."""


def _restarts(text: str) -> int:
    """--restart: restarts per node, 0 to MAX_RESTARTS."""
    return _int_in(text, MAX_RESTARTS, "restarts per node")


def _domain(text: str) -> int:
    """--domain-id: a ROS domain id, 0 to MAX_DOMAIN_ID."""
    return _int_in(text, MAX_DOMAIN_ID, "a ROS domain id")


AUTO = -1
"""--domain-id auto, before a free id is picked."""
AUTO_DOMAINS = range(1, 30)
"""Where --domain-id auto looks: below the benchmarks' ids (30 to 99) and the tests' (100 up,
tests/domains.py); 0, every ROS tool's default, is left to the user."""


def _domain_arg(text: str) -> int:
    """--domain-id: a ROS domain id, or 'auto' (`AUTO`)."""
    return AUTO if text == "auto" else _domain(text)


def default_domain_id() -> int:
    """ROS_DOMAIN_ID, as every ROS 2 tool reads it (0 when unset)."""
    return _domain(os.environ.get("ROS_DOMAIN_ID", "0") or "0")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the boom_graph console script (exit statuses: EXIT_STATUS)."""
    return quiet_when_output_closed(lambda: _main(argv))


def _main(argv: Sequence[str] | None) -> int:
    ap = argparse.ArgumentParser(prog="boom_graph", description=__doc__.split("\n\n")[0],
                                 epilog=EXIT_STATUS,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    for name in ("run", "compare"):
        p = sub.add_parser(name)
        p.add_argument("--scenario", required=True,
                       help="a scenario file, or a shipped one by name (paper_tc1, "
                            "faults/tc1_stuck; boom_plant_sim's scenarios/)")
        if name == "run":
            p.add_argument("--controller", choices=CONTROLLER_NAMES, default="arc")
        p.add_argument("--config-dir", default=str(registry.config_dir()),
                       help="folder with <node>.yaml parameter files (default: "
                            "boom_bringup's config/)")
        p.add_argument("--duration-s", type=_duration, default=None,
                       help="simulated run length in s (default: the scenario's duration_s)")
        p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
        p.add_argument("--processes", action="store_true", help="one process per node")
        p.add_argument("--restart", type=_restarts, default=0, metavar="N",
                       help="with --processes: start a node process that died again, up to N "
                            "times per node (default 0: a death ends the run with status 1; "
                            "with --standby one controller may die while the other runs)")
        p.add_argument("--domain-id", type=_domain_arg, default=None,
                       help="ROS domain of the graph (default: ROS_DOMAIN_ID, else 0; "
                            f"'auto': the first free one of {AUTO_DOMAINS.start}.."
                            f"{AUTO_DOMAINS.stop - 1}; a live view or a probe must use the "
                            "same); a domain another run on this machine holds is refused")
        p.add_argument("--out", default=None,
                       help="write the plant's metrics JSON files (<controller>.json) into this "
                            "folder: new or empty, or any with --force")
        p.add_argument("--force", action="store_true",
                       help="with --out: a folder that holds files is taken; only the files "
                            "this run writes are replaced, nothing else there is touched")
        if name == "run":
            p.add_argument("--record", metavar="BAG", default=None,
                           help="record the run into this rosbag2 bag (boom_tools recorder, "
                                "config/recorder.yaml; docs/RECORDING.md)")
            p.add_argument("--record-topics", default=None, metavar="TOPICS",
                           help="topics to record, separated by spaces (default: the "
                                "recorder's 'topics' parameter, all topics of the graph)")
        p.add_argument("--standby", action="store_true",
                       help="add a hot-standby controller and the command_mux "
                            "(config/command_mux.yaml; docs/SAFETY.md)")
        p.add_argument("--cpus", default=None, metavar="LIST",
                       help="run this process (and with --processes every node process) "
                            "only on these CPUs, e.g. 1 (sched_setaffinity; default: any; "
                            "docs/GRAPH.md, 'Pinned to one core')")
        p.add_argument("--no-intra-process", dest="intra_process", action="store_false",
                       help="one process: send every message through DDS, also between the "
                            "nodes of the process (default: by function call where only "
                            "they read it; docs/GRAPH.md)")
    args = ap.parse_args(argv)
    if args.domain_id is None:
        try:
            args.domain_id = default_domain_id()
        except argparse.ArgumentTypeError as exc:
            print(f"boom_graph: error: ROS_DOMAIN_ID: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    from boom_ros_toolkit.domain_lock import DomainBusyError, DomainLocks, free_domain

    locks = DomainLocks()
    try:
        if args.domain_id == AUTO:
            args.domain_id = free_domain(locks, AUTO_DOMAINS)
            print(f"boom_graph: ROS domain {args.domain_id} (the first free one)",
                  file=sys.stderr)
        else:
            locks.lock(args.domain_id, "boom_graph run")
    except DomainBusyError as exc:
        print(f"boom_graph: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    try:
        return _main_on_domain(args)
    finally:
        locks.release()


def _main_on_domain(args: argparse.Namespace) -> int:
    """`main` once its domain is locked."""
    # the simulated graph keeps to this machine unless the user says otherwise
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.restart and not args.processes:
        print("boom_graph: error: --restart needs --processes (in one process a node cannot "
              "die alone)", file=sys.stderr)
        return EXIT_BAD_INPUT
    controllers = CONTROLLER_NAMES if args.command == "compare" else (args.controller,)
    config_dir = Path(args.config_dir)
    if not (config_dir / "plant_sim.yaml").is_file():
        print(f"boom_graph: error: {config_dir}/plant_sim.yaml not found (--config-dir)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.out is not None:
        from boom_sim.out_dir import OutDirError, check_folder

        try:  # before the run, not after it
            check_folder(Path(args.out), force=args.force)
        except OutDirError as exc:
            print(f"boom_graph: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.cpus is not None:
        from boom_ros_toolkit.ros_params import pin_to_cpus

        try:
            pin_to_cpus(args.cpus)
        except ValueError as exc:
            print(f"boom_graph: error: --cpus: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    record: dict[str, Any] | None = None
    if getattr(args, "record", None):
        record = {"bag": str(Path(args.record).resolve())}
        if args.record_topics:
            record["topics"] = args.record_topics
    elif getattr(args, "record_topics", None):
        print("boom_graph: error: --record-topics needs --record BAG", file=sys.stderr)
        return EXIT_BAD_INPUT
    from boom_ros_toolkit.ros_params import noted_signals

    # the first signal stops the run at its next turn (_stop_check), a second one at once
    with noted_signals(_SIGNALLED, interrupt_on_second=True):
        try:
            rows = _run_all(args, controllers, config_dir, record)
        except KeyboardInterrupt:
            sig = _SIGNALLED[0] if _SIGNALLED else signal.SIGINT
            print(f"\nboom_graph: interrupted ({signal.Signals(sig).name})", file=sys.stderr)
            return 128 + sig
        except ValueError as exc:  # the scenario, a config file, a parameter value
            print(f"boom_graph: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except RuntimeError as exc:
            print(f"boom_graph: error: {exc}", file=sys.stderr)
            return EXIT_FAILED
        finally:
            _SIGNALLED.clear()
    w = rows[0]["window_s"]
    print(f"scenario {Path(args.scenario).stem} through the node graph ({args.mode}, "
          f"{'one process per node' if args.processes else 'one process'}): indices over "
          f"t = {w[0]:g}-{w[1]:g} s")
    print(_table(rows, Path(args.scenario).stem))
    print()
    print(_legend(args.scenario, args.out, w))
    return 0


def _run_all(args: argparse.Namespace, controllers: Sequence[str], config_dir: Path,
             record: dict[str, Any] | None) -> list[dict[str, Any]]:
    """The runs of `main`, one per controller: the plant's metrics of each.

    With ``--out`` the plant writes its JSON into a temporary folder beside the output, and
    only after the last run do the files go into place (boom_sim.out_dir.staged).
    """
    if not args.out:
        return _runs(args, controllers, config_dir, record, None)
    from boom_sim.out_dir import staged

    with staged(Path(args.out)) as stage:
        return _runs(args, controllers, config_dir, record, stage)


def _runs(args: argparse.Namespace, controllers: Sequence[str], config_dir: Path,
          record: dict[str, Any] | None, stage: Path | None) -> list[dict[str, Any]]:
    rows = []
    for c in controllers:
        out = str(stage / f"{c}.json") if stage is not None else ""
        if args.processes:
            m = run_in_processes(args.scenario, c, config_dir, args.duration_s,
                                 args.domain_id, args.mode, out, record=record,
                                 standby=args.standby, restart=args.restart)
        else:
            m = run_in_process(args.scenario, c, config_dir, args.duration_s,
                               args.domain_id, args.mode, out, progress=sys.stderr.isatty(),
                               record=record, standby=args.standby,
                               intra_process=args.intra_process)
        m["controller"] = c
        rows.append(m)
    _stop_check()  # a signal after the last run's loop: still an interrupted run
    return rows


if __name__ == "__main__":
    sys.exit(main())
