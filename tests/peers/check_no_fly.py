"""Independent check of exported missions against no-fly zones (shapely).

Usage: check_no_fly.py ZONES.geojson AREA.csv HOME_ELEV FILE...  (FILE: .waypoints or .plan)

Each file is parsed by its consumer's reader (pymavlink's MAVWPLoader for
QGC WPL; json for QGC .plan), its flown path rebuilt as the vehicle flies it
(home on the ground, TAKEOFF straight up, each NAV_WAYPOINT/LAND in turn,
RTL straight back to home at the altitude reached, then down), projected to
UTM 11N with pyproj, and every straight segment intersected with every zone
by shapely: a full-column zone is entered when the plan-view segment meets
its interior; a banded zone when the part inside it has altitudes in the
band. Prints one JSON line: segments, violations, the smallest plan-view
distance to a full-column zone, the zones' area inside the survey area, and
the .plan files' geoFence polygons.
"""
import json
import warnings
import sys

import pyproj
from pymavlink import mavwp
from shapely.geometry import LineString, Point, Polygon, shape
from shapely.ops import transform

# shapely 2 deprecates ops.transform; it is still the plainest way to reproject.
warnings.simplefilter("ignore", DeprecationWarning)

TO_UTM = pyproj.Transformer.from_crs(4326, 32611, always_xy=True).transform

zones_path, area_path, home_elev = sys.argv[1], sys.argv[2], float(sys.argv[3])
files = sys.argv[4:]
zones = []
for f in json.load(open(zones_path))["features"]:
    p = f.get("properties") or {}
    zones.append((p.get("name"), transform(TO_UTM, shape(f["geometry"])), p.get("floor_m"), p.get("ceiling_m")))
area_pts = [tuple(map(float, l.split(",")[:2])) for l in open(area_path).read().split("\n")[1:] if l.strip()]
area = Polygon(area_pts)


def items_of(path):
    """(command, frame, lat, lon, z) of each item, home first."""
    if path.endswith(".plan"):
        d = json.load(open(path))
        h = d["mission"]["plannedHomePosition"]
        out = [(16, 0, h[0], h[1], h[2])]
        for it in d["mission"]["items"]:
            p = it["params"]
            out.append((it["command"], it["frame"], p[4], p[5], p[6]))
        return out, d
    w = mavwp.MAVWPLoader()
    w.load(path)
    return [(m.command, m.frame, m.x, m.y, m.z) for m in (w.wp(i) for i in range(w.count()))], None


def path_of(items):
    home = items[0]
    hx, hy = TO_UTM(home[3], home[2])
    amsl = lambda fr, z: z + (home_elev if fr == 3 else 0.0)
    pts = [(hx, hy, home_elev)]
    at = pts[0]
    for cmd, fr, lat, lon, z in items[1:]:
        if cmd == 22:  # TAKEOFF: straight up at home
            at = (hx, hy, amsl(fr, z))
        elif cmd in (16, 21):
            x, y = TO_UTM(lon, lat)
            at = (x, y, amsl(fr, z))
        elif cmd == 20:  # RTL
            pts.append((hx, hy, at[2]))
            at = (hx, hy, home_elev)
        else:
            continue
        pts.append(at)
    return pts


def enters(a, b, poly, floor, ceil):
    if (a[0], a[1]) == (b[0], b[1]):
        inside = poly.contains(Point(a[0], a[1]))
        if not inside:
            return False
        lo, hi = min(a[2], b[2]), max(a[2], b[2])
        return floor is None or (hi >= floor and lo <= ceil)
    seg = LineString([(a[0], a[1]), (b[0], b[1])])
    inter = seg.intersection(poly)
    if inter.is_empty or inter.length == 0.0:
        return False
    if floor is None:
        return True
    L = seg.length
    geoms = getattr(inter, "geoms", [inter])
    for g in geoms:
        for (x, y) in g.coords:
            t = seg.project(Point(x, y)) / L
            z = a[2] + t * (b[2] - a[2])
            if floor <= z <= ceil:
                return True
    return False


segments = 0
photos_in = {n: 0 for n, _, _, _ in zones}
violations = []
min_dist = float("inf")
fences = []
for f in files:
    items, doc = items_of(f)
    pts = path_of(items)
    for k, it in enumerate(items[1:], 1):
        # A photo: NAV_WAYPOINT followed by a trigger (DIGICAM 203 or capture 2000).
        if it[0] == 16 and k + 1 < len(items) and items[k + 1][0] in (203, 2000):
            x, y = TO_UTM(it[3], it[2])
            for n, p, _, _ in zones:
                photos_in[n] += int(p.contains(Point(x, y)))
    for a, b in zip(pts, pts[1:]):
        segments += 1
        for name, poly, floor, ceil in zones:
            if enters(a, b, poly, floor, ceil):
                violations.append([f, name, a, b])
            if floor is None:
                if (a[0], a[1]) == (b[0], b[1]):
                    d = poly.distance(Point(a[0], a[1]))
                else:
                    d = poly.distance(LineString([(a[0], a[1]), (b[0], b[1])]))
                min_dist = min(min_dist, d)
    if doc is not None:
        fences.append(doc["geoFence"])
print(json.dumps({
    "segments": segments,
    "violations": violations[:20],
    "violation_count": len(violations),
    "min_distance_m": min_dist,
    "photos_in_zone": photos_in,
    "zone_area_in_area_m2": {n: p.intersection(area).area for n, p, _, _ in zones},
    "zone_rings_latlon": {n: [[la, lo] for lo, la in transform(pyproj.Transformer.from_crs(32611, 4326, always_xy=True).transform, p).exterior.coords] for n, p, _, _ in zones},
    "fences": fences,
}))
