"""fleet_up.py: one mock per vehicle of a fleet file, both link layouts."""

import json
import subprocess
import sys

from conftest import SITL, free_udp_port
from procs import Proc
from gcs import Gcs, M, waypoints

FLEET_UP = SITL / "fleet_up.py"


def test_fleet_up_starts_one_mock_per_vehicle(tmp_path):
    p1, p2 = free_udp_port(), free_udp_port()
    fleet = tmp_path / "fleet.toml"
    fleet.write_text(f'''
[[vehicle]]
id = "P01-FY-1-1"
connect = "udpin:127.0.0.1:{p1}"
sysid = 11

[[vehicle]]
id = "P01-FY-2-1"
connect = "udpout:127.0.0.1:{p2}"
sysid = 12
''')
    g1 = Gcs(f"udpin:127.0.0.1:{p1}")
    ready = tmp_path / "ready.json"
    dumps = tmp_path / "dumps"
    g2 = None
    proc = Proc(tmp_path, "fleet_up", [sys.executable, str(FLEET_UP), "--fleet", str(fleet), "--dump-dir", str(dumps),
                                       "--ready-file", str(ready), "--home", "-35.5,149.5,600", "--",
                                       "--max-items", "5"], ready)
    try:
        info = proc.info
        assert [(v["id"], v["sysid"], v["link"]) for v in info] == [
            ("P01-FY-1-1", 11, f"udpout:127.0.0.1:{p1}"), ("P01-FY-2-1", 12, f"udpin:127.0.0.1:{p2}")]
        g2 = Gcs(f"udpout:127.0.0.1:{p2}")
        g2.hello()
        assert g1.wait_heartbeat(3).get_srcSystem() == 11
        assert g2.wait_heartbeat(3).get_srcSystem() == 12
        assert g1.upload(11, waypoints(3)).result == M.MAV_MISSION_ACCEPTED
        assert g2.upload(12, waypoints(4)).result == M.MAV_MISSION_ACCEPTED
        # Mock flags reach every mock, with or without "--".
        assert g2.upload(12, waypoints(5)).result == M.MAV_MISSION_NO_SPACE
        home = g1.download(11)[0]
        assert (home.x, home.y, round(home.z)) == (-355000000, 1495000000, 600)
    finally:
        code = proc.stop()
        g1.close()
        if g2 is not None:
            g2.close()
    assert code == 0, proc.stderr()
    d1 = json.loads((dumps / "P01-FY-1-1.json").read_text())
    d2 = json.loads((dumps / "P01-FY-2-1.json").read_text())
    assert (d1["sysid"], len(d1["mission"])) == (11, 4)
    assert (d2["sysid"], len(d2["mission"])) == (12, 5)


def test_bad_fleet_file_names_the_vehicle(tmp_path):
    fleet = tmp_path / "fleet.toml"
    fleet.write_text('[[vehicle]]\nid = "A"\nconnect = "udpin:127.0.0.1:14551"\nsysid = 11\n'
                     '[[vehicle]]\nid = "B"\nconnect = "tcp:127.0.0.1:5760"\nsysid = 12\n')
    p = subprocess.run([sys.executable, str(FLEET_UP), "--fleet", str(fleet)], capture_output=True, text=True,
                       timeout=20)
    assert p.returncode == 2
    assert "vehicle #2 (B)" in p.stderr and "connect" in p.stderr


def test_duplicate_sysid_is_refused(tmp_path):
    fleet = tmp_path / "fleet.toml"
    fleet.write_text('[[vehicle]]\nid = "A"\nconnect = "udpin:127.0.0.1:14551"\nsysid = 11\n'
                     '[[vehicle]]\nid = "B"\nconnect = "udpin:127.0.0.1:14552"\nsysid = 11\n')
    p = subprocess.run([sys.executable, str(FLEET_UP), "--fleet", str(fleet)], capture_output=True, text=True,
                       timeout=20)
    assert p.returncode == 2 and "share sysid 11" in p.stderr


def test_fleet_keys_home_autopilot_and_params_reach_each_mock(tmp_path):
    p1, p2 = free_udp_port(), free_udp_port()
    fleet = tmp_path / "fleet.toml"
    fleet.write_text(f'''
[[vehicle]]
id = "A"
connect = "udpin:127.0.0.1:{p1}"
sysid = 21
home = [-35.25, 149.25, 610.5]
params = {{ AIRSPEED_MAX = 30, ROLL_LIMIT_DEG = 50.5 }}

[[vehicle]]
id = "B"
connect = "udpin:127.0.0.1:{p2}"
sysid = 22
autopilot = "px4"
''')
    g1, g2 = Gcs(f"udpin:127.0.0.1:{p1}"), Gcs(f"udpin:127.0.0.1:{p2}")
    ready = tmp_path / "ready.json"
    proc = Proc(tmp_path, "fleet_up", [sys.executable, str(FLEET_UP), "--fleet", str(fleet), "--dump-dir",
                                       str(tmp_path / "d"), "--ready-file", str(ready)], ready)
    try:
        assert [v["autopilot"] for v in proc.info] == ["ardupilot", "px4"]
        assert g1.wait_heartbeat(3).autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert g2.wait_heartbeat(3).autopilot == M.MAV_AUTOPILOT_PX4
        home = g1.download(21)[0]
        assert (home.x, home.y, home.z) == (-352500000, 1492500000, 610.5)
        for name, value in (("AIRSPEED_MAX", 30), ("ROLL_LIMIT_DEG", 50.5), ("WP_RADIUS", 90)):
            g1.conn.mav.param_request_read_send(21, 1, name.encode(), -1)
            assert g1.recv(["PARAM_VALUE"], 2).param_value == value
    finally:
        code = proc.stop()
        g1.close()
        g2.close()
    assert code == 0, proc.stderr()


def test_bad_fleet_keys_are_named(tmp_path):
    fleet = tmp_path / "fleet.toml"
    base = '[[vehicle]]\nid = "A"\nconnect = "udpin:127.0.0.1:14551"\nsysid = 11\n'
    for extra, words in (('home = [1, 2]\n', "`home`"), ('home = [95, 2, 3]\n', "`home`"),
                         ('autopilot = "inav"\n', "`autopilot`"), ('params = { WP_RADIUS = "x" }\n', "WP_RADIUS"),
                         ('params = [1]\n', "`params`")):
        fleet.write_text(base + extra)
        p = subprocess.run([sys.executable, str(FLEET_UP), "--fleet", str(fleet)], capture_output=True, text=True,
                           timeout=20)
        assert p.returncode == 2 and "vehicle #1 (A)" in p.stderr and words in p.stderr, (extra, p.stderr)
