#!/usr/bin/env python3
"""Seeds fuzz/corpus/<target>/ from tests/fixtures and a few generated cases,
so that nothing large is committed. Existing corpus files are kept (a campaign's
finds accumulate); seeds are rewritten. Usage: scripts/fuzz-seed.py [BINARY]
where BINARY is a built terracover (for a plan JSON seed; skipped if absent)."""
import glob, os, struct, subprocess, sys, tempfile

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
fx = os.path.join(root, "tests", "fixtures")
corpus = os.path.join(root, "fuzz", "corpus")


def put(target, name, data):
    d = os.path.join(corpus, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "seed-" + name), "wb") as f:
        f.write(data)


def read(*p):
    with open(os.path.join(fx, *p), "rb") as f:
        return f.read()


for p in sorted(glob.glob(os.path.join(fx, "dem", "*.tif"))):
    put("dem_geotiff", os.path.basename(p), open(p, "rb").read())

asc, prj = read("dem", "bt_aaigrid.asc"), read("dem", "bt_aaigrid.prj")
put("dem_asc_prj", "with-prj", prj + b"\0" + asc)
put("dem_asc_prj", "no-prj", asc)

# First byte: the small tile's side, 2 + byte % 63 (fuzz_targets/dem_hgt.rs).
put("dem_hgt", "n34w119", b"\x01N34W119.hgt\n" + struct.pack(">9h", 100, 200, -32768, 300, 400, 500, 600, 700, 800))
put("dem_hgt", "s01e010", b"\x00s01e010.SRTMGL1.hgt\n" + struct.pack(">2h", 1, 2))
put("dem_hgt", "s89e179-64", b"\x3es89e179.hgt\n" + struct.pack(">4h", -32768, 0, 32767, -32767))

pts = "".join(f"{x * 10.0} {y * 10.0} {100 + x + 0.5 * y + 0.1 * x * y}\n" for x in range(6) for y in range(6))
put("dem_xyz", "grid6", ("x y z\n" + pts).encode())
put("dem_xyz", "csv6", pts.replace(" ", ",").encode())

# Written by tests/peers/make_las.py --seeds (laspy): LAS 1.2 with GeoKeys, LAZ 1.4 with WKT.
for p in sorted(glob.glob(os.path.join(fx, "las", "*.la[sz]"))):
    put("dem_las", os.path.basename(p), open(p, "rb").read())

for ext in ("geojson", "kml"):
    for p in sorted(glob.glob(os.path.join(fx, "geo", "*." + ext))):
        put("area_" + ext, os.path.basename(p), open(p, "rb").read())
put("area_csv", "utm11", read("geo", "area_bigtujunga_utm11.csv"))
# A ring with a hole, and a second part (blank lines end blocks: README).
put("area_csv", "hole-part", b"x,y\n0,0\n100,0\n100,100\n0,100\n\n40,40\n60,40\n60,60\n40,60\n\n200,0\n300,0\n300,80\n")


