"""What ArduPilot's mission storage keeps of an item, written from
`libraries/AP_Mission/AP_Mission.cpp` (and the DO_JUMP check of
`libraries/GCS_MAVLink/MissionItemProtocol_Waypoints.cpp`).

ArduPilot converts each uploaded MISSION_ITEM_INT into a 15-byte command
(`mavlink_int_to_mission_cmd`) and rebuilds the item from it on read-back
(`mission_cmd_to_mavlink_int`), so a download returns what those bytes can
hold, not what was sent. The mock keeps the item as uploaded (the dump shows
it) and applies both conversions here: `check` at upload, `readback` at
download. Only the flight plan (mission_type 0) goes through AP_Mission.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Optional

from .cnum import f32, to_i8, to_i16, to_i32, to_u8, to_u16
from .mav import MAV

# AP_Mission::stored_in_location: the commands whose x/y/z are a Location.
LOCATION_COMMANDS = {
    MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_LOITER_UNLIM, MAV.MAV_CMD_NAV_LOITER_TURNS,
    MAV.MAV_CMD_NAV_LOITER_TIME, MAV.MAV_CMD_NAV_LAND, MAV.MAV_CMD_NAV_TAKEOFF,
    MAV.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT, MAV.MAV_CMD_NAV_LOITER_TO_ALT,
    MAV.MAV_CMD_NAV_SPLINE_WAYPOINT, MAV.MAV_CMD_NAV_GUIDED_ENABLE, MAV.MAV_CMD_DO_SET_HOME,
    MAV.MAV_CMD_DO_LAND_START, MAV.MAV_CMD_DO_GO_AROUND, MAV.MAV_CMD_DO_SET_ROI,
    MAV.MAV_CMD_NAV_VTOL_TAKEOFF, MAV.MAV_CMD_NAV_VTOL_LAND, MAV.MAV_CMD_NAV_PAYLOAD_PLACE,
}

# AP_Mission::convert_MISSION_ITEM_to_MISSION_ITEM_INT: commands whose x/y are
# not latitude/longitude and pass through unscaled.
UNSCALED_XY_COMMANDS = {
    MAV.MAV_CMD_DO_DIGICAM_CONTROL, MAV.MAV_CMD_DO_DIGICAM_CONFIGURE,
    MAV.MAV_CMD_NAV_ATTITUDE_TIME, MAV.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
}

# AP_Mission::sanity_check_params: the params that may be NaN, per command
# (numbered 1..4); every other param must be a finite number.
_NAN_ALLOWED = {
    MAV.MAV_CMD_NAV_WAYPOINT: {4}, MAV.MAV_CMD_NAV_LAND: {4}, MAV.MAV_CMD_NAV_TAKEOFF: {4},
    MAV.MAV_CMD_NAV_VTOL_TAKEOFF: {4}, MAV.MAV_CMD_NAV_VTOL_LAND: {3, 4},
}
_INVALID_PARAM = (MAV.MAV_MISSION_INVALID_PARAM1, MAV.MAV_MISSION_INVALID_PARAM2,
                  MAV.MAV_MISSION_INVALID_PARAM3, MAV.MAV_MISSION_INVALID_PARAM4)

LOCATION_ALT_MAX_M = 83000  # AP_Common/Location.h: what a 24-bit cm altitude holds

_ABSOLUTE = {MAV.MAV_FRAME_MISSION, MAV.MAV_FRAME_GLOBAL, MAV.MAV_FRAME_GLOBAL_INT}
_RELATIVE = {MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
_TERRAIN = {MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT, MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}


def item_from_float(msg, item_cls) -> tuple[int, Optional[object]]:
    """AP_Mission::convert_MISSION_ITEM_to_MISSION_ITEM_INT: lat/lon are
    checked as degrees, then multiplied by 1e7 in float32 and truncated to
    int32, whatever the frame; the camera-style commands keep x/y unscaled."""
    if msg.command in UNSCALED_XY_COMMANDS:
        x, y = to_i32(msg.x), to_i32(msg.y)
    else:
        if not abs(msg.x) <= 90:
            return MAV.MAV_MISSION_INVALID_PARAM5_X, None
        if not abs(msg.y) <= 180:
            return MAV.MAV_MISSION_INVALID_PARAM6_Y, None
        x, y = to_i32(f32(msg.x * f32(1e7))), to_i32(f32(msg.y * f32(1e7)))
    return MAV.MAV_MISSION_ACCEPTED, item_cls(
        msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1, msg.param2,
        msg.param3, msg.param4, x, y, msg.z, getattr(msg, "mission_type", 0))


def float_xy(item) -> tuple[float, float]:
    """AP_Mission::convert_MISSION_ITEM_INT_to_MISSION_ITEM: x/y times 1e-7 in
    float32, except for the camera-style commands."""
    if item.command in UNSCALED_XY_COMMANDS:
        return float(item.x), float(item.y)
    return f32(item.x * f32(1e-7)), f32(item.y * f32(1e-7))


def _sanity_check_params(item) -> int:
    """AP_Mission::sanity_check_params."""
    allowed = _NAN_ALLOWED.get(item.command, set())
    for n, value in enumerate((item.param1, item.param2, item.param3, item.param4), start=1):
        if math.isinf(value) or (math.isnan(value) and n not in allowed):
            return _INVALID_PARAM[n - 1]
    return MAV.MAV_MISSION_ACCEPTED


def _check_location(item) -> int:
    """The Location part of AP_Mission::mavlink_int_to_mission_cmd."""
    if not abs(item.x) <= 900000000:
        return MAV.MAV_MISSION_INVALID_PARAM5_X
    if not abs(item.y) <= 1800000000:
        return MAV.MAV_MISSION_INVALID_PARAM6_Y
    if math.isnan(item.z) or abs(item.z) >= LOCATION_ALT_MAX_M:
        return MAV.MAV_MISSION_INVALID_PARAM7
    if item.frame not in _ABSOLUTE | _RELATIVE | _TERRAIN:
        return MAV.MAV_MISSION_UNSUPPORTED_FRAME
    return MAV.MAV_MISSION_ACCEPTED


def check(item, count: int) -> int:
    """The MAV_MISSION_RESULT ArduPilot answers an uploaded item with
    (AP_Mission::mavlink_int_to_mission_cmd, then the DO_JUMP check of
    MissionItemProtocol_Waypoints::append_item/replace_item). `count` is the
    length of the upload."""
    result = _sanity_check_params(item)
    if result != MAV.MAV_MISSION_ACCEPTED:
        return result
    if item.command == 0:
        return MAV.MAV_MISSION_INVALID  # id 0 is reserved for 16-bit command ids
    if item.command == MAV.MAV_CMD_NAV_SPLINE_WAYPOINT:
        return MAV.MAV_MISSION_UNSUPPORTED  # not on ArduPlane
    if item.command in LOCATION_COMMANDS:
        result = _check_location(item)
        if result != MAV.MAV_MISSION_ACCEPTED:
            return result
    if item.command == MAV.MAV_CMD_DO_JUMP:
        # The target is beyond the upload (the old mission is truncated to its
        # length first), or is the home item.
        target = to_u16(item.param1)
        if target == 0 or target >= count:
            return MAV.MAV_MISSION_ERROR
    return MAV.MAV_MISSION_ACCEPTED


def _loiter_turns(item) -> tuple[float, float]:
    """NAV_LOITER_TURNS: turns in the low byte of p1, the radius in the high
    byte, divided by 10 (and a flag set) above 255 m."""
    turns = to_u16(min(255.0, item.param1)) & 0xFF
    radius = abs(item.param3)
    scaled = radius > 255
    byte = to_u8(min(255.0, radius * 0.1)) if scaled else to_u8(radius)
    p3 = float(-byte if item.param3 < 0 else byte)
    return float(turns), p3 * 10 if scaled else p3


# The commands whose storage `_params` rebuilds; others keep what was sent.
KNOWN_COMMANDS = {
    MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_LOITER_UNLIM, MAV.MAV_CMD_NAV_LOITER_TURNS,
    MAV.MAV_CMD_NAV_LOITER_TIME, MAV.MAV_CMD_NAV_LAND, MAV.MAV_CMD_NAV_TAKEOFF,
    MAV.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT, MAV.MAV_CMD_NAV_LOITER_TO_ALT,
    MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV.MAV_CMD_DO_JUMP, MAV.MAV_CMD_DO_CHANGE_SPEED,
    MAV.MAV_CMD_DO_DIGICAM_CONTROL,
}


def _params(item) -> tuple[float, float, float, float]:
    """AP_Mission::mission_cmd_to_mavlink_int for KNOWN_COMMANDS."""
    c, p1, p2, p3, p4 = item.command, item.param1, item.param2, item.param3, item.param4
    ccw = -1.0 if p3 < 0 else 1.0
    xtrack = 1.0 if p4 > 0 else 0.0
    if c == MAV.MAV_CMD_NAV_WAYPOINT:
        # ArduPlane keeps the acceptance and pass radius, one byte each, not the hold time or yaw.
        return 0.0, float(min(255, to_u16(p2))), float(min(255, to_u16(p3))), 0.0
    if c == MAV.MAV_CMD_NAV_LOITER_UNLIM:
        return 0.0, 0.0, ccw * to_u16(abs(p3)), 0.0
    if c == MAV.MAV_CMD_NAV_LOITER_TURNS:
        turns, radius = _loiter_turns(item)
        return turns, 0.0, radius, xtrack
    if c == MAV.MAV_CMD_NAV_LOITER_TIME:
        # No room for the radius: only its sign (the direction) is kept.
        return float(to_u16(p1)), 0.0, ccw, xtrack
    if c == MAV.MAV_CMD_NAV_LAND:
        # param4 keeps the direction only (a NaN reads back as +1).
        return float(to_u16(p1)), 0.0, 0.0, -1.0 if p4 < 0 else 1.0
    if c in (MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT):
        return float(to_u16(p1)), 0.0, 0.0, 0.0
    if c == MAV.MAV_CMD_NAV_LOITER_TO_ALT:
        return 0.0, (-1.0 if p2 < 0 else 1.0) * to_u16(abs(p2)), 0.0, xtrack
    if c == MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return 0.0, 0.0, 0.0, 0.0
    if c == MAV.MAV_CMD_DO_JUMP:
        return float(to_u16(p1)), float(to_i16(p2)), 0.0, 0.0
    if c == MAV.MAV_CMD_DO_CHANGE_SPEED:
        return float(to_u8(p1)), p2, p3, 0.0
    assert c == MAV.MAV_CMD_DO_DIGICAM_CONTROL
    return float(to_u8(p1)), float(to_u8(p2)), float(to_i8(p3)), float(to_u8(p4))


def _location_frame(frame: int) -> int:
    if frame in _TERRAIN:
        return MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT
    if frame in _RELATIVE:
        return MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT
    return MAV.MAV_FRAME_GLOBAL


def _altitude(z: float) -> float:
    """Stored as int32 centimetres (truncated), read back as cm * 0.01f."""
    return f32(to_i32(f32(z * 100.0)) * f32(0.01))


def readback(item, running_nav_index: Optional[int]):
    """The item as ArduPilot's download returns it (AP_Mission::
    mission_cmd_to_mavlink_int, then MissionItemProtocol_Waypoints::get_item,
    which sets autocontinue to 1 and marks `current` when the command id
    equals the index of the nav command being flown, as its code compares)."""
    item = replace(item, autocontinue=1, current=1 if item.command == running_nav_index else 0)
    if item.command in KNOWN_COMMANDS:
        p1, p2, p3, p4 = _params(item)
        item = replace(item, param1=p1, param2=p2, param3=p3, param4=p4)
    if item.command in LOCATION_COMMANDS:
        return replace(item, frame=_location_frame(item.frame), z=_altitude(item.z))
    if item.command not in KNOWN_COMMANDS:
        # No Location, so frame 0; what its x/y/z become is not known to this mock.
        return replace(item, frame=MAV.MAV_FRAME_GLOBAL)
    x = y = 0
    if item.command == MAV.MAV_CMD_DO_DIGICAM_CONTROL:
        x, y = item.x & 0xFF, item.y & 0xFF  # shooting_cmd and cmd_id, one byte each
    return replace(item, frame=MAV.MAV_FRAME_GLOBAL, x=x, y=y, z=0.0)
