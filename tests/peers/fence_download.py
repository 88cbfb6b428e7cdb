#!/usr/bin/env python3
"""Download a vehicle's fence with pymavlink, independently of terracover.

    fence_download.py tcp:127.0.0.1:PORT [TIMEOUT_S]

MISSION_REQUEST_LIST (mission_type 1, MAV_MISSION_TYPE_FENCE), then
MISSION_REQUEST_INT for each item, then MISSION_ACK; prints one JSON line:
{"count": N, "items": [{"seq", "command", "frame", "x", "y", "param1",
"mission_type"}...], "mission_count": M, "params": {"FENCE_ENABLE": ...}}.
Exit 1 on a timeout.
"""
import json
import sys
import time

from pymavlink import mavutil

FENCE = mavutil.mavlink.MAV_MISSION_TYPE_FENCE


def main():
    url = sys.argv[1]
    timeout = float(sys.argv[2]) if len(sys.argv) > 2 else 20
    deadline = time.time() + timeout
    m = mavutil.mavlink_connection(url, source_system=249, source_component=190, autoreconnect=False)
    if not m.wait_heartbeat(timeout=timeout):
        raise SystemExit("fence_download: no heartbeat")
    ts, tc = m.target_system, m.target_component

    def ask(send, want, match):
        """Send, and resend every second, until a `want` message matching."""
        while time.time() < deadline:
            send()
            t = time.time() + 1
            while time.time() < t:
                msg = m.recv_match(type=want, blocking=True, timeout=0.2)
                if msg is not None and match(msg):
                    return msg
        raise SystemExit(f"fence_download: no {want}")

    def count_of(mission_type):
        c = ask(lambda: m.mav.mission_request_list_send(ts, tc, mission_type), "MISSION_COUNT",
                lambda x: x.mission_type == mission_type)
        return c.count

    n = count_of(FENCE)
    items = []
    for seq in range(n):
        it = ask(lambda: m.mav.mission_request_int_send(ts, tc, seq, FENCE), "MISSION_ITEM_INT",
                 lambda x, s=seq: x.seq == s and x.mission_type == FENCE)
        items.append({k: getattr(it, k) for k in ("seq", "command", "frame", "x", "y", "param1", "mission_type")})
    if n:
        m.mav.mission_ack_send(ts, tc, 0, FENCE)
    mission_count = count_of(0)
    if mission_count:
        m.mav.mission_ack_send(ts, tc, 0, 0)
    params = {}
    for name in ("FENCE_ENABLE", "FENCE_TYPE"):
        p = ask(lambda: m.mav.param_request_read_send(ts, tc, name.encode(), -1), "PARAM_VALUE",
                lambda x, nm=name: x.param_id == nm)
        params[name] = p.param_value
    print(json.dumps({"count": n, "items": items, "mission_count": mission_count, "params": params}))
    m.close()


if __name__ == "__main__":
    main()
