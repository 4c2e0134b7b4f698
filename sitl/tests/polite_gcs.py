"""A GCS for lossy links to a vehicle that does not forgive much (MAVSDK's
MissionRawServer, see sitl/README.md): one request at a time, in order, each
retried a few times; a transfer the vehicle has given up on is started over.

It differs from `gcs.Gcs` (written for the mock) where MAVSDK's vehicle side
needs it:
- upload: MAVSDK gives up silently after 5 unanswered requests and ignores a
  MISSION_COUNT while an upload runs (BUSY to its app, nothing on the wire), so
  after a stall the whole upload is started over once the old one is dead; a
  lost final ACK is met the same way (the upload is simply repeated);
- download: MAVSDK stops answering an item it has sent 5 times, and a stale
  repeated request rewinds it so that it ignores the next in-order one. After
  two unanswered tries the previous item is asked once more (which re-aligns
  it), and after that a MISSION_ACK(OPERATION_CANCELLED) ends the transfer and
  the download starts over.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Optional

from gcs import Gcs, Item, M


@dataclass
class Stats:
    attempts: int = 0
    restarts: int = 0
    requests_sent: int = 0
    realigns: int = 0
    notes: list[str] = field(default_factory=list)


class PoliteGcs(Gcs):
    def _mission_msg(self, types, target, mission_type, timeout):
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.recv(types, left)
            if m is None:
                return None
            if m.get_srcSystem() != target:
                continue
            if getattr(m, "mission_type", mission_type) != mission_type:
                continue
            return m

    # -- upload -----------------------------------------------------------------

    def upload(self, target: int, items: list[Item], mission_type: int = 0, step_timeout: float = 0.25,
               stall_timeout: float = 3.0, final_quiet: float = 1.2, total_timeout: float = 40.0,
               stats: Optional[Stats] = None) -> Optional[int]:
        """Returns the vehicle's final MISSION_ACK type, or None if it never came.

        `stall_timeout` should exceed the vehicle's give-up time (MAVSDK: 5 requests one
        protocol timeout apart, 2.5 s by default); `final_quiet`, the silence after the last
        item that means its ACK was lost, should exceed one or two of its timeouts."""
        stats = stats if stats is not None else Stats()
        deadline = time.monotonic() + total_timeout
        conn = self.conn
        while time.monotonic() < deadline:
            stats.attempts += 1
            # Announce until the first request (a count repeated while the vehicle
            # already runs this upload is ignored by MAVSDK).
            first = None
            announce_until = min(deadline, time.monotonic() + stall_timeout)
            while first is None and time.monotonic() < announce_until:
                conn.mav.mission_count_send(target, 1, len(items), mission_type)
                first = self._mission_msg(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                                          target, mission_type, step_timeout)
            m = first
            last_heard = time.monotonic()
            last_sent = None

            def quiet_limit():
                # After the last item the vehicle either ACKed (and is done) or asks for it
                # again within its 0.5 s timeout: a shorter silence means the ACK was lost.
                return final_quiet if last_sent == len(items) - 1 else stall_timeout

            while m is not None or time.monotonic() - last_heard < quiet_limit():
                if time.monotonic() >= deadline:
                    return None
                if m is None:
                    m = self._mission_msg(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                                          target, mission_type, step_timeout)
                    continue
                last_heard = time.monotonic()
                if m.get_type() == "MISSION_ACK":
                    if m.type == M.MAV_MISSION_ACCEPTED:
                        return m.type
                    if m.type != M.MAV_MISSION_INVALID_SEQUENCE:
                        return m.type
                elif 0 <= m.seq < len(items):
                    items[m.seq].send(conn, target)
                    last_sent = m.seq
                m = None
            # Nothing for stall_timeout: the vehicle gave up (or our final ACK was lost).
            # Its upload is over by now, so a new count starts a fresh one.
            stats.restarts += 1
            stats.notes.append(f"upload stalled (attempt {stats.attempts}), starting over")
        return None

    # -- download ---------------------------------------------------------------

    def download(self, target: int, mission_type: int = 0, step_timeout: float = 0.25, tries: int = 2,
                 settle: float = 0.6, total_timeout: float = 40.0, stats: Optional[Stats] = None):
        """Returns the MISSION_ITEM_INT messages, or None."""
        stats = stats if stats is not None else Stats()
        deadline = time.monotonic() + total_timeout
        conn = self.conn
        while time.monotonic() < deadline:
            stats.attempts += 1
            count = None
            while count is None and time.monotonic() < deadline:
                conn.mav.mission_request_list_send(target, 1, mission_type)
                m = self._mission_msg(["MISSION_COUNT"], target, mission_type, step_timeout)
                if m is not None:
                    count = m.count
            if count is None:
                return None
            items: list = []
            failed = False
            while len(items) < count and not failed:
                seq = len(items)
                got = self._request(target, seq, mission_type, step_timeout, tries, stats)
                if got is None and seq > 0:
                    # Re-align a vehicle that a stale request rewound: ask the previous
                    # item once more (a repeat it accepts), then this one again.
                    stats.realigns += 1
                    self._request(target, seq - 1, mission_type, step_timeout, 1, stats)
                    got = self._request(target, seq, mission_type, step_timeout, tries, stats)
                if got is None:
                    failed = True
                else:
                    items.append(got)
            if not failed:
                conn.mav.mission_ack_send(target, 1, M.MAV_MISSION_ACCEPTED, mission_type)
                return items
            # End the vehicle's transfer, if it still has one, and start over once the
            # cancel cannot arrive after the new request (a link may hold a packet back
            # until the next one; the relay's hold is 0.5 s at most).
            conn.mav.mission_ack_send(target, 1, M.MAV_MISSION_OPERATION_CANCELLED, mission_type)
            time.sleep(settle)
            stats.restarts += 1
            stats.notes.append(f"download stuck at item {len(items)} of {count}, starting over")
        return None

    def _request(self, target, seq, mission_type, step_timeout, tries, stats):
        for _ in range(tries):
            self.conn.mav.mission_request_int_send(target, 1, seq, mission_type)
            stats.requests_sent += 1
            until = time.monotonic() + step_timeout
            while True:
                left = until - time.monotonic()
                if left <= 0:
                    break
                m = self._mission_msg(["MISSION_ITEM_INT"], target, mission_type, left)
                if m is not None and m.seq == seq:
                    return m
        return None

    # -- clear ------------------------------------------------------------------

    def clear(self, target: int, mission_type: int = 0, step_timeout: float = 0.3, tries: int = 15):
        for _ in range(tries):
            self.conn.mav.mission_clear_all_send(target, 1, mission_type)
            m = self._mission_msg(["MISSION_ACK"], target, mission_type, step_timeout)
            if m is not None:
                return m.type
        return None
