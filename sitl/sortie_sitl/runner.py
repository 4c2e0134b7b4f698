"""The event loop: the socket, the signing check, the clock, signals and the
files (ready file, dump). Everything it drives is pure and gets `now`."""

from __future__ import annotations

import os
import select
import signal
import sys
import time
from typing import Optional

from . import dump as dumpmod
from .config import Config
from .dump import EventLog, write_json_atomic
from .link import Link, LinkError, UdpEndpoint
from .mav import COMP_ID, MAV
from .signing import SigningKeyError, Verdict, Verifier, load_key, timestamp_now
from .vehicle import Vehicle, VehicleConfig

POLL_S = 0.02


class _Sink:
    """pymavlink's MAVLink.send writes to a file; we take the bytes instead."""

    def __init__(self) -> None:
        self.data = b""

    def write(self, data) -> None:
        self.data = bytes(data)


class Packer:
    """Encodes (and signs) outgoing messages.

    The signing timestamp never falls behind the wall clock: a receiver
    meeting our stream for the first time compares it with its own clock and
    drops anything more than a minute old, so counting up by one per message
    from the start time would be rejected by any GCS that joins later."""

    def __init__(self, sysid: int, key: Optional[bytes], wall=time.time) -> None:
        self._wall = wall
        self.mav = MAV.MAVLink(_Sink(), sysid, COMP_ID)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = timestamp_now(self._wall())

    def pack(self, msg) -> bytes:
        if self.mav.signing.secret_key is not None:
            self.mav.signing.timestamp = self.timestamp
        self.mav.send(msg)
        return self.mav.file.data

    @property
    def timestamp(self) -> int:
        return max(self.mav.signing.timestamp, timestamp_now(self._wall()))

    def saw_timestamp(self, stamp: int) -> None:
        # The spec: our next timestamp is at least the newest one accepted.
        self.mav.signing.timestamp = max(self.mav.signing.timestamp, stamp)

    def reboot(self) -> None:
        self.mav.seq = 0


