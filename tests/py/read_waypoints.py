"""Read .waypoints files with pymavlink's own loader and print what it saw as JSON.

Usage: read_waypoints.py FILE...  ->  {"FILE": [{"command":…, "frame":…, "x":…, "y":…,
"z":…, "params":[p1,p2,p3,p4]}, …], …}
"""
import json
import sys

from pymavlink import mavwp

out = {}
for path in sys.argv[1:]:
    loader = mavwp.MAVWPLoader()
    count = loader.load(path)
    items = []
    for i in range(loader.count()):
        w = loader.wp(i)
        items.append({
            "seq": w.seq,
            "command": w.command,
            "frame": w.frame,
            "x": w.x,
            "y": w.y,
            "z": w.z,
            "params": [w.param1, w.param2, w.param3, w.param4],
            "autocontinue": w.autocontinue,
        })
    out[path] = {"count": count, "items": items}
json.dump(out, sys.stdout)
