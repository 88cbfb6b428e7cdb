#!/usr/bin/env python3
"""Fly a mission in ArduCopter SITL (../shared/peers/sitl) and report the log.

    sitl_fly.py --dir SCRATCH --instance N --home LAT,LON,ALT_AMSL[,HDG]
                [--gimbal-pitch MIN MAX] [--gimbal-roll DEG]
                [--rtl-after K] [--timeout S] [--sitl DIR]

Protocol on stdout/stdin, one JSON object per stdout line:
1. SITL starts in SCRATCH (eeprom.bin, logs/); its pid goes to SCRATCH/sitl.pid
   so a caller can kill it even if this script dies. The first free instance
   >= N is used (ports 5760 + 10·I … 5763 + 10·I).
2. Once the vehicle is heard and its EKF has an origin, this prints
   {"ready": true, "instance": I, "connect": "tcp:127.0.0.1:PORT", ...}:
   the caller uploads the mission over that link (SERIAL1; this script holds
   SERIAL0).
3. The caller writes a line to stdin: "fly" starts the flight (GUIDED, arm,
   AUTO), anything else (or EOF) stops SITL without flying.
4. With --rtl-after K, RTL is commanded after the K-th camera trigger (an
   interrupted flight). The flight ends when the vehicle disarms (landed),
   or fails at --timeout seconds of wall time.
5. SITL is stopped, the dataflash log parsed, and the last line is
   {"log": PATH, "cam": [...], "events": ..., ...} (also written to
   SCRATCH/flight.json). Exit 0 after a flight that disarmed, 1 otherwise.

SITL is killed on every path: normal end, exception, SIGTERM/SIGINT, and (via
PR_SET_PDEATHSIG) when this script itself is killed.
"""

import argparse
import ctypes
import json
import math
import os
import select
import signal
import socket
import subprocess
import sys
import time

from pymavlink import mavutil
from pymavlink import DFReader

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_SITL = os.path.normpath(os.path.join(HERE, "../../../shared/peers/sitl"))

# ArduCopter custom modes.
GUIDED, AUTO, RTL = 4, 3, 6
MODE_NAMES = {0: "STABILIZE", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL", 9: "LAND"}


def finite(v):
    """NaN/inf (the log has them: MNT.DYawE, Dist) become null: strict JSON."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [finite(x) for x in v]
    return v


def out(obj):
    print(json.dumps(finite(obj), allow_nan=False), flush=True)


def log(msg):
    print(f"sitl_fly: {msg}", file=sys.stderr, flush=True)


def port_free(port):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        s.bind(("0.0.0.0", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def die_with_parent():
    """In the child: get SIGKILL when the parent (this script) dies."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


class Sitl:
    def __init__(self, a):
        self.a = a
        self.proc = None
        self.instance = None
        self.stdout = None

    def gimbal_parm(self):
        p = os.path.join(self.a.dir, "gimbal.parm")
        lo, hi = self.a.gimbal_pitch
        r = self.a.gimbal_roll
        with open(p, "w") as f:
            f.write(f"MNT1_PITCH_MIN {lo}\nMNT1_PITCH_MAX {hi}\n")
            f.write(f"MNT1_ROLL_MIN {-r}\nMNT1_ROLL_MAX {r}\n")
            for extra in self.a.param:
                k, v = extra.split("=", 1)
                f.write(f"{k} {v}\n")
        return p

    def start(self):
        sitl = self.a.sitl
        binary = os.path.join(sitl, "arducopter")
        if not os.access(binary, os.X_OK):
            raise SystemExit(f"sitl_fly: no SITL firmware at {binary} (see ../shared/peers/sitl/README.md)")
        defaults = ",".join(
            [os.path.join(sitl, "copter.parm"), os.path.join(sitl, "extra.parm"), self.gimbal_parm()]
        )
        for inst in range(self.a.instance, self.a.instance + 10):
            ports = [5760 + 10 * inst + k for k in range(4)]
            if not all(port_free(p) for p in ports):
                log(f"instance {inst}: ports {ports} busy, trying the next")
                continue
            self.stdout = open(os.path.join(self.a.dir, f"sitl.{inst}.out"), "w")
            cmd = [binary, "--model", "+", "--speedup", str(self.a.speedup), "-I", str(inst), "--wipe",
                   "--defaults", defaults, "--home", self.a.home]
            self.proc = subprocess.Popen(cmd, cwd=self.a.dir, stdout=self.stdout, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, preexec_fn=die_with_parent)
            with open(os.path.join(self.a.dir, "sitl.pid"), "w") as f:
                f.write(str(self.proc.pid))
            # SITL listens on SERIAL0 within a second; a bind failure ends it.
            t = time.time()
            while time.time() - t < 15:
                if self.proc.poll() is not None:
                    break
                if not port_free(ports[0]):
                    self.instance = inst
                    return ports
                time.sleep(0.1)
            log(f"instance {inst}: SITL did not come up ({self.output_tail()}); trying the next")
            self.stop()
        raise SystemExit("sitl_fly: no free SITL instance")

    def output_tail(self):
        try:
            with open(self.stdout.name) as f:
                return f.read()[-400:].replace("\n", " | ")
        except (OSError, AttributeError):
            return ""

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc = None
        if self.stdout:
            self.stdout.close()


def connect(port, deadline, sitl):
    while True:
        if sitl.proc is None or sitl.proc.poll() is not None or "PANIC" in sitl.output_tail():
            raise SystemExit(f"sitl_fly: SITL stopped before it was heard: {sitl.output_tail()}")
        try:
            m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=250, source_component=190,
                                           autoreconnect=False)
            if m.wait_heartbeat(timeout=3):
                return m
            m.close()
        except (OSError, ConnectionError):
            pass
        if time.time() > deadline:
            raise SystemExit(f"sitl_fly: no heartbeat on tcp:127.0.0.1:{port}")
        time.sleep(0.5)


