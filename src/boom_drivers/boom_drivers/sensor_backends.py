r"""Sensor backends of the height and cylinder sensor drivers (no ROS).

Height (distance) sensors, `DistanceBackend`:

- ``sim``: a fixed distance from the parameters (bench tests of the chain without hardware);
- ``serial``: an ASCII distance sensor on a serial line (pyserial). The protocol is the one of
  the MaxBotix HRXL-MaxSonar ultrasonic sensors' TTL/RS-232 output, chosen because it is
  public and typical: each reading is ``R`` + four decimal digits (millimetres) + CR, e.g.
  ``R1234\r`` = 1.234 m, and a fixed value (5000 on the 5 m models, 9999 on the 10 m ones)
  means no target. Laser sensors with an ASCII output differ in the framing only
  (`AsciiDistanceParser` is the piece to adapt).

Cylinder sensors (rod position and two chamber pressures), `CylinderBackend`:

- ``sim``: fixed values from the parameters;
- ``can``: one 8-byte CAN frame per sample from a sensor module (python-can): int16 position in
  10 µm, uint16 pressure A and uint16 pressure B in 10 kPa, counter, checksum. The layout is this
  project's (docs/DRIVERS.md), to be adapted to the module's DBC (`encode_cylinder_frame`,
  `decode_cylinder_frame`).

The checksum and the bus are boom_drivers.can_frames', shared with the valve backend.
"""

from __future__ import annotations

import importlib
import math
import struct
from dataclasses import dataclass
from typing import Protocol

from boom_drivers.can_frames import FrameError, checksum, open_can_bus

__all__ = [
    "CYLINDER_BACKENDS",
    "DISTANCE_BACKENDS",
    "AsciiDistanceParser",
    "CanCylinderSensor",
    "CylinderBackend",
    "CylinderReading",
    "DistanceBackend",
    "PollCounts",
    "SerialDistanceSensor",
    "SimulatedCylinder",
    "SimulatedDistance",
    "decode_cylinder_frame",
    "encode_cylinder_frame",
    "format_distance",
    "open_cylinder_backend",
    "open_distance_backend",
]

DISTANCE_BACKENDS = ("sim", "serial")
CYLINDER_BACKENDS = ("sim", "can")


class PollCounts:
    """Polls and readings of a polled sensor node, and its report over each window (no ROS).

    The node counts every poll and whether it gave a reading; every ``every`` polls it
    reports the window: OK with the count, or WARN when the window had no reading at all.
    """

    def __init__(self) -> None:
        self.polls = 0
        self.readings = 0
        self._start = (0, 0)

    def poll(self, got_reading: bool) -> None:
        """One poll of the device."""
        self.polls += 1
        if got_reading:
            self.readings += 1

    def window_due(self, every: int) -> bool:
        """Whether the window has ``every`` polls."""
        return self.polls - self._start[0] >= every

    def close_window(self) -> tuple[int, str]:
        """(level 0 OK or 1 WARN, message) of the window; the next window starts."""
        n, got = self.polls - self._start[0], self.readings - self._start[1]
        self._start = (self.polls, self.readings)
        return (1 if got == 0 else 0,
                f"{got} readings in {n} polls" + (", no reading" if got == 0 else ""))


# --- distance sensors ------------------------------------------------------------------------


class DistanceBackend(Protocol):
    """What the height_sensor node needs from a backend."""

    def read(self) -> float | None:
        """The newest distance (m; +inf = no target) since the last call, or None."""

    def close(self) -> None:
        """Release the device."""


class SimulatedDistance:
    """A fixed distance (m), read at every poll."""

    def __init__(self, distance_m: float) -> None:
        self.distance_m = float(distance_m)

    def read(self) -> float | None:
        """The configured distance (m)."""
        return self.distance_m

    def close(self) -> None:
        """Nothing to release."""


def format_distance(distance_mm: int) -> bytes:
    """One reading as the sensor sends it: b'R' + 4 digits + CR (the simulated device's side)."""
    if not 0 <= distance_mm <= 9999:
        raise ValueError(f"distance {distance_mm!r} mm: the format has 4 digits (0 to 9999)")
    return b"R%04d\r" % distance_mm


