"""rerun_view: the live rerun view of the graph, off the control path.

Nothing of the view runs on the executor that runs the control chain. The node subscribes the
graph's topics (parameter ``sources``, boom_tools.live_view.SOURCES; with ``decimated``, the
default, the 50 Hz ``<topic>/view`` copies that the nodes publish, boom_sensors.ros_view, so
that no topic of the graph gets a reader and, at the default rates, nothing comes faster than
the view logs) on a helper node that no executor spins, as raw (serialized) messages with
keep-last-1 history: the DDS layer keeps only the newest sample of each topic and no Python
callback runs per message. A polling thread takes those newest samples ``2 x rate_hz`` times
per second (wall time), reads the stamp of the trigger topic (/sim/truth, or /boom/roll
without it) from its CDR bytes and, when the stamp is new and due (at most ``rate_hz`` per
second of stamp time as well, boom_sensors.decimation.GridDecimator) and no other
control-rate topic is still behind it (for at most COHERENCE_POLLS polls; the rule is
boom_tools.live_view.SampleGate), offers the set to the logging thread through a bounded
queue (a full queue drops and counts, never blocks). The logging thread deserializes, batches and
logs through boom_tools.rerun_adapter.RerunAdapter (headless .rrd, a spawned or a connected
viewer).

    ros2 run boom_tools rerun_view --ros-args --params-file config/rerun_view.yaml

On shutdown it logs what was queued, closes the recording (the .rrd is then complete) and
reports its counters (offered, dropped, logged, errors) in the log and in the recording
(``view/status``). The node keeps no clock of its own (the samples carry their stamps), so it
runs with ``use_sim_time: false``: a /clock subscription would be a 2 kHz callback on the
executor.
"""

from __future__ import annotations

import struct
import sys
import threading
import time
from collections.abc import Sequence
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
)
from boom_sensors.decimation import period_ns_of
from boom_sensors.ros_params import ParameterError, declare_schema_or_destroy, run_node

from .live_view import (
    CONTROL_RATE,
    SCHEMA,
    BackgroundLogger,
    LiveSample,
    SampleGate,
    view_topics,
)
from .traces import PLATFORM_DOFS

__all__ = ["SCHEMA", "RerunViewNode", "main", "sample_from_messages", "stamp_ns"]

LATEST = QoSProfile(
    reliability=QoSReliabilityPolicy.BEST_EFFORT, history=QoSHistoryPolicy.KEEP_LAST, depth=1,
    durability=QoSDurabilityPolicy.VOLATILE,
)
"""Best effort, keep only the newest sample: the poll takes it. Best effort matches the
best-effort /view copies and the graph's reliable publishers alike, and it asks the graph for
no acknowledgements and no resends: the view is not worth one resend on the graph's side."""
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


