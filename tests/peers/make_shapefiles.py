"""Writes the survey-area shapefiles of tests/geo_shapefile.rs with pyshp, and
the same areas as a MultiPolygon GeoJSON (shapely's mapping + json) and a KML
of several <Polygon>s (xml.etree), into OUTDIR.

usage: make_shapefiles.py OUTDIR
Prints JSON: for each good file, its parts as pyshp reads them back
(__geo_interface__: [outer, [holes]] per part, in EPSG:32611 through pyproj
where the file is lon/lat) and shapely's area of the whole, m²."""
import json
import math
import os
import shutil
import struct
import sys
import xml.etree.ElementTree as ET

import shapefile  # pyshp
import shapely.geometry
from pyproj import CRS, Transformer

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
to_ll = Transformer.from_crs("EPSG:32611", "EPSG:4326", always_xy=True)
to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32611", always_xy=True)


def ring_area2(r):
    return sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(r, r[1:] + r[:1]))


def cw(r):
    """The ring clockwise and closed, as the shapefile spec has outer rings."""
    r = list(r)
    if r[0] == r[-1]:
        r = r[:-1]
    if ring_area2(r) > 0:
        r = r[::-1]
    return r + [r[0]]


def ccw(r):
    return cw(r)[::-1]


def circle(cx, cy, rad, n):
    return [(cx + rad * math.cos(2 * math.pi * k / n), cy + rad * math.sin(2 * math.pi * k / n)) for k in range(n)]


def rotated_box(x0, y0, x1, y1, deg):
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [(cx + (x - cx) * c - (y - cy) * s, cy + (x - cx) * s + (y - cy) * c)
            for x, y in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]]


# Inside the bundled DEM (x 381714–383514, y 3803418–3805218, EPSG:32611),
# its 150 m margin kept: the bundled area with a lake in it, a field to the
# east, and one to the north that is the second ring of the same record.
A = [(382518.66, 3804232.83), (382728.66, 3804217.83), (382743.66, 3804362.83), (382543.66, 3804382.83)]
LAKE = circle(382625.0, 3804305.0, 22.0, 12)
B = rotated_box(382860.0, 3804240.0, 383000.0, 3804370.0, 15.0)
C = [(382560.0, 3804470.0), (382700.0, 3804470.0), (382700.0, 3804560.0), (382560.0, 3804560.0)]

WKT_UTM_ESRI = CRS.from_epsg(32611).to_wkt("WKT1_ESRI")
WKT_UTM_GDAL = CRS.from_epsg(32611).to_wkt("WKT1_GDAL")
WKT_WGS84_ESRI = CRS.from_epsg(4326).to_wkt("WKT1_ESRI")
WKT_LAMBERT93 = CRS.from_epsg(2154).to_wkt("WKT1_GDAL")


def write(name, shape_type, records, prj=None):
    """records: a list of lists of rings (each a list of tuples)."""
    path = os.path.join(out, name)
    with shapefile.Writer(path, shapeType=shape_type) as w:
        w.field("name", "C")
        for i, rings in enumerate(records):
            if shape_type == shapefile.POLYGON:
                w.poly(rings)
            elif shape_type == shapefile.POLYGONZ:
                w.polyz(rings)
            elif shape_type == shapefile.POLYGONM:
                w.polym(rings)
            elif shape_type == shapefile.POINT:
                w.point(*rings)
            elif shape_type == shapefile.POLYLINE:
                w.line(rings)
            w.record(f"area {i}")
    if prj is not None:
        with open(path + ".prj", "w") as f:
            f.write(prj)
    return path + ".shp"


def read_back(shp, lonlat=False):
    """The parts as pyshp reads them, in EPSG:32611, and shapely's area."""
    parts, geoms = [], []
    for s in shapefile.Reader(shp).shapes():
        g = s.__geo_interface__
        polys = [g["coordinates"]] if g["type"] == "Polygon" else g["coordinates"]
        for rings in polys:
            rings = [[tuple(p[:2]) for p in r] for r in rings]
            if lonlat:
                rings = [[to_utm.transform(x, y) for x, y in r] for r in rings]
            parts.append([rings[0], rings[1:]])
            geoms.append(shapely.geometry.Polygon(rings[0], rings[1:]))
    area = shapely.geometry.MultiPolygon(geoms).area
    return {"parts": parts, "area": area}


expect = {}

# Two records in UTM 11N with an ESRI .prj: A with its lake, then B and C.
utm = write("utm", shapefile.POLYGON, [[cw(A), ccw(LAKE)], [cw(B), cw(C)]], WKT_UTM_ESRI)
expect["utm"] = read_back(utm)

# The same in WGS 84 lon/lat (an ESRI GEOGCS .prj).
ll = lambda r: [to_ll.transform(x, y) for x, y in r]
wgs = write("wgs84", shapefile.POLYGON, [[cw(ll(A)), ccw(ll(LAKE))], [cw(ll(B))]], WKT_WGS84_ESRI)
expect["wgs84"] = read_back(wgs, lonlat=True)

