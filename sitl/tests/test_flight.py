"""--fly: the kinematic flight reaches every nav item, keeps to the planned
track and respects the turn radius; checked from the wire and the dump."""

import dataclasses
import math
import time

from gcs import M, Item

from sortie_sitl.config import FlightConfig
from sortie_sitl.flight import FlightSim
from sortie_sitl.geo import LocalFrame
from sortie_sitl.mission import Home, MissionItem

HOME = Home(-35.36, 149.16, 584.0)
FRAME = LocalFrame(HOME.lat, HOME.lon, HOME.alt_amsl)


def _ll(e, n):
    lat, lon, _ = FRAME.to_geodetic(e, n, 0.0)
    return round(lat * 1e7), round(lon * 1e7)


def _wp(seq, e, n, cmd=16, z=100.0):
    x, y = _ll(e, n)
    return MissionItem(seq, 3, cmd, 0, 1, 0.0, 0.0, 0.0, 0.0, x, y, z, 0)


def _takeoff(seq, z=100.0):
    return MissionItem(seq, 3, 22, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, z, 0)


def _fly(items, **kw):
    sim = FlightSim(FlightConfig(**kw), HOME, [HOME.as_item()] + items)
    while not sim.finished:
        sim.step()
    return sim


def _flat_metres(lat0, lon0, lat, lon):
    """Equirectangular east/north metres: an independent small-area check."""
    r = 6371008.8
    return (math.radians(lon - lon0) * r * math.cos(math.radians(lat0)), math.radians(lat - lat0) * r)


def _dist_to_polyline(p, poly):
    best = math.inf
    for a, b in zip(poly, poly[1:]):
        dx, dy = b[0] - a[0], b[1] - a[1]
        l2 = dx * dx + dy * dy
        t = 0 if l2 == 0 else max(0, min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2))
        best = min(best, math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy))
    return best


def test_straight_line_is_flown_on_the_track():
    sim = _fly([_wp(1, 0, 500), _wp(2, 0, 3000), _wp(3, 0, 6000)])
    r = sim.result()
    assert r["reached"] == [1, 2, 3] and r["end"] == "mission complete"
    assert r["max_cross_track_m"] < 0.5
    # 6 km at 22 m/s, less the 30 m acceptance radius at the end.
    assert abs(r["flight_time_s"] - 5970 / 22) < 1.0


def test_square_keeps_within_a_turn_radius_of_the_track():
    radius = 60.0
    # Starts ahead of the takeoff run (which goes north from home).
    pts = [(0, 1000), (0, 3000), (2000, 3000), (2000, 1000), (0, 1000)]
    sim = _fly([_takeoff(1)] + [_wp(i + 2, e, n) for i, (e, n) in enumerate(pts)], turn_radius_m=radius)
    r = sim.result()
    assert r["reached"] == [1, 2, 3, 4, 5, 6]
    # A 90 degree corner turned at radius R from the acceptance distance d
    # before it overshoots the new leg by R - d (circle geometry).
    assert abs(r["max_cross_track_m"] - (radius - 30.0)) < 2.0
    assert all(v <= 30.0 + 1e-6 for v in r["closest_approach_m"].values())
    # Independent check on the dumped track: every point within R of the square.
    poly = [(0.0, 0.0)] + [(float(e), float(n)) for e, n in pts]  # the takeoff run first
    lat0, lon0 = HOME.lat, HOME.lon
    worst = max(_dist_to_polyline(_flat_metres(lat0, lon0, lat, lon), poly) for lat, lon in r["track"])
    assert worst < radius + 2.0


def test_turns_never_tighter_than_the_minimum_radius():
    radius = 100.0
    sim = FlightSim(FlightConfig(turn_radius_m=radius), HOME,
                    [HOME.as_item(), _wp(1, 0, 500), _wp(2, 0, 0), _wp(3, 300, 500)])
    heading = sim.heading
    pos = (sim.e, sim.n)
    tightest = math.inf
    while not sim.finished:
        sim.step(0.05)
        dpsi = abs((sim.heading - heading + math.pi) % (2 * math.pi) - math.pi)
        ds = math.hypot(sim.e - pos[0], sim.n - pos[1])
        if dpsi > 1e-9:
            tightest = min(tightest, ds / dpsi)
        heading, pos = sim.heading, (sim.e, sim.n)
    assert sim.reached == [1, 2, 3]
    assert tightest >= radius * 0.999


