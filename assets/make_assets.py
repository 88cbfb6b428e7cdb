"""Makes the bundled DEM crop and survey area from ../shared/data (run once; outputs are committed).

    .venv-peers/bin/python assets/make_assets.py
"""
import json, pathlib
import rasterio
from rasterio.windows import Window
from pyproj import Transformer

here = pathlib.Path(__file__).resolve().parent
src_path = here.parent.parent / "shared/data/dem/srtm_bigtujunga30m_utm11.tif"
# 60x60 cells (1.8 km) of steep natural slopes (mean slope about 22 degrees).
win = Window(col_off=180, row_off=90, width=60, height=60)
with rasterio.open(src_path) as src:
    data = src.read(1, window=win)
    prof = src.profile.copy()
    prof.update(width=60, height=60, transform=src.window_transform(win), tiled=False,
                compress="deflate", predictor=2)
    prof.pop("blockxsize", None); prof.pop("blockysize", None)
    with rasterio.open(here / "bigtujunga_crop.tif", "w", **prof) as dst:
        dst.write(data, 1)
    t = src.window_transform(win)
cx, cy = t * (30.5, 30.5)  # near the crop's centre
rel = [(-110, -70), (100, -85), (115, 60), (-85, 80)]
utm = [(round(cx + dx, 2), round(cy + dy, 2)) for dx, dy in rel]
to_ll = Transformer.from_crs("EPSG:32611", "EPSG:4326", always_xy=True)
ring = [list(to_ll.transform(x, y)) for x, y in utm]
ring.append(ring[0])
gj = {"type": "FeatureCollection", "features": [{"type": "Feature",
      "properties": {"name": "Big Tujunga slope", "crs_of_source": "EPSG:32611"},
      "geometry": {"type": "Polygon", "coordinates": [[[round(a, 9), round(b, 9)] for a, b in ring]]}}]}
(here / "area.geojson").write_text(json.dumps(gj, indent=1) + "\n")
(here / "area_utm.csv").write_text("x,y\n" + "".join(f"{x},{y}\n" for x, y in utm))
print("centre", cx, cy, "elev", data.min(), data.max())