# PolygonZ and PolygonM (a GDAL .prj with its EPSG authority): z and m are dropped.
# z and m a function of the vertex, so that a closed ring stays closed in 3D.
z = lambda r, z0: [(x, y, z0 + 0.01 * (x - 382000.0)) for x, y in r]
pz = write("polygonz", shapefile.POLYGONZ, [[z(cw(A), 1000.0), z(ccw(LAKE), 990.0)], [z(cw(B), 1100.0)]], WKT_UTM_GDAL)
expect["polygonz"] = read_back(pz)
m = lambda r: [(x, y, 0.1 * (y - 3804000.0)) for x, y in r]
pm = write("polygonm", shapefile.POLYGONM, [[m(cw(C))]], WKT_UTM_GDAL)
expect["polygonm"] = read_back(pm)

# Not areas: points and lines.
write("points", shapefile.POINT, [A[0], A[1], A[2]], WKT_UTM_ESRI)
write("lines", shapefile.POLYLINE, [[A]], WKT_UTM_ESRI)

# The UTM file cut short (its header still says the whole length), and cut
# with the header mended, so that a record runs past the end.
data = open(utm, "rb").read()
for name, cut, mend in (("truncated", len(data) - 40, False), ("cutrecord", len(data) - 40, True)):
    b = bytearray(data[:cut])
    if mend:
        b[24:28] = struct.pack(">i", len(b) // 2)
    open(os.path.join(out, name + ".shp"), "wb").write(bytes(b))
    for ext in ("shx", "dbf", "prj"):
        shutil.copy(utm[:-3] + ext, os.path.join(out, name + "." + ext))

# No shapes at all.
write("empty", shapefile.POLYGON, [], WKT_UTM_ESRI)
# A second record of zero area (its vertices on a line), and one with a NaN.
x0, y0 = C[0]
write("zeroarea", shapefile.POLYGON, [[cw(A)], [[(x0, y0), (x0 + 10, y0), (x0 + 20, y0), (x0, y0)]]], WKT_UTM_ESRI)
write("nan", shapefile.POLYGON, [[cw(A)], [[(x0, y0), (x0, y0 + 50), (float("nan"), y0 + 50), (x0, y0)]]], WKT_UTM_ESRI)
# A CRS terracover does not transform (Lambert-93), and no .prj at all
# (UTM: taken in the DEM's CRS; lon/lat: refused).
write("lambert", shapefile.POLYGON, [[cw(A)]], WKT_LAMBERT93)
write("noprj", shapefile.POLYGON, [[cw(A), ccw(LAKE)], [cw(B), cw(C)]])
write("noprj_lonlat", shapefile.POLYGON, [[cw(ll(A))]])
# The .shp and .prj alone, without the .shx index and the .dbf table.
bare = os.path.join(out, "bare")
os.makedirs(bare, exist_ok=True)
for ext in ("shp", "prj"):
    shutil.copy(utm[:-3] + ext, os.path.join(bare, "utm." + ext))

# The same region as a MultiPolygon GeoJSON (RFC 7946 lon/lat) and a KML
# of three <Polygon>s in a MultiGeometry.
polys_ll = [shapely.geometry.Polygon(ll(A), [ll(LAKE)]), shapely.geometry.Polygon(ll(B)), shapely.geometry.Polygon(ll(C))]
mp = shapely.geometry.MultiPolygon(polys_ll)
with open(os.path.join(out, "multi.geojson"), "w") as f:
    json.dump({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "fields"}, "geometry": shapely.geometry.mapping(mp)}]}, f)
NS = "http://www.opengis.net/kml/2.2"
ET.register_namespace("", NS)
kml = ET.Element(f"{{{NS}}}kml")
pm_el = ET.SubElement(ET.SubElement(kml, f"{{{NS}}}Document"), f"{{{NS}}}Placemark")
ET.SubElement(pm_el, f"{{{NS}}}name").text = "fields"
mg = ET.SubElement(pm_el, f"{{{NS}}}MultiGeometry")
for p in polys_ll:
    pe = ET.SubElement(mg, f"{{{NS}}}Polygon")
    for tag, ring in [("outerBoundaryIs", p.exterior)] + [("innerBoundaryIs", r) for r in p.interiors]:
        lr = ET.SubElement(ET.SubElement(pe, f"{{{NS}}}{tag}"), f"{{{NS}}}LinearRing")
        ET.SubElement(lr, f"{{{NS}}}coordinates").text = " ".join(f"{x!r},{y!r},0" for x, y in ring.coords)
ET.ElementTree(kml).write(os.path.join(out, "multi.kml"), xml_declaration=True, encoding="UTF-8")
in_utm = lambda r: [to_utm.transform(x, y) for x, y in r.coords]
utm_polys = [shapely.geometry.Polygon(in_utm(p.exterior), [in_utm(r) for r in p.interiors]) for p in polys_ll]
for key in ("geojson", "kml"):
    expect[key] = {
        "parts": [[list(p.exterior.coords), [list(r.coords) for r in p.interiors]] for p in utm_polys],
        "area": shapely.geometry.MultiPolygon(utm_polys).area,
    }

print(json.dumps(expect))
