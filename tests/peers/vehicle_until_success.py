"""Like ../shared/peers/mavsdk_vehicle.py, but keeps serving until a mission
arrives with result SUCCESS. On a lossy, duplicating link MAVSDK reports BUSY
for a duplicated MISSION_COUNT while the transfer goes on (it sends nothing
to the ground station for it), and TIMEOUT when its own retries of a request
run out; the shared script stops at the first report of any kind, this one
prints it and keeps going.

It prints 'done true' as soon as the items are printed and then keeps serving
for LINGER seconds, so that a read-back through a lossy link (which takes
longer than the shared script's few seconds) is answered; the test kills it.
Usage: python vehicle_until_success.py URL SECONDS LINGER"""
import json
import sys
import time

from mavsdk.component_type import ComponentType
from mavsdk.mavsdk import Configuration, Mavsdk
from mavsdk.plugins.mission_raw_server import MissionRawServer

url, wait_s, linger_s = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
mav = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
print("listening", url, mav.add_any_connection(url), flush=True)
server = MissionRawServer(mav.server_component())
ok = []


def on_mission(result, plan, _):
    print("mission", result.name, len(plan.mission_items), flush=True)
    if result.name != "SUCCESS":
        return
    for it in plan.mission_items:
        print(json.dumps({
            "seq": it.seq, "frame": it.frame, "command": it.command,
            "current": it.current, "autocontinue": it.autocontinue,
            "params": [it.param1, it.param2, it.param3, it.param4],
            "x": it.x, "y": it.y, "z": it.z, "mission_type": it.mission_type,
        }), flush=True)
    # Only now: the main thread prints "done" when it sees this, and the
    # test stops reading there, so every item must be out before it.
    ok.append(True)


server.subscribe_incoming_mission(on_mission)
start = time.time()
while time.time() - start < wait_s and not ok:
    time.sleep(0.1)
print("done", "true" if ok else "false", flush=True)
if ok:
    time.sleep(linger_s)  # keep serving the read-back
sys.exit(0 if ok else 1)
