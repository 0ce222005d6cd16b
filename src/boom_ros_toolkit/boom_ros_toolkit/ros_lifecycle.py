"""Lifecycle helpers shared by the managed (lifecycle) nodes: the drivers and the valve."""

from __future__ import annotations

from typing import Any

from rclpy.lifecycle import LifecycleNode

__all__ = ["guard_change_state"]


def guard_change_state(node: LifecycleNode) -> None:
    """Answer an impossible ~/change_state request with success = false.

    Every lifecycle node of this project calls it after its super().__init__. rclpy 7.1.6's
    lifecycle service lets the RCLError of a transition that does not exist in the current
    state (activate from unconfigured) escape into the executor, which would end the node's
    spin; here it is refused with a warning instead.
    """
    service = getattr(node, "_service_change_state", None)
    if service is None:
        return
    handle = service.callback

    def guarded(request: Any, response: Any) -> Any:
        try:
            return handle(request, response)
        except RuntimeError as exc:  # rclpy's RCLError
            node.get_logger().warning(
                f"change_state: transition id {request.transition.id} "
                f"{request.transition.label!r} refused: {str(exc).split(',')[0]}")
            response.success = False
            return response

    service.callback = guarded
