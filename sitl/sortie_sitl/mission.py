"""The vehicle side of the MAVLink mission protocol, as ArduPilot plays it.

`MissionServer` is a state machine: it is given each incoming message and the
time, and returns the messages to send; `tick` drives its timers. It knows no
sockets and no clock. Behaviour imitated from ArduPilot's
MissionItemProtocol: re-request the expected item after a second of silence,
cancel after 8 s without an accepted item, INVALID_SEQUENCE and nothing else for
a wrong seq (not fatal), DENIED for a MISSION_COUNT from a second partner during
an upload, NO_SPACE beyond the storage, a mission replaced only when a whole
upload was accepted, and on read-back the vehicle's home in seq 0 and plain
frames for the "_INT" ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Optional

from . import mav
from .dump import EventLog
from .mav import MAV


@dataclass(frozen=True)
class MissionItem:
    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int

    @classmethod
    def from_item_int(cls, m) -> "MissionItem":
        return cls(m.seq, m.frame, m.command, m.current, m.autocontinue,
                   m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z,
                   getattr(m, "mission_type", 0))

    @classmethod
    def from_item_float(cls, m) -> "MissionItem":
        """MISSION_ITEM carries lat/lon as float degrees; store degE7 like
        MISSION_ITEM_INT (ArduPilot converts the same way)."""
        if m.frame in mav.GLOBAL_FRAMES:
            x, y = round(m.x * 1e7), round(m.y * 1e7)
        else:
            x, y = _int_or_zero(m.x), _int_or_zero(m.y)
        return cls(m.seq, m.frame, m.command, m.current, m.autocontinue,
                   m.param1, m.param2, m.param3, m.param4, x, y, m.z,
                   getattr(m, "mission_type", 0))

    def to_item_int(self, target_system: int, target_component: int):
        return MAV.MAVLink_mission_item_int_message(
            target_system, target_component, self.seq, self.frame, self.command,
            self.current, self.autocontinue, self.param1, self.param2, self.param3,
            self.param4, self.x, self.y, self.z, self.mission_type)

    def to_item_float(self, target_system: int, target_component: int):
        if self.frame in mav.GLOBAL_FRAMES:
            x, y = self.x / 1e7, self.y / 1e7
        else:
            x, y = float(self.x), float(self.y)
        return MAV.MAVLink_mission_item_message(
            target_system, target_component, self.seq, self.frame, self.command,
            self.current, self.autocontinue, self.param1, self.param2, self.param3,
            self.param4, x, y, self.z, self.mission_type)

    def to_json(self) -> dict:
        return {
            "seq": self.seq, "frame": self.frame, "command": self.command,
            "current": self.current, "autocontinue": self.autocontinue,
            "param1": self.param1, "param2": self.param2, "param3": self.param3,
            "param4": self.param4, "x": self.x, "y": self.y, "z": self.z,
            "mission_type": self.mission_type,
        }


def _int_or_zero(v: float) -> int:
    return int(round(v)) if math.isfinite(v) else 0


@dataclass(frozen=True)
class Home:
    lat: float
    lon: float
    alt_amsl: float

    def as_item(self) -> MissionItem:
        return MissionItem(0, MAV.MAV_FRAME_GLOBAL, mav.CMD_NAV_WAYPOINT, 0, 1,
                           0.0, 0.0, 0.0, 0.0, round(self.lat * 1e7), round(self.lon * 1e7),
                           self.alt_amsl, mav.MISSION_TYPE_MISSION)


WRONG_SEQ_ARDUPILOT = "ardupilot"
WRONG_SEQ_REREQUEST = "rerequest"
WRONG_SEQ_IGNORE = "ignore"
WRONG_SEQ_MODES = (WRONG_SEQ_ARDUPILOT, WRONG_SEQ_REREQUEST, WRONG_SEQ_IGNORE)


@dataclass
class ProtocolConfig:
    rerequest_s: float = 1.0
    upload_timeout_s: float = 8.0
    old_requests: bool = False
    max_items: Optional[int] = None
    # ArduPilot read-back quirks (home in seq 0, "_INT" frames, RTL frame).
    ardupilot_readback: bool = True
    # How long after an accepted upload a repeated last item is answered
    # with the ACK again (the GCS lost our ACK).
    reack_window_s: float = 5.0
    # An item with the wrong seq: WRONG_SEQ_ARDUPILOT answers MISSION_ACK
    # INVALID_SEQUENCE only and, as ArduPilot's handle_mission_item, does not
    # count it as activity for the upload timeout; WRONG_SEQ_REREQUEST also
    # requests the expected item at once (what this mock did before: it made
    # every rejection two messages); WRONG_SEQ_IGNORE answers nothing, as PX4's
    # mavlink_mission.cpp ("don't send request here, it will be performed in
    # eventloop after timeout"), and counts it as activity.
    wrong_seq: str = WRONG_SEQ_ARDUPILOT


@dataclass
class Nack:
    seq: int
    result: int
    times: Optional[int] = None  # None: every time


@dataclass
class Upload:
    partner: tuple[int, int]
    mission_type: int
    count: int
    items: list[MissionItem] = field(default_factory=list)
    last_receive: float = 0.0
    last_request: float = 0.0

    @property
    def expected(self) -> int:
        return len(self.items)


@dataclass
class Completed:
    partner: tuple[int, int]
    mission_type: int
    last_seq: int
    at: float


class MissionServer:
    def __init__(self, sysid: int, home: Home, config: ProtocolConfig, nacks: list[Nack], log: EventLog) -> None:
        self.sysid = sysid
        self.home = home
        self.config = config
        self.nacks = nacks
        self.log = log
        self.stores: dict[int, list[MissionItem]] = {}
        self.upload: Optional[Upload] = None
        self.completed: Optional[Completed] = None
        self.busy_until = 0.0
        self.uploads_completed = 0
        self.uploads_failed = 0
        # Set whenever the held mission changed; the owner writes the dump.
        self.changed = False
        # Set when an upload of the flight plan was accepted (for --fly-on-upload).
        self.mission_accepted = False

    # -- state -------------------------------------------------------------

    def mission(self, mission_type: int = mav.MISSION_TYPE_MISSION) -> list[MissionItem]:
        return self.stores.get(mission_type, [])

    def reset(self, now: float, busy_s: float) -> None:
        """A reboot: everything is lost; storage is not ready for `busy_s`."""
        self.stores.clear()
        self.upload = None
        self.completed = None
        self.busy_until = now + busy_s
        self.changed = True

    def _ardupilot_readback(self, mission_type: int) -> bool:
        return mission_type == mav.MISSION_TYPE_MISSION and self.config.ardupilot_readback

    def readback_count(self, mission_type: int) -> int:
        n = len(self.mission(mission_type))
        # ArduPilot's item 0 is its home, there even with no mission.
        return max(n, 1) if self._ardupilot_readback(mission_type) else n

    def readback(self, mission_type: int) -> list[MissionItem]:
        return [self.readback_item(mission_type, seq)
                for seq in range(self.readback_count(mission_type))]

    def readback_item(self, mission_type: int, seq: int) -> MissionItem:
        """Item `seq` (below `readback_count`) as a download reads it back. One item per
        request, as an autopilot reads its storage: rewriting the whole mission for each
        request made a 1 000-item download take 4 s on loopback."""
        if not self._ardupilot_readback(mission_type):
            return self.mission(mission_type)[seq]
        if seq == 0:
            return self.home.as_item()
        item = self.mission(mission_type)[seq]
        if item.command == mav.CMD_NAV_RTL:
            return replace(item, frame=MAV.MAV_FRAME_GLOBAL, x=0, y=0, z=0.0)
        return replace(item, frame=mav.READBACK_FRAME.get(item.frame, item.frame))

    # -- messages ----------------------------------------------------------

    def _ack(self, to: tuple[int, int], result: int, mission_type: int):
        return MAV.MAVLink_mission_ack_message(to[0], to[1], result, mission_type)

    def _request(self, up: Upload, now: float):
        up.last_request = now
        if self.config.old_requests:
            return MAV.MAVLink_mission_request_message(
                up.partner[0], up.partner[1], up.expected, up.mission_type)
        return MAV.MAVLink_mission_request_int_message(
            up.partner[0], up.partner[1], up.expected, up.mission_type)

    def _fail(self, why: str) -> None:
        self.log.add(why)
        self.uploads_failed += 1
        self.upload = None

    def handle(self, msg, src: tuple[int, int], now: float) -> list:
        kind = msg.get_type()
        handler = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_CLEAR_ALL": self._on_clear,
            "MISSION_ACK": self._on_ack,
        }.get(kind)
        if handler is None:
            return []
        return handler(msg, src, now)

    def _on_count(self, msg, src, now) -> list:
        mtype = getattr(msg, "mission_type", 0)
        self.log.add(f"count {msg.count} type {mtype} from {src[0]}/{src[1]}")
        if now < self.busy_until:
            self.log.add("no_space: storage not ready (boot)")
            self.log.count("nacks_sent")
            self.uploads_failed += 1
            return [self._ack(src, MAV.MAV_MISSION_NO_SPACE, mtype)]
        up = self.upload
        if up is not None and up.partner != src:
            self.log.add(f"denied: upload from {up.partner[0]}/{up.partner[1]} in progress")
            self.log.count("nacks_sent")
            self.uploads_failed += 1
            return [self._ack(src, MAV.MAV_MISSION_DENIED, mtype)]
        if up is not None:
            # Same partner starts over (it re-sent the count): ArduPilot restarts too.
            self.log.add(f"upload restarted at seq {up.expected}")
            self.upload = None
        if mtype not in (MAV.MAV_MISSION_TYPE_MISSION, MAV.MAV_MISSION_TYPE_FENCE, MAV.MAV_MISSION_TYPE_RALLY):
            self.log.add(f"unsupported mission_type {mtype}")
            self.uploads_failed += 1
            return [self._ack(src, MAV.MAV_MISSION_UNSUPPORTED, mtype)]
        limit = self.config.max_items
        if limit is not None and msg.count > limit:
            self.log.add(f"no_space: {msg.count} > {limit}")
            self.log.count("nacks_sent")
            self.uploads_failed += 1
            return [self._ack(src, MAV.MAV_MISSION_NO_SPACE, mtype),
                    MAV.MAVLink_statustext_message(MAV.MAV_SEVERITY_WARNING,
                                                   f"Only {limit} items are supported".encode())]
        if msg.count == 0:
            # The spec: uploading zero items is a clear.
            self._store(mtype, [], now, src)
            return [self._ack(src, MAV.MAV_MISSION_ACCEPTED, mtype)]
        self.upload = Upload(src, mtype, msg.count, last_receive=now)
        return [self._request(self.upload, now)]

    def _on_item(self, msg, src, now) -> list:
        up = self.upload
        mtype = getattr(msg, "mission_type", 0)
        if up is None or up.partner != src or up.mission_type != mtype:
            done = self.completed
            if (up is None and done is not None and done.partner == src and done.mission_type == mtype
                    and msg.seq == done.last_seq and now - done.at <= self.config.reack_window_s):
                self.log.add(f"re-ack: last item {msg.seq} again")
                return [self._ack(src, MAV.MAV_MISSION_ACCEPTED, mtype)]
            self.log.add(f"ignored item {msg.seq}: no upload from {src[0]}/{src[1]} type {mtype}")
            return []
        if msg.get_type() == "MISSION_ITEM":
            item = MissionItem.from_item_float(msg)
            self.log.add(f"item {msg.seq} (MISSION_ITEM, converted)")
        else:
            item = MissionItem.from_item_int(msg)
            self.log.add(f"item {msg.seq}")
        if item.seq != up.expected:
            mode = self.config.wrong_seq
            if mode == WRONG_SEQ_IGNORE:
                up.last_receive = now
                self.log.add(f"ignored: got {item.seq}, want {up.expected}")
                return []
            self.log.add(f"invalid_sequence: got {item.seq}, want {up.expected}")
            self.log.count("invalid_sequence_sent")
            ack = self._ack(src, MAV.MAV_MISSION_INVALID_SEQUENCE, mtype)
            if mode == WRONG_SEQ_REREQUEST:
                up.last_receive = now
                return [ack, self._request(up, now)]
            return [ack]
        up.last_receive = now
        for nack in self.nacks:
            if nack.seq == item.seq and (nack.times is None or nack.times > 0):
                if nack.times is not None:
                    nack.times -= 1
                self._fail(f"nack {item.seq} {mav.result_name(nack.result)}")
                self.log.count("nacks_sent")
                return [self._ack(src, nack.result, mtype)]
        if item.frame not in mav.SUPPORTED_FRAMES:
            self._fail(f"nack {item.seq} MAV_MISSION_UNSUPPORTED_FRAME (frame {item.frame})")
            self.log.count("nacks_sent")
            return [self._ack(src, MAV.MAV_MISSION_UNSUPPORTED_FRAME, mtype)]
        up.items.append(item)
        if up.expected < up.count:
            return [self._request(up, now)]
        self.upload = None
        self._store(mtype, up.items, now, src)
        self.completed = Completed(src, mtype, item.seq, now)
        return [self._ack(src, MAV.MAV_MISSION_ACCEPTED, mtype)]

    def _store(self, mtype: int, items: list[MissionItem], now: float, src) -> None:
        self.stores[mtype] = list(items)
        self.uploads_completed += 1
        self.changed = True
        if mtype == mav.MISSION_TYPE_MISSION:
            self.mission_accepted = True
        self.log.add(f"accepted {len(items)} items type {mtype}")

    def _on_request_list(self, msg, src, now) -> list:
        mtype = getattr(msg, "mission_type", 0)
        count = self.readback_count(mtype)
        self.log.add(f"download: count {count} type {mtype}")
        return [MAV.MAVLink_mission_count_message(src[0], src[1], count, mtype)]

    def _on_request(self, msg, src, now) -> list:
        mtype = getattr(msg, "mission_type", 0)
        up = self.upload
        if up is not None and up.partner == src:
            # A GCS requests only while downloading; mid-upload this is noise.
            self.log.add(f"ignored request {msg.seq} during upload")
            return []
        if not 0 <= msg.seq < self.readback_count(mtype):
            self.log.add(f"download: request {msg.seq} out of range")
            return [self._ack(src, MAV.MAV_MISSION_INVALID_SEQUENCE, mtype)]
        item = self.readback_item(mtype, msg.seq)
        if msg.get_type() == "MISSION_REQUEST":
            # ArduPilot answers the deprecated request with the float item.
            return [item.to_item_float(src[0], src[1])]
        return [item.to_item_int(src[0], src[1])]

    def _on_clear(self, msg, src, now) -> list:
        mtype = getattr(msg, "mission_type", 0)
        up = self.upload
        if up is not None and up.partner != src:
            self.log.add("clear denied: upload in progress")
            return [self._ack(src, MAV.MAV_MISSION_DENIED, mtype)]
        if up is not None:
            self._fail(f"upload abandoned by clear at seq {up.expected}")
        types = ([MAV.MAV_MISSION_TYPE_MISSION, MAV.MAV_MISSION_TYPE_FENCE, MAV.MAV_MISSION_TYPE_RALLY]
                 if mtype == mav.MISSION_TYPE_ALL else [mtype])
        for t in types:
            self.stores[t] = []
        self.completed = None
        self.changed = True
        self.log.add(f"clear type {mtype}")
        return [self._ack(src, MAV.MAV_MISSION_ACCEPTED, mtype)]

    def _on_ack(self, msg, src, now) -> list:
        mtype = getattr(msg, "mission_type", 0)
        up = self.upload
        if up is not None and up.partner == src and up.mission_type == mtype:
            # ArduPilot has no explicit cancel: it keeps requesting until its
            # timeout, and a new MISSION_COUNT from the same GCS restarts.
            self.log.add(f"gcs ack {mav.result_name(msg.type)} during upload ignored")
            return []
        self.log.add(f"gcs ack {mav.result_name(msg.type)} type {mtype}")
        return []

    # -- timers ------------------------------------------------------------

    def tick(self, now: float) -> list:
        up = self.upload
        if up is None:
            return []
        if now - up.last_receive >= self.config.upload_timeout_s:
            self._fail(f"timeout: cancelled at seq {up.expected}")
            self.log.count("nacks_sent")
            return [self._ack(up.partner, MAV.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)]
        if now - up.last_request >= self.config.rerequest_s:
            self.log.add(f"rerequest {up.expected}")
            self.log.count("rerequests")
            return [self._request(up, now)]
        return []
