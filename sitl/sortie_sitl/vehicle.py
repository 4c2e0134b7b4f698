"""The simulated vehicle: heartbeats, the mission server, parameters,
commands, injected faults at the protocol level (silence, reboot) and, with
--fly, the flight. ArduPilot or PX4 by `VehicleConfig.autopilot`.

Like `MissionServer` it has no sockets and no clock: the runner passes every
decoded message and the time in, and sends what comes back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from . import mav, requests
from .dump import EventLog
from .mav import MAV
from .mission import Home, MissionServer, Nack, ProtocolConfig
from .mission_px4 import Px4MissionServer
from .params import ArduPilotParams, Param, Px4Params

HEARTBEAT_PERIOD_S = 1.0
# The custom modes we report: ArduPlane's MANUAL and AUTO; PX4's main mode
# MANUAL, and AUTO with sub mode MISSION (px4_custom_mode: main mode in
# byte 2, sub mode in byte 3).
CUSTOM_MODES = {"ardupilot": (0, 10), "px4": (1 << 16, (4 << 16) | (4 << 24))}
# MAV_CMD_COMPONENT_ARM_DISARM param2 that skips the checks (GCS_MAVLINK::
# handle_command_component_arm_disarm: magic_force_arm_value / magic_force_disarm_value).
FORCE_ARM = 2989.0
FORCE_DISARM = 21196.0
AUTOPILOT_IDS = {"ardupilot": MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": MAV.MAV_AUTOPILOT_PX4}
REQUESTS = (MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAV_CMD_GET_HOME_POSITION)


@dataclass
class VehicleConfig:
    sysid: int
    home: Home
    protocol: ProtocolConfig
    nacks: list[Nack]
    autopilot: str = "ardupilot"
    params: tuple[Param, ...] = ()
    boot_busy_s: float = 0.0
    silent_after: Optional[int] = None
    reboot_at: Optional[int] = None
    reboot_quiet_s: float = 1.5
    reboot_busy_s: float = 1.0
    fly: bool = False
    fly_on_upload: bool = False
    refuse_arm: Optional[str] = None
    lose_acks: dict = None  # command id -> COMMAND_ACKs still to swallow (--lose-ack)
    flight: Optional[object] = None  # flight.FlightConfig when fly is set


class Vehicle:
    def __init__(self, config: VehicleConfig, log: EventLog, now: float) -> None:
        self.config = config
        self.sysid = config.sysid
        self.log = log
        px4 = config.autopilot == "px4"
        server = Px4MissionServer if px4 else MissionServer
        self.server = server(config.sysid, config.home, config.protocol, config.nacks, log)
        self.server.busy_until = now + config.boot_busy_s
        self.params = (Px4Params if px4 else ArduPilotParams)(list(config.params), config.sysid)
        self.boot = now
        self.next_heartbeat = now
        self.silent = False
        self.quiet_until = 0.0
        self.reboots = 0
        self._reboot_done = False
        self.gcs: Optional[tuple[int, int]] = None
        self.flight = None  # a flight.FlightRun while flying or after a flight
        self.flight_result: Optional[dict] = None
        self.armed = False
        self.auto = False  # in AUTO (the mission mode), else MANUAL
        self.arm_requests = 0
        self.flight_starts: list[float] = []  # `now` of each flight's start
        # Every command received with its confirmation (COMMAND_INT has none: None) and the
        # result sent, so that a test can count resends and what each did.
        self.commands: list[dict] = []
        # PX4: `now` and item of each MISSION_START that moved a flight's current item.
        self.mission_rewinds: list[tuple[float, int]] = []

    # -- state seen by the runner ------------------------------------------

    def is_quiet(self, now: float) -> bool:
        return self.silent or now < self.quiet_until

    def take_changed(self) -> bool:
        changed = self.server.changed
        self.server.changed = False
        return changed

    # -- input ---------------------------------------------------------------

    def _addressed_to_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", None)
        if ts is not None and ts not in (0, self.sysid):
            return False
        tc = getattr(msg, "target_component", None)
        if tc is not None and tc not in (0, mav.COMP_ID):
            return False
        return True

    def handle(self, msg, now: float) -> list:
        if self.is_quiet(now):
            return []
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if src[0] == self.sysid or not self._addressed_to_us(msg):
            return []
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self.gcs = src
            return []
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.server.uploading():
            seq = msg.seq
            if self.config.silent_after is not None and seq == self.config.silent_after:
                self.silent = True
                self.log.add(f"silent after item {seq}")
                return []
            if self.config.reboot_at is not None and seq == self.config.reboot_at and not self._reboot_done:
                self._reboot(now, seq)
                return []
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            return self._on_command(msg, src, now)
        if kind in ("PARAM_REQUEST_READ", "PARAM_REQUEST_LIST"):
            return self.params.handle(msg, src)
        out = self.server.handle(msg, src, now)
        if self.server.mission_accepted:
            self.server.mission_accepted = False
            if self.config.fly and self.config.fly_on_upload:
                self.armed = self.auto = True
                self._start_flight(now)
        return out

    def _reboot(self, now: float, seq: int) -> None:
        self._reboot_done = True
        self.reboots += 1
        self.log.add(f"reboot at item {seq}: state lost")
        self.server.reset(now, self.config.reboot_quiet_s + self.config.reboot_busy_s)
        self.server.uploads_failed += 1
        self.quiet_until = now + self.config.reboot_quiet_s
        self.next_heartbeat = self.quiet_until
        self.flight = None

    def _on_command(self, msg, src, now) -> list:
        out = self._answer_command(msg, src, now)
        result = next((m.result for m in out if m.get_type() == "COMMAND_ACK"), None)
        lose = self.config.lose_acks or {}
        lost = lose.get(msg.command, 0) > 0 and result is not None
        if lost:
            # Done, but the answer never leaves: what a GCS sees when the ACK is lost.
            lose[msg.command] -= 1
            out = [m for m in out if m.get_type() != "COMMAND_ACK"]
            self.log.add(f"command {msg.command}: COMMAND_ACK {result} lost (--lose-ack)")
        self.commands.append({"command": msg.command, "confirmation": getattr(msg, "confirmation", None),
                              "param1": msg.param1, "result": result, "ack_lost": lost})
        return out

    def _answer_command(self, msg, src, now) -> list:
        cmd = msg.command

        def ack(result: int):
            return MAV.MAVLink_command_ack_message(cmd, result, 0, 0, src[0], src[1])

        if self.config.autopilot == "px4" and msg.target_system != self.sysid:
            # MavlinkReceiver::handle_message_command_both: evaluate_target_ok fails.
            return [ack(MAV.MAV_RESULT_FAILED)]
        if cmd in REQUESTS:
            return requests.answer(self.config.autopilot, cmd, self._requested(msg, now), ack)
        px4 = self.config.autopilot == "px4"
        if cmd == mav.CMD_MISSION_START:
            return self._px4_mission_start(msg, now, ack) if px4 else self._mission_start(now, ack)
        if cmd == mav.CMD_ARM_DISARM:
            return self._px4_arm_disarm(msg, now, ack) if px4 else self._arm_disarm(msg, now, ack)
        if cmd == MAV.MAV_CMD_DO_SET_MODE:
            return self._set_mode(msg, now, ack)
        return [ack(MAV.MAV_RESULT_UNSUPPORTED)]

    def _flying(self) -> bool:
        return self.flight is not None and not self.flight.finished

    def _mission_start(self, now: float, ack) -> list:
        """GCS_MAVLINK_Plane::handle_command_int_packet, MAV_CMD_MISSION_START: the mode
        becomes AUTO and the mission starts from its first item; a disarmed plane
        waits in AUTO and takes off once armed."""
        # A flight needs a nav item: after ArduPilot's home, from seq 0 on PX4.
        first = 0 if self.config.autopilot == "px4" else 1
        if not self.config.fly:
            self.log.add("mission start denied: not started with --fly")
            return [ack(MAV.MAV_RESULT_DENIED)]
        if len(self.server.mission()) <= first:
            self.log.add("mission start denied: no mission")
            return [ack(MAV.MAV_RESULT_DENIED)]
        if self.auto:
            # Plane::set_mode returns at once for the mode it is in ("don't switch modes if we
            # are already in the correct mode"): a repeat, such as a resend after a lost ACK,
            # leaves the mission where it is, and is ACCEPTED all the same.
            self.log.add("mission start: already in AUTO")
            return [ack(MAV.MAV_RESULT_ACCEPTED)]
        self.auto = True
        if self.armed:
            self._start_flight(now)
        else:
            self.log.add("mission start: AUTO, waiting to be armed")
        return [ack(MAV.MAV_RESULT_ACCEPTED)]

    def _arm_disarm(self, msg, now: float, ack) -> list:
        """GCS_MAVLINK::handle_command_component_arm_disarm: param1 1 arms after the
        pre-arm checks (AP_Arming::arm; a failure is FAILED, its reason a STATUSTEXT
        "PreArm: ..." from AP_Arming::check_failed), 0 disarms, which ArduPlane
        refuses in flight unless forced (AP_Arming_Plane::disarm); arming or disarming
        what already is so is ACCEPTED."""
        if msg.param1 == 1.0:
            self.arm_requests += 1
            if self.armed:
                return [ack(MAV.MAV_RESULT_ACCEPTED)]
            if self.config.refuse_arm is not None and msg.param2 != FORCE_ARM:
                self.log.add(f"arm refused: {self.config.refuse_arm}")
                text = MAV.MAVLink_statustext_message(
                    MAV.MAV_SEVERITY_CRITICAL, f"PreArm: {self.config.refuse_arm}".encode()[:50])
                return [text, ack(MAV.MAV_RESULT_FAILED)]
            self.armed = True
            self.log.add("armed")
            if self.auto and self.config.fly and len(self.server.mission()) > (0 if self.config.autopilot == "px4" else 1):
                self._start_flight(now)
            return [ack(MAV.MAV_RESULT_ACCEPTED)]
        if msg.param1 == 0.0:
            if not self.armed:
                return [ack(MAV.MAV_RESULT_ACCEPTED)]
            if self._flying() and msg.param2 != FORCE_DISARM:
                self.log.add("disarm refused: flying")
                return [ack(MAV.MAV_RESULT_FAILED)]
            self._disarm("disarmed by the GCS")
            return [ack(MAV.MAV_RESULT_ACCEPTED)]
        return [ack(MAV.MAV_RESULT_UNSUPPORTED)]

    # -- PX4's answers ---------------------------------------------------------
    # Commander::handle_command (src/modules/commander/Commander.cpp) answers both commands;
    # its texts go out through mavlink_log_critical / mavlink_log_info, ending in the tab PX4
    # puts on a text that is also an event.

    def _px4_text(self, severity: int, text: str):
        return MAV.MAVLink_statustext_message(severity, text.encode()[:50])

    def _px4_arm(self, reason: str, out: list) -> bool:
        """Commander::arm: already armed is NOT_CHANGED (accepted); a command from outside always
        runs the checks (`arm(reason, cmd.from_external || !forced)`), and a failed one is
        TRANSITION_DENIED. The reason is the check's text ("Preflight Fail: ..." beside its
        event, as HealthAndArmingChecks reports; the wording is not verified here)."""
        if self.armed:
            return True
        if self.config.refuse_arm is not None:
            self.log.add(f"arm refused: {self.config.refuse_arm}")
            out.append(self._px4_text(MAV.MAV_SEVERITY_CRITICAL, f"Preflight Fail: {self.config.refuse_arm}\t"))
            return False
        self.armed = True
        self.log.add(f"armed by {reason}")
        out.append(self._px4_text(MAV.MAV_SEVERITY_INFO, f"Armed by {reason}\t"))
        return True

    def _px4_arm_disarm(self, msg, now: float, ack) -> list:
        """Commander::handle_command, VEHICLE_CMD_COMPONENT_ARM_DISARM: param1 rounded; neither
        0 nor 1 is "Unsupported ARM_DISARM param" and UNSUPPORTED; param2 21196 forces (a
        disarm only: an arm from outside runs the checks anyway); a refused transition is
        TEMPORARILY_REJECTED, anything else ACCEPTED. Commander::disarm refuses in the air
        unless forced: "Disarming denied: not landed"."""
        out: list = []
        action = round(msg.param1)
        if action not in (0, 1):
            out.append(self._px4_text(MAV.MAV_SEVERITY_CRITICAL, f"Unsupported ARM_DISARM param: {msg.param1:.3f}\t"))
            return out + [ack(MAV.MAV_RESULT_UNSUPPORTED)]
        forced = round(msg.param2) == int(FORCE_DISARM)
        if action == 1:
            self.arm_requests += 1
            ok = self._px4_arm("external command", out)
            if ok and self.auto and self.config.fly and not self._flying() and self.server.mission():
                self._start_flight(now)
        elif not self.armed:
            ok = True
        elif self._flying() and not forced:
            out.append(self._px4_text(MAV.MAV_SEVERITY_CRITICAL, "Disarming denied: not landed\t"))
            ok = False
        else:
            self._disarm("disarmed by the GCS")
            out.append(self._px4_text(MAV.MAV_SEVERITY_INFO, "Disarmed by external command\t"))
            ok = True
        return out + [ack(MAV.MAV_RESULT_ACCEPTED if ok else MAV.MAV_RESULT_TEMPORARILY_REJECTED)]

    def _px4_mission_start(self, msg, now: float, ack) -> list:
        """Commander::handle_command, VEHICLE_CMD_MISSION_START: DENIED with "Mission start
        denied! No valid mission" when there is none, DENIED for a first item that is not
        finite or outside -1 .. count-1; otherwise the mode becomes AUTO MISSION and the vehicle
        is armed (arm(mission_start), with the checks): ACCEPTED, or TEMPORARILY_REJECTED when
        the arm is refused. Then Navigator::run: a first item of 0 or more becomes the current
        one (Mission::set_current_mission_index), in flight too: a MISSION_START 0 repeated
        while flying sets the mission back to its first item; -1 leaves it where it is."""
        if not self.config.fly:
            self.log.add("mission start denied: not started with --fly")
            return [ack(MAV.MAV_RESULT_DENIED)]
        mission = self.server.mission()
        if not mission:
            self.log.add("mission start denied: no mission")
            return [self._px4_text(MAV.MAV_SEVERITY_CRITICAL, "Mission start denied! No valid mission\t"),
                    ack(MAV.MAV_RESULT_DENIED)]
        first = msg.param1
        if not math.isfinite(first) or first < -1 or first >= len(mission):
            return [ack(MAV.MAV_RESULT_DENIED)]
        out: list = []
        self.auto = True
        if not self._px4_arm("mission start", out):
            # Commander's printRejectMode for the mode it could not fly.
            out.append(self._px4_text(MAV.MAV_SEVERITY_CRITICAL, "Switching to Mission is currently not possible\t"))
            return out + [ack(MAV.MAV_RESULT_TEMPORARILY_REJECTED)]
        seq = int(first)
        if self._flying():
            if seq >= 0 and seq != self.flight.sim.current:
                self.flight.sim.set_current_item(seq)
                self.mission_rewinds.append((now, seq))
                self.log.add(f"mission start in flight: current item set to {seq}")
        else:
            self._start_flight(now, seq if seq >= 0 else None)
        return out + [ack(MAV.MAV_RESULT_ACCEPTED)]

    def _set_mode(self, msg, now: float, ack) -> list:
        """MAV_CMD_DO_SET_MODE with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED in param1: AUTO
        (ArduPlane custom mode 10; PX4 main mode 4, sub mode 4 MISSION) starts the
        mission as MISSION_START does; MANUAL (0; PX4 1) leaves it. Others: DENIED."""
        if not int(msg.param1) & MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return [ack(MAV.MAV_RESULT_DENIED)]
        px4 = self.config.autopilot == "px4"
        want_auto = (int(msg.param2), int(msg.param3)) == (4, 4) if px4 else int(msg.param2) == 10
        want_manual = int(msg.param2) == (1 if px4 else 0)
        if want_manual:
            self.auto = False
            if self._flying():
                self.flight_result = self.flight.result()
                self.flight = None
                self.server.running_nav_index = None
            return [ack(MAV.MAV_RESULT_ACCEPTED)]
        if not want_auto:
            return [ack(MAV.MAV_RESULT_DENIED)]
        if self.auto:
            return [ack(MAV.MAV_RESULT_ACCEPTED)]
        return self._mission_start(now, ack)

    def _disarm(self, why: str) -> None:
        self.armed = False
        self.log.add(why)
        if self._flying():
            self.flight_result = self.flight.result()
            self.flight = None
            self.server.running_nav_index = None

    def _requested(self, msg, now: float) -> list:
        """The messages a REQUEST_MESSAGE or GET_HOME_POSITION asks for; none
        for an id this mock has no message for."""
        autopilot, home = self.config.autopilot, self.config.home
        time_us = int((now - self.boot) * 1e6)
        if msg.command == MAV.MAV_CMD_GET_HOME_POSITION:
            if autopilot == "ardupilot":
                # handle_command_get_home_position sends the EKF origin too (the home here).
                return [requests.home_position(autopilot, home, time_us), requests.gps_global_origin(home, time_us)]
            return [requests.home_position(autopilot, home, time_us)]
        builders = {
            MAV.MAVLINK_MSG_ID_HOME_POSITION: lambda: requests.home_position(autopilot, home, time_us),
            MAV.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: lambda: requests.gps_global_origin(home, time_us),
            MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: lambda: self._position(now),
            MAV.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
        }
        build = builders.get(requests.requested_id(autopilot, msg.param1))
        return [] if build is None else [build()]

    def _position(self, now: float):
        if self.flight is not None and not self.flight.finished:
            return self.flight.position_message(now)
        return requests.position_at_rest(self.config.home, int((now - self.boot) * 1000))

    # -- flight ---------------------------------------------------------------

    def _start_flight(self, now: float, at: Optional[int] = None) -> None:
        from .flight import FlightRun  # only with --fly

        self.flight = FlightRun(self.config.flight, self.config.home, self.server.mission(), now)
        if at is not None and at != self.flight.sim.first:
            self.flight.sim.set_current_item(at)
        self.flight_result = None
        self.flight_starts.append(now)
        self.log.add("flight started")

    # -- timers ---------------------------------------------------------------

    def tick(self, now: float) -> list:
        if self.is_quiet(now):
            return []
        out = []
        if now >= self.next_heartbeat:
            out.append(self._heartbeat())
            self.next_heartbeat = max(self.next_heartbeat + HEARTBEAT_PERIOD_S, now)
        out.extend(self.server.tick(now))
        if self.flight is not None and not self.flight.finished:
            out.extend(self.flight.advance(now, self.sysid))
            # What the mission server needs of the flight: ArduPilot refuses a
            # clear while the mission runs, and marks the current item.
            self.server.running_nav_index = None if self.flight.finished else self.flight.nav_seq
            if self.flight.finished:
                self.flight_result = self.flight.result()
                self.server.changed = True
                self.log.add("flight finished: " + self.flight.summary())
                out.append(MAV.MAVLink_statustext_message(MAV.MAV_SEVERITY_INFO,
                                                          self.flight.summary()[:50].encode()))
                # Landed (or home, where RTL ends the mock's flight): ArduPlane disarms
                # once landed (LAND_DISARMDELAY); the mode stays AUTO.
                self.armed = False
                self.log.add("disarmed: flight over")
                if self.config.autopilot == "px4":
                    # Commander's auto-disarm once the land detector says landed.
                    out.append(self._px4_text(MAV.MAV_SEVERITY_INFO, "Disarmed by landing\t"))
        return out

    def _heartbeat(self):
        flying = self._flying()
        base = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= MAV.MAV_MODE_FLAG_SAFETY_ARMED
        if self.config.autopilot == "px4":
            # get_mavlink_navigation_mode (mavlink_messages.cpp): AUTO MISSION sets AUTO,
            # STABILIZE and GUIDED; MANUAL on a fixed wing MANUAL_INPUT only. The HEARTBEAT
            # stream says ACTIVE while armed, STANDBY on the ground.
            base |= (MAV.MAV_MODE_FLAG_AUTO_ENABLED | MAV.MAV_MODE_FLAG_STABILIZE_ENABLED
                     | MAV.MAV_MODE_FLAG_GUIDED_ENABLED) if self.auto else MAV.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            active = self.armed
        else:
            if self.auto:
                base |= MAV.MAV_MODE_FLAG_AUTO_ENABLED
            active = flying
        manual, auto = CUSTOM_MODES[self.config.autopilot]
        return MAV.MAVLink_heartbeat_message(
            MAV.MAV_TYPE_FIXED_WING, AUTOPILOT_IDS[self.config.autopilot], base,
            auto if self.auto else manual, MAV.MAV_STATE_ACTIVE if active else MAV.MAV_STATE_STANDBY, 3)

    def finish_flight(self) -> None:
        """At exit: record an unfinished flight as it stands."""
        if self.flight is not None and self.flight_result is None:
            self.flight_result = self.flight.result()
