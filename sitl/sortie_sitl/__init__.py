"""A mock ArduPilot fixed-wing autopilot for testing sortie's MAVLink link.

The package is split by job: `config` (flags), `link` (UDP transport with
fault injection), `signing` (MAVLink 2 signature checks), `mission` (the
vehicle side of the mission protocol), `flight` and `geo` (kinematic flight of
a stored mission), `vehicle` (ties them together, no sockets, no clock of its
own), `dump` (the JSON record tests compare against) and `runner` (the event
loop: sockets, signals, files).
"""

import os

# pymavlink picks the protocol version from the environment at import time;
# everything here speaks MAVLink 2 (mission_type, signing).
os.environ["MAVLINK20"] = "1"
