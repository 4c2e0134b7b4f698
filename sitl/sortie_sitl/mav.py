"""The MAVLink dialect used everywhere, plus names for the numbers we use.

We import the generated v2.0 ArduPilot dialect directly instead of going
through `mavutil`, so the protocol version cannot depend on the environment
and no connection object (with its own receive loop) is involved.
"""

from pymavlink.dialects.v20 import ardupilotmega as mavlink

MAV = mavlink

COMP_ID = 1  # MAV_COMP_ID_AUTOPILOT1

MISSION_TYPE_MISSION = mavlink.MAV_MISSION_TYPE_MISSION
MISSION_TYPE_ALL = mavlink.MAV_MISSION_TYPE_ALL

RESULT_NAMES = {
    value: entry.name for value, entry in mavlink.enums["MAV_MISSION_RESULT"].items()
    if not entry.name.endswith("_ENUM_END")
}


def result_name(value: int) -> str:
    return RESULT_NAMES.get(value, str(value))


def parse_result(text: str) -> int:
    """A MAV_MISSION_RESULT given as a number, a full name or a short name."""
    text = text.strip()
    if text.lstrip("-").isdigit():
        value = int(text)
        if value not in RESULT_NAMES:
            raise ValueError(f"unknown MAV_MISSION_RESULT value {value}")
        return value
    wanted = text.upper()
    if not wanted.startswith("MAV_MISSION_"):
        wanted = "MAV_MISSION_" + wanted
    for value, name in RESULT_NAMES.items():
        if name == wanted:
            return value
    raise ValueError(f"unknown MAV_MISSION_RESULT name {text!r}")


# Frames with latitude/longitude in x/y (degE7 in MISSION_ITEM_INT).
GLOBAL_FRAMES = {
    mavlink.MAV_FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_INT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}
# Frames the mock accepts for fence and rally items (whose storage is not imitated).
SUPPORTED_FRAMES = GLOBAL_FRAMES | {mavlink.MAV_FRAME_MISSION}

CMD_NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
CMD_NAV_RTL = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
CMD_NAV_LAND = mavlink.MAV_CMD_NAV_LAND
CMD_NAV_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
CMD_DO_JUMP = mavlink.MAV_CMD_DO_JUMP
CMD_DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
CMD_MISSION_START = mavlink.MAV_CMD_MISSION_START
CMD_ARM_DISARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
