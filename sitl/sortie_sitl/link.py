"""UDP transport with seeded fault injection in each direction.

`FaultyPipe` is pure (no sockets, the time is passed in) so its behaviour can
be tested on its own; `UdpEndpoint` is the socket with pymavlink's `udpin` /
`udpout` meaning; `Link` joins them.
"""

from __future__ import annotations

import errno
import heapq
import random
import socket
from dataclasses import dataclass
from typing import Optional

# A packet held back for reordering goes out after the next packet, or after
# this long if no next packet comes (otherwise it could be held forever).
REORDER_HOLD_S = 0.5


@dataclass(frozen=True)
class PipeFaults:
    drop: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    latency_s: float = 0.0

    @property
    def any(self) -> bool:
        return bool(self.drop or self.duplicate or self.reorder or self.latency_s)


class FaultyPipe:
    """One direction of the link: packets go in, come out due at some time,
    maybe dropped, doubled, swapped with the next one or delayed."""

    def __init__(self, faults: PipeFaults, rng: random.Random) -> None:
        self.faults = faults
        self._rng = rng
        self._queue: list[tuple[float, int, bytes]] = []
        self._order = 0
        self._held: Optional[tuple[float, bytes]] = None
        self.dropped = 0
        self.duplicated = 0
        self.reordered = 0

    def _schedule(self, data: bytes, at: float) -> None:
        self._order += 1
        heapq.heappush(self._queue, (at, self._order, data))

    def push(self, data: bytes, now: float) -> None:
        # Draw all three numbers for every packet so that the fault pattern
        # for a seed does not depend on which probabilities are set.
        r_drop, r_dup, r_reorder = self._rng.random(), self._rng.random(), self._rng.random()
        if r_drop < self.faults.drop:
            self.dropped += 1
            return
        at = now + self.faults.latency_s
        copies = 1
        if r_dup < self.faults.duplicate:
            copies = 2
            self.duplicated += 1
        if self._held is not None:
            for _ in range(copies):
                self._schedule(data, at)
            self._schedule(self._held[1], at)
            self._held = None
            return
        if r_reorder < self.faults.reorder:
            self.reordered += 1
            self._held = (now, data)
            for _ in range(copies - 1):
                self._schedule(data, at)
            return
        for _ in range(copies):
            self._schedule(data, at)

    def due(self, now: float) -> list[bytes]:
        if self._held is not None and now - self._held[0] >= REORDER_HOLD_S:
            self._schedule(self._held[1], self._held[0] + REORDER_HOLD_S + self.faults.latency_s)
            self._held = None
        out = []
        while self._queue and self._queue[0][0] <= now:
            out.append(heapq.heappop(self._queue)[2])
        return out

    def clear(self) -> None:
        self._queue.clear()
        self._held = None

    @property
    def pending(self) -> bool:
        return bool(self._queue) or self._held is not None


class LinkError(ValueError):
    pass


def parse_url(url: str) -> tuple[str, str, int]:
    """`udpin:HOST:PORT` / `udp:HOST:PORT` (listen) or `udpout:HOST:PORT` (send)."""
    parts = url.split(":")
    if len(parts) != 3:
        raise LinkError(f"link {url!r}: expected udpin:HOST:PORT or udpout:HOST:PORT")
    mode, host, port_text = parts
    mode = {"udp": "udpin"}.get(mode, mode)
    if mode not in ("udpin", "udpout"):
        raise LinkError(f"link {url!r}: unsupported kind {mode!r} (use udpin or udpout)")
    try:
        port = int(port_text)
    except ValueError:
        raise LinkError(f"link {url!r}: port {port_text!r} is not a number") from None
    if not 0 <= port <= 65535 or (mode == "udpout" and port == 0):
        raise LinkError(f"link {url!r}: port {port} out of range")
    return mode, host, port


class UdpEndpoint:
    """`udpin` binds HOST:PORT and replies to whoever wrote last (as pymavlink
    and the mavlink crate do); `udpout` binds an ephemeral port, sends to
    HOST:PORT and accepts datagrams from anyone."""

    def __init__(self, url: str) -> None:
        self.mode, host, port = parse_url(url)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        try:
            if self.mode == "udpin":
                self.sock.bind((host, port))
                self.peer: Optional[tuple[str, int]] = None
            else:
                self.sock.bind(("0.0.0.0", 0))
                self.peer = (socket.gethostbyname(host), port)
        except OSError as e:
            self.sock.close()
            raise LinkError(f"link {url!r}: {e}") from e

    @property
    def local_port(self) -> int:
        return self.sock.getsockname()[1]

    def fileno(self) -> int:
        return self.sock.fileno()

    def recv_all(self) -> list[bytes]:
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except BlockingIOError:
                return out
            except ConnectionRefusedError:
                # An ICMP "port unreachable" for an earlier send (GCS not up yet).
                continue
            if self.mode == "udpin":
                self.peer = addr
            out.append(data)

    def send(self, data: bytes) -> bool:
        if self.peer is None:
            return False
        try:
            self.sock.sendto(data, self.peer)
            return True
        except OSError as e:
            # Nobody listening yet, or a full buffer: UDP may lose packets.
            if e.errno in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENOBUFS, errno.EWOULDBLOCK):
                return False
            raise

    def close(self) -> None:
        self.sock.close()


class Link:
    """A UDP endpoint seen through a faulty pipe each way."""

    def __init__(self, endpoint: UdpEndpoint, faults_in: PipeFaults, faults_out: PipeFaults, seed: int) -> None:
        self.endpoint = endpoint
        self.inbound = FaultyPipe(faults_in, random.Random(f"{seed}:in"))
        self.outbound = FaultyPipe(faults_out, random.Random(f"{seed}:out"))

    def receive(self, now: float) -> list[bytes]:
        for data in self.endpoint.recv_all():
            self.inbound.push(data, now)
        return self.inbound.due(now)

    def send(self, data: bytes, now: float) -> None:
        self.outbound.push(data, now)
        self.flush(now)

    def flush(self, now: float) -> None:
        for data in self.outbound.due(now):
            self.endpoint.send(data)

    def counters(self) -> dict[str, int]:
        return {
            "dropped_in": self.inbound.dropped,
            "dropped_out": self.outbound.dropped,
            "duplicated_in": self.inbound.duplicated,
            "duplicated_out": self.outbound.duplicated,
            "reordered_in": self.inbound.reordered,
            "reordered_out": self.outbound.reordered,
        }
