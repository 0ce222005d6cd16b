"""rerun_view: the live rerun view of the graph, off the control path.

Nothing of the view runs on the executor that runs the control chain. The node subscribes the
graph's topics (parameter ``sources``, boom_tools.rerun_view_params.SOURCES) on a helper node
that no executor spins, so no Python callback runs per message; a polling thread takes what
came.

- With ``decimated`` (the default) it reads the ``<topic>/view`` copies that the nodes publish
  (boom_ros_toolkit.ros_view): no topic of the graph gets a reader, and each copy comes as
  boom_msgs/ViewBatch messages of 0.2 s of stamp time (10 samples at 50 Hz, each the numbers
  the view shows of one message, FIELDS), so the graph sends the view 35 messages a second.
  The poll runs ``poll_hz`` times a second (wall time) and takes every batch that came
  (keep-last-64 history).
- Without (a replayed bag: its topics only) it reads the topics themselves with keep-last-1
  history (the DDS layer keeps only the newest sample) and polls ``2 x rate_hz`` times a
  second, so that no grid interval is missed.

The samples of each topic wait in stamp order. The trigger topic's (/sim/truth, or /boom/roll
without it) are joined with the other topics' samples of the same grid interval or earlier
and offered in order when new and due (at most ``rate_hz`` per second of stamp time,
boom_ros_toolkit.decimation.GridDecimator); with ``decimated``, a sample that another control-rate
topic has not reached yet waits for at most COHERENCE_POLLS polls (the rule is
boom_tools.live_view.SampleGate). Offered samples go to the logging thread through a bounded
queue (a full queue drops and counts, never blocks). The logging thread converts (and
deserializes the topics' messages), batches and logs through
boom_tools.rerun_adapter.RerunAdapter (headless .rrd, a spawned or a connected viewer).

    ros2 run boom_tools rerun_view --ros-args --params-file config/rerun_view.yaml

On shutdown it logs what was queued, closes the recording (the .rrd is then complete) and
reports its counters (offered, dropped, logged, errors) in the log and in the recording
(``view/status``). The node keeps no clock of its own (the samples carry their stamps), so it
runs with ``use_sim_time: false``: a /clock subscription would be a 2 kHz callback on the
executor.
"""

from __future__ import annotations

import math
import struct
import sys
import threading
import time
from collections import deque
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.serialization import deserialize_message

from boom_msgs.msg import (
    ControllerStatus,
    CylinderSetpoint,
    CylinderState,
    PlantTruth,
    PlatformMotion,
    RollEstimate,
    ValveCommand,
    ViewBatch,
)
from boom_ros_toolkit.decimation import VIEW_FIELDS, batch_rows, field_reader, period_ns_of
from boom_ros_toolkit.ros_params import ParameterError, declare_schema_or_destroy, run_node
from boom_ros_toolkit.ros_view import type_name
from boom_tools.live_view import (
    CONTROL_RATE,
    BackgroundLogger,
    LiveSample,
    SampleGate,
    view_topics,
)
from boom_tools.rerun_view_params import SCHEMA
from boom_tools.traces import PLATFORM_DOFS

__all__ = ["FIELDS", "RerunViewNode", "main", "sample_from_messages", "sample_from_values",
           "stamp_ns"]

LATEST = QoSProfile(
    reliability=QoSReliabilityPolicy.BEST_EFFORT, history=QoSHistoryPolicy.KEEP_LAST, depth=1,
    durability=QoSDurabilityPolicy.VOLATILE,
)
"""Best effort, keep only the newest sample: the poll takes it. Best effort matches the
best-effort /view copies and the graph's reliable publishers alike, and it asks the graph for
no acknowledgements and no resends: the view is not worth one resend on the graph's side."""
BATCHES = QoSProfile(
    reliability=QoSReliabilityPolicy.BEST_EFFORT, history=QoSHistoryPolicy.KEEP_LAST, depth=64,
    durability=QoSDurabilityPolicy.VOLATILE,
)
"""Best effort as the /view copies, keep the last 64 batches: every batch is taken (5 a second
per copy in real time, about 11 in lockstep at 4500 periods/s; 64 lasts 6 s at poll_hz 1)."""
QUEUED_MAX = 2000
"""Samples kept per topic while they wait for their join (40 s at 50 Hz): bounds the memory when
the trigger topic stops and the others go on (the oldest go)."""
SILENT_WARNING_S = 5.0
"""Wall time after which a view that has received nothing on its trigger topic warns once."""
TYPES: dict[str, Any] = {
    "/sim/truth": PlantTruth,
    "/boom/roll": RollEstimate,
    "/boom/cylinder/state": CylinderState,
    "/boom/cylinder/setpoint": CylinderSetpoint,
    "/boom/valve/applied": ValveCommand,
    "/boom/controller/status": ControllerStatus,
    "/platform/motion": PlatformMotion,
}