class Runner:
    def __init__(self, config: Config) -> None:
        self.config = config
        # Stamped when the event happens (wall clock, as the Rust fast vehicle stamps its own),
        # so a reader of the log times events without its own scheduling delay.
        echo = (lambda t: print(f"[mock {config.sysid} @{time.time():.6f}] {t}", file=sys.stderr, flush=True)) if config.verbose else None
        self.log = EventLog(echo=echo)
        key = load_key(config.signing_key) if config.signing_key else None
        self.verifier = Verifier(key) if key is not None else None
        self.packer = Packer(config.sysid, key)
        self.endpoint = UdpEndpoint(config.link)
        self.link = Link(self.endpoint, config.faults_in, config.faults_out, config.seed)
        self.parser = MAV.MAVLink(None)
        self.parser.robust_parsing = True
        now = time.monotonic()
        self.vehicle = Vehicle(VehicleConfig(
            sysid=config.sysid, home=config.home, protocol=config.protocol, nacks=config.nacks,
            autopilot=config.autopilot, params=tuple(config.params), boot_busy_s=config.boot_busy_s, silent_after=config.silent_after, reboot_at=config.reboot_at,
            reboot_quiet_s=config.reboot_quiet_s, reboot_busy_s=config.reboot_busy_s,
            fly=config.fly, fly_on_upload=config.fly_on_upload, refuse_arm=config.refuse_arm,
            lose_acks=dict(config.lose_acks), flight=config.flight,
        ), self.log, now)
        self.rejected = {"unsigned": 0, "bad_signature": 0, "replay": 0}
        self._seen_reboots = 0
        self._running = True
        self._dump_requested = False

    # -- signals --------------------------------------------------------------

    def _stop(self, signum, frame) -> None:
        self._running = False

    def _request_dump(self, signum, frame) -> None:
        self._dump_requested = True

    # -- the dump --------------------------------------------------------------

    def snapshot(self) -> dict:
        server = self.vehicle.server
        home = self.config.home
        data = {
            "sysid": self.config.sysid,
            "autopilot": self.config.autopilot,
            "mission": dumpmod.items_json(server.mission(MAV.MAV_MISSION_TYPE_MISSION)),
            "fence": dumpmod.items_json(server.mission(MAV.MAV_MISSION_TYPE_FENCE)),
            "rally": dumpmod.items_json(server.mission(MAV.MAV_MISSION_TYPE_RALLY)),
            "home": [home.lat, home.lon, home.alt_amsl],
            "uploads_completed": server.uploads_completed,
            "uploads_failed": server.uploads_failed,
            "rejected_unsigned": self.rejected["unsigned"],
            # Every signed message turned away: wrong signature or replay.
            "rejected_bad_signature": self.rejected["bad_signature"] + self.rejected["replay"],
            "rejected_replay": self.rejected["replay"],
            "reboots": self.vehicle.reboots,
            "counters": dict(sorted({**self.log.counters, **self.link.counters()}.items())),
            "events": self.log.events,
            "events_dropped": self.log.dropped,
        }
        if self.vehicle.flight_result is not None:
            data["flight"] = self.vehicle.flight_result
        # Wall-clock (Unix) times, so that a test can hold a start against a schedule.
        mono, wall = time.monotonic(), time.time()
        data["armed"] = self.vehicle.armed
        data["arm_requests"] = self.vehicle.arm_requests
        data["flight_starts_unix"] = [wall - (mono - t) for t in self.vehicle.flight_starts]
        data["commands"] = self.vehicle.commands
        data["mission_rewinds"] = [[wall - (mono - t), seq] for t, seq in self.vehicle.mission_rewinds]
        return data

    def write_dump(self) -> None:
        if self.config.dump:
            write_json_atomic(self.config.dump, self.snapshot())

    # -- the loop ----------------------------------------------------------------

    def _send(self, messages, now: float) -> None:
        for msg in messages:
            self.link.send(self.packer.pack(msg), now)

    def _accept(self, msg) -> bool:
        if self.verifier is None:
            return True
        verdict, stamp = self.verifier.check(bytes(msg.get_msgbuf()), msg.get_srcSystem(),
                                             msg.get_srcComponent(), self.packer.timestamp)
        if verdict is Verdict.OK:
            self.packer.saw_timestamp(stamp)
            return True
        self.rejected[verdict.value] += 1
        self.log.add(f"rejected {verdict.value} {msg.get_type()} from {msg.get_srcSystem()}/{msg.get_srcComponent()}")
        return False

    def _receive(self, now: float) -> None:
        for data in self.link.receive(now):
            for msg in self.parser.parse_buffer(data) or []:
                if msg.get_type() == "BAD_DATA":
                    self.log.count("bad_data_in")
                    continue
                if not self._accept(msg):
                    continue
                self._send(self.vehicle.handle(msg, now), now)

    def _write_ready(self) -> None:
        if self.config.ready_file:
            write_json_atomic(self.config.ready_file, {
                "pid": os.getpid(), "sysid": self.config.sysid, "link": self.config.link,
                "local_port": self.endpoint.local_port,
            })

    def run(self) -> int:
        signal.signal(signal.SIGTERM, self._stop)
        signal.signal(signal.SIGINT, self._stop)
        signal.signal(signal.SIGUSR1, self._request_dump)
        self.write_dump()
        first = True
        try:
            while self._running:
                now = time.monotonic()
                self._receive(now)
                self._send(self.vehicle.tick(now), now)
                self.link.flush(now)
                if self.vehicle.reboots != self._seen_reboots:
                    self._seen_reboots = self.vehicle.reboots
                    self.packer.reboot()
                    if self.verifier is not None:
                        self.verifier.reset()
                if self.vehicle.take_changed() or self._dump_requested:
                    self._dump_requested = False
                    self.write_dump()
                if first:
                    first = False
                    self._write_ready()
                try:
                    select.select([self.endpoint], [], [], POLL_S)
                except InterruptedError:
                    pass
        finally:
            self.vehicle.finish_flight()
            self.write_dump()
            self.endpoint.close()
        return 0


def main(argv: Optional[list[str]] = None) -> int:
    from .config import parse_args

    config = parse_args(argv)
    for flag, path in (("--dump", config.dump), ("--ready-file", config.ready_file)):
        if path and not os.path.isdir(os.path.dirname(os.path.abspath(path))):
            print(f"mock_autopilot: {flag} {path}: folder does not exist", file=sys.stderr)
            return 2
    try:
        runner = Runner(config)
    except (SigningKeyError, LinkError) as e:
        print(f"mock_autopilot: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"mock_autopilot: {e}", file=sys.stderr)
        return 1
    return runner.run()
