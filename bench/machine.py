"""What the benchmarks read from the machine: its facts, /proc counters and an absolute sleep.

- ``facts()``: the machine a result is measured on (CPU model and count, the CPUs this process
  may use, memory, kernel, Python and the ROS 2 wheels' versions, load average, the git commit
  of the tree), written into every result file.
- ``proc_cpu_s``, ``proc_mem_mb``, ``proc_wakes``, ``machine_busy``, ``load_avg``: /proc
  counters of another process or the whole machine, for what a benchmark cannot time itself.
- ``sleep_until_ns``: ``clock_nanosleep`` to an absolute CLOCK_MONOTONIC deadline (the GIL
  released), the schedule of the sleep-loop floor and the load generator.

Linux only (/proc, clock_nanosleep), as the benchmarks are.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
"""The repository (bench/ is at its top level)."""

__all__ = ["ROOT", "facts", "load_avg", "machine_busy", "proc_cpu_s", "proc_mem_mb",
           "proc_wakes", "sleep_until_ns"]

_CLOCK_MONOTONIC, _TIMER_ABSTIME = 1, 1


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


_libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
_nanosleep = _libc.clock_nanosleep
_nanosleep.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(_Timespec), ctypes.c_void_p]
_nanosleep.restype = ctypes.c_int


def sleep_until_ns(deadline_ns: int) -> None:
    """Sleep until CLOCK_MONOTONIC (``time.monotonic_ns``) reaches ``deadline_ns``.

    A signal does not cut the sleep short (it sleeps on to the same deadline); any other
    failure of clock_nanosleep raises OSError.
    """
    ts = _Timespec(deadline_ns // 1_000_000_000, deadline_ns % 1_000_000_000)
    while True:
        rc = _nanosleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, ctypes.byref(ts), None)
        if rc == 0:
            return
        if rc != errno.EINTR:
            raise OSError(rc, f"clock_nanosleep failed: {os.strerror(rc)}")


def proc_cpu_s(pid: int) -> float:
    """User + system CPU time (s) process ``pid`` has used so far (/proc/<pid>/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def proc_mem_mb(pid: int, key: str = "VmRSS") -> float:
    """A memory line of /proc/<pid>/status in MB (``VmRSS``, ``VmHWM``: the peak); NaN if absent."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def proc_wakes(pid: int) -> int:
    """Voluntary context switches of all threads of process ``pid`` so far (/proc).

    Each is a wait the thread woke from (a message, a timer, a lock).
    """
    total = 0
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            for line in (task / "status").read_text().splitlines():
                if line.startswith("voluntary_ctxt_switches:"):
                    total += int(line.split()[1])
        except FileNotFoundError:  # a thread that ended meanwhile
            continue
    return total


def machine_busy() -> tuple[float, float]:
    """(busy, total) jiffies of all CPUs so far (/proc/stat); idle and iowait are not busy."""
    f = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    return float(sum(f) - f[3] - f[4]), float(sum(f))


def load_avg() -> str:
    """The 1, 5 and 15 minute load averages, as /proc/loadavg gives them."""
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def _first_line(path: str, prefix: str) -> str:
    try:
        for line in Path(path).read_text().splitlines():
            if line.startswith(prefix):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def _git(*args: str) -> str:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                             timeout=10, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return ""


def facts() -> dict[str, Any]:
    """The machine and tree a result is measured on (see the module docstring)."""
    mem_kb = _first_line("/proc/meminfo", "MemTotal").split()
    commit = _git("rev-parse", "HEAD")
    return {
        "cpu_model": _first_line("/proc/cpuinfo", "model name"),
        "cpu_count": os.cpu_count(),
        "cpus_allowed": sorted(os.sched_getaffinity(0)),
        "memory_gb": round(int(mem_kb[0]) / 2**20, 1) if mem_kb else None,
        "kernel": f"{platform.system()} {platform.release()} {platform.machine()}",
        "virtual_machine": "hypervisor" in _first_line("/proc/cpuinfo", "flags").split(),
        "python": platform.python_version(),
        "python_executable": sys.executable,
        "rclpy": _version("rclpy"),
        "numpy": _version("numpy"),
        "load_avg": load_avg(),
        "git_commit": commit,
        "git_tree_modified": bool(_git("status", "--porcelain", "--untracked-files=no"))
        if commit else None,
    }
