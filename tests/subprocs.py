"""A node started as a child process, stopped by a signal once a probe sees it ready."""

from __future__ import annotations

import os
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

_RANGE = "ROS_AUTOMATIC_DISCOVERY_RANGE"


def start(cmd: Sequence[str], log_dir: Path, cwd: Path, **env: str) -> subprocess.Popen[bytes]:
    """Start ``cmd`` with its output in ``log_dir``/out.log and err.log (files, not pipes: a
    chatty child cannot block on a full pipe) and discovery on this host only."""
    full_env = dict(os.environ, **{_RANGE: "LOCALHOST"}, **env)
    with open(log_dir / "out.log", "wb") as out, open(log_dir / "err.log", "wb") as err:
        return subprocess.Popen(list(cmd), env=full_env, cwd=cwd, stdout=out, stderr=err)


def logs(log_dir: Path) -> tuple[str, str]:
    """The child's (stdout, stderr) so far."""
    return ((log_dir / "out.log").read_text(errors="replace"),
            (log_dir / "err.log").read_text(errors="replace"))


def stop_when_ready(proc: subprocess.Popen[bytes], log_dir: Path, domain: int,
                    ready: Callable[[Node], Callable[[], bool]], sig: int,
                    max_spins: int = 1200) -> tuple[str, str]:
    """Spin a probe node on ``domain`` until ``ready(probe)()`` holds, then send ``sig``.

    Bounded: at most ``max_spins`` spins of 0.1 s. Fails (with the child's output) if the child
    ended first or was not ready. Returns the child's (stdout, stderr) once it exited (at most
    120 s); kills it if the test fails on the way.
    """
    ctx = rclpy.Context()
    saved = os.environ.get(_RANGE)
    os.environ[_RANGE] = "LOCALHOST"  # as the child: the probe's participant is made now
    try:
        rclpy.init(context=ctx, domain_id=domain)
    finally:
        if saved is None:
            del os.environ[_RANGE]
        else:
            os.environ[_RANGE] = saved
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
        assert proc.poll() is None and ok, logs(log_dir)
        proc.send_signal(sig)
        proc.wait(timeout=120)
        probe.destroy_node()
        return logs(log_dir)
    finally:
        rclpy.try_shutdown(context=ctx)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
