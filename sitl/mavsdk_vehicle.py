#!/usr/bin/env python3
"""One MAVSDK vehicle per process: MAVSDK's own C++ MissionRawServer (plus
telemetry and parameter servers) behind a UDP link, for testing a GCS against
an implementation of the vehicle side that is not ours (see sitl/README.md).

The `mavsdk` 4.x wheel is a ctypes binding of libcmavsdk.so, loaded into this
process: there is no `mavsdk_server` child and no gRPC port. MAVSDK's threads
are native threads of this process and end with it.

Run with the venv's interpreter:
    sitl/.venv/bin/python sitl/mavsdk_vehicle.py --sysid 12 --link udpout:127.0.0.1:14551
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import signal
import socket
import sys
import threading
import time
from typing import Any, Optional

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from sortie_sitl.config import parse_home, parse_param  # noqa: E402
from sortie_sitl.dump import write_json_atomic  # noqa: E402
from sortie_sitl.link import LinkError, parse_url  # noqa: E402

PROG = "mavsdk_vehicle.py"
DEFAULT_HOME = "-35.363262,149.165237,584"
MAX_EVENTS = 2000
# MAVSDK heartbeats at 1 Hz; this long without one means its threads are stuck.
HANG_S = 2.5
# MAVLink message ids the event log names (the rest are counted only).
MISSION_MESSAGES = {
    "MISSION_COUNT", "MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_REQUEST_LIST", "MISSION_ITEM",
    "MISSION_ITEM_INT", "MISSION_ACK", "MISSION_CLEAR_ALL", "MISSION_CURRENT", "MISSION_SET_CURRENT",
    "COMMAND_LONG", "COMMAND_INT", "COMMAND_ACK", "HOME_POSITION", "PARAM_VALUE", "PARAM_REQUEST_READ",
    "PARAM_REQUEST_LIST", "PARAM_SET", "STATUSTEXT",
}


def fail(message: str) -> "NoReturn":  # type: ignore[name-defined]  # noqa: F821
    print(f"{PROG}: {message}", file=sys.stderr)
    sys.exit(2)


# -- flags ----------------------------------------------------------------------


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> "NoReturn":  # type: ignore[name-defined]  # noqa: F821
        self.print_usage(sys.stderr)
        fail(message)


def _sysid(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 1 <= v <= 255:
        raise argparse.ArgumentTypeError(f"{v} is not a system id (1..255)")
    return v


def _mav_type(text: str) -> int:
    v = int(text)
    if not 0 <= v <= 255:
        raise argparse.ArgumentTypeError(f"{v} is not a MAV_TYPE (0..255)")
    return v


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    p = _Parser(prog=PROG, description="A vehicle served by MAVSDK's MissionRawServer, one per process.")
    p.add_argument("--sysid", type=_sysid, required=True, help="MAVLink system id (1..255); component 1")
    p.add_argument("--link", required=True,
                   help="udpout:HOST:PORT (send to a GCS listening there) or udpin:HOST:PORT (listen)")
    p.add_argument("--home", type=parse_home, default=parse_home(DEFAULT_HOME),
                   help=f"home LAT,LON,ALT_AMSL (default {DEFAULT_HOME}), published by the telemetry server")
    p.add_argument("--param", type=parse_param, action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter served by the param server (an integer value makes an int32 "
                        "parameter, anything else a float); repeatable")
    p.add_argument("--mav-type", type=_mav_type, default=None,
                   help="MAV_TYPE in the heartbeat (default: MAVSDK's own for an autopilot, 0 GENERIC)")
    p.add_argument("--timeout-s", type=float, default=None,
                   help="MAVSDK's protocol timeout (mavsdk_set_timeout_s; MAVSDK's default 0.5 s)")
    p.add_argument("--ready-file", help="written atomically (JSON) once the vehicle heartbeats and serves")
    p.add_argument("--dump", help="JSON record of what the vehicle holds (after every upload and clear, at exit)")
    p.add_argument("--verbose", action="store_true",
                   help="MAVSDK's own log (debug level, mission transfer debugging on) and every "
                        "mission/command message in and out, on stderr")
    argv = list(sys.argv[1:] if argv is None else argv)
    # "--home -35.3,149.1,584" must work (as with the mock): argparse takes "-35.3,..." for a flag.
    joined: list[str] = []
    for arg in argv:
        if joined and joined[-1] == "--home" and arg.startswith("-"):
            joined[-1] = f"--home={arg}"
        else:
            joined.append(arg)
    argv = joined
    a = p.parse_args(argv)
    if len(a.link.split(":")) == 3 and a.link.split(":")[0] in ("udpin", "udp", "udpout"):
        try:
            parse_url(a.link)
        except LinkError as e:
            fail(f"--link: {e}")
    else:
        fail(f"--link {a.link!r}: expected udpin:HOST:PORT or udpout:HOST:PORT")
    for flag, path in (("--dump", a.dump), ("--ready-file", a.ready_file)):
        if path and not os.path.isdir(os.path.dirname(os.path.abspath(path))):
            fail(f"{flag} {path}: folder does not exist")
    if a.timeout_s is not None and not a.timeout_s > 0:
        fail("--timeout-s must be > 0")
    return a


def mavsdk_url(link: str) -> tuple[str, str, str, int]:
    """Our `udpout:HOST:PORT` / `udpin:HOST:PORT` as MAVSDK's `udpout://` / `udpin://` URL."""
    mode, host, port = parse_url(link)
    if mode == "udpout":
        host = socket.gethostbyname(host)
    return f"{mode}://{host}:{port}", mode, host, port