class Flight:
    """Reads the vehicle while it flies: mode, armed, camera triggers, texts."""

    def __init__(self, m):
        self.m = m
        self.texts = []
        self.triggers = 0
        self.armed = False
        self.mode = None
        self.ekf_origin = False
        self.was_armed = False

    def pump(self, timeout=0.2):
        msg = self.m.recv_match(blocking=True, timeout=timeout)
        while msg is not None:
            t = msg.get_type()
            if t == "HEARTBEAT" and msg.get_srcComponent() == 1 and msg.type != 6:
                self.armed = bool(msg.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                self.was_armed |= self.armed
                self.mode = msg.custom_mode
            elif t == "STATUSTEXT":
                self.texts.append(msg.text)
                if "origin set" in msg.text:
                    self.ekf_origin = True
            elif t == "CAMERA_FEEDBACK":
                self.triggers += 1
            elif t == "GPS_GLOBAL_ORIGIN":
                self.ekf_origin = True
            msg = self.m.recv_match(blocking=False)

    def set_mode(self, mode, deadline):
        while self.mode != mode:
            self.m.mav.set_mode_send(self.m.target_system, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
            t = time.time() + 1
            while time.time() < t and self.mode != mode:
                self.pump()
            if time.time() > deadline:
                raise TimeoutError(f"mode {MODE_NAMES.get(mode, mode)} not taken")

    def arm(self, deadline):
        while not self.armed:
            self.m.mav.command_long_send(self.m.target_system, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                                         0, 1, 0, 0, 0, 0, 0, 0)
            t = time.time() + 2
            while time.time() < t and not self.armed:
                self.pump()
            if time.time() > deadline:
                raise TimeoutError("not armed (pre-arm checks: " + "; ".join(self.texts[-5:]) + ")")


def wait_line():
    """The caller's word on stdin ("fly" or anything else); None on EOF."""
    line = sys.stdin.readline()
    return line.strip() if line else None


def wait_ready(m):
    f = Flight(m)
    # Vehicle position and EKF: wait until it could arm (GPS lock, origin).
    t = time.time() + 60
    while not f.ekf_origin and time.time() < t:
        f.pump()
    m.mav.request_data_stream_send(m.target_system, 1, mavutil.mavlink.MAV_DATA_STREAM_ALL, 4, 1)
    return f


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", required=True)
    ap.add_argument("--instance", type=int, default=0)
    ap.add_argument("--home", required=True, help="LAT,LON,ALT_AMSL[,HEADING]")
    ap.add_argument("--speedup", type=float, default=10)
    ap.add_argument("--gimbal-pitch", type=float, nargs=2, default=[-90, 30])
    ap.add_argument("--gimbal-roll", type=float, default=30)
    ap.add_argument("--param", action="append", default=[], help="extra NAME=VALUE for the SITL defaults")
    ap.add_argument("--rtl-after", type=int, default=None, help="command RTL after this many camera triggers")
    ap.add_argument("--timeout", type=float, default=240, help="wall seconds for the whole run")
    ap.add_argument("--sitl", default=os.environ.get("TERRACOVER_SITL", DEFAULT_SITL))
    a = ap.parse_args()
    if a.home.count(",") == 2:
        a.home += ",0"
    a.dir = os.path.abspath(a.dir)
    os.makedirs(a.dir, exist_ok=True)
    deadline = time.time() + a.timeout
    t0 = time.time()

    def on_signal(sig, _frame):
        raise SystemExit(f"sitl_fly: signal {sig}")

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGHUP, on_signal)
    sitl = Sitl(a)
    result = {"ok": False}
    try:
        ports = sitl.start()
        m = connect(ports[0], deadline, sitl)
        f = wait_ready(m)
        out({"ready": True, "instance": sitl.instance, "connect": f"tcp:127.0.0.1:{ports[2]}",
             "ports": ports, "startup_s": round(time.time() - t0, 2)})
        # Keep the link alive (heartbeats, reading) while the caller uploads.
        word = None
        while True:
            f.pump(0.1)
            r, _, _ = select.select([sys.stdin], [], [], 0)
            if r:
                word = wait_line()
                break
            if time.time() > deadline:
                raise TimeoutError("no word from the caller on stdin")
        if word != "fly":
            result = {"ok": True, "flown": False}
            return 0
        t_fly = time.time()
        f.set_mode(GUIDED, deadline)
        f.arm(deadline)
        f.set_mode(AUTO, deadline)
        rtl_sent = False
        while True:
            f.pump()
            if a.rtl_after is not None and not rtl_sent and f.triggers >= a.rtl_after:
                f.set_mode(RTL, deadline)
                rtl_sent = True
                log(f"RTL after {f.triggers} trigger(s)")
            if f.was_armed and not f.armed:
                break
            if time.time() > deadline:
                raise TimeoutError(f"still flying after {a.timeout} s (mode {f.mode}, {f.triggers} triggers)")
        result = {"ok": True, "flown": True, "flight_wall_s": round(time.time() - t_fly, 2),
                  "triggers_seen": f.triggers, "rtl_commanded": rtl_sent, "texts": f.texts}
        return 0
    except (TimeoutError, OSError) as e:
        result = {"ok": False, "error": str(e)}
        return 1
    finally:
        sitl.stop()
        try:
            result.update(read_log(a.dir))
        except Exception as e:  # a missing or truncated log is reported, not hidden
            result["log_error"] = repr(e)
        result["wall_s"] = round(time.time() - t0, 2)
        with open(os.path.join(a.dir, "flight.json"), "w") as fj:
            json.dump(finite(result), fj, allow_nan=False)
        out(result)


def decimate(rows, step_us):
    outr, t = [], None
    for row in rows:
        if t is None or row["TimeUS"] - t >= step_us:
            outr.append({k: row[k] for k in ("TimeUS", "Lat", "Lng", "Alt")})
            t = row["TimeUS"]
    return outr


def latest_log(d):
    logs = os.path.join(d, "logs")
    bins = sorted(p for p in os.listdir(logs) if p.upper().endswith(".BIN"))
    if not bins:
        raise FileNotFoundError(f"no .BIN log in {logs}")
    return os.path.join(logs, bins[-1])


def read_log(d):
    """The log's path and what a flight test checks, per camera trigger."""
    path = latest_log(d)
    r = DFReader.DFReader_binary(path, zero_time_base=True)
    want = {"CAM", "MNT", "MOUN", "ATT", "RCOU", "MODE", "ERR", "EV", "POS", "CMD", "MSG", "PARM"}
    series = {k: [] for k in want}
    while True:
        msg = r.recv_match(type=list(want))
        if msg is None:
            break
        t = msg.get_type()
        d = msg.to_dict()
        d.pop("mavpackettype", None)
        series[t].append(d)
    params = {p["Name"]: p["Value"] for p in series["PARM"]}
    mnt_kind = "MNT" if series["MNT"] else "MOUN"

    def before(rows, t_us):
        """The last row at or before t_us (rows sorted by TimeUS)."""
        best = None
        for row in rows:
            if row["TimeUS"] > t_us:
                break
            best = row
        return best

    def servo_angle(n, pwm, lo, hi):
        smin = params.get(f"SERVO{n}_MIN", 1100)
        smax = params.get(f"SERVO{n}_MAX", 1900)
        rev = params.get(f"SERVO{n}_REVERSED", 0)
        f = (pwm - smin) / (smax - smin)
        if rev:
            f = 1 - f
        return lo + f * (hi - lo)

    cams = []
    for c in series["CAM"]:
        t = c["TimeUS"]
        att = before(series["ATT"], t)
        mnt = before(series[mnt_kind], t)
        rc = before(series["RCOU"], t)
        entry = {"cam": c, "att": att, "mnt": mnt}
        if rc:
            entry["rcou"] = {k: rc.get(k) for k in ("C9", "C10", "C11", "C12")}
            # Body-frame gimbal angles from the servo outputs (SERVO9 roll,
            # SERVO10 pitch, extra.parm), through the MNT1 limits.
            entry["servo_roll_deg"] = servo_angle(9, rc["C9"], params.get("MNT1_ROLL_MIN", -30),
                                                  params.get("MNT1_ROLL_MAX", 30))
            entry["servo_pitch_deg"] = servo_angle(10, rc["C10"], params.get("MNT1_PITCH_MIN", -90),
                                                   params.get("MNT1_PITCH_MAX", 30))
        cams.append(entry)
    pos = series["POS"]
    return {
        "log": path,
        "cam": cams,
        "mount_msg": mnt_kind,
        "modes": [{"TimeUS": x["TimeUS"], "Mode": x.get("Mode"), "Reason": x.get("Rsn")} for x in series["MODE"]],
        "err": series["ERR"],
        "ev": series["EV"],
        "msg": [x.get("Message") for x in series["MSG"]],
        # The track at about 2 Hz (for via and path checks).
        "track": decimate(pos, 500_000),
        "first_pos": pos[0] if pos else None,
        "last_pos": pos[-1] if pos else None,
        "cmd": series["CMD"],
        "params": {k: params[k] for k in sorted(params) if k.startswith(("MNT1_", "SERVO9_", "SERVO10_", "CAM1_"))},
    }


if __name__ == "__main__":
    sys.exit(main())