def stamp_ns(raw: bytes) -> int:
    """header.stamp of a serialized message whose first field is a std_msgs/Header."""
    little = raw[1] & 1  # CDR encapsulation: 0x0001 / 0x0003 little endian
    sec, nsec = struct.unpack_from("<iI" if little else ">iI", raw, 4)
    return int(sec) * 1_000_000_000 + int(nsec)


FIELDS: dict[str, tuple[str, ...]] = {t: VIEW_FIELDS[type_name(m)] for t, m in TYPES.items()}
"""Per topic, the fields of its messages the view shows (what its /view copy carries)."""
_READ = {t: field_reader(f) for t, f in FIELDS.items()}


def sample_from_messages(stamp_ns: int, raws: dict[str, bytes]) -> LiveSample:
    """Deserialize the latest message of each topic into one LiveSample (logging thread)."""
    return sample_from_values(stamp_ns, {
        topic: dict(zip(FIELDS[topic], _READ[topic](deserialize_message(raw, TYPES[topic])),
                        strict=True))
        for topic, raw in raws.items()})


def sample_from_values(stamp_ns: int,
                       values: Mapping[str, Mapping[str, float]]) -> LiveSample:
    """One LiveSample from each topic's view fields (FIELDS, by name; a missing one is NaN)."""
    def get(topic: str, name: str) -> float:
        return float(values[topic].get(name, math.nan))

    v: dict[str, float] = {}
    if "/sim/truth" in values:
        v.update({name: get("/sim/truth", name) for name in (
            "roll_to_target_rad", "boom_roll_rad", "target_roll_rad", "stroke_m",
            "load_force_n")})
        v["valve_v"] = get("/sim/truth", "valve_voltage_v")
    if "/boom/roll" in values:
        v["roll_measured_rad"] = get("/boom/roll", "roll_rad")
        v.setdefault("roll_to_target_rad", v["roll_measured_rad"])
    if "/boom/cylinder/state" in values:
        v["load_pressure_pa"] = get("/boom/cylinder/state", "load_pressure_pa")
        v.setdefault("stroke_m", get("/boom/cylinder/state", "position_m"))
    if "/boom/cylinder/setpoint" in values:
        v["setpoint_m"] = get("/boom/cylinder/setpoint", "position_m")
    if "/boom/valve/applied" in values:
        v["valve_v"] = get("/boom/valve/applied", "voltage_v")
    if "/platform/motion" in values:
        for dof in PLATFORM_DOFS:
            v[f"platform_{dof}"] = get("/platform/motion", dof)
    theta: tuple[float, ...] = ()
    if "/boom/controller/status" in values:
        th = tuple(get("/boom/controller/status", f) for f in FIELDS["/boom/controller/status"])
        theta = () if any(math.isnan(x) for x in th) else th
    return LiveSample(stamp_ns * 1e-9, v, theta)


