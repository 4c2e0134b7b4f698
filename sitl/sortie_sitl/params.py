"""The parameters a ground station reads to know how a fixed-wing mission
will be flown, served as each autopilot serves them.

ArduPilot: `libraries/GCS_MAVLink/GCS_Param.cpp` (handle_param_request_read,
param_io_timer, handle_param_request_list, queued_param_send) with the names,
types and defaults of ArduPlane 4.5+ (`ArduPlane/Parameters.cpp`,
`ArduPlane/config.h`, `libraries/AP_Vehicle/AP_FixedWing.h`). Values go as
floats (`cast_to_float`), the type says what the parameter really is.

PX4: `src/modules/mavlink/mavlink_parameters.cpp` (handle_message,
send_param, send_one, send_error) with the defaults of the fixed-wing
modules' parameter definitions. INT32 values go byte for byte in the float
field; the list starts with a `_HASH_CHECK` of all values.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from typing import Optional

from . import mav
from .mav import MAV

INT_TYPES = (MAV.MAV_PARAM_TYPE_INT8, MAV.MAV_PARAM_TYPE_INT16, MAV.MAV_PARAM_TYPE_INT32)
NO_INDEX = 0xFFFF  # a param_index of -1 in PARAM_VALUE's uint16


@dataclass
class Param:
    name: str
    value: float
    type: int  # MAV_PARAM_TYPE


# ArduPlane 4.5+ (the ARSPD_FBW_*, TRIM_ARSPD_CM and LIM_ROLL_CD of older
# versions were renamed), in the order of Plane's var_info.
ARDUPILOT_DEFAULTS = (
    Param("WP_RADIUS", 90, MAV.MAV_PARAM_TYPE_INT16),          # m, WP_RADIUS_DEFAULT
    Param("WP_LOITER_RAD", 60, MAV.MAV_PARAM_TYPE_INT16),      # m, LOITER_RADIUS_DEFAULT
    Param("AIRSPEED_CRUISE", 12.0, MAV.MAV_PARAM_TYPE_REAL32),  # m/s
    Param("AIRSPEED_MIN", 9, MAV.MAV_PARAM_TYPE_INT16),        # m/s, AIRSPEED_FBW_MIN
    Param("AIRSPEED_MAX", 22, MAV.MAV_PARAM_TYPE_INT16),       # m/s, AIRSPEED_FBW_MAX
    Param("ROLL_LIMIT_DEG", 45.0, MAV.MAV_PARAM_TYPE_REAL32),  # deg
)

# PX4 fixed wing (all floats), in PX4's order: sorted by name.
PX4_DEFAULTS = (
    Param("FW_AIRSPD_MAX", 20.0, MAV.MAV_PARAM_TYPE_REAL32),   # m/s
    Param("FW_AIRSPD_MIN", 10.0, MAV.MAV_PARAM_TYPE_REAL32),   # m/s
    Param("FW_AIRSPD_TRIM", 15.0, MAV.MAV_PARAM_TYPE_REAL32),  # m/s
    Param("FW_R_LIM", 50.0, MAV.MAV_PARAM_TYPE_REAL32),        # deg
    Param("NAV_ACC_RAD", 10.0, MAV.MAV_PARAM_TYPE_REAL32),     # m
    Param("NAV_LOITER_RAD", 80.0, MAV.MAV_PARAM_TYPE_REAL32),  # m
)

# The parameters the flight takes its speeds from.
CRUISE = {"ardupilot": "AIRSPEED_CRUISE", "px4": "FW_AIRSPD_TRIM"}


class ParamError(ValueError):
    pass


@dataclass(frozen=True)
class Override:
    """--param NAME=VALUE; `integer` when VALUE was written as an integer."""
    name: str
    value: float
    integer: bool


def parse_override(text: str) -> Override:
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ParamError(f"{text!r}: expected NAME=VALUE")
    if len(name) > 16:
        raise ParamError(f"{text!r}: a parameter name has at most 16 characters")
    value = value.strip()
    try:
        return Override(name, float(int(value)), True)
    except ValueError:
        pass
    try:
        return Override(name, float(value), False)
    except ValueError:
        raise ParamError(f"{text!r}: {value!r} is not a number") from None


def table(autopilot: str, overrides: list[Override]) -> list[Param]:
    """The defaults with the overrides applied, unknown names added at the
    end (INT32 if written as integers, else REAL32)."""
    params = [Param(p.name, p.value, p.type) for p in
              (ARDUPILOT_DEFAULTS if autopilot == "ardupilot" else PX4_DEFAULTS)]
    by_name = {p.name: p for p in params}
    for o in overrides:
        p = by_name.get(o.name)
        if p is None:
            p = Param(o.name, o.value, MAV.MAV_PARAM_TYPE_INT32 if o.integer else MAV.MAV_PARAM_TYPE_REAL32)
            params.append(p)
            by_name[o.name] = p
        elif p.type in INT_TYPES and not o.integer:
            raise ParamError(f"{o.name}={o.value}: {o.name} is an integer parameter")
        p.value = o.value
    if autopilot == "px4":
        params.sort(key=lambda p: p.name)  # PX4's parameters are kept sorted by name
    return params


class ParamServer:
    def __init__(self, params: list[Param], sysid: int) -> None:
        self.params = params
        self.sysid = sysid
        self.by_name = {p.name: (i, p) for i, p in enumerate(params)}

    def value(self, name: str) -> Optional[float]:
        found = self.by_name.get(name)
        return None if found is None else found[1].value

    def _find(self, msg) -> Optional[tuple[int, Param]]:
        if msg.param_index >= 0:
            return (msg.param_index, self.params[msg.param_index]) if msg.param_index < len(self.params) else None
        return self.by_name.get(msg.param_id)

    def _addressed(self, msg) -> bool:
        return True  # the vehicle has checked the target

    def handle(self, msg, src: tuple[int, int]) -> list:
        if not self._addressed(msg):
            return []
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_READ":
            return self._on_read(msg, src)
        if kind == "PARAM_REQUEST_LIST":
            return self._on_list(msg, src)
        return []


class ArduPilotParams(ParamServer):
    def _value(self, p: Param, index: int):
        return MAV.MAVLink_param_value_message(p.name.encode(), float(p.value), p.type, len(self.params), index)

    def _on_read(self, msg, src) -> list:
        """GCS_MAVLINK::param_io_timer: an unknown name or index gets nothing,
        and the reply carries the index as requested (-1 when read by name)."""
        found = self._find(msg)
        if found is None:
            return []
        index, p = found
        return [self._value(p, index if msg.param_index >= 0 else NO_INDEX)]

    def _on_list(self, msg, src) -> list:
        """handle_param_request_list, then queued_param_send: every parameter
        with its index (ArduPilot paces them; the mock sends them at once)."""
        return [self._value(p, i) for i, p in enumerate(self.params)]


def _px4_wire(p: Param) -> float:
    """send_param: an INT32 is copied into the float field byte for byte."""
    if p.type == MAV.MAV_PARAM_TYPE_INT32:
        return struct.unpack("<f", struct.pack("<i", int(p.value)))[0]
    return float(p.value)


def _crc32part(data: bytes, crc: int) -> int:
    """PX4's crc32part: the CRC-32 table without zlib's pre- and post-inversion."""
    return ~zlib.crc32(data, ~crc & 0xFFFFFFFF) & 0xFFFFFFFF


class Px4Params(ParamServer):
    HASH_PARAM = "_HASH_CHECK"

    def _addressed(self, msg) -> bool:
        # Our sysid exactly (not broadcast), our component or all.
        return msg.target_system == self.sysid and msg.target_component in (mav.COMP_ID, 0)

    def _value(self, p: Param, index: int):
        return MAV.MAVLink_param_value_message(p.name.encode(), _px4_wire(p), p.type, len(self.params), index)

    def _hash(self):
        """param_hash_check: CRC over every name and its 4 value bytes, sent as UINT32 bits."""
        crc = 0
        for p in self.params:
            crc = _crc32part(p.name.encode(), crc)
            crc = _crc32part(struct.pack("<f", _px4_wire(p)), crc)
        value = struct.unpack("<f", struct.pack("<I", crc))[0]
        return MAV.MAVLink_param_value_message(self.HASH_PARAM.encode(), value, MAV.MAV_PARAM_TYPE_UINT32,
                                               len(self.params), NO_INDEX)

    def _on_read(self, msg, src) -> list:
        """PARAM_REQUEST_READ in handle_message: an unknown name or index gets PARAM_ERROR."""
        if msg.param_index < 0 and msg.param_id == self.HASH_PARAM:
            return [self._hash()]
        found = self._find(msg)
        if found is not None:
            return [self._value(found[1], found[0])]
        name = msg.param_id.encode() if msg.param_index < 0 else b""
        return [MAV.MAVLink_param_error_message(src[0], src[1], name, msg.param_index,
                                                MAV.MAV_PARAM_ERROR_DOES_NOT_EXIST)]

    def _on_list(self, msg, src) -> list:
        """PARAM_REQUEST_LIST, then send_one: the hash first, then every
        parameter (PX4 sends them in bursts; the mock at once)."""
        return [self._hash()] + [self._value(p, i) for i, p in enumerate(self.params)]
