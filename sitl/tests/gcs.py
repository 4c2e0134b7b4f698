"""A small GCS for the tests, on pymavlink, independent of the mock's code:
it speaks the GCS side of the mission protocol with retries (as a careful
uploader would) so fault-injection runs can converge."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Optional

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

M = mavutil.mavlink
GCS_SYSID = 255
GCS_COMPID = 190


@dataclass
class Item:
    seq: int
    frame: int
    command: int
    x: int
    y: int
    z: float
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    current: int = 0
    autocontinue: int = 1
    mission_type: int = 0

    def send(self, conn, target):
        conn.mav.mission_item_int_send(target, 1, self.seq, self.frame, self.command, self.current,
                                       self.autocontinue, self.param1, self.param2, self.param3,
                                       self.param4, self.x, self.y, self.z, self.mission_type)


def waypoints(n: int, lat0=-35.36, lon0=149.16, step_deg=0.002, frame=6, alt=100.0) -> list[Item]:
    """Home at seq 0 then n waypoints going east."""
    items = [Item(0, 0, 16, round(lat0 * 1e7), round(lon0 * 1e7), 584.0, current=1)]
    for i in range(1, n + 1):
        items.append(Item(i, frame, 16, round(lat0 * 1e7), round((lon0 + i * step_deg) * 1e7), alt))
    return items


@dataclass
class UploadResult:
    result: Optional[int]
    requests: list[int] = field(default_factory=list)
    request_types: set = field(default_factory=set)
    acks: list[int] = field(default_factory=list)


class Gcs:
    def __init__(self, url: str, sysid: int = GCS_SYSID, compid: int = GCS_COMPID, key: Optional[bytes] = None):
        self.conn = mavutil.mavlink_connection(url, source_system=sysid, source_component=compid,
                                               dialect="ardupilotmega")
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)

    def close(self):
        self.conn.close()

    def recv(self, types, timeout: float):
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.conn.recv_match(type=types, blocking=True, timeout=min(left, 0.05))
            if m is not None:
                return m

    def wait_heartbeat(self, timeout: float = 5.0):
        return self.recv(["HEARTBEAT"], timeout)

    def hello(self):
        """For a vehicle on udpin: it can only talk after hearing from us."""
        self.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def upload(self, target: int, items: list[Item], mission_type: int = 0, step_timeout: float = 0.4,
               retries: int = 10, total_timeout: float = 20.0) -> UploadResult:
        """Send MISSION_COUNT (again while nothing was requested), serve every
        request (repeats too), re-send the last item when the final ACK is
        late, ignore INVALID_SEQUENCE; end on any other ACK."""
        res = UploadResult(None)
        conn = self.conn
        conn.mav.mission_count_send(target, 1, len(items), mission_type)
        deadline = time.monotonic() + total_timeout
        misses = 0
        last_sent: Optional[int] = None
        while time.monotonic() < deadline and misses <= retries:
            m = self.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], step_timeout)
            if m is None:
                misses += 1
                if last_sent is None:
                    conn.mav.mission_count_send(target, 1, len(items), mission_type)
                elif last_sent == len(items) - 1:
                    items[last_sent].send(conn, target)
                continue
            if m.get_srcSystem() != target:
                continue
            if m.get_type() == "MISSION_ACK":
                res.acks.append(m.type)
                if m.type == M.MAV_MISSION_INVALID_SEQUENCE:
                    continue
                res.result = m.type
                return res
            misses = 0
            res.requests.append(m.seq)
            res.request_types.add(m.get_type())
            if 0 <= m.seq < len(items):
                items[m.seq].send(conn, target)
                last_sent = m.seq
        return res

    def download(self, target: int, mission_type: int = 0, step_timeout: float = 0.4, retries: int = 10,
                 use_int: bool = True):
        """Returns the list of MISSION_ITEM_INT (or MISSION_ITEM) messages, or None."""
        conn = self.conn
        count = None
        for _ in range(retries):
            conn.mav.mission_request_list_send(target, 1, mission_type)
            m = self.recv(["MISSION_COUNT"], step_timeout)
            if m is not None and m.get_srcSystem() == target:
                count = m.count
                break
        if count is None:
            return None
        items = []
        want = "MISSION_ITEM_INT" if use_int else "MISSION_ITEM"
        for seq in range(count):
            got = None
            for _ in range(retries):
                if use_int:
                    conn.mav.mission_request_int_send(target, 1, seq, mission_type)
                else:
                    conn.mav.mission_request_send(target, 1, seq, mission_type)
                deadline = time.monotonic() + step_timeout
                while time.monotonic() < deadline:
                    m = self.recv([want], deadline - time.monotonic())
                    if m is not None and m.seq == seq:
                        got = m
                        break
                if got is not None:
                    break
            if got is None:
                return None
            items.append(got)
        conn.mav.mission_ack_send(target, 1, M.MAV_MISSION_ACCEPTED, mission_type)
        return items

    def clear(self, target: int, mission_type: int = 0, timeout: float = 1.0):
        self.conn.mav.mission_clear_all_send(target, 1, mission_type)
        m = self.recv(["MISSION_ACK"], timeout)
        return None if m is None else m.type
