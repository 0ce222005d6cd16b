"""Authenticated links to the actuator: a sequence counter and a MAC tag on every message.

Pure Python (the standard library's ``hashlib``; no ROS). Every message that can move the valve
(the controller's command, the standby's, the mux's choice, the operator's manual command, and
upstream of them the roll estimate, the cylinder setpoint and the cylinder state the chain
computes them from) carries two fields beside its data: ``sequence`` (uint64) and ``tag``
(uint64). The sender (`Signer`) sets the sequence to ``max(previous + 1, CLOCK_MONOTONIC in
ns)`` and the tag to the 64-bit keyed BLAKE2b MAC (RFC 7693) over the link's name, the sequence, the
stamp and the data, keyed with the installation's key file. The receiver (`Verifier`) accepts
a message only when

- its tag is the MAC of what it carries (a node without the key cannot make one);
- its sequence is above the last accepted one (a recorded message cannot be sent again);
- its sequence, read as the sender's monotonic time, is within ``max_age_ns`` of the
  receiver's own monotonic clock (a message held back and sent later is stale).

This is the protection profile of AUTOSAR SecOC / E2E (counter, freshness value, truncated
MAC) for links inside one computer: CLOCK_MONOTONIC is one clock for every process of a boot,
so the freshness check needs no synchronisation; a link between two computers needs a
freshness value both sides agree on (docs/SECURITY.md). A restarted sender goes on above its
last sequence, because the monotonic clock does.

The key file (`load_key`): a regular file, not a symbolic link, readable by its owner only
(mode 0600 or stricter), holding 64 hexadecimal digits (32 bytes) and an optional newline;
`write_key` makes one (``boom-params keygen PATH``).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
import struct
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from boom_ros_toolkit.schema import Param

__all__ = [
    "DEFAULT_MAX_AGE_S",
    "KEY_BYTES",
    "KEY_FILE_PARAM",
    "LINKS",
    "InputLinks",
    "LinkCounters",
    "LinkKeys",
    "Signer",
    "Verifier",
    "load_key",
    "sign_message",
    "sign_valve_command",
    "signed_again",
    "valve_payload",
    "verify_message",
    "verify_valve_command",
    "write_key",
]

KEY_BYTES = 32
"""Key length: 256 bits (keyed BLAKE2b takes keys of up to 64 bytes, RFC 7693 section 2.5)."""
TAG_BYTES = 8
"""The tag: keyed BLAKE2b with a 64-bit output (RFC 7693: the output length is a parameter of
the hash, and BLAKE2 in keyed mode is a MAC by itself, without HMAC's two passes). Forging one
by guessing takes 2^63 tries on average, against a link of 2000 messages a second; SecOC on CAN
commonly carries 24 to 64 bits. BLAKE2b rather than HMAC-SHA256 for speed: 0.9 against 5.2 us
a message here (about ten messages a control period are signed or checked in the graph)."""
DEFAULT_MAX_AGE_S = 0.5
"""Freshness bound of a message's sequence against the receiver's monotonic clock: 1000
control periods of 0.5 ms, above any delay of the chain that still gives a useful command
(the valve watchdog nulls the valve long before), below what a replay attack needs to matter."""
LINKS = ("valve_command", "valve_manual", "valve_applied", "roll_estimate",
         "cylinder_setpoint", "cylinder_state")
"""The authenticated links: the controller-side command (controller, standby, mux output),
the operator's manual command in override, what the driver applied (in simulation that
message is the valve: the plant moves the spool with it), and the chain's inputs: the roll
estimate (estimator to setpoint generator), the cylinder setpoint (to the controller) and the
cylinder state (the cylinder sensor's driver, or the simulated plant, to the setpoint
generator, the controller and the valve driver's stroke limits). The name is hashed with the
message, so a tag made for one link is refused on the others. The height sensors' Range
messages have no fields for a tag: the estimator's health checks are their guard
(docs/SECURITY.md)."""

KEY_FILE_PARAM = Param(
    "link_key_file", "",
    "The installation's key file of the authenticated valve links (docs/SECURITY.md; make one "
    "with `boom-params keygen PATH`, mode 0600); '' = links without a key: commands are "
    "taken from any node on the domain, which the node reports at start and in its "
    "diagnostics (boom_graph always gives its nodes a key)", read_only=True)
"""The ``link_key_file`` parameter of every node on an authenticated link."""

_HEADER = struct.Struct("<Qq")
_VALVE = struct.Struct("<d??")


def valve_payload(voltage_v: float, saturated: bool, enabled: bool) -> bytes:
    """The authenticated data of a boom_msgs/ValveCommand (its header stamp is added apart)."""
    return _VALVE.pack(float(voltage_v), bool(saturated), bool(enabled))


def _check_key_file(path: Path) -> None:
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such key file; make one with `boom-params keygen "
                         f"{path}`") from None
    except OSError as exc:
        raise ValueError(f"{path}: key file not readable ({exc.strerror})") from None
    if stat.S_ISLNK(st.st_mode):
        raise ValueError(f"{path}: the key file is a symbolic link; it must be a regular file")
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path}: the key file is not a regular file")
    if st.st_mode & 0o077:
        raise ValueError(f"{path}: the key file's mode is {stat.S_IMODE(st.st_mode):04o}; it "
                         "must be readable by its owner only (chmod 600)")


def load_key(path: str | Path) -> bytes:
    """The 32-byte key of a key file (module docstring); ValueError naming what is wrong.

    The message never shows the file's content.
    """
    p = Path(path)
    _check_key_file(p)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NOFOLLOW)
        with os.fdopen(fd, "rb") as f:
            raw = f.read(2 * KEY_BYTES + 2)
    except OSError as exc:
        raise ValueError(f"{p}: key file not readable ({exc.strerror})") from None
    text = raw.rstrip(b"\n")
    try:
        key = bytes.fromhex(text.decode("ascii"))
    except (UnicodeDecodeError, ValueError):
        key = b""
    if len(key) != KEY_BYTES or len(text) != 2 * KEY_BYTES:
        raise ValueError(f"{p}: not a key file; it must hold {2 * KEY_BYTES} hexadecimal "
                         "digits and an optional newline")
    return key


def write_key(path: str | Path) -> Path:
    """Make a new key file (mode 0600) with a random key; never replaces an existing file.

    Raises:
        FileExistsError: Something is there already (a file or a link).
        OSError: The folder is missing or not writable.
    """
    p = Path(path)
    fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(secrets.token_hex(KEY_BYTES) + "\n")
    return p


def _mac(key: bytes) -> Any:
    """The keyed BLAKE2b state of ``key``, copied for every message (`_tag`)."""
    return hashlib.blake2b(key=key, digest_size=TAG_BYTES)


def _tag(mac: Any, link: bytes, sequence: int, stamp_ns: int, payload: bytes) -> int:
    h = mac.copy()
    h.update(link + _HEADER.pack(sequence, stamp_ns) + payload)
    return int.from_bytes(h.digest(), "big")


def _link_name(link: str) -> bytes:
    if link not in LINKS:
        raise ValueError(f"link = {link!r}: must be one of {', '.join(LINKS)}")
    return link.encode() + b"\0"


class Signer:
    """The sending end of a link: `sign` gives a message's (sequence, tag).

    Args:
        key: The installation's key (`load_key`).
        link: One of `LINKS`.
        clock_ns: The monotonic clock (ns); tests give their own.
    """

    def __init__(self, key: bytes, link: str, clock_ns: object = None) -> None:
        self._mac = _mac(bytes(key))
        self.link = link
        self._link = _link_name(link)
        self._clock = clock_ns if callable(clock_ns) else time.monotonic_ns
        self._last = 0

    def sign(self, stamp_ns: int, payload: bytes) -> tuple[int, int]:
        """(sequence, tag) of a message stamped ``stamp_ns`` carrying ``payload``."""
        seq = self._last = max(self._last + 1, int(self._clock()))
        return seq, _tag(self._mac, self._link, seq, stamp_ns, payload)


@dataclass
class LinkCounters:
    """What a `Verifier` refused, by reason, since start."""

    accepted: int = 0
    bad_tag: int = 0
    replayed: int = 0
    stale: int = 0

    @property
    def refused(self) -> int:
        """All refused messages."""
        return self.bad_tag + self.replayed + self.stale


class Verifier:
    """The receiving end of a link: `check` accepts or names why not.

    Args:
        key: The installation's key (`load_key`).
        link: One of `LINKS`.
        max_age_ns: Freshness bound of a sequence against the monotonic clock (ns).
        clock_ns: The monotonic clock (ns); tests give their own.
    """

    def __init__(self, key: bytes, link: str, max_age_ns: int = round(DEFAULT_MAX_AGE_S * 1e9),
                 clock_ns: object = None) -> None:
        if max_age_ns <= 0:
            raise ValueError(f"max_age_ns = {max_age_ns!r}: must be > 0")
        self._mac = _mac(bytes(key))
        self.link = link
        self._link = _link_name(link)
        self._clock = clock_ns if callable(clock_ns) else time.monotonic_ns
        self.max_age_ns = int(max_age_ns)
        self.last_sequence = 0
        self.counters = LinkCounters()

    def check(self, sequence: int, tag: int, stamp_ns: int, payload: bytes) -> str | None:
        """None when the message is authentic and fresh, else why not.

        Why not: ``bad tag``, ``replayed`` (sequence not above the last), ``stale``. An
        accepted message's sequence becomes the last one.
        """
        c = self.counters
        if not hmac.compare_digest(
                _tag(self._mac, self._link, sequence, stamp_ns, payload).to_bytes(8, "big"),
                (tag & 0xFFFF_FFFF_FFFF_FFFF).to_bytes(8, "big")):
            c.bad_tag += 1
            return "bad tag"
        if sequence <= self.last_sequence:
            c.replayed += 1
            return "replayed"
        if abs(int(self._clock()) - sequence) > self.max_age_ns:
            c.stale += 1
            return "stale"
        self.last_sequence = sequence
        c.accepted += 1
        return None


def _stamp_ns(msg: Any) -> int:
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def _valve_data(msg: Any) -> bytes:
    v = msg.voltage_v
    # a non-finite voltage is hashed as its bit pattern (the driver refuses it anyway)
    return _VALVE.pack(v if isinstance(v, float) else float(v), bool(msg.saturated),
                       bool(msg.enabled))


_STATE = struct.Struct("<ddddd")
_SETPOINT = struct.Struct("<dddd?")
_ROLL = struct.Struct("<dd?dIIII")


def _state_data(msg: Any) -> bytes:
    return _STATE.pack(float(msg.position_m), float(msg.velocity_m_s), float(msg.pressure_a_pa),
                       float(msg.pressure_b_pa), float(msg.load_pressure_pa))


def _setpoint_data(msg: Any) -> bytes:
    return _SETPOINT.pack(float(msg.position_m), float(msg.velocity_m_s),
                          float(msg.acceleration_m_s2), float(msg.jerk_m_s3), bool(msg.valid))


def _roll_data(msg: Any) -> bytes:
    h, y = [float(v) for v in msg.heights_m], [float(v) for v in msg.sensor_positions_m]
    ok, st = [bool(v) for v in msg.sensor_valid], [int(v) for v in msg.sensor_status]
    # the arrays' lengths first, so that no two messages hash the same bytes
    return (_ROLL.pack(float(msg.roll_rad), float(msg.roll_rate_rad_s), bool(msg.valid),
                       float(msg.held_for_s), len(h), len(y), len(ok), len(st))
            + struct.pack(f"<{len(h)}d{len(y)}d{len(ok)}?{len(st)}B", *h, *y, *ok, *st))


_DATA = {"valve_command": _valve_data, "valve_manual": _valve_data,
         "valve_applied": _valve_data, "roll_estimate": _roll_data,
         "cylinder_setpoint": _setpoint_data, "cylinder_state": _state_data}
"""Per link, the authenticated data of its message (its header stamp is added apart)."""


def sign_message(signer: Signer | None, msg: Any) -> Any:
    """Set ``msg.sequence`` and ``msg.tag`` for the signer's link; returns ``msg``.

    A no-op without a signer (an unauthenticated link). Call it after every other field.
    """
    if signer is not None:
        msg.sequence, msg.tag = signer.sign(_stamp_ns(msg), _DATA[signer.link](msg))
    return msg


def signed_again(signer: Signer | None, msg: Any) -> Any:
    """``msg`` to send once more: without a signer itself, else a copy under a new sequence.

    A receiver refuses a sequence it has taken, so a repeat needs a new one; the copy (a
    ROS message's fields, shallow) leaves the message already sent unchanged, as the
    in-process bus requires (boom_ros_toolkit.ros_intra).
    """
    if signer is None:
        return msg
    fields = type(msg).get_fields_and_field_types()
    return sign_message(signer, type(msg)(**{f: getattr(msg, f) for f in fields}))


def verify_message(verifier: Verifier | None, msg: Any) -> str | None:
    """`Verifier.check` of a message of the verifier's link; None (accepted) without one."""
    if verifier is None:
        return None
    return verifier.check(int(msg.sequence), int(msg.tag), _stamp_ns(msg),
                          _DATA[verifier.link](msg))


def sign_valve_command(signer: Signer | None, msg: Any) -> Any:
    """`sign_message` of a boom_msgs/ValveCommand."""
    return sign_message(signer, msg)


def verify_valve_command(verifier: Verifier | None, msg: Any) -> str | None:
    """`verify_message` of a boom_msgs/ValveCommand."""
    return verify_message(verifier, msg)


class InputLinks:
    """A node's authenticated inputs: by input name, the link it comes on and its verifier.

    `accept` checks a message (`verify_message`), counts what it refuses and tells ``log``
    about the 1st, 10th, 100th, ... refusal of each input. Without a key every message is
    accepted and every count stays 0.

    Args:
        keys: The node's `LinkKeys`.
        inputs: Input name (as the node's diagnostics call it) to link name (`LINKS`).
        log: Where a refusal is said (the node's error log).
    """

    def __init__(self, keys: LinkKeys, inputs: Mapping[str, str],
                 log: Callable[[str], Any]) -> None:
        self.verifiers = {name: keys.verifier(link) for name, link in inputs.items()}
        self.counters = {name: v.counters if v is not None else LinkCounters()
                         for name, v in self.verifiers.items()}
        self._log = log

    def accept(self, name: str, msg: Any) -> bool:
        """True when ``msg`` on input ``name`` is authentic and fresh (or there is no key)."""
        why = verify_message(self.verifiers[name], msg)
        if why is None:
            return True
        n = self.counters[name].refused
        if str(n).rstrip("0") == "1":  # the 1st, 10th, 100th, ...
            self._log(f"refused {name} message #{n} (sequence {msg.sequence}): {why}; only "
                      "the holder of the link key sends it (docs/SECURITY.md)")
        return False

    def report(self, values: dict[str, Any]) -> None:
        """Add ``refused_<input>`` counts to a diagnostics value map."""
        for name, c in self.counters.items():
            values[f"refused_{name}"] = c.refused


class LinkKeys:
    """The signers and verifiers a node needs, from its ``link_key_file`` parameter.

    Args:
        key_file: Path of the installation's key file; '' for links without a key (every
            signer and verifier is then None: messages go out untagged and are taken as they
            come, which the node reports).
        max_age_s: Freshness bound of the verifiers (s).
    """

    def __init__(self, key_file: str, max_age_s: float = DEFAULT_MAX_AGE_S) -> None:
        self.key_file = key_file
        self._key = load_key(key_file) if key_file else None
        self._max_age_ns = round(max_age_s * 1e9)

    @property
    def authenticated(self) -> bool:
        """True when the node has a key."""
        return self._key is not None

    def signer(self, link: str) -> Signer | None:
        """A signer of ``link``, or None without a key."""
        return None if self._key is None else Signer(self._key, link)

    def verifier(self, link: str) -> Verifier | None:
        """A verifier of ``link``, or None without a key."""
        return None if self._key is None else Verifier(self._key, link, self._max_age_ns)