def test_do_jump_repeats_and_do_change_speed_applies():
    speed = MissionItem(3, 2, 178, 0, 1, 0.0, 20.0, -1.0, 0.0, 0, 0, 0.0, 0)
    jump = MissionItem(4, 2, 177, 0, 1, 1.0, 1.0, 0.0, 0.0, 0, 0, 0.0, 0)
    sim = _fly([_wp(1, 0, 1000), _wp(2, 1000, 1000), speed, jump, _wp(5, 1000, 0, cmd=21, z=0.0)])
    assert sim.reached == [1, 2, 1, 2, 5]
    assert sim.end_reason == "landed" and sim.speed == 20.0
    assert abs(sim.alt - HOME.alt_amsl) < 1.0


def _speed_after(*items, **kw):
    sim = FlightSim(FlightConfig(**kw), HOME, [HOME.as_item(), _wp(1, 0, 500), *items, _wp(9, 0, 1500)])
    texts = []
    while not sim.finished:
        sim.step()
        texts += [v for k, v in sim.events if k == "text"]
        sim.events.clear()
    return sim.speed, texts


def test_plane_ignores_a_change_of_airspeed_outside_its_limits():
    # Plane::do_change_speed: only AIRSPEED_MIN..AIRSPEED_MAX is taken, with "Set airspeed".
    change = lambda v, kind=0.0, thr=0.0: MissionItem(2, 2, 178, 0, 1, kind, v, thr, 0.0, 0, 0, 0.0, 0)
    assert _speed_after(change(30.0)) == (22.0, [])
    assert _speed_after(change(30.0), airspeed_max=35.0) == (30.0, ["Set airspeed 30 m/s"])
    assert _speed_after(change(5.0), speed_ms=15.0) == (15.0, [])
    assert _speed_after(change(18.0), change(-2.0), speed_ms=15.0) == (15.0, ["Set airspeed 18 m/s"])
    # A ground speed is not an airspeed; a refused airspeed falls through to the throttle.
    assert _speed_after(change(18.0, kind=1.0)) == (22.0, ["Set groundspeed 18"])
    assert _speed_after(change(30.0, thr=60.0)) == (22.0, ["Set throttle 60"])


def test_rtl_flies_home():
    rtl = MissionItem(2, 3, 20, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0, 0)
    sim = _fly([_wp(1, 0, 2000), rtl])
    assert sim.reached == [1, 2] and sim.end_reason == "returned to launch"
    assert math.hypot(sim.e, sim.n) <= 30.0


