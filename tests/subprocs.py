"""A node started as a child process, stopped by a signal once a probe sees it ready."""

from __future__ import annotations

import subprocess
from collections.abc import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


def stop_when_ready(proc: subprocess.Popen[str], domain: int,
                    ready: Callable[[Node], Callable[[], bool]], sig: int,
                    max_spins: int = 1200) -> tuple[str, str]:
    """Spin a probe node on ``domain`` until ``ready(probe)()`` holds, then send ``sig``.

    Bounded: at most ``max_spins`` spins of 0.1 s. Fails (with the child's output) if the child
    ended first or was not ready. Returns the child's (stdout, stderr) after it exited; kills
    it if the test fails on the way.
    """
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        probe = rclpy.create_node("subprocess_probe", context=ctx)
        done = ready(probe)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(probe)
        for _ in range(max_spins):
            if proc.poll() is not None or done():
                break
            ex.spin_once(timeout_sec=0.1)
        ok = done()
        assert proc.poll() is None and ok, proc.communicate(timeout=60)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
        probe.destroy_node()
        return out, err
    finally:
        rclpy.try_shutdown(context=ctx)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
