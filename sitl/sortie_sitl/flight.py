"""Kinematic flight of a stored mission, as a fixed-wing in AUTO would fly it.

`FlightSim` is pure and steps in simulated seconds: constant airspeed, turns
limited to the minimum radius (rate v/R), carrot-chasing guidance along the
planned segment between nav items, a waypoint reached inside its acceptance
radius or when the finish line through it is crossed (as ArduPlane does),
altitude moving at the climb rate. `FlightRun` maps it onto wall time and
turns its events into MAVLink messages.

NAV_LOITER_TIME holds for its time (param1) once its point is reached,
circling it at WP_LOITER_RAD or the turn radius, whichever is wider (ArduPlane
flies WP_LOITER_RAD: it keeps only the loiter's direction). Not simulated:
wind, the landing flare, terrain.

Steps grow with the time scale (up to 1 simulated second at 1000x and more),
so a fleet of mocks flying hours of missions in a minute stays cheap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from . import mav
from .geo import LocalFrame
from .cnum import to_u8
from .mav import MAV
from .mission import Home, MissionItem

STEP_S = 0.05
MAX_STEP_S = 1.0
# Above this the position stream thins out (a very high --time-scale).
MAX_WALL_POSITION_HZ = 400.0
TRACK_SPACING_M = 10.0
TRACK_POINTS = 2000

NAV_COMMANDS = {
    MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_LOITER_UNLIM, MAV.MAV_CMD_NAV_LOITER_TURNS,
    MAV.MAV_CMD_NAV_LOITER_TIME, MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV.MAV_CMD_NAV_LAND,
    MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_CMD_NAV_LOITER_TO_ALT, MAV.MAV_CMD_NAV_SPLINE_WAYPOINT,
    MAV.MAV_CMD_NAV_VTOL_TAKEOFF, MAV.MAV_CMD_NAV_VTOL_LAND,
}
TAKEOFFS = {MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_CMD_NAV_VTOL_TAKEOFF}

# AP_Mission::Mission_Command::type(): the names in STATUSTEXT "Mission: N NAME".
COMMAND_NAMES = {
    MAV.MAV_CMD_NAV_WAYPOINT: "WP", MAV.MAV_CMD_NAV_SPLINE_WAYPOINT: "SplineWP",
    MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH: "RTL", MAV.MAV_CMD_NAV_LOITER_UNLIM: "LoitUnlim",
    MAV.MAV_CMD_NAV_LOITER_TIME: "LoitTime", MAV.MAV_CMD_NAV_LOITER_TURNS: "LoitTurns",
    MAV.MAV_CMD_NAV_LOITER_TO_ALT: "LoitAltitude", MAV.MAV_CMD_NAV_TAKEOFF: "Takeoff",
    MAV.MAV_CMD_NAV_LAND: "Land", MAV.MAV_CMD_NAV_VTOL_TAKEOFF: "VTOLTakeoff",
    MAV.MAV_CMD_NAV_VTOL_LAND: "VTOLLand", MAV.MAV_CMD_DO_CHANGE_SPEED: "ChangeSpeed",
    MAV.MAV_CMD_DO_DIGICAM_CONTROL: "DigiCamCtrl", MAV.MAV_CMD_DO_DIGICAM_CONFIGURE: "DigiCamCfg",
    MAV.MAV_CMD_DO_SET_HOME: "SetHome", MAV.MAV_CMD_CONDITION_DELAY: "CondDelay",
    MAV.MAV_CMD_DO_SET_ROI: "SetROI", MAV.MAV_CMD_DO_LAND_START: "LandStart",
}


def step_for(time_scale: float) -> float:
    """The simulated step: 50 ms up to 20x, then a thousandth of the scale, at most 1 s."""
    return min(MAX_STEP_S, max(STEP_S, time_scale / 1000.0))
LANDINGS = {MAV.MAV_CMD_NAV_LAND, MAV.MAV_CMD_NAV_VTOL_LAND}


def _dist_to_segment(p, a, b) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    l2 = dx * dx + dy * dy
    t = 0.0 if l2 < 1e-9 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2))
    return math.hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy))


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class Leg:
    seq: int
    kind: str  # "takeoff", "waypoint", "land", "rtl", "loiter_unlim"
    target: tuple[float, float]
    alt: float  # AMSL
    accept_m: float
    start: Optional[tuple[float, float]] = None  # the planned segment's start
    before: Optional[tuple[float, float]] = None  # the previous segment's start
    hold_s: float = 0.0  # NAV_LOITER_TIME: how long to circle once there
    held_s: Optional[float] = None  # time circled so far (None until there)


@dataclass
class FlightSim:
    config: object  # config.FlightConfig
    home: Home
    items: list[MissionItem]
    t: float = 0.0
    finished: bool = False
    end_reason: str = ""
    current: int = 0
    events: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self.frame = LocalFrame(self.home.lat, self.home.lon, self.home.alt_amsl)
        self.speed = self.config.speed_ms
        self.radius = self.config.turn_radius_m
        self.e = self.n = 0.0
        self.alt = self.home.alt_amsl
        self.heading = 0.0
        # ArduPilot starts a mission at seq 1 (seq 0 is home); PX4 has no home item.
        self.first = 1 if self.config.autopilot == "ardupilot" else 0
        self.pc = self.first
        self.jumps: dict[int, int] = {}
        self.leg: Optional[Leg] = None
        self.last_nav: Optional[tuple[float, float]] = None
        self.prev_nav: Optional[tuple[float, float]] = None
        self.reached: list[int] = []
        self.max_xt = 0.0
        self.xt_sum = 0.0
        self.xt_steps = 0
        self.xt_by_seq: dict[int, float] = {}
        self.closest: dict[int, float] = {}
        self.distance = 0.0
        self.track: list[tuple[float, float]] = []
        self._track_last = (math.inf, math.inf)
        self.heading = self._initial_heading()
        self._record_track(force=True)
        self._next_leg()

    # -- mission program ---------------------------------------------------

    def _position_of(self, item: MissionItem) -> Optional[tuple[float, float]]:
        if item.frame not in mav.GLOBAL_FRAMES or (item.x == 0 and item.y == 0):
            return None
        e, n, _ = self.frame.to_enu(item.x / 1e7, item.y / 1e7)
        return e, n

    def _alt_of(self, item: MissionItem) -> float:
        if item.frame in (MAV.MAV_FRAME_GLOBAL, MAV.MAV_FRAME_GLOBAL_INT):
            return item.z
        return self.home.alt_amsl + item.z  # relative (terrain treated as relative)

    def _initial_heading(self) -> float:
        for item in self.items[self.first:]:
            if item.command in NAV_COMMANDS and item.command not in TAKEOFFS:
                p = self._position_of(item)
                if p is not None and math.hypot(*p) > 1.0:
                    return math.atan2(p[0], p[1])
        return 0.0

    def _set_current(self, seq: int) -> None:
        if seq != self.current:
            self.current = seq
            self.events.append(("current", seq))

    def _next_leg(self) -> None:
        """Run the program from `pc` up to the next nav item."""
        guard = 0
        while self.pc < len(self.items):
            guard += 1
            if guard > 10 * len(self.items) + 100:
                self._finish("DO_JUMP loop without nav items")
                return
            item = self.items[self.pc]
            cmd = item.command
            if cmd == mav.CMD_DO_JUMP:
                self._set_current(item.seq)
                target, repeat = int(item.param1), int(item.param2)
                done = self.jumps.get(item.seq, 0)
                if repeat < 0 or done < repeat:
                    self.jumps[item.seq] = done + 1
                    self.pc = target if self.first <= target < len(self.items) else self.pc + 1
                else:
                    self.pc += 1
                continue
            if cmd not in NAV_COMMANDS:
                # AP_Mission::start_command announces DO items too, but MISSION_CURRENT
                # carries the nav item (GCS_MAVLINK::send_mission_current). PX4's navigator
                # makes every item current in turn, DO items included (Mission::
                # set_mission_items steps _current_mission_index over each), and
                # MavlinkMissionManager::send sends MISSION_CURRENT on each change.
                if self.config.autopilot == "px4":
                    self._set_current(item.seq)
                self.events.append(("start", (item.seq, cmd)))
                if cmd == mav.CMD_DO_CHANGE_SPEED:
                    self._change_speed(item)
                self.pc += 1
                continue
            self.pc += 1
            leg = self._make_leg(item)
            if leg is None:
                continue
            self._set_current(item.seq)
            self.events.append(("start", (item.seq, cmd)))
            self.leg = leg
            return
        self._finish("mission complete")

    def set_current_item(self, seq: int) -> bool:
        """PX4's Mission::set_current_mission_index: fly on from `seq`, from where the plane
        is (no return to home). False for an index outside the mission."""
        if not self.first <= seq < len(self.items):
            return False
        if seq == self.current and self.leg is not None:
            return True
        self.pc = seq
        self.leg = None
        self._next_leg()
        return True

    def _change_speed(self, item: MissionItem) -> None:
        if self.config.autopilot == "ardupilot":
            self._plane_change_speed(to_u8(item.param1), item.param2, item.param3)
        elif item.param2 > 0:
            self.speed = item.param2  # PX4: not verified against its source

    def _plane_change_speed(self, speed_type: int, target: float, throttle: float) -> None:
        """ArduPlane's Plane::do_change_speed: an airspeed outside
        [AIRSPEED_MIN, AIRSPEED_MAX] is ignored (-2 goes back to cruise); a
        ground speed sets a minimum ground speed (nothing to do without
        wind); then, if the airspeed was not taken, a throttle percentage."""
        if speed_type == 0:
            if target == -2.0:
                self.speed = self.config.speed_ms
                return
            if self.config.airspeed_min <= target <= self.config.airspeed_max:
                self.speed = target
                self.events.append(("text", f"Set airspeed {int(target)} m/s"))
                return
        elif speed_type == 1:
            self.events.append(("text", f"Set groundspeed {int(target)}"))
            return
        if 0 < throttle <= 100:
            self.events.append(("text", f"Set throttle {int(throttle)}"))

    def _make_leg(self, item: MissionItem) -> Optional[Leg]:
        here = (self.e, self.n)
        accept = item.param2 if item.command == MAV.MAV_CMD_NAV_WAYPOINT and item.param2 > 0 \
            else self.config.acceptance_m
        if item.command in TAKEOFFS:
            return Leg(item.seq, "takeoff", here, self.home.alt_amsl + item.z if item.frame not in
                       (MAV.MAV_FRAME_GLOBAL, MAV.MAV_FRAME_GLOBAL_INT) else item.z, accept)
        if item.command == mav.CMD_NAV_RTL:
            return Leg(item.seq, "rtl", (0.0, 0.0), self.alt, accept, start=self.last_nav or here,
                       before=self.prev_nav)
        pos = self._position_of(item)
        target = pos if pos is not None else here
        kind = "waypoint"
        if item.command in LANDINGS:
            kind = "land"
        elif item.command == MAV.MAV_CMD_NAV_LOITER_UNLIM:
            kind = "loiter_unlim"
        hold = max(0.0, item.param1) if item.command == MAV.MAV_CMD_NAV_LOITER_TIME else 0.0
        return Leg(item.seq, kind, target, self._alt_of(item), accept, start=self.last_nav or here,
                   before=self.prev_nav, hold_s=hold)

    def _finish(self, why: str) -> None:
        self.finished = True
        self.end_reason = why
        self.leg = None

    # -- physics -----------------------------------------------------------

    def step(self, dt: float = STEP_S) -> None:
        if self.finished:
            return
        if self.t >= self.config.max_flight_s:
            self._finish("max flight time")
            return
        leg = self.leg
        assert leg is not None
        if leg.held_s is not None:
            self._circle(leg, dt)
            return
        if leg.kind == "takeoff":
            want = self.heading
        else:
            want = self._guidance(leg)
        rate = self.speed / self.radius
        turn = max(-rate * dt, min(rate * dt, wrap_pi(want - self.heading)))
        self.heading = wrap_pi(self.heading + turn)
        ds = self.speed * dt
        self.e += ds * math.sin(self.heading)
        self.n += ds * math.cos(self.heading)
        self.distance += ds
        climb = self.config.climb_rate_ms * dt
        self.alt += max(-climb, min(climb, leg.alt - self.alt))
        self.t += dt
        self._record_track()
        self._measure(leg)
        if self._leg_done(leg):
            if leg.hold_s > 0.0:
                leg.held_s = 0.0
                self._orbit = math.atan2(self.e - leg.target[0], self.n - leg.target[1])
                return
            self._complete(leg)

    def _circle(self, leg: Leg, dt: float) -> None:
        """Circle the loiter point until its time is up (ArduPlane's verify_loiter_time)."""
        radius = max(self.config.loiter_radius_m, self.radius)
        self._orbit = wrap_pi(self._orbit + self.speed / radius * dt)
        self.e = leg.target[0] + radius * math.sin(self._orbit)
        self.n = leg.target[1] + radius * math.cos(self._orbit)
        self.heading = wrap_pi(self._orbit + math.pi / 2.0)
        self.distance += self.speed * dt
        self.t += dt
        leg.held_s = (leg.held_s or 0.0) + dt
        self._record_track()
        if leg.held_s >= leg.hold_s:
            self._complete(leg)

    def _complete(self, leg: Leg) -> None:
        self.reached.append(leg.seq)
        self.events.append(("reached", leg.seq))
        if leg.kind in ("takeoff", "waypoint"):
            self.prev_nav = leg.start if leg.kind == "waypoint" else None
            self.last_nav = leg.target if leg.kind == "waypoint" else (self.e, self.n)
            self._next_leg()
        elif leg.kind == "land":
            self._finish("landed")
        elif leg.kind == "rtl":
            self._finish("returned to launch")
        else:
            self._finish("loitering (unlimited)")

    def _guidance(self, leg: Leg) -> float:
        a = leg.start if leg.start is not None else (self.e, self.n)
        b = leg.target
        dx, dy = b[0] - a[0], b[1] - a[1]
        length = math.hypot(dx, dy)
        if length < 1.0:
            return math.atan2(b[0] - self.e, b[1] - self.n)
        ux, uy = dx / length, dy / length
        along = (self.e - a[0]) * ux + (self.n - a[1]) * uy
        ahead = min(max(along, 0.0) + 1.5 * self.radius, length)
        cx, cy = a[0] + ux * ahead, a[1] + uy * ahead
        return math.atan2(cx - self.e, cy - self.n)

    def _leg_done(self, leg: Leg) -> bool:
        if leg.kind == "takeoff":
            return self.alt >= leg.alt - 0.5
        dist = math.hypot(leg.target[0] - self.e, leg.target[1] - self.n)
        if dist <= leg.accept_m:
            return True
        a = leg.start
        if a is None:
            return False
        dx, dy = leg.target[0] - a[0], leg.target[1] - a[1]
        length = math.hypot(dx, dy)
        if length < 1.0:
            return False
        # Past the finish line: the line through the target, square to the leg.
        return ((self.e - a[0]) * dx + (self.n - a[1]) * dy) / length >= length

    def _measure(self, leg: Leg) -> None:
        if leg.kind == "takeoff" or leg.start is None:
            return
        # Distance to the planned track: this segment, or the one before it
        # while the turn onto this one is still being flown.
        p = (self.e, self.n)
        xt = _dist_to_segment(p, leg.start, leg.target)
        if leg.before is not None:
            xt = min(xt, _dist_to_segment(p, leg.before, leg.start))
        b = leg.target
        self.max_xt = max(self.max_xt, xt)
        self.xt_by_seq[leg.seq] = max(self.xt_by_seq.get(leg.seq, 0.0), xt)
        self.xt_sum += xt
        self.xt_steps += 1
        d = math.hypot(b[0] - self.e, b[1] - self.n)
        self.closest[leg.seq] = min(self.closest.get(leg.seq, math.inf), d)

    def _record_track(self, force: bool = False) -> None:
        if force or math.hypot(self.e - self._track_last[0], self.n - self._track_last[1]) >= TRACK_SPACING_M:
            self._track_last = (self.e, self.n)
            lat, lon, _ = self.frame.to_geodetic(self.e, self.n)
            self.track.append((lat, lon))

    # -- results -----------------------------------------------------------

    def position(self) -> tuple[float, float, float]:
        lat, lon, _ = self.frame.to_geodetic(self.e, self.n)
        return lat, lon, self.alt

    def nav_seqs(self) -> list[int]:
        return [i.seq for i in self.items[self.first:] if i.command in NAV_COMMANDS]

    def result(self) -> dict:
        track = self.track + [self.position()[:2]]
        if len(track) > TRACK_POINTS:
            k = math.ceil(len(track) / TRACK_POINTS)
            track = track[::k] + [track[-1]]
        return {
            "reached": list(self.reached),
            "nav_items": self.nav_seqs(),
            "finished": self.finished,
            "end": self.end_reason or "stopped",
            "max_cross_track_m": round(self.max_xt, 3),
            "mean_cross_track_m": round(self.xt_sum / self.xt_steps, 3) if self.xt_steps else 0.0,
            "cross_track_by_seq": {str(k): round(v, 3) for k, v in sorted(self.xt_by_seq.items())},
            "closest_approach_m": {str(k): round(v, 3) for k, v in sorted(self.closest.items())},
            "flight_time_s": round(self.t, 2),
            "distance_m": round(self.distance, 1),
            "speed_ms": self.config.speed_ms,
            "turn_radius_m": self.radius,
            "track": [[round(lat, 7), round(lon, 7)] for lat, lon in track],
        }

    def summary(self) -> str:
        return (f"{self.end_reason or 'stopped'}; reached {len(self.reached)}/{len(self.nav_seqs())}, "
                f"max xtrack {self.max_xt:.1f} m")


class FlightRun:
    """A FlightSim driven by the wall clock, producing MAVLink messages."""

    def __init__(self, config, home: Home, items: list[MissionItem], now: float) -> None:
        self.config = config
        self.sim = FlightSim(config, home, list(items))
        self.start = now
        self.last = now
        self.next_position_sim = 0.0
        self._window_start = now
        self._window_count = 0
        self.total = max(len(items) - self.sim.first, 0)  # without ArduPilot's home
        self.last_current_wall = -math.inf
        self.reported: list[int] = []  # the MISSION_ITEM_REACHED sent

    @property
    def finished(self) -> bool:
        return self.sim.finished

    def result(self) -> dict:
        return {**self.sim.result(), "reported_reached": list(self.reported)}

    def summary(self) -> str:
        return self.sim.summary()

    @property
    def nav_seq(self) -> Optional[int]:
        """The nav item being flown."""
        return None if self.sim.leg is None else self.sim.leg.seq

    def position_message(self, now: float):
        return self._position(now)

    def advance(self, now: float, sysid: int) -> list:
        out = []
        sim_target = (now - self.start) * self.config.time_scale
        period = 1.0 / self.config.position_hz
        step = step_for(self.config.time_scale)
        reached = None
        while self.sim.t + step <= sim_target and not self.sim.finished:
            self.sim.step(step)
            for kind, value in self.sim.events:
                if kind == "current":
                    out.append(self._mission_current(value))
                    self.last_current_wall = now
                elif kind == "start":
                    # AP_Mission::start_command's "Mission: N NAME"; PX4 says nothing per item.
                    seq, cmd = value
                    if self.config.autopilot == "ardupilot":
                        out.append(_text(MAV.MAV_SEVERITY_INFO, f"Mission: {seq} {COMMAND_NAMES.get(cmd, '?')}"))
                elif kind == "text":
                    out.append(_text(MAV.MAV_SEVERITY_INFO, value))
                else:
                    # One MISSION_ITEM_REACHED pending per link, the newest winning
                    # (GCS_MAVLINK::send_mission_item_reached_message keeps a single
                    # mission_item_reached_index): items reached within one loop of ours
                    # (20 ms of wall time) are reported as the last of them only.
                    reached = value
            self.sim.events.clear()
            if self.sim.t >= self.next_position_sim and self._budget(now):
                out.append(self._position(now))
                self.next_position_sim += period
        if reached is not None:
            out.append(MAV.MAVLink_mission_item_reached_message(reached))
            self.reported.append(reached)
        if self.sim.t >= self.next_position_sim and self._budget(now):
            out.append(self._position(now))
            self.next_position_sim = self.sim.t + period
        if now - self.last_current_wall >= 1.0:
            # Spec: MISSION_CURRENT is streamed (nominally 1 Hz), and sent on change.
            out.append(self._mission_current(self.sim.current))
            self.last_current_wall = now
        return out

    def _budget(self, now: float) -> bool:
        """At most MAX_WALL_POSITION_HZ positions per wall second."""
        if now - self._window_start >= 1.0:
            self._window_start, self._window_count = now, 0
        if self._window_count >= MAX_WALL_POSITION_HZ:
            return False
        self._window_count += 1
        return True

    def _mission_current(self, seq: int):
        state = MAV.MISSION_STATE_COMPLETE if self.sim.finished else MAV.MISSION_STATE_ACTIVE
        return MAV.MAVLink_mission_current_message(seq, self.total, state, 1)

    def _position(self, now: float):
        s = self.sim
        lat, lon, alt = s.position()
        vn = s.speed * math.cos(s.heading)
        ve = s.speed * math.sin(s.heading)
        return MAV.MAVLink_global_position_int_message(
            int(s.t * 1000) & 0xFFFFFFFF, round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
            round((alt - s.home.alt_amsl) * 1000), round(vn * 100), round(ve * 100), 0,
            round(math.degrees(s.heading) % 360.0 * 100) % 36000)


def _text(severity: int, text: str):
    return MAV.MAVLink_statustext_message(severity, text.encode()[:50])
