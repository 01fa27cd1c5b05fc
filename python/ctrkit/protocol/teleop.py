"""The network master protocol in Python (docs/teleop-protocol.md): what a master
device driver sends (pose packets) and receives (feedback packets).

A master picks a random session id at each start (:func:`new_session`) and puts
it in every pose packet; the slave follows one session at a time and answers
with feedback packets carrying the same session."""

from __future__ import annotations

import secrets
import struct
import zlib

from .. import _core
from ..errors import PacketError

__all__ = ["FEEDBACK_SIZE", "POSE_SIZE", "decode_feedback", "encode_pose", "new_session"]

# The protocol's constants, from the C++ definition (control/teleop_protocol.hpp).
_P = _core.TELEOP_PROTOCOL
MAGIC = _P["magic"]
VERSION = _P["version"]
POSE, FEEDBACK = _P["type_pose"], _P["type_feedback"]
POSE_SIZE, FEEDBACK_SIZE = _P["pose_size"], _P["feedback_size"]
_POSE = struct.Struct("<IBBHIIQ3d3dI")       # ... then the CRC
_FEEDBACK = struct.Struct("<IBBHIIQ3d3dII4x")  # ... then the CRC
assert _POSE.size + 4 == POSE_SIZE and _FEEDBACK.size + 4 == FEEDBACK_SIZE


def new_session() -> int:
    """A random non-zero 32-bit session id (a new one at each master start)."""
    while True:
        s = secrets.randbits(32)
        if s:
            return s


def encode_pose(sequence: int, position, tangent, timestamp_ns: int = 0, clutch: bool = False, *,
                session: int) -> bytes:
    """A pose packet of `session` (non-zero; see new_session())."""
    if not 0 < session <= 0xFFFFFFFF:
        raise PacketError(f"session must be in [1, 2^32 - 1], got {session}")
    body = _POSE.pack(MAGIC, VERSION, POSE, 0, sequence & 0xFFFFFFFF, 1 if clutch else 0, timestamp_ns,
                      *map(float, position), *map(float, tangent), session)
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def decode_feedback(data: bytes) -> dict:
    """A feedback packet as a dict; PacketError (a ValueError) naming the problem otherwise."""
    if len(data) != FEEDBACK_SIZE:
        raise PacketError(f"feedback packet must be {FEEDBACK_SIZE} bytes, got {len(data)}")
    if struct.unpack_from("<I", data, FEEDBACK_SIZE - 4)[0] != zlib.crc32(data[:-4]) & 0xFFFFFFFF:
        raise PacketError("feedback packet checksum mismatch")
    magic, version, kind, _, seq, status, ts, f0, f1, f2, s0, s1, s2, cycles, session = _FEEDBACK.unpack_from(data)
    if magic != MAGIC or version != VERSION or kind != FEEDBACK:
        raise PacketError("not a ctrkit feedback packet (version 2)")
    return {"session": session, "sequence": seq, "status": status, "timestamp_ns": ts, "force": (f0, f1, f2),
            "slave_position": (s0, s1, s2), "cycles": cycles}
