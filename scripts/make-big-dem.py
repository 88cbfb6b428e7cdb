#!/usr/bin/env python3
"""The synthetic LiDAR-size DEM of issue 14, and survey areas on it.

Writes OUT_DIR/big-dem.tif: a 10 000 x 10 000 Float32 GeoTIFF (10^8 cells, 1 m cells by
default), tiled 512 x 512, DEFLATE with predictor 3, in UTM zone 11N (EPSG:32611),
plus OUT_DIR/area-<km2>km2.csv: survey polygons (x,y in the DEM's CRS) of the given
areas, centred on the DEM. Deterministic: the same arguments give the same bytes.

The terrain is a sum of plane waves of 3 km down to 60 m (a few hundred metres of
relief, slopes up to about 25 deg), hilly like real terrain without being a single
sinusoid. The areas have a reentrant corner, so the planner's convex decomposition
is exercised (a pure square would be a single cell).

Run it with the peers venv (rasterio, numpy):
    .venv-peers/bin/python scripts/make-big-dem.py /tmp/bigdem
    .venv-peers/bin/python scripts/make-big-dem.py --cell 2 /tmp/bigdem2   # 20 km x 20 km
Never commit its output (147 MB).
"""

import argparse
import math
import os
import sys

import numpy as np
import rasterio
from rasterio.transform import from_origin
from rasterio.windows import Window

N = 10_000
TILE = 512
X0, Y0 = 380_000.0, 3_810_000.0  # upper-left corner, UTM 11N (near Big Tujunga)
# (wavelength m, amplitude m): slopes add to at most ~sum(2 pi A / L) ~ 0.45.
WAVES = [(3000, 120), (1700, 60), (900, 25), (450, 10), (200, 4), (90, 1.2), (60, 0.5)]
DEFAULT_AREAS = "0.25,0.5,1,2,4,8,10"


def terrain_rows(r0, r1, cell, phases):
    """Elevations of rows r0..r1 (north to south), float32. Each wave is
    sin(kx x + ky y + p) = sin(kx x) cos(ky y + p) + cos(kx x) sin(ky y + p), an outer
    product per wave, so a block costs O(rows x cols) with no trig per cell."""
    x = (np.arange(N) + 0.5) * cell
    y = -(np.arange(r0, r1) + 0.5) * cell
    z = np.full((r1 - r0, N), 800.0, dtype=np.float64)
    for (wl, amp), (theta, p) in zip(WAVES, phases):
        k = 2 * math.pi / wl
        kx, ky = k * math.cos(theta), k * math.sin(theta)
        z += amp * np.outer(np.cos(ky * y + p), np.sin(kx * x))
        z += amp * np.outer(np.sin(ky * y + p), np.cos(kx * x))
    # A gentle regional tilt, so the valley drains one way.
    z += 0.01 * (x[None, :] - y[:, None] * 0.5)
    return z.astype(np.float32)


def area_ring(km2, cx, cy):
    """A hexagon with one reentrant corner (an L-ish shape), scaled to km2."""
    unit = [(0, 0), (1, 0), (1, 0.6), (0.55, 0.45), (0.5, 1), (0, 1)]
    a = 0.0
    for (x0, y0), (x1, y1) in zip(unit, unit[1:] + unit[:1]):
        a += x0 * y1 - x1 * y0
    s = math.sqrt(km2 * 1e6 / abs(a / 2))
    return [(cx + (u - 0.5) * s, cy + (v - 0.5) * s) for u, v in unit]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir")
    ap.add_argument("--cell", type=float, default=1.0, help="cell size, metres (default 1)")
    ap.add_argument("--areas", default=DEFAULT_AREAS, help="areas in km², comma-separated")
    ap.add_argument("--no-dem", action="store_true", help="write only the area files")
    args = ap.parse_args()
    os.makedirs(args.out_dir, exist_ok=True)
    cell = args.cell
    side = N * cell
    cx, cy = X0 + side / 2, Y0 - side / 2

    for s in args.areas.split(","):
        km2 = float(s)
        ring = area_ring(km2, cx, cy)
        xs = [p[0] for p in ring]
        ys = [p[1] for p in ring]
        if max(xs) - min(xs) > side or max(ys) - min(ys) > side:
            sys.exit(f"area {km2} km² does not fit the {side / 1000:g} km DEM; use a larger --cell")
        path = os.path.join(args.out_dir, f"area-{s}km2.csv")
        with open(path, "w") as f:
            f.write("x,y\n")
            for x, y in ring:
                f.write(f"{x:.3f},{y:.3f}\n")
    if args.no_dem:
        return

    rng = np.random.default_rng(14)
    phases = [(rng.uniform(0, math.pi), rng.uniform(0, 2 * math.pi)) for _ in WAVES]
    path = os.path.join(args.out_dir, "big-dem.tif")
    tmp = path + ".part"
    profile = dict(
        driver="GTiff", width=N, height=N, count=1, dtype="float32", crs="EPSG:32611",
        transform=from_origin(X0, Y0, cell, cell), tiled=True, blockxsize=TILE,
        blockysize=TILE, compress="deflate", predictor=3, nodata=-9999.0,
    )
    with rasterio.open(tmp, "w", **profile) as dst:
        for r0 in range(0, N, TILE):
            r1 = min(N, r0 + TILE)
            dst.write(terrain_rows(r0, r1, cell, phases), 1, window=Window(0, r0, N, r1 - r0))
    os.replace(tmp, path)
    print(f"{path}: {N}x{N} cells of {cell:g} m, {os.path.getsize(path) / 1e6:.0f} MB")


if __name__ == "__main__":
    main()
