"""Load a QGC WPL file with pymavlink's MAVWPLoader; print its items as JSON."""
import json
import sys

from pymavlink import mavwp

w = mavwp.MAVWPLoader()
n = w.load(sys.argv[1])
items = []
for i in range(w.count()):
    m = w.wp(i)
    items.append([m.seq, m.frame, m.command, m.current, m.autocontinue,
                  m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z])
print(json.dumps({"loaded": n, "items": items}))
