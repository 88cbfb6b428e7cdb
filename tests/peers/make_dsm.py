"""Write a DSM for the obstacle tests (issue 17): the DEM reprojected with
rasterio into EPSG:4326 at about 1 m, plus a square block of trees.

usage: make_dsm.py DEM OUT XMIN YMIN XMAX YMAX CX CY HALF HEIGHT
The window and the block are in the DEM's CRS (metres); the block is the
square of half-side HALF around (CX, CY), HEIGHT metres above the DEM.
Prints {"shape": [rows, cols], "res_deg": ..., "block_cells": n}."""
import json
import sys

import numpy as np
import rasterio
from pyproj import Transformer
from rasterio.transform import from_origin
from rasterio.warp import Resampling, reproject, transform_bounds

dem_path, out = sys.argv[1], sys.argv[2]
xmin, ymin, xmax, ymax, cx, cy, half, height = map(float, sys.argv[3:11])
RES = 1e-5  # degrees: about 0.92 m east, 1.1 m north at 34° N

with rasterio.open(dem_path) as src:
    west, south, east, north = transform_bounds(src.crs, "EPSG:4326", xmin, ymin, xmax, ymax)
    cols = int(np.ceil((east - west) / RES))
    rows = int(np.ceil((north - south) / RES))
    transform = from_origin(west, north, RES, RES)
    dsm = np.zeros((rows, cols), dtype=np.float32)
    reproject(
        source=rasterio.band(src, 1),
        destination=dsm,
        dst_transform=transform,
        dst_crs="EPSG:4326",
        resampling=Resampling.bilinear,
    )
    to_dem = Transformer.from_crs("EPSG:4326", src.crs, always_xy=True)

# Pixel centres to the DEM's CRS, to draw the block square there.
cc, rr = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
lon = west + cc * RES
lat = north - rr * RES
x, y = to_dem.transform(lon, lat)
block = (np.abs(x - cx) <= half) & (np.abs(y - cy) <= half)
dsm[block] += np.float32(height)

with rasterio.open(
    out, "w", driver="GTiff", width=cols, height=rows, count=1,
    dtype="float32", crs="EPSG:4326", transform=transform, compress="deflate",
) as dst:
    dst.write(dsm, 1)
print(json.dumps({"shape": [rows, cols], "res_deg": RES, "block_cells": int(block.sum())}))
