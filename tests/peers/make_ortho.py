"""Writes an 8-bit RGB GeoTIFF "orthophoto" in EPSG:4326 over a UTM box, with
colours that are smooth functions of the UTM coordinates, so a test can
check where the draped image lands after reprojection.

Usage: make_ortho.py OUT.tif EPSG XMIN YMIN XMAX YMAX PIXEL_DEG
Colour at UTM (x, y): R = 128 + 100 sin(2 pi x / 20), G = 128 + 100 sin(2 pi y / 20),
B = 128 + 100 sin(2 pi (x + y) / 50).
"""

import json
import sys

import numpy as np
import pyproj
import rasterio
from rasterio.transform import from_origin


def colour(x, y):
    return (
        128 + 100 * np.sin(2 * np.pi * x / 20),
        128 + 100 * np.sin(2 * np.pi * y / 20),
        128 + 100 * np.sin(2 * np.pi * (x + y) / 50),
    )


def main():
    out, epsg = sys.argv[1], int(sys.argv[2])
    xmin, ymin, xmax, ymax, pix = map(float, sys.argv[3:8])
    to_ll = pyproj.Transformer.from_crs(epsg, 4326, always_xy=True)
    lons, lats = to_ll.transform([xmin, xmax, xmin, xmax], [ymin, ymin, ymax, ymax])
    lon0, lon1, lat0, lat1 = min(lons), max(lons), min(lats), max(lats)
    cols, rows = int((lon1 - lon0) / pix) + 1, int((lat1 - lat0) / pix) + 1
    lon = lon0 + (np.arange(cols) + 0.5) * pix
    lat = lat1 - (np.arange(rows) + 0.5) * pix
    glon, glat = np.meshgrid(lon, lat)
    to_utm = pyproj.Transformer.from_crs(4326, epsg, always_xy=True)
    x, y = to_utm.transform(glon, glat)
    bands = [np.clip(np.round(c), 0, 255).astype(np.uint8) for c in colour(x, y)]
    with rasterio.open(
        out,
        "w",
        driver="GTiff",
        width=cols,
        height=rows,
        count=3,
        dtype="uint8",
        crs="EPSG:4326",
        transform=from_origin(lon0, lat1, pix, pix),
        photometric="RGB",
        interleave="pixel",
    ) as ds:
        for k, b in enumerate(bands):
            ds.write(b, k + 1)
    print(json.dumps({"cols": cols, "rows": rows}))


if __name__ == "__main__":
    main()
