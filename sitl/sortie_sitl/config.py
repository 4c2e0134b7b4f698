"""Command-line flags of the mock autopilot, parsed and checked into one
`Config`. Bad flags exit with status 2 and a message naming the flag."""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from typing import Optional

from . import mav, params
from .mav import MAV
from .link import LinkError, PipeFaults, parse_url
from .mission import WRONG_SEQ_ARDUPILOT, WRONG_SEQ_MODES, Home, Nack, ProtocolConfig

DEFAULT_HOME = "-35.363262,149.165237,584"
AUTOPILOTS = ("ardupilot", "px4")
# The re-request and give-up times of each autopilot's upload: ArduPilot's
# MissionItemProtocol::update (1 s, upload_timeout_ms 8 s), PX4's
# MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT and _PROTOCOL_TIMEOUT_DEFAULT.
TIMERS_MS = {"ardupilot": (1000.0, 8000.0), "px4": (250.0, 5000.0)}


@dataclass
class FlightConfig:
    autopilot: str = "ardupilot"
    speed_ms: float = 22.0  # the cruise speed, and DO_CHANGE_SPEED's -2
    airspeed_min: float = 9.0  # ArduPlane's AIRSPEED_MIN / AIRSPEED_MAX bound DO_CHANGE_SPEED
    airspeed_max: float = 22.0
    turn_radius_m: float = 80.0
    loiter_radius_m: float = 60.0  # WP_LOITER_RAD (px4 NAV_LOITER_RAD)
    time_scale: float = 1.0
    acceptance_m: float = 30.0
    climb_rate_ms: float = 5.0
    position_hz: float = 4.0
    max_flight_s: float = 4 * 3600.0


@dataclass
class Config:
    sysid: int
    link: str
    home: Home
    autopilot: str
    params: list
    ready_file: Optional[str]
    dump: Optional[str]
    protocol: ProtocolConfig
    faults_in: PipeFaults
    faults_out: PipeFaults
    seed: int
    nacks: list[Nack] = field(default_factory=list)
    silent_after: Optional[int] = None
    reboot_at: Optional[int] = None
    reboot_quiet_s: float = 1.5
    reboot_busy_s: float = 1.0
    boot_busy_s: float = 0.0
    signing_key: Optional[str] = None
    fly: bool = False
    fly_on_upload: bool = False
    refuse_arm: Optional[str] = None
    lose_acks: dict[int, int] = field(default_factory=dict)  # command id -> ACKs to swallow
    flight: FlightConfig = field(default_factory=FlightConfig)
    verbose: bool = False


def _lose_ack(text: str) -> tuple[int, int]:
    """CMD[:TIMES]: a MAV_CMD number or name (`400`, `MAV_CMD_MISSION_START`, `mission_start`)."""
    name, _, times = text.partition(":")
    try:
        cmd = int(name) if name.isdigit() else int(getattr(MAV, "MAV_CMD_" + name.upper().removeprefix("MAV_CMD_")))
        n = int(times) if times else 1
    except (AttributeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text!r}: expected CMD[:TIMES]") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: TIMES must be at least 1")
    return cmd, n


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def probability(text: str) -> float:
    """An argparse type: a probability in [0, 1] (the mock's and the relay's link faults)."""
    v = _number(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is not a probability in [0, 1]")
    return v


def non_negative(text: str) -> float:
    """An argparse type: a number >= 0 (delays)."""
    v = _number(text)
    if not v >= 0.0:
        raise argparse.ArgumentTypeError(f"{text} must be >= 0")
    return v


def _positive(text: str) -> float:
    v = _number(text)
    if not v > 0.0:
        raise argparse.ArgumentTypeError(f"{text} must be > 0")
    return v


def _seq(text: str) -> int:
    v = int(text)
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{text} is not a mission seq (0..65535)")
    return v


def _nack(text: str) -> Nack:
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"{text!r}: expected SEQ:RESULT or SEQ:RESULT:TIMES")
    try:
        seq = _seq(parts[0])
        result = mav.parse_result(parts[1])
        times = int(parts[2]) if len(parts) == 3 else None
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"{text!r}: {e}") from None
    if result == mav.MAV.MAV_MISSION_ACCEPTED:
        raise argparse.ArgumentTypeError(f"{text!r}: a NACK cannot be ACCEPTED")
    return Nack(seq, result, times)


