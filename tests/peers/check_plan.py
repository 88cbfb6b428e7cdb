"""Parse a QGroundControl .plan with MAVSDK's MissionRaw.import_qgroundcontrol_mission.

MissionRaw needs a System, so an in-process autopilot and ground station are
connected over localhost UDP (port from argv[2]). Prints the items as JSON.
"""
import json
import sys

from mavsdk.component_type import ComponentType
from mavsdk.mavsdk import Configuration, Mavsdk
from mavsdk.plugins.mission_raw import MissionRaw

path, port = sys.argv[1], int(sys.argv[2])
ap = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
ap.add_any_connection(f"udpin://127.0.0.1:{port}")
ap.server_component()
gcs = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
gcs.add_any_connection(f"udpout://127.0.0.1:{port}")
system = gcs.first_autopilot(10.0)
if system is None:
    print(json.dumps({"error": "no system"}))
    sys.exit(3)
data = MissionRaw(system).import_qgroundcontrol_mission(path)
items = [[it.seq, it.frame, it.command, it.current, it.autocontinue,
          it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z]
         for it in data.mission_items]
print(json.dumps({"items": items, "rally": len(data.rally_items),
                  "fence": len(data.geofence_items)}))