class AsciiDistanceParser:
    """Stream parser of ``R dddd CR`` readings; resynchronises on the next ``R`` after garbage.

    Args:
        no_target_mm: The value the sensor sends when it sees no target (→ +inf).
    """

    FRAME_LEN = 6

    def __init__(self, no_target_mm: int = 5000) -> None:
        self.no_target_mm = no_target_mm
        self.readings = 0
        self.bad_frames = 0
        self._buf = b""

    def feed(self, data: bytes) -> list[float]:
        """Parse `data` (any chunking); returns the complete readings in it, in m."""
        self._buf += data
        out: list[float] = []
        while True:
            start = self._buf.find(b"R")
            if start < 0:
                if self._buf:
                    self.bad_frames += 1
                self._buf = b""
                break
            if start > 0:
                self.bad_frames += 1
                self._buf = self._buf[start:]
            if len(self._buf) < self.FRAME_LEN:
                break
            frame, rest = self._buf[: self.FRAME_LEN], self._buf[self.FRAME_LEN:]
            digits = frame[1:5]
            if frame[5:6] != b"\r" or not digits.isdigit():
                self.bad_frames += 1
                self._buf = self._buf[1:]  # resynchronise on the next 'R'
                continue
            self._buf = rest
            mm = int(digits)
            self.readings += 1
            out.append(math.inf if mm == self.no_target_mm else mm / 1000.0)
        return out


class SerialDistanceSensor:
    """An ASCII distance sensor on a serial port (pyserial), read without blocking.

    Args:
        port: Device ("/dev/ttyUSB0"; a pseudo-terminal in tests).
        baud: Baud rate (the HRXL-MaxSonar: 9600).
        no_target_mm: The sensor's no-target value.

    Raises:
        OSError: The port cannot be opened (names it).
    """

    def __init__(self, port: str, baud: int, no_target_mm: int) -> None:
        # pyserial ships no type information; imported here so the sim backend needs nothing
        serial = importlib.import_module("serial")

        self.parser = AsciiDistanceParser(no_target_mm)
        try:
            self._port = serial.Serial(port, baudrate=baud, timeout=0)
        except (serial.SerialException, ValueError) as exc:
            raise OSError(f"cannot open serial port {port!r} at {baud} Bd: {exc}") from exc

    def read(self) -> float | None:
        """The newest complete reading since the last call (m, +inf = no target), or None."""
        waiting = self._port.in_waiting
        data = self._port.read(waiting) if waiting else b""
        readings = self.parser.feed(data) if data else []
        return readings[-1] if readings else None

    def fileno(self) -> int:
        """The port's file descriptor (for select / an event loop)."""
        return int(self._port.fileno())

    def close(self) -> None:
        """Close the port."""
        self._port.close()


def open_distance_backend(name: str, *, distance_m: float = 1.0, port: str = "",
                          baud: int = 9600, no_target_mm: int = 5000) -> DistanceBackend:
    """Open the distance backend `name` (one of DISTANCE_BACKENDS)."""
    if name == "sim":
        return SimulatedDistance(distance_m)
    if name == "serial":
        return SerialDistanceSensor(port, baud, no_target_mm)
    raise ValueError(f"unknown distance backend {name!r}; known: {', '.join(DISTANCE_BACKENDS)}")


# --- cylinder sensors ------------------------------------------------------------------------


@dataclass(frozen=True)
class CylinderReading:
    """Rod position (m, + extended, 0 = mid stroke) and chamber pressures (Pa)."""

    position_m: float
    pressure_a_pa: float
    pressure_b_pa: float


class CylinderBackend(Protocol):
    """What the cylinder_sensor node needs from a backend."""

    bad_frames: int

    def read(self) -> CylinderReading | None:
        """The newest sample since the last call, or None."""

    def close(self) -> None:
        """Release the device."""


