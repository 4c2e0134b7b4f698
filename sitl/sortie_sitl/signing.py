"""MAVLink 2 message signing: the key file and the checks on what arrives.

Outgoing messages are signed by pymavlink itself (`MAVLink.signing`). Incoming
checks are done here rather than by pymavlink's decoder because we need to
tell the three kinds of rejection apart for the dump (unsigned, wrong
signature, replay), and because pymavlink records a stream's timestamp before
it checks the signature, so a forged message could lock out the real sender.
"""

from __future__ import annotations

import enum
import hashlib
import struct
import time

# Signing timestamps count 10 µs units since 2015-01-01 00:00:00 UTC.
EPOCH_2015 = 1420070400
# The spec accepts a new stream whose timestamp is at most one minute behind ours.
NEW_STREAM_WINDOW = 60 * 100_000

MAVLINK_IFLAG_SIGNED = 0x01
SIGNATURE_LEN = 13


class SigningKeyError(ValueError):
    pass


def load_key(path: str) -> bytes:
    """Read a 32-byte secret written as 64 hex characters (whitespace ignored)."""
    try:
        with open(path, "r", encoding="ascii") as f:
            text = "".join(f.read().split())
    except (OSError, UnicodeDecodeError) as e:
        raise SigningKeyError(f"signing key file {path}: cannot read: {e}") from e
    if len(text) != 64:
        raise SigningKeyError(
            f"signing key file {path}: expected 64 hex characters (32 bytes), found {len(text)}")
    try:
        return bytes.fromhex(text)
    except ValueError as e:
        raise SigningKeyError(f"signing key file {path}: not hexadecimal: {e}") from e


def timestamp_now(wall: float | None = None) -> int:
    wall = time.time() if wall is None else wall
    return int(max(wall - EPOCH_2015, 0) * 100_000)


class Verdict(enum.Enum):
    OK = "ok"
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad_signature"
    REPLAY = "replay"


class Verifier:
    """Checks signatures and per-stream timestamps of incoming frames."""

    def __init__(self, key: bytes) -> None:
        self._key = key
        # (link_id, sysid, compid) -> last accepted timestamp
        self._streams: dict[tuple[int, int, int], int] = {}

    def reset(self) -> None:
        """Forget the streams (a reboot)."""
        self._streams.clear()

    def check(self, frame: bytes, sysid: int, compid: int, own_timestamp: int) -> tuple[Verdict, int]:
        """Judge one raw frame. Returns the verdict and the frame's timestamp
        (0 when unsigned); the caller advances its own clock on OK."""
        if len(frame) < 1 or frame[0] != 0xFD or len(frame) < 3 or not frame[2] & MAVLINK_IFLAG_SIGNED:
            return Verdict.UNSIGNED, 0
        if len(frame) < 10 + 2 + SIGNATURE_LEN:
            return Verdict.BAD_SIGNATURE, 0
        link_id = frame[-13]
        low, high = struct.unpack("<IH", frame[-12:-6])
        stamp = low | (high << 32)
        digest = hashlib.sha256(self._key + frame[:-6]).digest()[:6]
        if digest != frame[-6:]:
            return Verdict.BAD_SIGNATURE, stamp
        stream = (link_id, sysid, compid)
        last = self._streams.get(stream)
        if last is not None:
            if stamp <= last:
                return Verdict.REPLAY, stamp
        elif stamp + NEW_STREAM_WINDOW < own_timestamp:
            return Verdict.REPLAY, stamp
        self._streams[stream] = stamp
        return Verdict.OK, stamp
