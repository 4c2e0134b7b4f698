"""C number conversions, so a value read back goes through the same types an
autopilot stores it in (float32 fields, small integers, C rounding).

A float that does not fit the integer type, or a NaN, is undefined behaviour
in C. The autopilots run on ARM, whose conversion instructions saturate (and
turn NaN into 0), so that is what these do; an x86 SITL build can differ.
"""

from __future__ import annotations

import math
import struct

_F32 = struct.Struct("<f")


def f32(v: float) -> float:
    """The nearest float32, as a C `float` holds it."""
    return _F32.unpack(_F32.pack(v))[0]


def _saturate(v: float, lo: int, hi: int) -> int:
    if math.isnan(v):
        return 0
    if math.isinf(v):
        return hi if v > 0 else lo
    return max(lo, min(hi, math.trunc(v)))


def to_u8(v: float) -> int:
    return _saturate(v, 0, 0xFF)


def to_i8(v: float) -> int:
    return _saturate(v, -0x80, 0x7F)


def to_u16(v: float) -> int:
    return _saturate(v, 0, 0xFFFF)


def to_i16(v: float) -> int:
    return _saturate(v, -0x8000, 0x7FFF)


def to_i32(v: float) -> int:
    return _saturate(v, -0x80000000, 0x7FFFFFFF)


def c_round(v: float) -> int:
    """C `round()`: halves away from zero (Python's `round` goes to even)."""
    return int(math.copysign(math.floor(abs(v) + 0.5), v))