def sample_from_messages(stamp_ns: int, raws: dict[str, bytes]) -> LiveSample:
    """Deserialize the latest message of each topic into one LiveSample (logging thread)."""
    m = {topic: deserialize_message(raw, TYPES[topic]) for topic, raw in raws.items()}
    v: dict[str, float] = {}
    if "/sim/truth" in m:
        tr = m["/sim/truth"]
        v.update(roll_to_target_rad=tr.roll_to_target_rad, boom_roll_rad=tr.boom_roll_rad,
                 target_roll_rad=tr.target_roll_rad, stroke_m=tr.stroke_m,
                 load_force_n=tr.load_force_n, valve_v=tr.valve_voltage_v)
    if "/boom/roll" in m:
        v["roll_measured_rad"] = m["/boom/roll"].roll_rad
        v.setdefault("roll_to_target_rad", m["/boom/roll"].roll_rad)
    if "/boom/cylinder/state" in m:
        st = m["/boom/cylinder/state"]
        v["load_pressure_pa"] = st.load_pressure_pa
        v.setdefault("stroke_m", st.position_m)
    if "/boom/cylinder/setpoint" in m:
        v["setpoint_m"] = m["/boom/cylinder/setpoint"].position_m
    if "/boom/valve/applied" in m:
        v["valve_v"] = m["/boom/valve/applied"].voltage_v
    if "/platform/motion" in m:
        pm = m["/platform/motion"]
        for dof in PLATFORM_DOFS:
            v[f"platform_{dof}"] = getattr(pm, dof)
    theta: tuple[float, ...] = ()
    if "/boom/controller/status" in m:
        th = tuple(float(x) for x in m["/boom/controller/status"].theta_hat)
        theta = th if len(th) == 4 else ()
    return LiveSample(stamp_ns * 1e-9, {k: float(x) for k, x in v.items()}, theta)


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
            from .rerun_adapter import RerunAdapter

            def adapter_factory(values: dict[str, Any]) -> Any:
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
        self.logger = BackgroundLogger(
            self._convert, self.adapter.log_samples, v["queue_size"], v["batch_size"],
            v["flush_after_s"])
        self.gate = SampleGate(period_ns_of(v["rate_hz"]), v["decimated"])
        """Which poll offers a sample (live_view.SampleGate)."""
        self._latest: dict[str, bytes] = {}
        self.topics = view_topics(v["sources"], v["decimated"])
        """Subscribed topic -> the graph topic it stands for."""
        topics = tuple(self.topics.values())
        self.trigger = "/sim/truth" if "/sim/truth" in topics else "/boom/roll"
        # The subscriptions live on a helper node that no executor spins: nothing of the view
        # runs on the control path; the polling thread takes the newest sample of each.
        self._sampler = Node("rerun_view_sampler", context=self.context,
                             start_parameter_services=False)
        order = [t for t in topics if t != self.trigger] + [self.trigger]
        wire = {t: name for name, t in self.topics.items()}
        self._subs = [(t, self._sampler.create_subscription(TYPES[t], wire[t], _unused, LATEST,
                                                            raw=True)) for t in order]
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

    def poll_once(self) -> bool:
        """Take the newest sample of every topic; offer a sample when the trigger is new and due.

        Returns:
            Whether a sample was queued.
        """
        self.polls += 1
        for topic, sub in self._subs:
            raw = None
            with sub.handle:
                while (got := sub.handle.take_message(sub.msg_type, True)) is not None:
                    raw = got[0]
            if raw is not None:
                self._latest[topic] = raw
        trig = self._latest.get(self.trigger)
        if trig is None:
            return False
        stamp = stamp_ns(trig)
        others = [stamp_ns(raw) for t, raw in self._latest.items()
                  if t in CONTROL_RATE and t != self.trigger] if self.gate.coherent else []
        if not self.gate.offer(stamp, others):
            return False
        return self.logger.offer((stamp, dict(self._latest)))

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
            if (not self._warned_silent and self.trigger not in self._latest
                    and time.monotonic() - start > SILENT_WARNING_S):
                self._warned_silent = True
                wire = next(w for w, t in self.topics.items() if t == self.trigger)
                self.get_logger().warning(
                    f"nothing on {wire} after {SILENT_WARNING_S:g} s: is the graph running "
                    f"(ROS_DOMAIN_ID), is its view_rate_hz 0, or is this a replayed bag "
                    f"(then -p decimated:=false)?")
            due += 0.5 / self.values["rate_hz"]  # twice the rate: the grid is not missed
            now = time.monotonic()
            if due < now:
                due = now
            self._stop.wait(due - now)  # pacing of the poll, not synchronisation

    @staticmethod
    def _convert(item: tuple[int, dict[str, bytes]]) -> LiveSample:
        return sample_from_messages(*item)

    def close(self) -> dict[str, int]:
        """Stop polling, log what is queued, close the recording; returns the counters."""
        if not self._closed:
            self._closed = True
            self._stop.set()
            if self._poller.is_alive():
                self._poller.join(10.0)
            try:
                self.poll_once()  # the newest samples, e.g. the end of a run
            except Exception as exc:  # the context may be shut down already
                self.logger.first_error = self.logger.first_error or f"poll: {exc}"
            self.logger.close()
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
