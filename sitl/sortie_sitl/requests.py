"""MAV_CMD_REQUEST_MESSAGE and MAV_CMD_GET_HOME_POSITION, answered in each
autopilot's order.

ArduPilot (`libraries/GCS_MAVLink/GCS_Common.cpp`):
`handle_command_request_message` queues the message (sent after the
COMMAND_ACK) and answers FAILED for an id it has no message for;
`handle_command_get_home_position` sends HOME_POSITION and GPS_GLOBAL_ORIGIN
at once, so they come before the ACK. `send_home_position` gives the altitude
as the home's centimetres times 10, and NaN for the quaternion.

PX4 (`src/modules/mavlink/mavlink_receiver.cpp`):
`handle_request_message_command` has the stream send the message, then the
ACK follows: ACCEPTED when it was sent, DENIED when there is no such stream.
MAV_CMD_GET_HOME_POSITION is the same request for HOME_POSITION.
"""

from __future__ import annotations

import math

from .mav import MAV


def home_position(autopilot: str, home, time_us: int):
    if autopilot == "ardupilot":
        alt_mm = round(home.alt_amsl * 100) * 10  # Location holds centimetres
        q = [math.nan] * 4
    else:
        alt_mm = round(home.alt_amsl * 1000)
        q = [1.0, 0.0, 0.0, 0.0]  # the home's yaw (0) as a quaternion
    # x/y/z: the home seen from the local origin, which is the home here.
    return MAV.MAVLink_home_position_message(round(home.lat * 1e7), round(home.lon * 1e7), alt_mm,
                                             0.0, 0.0, 0.0, q, 0.0, 0.0, 0.0, time_us)


def gps_global_origin(home, time_us: int):
    return MAV.MAVLink_gps_global_origin_message(round(home.lat * 1e7), round(home.lon * 1e7),
                                                 round(home.alt_amsl * 100) * 10, time_us)


def position_at_rest(home, time_boot_ms: int):
    """GLOBAL_POSITION_INT of a vehicle standing at home, heading north."""
    return MAV.MAVLink_global_position_int_message(time_boot_ms & 0xFFFFFFFF, round(home.lat * 1e7),
                                                   round(home.lon * 1e7), round(home.alt_amsl * 1000),
                                                   0, 0, 0, 0, 0)


def requested_id(autopilot: str, param1: float) -> int:
    """ArduPilot casts param1 to uint32; PX4 rounds it to uint16."""
    if not math.isfinite(param1) or param1 < 0:
        return -1
    return int(param1) if autopilot == "ardupilot" else round(param1) & 0xFFFF


def answer(autopilot: str, command: int, messages: list, ack) -> list:
    """What goes out, in order, for a request whose messages were found
    (`messages` empty: an id the mock has no message for). `ack(result)`
    builds the COMMAND_ACK."""
    if not messages:
        return [ack(MAV.MAV_RESULT_FAILED if autopilot == "ardupilot" else MAV.MAV_RESULT_DENIED)]
    if autopilot == "ardupilot" and command == MAV.MAV_CMD_REQUEST_MESSAGE:
        return [ack(MAV.MAV_RESULT_ACCEPTED)] + messages
    return messages + [ack(MAV.MAV_RESULT_ACCEPTED)]
