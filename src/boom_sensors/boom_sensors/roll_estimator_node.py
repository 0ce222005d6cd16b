"""roll_estimator: boom roll to the target from N >= 2 height sensors, with sensor health.

Subscribes one sensor_msgs/Range topic per sensor (``sensor_topic_prefix`` + name; defaults
``/boom/height/left`` and ``/boom/height/right``), gathers the readings of one control period
(equal ``header.stamp``; `boom_ros_toolkit.stamp_pairing.LiveSlotPairer`, which also completes a
period without a sensor that went silent) and publishes ``/boom/roll`` (boom_msgs/RollEstimate,
same stamp, frame "boom").

Every reading is classified (`boom_sensors.sensor_health`: no communication, no reading, out of
range, stuck, spike, invalid frame or stamp); the roll is the least-squares slope through the
good sensors (paper eq. 1 for two: atan((h_left − h_right)/D_L)). With one good sensor left
the roll comes from it and the centre height of the last fit through two (single-sensor mode,
for at most ``single_sensor_max_s``; ``sensor_valid`` then shows the one used). With none, or
after that, the last good roll is held (``held_for_s``) and stays valid for ``hold_max_s``; then
``valid = False``, which tells the controller to hold the valve at null. Nothing published is
NaN.

/diagnostics: one DiagnosticStatus per sensor (class, counts per class) and one for the
estimate (fresh / single sensor / held / invalid), every ``diagnostics_every_pairs`` periods
and whenever a sensor's class or the estimate's state changes (both counted in periods, so
lockstep runs stay deterministic).

Lockstep start-up: a repeat of the last completed period republishes the cached estimate.

Backward clock jump (a replayed bag that loops: /clock goes back to the start and the same
stamps come again): the clock is read at every message; when it is behind the latest time read
by more than ``stamp_future_tolerance_s`` (a smaller step is a clock offset the stamp checks
tolerate anyway: not a jump), or rcl reported such a step, the node restarts what keeps time
before it takes the message: the pairing (which would drop every stamp at or below its last
period), the sensor health and estimate state (last good readings and their stamps, stuck and
spike references, rate, centre height, hold) and the cached estimate. The same inputs then give
the same estimates as the first pass. Counts go on; ``time_jumps`` is counted on /diagnostics
and one warning logged per jump. A message stamped more than the tolerance ahead of the clock
is left over from before the jump and dropped (``dropped_after_jump``) instead of completing an
old period, until that input's first message of the new pass (or until the clock is back
where it jumped from).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Range

from boom_msgs.msg import RollEstimate
from boom_ros_toolkit import ros_intra as intra
from boom_ros_toolkit.clock_jump import LeftoverFilter
from boom_ros_toolkit.link_auth import sign_message, signed_again
from boom_ros_toolkit.ros_clock import JumpWatchedClock, now_ns_of
from boom_ros_toolkit.ros_params import declare_schema_or_destroy, link_keys_or_destroy, run_node
from boom_ros_toolkit.ros_qos import PUBLISH_QOS, SUBSCRIBE_QOS
from boom_ros_toolkit.ros_view import ViewedPublisher, flush_views
from boom_ros_toolkit.stamp_pairing import LiveSlotPairer, stamp_ns
from boom_sensors.roll_estimator_params import SCHEMA, health_config, sensor_names
from boom_sensors.sensor_health import (
    EstimateSample,
    HealthEstimator,
    RawReading,
    diagnostic_reports,
)

__all__ = [
    "FRAME_ID",
    "QOS",
    "RollEstimatorNode",
    "main",
    "raw_reading",
]

QOS = SUBSCRIBE_QOS
"""Subscriptions (and tests): boom_ros_toolkit.ros_qos."""
FRAME_ID = "boom"


def raw_reading(msg: Any, expected_frame: str) -> RawReading:
    """sensor_msgs/Range → RawReading."""
    return RawReading(float(msg.range), float(msg.min_range), float(msg.max_range),
                      msg.header.frame_id == expected_frame, stamp_ns(msg))


class RollEstimatorNode(Node):
    """Thin rclpy wrapper: Range messages in, RollEstimate and /diagnostics out.

    Args:
        **kwargs: Passed to rclpy.node.Node (context, cli_args, parameter_overrides, ...).

    Raises:
        ParameterError: Invalid initial parameters (the node is destroyed first).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("roll_estimator", **kwargs)
        self.values = declare_schema_or_destroy(self, SCHEMA, self._apply)
        v = self.values
        self._sign = link_keys_or_destroy(self, SCHEMA, v).signer("roll_estimate")
        self.names = sensor_names(v["sensor_names"])
        self.frames = [v["sensor_frame_prefix"] + n for n in self.names]
        self.estimator = HealthEstimator(len(self.names), health_config(v))
        self.pairer = LiveSlotPairer(len(self.names), self._on_period, self._republish,
                                     timeout_s=v["pairing_timeout_s"])
        self._last: RollEstimate | None = None
        self._last_state: tuple[Any, ...] | None = None
        self.time_jumps = 0
        self.leftovers = LeftoverFilter(len(self.names))
        self._now_ns = now_ns_of(self.get_clock())
        self._time = JumpWatchedClock(self, self._reset_after_jump,
                                       v["stamp_future_tolerance_s"])
        self._pub = ViewedPublisher(self, RollEstimate, v["output_topic"], PUBLISH_QOS,
                                    v["view_rate_hz"])
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        for i, n in enumerate(self.names):
            intra.create_subscription(self, Range, v["sensor_topic_prefix"] + n, self._receiver(i),
                                      QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(v["pairing_timeout_s"] / 4.0, self.pairer.check_timeout, clock=steady)

    def destroy_node(self) -> None:
        """Send the live view's pending batch (ros_view.flush_views), then destroy the node."""
        flush_views(self)
        super().destroy_node()

    def _receiver(self, slot: int) -> Callable[[Range], None]:
        def receive(msg: Range) -> None:
            if self._watch_clock(slot, msg):
                self.pairer.put(slot, msg)

        return receive

    @property
    def dropped_after_jump(self) -> int:
        """Messages dropped as left over from before a backward clock jump."""
        return self.leftovers.dropped

    def _watch_clock(self, slot: int, msg: Range) -> bool:
        """Restart after a backward clock jump; False for a leftover (clock_jump.LeftoverFilter)."""
        now = self._time.now_ns()  # runs _reset_after_jump first after a jump
        return self.leftovers.admit(slot, stamp_ns(msg), now, self._time.tolerance_ns)

    def _reset_after_jump(self, now_ns: int) -> None:
        from_ns = self._time.jumped_from_ns
        assert from_ns is not None  # set by JumpWatchedClock before it calls this
        self.time_jumps += 1
        self.pairer.restart()
        self.estimator.restart()
        self._last = None
        self._last_state = None  # report at the first period after the jump
        self.leftovers.jumped(from_ns)
        self.get_logger().warning(
            f"clock jumped back from {from_ns * 1e-9:.6f} s to {now_ns * 1e-9:.6f} s: pairing, "
            f"sensor health and roll estimate restarted (jump {self.time_jumps})")

    def _apply(self, values: dict[str, Any]) -> None:
        if values["sensor_positions_m"] != self.values["sensor_positions_m"]:
            self.estimator.reset_rate()  # no rate spike from a changed spacing
            self.estimator.clear_centre()  # fitted with the old positions
        self.estimator.config = health_config(values)
        self.pairer.timeout_s = values["pairing_timeout_s"]
        self._time.set_tolerance(values["stamp_future_tolerance_s"])
        self._pub.set_view_rate(values["view_rate_hz"])
        self.values = values

    def _republish(self) -> None:
        if self._last is not None:
            self._last = signed_again(self._sign, self._last)
            self._pub.publish(self._last)

    def _on_period(self, t_ns: int, msgs: list[Any]) -> None:
        v = self.values
        positions = v["sensor_positions_m"]
        readings = [None if m is None else raw_reading(m, f)
                    for m, f in zip(msgs, self.frames, strict=True)]
        clock_ns = self._now_ns()
        sample = self.estimator.step(t_ns, readings, positions, clock_ns)
        stamp = next(m for m in msgs if m is not None).header.stamp
        out = RollEstimate()
        out.header.stamp = stamp
        out.header.frame_id = FRAME_ID
        out.roll_rad = sample.roll_rad
        out.roll_rate_rad_s = sample.roll_rate_rad_s
        out.heights_m = list(sample.heights_m)
        out.sensor_positions_m = list(positions)
        out.sensor_valid = list(sample.sensor_used)
        out.sensor_status = list(sample.sensor_status)
        out.valid = sample.valid
        out.held_for_s = sample.held_for_s
        sign_message(self._sign, out)
        self._pub.publish(out)
        self._last = out

        state = (sample.state, sample.sensor_status)
        due = self.estimator.window_periods >= v["diagnostics_every_pairs"]
        if due or state != self._last_state:
            self._publish_diagnostics(stamp, t_ns, sample)
            if due:
                self.estimator.reset_window()
        self._last_state = state

    def _publish_diagnostics(self, stamp: Any, t_ns: int, sample: EstimateSample) -> None:
        p = self.pairer
        extra = {"unpaired_dropped": p.dropped, "repeats_republished": p.repeats,
                 "periods_without_all_sensors": p.partial, "late_messages": p.late,
                 "time_jumps": self.time_jumps, "dropped_after_jump": self.dropped_after_jump}
        msg = DiagnosticArray()
        msg.header.stamp = stamp
        for level, sensor, text, values in diagnostic_reports(
            self.estimator, self.names, sample, t_ns, extra
        ):
            if sensor:
                i = self.names.index(sensor)
                name = f"{self.get_name()}: height sensor {sensor}"
                hw = f"{self.values['sensor_topic_prefix']}{sensor} ({self.frames[i]})"
            else:
                name, hw = f"{self.get_name()}: roll estimate", "boom_height_sensors"
            st = DiagnosticStatus(level=bytes([level]), name=name, message=text, hardware_id=hw)
            st.values = [KeyValue(key=k, value=str(x)) for k, x in values.items()]
            msg.status.append(st)
        self._pub_diag.publish(msg)


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``roll_estimator``.

    ``ros2 run boom_sensors roll_estimator --ros-args --params-file config/roll_estimator.yaml``
    """
    return run_node(RollEstimatorNode, args)


if __name__ == "__main__":
    sys.exit(main())
