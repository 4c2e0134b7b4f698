"""The vehicle side of the mission protocol as PX4 plays it, written from
`src/modules/mavlink/mavlink_mission.cpp` (MavlinkMissionManager) and
`mavlink_mission.h`. Each branch names the function it comes from.

PX4 has one transfer state for all plan types: IDLE, SENDLIST (a download)
or GETLIST (an upload), with one partner, one mission type, one `transfer_seq`
that both directions share, and an int/float mode that follows the last
message (`_int_mode`, false at boot). It has no home item: seq 0 is the first
mission item. It answers wrong or late messages with STATUSTEXTs; their text
ends with a tab, the mark PX4 puts on messages that also exist as events.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from . import mav, storage_px4
from .mav import MAV
from .mission import PLAN_TYPES, MissionItem, ServerBase, statustext

IDLE, SENDLIST, GETLIST = "idle", "sendlist", "getlist"

RETRY_TIMEOUT_S = 0.25  # MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT
PROTOCOL_TIMEOUT_S = 5.0  # MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT

COMP_ID_MISSIONPLANNER = 190


def _critical(text: str):
    """Mavlink::send_statustext_critical."""
    return statustext(MAV.MAV_SEVERITY_CRITICAL, text + "\t")


@dataclass
class Stored:
    """An item as received (for the dump and the flight) and as PX4 keeps it."""
    received: MissionItem
    px4: storage_px4.Px4Item


@dataclass
class Transfer:
    state: str = IDLE
    mission_type: int = MAV.MAV_MISSION_TYPE_MISSION
    partner: tuple[int, int] = (0, 0)
    seq: int = 0
    count: int = 0
    current_seq: int = -1  # the seq of the uploaded item marked current
    items: list[Stored] = field(default_factory=list)
    last_recv: Optional[float] = None
    last_sent: Optional[float] = None


class Px4MissionServer(ServerBase):
    def __init__(self, *args) -> None:
        super().__init__(*args)
        self.t = Transfer()
        self.int_mode = False
        # Static in PX4 (shared by its MAVLink instances); set while an upload runs.
        self.transfer_in_progress = False
        self.stored: dict[int, list[Stored]] = {}
        self.current_seq = -1

    def uploading(self) -> bool:
        return self.t.state == GETLIST

    def reset(self, now: float, busy_s: float) -> None:
        super().reset(now, busy_s)
        self.stored.clear()
        self.t = Transfer()
        self.int_mode = False
        self.transfer_in_progress = False

    def _count_of(self, mtype: int) -> int:
        """current_item_count: 0 for a type outside the three plans."""
        return len(self.stored.get(mtype, [])) if mtype in PLAN_TYPES else 0

    def _max_of(self, mtype: int) -> Optional[int]:
        """current_max_item_count: 0 outside the three plans; the plans' own
        limit is a board setting, --max-items here."""
        return self.config.max_items if mtype in PLAN_TYPES else 0

    def _put(self, mtype: int, items: list[Stored]) -> None:
        self.stored[mtype] = items
        self._store(mtype, [s.received for s in items])

    def readback(self, mission_type: int) -> list[MissionItem]:
        """The plan as a MISSION_REQUEST_INT download returns it."""
        return [self._format(mission_type, seq, True) for seq in range(self._count_of(mission_type))]

    def _format(self, mtype: int, seq: int, int_mode: bool) -> MissionItem:
        stored = self.stored[mtype][seq]
        if not self.config.rewrite_readback:
            return stored.received
        current = 1 if mtype == mav.MISSION_TYPE_MISSION and seq == self.current_seq else 0
        return storage_px4.format_item(stored.px4, seq, current, mtype, int_mode, MissionItem)

    # -- sending -------------------------------------------------------------

    def _ack(self, to: tuple[int, int], result: int):
        """send_mission_ack: the mission type is the transfer's, not the message's."""
        return MAV.MAVLink_mission_ack_message(to[0], to[1], result, self.t.mission_type)

    def _request(self, now: float):
        """send_mission_request, as MISSION_REQUEST_INT or MISSION_REQUEST by the int mode."""
        t = self.t
        t.last_sent = now
        kind = MAV.MAVLink_mission_request_int_message if self.int_mode else MAV.MAVLink_mission_request_message
        return kind(t.partner[0], t.partner[1], t.seq, t.mission_type)

    def _item(self, seq: int, now: float):
        """send_mission_item."""
        t = self.t
        t.last_sent = now
        item = self._format(t.mission_type, seq, self.int_mode)
        if self.int_mode:
            return item.to_item_int(t.partner[0], t.partner[1])
        return item.to_item_float(t.partner[0], t.partner[1])

    def _idle(self) -> None:
        self.t.state = IDLE

    # -- messages --------------------------------------------------------------

    def handle(self, msg, src: tuple[int, int], now: float) -> list:
        kind = msg.get_type()
        if kind not in _HANDLERS:
            return []
        # CHECK_SYSID_COMPID_MISSION: our sysid exactly (not broadcast), our
        # component, the mission planner's or all.
        if msg.target_system != self.sysid or msg.target_component not in (mav.COMP_ID, COMP_ID_MISSIONPLANNER, 0):
            return []
        if kind in ("MISSION_ITEM_INT", "MISSION_REQUEST_INT"):
            self.int_mode = True  # handle_mission_item_int / handle_mission_request_int
        elif kind in ("MISSION_ITEM", "MISSION_REQUEST"):
            self.int_mode = False
        return getattr(self, _HANDLERS[kind])(msg, src, now)

    def _on_count(self, msg, src, now) -> list:
        """handle_mission_count."""
        t = self.t
        mtype = getattr(msg, "mission_type", 0)
        self.log.add(f"count {msg.count} type {mtype} from {src[0]}/{src[1]}")
        if t.state == IDLE:
            t.last_recv = now
            if self.transfer_in_progress:
                return [self._ack(src, MAV.MAV_MISSION_ERROR)]
            if self._storage_not_ready(now):
                return [self._ack(src, MAV.MAV_MISSION_NO_SPACE)]
            self.transfer_in_progress = True
            t.partner, t.mission_type = src, mtype
            limit = self._max_of(mtype)  # 0 for a type outside the plans: NO_SPACE
            if limit is not None and msg.count > limit:
                self.transfer_in_progress = False
                self.uploads_failed += 1
                self.log.add(f"no_space: {msg.count} > {limit}")
                return [self._ack(src, MAV.MAV_MISSION_NO_SPACE)]
            if msg.count == 0:
                # A clear: "staying in state MAVLINK_WPM_STATE_IDLE".
                self.transfer_in_progress = False
                if mtype in PLAN_TYPES:
                    self._put(mtype, [])
                return [self._ack(src, MAV.MAV_MISSION_ACCEPTED)]
            t.state, t.seq, t.count, t.current_seq, t.items = GETLIST, 0, msg.count, -1, []
        elif t.state == GETLIST:
            t.last_recv = now
            if src != t.partner:
                return [self._ack(src, MAV.MAV_MISSION_ERROR)]
            if t.seq != 0:
                # Busy: the upload goes on, this count is refused.
                self.log.add(f"count refused: already receiving seq {t.seq}")
                return [_critical("WPM: REJ. CMD: Busy"), self._ack(t.partner, MAV.MAV_MISSION_ERROR)]
            # Before item 0 "looks like our MISSION_REQUEST was lost": ask again.
        else:
            return [_critical("WPM: IGN MISSION_COUNT: Busy"), self._ack(src, MAV.MAV_MISSION_ERROR)]
        return [self._request(now)]

    def _on_item(self, msg, src, now) -> list:
        """handle_mission_item_both."""
        t = self.t
        if src != t.partner:
            return [_critical("REJ. MIS ITEM: partner id mismatch")]
        if getattr(msg, "mission_type", 0) != t.mission_type:
            return [self._ack(t.partner, MAV.MAV_MISSION_ERROR)]
        if t.state == IDLE:
            if t.seq == msg.seq + 1:
                # "Assume this is a duplicate": the GCS lost our final ACK.
                self.log.add(f"re-ack: item {msg.seq} again")
                return [self._ack(t.partner, MAV.MAV_MISSION_ACCEPTED)]
            return [_critical("IGN MISSION_ITEM: No transfer"), self._ack(t.partner, MAV.MAV_MISSION_ERROR)]
        if t.state == SENDLIST:
            return [_critical("IGN MISSION_ITEM: Busy"), self._ack(t.partner, MAV.MAV_MISSION_ERROR)]
        t.last_recv = now
        if msg.seq != t.seq:
            # "Item sequence not expected, ignore item": the retry timer asks again.
            self.log.add(f"ignored item {msg.seq}, want {t.seq}")
            return []
        self.log.add(f"item {msg.seq}")
        result, stored = storage_px4.parse(msg, self.int_mode)
        injected = self._injected_nack(msg.seq)
        if injected is not None:
            return self._end_upload([self._ack(t.partner, injected)])
        if result != MAV.MAV_MISSION_ACCEPTED:
            self.log.add(f"invalid item {msg.seq}: {mav.result_name(result)}")
            return self._end_upload([_critical("IGN MISSION_ITEM: Invalid item"), self._ack(t.partner, result)])
        if self._check_failed(stored):
            return self._end_upload([self._ack(t.partner, MAV.MAV_MISSION_ERROR)])
        received = MissionItem.from_item_int(msg) if self.int_mode else MissionItem.from_item_float(msg)
        t.items.append(Stored(received, stored))
        if msg.current:
            t.current_seq = msg.seq
        t.seq = msg.seq + 1
        if t.seq < t.count:
            return [self._request(now)]
        # All received: the inactive storage becomes the active plan.
        self._idle()
        self.transfer_in_progress = False
        self._put(t.mission_type, t.items)
        if t.mission_type == mav.MISSION_TYPE_MISSION:
            self.current_seq = t.current_seq
        self.log.add(f"accepted {len(t.items)} items type {t.mission_type}")
        return [self._ack(t.partner, MAV.MAV_MISSION_ACCEPTED)]

    def _check_failed(self, stored: storage_px4.Px4Item) -> bool:
        """The checks of handle_mission_item_both: no fence or rally command in
        a flight plan, at least three vertices to a fence polygon."""
        mtype = self.t.mission_type
        if mtype == MAV.MAV_MISSION_TYPE_MISSION:
            return stored.nav_cmd in storage_px4.FENCE_OR_RALLY_COMMANDS
        if mtype == MAV.MAV_MISSION_TYPE_FENCE:
            return stored.nav_cmd in storage_px4.FENCE_POLYGONS and stored.land_precision < 3  # vertex_count
        return False

    def _end_upload(self, out: list) -> list:
        self._idle()
        self.transfer_in_progress = False
        self.uploads_failed += 1
        return out

    def _on_request_list(self, msg, src, now) -> list:
        """handle_mission_request_list."""
        t = self.t
        mtype = getattr(msg, "mission_type", 0)
        if t.seq == self._count_of(t.mission_type):
            # "If all mission items have been sent ... we can proceed even if
            # MISSION_ACK was never received" (whatever the state).
            self._idle()
        if t.state == IDLE or (t.state == SENDLIST and t.mission_type == mtype and src == t.partner):
            t.last_recv = now
            t.state, t.mission_type = SENDLIST, mtype
            t.seq, t.count, t.partner = 0, self._count_of(mtype), src
            t.last_sent = now
            self.log.add(f"download: count {t.count} type {mtype}")
            return [MAV.MAVLink_mission_count_message(src[0], src[1], t.count, mtype)]
        return [statustext(MAV.MAV_SEVERITY_INFO, "Mission download request ignored, already active\t")]

    def _on_request(self, msg, src, now) -> list:
        """handle_mission_request_both."""
        t = self.t
        if src != t.partner:
            return [_critical("WPM: REJ. CMD: partner id mismatch")]
        if t.state == IDLE:
            return []  # "Silently ignore this as some OSDs have buggy mission protocol implementations"
        if t.state == GETLIST:
            return [_critical("WPM: REJ. CMD: Busy")]
        if getattr(msg, "mission_type", 0) != t.mission_type:
            return []
        t.last_recv = now
        if msg.seq == t.seq and t.seq < t.count:
            t.seq += 1
        elif msg.seq != t.seq - 1:
            # Older or later than expected: the download is aborted.
            self.log.add(f"download aborted: request {msg.seq}, expected {t.seq}")
            self._idle()
            return [self._ack(t.partner, MAV.MAV_MISSION_ERROR), _critical("WPM: REJ. CMD: Req. WP was unexpected")]
        if msg.seq < self._count_of(t.mission_type):
            return [self._item(msg.seq, now)]
        self._idle()
        return [self._ack(t.partner, MAV.MAV_MISSION_ERROR), _critical("WPM: REJ. CMD: Req. WP was unexpected")]

    def _on_ack(self, msg, src, now) -> list:
        """handle_mission_ack."""
        t = self.t
        if src != t.partner:
            return [_critical("REJ. WP CMD: partner id mismatch")]
        if t.state == SENDLIST and t.mission_type == getattr(msg, "mission_type", 0):
            # Any ACK ends a download, whatever its result.
            t.last_recv = now
            self._idle()
            self.log.add("download ended by the GCS's ack")
        elif t.state == GETLIST:
            if msg.type == MAV.MAV_MISSION_UNSUPPORTED:
                # The GCS cannot do this mode: switch between int and float and ask again.
                self.int_mode = not self.int_mode
                return [self._request(now)]
            if msg.type == MAV.MAV_MISSION_OPERATION_CANCELLED:
                self.log.add("upload cancelled by the GCS")
                return self._end_upload([])
        return []

    def _on_clear(self, msg, src, now) -> list:
        """handle_mission_clear_all: only when idle; busy gets a STATUSTEXT and no ACK."""
        t = self.t
        if t.state != IDLE:
            return [_critical("WPM: IGN CLEAR CMD: Busy")]
        t.last_recv = now
        mtype = getattr(msg, "mission_type", 0)
        t.mission_type = mtype  # "this is needed for the returned ack"
        for plan in (PLAN_TYPES if mtype == mav.MISSION_TYPE_ALL else (mtype,)):
            if plan in PLAN_TYPES:
                self.stored[plan] = []
                self.stores[plan] = []
        self.changed = True
        self.log.add(f"clear type {mtype}")
        return [MAV.MAVLink_mission_ack_message(src[0], src[1], MAV.MAV_MISSION_ACCEPTED, mtype)]

    # -- timers ----------------------------------------------------------------

    def tick(self, now: float) -> list:
        """MavlinkMissionManager::send, its timeout part."""
        t = self.t
        if t.state == GETLIST and t.last_sent is not None and now - t.last_sent > self.config.rerequest_s:
            self.log.count("rerequests")
            return [self._request(now)]
        if t.state != IDLE and t.last_recv is not None and now - t.last_recv > self.config.upload_timeout_s:
            # No MISSION_ACK: the GCS is told in a STATUSTEXT only.
            self.log.add(f"timeout in state {t.state}")
            if t.state == GETLIST:
                self.uploads_failed += 1
            self._idle()
            self.transfer_in_progress = False
            return [_critical("Operation timeout")]
        if t.state == IDLE:
            t.last_sent = t.last_recv = None
        return []


_HANDLERS = {
    "MISSION_COUNT": "_on_count",
    "MISSION_ITEM_INT": "_on_item",
    "MISSION_ITEM": "_on_item",
    "MISSION_REQUEST_LIST": "_on_request_list",
    "MISSION_REQUEST_INT": "_on_request",
    "MISSION_REQUEST": "_on_request",
    "MISSION_CLEAR_ALL": "_on_clear",
    "MISSION_ACK": "_on_ack",
}
