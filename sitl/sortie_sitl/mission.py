"""The vehicle side of the MAVLink mission protocol, as ArduPilot plays it,
and what both autopilots' servers share.

`MissionServer` is a state machine: it is given each incoming message and the
time, and returns the messages to send; `tick` drives its timers. It knows no
sockets and no clock. Each ArduPilot branch it imitates names the function of
`libraries/GCS_MAVLink` (GCS_Common.cpp, MissionItemProtocol.cpp,
MissionItemProtocol_Waypoints.cpp) it comes from; what AP_Mission stores of an
item is in `storage_ardupilot`. PX4's server is `mission_px4.Px4MissionServer`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from . import mav
from . import storage_ardupilot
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
        """MISSION_ITEM carries lat/lon as float degrees: degE7 like
        MISSION_ITEM_INT, rounded (PX4 keeps the float as a double; ArduPilot
        truncates, see storage_ardupilot.item_from_float)."""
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

    def to_item_float(self, target_system: int, target_component: int, xy: Optional[tuple] = None):
        """MISSION_ITEM, with x/y in degrees for global frames unless the
        autopilot's own conversion gives them (`xy`)."""
        if xy is not None:
            x, y = xy
        elif self.frame in mav.GLOBAL_FRAMES:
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

PLAN_TYPES = (MAV.MAV_MISSION_TYPE_MISSION, MAV.MAV_MISSION_TYPE_FENCE, MAV.MAV_MISSION_TYPE_RALLY)


@dataclass
class ProtocolConfig:
    rerequest_s: float = 1.0
    upload_timeout_s: float = 8.0
    old_requests: bool = False
    max_items: Optional[int] = None
    # Read back what the autopilot's storage keeps (home in seq 0, rewritten
    # frames and params), not the items as uploaded.
    rewrite_readback: bool = True
    # An item with the wrong seq: WRONG_SEQ_ARDUPILOT answers MISSION_ACK
    # INVALID_SEQUENCE only and, as ArduPilot's handle_mission_item, does not
    # count it as activity for the upload timeout; WRONG_SEQ_REREQUEST also
    # requests the expected item at once (what this mock did before: it made
    # every rejection two messages); WRONG_SEQ_IGNORE answers nothing and
    # counts it as activity, as PX4 does (the whole PX4 protocol is
    # --autopilot px4).
    wrong_seq: str = WRONG_SEQ_ARDUPILOT
    # A fault: the final MISSION_ACK ACCEPTED of the first N completed
    # uploads is not sent (the mission is stored all the same), as when the
    # link loses it.
    drop_accepted: int = 0


@dataclass
class Nack:
    seq: int
    result: int
    times: Optional[int] = None  # None: every time


def statustext(severity: int, text: str):
    return MAV.MAVLink_statustext_message(severity, text.encode()[:50])


class ServerBase:
    """State and helpers both autopilots' mission servers share: the stored
    plans, the dump's counters, the injected faults (--nack, --max-items,
    boot and reboot NO_SPACE)."""

    def __init__(self, sysid: int, home: Home, config: ProtocolConfig, nacks: list[Nack], log: EventLog) -> None:
        self.sysid = sysid
        self.home = home
        self.config = config
        self.nacks = nacks
        self.log = log
        self.accepted_to_drop = config.drop_accepted
        self.stores: dict[int, list[MissionItem]] = {}
        self.busy_until = 0.0
        self.uploads_completed = 0
        self.uploads_failed = 0
        # Set whenever the held mission changed; the owner writes the dump.
        self.changed = False
        # Set when an upload of the flight plan was accepted (for --fly-on-upload).
        self.mission_accepted = False
        # The seq of the nav item being flown, set by the vehicle while it flies.
        self.running_nav_index: Optional[int] = None

    def mission(self, mission_type: int = mav.MISSION_TYPE_MISSION) -> list[MissionItem]:
        return self.stores.get(mission_type, [])

    def reset(self, now: float, busy_s: float) -> None:
        """A reboot: everything is lost; storage is not ready for `busy_s`."""
        self.stores.clear()
        self.busy_until = now + busy_s
        self.running_nav_index = None
        self.changed = True

    def _store(self, mtype: int, items: list[MissionItem]) -> None:
        self.stores[mtype] = list(items)
        self.uploads_completed += 1
        self.changed = True
        if mtype == mav.MISSION_TYPE_MISSION:
            self.mission_accepted = True
        self.log.add(f"accepted {len(items)} items type {mtype}")

    def _storage_not_ready(self, now: float) -> bool:
        """--boot-busy-ms and the busy time after --reboot-at (a mock fault)."""
        if now < self.busy_until:
            self.log.add("no_space: storage not ready (boot)")
            self.log.count("nacks_sent")
            self.uploads_failed += 1
            return True
        return False

    def _too_many(self, count: int) -> bool:
        limit = self.config.max_items
        if limit is not None and count > limit:
            self.log.add(f"no_space: {count} > {limit}")
            self.log.count("nacks_sent")
            self.uploads_failed += 1
            return True
        return False

    def _injected_nack(self, seq: int) -> Optional[int]:
        """The result --nack answers item `seq` with, if any (a mock fault)."""
        for nack in self.nacks:
            if nack.seq == seq and (nack.times is None or nack.times > 0):
                if nack.times is not None:
                    nack.times -= 1
                self.log.add(f"nack {seq} {mav.result_name(nack.result)}")
                self.log.count("nacks_sent")
                return nack.result
        return None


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


