"""Independent clearance of an exported mission over a DSM (issue 17).

usage: check_dsm_clearance.py DSM WAYPOINTS STEP_M
Parses the QGC WPL file (frame 0, AMSL), takes the flown points (takeoff,
then every NAV_WAYPOINT), samples each straight segment every STEP_M metres
(in the DSM-independent UTM zone 11N) and reads the DSM bilinearly between
pixel centres with rasterio's transform. Prints the smallest height above the
DSM and where, as JSON."""
import json
import sys

import numpy as np
import rasterio
from pyproj import Transformer

dsm_path, wpl, step = sys.argv[1], sys.argv[2], float(sys.argv[3])

pts = []
with open(wpl) as f:
    lines = f.read().splitlines()
assert lines[0].startswith("QGC WPL 110"), lines[0]
for ln in lines[1:]:
    v = ln.split("\t")
    seq, frame, cmd = int(v[0]), int(v[2]), int(v[3])
    lat, lon, alt = float(v[8]), float(v[9]), float(v[10])
    if seq == 0:
        continue  # home, on the ground
    if cmd in (16, 22):
        assert frame == 0, f"item {seq}: frame {frame}, expected 0 (AMSL)"
        pts.append((lon, lat, alt))

utm = Transformer.from_crs("EPSG:4326", "EPSG:32611", always_xy=True)
back = Transformer.from_crs("EPSG:32611", "EPSG:4326", always_xy=True)
with rasterio.open(dsm_path) as ds:
    z = ds.read(1).astype(np.float64)
    inv = ~ds.transform
    rows, cols = z.shape

    def height(lon, lat):
        c, r = inv * (lon, lat)
        c, r = c - 0.5, r - 0.5  # between pixel centres
        if not (0 <= c <= cols - 1 and 0 <= r <= rows - 1):
            return None
        c0, r0 = min(int(c), cols - 2), min(int(r), rows - 2)
        u, w = c - c0, r - r0
        return ((1 - w) * ((1 - u) * z[r0, c0] + u * z[r0, c0 + 1])
                + w * ((1 - u) * z[r0 + 1, c0] + u * z[r0 + 1, c0 + 1]))

    best = (float("inf"), None)
    outside = 0
    samples = 0
    for (lo0, la0, a0), (lo1, la1, a1) in zip(pts, pts[1:]):
        x0, y0 = utm.transform(lo0, la0)
        x1, y1 = utm.transform(lo1, la1)
        n = max(1, int(np.ceil(np.hypot(x1 - x0, y1 - y0) / step)))
        for k in range(n + 1):
            t = k / n
            lon, lat = back.transform(x0 + t * (x1 - x0), y0 + t * (y1 - y0))
            h = height(lon, lat)
            samples += 1
            if h is None:
                outside += 1
                continue
            c = a0 + t * (a1 - a0) - h
            if c < best[0]:
                best = (c, [x0 + t * (x1 - x0), y0 + t * (y1 - y0)])
print(json.dumps({"min_clearance_m": best[0], "at": best[1], "points": len(pts),
                  "samples": samples, "outside": outside}))