def parse_param(text: str) -> params.Override:
    try:
        return params.parse_override(text)
    except params.ParamError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def parse_home(text: str) -> Home:
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LAT,LON,ALT_AMSL")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: not numbers") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise argparse.ArgumentTypeError(f"{text!r}: latitude/longitude out of range")
    return Home(lat, lon, alt)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mock_autopilot.py",
        description="A mock ArduPilot or PX4 fixed-wing autopilot speaking the MAVLink 2 mission protocol.")
    g = p.add_argument_group("vehicle and link")
    g.add_argument("--sysid", type=int, required=True, help="MAVLink system id (1..255)")
    g.add_argument("--autopilot", choices=AUTOPILOTS, default="ardupilot",
                   help="whose protocol, storage, parameters and heartbeat to imitate (default ardupilot)")
    g.add_argument("--param", type=parse_param, action="append", default=[], metavar="NAME=VALUE",
                   help="set a parameter's value, or add a parameter (repeatable)")
    g.add_argument("--link", required=True,
                   help="udpout:HOST:PORT (send to a GCS listening there, the SITL layout) "
                        "or udpin:HOST:PORT (listen; replies go to the last sender)")
    g.add_argument("--home", type=parse_home, default=parse_home(DEFAULT_HOME),
                   help=f"home LAT,LON,ALT_AMSL (default {DEFAULT_HOME})")
    g.add_argument("--ready-file", help="written (atomically) once the mock is serving")
    g.add_argument("--dump", help="JSON record of the held mission, written on changes, SIGUSR1 and exit")
    g.add_argument("--verbose", action="store_true", help="print events to stderr")

    g = p.add_argument_group("mission protocol")
    g.add_argument("--old-requests", action="store_true",
                   help="request items with the deprecated MISSION_REQUEST (as ArduPilot does; ardupilot only)")
    g.add_argument("--wrong-seq", choices=WRONG_SEQ_MODES,
                   help="answer to an item with the wrong seq: 'ardupilot' MISSION_ACK "
                        "INVALID_SEQUENCE only (default), 'rerequest' that and a request for "
                        "the expected item, 'ignore' nothing (ardupilot only)")
    g.add_argument("--rerequest-ms", type=_positive,
                   help="re-request the expected item after this much silence (default 1000, px4 250)")
    g.add_argument("--upload-timeout-ms", type=_positive,
                   help="give up an upload after this much silence (default 8000, px4 5000)")
    g.add_argument("--exact-readback", action="store_true",
                   help="read back items exactly as uploaded (no home item, no storage rewriting)")

    g = p.add_argument_group("link faults (seeded)")
    g.add_argument("--seed", type=int, default=0, help="seed of all random faults (default 0)")
    g.add_argument("--drop", type=probability, help="drop probability, both directions")
    g.add_argument("--drop-in", type=probability, help="drop probability of packets to the vehicle")
    g.add_argument("--drop-out", type=probability, help="drop probability of packets from the vehicle")
    g.add_argument("--duplicate", type=probability, default=0.0, help="duplicate probability, both directions")
    g.add_argument("--reorder", type=probability, default=0.0,
                   help="probability to hold a packet back and deliver it after the next one, both directions")
    g.add_argument("--latency-ms", type=non_negative, default=0.0, help="added delay in each direction")

    g = p.add_argument_group("protocol faults")
    g.add_argument("--nack", type=_nack, action="append", default=[], metavar="SEQ:RESULT[:TIMES]",
                   help="answer item SEQ with MISSION_ACK(RESULT), ending the upload; "
                        "RESULT is a MAV_MISSION_RESULT value or name; TIMES limits how often (default always)")
    g.add_argument("--max-items", type=int, help="NO_SPACE for a MISSION_COUNT above N")
    g.add_argument("--drop-accepted", type=int, default=0, metavar="N",
                   help="store the first N completed uploads but send no final MISSION_ACK ACCEPTED (ardupilot only)")
    g.add_argument("--silent-after", type=_seq, metavar="SEQ",
                   help="stop sending anything (heartbeats too) once item SEQ was received")
    g.add_argument("--reboot-at", type=_seq, metavar="SEQ",
                   help="on receiving item SEQ (once): lose all state, stay quiet, come back busy")
    g.add_argument("--reboot-quiet-ms", type=non_negative, default=1500.0, help="silence of a reboot (default 1500)")
    g.add_argument("--reboot-busy-ms", type=non_negative, default=1000.0,
                   help="NO_SPACE answers after a reboot (default 1000)")
    g.add_argument("--boot-busy-ms", type=non_negative, default=0.0,
                   help="answer MISSION_COUNT with NO_SPACE for this long after start (default 0)")

    g = p.add_argument_group("signing")
    g.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing secret: 64 hex characters; sign all output, reject unsigned input")

    g = p.add_argument_group("flight")
    g.add_argument("--fly", action="store_true",
                   help="fly the stored mission on MAV_CMD_MISSION_START (or with --fly-on-upload)")
    g.add_argument("--fly-on-upload", action="store_true",
                   help="arm and start flying when an upload is accepted")
    g.add_argument("--refuse-arm", metavar="REASON",
                   help="fail the pre-arm checks: COMMAND_ACK FAILED to an arm request, "
                        "with STATUSTEXT 'PreArm: REASON'")
    g.add_argument("--lose-ack", metavar="CMD[:TIMES]", type=_lose_ack, action="append", default=[],
                   help="carry out command CMD but send no COMMAND_ACK for its first TIMES receipts "
                        "(default 1): an ACK lost on the way, deterministically. Repeatable")
    d = FlightConfig()
    g.add_argument("--speed-ms", type=_positive,
                   help="cruise airspeed m/s, also the value of AIRSPEED_CRUISE (px4 FW_AIRSPD_TRIM); "
                        "default that parameter")
    g.add_argument("--turn-radius-m", type=_positive, default=d.turn_radius_m,
                   help=f"minimum turn radius m (default {d.turn_radius_m})")
    g.add_argument("--time-scale", type=_positive, default=d.time_scale,
                   help="simulated seconds per wall second (default 1)")
    g.add_argument("--acceptance-m", type=_positive, default=d.acceptance_m,
                   help=f"waypoint acceptance radius when param2 is 0 (default {d.acceptance_m})")
    g.add_argument("--climb-rate-ms", type=_positive, default=d.climb_rate_ms,
                   help=f"climb/descent rate m/s (default {d.climb_rate_ms})")
    g.add_argument("--position-hz", type=_positive, default=d.position_hz,
                   help=f"GLOBAL_POSITION_INT per simulated second (default {d.position_hz})")
    g.add_argument("--max-flight-s", type=_positive, default=d.max_flight_s,
                   help="end a flight after this many simulated seconds (default 4 h)")
    return p