class MissionServer(ServerBase):
    """ArduPilot's MissionItemProtocol. One upload at a time (ArduPilot can
    run one per plan type); a mission replaced only when a whole upload was
    accepted (ArduPilot writes items as they come)."""

    def __init__(self, sysid: int, home: Home, config: ProtocolConfig, nacks: list[Nack], log: EventLog) -> None:
        super().__init__(sysid, home, config, nacks, log)
        self.upload: Optional[Upload] = None
        # MissionItemProtocol's once-per-transfer warnings (reset by init_send_requests).
        self.item_warning_sent = False
        self.request_warning_sent = False

    def uploading(self) -> bool:
        return self.upload is not None

    def reset(self, now: float, busy_s: float) -> None:
        super().reset(now, busy_s)
        self.upload = None

    def _receiving(self, mtype: int) -> Optional[Upload]:
        """The upload of this plan type in progress, if any."""
        up = self.upload
        return up if up is not None and up.mission_type == mtype else None

    # -- read-back -----------------------------------------------------------

    def _rewrites(self, mission_type: int) -> bool:
        return mission_type == mav.MISSION_TYPE_MISSION and self.config.rewrite_readback

    def readback_count(self, mission_type: int) -> int:
        n = len(self.mission(mission_type))
        # ArduPilot's item 0 is its home, there even with no mission.
        return max(n, 1) if self._rewrites(mission_type) else n

    def readback(self, mission_type: int) -> list[MissionItem]:
        return [self.readback_item(mission_type, seq)
                for seq in range(self.readback_count(mission_type))]

    def readback_item(self, mission_type: int, seq: int) -> MissionItem:
        """Item `seq` (below `readback_count`) as a download reads it back. One item per
        request, as an autopilot reads its storage: rewriting the whole mission for each
        request made a 1 000-item download take 4 s on loopback."""
        if not self._rewrites(mission_type):
            return self.mission(mission_type)[seq]
        # AP_Mission::read_cmd_from_storage: item 0 is the vehicle's home.
        item = self.home.as_item() if seq == 0 else self.mission(mission_type)[seq]
        return storage_ardupilot.readback(item, self.running_nav_index)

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
            "MISSION_REQUEST_INT": self._on_request_int,
            "MISSION_REQUEST": self._on_request_float,
            "MISSION_CLEAR_ALL": self._on_clear,
            "MISSION_ACK": self._on_ack,
        }.get(kind)
        if handler is None:
            return []
        return handler(msg, src, now)

    def _complete(self, mtype: int, items: list[MissionItem], src) -> list:
        """MissionItemProtocol::transfer_is_complete: Waypoints' complete()
        says "Flight plan received" before the ACK."""
        self._store(mtype, items)
        out = [self._ack(src, MAV.MAV_MISSION_ACCEPTED, mtype)]
        if self.accepted_to_drop > 0:
            self.accepted_to_drop -= 1
            self.log.add("accepted not sent (--drop-accepted)")
            out = []
        if mtype == mav.MISSION_TYPE_MISSION:
            out.insert(0, statustext(MAV.MAV_SEVERITY_INFO, "Flight plan received"))
        return out

    def _on_count(self, msg, src, now) -> list:
        mtype = getattr(msg, "mission_type", 0)
        self.log.add(f"count {msg.count} type {mtype} from {src[0]}/{src[1]}")
        if self._storage_not_ready(now):
            return [self._ack(src, MAV.MAV_MISSION_NO_SPACE, mtype)]
        if mtype not in PLAN_TYPES:
            # GCS_MAVLINK::handle_mission_count: no protocol for this type.
            self.log.add(f"unsupported mission_type {mtype}")
            self.uploads_failed += 1
            return [self._ack(src, MAV.MAV_MISSION_UNSUPPORTED, mtype)]
        up = self.upload
        if up is not None and up.partner != src:
            # MissionItemProtocol::cancel_upload: only the uploader may start over.
            self.log.add(f"denied: upload from {up.partner[0]}/{up.partner[1]} in progress")
            self.log.count("nacks_sent")
            self.uploads_failed += 1
            return [self._ack(src, MAV.MAV_MISSION_DENIED, mtype)]
        if up is not None:
            self.log.add(f"upload restarted at seq {up.expected}")
            self.upload = None
        if self._too_many(msg.count):
            # MissionItemProtocol::handle_mission_count: count > max_items().
            return [self._ack(src, MAV.MAV_MISSION_NO_SPACE, mtype),
                    statustext(MAV.MAV_SEVERITY_WARNING, f"Only {self.config.max_items} items are supported")]
        if msg.count == 0:
            # The spec, and ArduPilot: uploading zero items completes at once (a clear).
            return self._complete(mtype, [], src)
        self.upload = Upload(src, mtype, msg.count, last_receive=now)
        self.item_warning_sent = self.request_warning_sent = False
        return [self._request(self.upload, now)]

    def _item(self, msg) -> tuple[int, Optional[MissionItem]]:
        if msg.get_type() == "MISSION_ITEM":
            return storage_ardupilot.item_from_float(msg, MissionItem)
        return MAV.MAV_MISSION_ACCEPTED, MissionItem.from_item_int(msg)

    def _on_item(self, msg, src, now) -> list:
        """GCS_MAVLINK::handle_mission_item, then MissionItemProtocol::handle_mission_item."""
        mtype = getattr(msg, "mission_type", 0)
        result, item = self._item(msg)
        if item is None:
            self.log.add(f"item {msg.seq} refused: {mav.result_name(result)}")
            return [self._ack(src, result, mtype)]
        if mtype not in PLAN_TYPES:
            return [self._ack(src, MAV.MAV_MISSION_UNSUPPORTED, mtype)]
        out = []
        if msg.get_type() == "MISSION_ITEM" and not self.item_warning_sent:
            self.item_warning_sent = True
            out.append(statustext(MAV.MAV_SEVERITY_WARNING, "got MISSION_ITEM; GCS should send MISSION_ITEM_INT"))
        up = self._receiving(mtype)
        if up is None:
            self.log.add(f"error: item {msg.seq} from {src[0]}/{src[1]} type {mtype}, no upload")
            return out + [self._ack(src, MAV.MAV_MISSION_ERROR, mtype)]
        self.log.add(f"item {msg.seq}")
        if item.seq != up.expected:
            return out + self._wrong_seq(up, item, src, now)
        if src != up.partner:
            self.log.add(f"denied: item {item.seq} from {src[0]}/{src[1]}")
            return out + [self._ack(src, MAV.MAV_MISSION_DENIED, mtype)]
        result = self._injected_nack(item.seq)
        if result is None:
            result = self._check(item, up)
        if result != MAV.MAV_MISSION_ACCEPTED:
            # The upload ends: receiving = false.
            self._fail(f"refused item {item.seq}: {mav.result_name(result)}")
            return out + [self._ack(src, result, mtype)]
        up.last_receive = now
        up.items.append(item)
        if up.expected < up.count:
            return out + [self._request(up, now)]
        self.upload = None
        return out + self._complete(mtype, up.items, src)

    def _check(self, item: MissionItem, up: Upload) -> int:
        if up.mission_type == mav.MISSION_TYPE_MISSION:
            return storage_ardupilot.check(item, up.count)
        # Fence and rally storage is not imitated beyond the frame.
        return MAV.MAV_MISSION_ACCEPTED if item.frame in mav.SUPPORTED_FRAMES \
            else MAV.MAV_MISSION_UNSUPPORTED_FRAME

    def _wrong_seq(self, up: Upload, item: MissionItem, src, now) -> list:
        mode = self.config.wrong_seq
        if mode == WRONG_SEQ_IGNORE:
            up.last_receive = now
            self.log.add(f"ignored: got {item.seq}, want {up.expected}")
            return []
        self.log.add(f"invalid_sequence: got {item.seq}, want {up.expected}")
        self.log.count("invalid_sequence_sent")
        ack = self._ack(src, MAV.MAV_MISSION_INVALID_SEQUENCE, up.mission_type)
        if mode == WRONG_SEQ_REREQUEST:
            up.last_receive = now
            return [ack, self._request(up, now)]
        return [ack]

    def _on_request_list(self, msg, src, now) -> list:
        mtype = getattr(msg, "mission_type", 0)
        if self._receiving(mtype) is not None:
            # MissionItemProtocol::handle_mission_request_list: no download during an upload.
            self.log.add("download denied: upload in progress")
            return [self._ack(src, MAV.MAV_MISSION_DENIED, mtype)]
        count = self.readback_count(mtype)
        self.log.add(f"download: count {count} type {mtype}")
        return [MAV.MAVLink_mission_count_message(src[0], src[1], count, mtype)]

    def _in_range(self, mtype: int, seq: int) -> bool:
        return 0 <= seq < self.readback_count(mtype)

    def _on_request_int(self, msg, src, now) -> list:
        """MissionItemProtocol::handle_mission_request_int."""
        mtype = getattr(msg, "mission_type", 0)
        if self._receiving(mtype) is not None:
            self.log.add(f"request {msg.seq} denied: upload in progress")
            return [self._ack(src, MAV.MAV_MISSION_DENIED, mtype)]
        if not self._in_range(mtype, msg.seq):
            # "try to educate the GCS on the actual size of the mission"
            self.log.add(f"download: request {msg.seq} out of range")
            return [MAV.MAVLink_mission_count_message(src[0], src[1], self.readback_count(mtype), mtype),
                    self._ack(src, MAV.MAV_MISSION_INVALID_SEQUENCE, mtype)]
        return [self.readback_item(mtype, msg.seq).to_item_int(src[0], src[1])]

    def _on_request_float(self, msg, src, now) -> list:
        """MissionItemProtocol::handle_mission_request: no upload check, and
        the item converted to float with a warning once per transfer."""
        mtype = getattr(msg, "mission_type", 0)
        if not self._in_range(mtype, msg.seq):
            self.log.add(f"download: request {msg.seq} out of range")
            return [self._ack(src, MAV.MAV_MISSION_INVALID_SEQUENCE, mtype)]
        item = self.readback_item(mtype, msg.seq)
        out = []
        if not self.request_warning_sent:
            self.request_warning_sent = True
            out.append(statustext(MAV.MAV_SEVERITY_WARNING, "got MISSION_REQUEST; use MISSION_REQUEST_INT!"))
        xy = storage_ardupilot.float_xy(item) if self.config.rewrite_readback else None
        return out + [item.to_item_float(src[0], src[1], xy)]

    def _on_clear(self, msg, src, now) -> list:
        """GCS_MAVLINK::handle_mission_clear_all, then MissionItemProtocol::handle_mission_clear_all."""
        mtype = getattr(msg, "mission_type", 0)
        if mtype not in PLAN_TYPES:
            # No protocol for MAV_MISSION_TYPE_ALL either.
            return [self._ack(src, MAV.MAV_MISSION_UNSUPPORTED, mtype)]
        up = self.upload
        if up is not None and up.partner != src:
            # cancel_upload sends DENIED, and the clear then answers ERROR too.
            self.log.add("clear denied: upload in progress")
            return [self._ack(src, MAV.MAV_MISSION_DENIED, mtype), self._ack(src, MAV.MAV_MISSION_ERROR, mtype)]
        if up is not None:
            self._fail(f"upload abandoned by clear at seq {up.expected}")
        if mtype == mav.MISSION_TYPE_MISSION and self.running_nav_index is not None:
            # AP_Mission::clear refuses while the mission runs.
            self.log.add("clear refused: mission running")
            return [self._ack(src, MAV.MAV_MISSION_ERROR, mtype)]
        self.stores[mtype] = []
        self.changed = True
        self.log.add(f"clear type {mtype}")
        return [self._ack(src, MAV.MAV_MISSION_ACCEPTED, mtype)]

    def _on_ack(self, msg, src, now) -> list:
        # GCS_MAVLINK::handle_common_mission_message: MISSION_ACK is "not used",
        # so an upload is not cancelled by it (and a download has no state).
        self.log.add(f"gcs ack {mav.result_name(msg.type)} type {getattr(msg, 'mission_type', 0)} ignored")
        return []

    # -- timers ------------------------------------------------------------

    def tick(self, now: float) -> list:
        """MissionItemProtocol::update."""
        up = self.upload
        if up is None:
            return []
        if now - up.last_receive > self.config.upload_timeout_s:
            self._fail(f"timeout: cancelled at seq {up.expected}")
            self.log.count("nacks_sent")
            # MissionItemProtocol_Waypoints::timeout says so first.
            return [statustext(MAV.MAV_SEVERITY_WARNING, "Mission upload timeout"),
                    self._ack(up.partner, MAV.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)]
        if now - up.last_request > self.config.rerequest_s:
            self.log.add(f"rerequest {up.expected}")
            self.log.count("rerequests")
            return [self._request(up, now)]
        return []
