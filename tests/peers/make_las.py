#!/usr/bin/env python3
"""Writes the LAS/LAZ point clouds of tests/dem_las.rs with laspy (the peer),
into the directory given as the only argument, and prints one JSON line that
describes them (the analytic surface, the files, the counts).

Ground (class 2) samples a tilted plane plus a Gaussian bump,

    z(x, y) = Z0 + GX (x - X0) + GY (y - Y0) + BUMP exp(-((x-BX)^2 + (y-BY)^2) / (2 SIGMA^2)),

at random places; vegetation (class 5), unclassified (class 1) and withheld
ground points stand VEG m above it, so keeping any of them shows in the
heights. Files:

- sparse.las   LAS 1.2, point format 1, GeoKeys EPSG:32611, 4 000 ground points
- sparse.laz   the same points, LAZ
- dense.las    LAS 1.4, point format 6, WKT EPSG:32611, 60 000 ground points
- dense.laz    the same points, LAZ
- feet.las     LAS 1.4, format 6, compound WKT with NAVD88 heights in US survey
               feet (z written in feet), the sparse ground points
- noground.las LAS 1.2, the sparse cloud with every ground point made class 1
- truncated.las / truncated.laz   the sparse files cut at 60 % of their bytes

With `--seeds DIR` it writes instead the fuzz seeds committed in
tests/fixtures/las/ (a few KB each): tiny.las (LAS 1.2, format 1, GeoKeys) and
tiny.laz (LAS 1.4, format 6, WKT), 40 points each.
"""
import json
import os
import sys

import laspy
import numpy as np
from pyproj import CRS

X0, Y0 = 383_000.0, 3_792_000.0  # WGS 84 / UTM 11N, near Big Tujunga
SIZE = 400.0
Z0, GX, GY = 700.0, 0.12, -0.08
BX, BY, BUMP, SIGMA = X0 + 220.0, Y0 + 180.0, 18.0, 45.0
VEG = 20.0
US_FT = 1200.0 / 3937.0


def ground(x, y):
    r2 = (x - BX) ** 2 + (y - BY) ** 2
    return Z0 + GX * (x - X0) + GY * (y - Y0) + BUMP * np.exp(-r2 / (2 * SIGMA**2))


def cloud(rng, n_ground, n_veg):
    xg = rng.uniform(X0, X0 + SIZE, n_ground)
    yg = rng.uniform(Y0, Y0 + SIZE, n_ground)
    xv = rng.uniform(X0, X0 + SIZE, n_veg)
    yv = rng.uniform(Y0, Y0 + SIZE, n_veg)
    x = np.concatenate([xg, xv])
    y = np.concatenate([yg, yv])
    z = np.concatenate([ground(xg, yg), ground(xv, yv) + VEG])
    cls = np.concatenate([np.full(n_ground, 2), np.where(np.arange(n_veg) % 3 == 0, 1, 5)])
    # Every tenth "vegetation" point is a withheld ground point instead.
    withheld = np.concatenate([np.zeros(n_ground, bool), np.arange(n_veg) % 10 == 0])
    cls = np.where(withheld, 2, cls)
    return x, y, z, cls.astype(np.uint8), withheld


def write(path, version, fmt, x, y, z, cls, withheld, crs=None, wkt=None):
    h = laspy.LasHeader(version=version, point_format=fmt)
    h.scales = np.array([0.01, 0.01, 0.01])
    h.offsets = np.array([X0, Y0, 0.0])
    if crs is not None:
        h.add_crs(crs)
    if wkt is not None:
        h.vlrs.append(laspy.vlrs.known.WktCoordinateSystemVlr(wkt))
        h.global_encoding.wkt = True
    las = laspy.LasData(h)
    las.x, las.y, las.z = x, y, z
    las.classification = cls
    las.withheld = withheld
    las.write(path)


def seeds(out):
    rng = np.random.default_rng(7)
    x, y, z, c, w = cloud(rng, 30, 10)
    utm = CRS.from_epsg(32611)
    write(os.path.join(out, "tiny.las"), "1.2", 1, x, y, z, c, w, crs=utm)
    write(os.path.join(out, "tiny.laz"), "1.4", 6, x, y, z, c, w, wkt=utm.to_wkt("WKT1_GDAL"))


def main():
    if sys.argv[1] == "--seeds":
        seeds(sys.argv[2])
        return
    out = sys.argv[1]
    rng = np.random.default_rng(14)
    utm = CRS.from_epsg(32611)
    files = {}

    sx, sy, sz, sc, sw = cloud(rng, 4_000, 1_500)
    for ext in ("las", "laz"):
        p = os.path.join(out, f"sparse.{ext}")
        write(p, "1.2", 1, sx, sy, sz, sc, sw, crs=utm)
        files[f"sparse.{ext}"] = p
    dx, dy, dz, dc, dw = cloud(rng, 60_000, 20_000)
    for ext in ("las", "laz"):
        p = os.path.join(out, f"dense.{ext}")
        write(p, "1.4", 6, dx, dy, dz, dc, dw, wkt=utm.to_wkt("WKT1_GDAL"))
        files[f"dense.{ext}"] = p

    compound = CRS.from_user_input("EPSG:32611+6360")  # UTM 11N + NAVD88 height (ftUS)
    p = os.path.join(out, "feet.las")
    write(p, "1.4", 6, sx, sy, sz / US_FT, sc, sw, wkt=compound.to_wkt("WKT1_GDAL"))
    files["feet.las"] = p

    p = os.path.join(out, "noground.las")
    write(p, "1.2", 1, sx, sy, sz, np.where(sc == 2, 1, sc).astype(np.uint8), np.zeros_like(sw), crs=utm)
    files["noground.las"] = p

    for ext in ("las", "laz"):
        src = files[f"sparse.{ext}"]
        data = open(src, "rb").read()
        p = os.path.join(out, f"truncated.{ext}")
        with open(p, "wb") as f:
            f.write(data[: int(len(data) * 0.6)])
        files[f"truncated.{ext}"] = p

    # Reading back with laspy: what it sees as ground (class 2, not withheld).
    back = laspy.read(files["dense.laz"])
    kept = int(np.sum((back.classification == 2) & ~np.asarray(back.withheld, bool)))
    print(
        json.dumps(
            {
                "laspy": laspy.__version__,
                "surface": {
                    "x0": X0, "y0": Y0, "size": SIZE, "z0": Z0, "gx": GX, "gy": GY,
                    "bx": BX, "by": BY, "bump": BUMP, "sigma": SIGMA, "veg": VEG,
                },
                "files": files,
                "sparse": {"points": int(len(sx)), "ground": int(np.sum((sc == 2) & ~sw))},
                "dense": {"points": int(len(dx)), "ground": kept},
                "feet_wkt": compound.to_wkt("WKT1_GDAL"),
            }
        )
    )


if __name__ == "__main__":
    main()
