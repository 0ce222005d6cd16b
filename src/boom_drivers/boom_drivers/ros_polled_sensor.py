"""The lifecycle and polling part of the sensor drivers (height_sensor, cylinder_sensor)."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from boom_drivers.sensor_backends import PollCounts
from boom_ros_toolkit.ros_lifecycle import guard_change_state
from boom_ros_toolkit.ros_params import declare_schema_or_destroy, diagnostics_message
from boom_ros_toolkit.ros_view import flush_views
from boom_ros_toolkit.schema import Schema

__all__ = ["PolledSensorNode"]


class PolledSensorNode(LifecycleNode):
    """Lifecycle and polling shared by the sensor drivers.

    Subclasses set `schema`, implement `_open` (returns the backend, raises OSError/ValueError)
    and `_publish_reading` (publishes one reading, returns False when there was none).

    Args:
        name: Node name.
        schema: The node's parameter schema (needs autostart, poll_period_s and
            diagnostics_every_polls).
        **kwargs: Passed to rclpy.node.Node.
    """

    def __init__(self, name: str, schema: Schema, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.schema = schema
        self.values = declare_schema_or_destroy(self, schema, self._apply)
        self.backend: Any = None
        self.active = False
        self.state = "unconfigured"
        self.counts = PollCounts()
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._timer = self.create_timer(self.values["poll_period_s"], self._on_poll)
        guard_change_state(self)
        if self.values["autostart"]:
            if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
                self.trigger_activate()
            else:
                self.get_logger().error("autostart: configure failed; staying unconfigured")

    def _apply(self, values: dict[str, Any]) -> None:
        self.values = values

    def _open(self) -> Any:
        raise NotImplementedError

    def _publish_reading(self) -> bool:
        raise NotImplementedError

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the device."""
        try:
            self.backend = self._open()
        except (OSError, ValueError) as exc:
            self.get_logger().error(f"configure: backend {self.values['backend']!r}: {exc}")
            return TransitionCallbackReturn.FAILURE
        self.state = "inactive"
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start publishing."""
        self.active, self.state = True, "active"
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop publishing."""
        self.active, self.state = False, "inactive"
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the device."""
        self._close()
        self.state = "unconfigured"
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the device."""
        self._close()
        self.state = "finalized"
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the device; back to unconfigured."""
        self._close()
        self.state = "unconfigured"
        return TransitionCallbackReturn.SUCCESS

    def _close(self) -> None:
        self.active = False
        if self.backend is not None:
            self.backend.close()
            self.backend = None

    def destroy_node(self) -> None:
        """Close the device, send the live view's pending batch, then destroy the node."""
        if getattr(self, "backend", None) is not None:
            self._close()
        flush_views(self)
        super().destroy_node()

    def _on_poll(self) -> None:
        if not self.active or self.backend is None:
            return
        c = self.counts
        c.poll(self._publish_reading())
        if c.window_due(self.values["diagnostics_every_polls"]):
            bad = int(getattr(self.backend, "bad_frames", 0) or
                      getattr(getattr(self.backend, "parser", None), "bad_frames", 0))
            level, msg = c.close_window()
            self._pub_diag.publish(diagnostics_message(
                self.get_clock().now().to_msg(), f"{self.get_name()}: sensor",
                str(self.values["frame_id"]), level, msg,
                {"readings": c.readings, "polls": c.polls, "bad_frames": bad,
                 "backend": self.values["backend"]}))