class RerunViewNode(Node):
    """Thin rclpy wrapper: polled raw subscriptions, decimation, hand-off (module docstring).

    Args:
        adapter_factory: Builds the sink from the node's values (tests); default the rerun
            adapter.
        start_polling: Start the polling thread (False: tests call poll_once()).
        **kwargs: Passed to rclpy.node.Node (context, cli_args, parameter_overrides, ...).

    Raises:
        ParameterError: Invalid initial parameters, or the recording cannot be opened (the
            node is destroyed first).
    """

    def __init__(self, adapter_factory: Any = None, start_polling: bool = True,
                 **kwargs: Any) -> None:
        super().__init__("rerun_view", **kwargs)
        self.values = declare_schema_or_destroy(self, SCHEMA, self._apply)
        v = self.values
        if adapter_factory is None:
            from boom_tools.rerun_adapter import RerunAdapter

            def adapter_factory(values: dict[str, Any]) -> Any:
                if values["rrd_path"]:
                    Path(values["rrd_path"]).parent.mkdir(parents=True, exist_ok=True)
                return RerunAdapter(
                    rrd_path=values["rrd_path"] or None, viewer=values["viewer"],
                    connect_url=values["connect_url"], application_id=values["application_id"],
                    recording_name="boom graph", yield_between_sends=True)

        try:
            self.adapter = adapter_factory(v)
        except (OSError, ValueError, RuntimeError) as exc:
            self.destroy_node()
            raise ParameterError("rerun_view", [
                f"rrd_path = {v['rrd_path']!r}, viewer = {v['viewer']!r}: cannot open the "
                f"recording: {exc}"]) from None
        self.batched: bool = v["decimated"]
        """Reading the batched /view copies (else the topics themselves)."""
        self.logger = BackgroundLogger(
            self._convert, self.adapter.log_samples, v["queue_size"], v["batch_size"],
            v["flush_after_s"])
        self.gate = SampleGate(period_ns_of(v["rate_hz"]), v["decimated"])
        """Which sample is logged, and when (live_view.SampleGate)."""
        self.topics = view_topics(v["sources"], v["decimated"])
        """Subscribed topic -> the graph topic it stands for."""
        topics = tuple(self.topics.values())
        self.trigger = "/sim/truth" if "/sim/truth" in topics else "/boom/roll"
        self._queued: dict[str, deque[tuple[int, Any, int]]] = {
            t: deque(maxlen=QUEUED_MAX) for t in topics}
        """Per topic, the samples not joined yet: (stamp ns, sample, poll that took it); a
        sample is a copy's values by field name, or a topic's CDR bytes (not decimated)."""
        self._latest: dict[str, Any] = {}
        """Per topic, the sample the next offer carries (the newest joined)."""
        self._latest_ns: dict[str, int] = {}
        self.received = dict.fromkeys(topics, 0)
        """Samples taken per topic (from batches, or messages)."""
        self.rejected = 0
        """Batches refused (wrong type, fields missing, values not one per field and stamp);
        counted in errors."""
        # The subscriptions live on a helper node that no executor spins: nothing of the view
        # runs on the control path; the polling thread takes what came.
        self._sampler = Node("rerun_view_sampler", context=self.context,
                             start_parameter_services=False)
        order = [t for t in topics if t != self.trigger] + [self.trigger]
        wire = {t: name for name, t in self.topics.items()}
        self._expected = {t: type_name(TYPES[t]) for t in topics}
        if self.batched:
            self._subs = [(t, self._sampler.create_subscription(
                ViewBatch, wire[t], _unused, BATCHES)) for t in order]
        else:
            self._subs = [(t, self._sampler.create_subscription(
                TYPES[t], wire[t], _unused, LATEST, raw=True)) for t in order]
        self._warned_silent = False
        self.polls = 0
        self.poll_cpu_s = 0.0
        """CPU time of the polling thread (s), known after close()."""
        self._stop = threading.Event()
        self._poller = threading.Thread(target=self._poll_loop, name="rerun_view-poll",
                                        daemon=True)
        self._closed = False
        if start_polling:
            self._poller.start()

    def _apply(self, values: dict[str, Any]) -> None:
        self.values = values
        self.gate.decimator.period_ns = period_ns_of(values["rate_hz"])

    def poll_once(self) -> int:
        """Take what came on every topic; offer the trigger's samples that are new and due.

        Returns:
            Samples queued to the logging thread.
        """
        self.polls += 1
        for topic, sub in self._subs:
            with sub.handle:
                while (got := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    self._receive(topic, got[0])
        return self._drain(final=False)

    def _receive(self, topic: str, msg: Any) -> None:
        if not self.batched:
            self._queued[topic].append((stamp_ns(msg), msg, self.polls))
            self.received[topic] += 1
            return
        if msg.msg_type != self._expected[topic]:
            self._reject(f"a batch of {msg.msg_type!r} on {topic}/view; it carries "
                         f"{self._expected[topic]}")
            return
        fields = list(msg.fields)
        missing = [f for f in FIELDS[topic] if f not in fields]
        if missing:  # a node of another version: refused, not shown as NaN
            self._reject(f"{topic}/view: a batch without the fields {', '.join(missing)} "
                         f"(it has {', '.join(fields) or 'none'})")
            return
        try:
            rows = batch_rows(len(fields), msg.stamps_ns, msg.values)
        except ValueError as exc:
            self._reject(f"{topic}/view: {exc}")
            return
        q, took = self._queued[topic], self.polls
        for t_ns, row in rows:
            q.append((t_ns, dict(zip(fields, row, strict=True)), took))
        self.received[topic] += len(rows)

    def _reject(self, what: str) -> None:
        self.rejected += 1
        self.logger.first_error = self.logger.first_error or f"refused {what}"

    def newest_ns(self, topic: str) -> int:
        """Stamp of the newest sample taken on ``topic`` (ns), -1 before the first."""
        q = self._queued[topic]
        return q[-1][0] if q else self._latest_ns.get(topic, -1)

    def _drain(self, final: bool) -> int:
        """Offer the trigger's queued samples in order (``final``: without waiting)."""
        trig = self._queued[self.trigger]
        queued = 0
        while trig:
            t_ns, sample, took = trig[0]
            if not final and self.gate.coherent:
                others = [n for t in CONTROL_RATE if t != self.trigger and t in self._queued
                          and (n := self.newest_ns(t)) >= 0]
                if self.gate.hold(t_ns, others, self.polls - took):
                    break  # another topic's batch of this block is on its way
            trig.popleft()
            self._join(t_ns)
            self._latest[self.trigger], self._latest_ns[self.trigger] = sample, t_ns
            if self.gate.take(t_ns):
                queued += self.logger.offer((t_ns, dict(self._latest)))
        return queued

    def _join(self, trigger_ns: int) -> None:
        """Move each other topic's samples up to the trigger's grid interval into _latest."""
        limit = self.gate.interval(trigger_ns)
        for topic, q in self._queued.items():
            if topic == self.trigger:
                continue
            while q:
                s = q[0][0]
                if self.batched and self.gate.interval(s) > limit:
                    # ahead of the trigger: it waits, unless the stamps go back after it
                    # (a reset or a loop: it is from before the jump)
                    if not any(e[0] < s for e in q):
                        break
                    q.popleft()
                    continue
                _, self._latest[topic], _ = q.popleft()
                self._latest_ns[topic] = s

    @property
    def waits(self) -> int:
        """Polls that held a due sample back for a lagging topic (COHERENCE_POLLS)."""
        return self.gate.waits

    def _poll_loop(self) -> None:
        try:
            self._poll_paced()
        finally:
            self.poll_cpu_s = time.thread_time()

    def _poll_paced(self) -> None:
        due = start = time.monotonic()
        while not self._stop.is_set():
            try:
                self.poll_once()
            except Exception as exc:  # a destroyed context at shutdown: stop polling
                self.logger.first_error = self.logger.first_error or f"poll: {exc}"
                return
            if (not self._warned_silent and self.received[self.trigger] == 0
                    and time.monotonic() - start > SILENT_WARNING_S):
                self._warned_silent = True
                wire = next(w for w, t in self.topics.items() if t == self.trigger)
                self.get_logger().warning(
                    f"nothing on {wire} after {SILENT_WARNING_S:g} s: is the graph running "
                    f"(ROS_DOMAIN_ID), is its view_rate_hz 0, or is this a replayed bag "
                    f"(then -p decimated:=false)?")
            # batches: poll_hz; the topics themselves: twice the rate, no interval is missed
            due += (1.0 / self.values["poll_hz"] if self.batched
                    else 0.5 / self.values["rate_hz"])
            now = time.monotonic()
            if due < now:
                due = now
            self._stop.wait(due - now)  # pacing of the poll, not synchronisation

    def _convert(self, item: tuple[int, dict[str, Any]]) -> LiveSample:
        # the copies' samples are numbers by field; the topics' (a bag) serialized messages
        return sample_from_values(*item) if self.batched else sample_from_messages(*item)

    def close(self) -> dict[str, int]:
        """Stop polling, log what is queued, close the recording; returns the counters."""
        if not self._closed:
            self._closed = True
            self._stop.set()
            if self._poller.is_alive():
                self._poller.join(10.0)
            try:
                self.poll_once()  # what came last, e.g. the end of a run
            except Exception as exc:  # the context may be shut down already
                self.logger.first_error = self.logger.first_error or f"poll: {exc}"
            self._drain(final=True)  # nothing more is coming: what waited goes now
            self.logger.close()
            self.logger.errors += self.rejected
            self.rejected = 0
            counters = dict(self.logger.counters())
            problem = ""
            try:
                self.adapter.log_counters(self.gate.last_ns * 1e-9, counters)
            finally:
                problem = self.adapter.close() or ""
            msg = ", ".join(f"{k} {n}" for k, n in counters.items())
            if self.logger.first_error:
                msg += f"; first error: {self.logger.first_error}"
            if problem:
                self.get_logger().warning(f"rerun view closed: {msg}; the sink failed: {problem}")
            else:
                self.get_logger().info(f"rerun view closed: {msg}")
        return dict(self.logger.counters())

    def destroy_node(self) -> None:
        """Close the recording and the helper node, then destroy the node."""
        if hasattr(self, "logger"):
            self.close()
        if hasattr(self, "_sampler"):
            self._sampler.destroy_node()
        super().destroy_node()


def _unused(_: Any) -> None:
    """Callback of the polled subscriptions; never called (no executor spins them)."""


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``rerun_view``.

    ``ros2 run boom_tools rerun_view --ros-args --params-file config/rerun_view.yaml``
    """
    return run_node(RerunViewNode, args)


if __name__ == "__main__":
    sys.exit(main())
