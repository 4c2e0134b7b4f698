"""What PX4 keeps of a mission item, written from
`src/modules/mavlink/mavlink_mission.cpp` (`parse_mavlink_mission_item`,
`format_mavlink_mission_item`) and the `mission_item_s` layout of
`src/modules/navigator/navigation.h`.

PX4 parses each item into a `mission_item_s` (lat/lon as doubles, seven
float params of which several are named fields, a few flags) and formats a
download from that struct. `params[0..3]` are, for positional items,
time_inside/acceptance_radius/loiter_radius/yaw, and params[6] is the
altitude: what is not one of those fields comes back as 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from .cnum import c_round, f32, to_i16, to_i32, to_u16
from .mav import MAV

_PI = f32(math.pi)
_TWO_PI = f32(2 * math.pi)


def _commands(*names: str) -> set[int]:
    """The MAV_CMD values by name, leaving out those pymavlink 2.4.50 lacks."""
    return {getattr(MAV, name) for name in names if hasattr(MAV, name)}


# Frame-MISSION commands parse_mavlink_mission_item accepts (all params kept).
MISSION_FRAME_COMMANDS = _commands(
        "MAV_CMD_DO_JUMP", "MAV_CMD_NAV_ROI", "MAV_CMD_DO_SET_ROI", "MAV_CMD_DO_WINCH",
        "MAV_CMD_DO_GRIPPER", "MAV_CMD_DO_CHANGE_SPEED", "MAV_CMD_DO_SET_HOME",
        "MAV_CMD_DO_LAND_START", "MAV_CMD_DO_TRIGGER_CONTROL", "MAV_CMD_DO_DIGICAM_CONTROL",
        "MAV_CMD_DO_MOUNT_CONFIGURE", "MAV_CMD_DO_MOUNT_CONTROL",
        "MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW", "MAV_CMD_SET_CAMERA_FOCUS",
        "MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE", "MAV_CMD_IMAGE_START_CAPTURE",
        "MAV_CMD_IMAGE_STOP_CAPTURE", "MAV_CMD_VIDEO_START_CAPTURE", "MAV_CMD_VIDEO_STOP_CAPTURE",
        "MAV_CMD_DO_CONTROL_VIDEO", "MAV_CMD_DO_SET_CAM_TRIGG_DIST", "MAV_CMD_OBLIQUE_SURVEY",
        "MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL", "MAV_CMD_SET_CAMERA_MODE",
        "MAV_CMD_SET_CAMERA_SOURCE", "MAV_CMD_DO_VTOL_TRANSITION", "MAV_CMD_NAV_DELAY",
        "MAV_CMD_NAV_RETURN_TO_LAUNCH", "MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET",
        "MAV_CMD_DO_SET_ROI_NONE", "MAV_CMD_CONDITION_DELAY", "MAV_CMD_CONDITION_DISTANCE",
        "MAV_CMD_DO_SET_ACTUATOR",
)

FENCE_POLYGONS = {MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                   MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION}
_FENCE_CIRCLES = {MAV.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION}
_ROI = {MAV.MAV_CMD_NAV_ROI, MAV.MAV_CMD_DO_SET_ROI}
_VTOL = {MAV.MAV_CMD_NAV_VTOL_TAKEOFF, MAV.MAV_CMD_NAV_VTOL_LAND}
# Positional commands parse_mavlink_mission_item knows; others are UNSUPPORTED.
GLOBAL_FRAME_COMMANDS = _commands(
    "MAV_CMD_NAV_WAYPOINT", "MAV_CMD_NAV_LOITER_UNLIM", "MAV_CMD_NAV_LOITER_TIME", "MAV_CMD_NAV_LAND",
    "MAV_CMD_NAV_TAKEOFF", "MAV_CMD_NAV_LOITER_TO_ALT", "MAV_CMD_DO_SET_ROI_LOCATION",
    "MAV_CMD_CONDITION_GATE", "MAV_CMD_NAV_FENCE_RETURN_POINT", "MAV_CMD_NAV_RALLY_POINT",
) | _ROI | _VTOL | FENCE_POLYGONS | _FENCE_CIRCLES
# Commands a flight plan must not carry (the "hardening" check of handle_mission_item_both).
FENCE_OR_RALLY_COMMANDS = FENCE_POLYGONS | _FENCE_CIRCLES | {MAV.MAV_CMD_NAV_RALLY_POINT}

_ABSOLUTE = {MAV.MAV_FRAME_GLOBAL, MAV.MAV_FRAME_GLOBAL_INT}
_INT_FRAMES = {MAV.MAV_FRAME_GLOBAL_INT, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}


@dataclass
class Px4Item:
    """The parts of `mission_item_s` a download is formatted from."""
    nav_cmd: int
    frame: int
    autocontinue: int
    lat: float = 0.0
    lon: float = 0.0
    params: list = field(default_factory=lambda: [0.0] * 7)  # params[6] is the altitude
    altitude_is_relative: bool = False
    force_heading: bool = False
    loiter_exit_xtrack: bool = False
    land_precision: int = 0  # a uint16 that holds vertex_count for fence polygons
    jump_index: int = 0
    jump_repeat: int = 0


def _radians(deg: float) -> float:
    return f32(f32(deg) * f32(_PI / f32(180.0)))


def _degrees(rad: float) -> float:
    return f32(rad * f32(f32(180.0) / _PI))


def _wrap_2pi(x: float) -> float:
    """matrix::wrap_2pi in float32 (NaN stays NaN)."""
    if 0.0 <= x < _TWO_PI:
        return x
    if not math.isfinite(x):
        return math.nan
    return f32(x - f32(_TWO_PI * math.floor(f32(x * f32(1.0 / _TWO_PI)))))


def _yaw(p4: float) -> float:
    return _wrap_2pi(_radians(p4))


def _parse_global(msg, int_mode: bool) -> tuple[int, Optional[Px4Item]]:
    c = msg.command
    if c not in GLOBAL_FRAME_COMMANDS:
        return MAV.MAV_MISSION_UNSUPPORTED, None
    item = Px4Item(c, msg.frame, msg.autocontinue, altitude_is_relative=msg.frame not in _ABSOLUTE)
    item.lat, item.lon = (msg.x * 1e-7, msg.y * 1e-7) if int_mode else (float(msg.x), float(msg.y))
    p = item.params
    p[6] = f32(msg.z)
    if c == MAV.MAV_CMD_NAV_WAYPOINT:
        p[0], p[1], p[3] = f32(msg.param1), f32(msg.param2), _yaw(msg.param4)
    elif c == MAV.MAV_CMD_NAV_LOITER_UNLIM:
        p[2], p[3] = f32(msg.param3), _yaw(msg.param4)
    elif c == MAV.MAV_CMD_NAV_LOITER_TIME:
        p[0], p[2], p[3] = f32(msg.param1), f32(msg.param3), _yaw(msg.param4)
        item.force_heading, item.loiter_exit_xtrack = msg.param2 > 0, msg.param4 > 0
    elif c == MAV.MAV_CMD_NAV_LAND:
        p[3], item.land_precision = _yaw(msg.param4), to_u16(msg.param2)
    elif c in {MAV.MAV_CMD_NAV_TAKEOFF} | _VTOL:
        p[3] = _yaw(msg.param4)
    elif c == MAV.MAV_CMD_NAV_LOITER_TO_ALT:
        item.force_heading, p[2], item.loiter_exit_xtrack = msg.param1 > 0, f32(msg.param2), msg.param4 > 0
    elif c in _ROI:
        # Only a fixed location, or none, has a position.
        mode = to_i32(msg.param1)
        if mode not in (MAV.MAV_ROI_LOCATION, MAV.MAV_ROI_NONE):
            return MAV.MAV_MISSION_INVALID_PARAM1, None
        item.nav_cmd, p[0] = MAV.MAV_CMD_DO_SET_ROI, float(mode)
    elif c in FENCE_POLYGONS:
        item.land_precision = to_u16(msg.param1 + 0.5)  # as vertex_count
    elif c in _FENCE_CIRCLES:
        p[0] = f32(msg.param1)  # circle_radius
    return MAV.MAV_MISSION_ACCEPTED, item


def _parse_mission_frame(msg) -> tuple[int, Optional[Px4Item]]:
    c = msg.command
    if c not in MISSION_FRAME_COMMANDS:
        return MAV.MAV_MISSION_UNSUPPORTED, None
    if c in _ROI and to_i32(msg.param1) not in (MAV.MAV_ROI_NONE, MAV.MAV_ROI_WPNEXT, MAV.MAV_ROI_WPINDEX):
        return MAV.MAV_MISSION_INVALID_PARAM1, None
    item = Px4Item(MAV.MAV_CMD_DO_SET_ROI if c in _ROI else c, MAV.MAV_FRAME_MISSION, msg.autocontinue)
    # params[4]/[5] hold x/y as doubles: the integers of MISSION_ITEM_INT, the floats of MISSION_ITEM.
    item.params = [f32(msg.param1), f32(msg.param2), f32(msg.param3), f32(msg.param4),
                   float(msg.x), float(msg.y), f32(msg.z)]
    if c == MAV.MAV_CMD_DO_JUMP:
        item.jump_index, item.jump_repeat = to_i16(msg.param1), to_u16(msg.param2)
    return MAV.MAV_MISSION_ACCEPTED, item


def parse(msg, int_mode: bool) -> tuple[int, Optional[Px4Item]]:
    """MavlinkMissionManager::parse_mavlink_mission_item: the result and the
    stored item. Global frames 0 and 3 always, 5 and 6 only from
    MISSION_ITEM_INT; MAV_FRAME_MISSION for the DO_* list; nothing else
    (terrain frames included)."""
    global_frames = {MAV.MAV_FRAME_GLOBAL, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT}
    if int_mode:
        global_frames |= _INT_FRAMES
    if msg.frame in global_frames:
        return _parse_global(msg, int_mode)
    if msg.frame == MAV.MAV_FRAME_MISSION:
        return _parse_mission_frame(msg)
    return MAV.MAV_MISSION_UNSUPPORTED_FRAME, None


def _global_params(item: Px4Item) -> tuple[float, float, float, float]:
    c, p = item.nav_cmd, item.params
    if c == MAV.MAV_CMD_NAV_WAYPOINT:
        return p[0], p[1], 0.0, _degrees(p[3])
    if c == MAV.MAV_CMD_NAV_LOITER_UNLIM:
        return 0.0, 0.0, p[2], _degrees(p[3])
    if c == MAV.MAV_CMD_NAV_LOITER_TIME:
        return p[0], float(item.force_heading), p[2], float(item.loiter_exit_xtrack)
    if c == MAV.MAV_CMD_NAV_LAND:
        return 0.0, float(item.land_precision), 0.0, _degrees(p[3])
    if c in {MAV.MAV_CMD_NAV_TAKEOFF} | _VTOL:
        return 0.0, 0.0, 0.0, _degrees(p[3])
    if c == MAV.MAV_CMD_NAV_LOITER_TO_ALT:
        return float(item.force_heading), p[2], 0.0, float(item.loiter_exit_xtrack)
    if c in FENCE_POLYGONS:
        return float(item.land_precision), 0.0, 0.0, 0.0
    if c in _FENCE_CIRCLES:
        return p[0], 0.0, 0.0, 0.0
    return 0.0, 0.0, 0.0, 0.0


def format_item(item: Px4Item, seq: int, current: int, mission_type: int, int_mode: bool, item_cls):
    """MavlinkMissionManager::format_mavlink_mission_item (its error return
    is ignored by send_mission_item, so every stored item is sent). x/y are
    returned as degE7 integers for positional frames; MISSION_ITEM replies
    convert them back to degrees."""
    if item.frame == MAV.MAV_FRAME_MISSION:
        p = item.params
        p1, p2 = (float(item.jump_index), float(item.jump_repeat)) \
            if item.nav_cmd == MAV.MAV_CMD_DO_JUMP else (p[0], p[1])
        return item_cls(seq, item.frame, item.nav_cmd, current, item.autocontinue, p1, p2, p[2], p[3],
                        c_round(p[4]), c_round(p[5]), p[6], mission_type)
    # The frame is rebuilt from altitude_is_relative, in the variant of the request.
    if item.altitude_is_relative:
        frame = MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT if int_mode else MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT
    else:
        frame = MAV.MAV_FRAME_GLOBAL_INT if int_mode else MAV.MAV_FRAME_GLOBAL
    p1, p2, p3, p4 = _global_params(item)
    return item_cls(seq, frame, item.nav_cmd, current, item.autocontinue, p1, p2, p3, p4,
                    c_round(item.lat * 1e7), c_round(item.lon * 1e7), item.params[6], mission_type)
