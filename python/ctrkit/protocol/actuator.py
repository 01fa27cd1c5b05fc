"""The actuator protocol in Python (docs/actuator-protocol.md): what a motor
driver process sends (state packets) and receives (command packets)."""

from __future__ import annotations

import math
import struct
import zlib

__all__ = ["PACKET_SIZE", "decode_command", "encode_state"]

MAGIC = 0x41525443
VERSION = 1
STATE, COMMAND = 1, 2
PACKET_SIZE = 304
MAX_JOINTS = 16
STATE_FAULT = 1
COMMAND_HOLD = 1
_HEADER = struct.Struct("<IBBBBIIIIQ")  # magic, version, type, joints, 0, session, sequence, flags, echo, timestamp
_BODY = struct.Struct("<16d16ddI")      # positions/q_desired, velocities/accelerations, dt, reserved


def encode_state(session: int, sequence: int, position, velocity, timestamp_ns: int = 0, fault: bool = False,
                 command_sequence: int = 0) -> bytes:
    """A state packet (what a motor driver sends): joint positions (rad, m) and velocities, CRC-32 appended; ValueError for a wrong joint count."""
    n = len(position)
    if not 0 < n <= MAX_JOINTS or len(velocity) != n:
        raise ValueError(f"need 1 to {MAX_JOINTS} positions and as many velocities")
    pad = [0.0] * (MAX_JOINTS - n)
    body = _HEADER.pack(MAGIC, VERSION, STATE, n, 0, session, sequence & 0xFFFFFFFF, STATE_FAULT if fault else 0,
                        command_sequence & 0xFFFFFFFF, timestamp_ns) + \
        _BODY.pack(*map(float, position), *pad, *map(float, velocity), *pad, 0.0, 0)
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def decode_command(data: bytes, num_joints: int) -> dict:
    """A command packet as a dict; ValueError naming the problem otherwise."""
    if len(data) != PACKET_SIZE:
        raise ValueError(f"command packet must be {PACKET_SIZE} bytes, got {len(data)}")
    if struct.unpack_from("<I", data, PACKET_SIZE - 4)[0] != zlib.crc32(data[:-4]) & 0xFFFFFFFF:
        raise ValueError("command packet checksum mismatch")
    magic, version, kind, n, zero, session, seq, flags, safety, ts = _HEADER.unpack_from(data)
    if magic != MAGIC or version != VERSION or kind != COMMAND or zero != 0:
        raise ValueError("not a ctrkit actuator command packet (version 1)")
    if n != num_joints:
        raise ValueError(f"command packet for {n} joints, the driver has {num_joints}")
    values = _BODY.unpack_from(data, _HEADER.size)
    q, a, dt = values[:n], values[16:16 + n], values[32]
    if not all(math.isfinite(v) for v in (*q, *a, dt)):
        raise ValueError("command packet with non-finite values")
    return {"session": session, "sequence": seq, "hold": bool(flags & COMMAND_HOLD), "safety": safety,
            "timestamp_ns": ts, "q_desired": q, "acceleration": a, "dt": dt}
