"""Check KML (xml.etree), GeoJSON (json + shapely) and lat/lon (pyproj).

usage: check_geo.py PLAN.json KML GEOJSON WAYPOINTS...
Prints JSON: counts and the worst lat/lon error in metres between the photo
waypoints of the .waypoints files and pyproj's transform of the plan's air points."""
import json
import math
import sys
import xml.etree.ElementTree as ET

import shapely.geometry
from pyproj import Geod, Transformer

plan = json.load(open(sys.argv[1]))
kml = ET.parse(sys.argv[2]).getroot()
ns = {"k": "http://www.opengis.net/kml/2.2"}
placemarks = kml.findall(".//k:Placemark", ns)
line = kml.find(".//k:LineString/k:coordinates", ns).text.split()
kml_alt_mode = kml.find(".//k:LineString/k:altitudeMode", ns).text
poly = kml.find(".//k:Polygon//k:coordinates", ns).text.split()
desc = kml.find("k:Document/k:description", ns).text

gj = json.load(open(sys.argv[3]))
kinds = {}
for f in gj["features"]:
    g = shapely.geometry.shape(f["geometry"])
    assert g.is_valid, f["properties"]
    kinds[f["properties"]["kind"]] = kinds.get(f["properties"]["kind"], 0) + 1
air_props = [f["properties"] for f in gj["features"] if f["properties"]["kind"] == "air_point"]

t = Transformer.from_crs(plan["crs"], "EPSG:4326", always_xy=True)
geod = Geod(ellps="WGS84")
photos = []
for path in sys.argv[4:]:
    rows = [l.rstrip("\n").split("\t") for l in open(path)][1:]
    for a, b in zip(rows, rows[1:]):
        if a[3] == "16" and b[3] in ("203", "2000"):
            photos.append((float(a[8]), float(a[9]), float(a[10])))
worst = 0.0
worst_alt = 0.0
for (lat, lon, alt), w in zip(photos, plan["waypoints"]):
    lo, la = t.transform(w["air"][0], w["air"][1])
    _, _, d = geod.inv(lon, lat, lo, la)
    worst = max(worst, d)
    worst_alt = max(worst_alt, abs(alt - w["alt_amsl_m"]))
# Also the plan's own lat/lon against pyproj.
worst_plan = 0.0
for w in plan["waypoints"]:
    lo, la = t.transform(w["air"][0], w["air"][1])
    worst_plan = max(worst_plan, geod.inv(w["lon"], w["lat"], lo, la)[2])
print(json.dumps({
    "placemarks": len(placemarks), "path_points": len(line), "kml_alt_mode": kml_alt_mode,
    "polygon_points": len(poly), "kml_description": desc, "geojson_kinds": kinds,
    "geojson_frame": gj["properties"]["altitude_frame"], "air_props_keys": sorted(air_props[0].keys()),
    "photos": len(photos), "worst_m": worst, "worst_alt_m": worst_alt, "worst_plan_m": worst_plan,
}))
