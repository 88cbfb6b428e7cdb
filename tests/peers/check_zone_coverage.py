"""Independent check that the area outside no-fly zones is seen by enough photos (shapely).

Usage: check_zone_coverage.py PLAN.json ZONES.geojson AREA.csv DEM.tif MIN_VIEWS [DROP_LAST]

Each photo's footprint is rebuilt from the plan JSON's air point, heading,
gimbal pitch and roll and camera (the gimbal convention of
docs/conventions.md: axis_body = (cos θ, sin φ sin θ, −cos φ sin θ) in
forward–right–down at heading ψ), by casting 8 rays per image side onto the
DEM itself (rasterio, bilinear; not terracover's B-spline surface), marched
at 0.25 m. The footprints' union (≥ 1 view) and the union of their pairwise
intersections (≥ 2 views, via shapely's STRtree; MIN_VIEWS ≤ 2) are measured
against the area minus the full-column zones that the photos' altitudes
reach. Occlusion is not modelled (terracover's analysis does model it).
DROP_LAST leaves the last N photos out (a control: the plan without its
zone pass). Prints one JSON line.
"""
import json
import math
import sys
import warnings

import numpy as np
import pyproj
import rasterio
from scipy.interpolate import RegularGridInterpolator
from shapely.geometry import Polygon, shape
from shapely.ops import transform, unary_union
from shapely.strtree import STRtree

warnings.simplefilter("ignore", DeprecationWarning)
TO_UTM = pyproj.Transformer.from_crs(4326, 32611, always_xy=True).transform

plan_path, zones_path, area_path, dem_path, min_views = sys.argv[1:6]
min_views = int(min_views)
drop_last = int(sys.argv[6]) if len(sys.argv) > 6 else 0
plan = json.load(open(plan_path))
cam = plan["params"]["camera"]
tx = 0.5 * cam["sensor_width_mm"] / cam["focal_length_mm"]
ty = 0.5 * cam["sensor_height_mm"] / cam["focal_length_mm"]

with rasterio.open(dem_path) as ds:
    z = ds.read(1).astype(float)
    t = ds.transform
    xs = t.c + t.a * (np.arange(ds.width) + 0.5)
    ys = t.f + t.e * (np.arange(ds.height) + 0.5)
# RegularGridInterpolator wants increasing axes.
if ys[0] > ys[-1]:
    ys, z = ys[::-1], z[::-1, :]
dem = RegularGridInterpolator((ys, xs), z, bounds_error=False, fill_value=np.nan)


def frame(w):
    psi, th, ph = (math.radians(w[k]) for k in ("heading_deg", "gimbal_pitch_deg", "gimbal_roll_deg"))
    F = np.array([math.sin(psi), math.cos(psi), 0.0])
    R = np.array([math.cos(psi), -math.sin(psi), 0.0])
    D = np.array([0.0, 0.0, -1.0])
    st, ct, sf, cf = math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)
    axis = ct * F + sf * st * R - cf * st * D
    right = cf * R + sf * D
    down = st * F - sf * ct * R + cf * ct * D
    return axis, right, -down


T = np.arange(0.25, 200.0, 0.25)


def hits(o, dirs):
    """Where each ray o + t·d first goes below the DEM: marched at 0.25 m,
    then linearly between the last sample above and the first below."""
    d = dirs / np.linalg.norm(dirs, axis=1)[:, None]
    p = o[None, None, :] + T[None, :, None] * d[:, None, :]
    h = dem(np.stack([p[..., 1], p[..., 0]], axis=-1))
    gap = p[..., 2] - h
    out = []
    for r in range(len(d)):
        below = np.nonzero(gap[r] < 0)[0]
        if len(below) == 0 or np.isnan(gap[r, : below[0] + 1]).any():
            continue
        k = below[0]
        a = gap[r, k - 1] if k > 0 else 0.0
        f = a / (a - gap[r, k]) if k > 0 else 1.0
        q = p[r, k - 1] + f * (p[r, k] - p[r, k - 1]) if k > 0 else p[r, k]
        out.append((q[0], q[1]))
    return out


wps = plan["waypoints"]
if drop_last:
    wps = wps[:-drop_last]
axis_err = 0.0
feet = []
border = [(-1 + 2 * i / 8, 1) for i in range(8)] + [(1, 1 - 2 * i / 8) for i in range(8)]
border += [(1 - 2 * i / 8, -1) for i in range(8)] + [(-1, -1 + 2 * i / 8) for i in range(8)]
for w in wps:
    axis, right, up = frame(w)
    axis_err = max(axis_err, float(np.linalg.norm(axis - np.array(w["optical_axis"]))))
    o = np.array(w["air"])
    pts = hits(o, np.array([axis + x * tx * right + y * ty * up for x, y in border]))
    if len(pts) >= 3:
        feet.append(Polygon(pts).buffer(0))

area_pts = [tuple(map(float, l.split(",")[:2])) for l in open(area_path).read().split("\n")[1:] if l.strip()]
area = Polygon(area_pts)
zones = []
for f in json.load(open(zones_path))["features"]:
    p = f.get("properties") or {}
    if p.get("floor_m") is None and p.get("ceiling_m") is None:
        zones.append(transform(TO_UTM, shape(f["geometry"])))
free = area.difference(unary_union(zones)) if zones else area

# ≥ 2 views: the union of the pairwise intersections (STRtree neighbours).
if min_views > 2:
    sys.exit("check_zone_coverage.py measures up to 2 views")
parts = [f.intersection(free) for f in feet]
covered = {1: unary_union(parts)}
if min_views == 2:
    tree = STRtree(feet)
    pairs = []
    for i, f in enumerate(feet):
        for j in tree.query(f):
            if j > i:
                g = parts[i].intersection(feet[j])
                if not g.is_empty:
                    pairs.append(g)
    covered[2] = unary_union(pairs)
out = {
    "photos": len(wps),
    "footprints": len(feet),
    "axis_max_error": axis_err,
    "free_area_m2": free.area,
    "short_m2": {str(k): free.difference(c).area for k, c in covered.items()},
}
print(json.dumps(out))
