#!/usr/bin/env python3
"""Flies a .waypoints mission on a running ArduCopter SITL and waits for it to land.

usage: flight_check_fly.py CONNECT MISSION.waypoints [--rtl-after K] [--timeout S]

For tests/flight_check.rs (the test starts and kills SITL itself). Uploads the mission with
pymavlink (retrying while the firmware refuses uploads in its first seconds), arms in GUIDED,
switches to AUTO; with --rtl-after K switches to RTL once the mission has moved past its K-th
camera trigger item (DO_DIGICAM_CONTROL / IMAGE_START_CAPTURE, seen in MISSION_CURRENT), which
interrupts the survey halfway. Waits for the vehicle to disarm (landed). Prints one JSON line:
{"triggers": items passed, "rtl": whether RTL was commanded}. Exits non-zero on timeout.
"""
import argparse, json, sys, time
from pymavlink import mavutil, mavwp

ap = argparse.ArgumentParser()
ap.add_argument("connect")
ap.add_argument("mission")
ap.add_argument("--rtl-after", type=int, default=0)
ap.add_argument("--timeout", type=float, default=240.0)
a = ap.parse_args()
t_end = time.time() + a.timeout

def log(*m):
    print(*m, file=sys.stderr, flush=True)

def left():
    if time.time() > t_end:
        raise SystemExit("timeout")
    return t_end - time.time()

m = None
while m is None:
    try:
        m = mavutil.mavlink_connection(a.connect, source_system=255)
    except Exception as e:
        left(); time.sleep(0.5)
m.wait_heartbeat(timeout=left())
log("heartbeat", m.target_system, m.target_component)

wp = mavwp.MAVWPLoader()
wp.load(a.mission)
n = wp.count()

GLOBAL = (0, 3, 5, 6, 10, 11)  # frames whose x/y are degrees (×1e7 in MISSION_ITEM_INT)

def xy(it):
    if it.frame in GLOBAL:
        return int(round(it.x * 1e7)), int(round(it.y * 1e7))
    return int(round(it.x)), int(round(it.y))

# mission item indices of the camera triggers, to count them from MISSION_CURRENT
TRIGGER_CMDS = (203, 2000)
trigger_seqs = [i for i in range(n) if wp.wp(i).command in TRIGGER_CMDS]

def upload():
    m.mav.mission_count_send(m.target_system, m.target_component, n)
    while True:
        msg = m.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=3)
        if msg is None:
            return False
        if msg.get_type() == "MISSION_ACK":
            return msg.type == 0
        it = wp.wp(msg.seq)
        m.mav.mission_item_int_send(m.target_system, m.target_component, msg.seq, it.frame, it.command,
            0 if msg.seq else 1, it.autocontinue, it.param1, it.param2, it.param3, it.param4,
            *xy(it), it.z)

while not upload():
    log("upload refused, retrying"); left(); time.sleep(1)
log("uploaded", n)

def set_mode(name):
    mode = m.mode_mapping()[name]
    while True:
        m.mav.set_mode_send(m.target_system, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=2)
        if hb is not None and hb.custom_mode == mode:
            return
        left()

# MISSION_CURRENT (in the EXTENDED_STATUS stream) counts the triggers done.
m.mav.request_data_stream_send(m.target_system, m.target_component,
                               mavutil.mavlink.MAV_DATA_STREAM_EXTENDED_STATUS, 10, 1)
set_mode("GUIDED")
while True:
    m.mav.command_long_send(m.target_system, m.target_component, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=2)
    if ack is not None and ack.command == mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM and ack.result == 0:
        break
    left(); time.sleep(1)
log("armed")
set_mode("AUTO")
log("auto")
triggers, rtl = 0, False
while True:
    msg = m.recv_match(type=["MISSION_CURRENT", "HEARTBEAT", "STATUSTEXT"], blocking=True, timeout=1)
    left()
    if msg is None:
        continue
    t = msg.get_type()
    if t == "STATUSTEXT":
        log("status:", msg.text)
    elif t == "MISSION_CURRENT":
        # a trigger item runs when the vehicle moves on past it
        triggers = max(triggers, sum(1 for q in trigger_seqs if q < msg.seq))
        if a.rtl_after and triggers >= a.rtl_after and not rtl:
            set_mode("RTL"); rtl = True
            log("rtl after", triggers)
    elif t == "HEARTBEAT" and msg.get_srcComponent() == 1:
        if not (msg.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED):
            break
log("disarmed")
print(json.dumps({"triggers": triggers, "rtl": rtl}))