def shp(records, shape_type=5):
    """A .shp of Polygon records, each a list of rings (lists of x, y), as
    written: outer rings clockwise, holes counter-clockwise."""
    body = b""
    for i, rings in enumerate(records):
        n = sum(len(r) for r in rings)
        rec = struct.pack("<i4d2i", shape_type, 0, 0, 0, 0, len(rings), n)
        at = 0
        for r in rings:
            rec += struct.pack("<i", at)
            at += len(r)
        for r in rings:
            rec += b"".join(struct.pack("<2d", x, y) for x, y in r)
        if shape_type == 15:  # PolygonZ: z range and values, m range and values
            rec += struct.pack("<2d", 0, 0) + struct.pack(f"<{n}d", *([100.0] * n))
            rec += struct.pack("<2d", 0, 0) + struct.pack(f"<{n}d", *([0.0] * n))
        body += struct.pack(">2i", i + 1, len(rec) // 2) + rec
    head = struct.pack(">7i", 9994, 0, 0, 0, 0, 0, (100 + len(body)) // 2)
    head += struct.pack("<2i4d4d", 1000, shape_type, 0, 0, 0, 0, 0, 0, 0, 0)
    return head + body


sq = lambda x0, y0, s: [(x0, y0), (x0, y0 + s), (x0 + s, y0 + s), (x0 + s, y0), (x0, y0)]
put("area_shp", "utm-hole-part", shp([[sq(382500, 3804200, 200), sq(382550, 3804250, 50)[::-1]], [sq(382800, 3804200, 100)]]))
put("area_shp", "polygonz", shp([[sq(0, 0, 100)]], 15))
put("area_shp", "island", shp([[sq(0, 0, 100), sq(20, 20, 60)[::-1], sq(40, 40, 20)]]))

for p in sorted(glob.glob(os.path.join(fx, "geo", "nofly_*.geojson"))):
    put("zone_file", os.path.basename(p), b"\x00" + open(p, "rb").read())
put("zone_file", "csv-blocks", b"\x02x,y\n0,0\n10,0\n10,10\n\n20,20\n30,20\n30,30\n")

frames = read("mavlink", "pymavlink_frames.bin")
put("mavlink_frame", "pymavlink-whole", b"\xff" + frames)
put("mavlink_frame", "pymavlink-bytes", b"\x00" + frames)
# Found by the campaign: noise whose false start has a matching CRC by chance
# (docs/reliability.md); kept so the property's exception stays exercised.
put("mavlink_frame", "crc-coincidence", bytes.fromhex(
    "07e325fd2500000501012700009c13a9c2bad68fbf00000000000000000000000000000000000000400a00cd00ffbe02000168bafd00e27c14b9127383fd2500000501012700009c13a9c2bad68fbf0000000000000000000000002500000501012700009c13a9c2bad68fbf00000000000000000000000000000000000000400a00cd00ffbe02000168bafd00e27c14b9127383fd2500000501012700009c13a9c2bad68fbf00000000000000002500000501012700009c13a9c2bad68fbf00000000000000000000000000000000000000400a00cd00ffbe02000168bafd00e27c14b9127383fd2500000501012700009c13a9c2bad68fbf00000000000000000000000000000000000e0000400a00005b"))


def upload_script(n, lossy):
    """A vehicle that does everything right (ops as in fuzz_targets/mission_upload.rs)."""
    s = bytes([n - 1, 0, 0])  # mission of n items; heartbeat (ArduPilot)
    for seq in range(n):
        s += bytes([1]) + struct.pack("<H", seq)
        if lossy:
            s += bytes([9]) + bytes([1]) + struct.pack("<H", seq)  # silence, repeated request
    s += bytes([3, 0])  # ACK accepted
    s += bytes([4]) + struct.pack("<H", n)  # read-back: MISSION_COUNT
    for seq in range(n):
        s += bytes([5]) + struct.pack("<H", seq)
    return s


put("mission_upload", "good3", upload_script(3, False))
put("mission_upload", "lossy5", upload_script(5, True))
put("mission_upload", "nack", bytes([2, 0, 0, 1, 0, 0, 3, 4]))


def df_fmt(t, length, name, chars, cols):
    pad = lambda s, n: s.encode().ljust(n, b"\0")
    return bytes([0xA3, 0x95, 128, t, length]) + pad(name, 4) + pad(chars, 16) + pad(cols, 64)


log = df_fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")
log += df_fmt(81, 46, "CAM", "QBHIHLLeeeccC", "TimeUS,I,Img,GPSTime,GPSWeek,Lat,Lng,Alt,RelAlt,GPSAlt,R,P,Y")
log += df_fmt(83, 48, "MNT", "QBfffffffff", "TimeUS,I,DRoll,Roll,DPitch,Pitch,DYawB,YawB,DYawE,YawE,Dist")
for k in range(3):
    t = 10_000_000 + k * 1_000_000
    log += bytes([0xA3, 0x95, 81]) + struct.pack("<QBHIHiiiiihhH", t, 0, k + 1, 0, 0, 343733000 + k * 100, -1182766000, 110000, 2000, 110000, 0, 0, 9000)
    log += bytes([0xA3, 0x95, 83]) + struct.pack("<QB9f", t, 0, 0, 0, -60, -60, 0, 0, 0, 0, 0)
put("dataflash", "cam3", log)

exe = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "target", "debug", "terracover")
if os.path.exists(exe):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "plan.json")
        r = subprocess.run([exe, "plan", "-o", out], capture_output=True)
        if r.returncode == 0:
            # Small seeds keep the fuzzer fast: a few waypoints, no coverage grid.
            import json
            plan = json.load(open(out))
            plan["waypoints"] = plan["waypoints"][:6]
            plan.pop("coverage", None)
            put("plan_json", "bundled", json.dumps(plan, indent=1).encode())
        else:
            print("fuzz-seed: could not make a plan seed:", r.stderr.decode()[-300:], file=sys.stderr)
else:
    print(f"fuzz-seed: no {exe}; plan_json starts from its dictionary only", file=sys.stderr)
put("plan_json", "tag", b'{"format":"terracover-plan","version":1}')
