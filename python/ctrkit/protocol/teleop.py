"""The network master protocol in Python (docs/teleop-protocol.md): what a master
device driver sends (pose packets) and receives (feedback packets)."""

from __future__ import annotations

import struct
import zlib

from ..errors import PacketError

__all__ = ["FEEDBACK_SIZE", "POSE_SIZE", "decode_feedback", "encode_pose"]

MAGIC = 0x50525443
VERSION = 1
POSE, FEEDBACK = 1, 2
POSE_SIZE, FEEDBACK_SIZE = 80, 88
_POSE = struct.Struct("<IBBHIIQ3d3d4x")       # ... then the CRC
_FEEDBACK = struct.Struct("<IBBHIIQ3d3dI8x")  # ... then the CRC


def encode_pose(sequence: int, position, tangent, timestamp_ns: int = 0, clutch: bool = False) -> bytes:
    """A pose packet (docs/teleop-protocol.md): position m, tangent, with its CRC-32."""
    body = _POSE.pack(MAGIC, VERSION, POSE, 0, sequence & 0xFFFFFFFF, 1 if clutch else 0, timestamp_ns,
                      *map(float, position), *map(float, tangent))
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def decode_feedback(data: bytes) -> dict:
    """A feedback packet as a dict; PacketError (a ValueError) naming the problem otherwise."""
    if len(data) != FEEDBACK_SIZE:
        raise PacketError(f"feedback packet must be {FEEDBACK_SIZE} bytes, got {len(data)}")
    if struct.unpack_from("<I", data, FEEDBACK_SIZE - 4)[0] != zlib.crc32(data[:-4]) & 0xFFFFFFFF:
        raise PacketError("feedback packet checksum mismatch")
    magic, version, kind, _, seq, status, ts, f0, f1, f2, s0, s1, s2, cycles = _FEEDBACK.unpack_from(data)
    if magic != MAGIC or version != VERSION or kind != FEEDBACK:
        raise PacketError("not a ctrkit feedback packet")
    return {"sequence": seq, "status": status, "timestamp_ns": ts, "force": (f0, f1, f2),
            "slave_position": (s0, s1, s2), "cycles": cycles}