def test_fly_over_mavlink_streams_and_reports(start_mock):
    mock, gcs = start_mock("--fly", "--time-scale", "40", "--speed-ms", "25", "--turn-radius-m", "70")
    pts = [(0, 1500), (1500, 1500), (1500, 3000)]
    items = [Item(0, 0, 16, round(HOME.lat * 1e7), round(HOME.lon * 1e7), 584.0),
             Item(1, 3, 22, 0, 0, 80.0)]
    for i, (e, n) in enumerate(pts):
        x, y = _ll(e, n)
        items.append(Item(i + 2, 6, 16, x, y, 100.0))
    items.append(Item(5, 3, 20, 0, 0, 0.0))
    assert gcs.upload(mock.sysid, items).result == M.MAV_MISSION_ACCEPTED

    assert _command(gcs, mock.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    gcs.conn.mav.command_long_send(mock.sysid, 1, M.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    reached, currents, positions = [], [], []
    ack = None
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        m = gcs.recv(["COMMAND_ACK", "MISSION_ITEM_REACHED", "MISSION_CURRENT", "GLOBAL_POSITION_INT"], 1)
        if m is None:
            continue
        t = m.get_type()
        if t == "COMMAND_ACK":
            ack = m
        elif t == "MISSION_ITEM_REACHED":
            reached.append(m.seq)
            if m.seq == 5:
                break
        elif t == "MISSION_CURRENT":
            if not currents or currents[-1] != m.seq:
                currents.append(m.seq)
        else:
            positions.append(m)
    assert ack is not None and ack.command == M.MAV_CMD_MISSION_START and ack.result == M.MAV_RESULT_ACCEPTED
    assert reached == [1, 2, 3, 4, 5]
    assert currents[:5] == [1, 2, 3, 4, 5]
    # >= 2 Hz of simulated time: the flight lasts well over 200 simulated seconds.
    sim_seconds = (positions[-1].time_boot_ms - positions[0].time_boot_ms) / 1000
    assert sim_seconds > 150 and len(positions) >= 2 * sim_seconds * 0.9
    assert max(p.relative_alt for p in positions) >= 79_000

    time.sleep(0.3)
    flight = mock.stop()["flight"]
    assert flight["reached"] == [1, 2, 3, 4, 5] and flight["end"] == "returned to launch"
    # 90 degree corners stray less than R; the turn back home (RTL) is a near
    # reversal, which a fixed-wing flies out wider (up to ~2R).
    xt = flight["cross_track_by_seq"]
    assert xt["3"] < 70.0 and xt["4"] < 70.0 and flight["max_cross_track_m"] < 140.0
    assert len(flight["track"]) > 50


def test_mission_start_without_fly_is_denied(start_mock):
    mock, gcs = start_mock()
    gcs.conn.mav.command_long_send(mock.sysid, 1, M.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = gcs.recv(["COMMAND_ACK"], 1)
    assert ack is not None and ack.result == M.MAV_RESULT_DENIED


def test_fly_on_upload_starts_by_itself(start_mock):
    mock, gcs = start_mock("--fly-on-upload", "--time-scale", "50")
    x, y = _ll(0, 800)
    items = [Item(0, 0, 16, round(HOME.lat * 1e7), round(HOME.lon * 1e7), 584.0), Item(1, 6, 16, x, y, 50.0)]
    assert gcs.upload(mock.sysid, items).result == M.MAV_MISSION_ACCEPTED
    m = gcs.recv(["MISSION_ITEM_REACHED"], 5)
    assert m is not None and m.seq == 1


def test_mission_start_as_command_int_flies(start_mock):
    mock, gcs = start_mock("--fly", "--time-scale", "50")
    x, y = _ll(0, 600)
    items = [Item(0, 0, 16, round(HOME.lat * 1e7), round(HOME.lon * 1e7), 584.0), Item(1, 6, 16, x, y, 50.0)]
    assert gcs.upload(mock.sysid, items).result == M.MAV_MISSION_ACCEPTED
    assert _command(gcs, mock.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    gcs.conn.mav.command_int_send(mock.sysid, 1, 0, M.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = gcs.recv(["COMMAND_ACK"], 2)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    m = gcs.recv(["MISSION_ITEM_REACHED"], 5)
    assert m is not None and m.seq == 1


def _command(gcs, sysid, cmd, p1=0.0, p2=0.0, p3=0.0):
    gcs.conn.mav.command_long_send(sysid, 1, cmd, 0, p1, p2, p3, 0, 0, 0, 0)
    deadline = time.monotonic() + 3
    while time.monotonic() < deadline:
        m = gcs.recv(["COMMAND_ACK"], 1)
        if m is not None and m.command == cmd:
            return m
    raise AssertionError(f"no COMMAND_ACK for {cmd}")


def _line(n_points=2, spacing=600.0, speed=None):
    items = [Item(0, 0, 16, round(HOME.lat * 1e7), round(HOME.lon * 1e7), 584.0), Item(1, 3, 22, 0, 0, 50.0)]
    if speed is not None:
        items.append(Item(2, 2, 178, 0, 0, 0.0, param2=speed))
    for i in range(n_points):
        x, y = _ll(0, spacing * (i + 1))
        items.append(Item(len(items), 6, 16, x, y, 50.0))
    return items


def _heartbeat(gcs, sysid):
    deadline = time.monotonic() + 3
    while time.monotonic() < deadline:
        m = gcs.recv(["HEARTBEAT"], 1)
        if m is not None and m.get_srcSystem() == sysid:
            return m
    raise AssertionError("no heartbeat")


def test_start_waits_for_arming_and_the_heartbeat_says_so(start_mock):
    mock, gcs = start_mock("--fly", "--time-scale", "50")
    assert gcs.upload(mock.sysid, _line()).result == M.MAV_MISSION_ACCEPTED
    assert _command(gcs, mock.sysid, M.MAV_CMD_MISSION_START).result == M.MAV_RESULT_ACCEPTED
    assert gcs.recv(["MISSION_ITEM_REACHED"], 1.5) is None  # AUTO but disarmed: on the ground
    hb = _heartbeat(gcs, mock.sysid)
    assert hb.custom_mode == 10 and not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert _command(gcs, mock.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    hb = _heartbeat(gcs, mock.sysid)
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    # ArduPlane refuses a disarm in flight unless forced.
    assert _command(gcs, mock.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == M.MAV_RESULT_FAILED
    m = gcs.recv(["MISSION_ITEM_REACHED"], 5)
    assert m is not None


def test_refused_arm_says_why(start_mock):
    mock, gcs = start_mock("--fly", "--refuse-arm", "Battery 1 below minimum")
    assert gcs.upload(mock.sysid, _line()).result == M.MAV_MISSION_ACCEPTED
    gcs.conn.mav.command_long_send(mock.sysid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    texts, ack = [], None
    deadline = time.monotonic() + 3
    while ack is None and time.monotonic() < deadline:
        m = gcs.recv(["COMMAND_ACK", "STATUSTEXT"], 1)
        if m is None:
            continue
        if m.get_type() == "STATUSTEXT":
            texts.append(m.text)
        else:
            ack = m
    assert ack is not None and ack.result == M.MAV_RESULT_FAILED
    assert "PreArm: Battery 1 below minimum" in texts
    assert not _heartbeat(gcs, mock.sysid).base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    dump = mock.stop()
    assert dump["armed"] is False and dump["arm_requests"] == 1 and dump["flight_starts_unix"] == []


def test_every_item_is_announced_in_order_and_the_plane_lands_disarmed(start_mock):
    mock, gcs = start_mock("--fly", "--time-scale", "200", "--param", "AIRSPEED_MAX=40")
    items = _line(n_points=6, spacing=400.0, speed=30.0)
    items.append(Item(len(items), 3, 20, 0, 0, 0.0))
    assert gcs.upload(mock.sysid, items).result == M.MAV_MISSION_ACCEPTED
    assert _command(gcs, mock.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert _command(gcs, mock.sysid, M.MAV_CMD_MISSION_START).result == M.MAV_RESULT_ACCEPTED
    announced, disarmed = [], False
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and not disarmed:
        m = gcs.recv(["STATUSTEXT", "HEARTBEAT"], 1)
        if m is None:
            continue
        if m.get_type() == "STATUSTEXT" and m.text.startswith("Mission: "):
            announced.append(m.text)
        elif m.get_type() == "HEARTBEAT" and announced and m.get_srcSystem() == mock.sysid:
            disarmed = not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert disarmed
    want = ["Mission: 1 Takeoff", "Mission: 2 ChangeSpeed"] + [f"Mission: {i} WP" for i in range(3, 9)] + ["Mission: 9 RTL"]
    assert announced == want
    flight = mock.stop()["flight"]
    assert flight["speed_ms"] == 12.0 and flight["end"] == "returned to launch"
    # Airspeed 30 m/s from item 2: 2 x 2400 m out and back in well under the 12 m/s time.
    assert flight["flight_time_s"] < 2 * 2400 / 20


def test_item_reached_coalesces_at_a_high_time_scale(start_mock):
    # 40 waypoints 100 m apart at 12 m/s and 2000x: several are reached within one
    # 20 ms loop, and only the newest of them is reported, as ArduPilot's one pending
    # MISSION_ITEM_REACHED per link does.
    mock, gcs = start_mock("--fly", "--time-scale", "2000", "--acceptance-m", "20")
    items = _line(n_points=40, spacing=100.0)
    assert gcs.upload(mock.sysid, items).result == M.MAV_MISSION_ACCEPTED
    assert _command(gcs, mock.sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert _command(gcs, mock.sysid, M.MAV_CMD_MISSION_START).result == M.MAV_RESULT_ACCEPTED
    time.sleep(2.0)
    flight = mock.stop()["flight"]
    assert flight["reached"] == list(range(1, 42))
    reported = flight["reported_reached"]
    assert reported == sorted(reported) and set(reported) <= set(flight["reached"])
    assert len(reported) < len(flight["reached"])


def test_loiter_time_is_held():
    at = dataclasses.replace(_wp(2, 0, 1000, cmd=19), param1=300.0)
    held = _fly([_takeoff(1), at, _wp(3, 0, 2000)], speed_ms=20.0)
    plain = _fly([_takeoff(1), _wp(2, 0, 1000), _wp(3, 0, 2000)], speed_ms=20.0)
    assert held.reached == [1, 2, 3] and plain.reached == [1, 2, 3]
    assert abs(held.t - plain.t - 300.0) < 30.0