class SimulatedCylinder:
    """Fixed position and pressures, read at every poll."""

    def __init__(self, reading: CylinderReading) -> None:
        self.reading = reading
        self.bad_frames = 0

    def read(self) -> CylinderReading | None:
        """The configured sample."""
        return self.reading

    def close(self) -> None:
        """Nothing to release."""


_POS_LSB_M = 1.0e-5
_P_LSB_PA = 1.0e4


def encode_cylinder_frame(can_id: int, r: CylinderReading, counter: int) -> bytes:
    """8 data bytes: int16 position [10 µm], uint16 p_A, uint16 p_B [10 kPa], counter, checksum.

    Range: position ±327.67 mm, pressures 0 to 655.35 bar.

    Raises:
        ValueError: A value that is not finite or beyond the field's range.
    """
    pos = round(r.position_m / _POS_LSB_M) if math.isfinite(r.position_m) else None
    pa = round(r.pressure_a_pa / _P_LSB_PA) if math.isfinite(r.pressure_a_pa) else None
    pb = round(r.pressure_b_pa / _P_LSB_PA) if math.isfinite(r.pressure_b_pa) else None
    if pos is None or not -32768 <= pos <= 32767:
        raise ValueError(f"position {r.position_m!r} m: must be finite within ±0.32767 m")
    for name, p in (("pressure_a_pa", pa), ("pressure_b_pa", pb)):
        if p is None or not 0 <= p <= 65535:
            raise ValueError(f"{name} of {r!r}: must be finite within 0 to 6.5535e8 Pa")
    head = struct.pack("<hHHB", pos, pa, pb, counter & 0xFF)
    return head + bytes([checksum(can_id, head)])


def decode_cylinder_frame(can_id: int, data: bytes) -> tuple[CylinderReading, int]:
    """Inverse of `encode_cylinder_frame`: (reading, counter); FrameError when malformed."""
    if len(data) != 8:
        raise FrameError(f"cylinder frame 0x{can_id:03X}: 8 data bytes expected, got {len(data)}")
    head = bytes(data[:7])
    if checksum(can_id, head) != data[7]:
        raise FrameError(f"cylinder frame 0x{can_id:03X}: checksum mismatch")
    pos, pa, pb, counter = struct.unpack("<hHHB", head)
    return CylinderReading(pos * _POS_LSB_M, pa * _P_LSB_PA, pb * _P_LSB_PA), counter


class CanCylinderSensor:
    """Cylinder frames from a sensor module on a python-can bus.

    Args:
        interface: python-can interface ("socketcan", "virtual").
        channel: Channel ("can0").
        can_id: 11-bit id of the module's frame.
    """

    def __init__(self, interface: str, channel: str, can_id: int) -> None:
        self.can_id = can_id
        self.frames = 0
        self.bad_frames = 0
        self._bus = open_can_bus(interface, channel)

    def read(self) -> CylinderReading | None:
        """Drain the bus; the newest valid sample, or None."""
        latest: CylinderReading | None = None
        msg = self._bus.recv(timeout=0.0)
        while msg is not None:
            if msg.arbitration_id == self.can_id:
                try:
                    latest, _ = decode_cylinder_frame(msg.arbitration_id, bytes(msg.data))
                    self.frames += 1
                except FrameError:
                    self.bad_frames += 1
            msg = self._bus.recv(timeout=0.0)
        return latest

    def close(self) -> None:
        """Shut the bus down."""
        self._bus.shutdown()


def open_cylinder_backend(name: str, *, reading: CylinderReading | None = None,
                          interface: str = "socketcan", channel: str = "can0",
                          can_id: int = 0x181) -> CylinderBackend:
    """Open the cylinder backend `name` (one of CYLINDER_BACKENDS)."""
    if name == "sim":
        return SimulatedCylinder(reading or CylinderReading(0.0, 0.0, 0.0))
    if name == "can":
        return CanCylinderSensor(interface, channel, can_id)
    raise ValueError(f"unknown cylinder backend {name!r}; known: {', '.join(CYLINDER_BACKENDS)}")