def check_port_free(host: str, port: int) -> None:
    """MAVSDK's bind error says nothing about which port; say it ourselves first."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind((host, port))
    except OSError as e:
        fail(f"--link udpin:{host}:{port}: cannot bind ({e.strerror}; port in use?)")
    finally:
        s.close()


# -- the vehicle -------------------------------------------------------------------


class _MessageC(ctypes.Structure):
    """cmavsdk's mavsdk_message_t (message interception as JSON)."""
    _fields_ = [
        ("message_name", ctypes.c_char_p),
        ("system_id", ctypes.c_uint32),
        ("component_id", ctypes.c_uint32),
        ("target_system_id", ctypes.c_uint32),
        ("target_component_id", ctypes.c_uint32),
        ("fields_json", ctypes.c_char_p),
    ]


_InterceptCallback = ctypes.CFUNCTYPE(ctypes.c_int, _MessageC, ctypes.c_void_p)


def item_json(item) -> dict:
    return {k: getattr(item, k) for k in (
        "seq", "frame", "command", "current", "autocontinue", "param1", "param2", "param3", "param4",
        "x", "y", "z", "mission_type")}


class MavsdkVehicle:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self._lock = threading.Lock()
        self._stop = threading.Event()
        # What MAVSDK's app was handed, by plan type (0 mission, 1 fence, 2 rally).
        self.plans: dict[int, list[dict]] = {0: [], 1: [], 2: []}
        self._last_count_type = 0  # mission_type of the last MISSION_COUNT heard
        self.uploads_received = 0  # incoming missions with result SUCCESS
        self.incoming_results: dict[str, int] = {}
        self.clears = 0
        self.current_seq: Optional[int] = None
        self.events: list[str] = []
        self.events_dropped = 0
        self.sent: dict[str, int] = {}
        self.received: dict[str, int] = {}
        self.heartbeats_sent = 0
        self.hung = False
        self._heartbeat_seen = threading.Event()
        self._intercepts: list[tuple[Any, Any, Any]] = []  # (handle, unsubscribe, callback)
        self.mavsdk = None
        self.version = ""

    # -- log ------------------------------------------------------------------

    def event(self, text: str) -> None:
        with self._lock:
            self._event_locked(text)

    def _event_locked(self, text: str) -> None:
        if len(self.events) >= MAX_EVENTS:
            self.events.pop(0)
            self.events_dropped += 1
        self.events.append(text)
        if self.args.verbose:
            print(f"[mavsdk_vehicle {self.args.sysid} @{time.time():.6f}] {text}", file=sys.stderr, flush=True)

    # -- MAVSDK -----------------------------------------------------------------

    def start(self) -> None:
        args = self.args
        url, mode, host, port = mavsdk_url(args.link)
        if mode == "udpin":
            check_port_free(host, port)
        if args.verbose:
            # Read by MavlinkMissionTransferServer's constructor: logs every request and item.
            os.environ["MAVSDK_MISSION_TRANSFER_DEBUGGING"] = "1"
        import mavsdk  # noqa: F401  (loads libcmavsdk.so)
        from mavsdk import ComponentType, Configuration, LogLevel, Mavsdk, log_subscribe
        from mavsdk.cmavsdk_loader import _cmavsdk_lib as lib
        from mavsdk.plugins.mission_raw_server import MissionRawServer
        from mavsdk.plugins.param_server import ParamServer
        from mavsdk.plugins.telemetry_server import TelemetryServer

        verbose = args.verbose

        def on_log(level, message, file, line) -> bool:
            # True: MAVSDK prints nothing itself. Warnings and errors always show.
            if verbose or level >= LogLevel.WARN:
                where = f" ({file}:{line})" if file else ""
                print(f"[mavsdk {args.sysid} {level.name}] {message}{where}", file=sys.stderr, flush=True)
            return True

        log_subscribe(on_log)
        self._lib = lib
        cfg = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
        cfg.system_id = args.sysid
        cfg.component_id = 1
        if args.mav_type is not None:
            lib.mavsdk_configuration_set_mav_type.argtypes = [ctypes.c_void_p, ctypes.c_uint8]
            lib.mavsdk_configuration_set_mav_type.restype = None
            lib.mavsdk_configuration_set_mav_type(cfg._handle, args.mav_type)
        self.mavsdk = Mavsdk(cfg)
        self.version = self.mavsdk.version()
        if args.timeout_s is not None:
            lib.mavsdk_set_timeout_s.argtypes = [ctypes.c_void_p, ctypes.c_double]
            lib.mavsdk_set_timeout_s.restype = None
            lib.mavsdk_set_timeout_s(self.mavsdk._handle, args.timeout_s)
        self._intercept("outgoing", self._on_outgoing)
        self._intercept("incoming", self._on_incoming)

        sc = self.mavsdk.server_component()
        self.mission_server = MissionRawServer(sc)
        self.mission_server.subscribe_incoming_mission(self._on_incoming_mission)
        self.mission_server.subscribe_clear_all(self._on_clear_all)
        self.mission_server.subscribe_current_item_changed(self._on_current_item)
        self.param_server = ParamServer(sc)
        for o in args.param:
            if o.integer:
                self.param_server.provide_param_int(o.name, int(o.value))
            else:
                self.param_server.provide_param_float(o.name, o.value)
        self.telemetry_server = TelemetryServer(sc)
        # Once: MAVSDK keeps it and answers MAV_CMD_REQUEST_MESSAGE(HOME_POSITION) with it.
        self._publish_home()
        self._publish_position()

        result = self.mavsdk.add_any_connection(url)
        if int(result) != 0:
            from mavsdk import ConnectionResult
            name = ConnectionResult(int(result)).name
            self.mavsdk.destroy()
            fail(f"--link {args.link}: MAVSDK could not open {url}: {name}"
                 + (" (port in use?)" if name == "BIND_ERROR" else ""))
        self.event(f"MAVSDK {self.version} serving sysid {args.sysid} on {url}")

    def _intercept(self, which: str, handler) -> None:
        lib = self._lib
        sub = getattr(lib, f"mavsdk_subscribe_{which}_messages_json", None)
        unsub = getattr(lib, f"mavsdk_unsubscribe_{which}_messages_json", None)
        if sub is None or unsub is None:
            return
        sub.argtypes = [ctypes.c_void_p, _InterceptCallback, ctypes.c_void_p]
        sub.restype = ctypes.c_void_p
        unsub.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        unsub.restype = None

        def trampoline(msg, _user):
            try:
                handler(msg.message_name.decode() if msg.message_name else "?", msg)
            except Exception as e:  # never let an exception into C
                print(f"{PROG}: {which} intercept: {e}", file=sys.stderr)
            return 1  # keep the message

        cb = _InterceptCallback(trampoline)
        handle = sub(self.mavsdk._handle, cb, None)
        self._intercepts.append((handle, unsub, cb))

    def _on_outgoing(self, name: str, msg) -> None:
        with self._lock:
            self.sent[name] = self.sent.get(name, 0) + 1
            if name == "HEARTBEAT":
                self.heartbeats_sent += 1
            if name in MISSION_MESSAGES:
                self._event_locked(f"out {name} {msg.fields_json.decode() if msg.fields_json else ''}")
        if name == "HEARTBEAT":
            self._heartbeat_seen.set()

    def _on_incoming(self, name: str, msg) -> None:
        with self._lock:
            self.received[name] = self.received.get(name, 0) + 1
            fields = msg.fields_json.decode() if msg.fields_json else ""
            if name == "MISSION_COUNT":
                try:
                    self._last_count_type = int(json.loads(fields).get("mission_type", 0))
                except ValueError:
                    pass
            if name in MISSION_MESSAGES:
                self._event_locked(f"in {name} from {msg.system_id}/{msg.component_id} {fields}")

    def _home_position(self):
        from mavsdk.plugins.telemetry_server import Position
        h = self.args.home
        return Position(latitude_deg=h.lat, longitude_deg=h.lon, absolute_altitude_m=h.alt_amsl,
                        relative_altitude_m=0.0)

    def _publish_home(self) -> None:
        self.telemetry_server.publish_home(self._home_position())

    def _publish_position(self) -> None:
        from mavsdk.plugins.telemetry_server import Heading, VelocityNed
        self.telemetry_server.publish_position(self._home_position(), VelocityNed(0.0, 0.0, 0.0), Heading(0.0))

    # -- mission callbacks (MAVSDK's callback thread) ------------------------------------

    def _on_incoming_mission(self, result, plan, _user) -> None:
        items = [item_json(i) for i in plan.mission_items]
        with self._lock:
            self.incoming_results[result.name] = self.incoming_results.get(result.name, 0) + 1
            # MissionRawServerImpl keeps whatever the transfer collected, whatever the result,
            # except for BUSY (a MISSION_COUNT during an upload), which touches nothing. An
            # empty plan carries no type: it is the type of the last MISSION_COUNT.
            if result.name != "BUSY":
                kind = items[0]["mission_type"] if items else self._last_count_type
                self.plans[kind if kind in self.plans else 0] = items
            if result.name == "SUCCESS":
                self.uploads_received += 1
            self._event_locked(f"incoming mission {result.name} {len(items)} items")
        self.write_dump()

    def _on_clear_all(self, mission_type, _user) -> None:
        with self._lock:
            self.clears += 1
            if mission_type == 255:
                for kind in self.plans:
                    self.plans[kind] = []
            elif mission_type in self.plans:
                self.plans[mission_type] = []
            if mission_type in (0, 255):
                self.current_seq = None
            self._event_locked(f"clear all, mission type {mission_type}")
        self.write_dump()

    def _on_current_item(self, item, _user) -> None:
        with self._lock:
            self.current_seq = item.seq
            self._event_locked(f"current item {item.seq}")

    # -- files --------------------------------------------------------------------

    def snapshot(self) -> dict:
        with self._lock:
            return {
                "sysid": self.args.sysid,
                "link": self.args.link,
                "mavsdk_version": self.version,
                "mission": [dict(i) for i in self.plans[0]],
                "fence": [dict(i) for i in self.plans[1]],
                "rally": [dict(i) for i in self.plans[2]],
                "uploads_received": self.uploads_received,
                "incoming_results": dict(sorted(self.incoming_results.items())),
                "clears": self.clears,
                "current_seq": self.current_seq,
                "home": [self.args.home.lat, self.args.home.lon, self.args.home.alt_amsl],
                "params": {o.name: int(o.value) if o.integer else o.value for o in self.args.param},
                "heartbeats_sent": self.heartbeats_sent,
                "hung": self.hung,
                "sent": dict(sorted(self.sent.items())),
                "received": dict(sorted(self.received.items())),
                "events": list(self.events),
                "events_dropped": self.events_dropped,
            }

    def write_dump(self) -> None:
        if self.args.dump:
            write_json_atomic(self.args.dump, self.snapshot())

    def write_ready(self) -> None:
        if self.args.ready_file:
            write_json_atomic(self.args.ready_file, {
                "pid": os.getpid(), "sysid": self.args.sysid, "link": self.args.link,
                "mavsdk_version": self.version, "heartbeat_seen": self._heartbeat_seen.is_set(),
            })

    # -- run ----------------------------------------------------------------------

    def stop(self, signum=None, frame=None) -> None:
        self._stop.set()

    def run(self) -> int:
        signal.signal(signal.SIGTERM, self.stop)
        signal.signal(signal.SIGINT, self.stop)
        signal.signal(signal.SIGUSR1, lambda s, f: self.write_dump())
        self.start()
        self.write_dump()
        # MAVSDK heartbeats at 1 Hz from the start; on udpin it has nobody to send to
        # until a GCS speaks, but the message is still produced (and seen here).
        self._heartbeat_seen.wait(3.0)
        self.write_ready()
        last_beats, last_change = self.heartbeats_sent, time.monotonic()
        try:
            while not self._stop.wait(0.5):
                self._publish_position()
                # MAVSDK 4.1.0 can deadlock its receive thread (see README); say so once.
                beats = self.heartbeats_sent
                if beats != last_beats:
                    last_beats, last_change = beats, time.monotonic()
                elif not self.hung and beats > 0 and time.monotonic() - last_change > HANG_S:
                    self.hung = True
                    print(f"{PROG}: sysid {self.args.sysid}: MAVSDK sent no heartbeat for {HANG_S} s: "
                          "its threads look deadlocked", file=sys.stderr, flush=True)
                    self.event("MAVSDK stopped heartbeating (hung)")
                    self.write_dump()
        except BaseException:
            self.shutdown()
            raise
        return self.shutdown()

    def shutdown(self) -> int:
        """Dump, then tear MAVSDK down. Returns the exit status: 0, or 3 when MAVSDK's
        teardown had to be abandoned (it blocks forever once its threads are deadlocked)."""
        self.write_dump()

        def abandon():
            print(f"{PROG}: sysid {self.args.sysid}: MAVSDK teardown hung; exiting without it",
                  file=sys.stderr, flush=True)
            os._exit(3)

        watchdog = threading.Timer(1.0 if self.hung else 5.0, abandon)
        watchdog.daemon = True
        watchdog.start()
        if self.mavsdk is not None:
            for handle, unsub, _cb in self._intercepts:
                unsub(self.mavsdk._handle, handle)
            self._intercepts.clear()
            self.mavsdk.destroy()
        watchdog.cancel()
        self.event("stopped")
        return 0


def main(argv: Optional[list[str]] = None) -> int:
    args = parse_args(argv)
    return MavsdkVehicle(args).run()


if __name__ == "__main__":
    sys.exit(main())
