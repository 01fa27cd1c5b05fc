"""The actuator protocol in Python (docs/actuator-protocol.md): what a motor
driver process sends (state packets) and receives (command packets)."""

from __future__ import annotations

import math
import struct
import zlib

from .. import _core

__all__ = ["PACKET_SIZE", "decode_command", "encode_state"]

# The protocol's constants, from the C++ definition (control/actuator_protocol.hpp).
_P = _core.ACTUATOR_PROTOCOL
MAGIC = _P["magic"]
VERSION = _P["version"]
STATE, COMMAND = _P["type_state"], _P["type_command"]
PACKET_SIZE = _P["packet_size"]
MAX_JOINTS = _P["max_joints"]
STATE_FAULT = _P["state_fault"]
COMMAND_HOLD = _P["command_hold"]
_HEADER = struct.Struct("<IBBBBIIIIQ")  # magic, version, type, joints, 0, session, sequence, flags, echo, timestamp
# positions / q_desired, velocities / accelerations (MAX_JOINTS each), dt, key, reserved
_BODY = struct.Struct(f"<{MAX_JOINTS}d{MAX_JOINTS}ddQI")
assert _HEADER.size + _BODY.size + 4 == PACKET_SIZE


def encode_state(session: int, sequence: int, position, velocity, timestamp_ns: int = 0, fault: bool = False,
                 command_sequence: int = 0, key: int = 0) -> bytes:
    """A state packet (what a motor driver sends): joint positions (rad, m) and velocities,
    the run's secret `key` (the loop refuses packets without it), CRC-32 appended;
    ValueError for a wrong joint count. `timestamp_ns`: when the measurement was taken on
    the clock the motors run by."""
    n = len(position)
    if not 0 < n <= MAX_JOINTS or len(velocity) != n:
        raise ValueError(f"need 1 to {MAX_JOINTS} positions and as many velocities")
    pad = [0.0] * (MAX_JOINTS - n)
    body = _HEADER.pack(MAGIC, VERSION, STATE, n, 0, session, sequence & 0xFFFFFFFF, STATE_FAULT if fault else 0,
                        command_sequence & 0xFFFFFFFF, timestamp_ns) + \
        _BODY.pack(*map(float, position), *pad, *map(float, velocity), *pad, 0.0, key & 0xFFFFFFFFFFFFFFFF, 0)
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def decode_command(data: bytes, num_joints: int) -> dict:
    """A command packet as a dict; ValueError naming the problem otherwise."""
    if len(data) != PACKET_SIZE:
        raise ValueError(f"command packet must be {PACKET_SIZE} bytes, got {len(data)}")
    if struct.unpack_from("<I", data, PACKET_SIZE - 4)[0] != zlib.crc32(data[:-4]) & 0xFFFFFFFF:
        raise ValueError("command packet checksum mismatch")
    magic, version, kind, n, zero, session, seq, flags, safety, ts = _HEADER.unpack_from(data)
    if magic != MAGIC or version != VERSION or kind != COMMAND or zero != 0:
        raise ValueError(f"not a ctrkit actuator command packet (version {VERSION})")
    if n != num_joints:
        raise ValueError(f"command packet for {n} joints, the driver has {num_joints}")
    values = _BODY.unpack_from(data, _HEADER.size)
    q, a, dt = values[:n], values[MAX_JOINTS:MAX_JOINTS + n], values[2 * MAX_JOINTS]
    if not all(math.isfinite(v) for v in (*q, *a, dt)):
        raise ValueError("command packet with non-finite values")
    return {"session": session, "sequence": seq, "hold": bool(flags & COMMAND_HOLD), "safety": safety,
            "timestamp_ns": ts, "q_desired": q, "acceleration": a, "dt": dt}