def parse_args(argv: Optional[list[str]] = None) -> Config:
    p = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # "--home -35.3,149.1,584" must work: argparse would take "-35.3,..." for a flag.
    for i in range(len(argv) - 1):
        if argv[i] == "--home" and argv[i + 1].startswith("-"):
            argv[i:i + 2] = [f"--home={argv[i + 1]}", ""]
    argv = [a for a in argv if a != ""]
    a = p.parse_args(argv)
    if not 1 <= a.sysid <= 255:
        p.error(f"--sysid {a.sysid}: must be 1..255")
    try:
        parse_url(a.link)
    except LinkError as e:
        p.error(f"--link: {e}")
    if a.max_items is not None and a.max_items < 0:
        p.error("--max-items must be >= 0")
    if a.drop_accepted < 0:
        p.error("--drop-accepted must be >= 0")
    if a.fly_on_upload and not a.fly:
        a.fly = True
    if a.autopilot != "ardupilot":
        for flag, given in (("--old-requests", a.old_requests), ("--wrong-seq", a.wrong_seq is not None)):
            if given:
                p.error(f"{flag}: only with --autopilot ardupilot (PX4's answers are --autopilot px4's)")
    cruise = params.CRUISE[a.autopilot]
    overrides = list(a.param)
    if a.speed_ms is not None:
        if any(o.name == cruise for o in overrides):
            p.error(f"--speed-ms and --param {cruise}: give one of them")
        overrides.append(params.Override(cruise, a.speed_ms, False))
    try:
        table = params.table(a.autopilot, overrides)
    except params.ParamError as e:
        p.error(f"--param {e}")
    values = {q.name: q.value for q in table}
    rerequest_ms, timeout_ms = TIMERS_MS[a.autopilot]
    drop_in = a.drop_in if a.drop_in is not None else (a.drop or 0.0)
    drop_out = a.drop_out if a.drop_out is not None else (a.drop or 0.0)
    latency = a.latency_ms / 1000.0
    return Config(
        sysid=a.sysid,
        link=a.link,
        home=a.home,
        autopilot=a.autopilot,
        params=table,
        ready_file=a.ready_file,
        dump=a.dump,
        protocol=ProtocolConfig(
            rerequest_s=(a.rerequest_ms or rerequest_ms) / 1000.0,
            upload_timeout_s=(a.upload_timeout_ms or timeout_ms) / 1000.0,
            old_requests=a.old_requests,
            wrong_seq=a.wrong_seq or WRONG_SEQ_ARDUPILOT,
            max_items=a.max_items,
            drop_accepted=a.drop_accepted,
            rewrite_readback=not a.exact_readback,
        ),
        faults_in=PipeFaults(drop_in, a.duplicate, a.reorder, latency),
        faults_out=PipeFaults(drop_out, a.duplicate, a.reorder, latency),
        seed=a.seed,
        nacks=a.nack,
        silent_after=a.silent_after,
        reboot_at=a.reboot_at,
        reboot_quiet_s=a.reboot_quiet_ms / 1000.0,
        reboot_busy_s=a.reboot_busy_ms / 1000.0,
        boot_busy_s=a.boot_busy_ms / 1000.0,
        signing_key=a.signing_key,
        fly=a.fly,
        fly_on_upload=a.fly_on_upload,
        refuse_arm=a.refuse_arm,
        lose_acks=dict(a.lose_ack),
        flight=FlightConfig(
            autopilot=a.autopilot,
            speed_ms=values[cruise],
            # ArduPlane's limits for DO_CHANGE_SPEED (PX4's are not applied).
            airspeed_min=values.get("AIRSPEED_MIN", 0.0),
            airspeed_max=values.get("AIRSPEED_MAX", math.inf),
            turn_radius_m=a.turn_radius_m,
            loiter_radius_m=values.get("WP_LOITER_RAD", values.get("NAV_LOITER_RAD", 60.0)),
            time_scale=a.time_scale,
            acceptance_m=a.acceptance_m,
            climb_rate_ms=a.climb_rate_ms,
            position_hz=a.position_hz,
            max_flight_s=a.max_flight_s,
        ),
        verbose=a.verbose,
    )
