"""The wire format of the real-time loop: one fixed-size, checksummed UDP datagram per message.

Every message is :data:`SIZE` = 56 bytes, little-endian, packed with :mod:`struct`
(``docs/hil.md`` has the table)::

    offset  size  field     type     meaning
    0       2     magic     2 bytes  b"HM"
    2       1     version   uint8    VERSION (1)
    3       1     kind      uint8    HELLO, MEASUREMENT, CONTROL or STOP
    4       4     session   uint32   digest of the run both sides must agree on (:func:`session_of`)
    8       4     seq       uint32   the sender's packet counter, +1 per packet sent
    12      4     k         uint32   sample index
    16      8     t         float64  sample time t_k = t0 + k Ts [s]
    24      8     a         float64  MEASUREMENT: x;  CONTROL: u;  STOP: status code
    32      8     b         float64  MEASUREMENT: x';  CONTROL: the controller's compute time [s]
    40      8     c         float64  MEASUREMENT: u_prev, the actuator limiter's output at the previous sample
    48      4     flags     uint32   MEASUREMENT: FLAG_FALLBACK when u_prev was the fallback
    52      4     crc       uint32   zlib.crc32 of bytes 0..51

A datagram of another size, a wrong checksum, magic, version or kind raises :class:`ProtocolError`
naming which; the receivers count each reason and drop the datagram (they never act on a corrupt one).
"""

from __future__ import annotations

import enum
import struct
import zlib
from typing import NamedTuple

__all__ = [
    "VERSION", "MAGIC", "SIZE", "Kind", "Packet", "ProtocolError", "encode", "decode", "session_of",
    "FLAG_FALLBACK", "REJECT_REASONS", "accept",
]  # fmt: skip

MAGIC = b"HM"
VERSION = 1
#: MEASUREMENT flag: the control applied over the previous period was the fallback, not the controller's.
FLAG_FALLBACK = 1

_BODY = struct.Struct("<2sBBIIIddddI")
_CRC = struct.Struct("<I")
#: Size of every datagram [bytes].
SIZE = _BODY.size + _CRC.size


class Kind(enum.IntEnum):
    """What a datagram is."""

    HELLO = 1  #: controller -> plant: "I am here" (repeated until the first measurement)
    MEASUREMENT = 2  #: plant -> controller: the state at t_k and the control applied over the last period
    CONTROL = 3  #: controller -> plant: the control for sample k
    STOP = 4  #: plant -> controller: the run is over (a = status code, 0 ok)


class Packet(NamedTuple):
    """One decoded datagram (see the module docstring for the meaning of ``a``, ``b``, ``c`` per kind)."""

    kind: Kind
    session: int
    seq: int
    k: int
    t: float
    a: float = 0.0
    b: float = 0.0
    c: float = 0.0
    flags: int = 0


class ProtocolError(ValueError):
    """A datagram that is not a valid message; ``reason`` is one of ``size``, ``checksum``, ``magic``,
    ``version``, ``kind``."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


def encode(p: Packet) -> bytes:
    """The 56-byte datagram of ``p`` with its checksum."""
    body = _BODY.pack(MAGIC, VERSION, int(p.kind), p.session, p.seq, p.k, p.t, p.a, p.b, p.c, p.flags)
    return body + _CRC.pack(zlib.crc32(body))


def decode(data: bytes) -> Packet:
    """Check and unpack one datagram; raise :class:`ProtocolError` when it is not a valid message.

    The checksum is checked first, so a corrupted header is reported as ``checksum``, not as a bad field.
    """
    if len(data) != SIZE:
        raise ProtocolError("size", f"{len(data)} bytes, expected {SIZE}")
    body = data[: _BODY.size]
    (crc,) = _CRC.unpack_from(data, _BODY.size)
    if zlib.crc32(body) != crc:
        raise ProtocolError("checksum", f"crc32 {zlib.crc32(body):#010x} != {crc:#010x}")
    magic, version, kind, session, seq, k, t, a, b, c, flags = _BODY.unpack(body)
    if magic != MAGIC:
        raise ProtocolError("magic", repr(magic))
    if version != VERSION:
        raise ProtocolError("version", f"{version}, expected {VERSION}")
    try:
        kind = Kind(kind)
    except ValueError:
        raise ProtocolError("kind", str(kind)) from None
    return Packet(kind, session, seq, k, t, a, b, c, flags)


#: Why a datagram is dropped: :class:`ProtocolError`'s reasons, another session or sender, a stale sequence.
REJECT_REASONS = ("size", "checksum", "magic", "version", "kind", "foreign", "out_of_order")


def accept(
    data: bytes, addr: tuple[str, int], session: int, peer: tuple[str, int] | None, rejected: dict[str, int]
) -> Packet | None:
    """The packet in ``data`` if it is valid and of ``session`` (and from ``peer``, when given); otherwise
    count the reason in ``rejected`` (keys :data:`REJECT_REASONS`) and return None. The one receive rule of
    both sides of the loop."""
    try:
        p = decode(data)
    except ProtocolError as err:
        rejected[err.reason] += 1
        return None
    if p.session != session or (peer is not None and addr != peer):
        rejected["foreign"] += 1
        return None
    return p


def session_of(name: str, controller: str, t0: float, Ts: float, n_steps: int) -> int:
    """The session digest: crc32 of what both sides must share (scenario and controller names, start,
    period, length).

    A datagram of another session (a controller started on another scenario or as another of its
    controllers, or a stray sender) is counted as ``foreign`` and dropped.
    """
    return zlib.crc32(f"{name}|{controller}|{float(t0)!r}|{float(Ts)!r}|{int(n_steps)}".encode())
