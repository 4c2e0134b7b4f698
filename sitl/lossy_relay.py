#!/usr/bin/env python3
"""A UDP relay with seeded faults per direction, to put between a GCS and any
vehicle (the mock, a MAVSDK vehicle, a real SITL): it forwards datagrams and
never parses them. The faults are the mock's own (`sortie_sitl/link.py`'s
`FaultyPipe`), seeded the same way, so one seed gives one fault pattern for
one packet sequence. See sitl/README.md.

    sitl/.venv/bin/python sitl/lossy_relay.py --vehicle udpin:127.0.0.1:14600 \\
        --gcs udpout:127.0.0.1:14551 --drop 0.2 --seed 7
"""

from __future__ import annotations

import argparse
import os
import random
import select
import signal
import sys
import time
from typing import Optional

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from sortie_sitl.config import non_negative, probability  # noqa: E402
from sortie_sitl.dump import write_json_atomic  # noqa: E402
from sortie_sitl.link import FaultyPipe, LinkError, PipeFaults, UdpEndpoint, parse_url  # noqa: E402

PROG = "lossy_relay.py"
IDLE_POLL_S = 0.1
BUSY_POLL_S = 0.002


def fail(message: str):
    print(f"{PROG}: {message}", file=sys.stderr)
    sys.exit(2)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        self.print_usage(sys.stderr)
        fail(message)


def _url(text: str) -> str:
    try:
        parse_url(text)
    except LinkError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    p = _Parser(prog=PROG, description="UDP relay between a GCS and a vehicle, with seeded faults per direction.")
    p.add_argument("--vehicle", type=_url, required=True,
                   help="the relay's end toward the vehicle: udpin:HOST:PORT (the vehicle sends here, "
                        "its --link udpout:HOST:PORT) or udpout:HOST:PORT (the vehicle listens there)")
    p.add_argument("--gcs", type=_url, required=True,
                   help="the relay's end toward the GCS: udpout:HOST:PORT (the GCS listens there, "
                        "udpin:HOST:PORT on its side) or udpin:HOST:PORT (the GCS sends here)")
    p.add_argument("--seed", type=int, default=0, help="seed of all random faults (default 0)")
    p.add_argument("--drop", type=probability, help="drop probability, both directions")
    p.add_argument("--drop-in", type=probability, help="drop probability of packets to the vehicle")
    p.add_argument("--drop-out", type=probability, help="drop probability of packets from the vehicle")
    p.add_argument("--duplicate", type=probability, default=0.0, help="probability of a second copy")
    p.add_argument("--reorder", type=probability, default=0.0,
                   help="probability that a packet is held back until after the next one (or 0.5 s)")
    p.add_argument("--latency-ms", type=non_negative, default=0.0, help="added delay in each direction")
    p.add_argument("--ready-file", help="written atomically (JSON) once both sockets are bound")
    p.add_argument("--stats", help="JSON counters per direction, written at exit (and on SIGUSR1)")
    p.add_argument("--verbose", action="store_true", help="one line per datagram on stderr")
    a = p.parse_args(argv)
    for flag, path in (("--stats", a.stats), ("--ready-file", a.ready_file)):
        if path and not os.path.isdir(os.path.dirname(os.path.abspath(path))):
            fail(f"{flag} {path}: folder does not exist")
    return a


class Direction:
    """One way through the relay: datagrams read on `src` go out on `dst` through a
    FaultyPipe."""

    def __init__(self, name: str, src: UdpEndpoint, dst: UdpEndpoint, faults: PipeFaults, rng: random.Random):
        self.name = name
        self.src = src
        self.dst = dst
        self.pipe = FaultyPipe(faults, rng)
        self.received = 0
        self.sent = 0
        self.undeliverable = 0  # dst is udpin and nobody has written to it yet, or the send failed

    def pump(self, now: float, verbose: bool) -> None:
        for data in self.src.recv_all():
            self.received += 1
            self.pipe.push(data, now)
        for data in self.pipe.due(now):
            if self.dst.send(data):
                self.sent += 1
            else:
                self.undeliverable += 1
            if verbose:
                print(f"[relay {self.name} @{time.time():.6f}] {len(data)} bytes", file=sys.stderr, flush=True)

    def stats(self) -> dict:
        return {"received": self.received, "sent": self.sent, "dropped": self.pipe.dropped,
                "duplicated": self.pipe.duplicated, "reordered": self.pipe.reordered,
                "undeliverable": self.undeliverable}


class Relay:
    def __init__(self, a: argparse.Namespace) -> None:
        self.args = a
        latency = a.latency_ms / 1000.0
        drop_in = a.drop_in if a.drop_in is not None else (a.drop or 0.0)
        drop_out = a.drop_out if a.drop_out is not None else (a.drop or 0.0)
        self.vehicle = UdpEndpoint(a.vehicle)
        try:
            self.gcs = UdpEndpoint(a.gcs)
        except LinkError:
            self.vehicle.close()
            raise
        # Seeded as the mock's Link seeds its two pipes: "in" is toward the vehicle.
        self.to_vehicle = Direction("in", self.gcs, self.vehicle,
                                    PipeFaults(drop_in, a.duplicate, a.reorder, latency),
                                    random.Random(f"{a.seed}:in"))
        self.from_vehicle = Direction("out", self.vehicle, self.gcs,
                                      PipeFaults(drop_out, a.duplicate, a.reorder, latency),
                                      random.Random(f"{a.seed}:out"))
        self._running = True
        self._stats_requested = False

    def snapshot(self) -> dict:
        inn, out = self.to_vehicle.stats(), self.from_vehicle.stats()
        flat = {}
        for key in ("dropped", "duplicated", "reordered"):
            flat[f"{key}_in"] = inn[key]
            flat[f"{key}_out"] = out[key]
        return {"pid": os.getpid(), "seed": self.args.seed, "vehicle": self.args.vehicle, "gcs": self.args.gcs,
                "in": inn, "out": out, **flat}

    def write_stats(self) -> None:
        if self.args.stats:
            write_json_atomic(self.args.stats, self.snapshot())

    def _stop(self, signum, frame) -> None:
        self._running = False

    def _request_stats(self, signum, frame) -> None:
        self._stats_requested = True

    def run(self) -> int:
        signal.signal(signal.SIGTERM, self._stop)
        signal.signal(signal.SIGINT, self._stop)
        signal.signal(signal.SIGUSR1, self._request_stats)
        if self.args.ready_file:
            write_json_atomic(self.args.ready_file, {
                "pid": os.getpid(), "vehicle": self.args.vehicle, "gcs": self.args.gcs,
                "vehicle_local_port": self.vehicle.local_port, "gcs_local_port": self.gcs.local_port,
            })
        try:
            while self._running:
                now = time.monotonic()
                self.to_vehicle.pump(now, self.args.verbose)
                self.from_vehicle.pump(now, self.args.verbose)
                if self._stats_requested:
                    self._stats_requested = False
                    self.write_stats()
                busy = self.to_vehicle.pipe.pending or self.from_vehicle.pipe.pending
                try:
                    select.select([self.vehicle, self.gcs], [], [], BUSY_POLL_S if busy else IDLE_POLL_S)
                except InterruptedError:
                    pass
        finally:
            self.write_stats()
            self.vehicle.close()
            self.gcs.close()
        return 0


def main(argv: Optional[list[str]] = None) -> int:
    a = parse_args(argv)
    try:
        relay = Relay(a)
    except LinkError as e:
        fail(f"{e} (port in use?)" if "in use" in str(e) else str(e))
    return relay.run()


if __name__ == "__main__":
    sys.exit(main())
