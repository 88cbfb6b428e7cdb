"""Reconstruct terracover's synthetic photos with COLMAP (pycolmap) and compare
the result with the plan: an independent structure-from-motion check.

Usage: reconstruct_photos.py PHOTOS_DIR FOOTPRINTS_JSON WORK_DIR [MAX_FEATURES]

PHOTOS_DIR is `terracover photos` output (photo_NNNN.png, cameras.txt,
images.txt). FOOTPRINTS_JSON is {"name": [[x, y], ...4 corners]} per image:
only pairs whose footprints overlap are matched. The planned intrinsics from
cameras.txt are given to COLMAP and held fixed in bundle adjustment; the poses
in images.txt are NOT given to it (they are only compared with afterwards).

Prints one JSON line: images, registered, models, the similarity (Umeyama)
alignment of the reconstructed centres onto the planned ones, the centres'
RMS error after it, the reprojection error, and the aligned 3D points (x, y,
z in the plan's CRS) for the caller to compare with the terrain.
"""

import json
import os
import sys
import time

import numpy as np
import pycolmap
from shapely.geometry import Polygon


def read_cameras(path):
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        f = line.split()
        assert f[1] == "PINHOLE", f
        return int(f[2]), int(f[3]), [float(v) for v in f[4:8]]
    raise SystemExit(f"{path}: no camera")


def quat_to_rot(w, x, y, z):
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def read_planned_centres(path):
    """name -> camera centre C = -R^T t, from COLMAP's images.txt."""
    centres = {}
    lines = [l for l in open(path) if not l.startswith("#")]
    for first in lines[0::2]:
        f = first.split()
        if len(f) < 10:
            continue
        q = [float(v) for v in f[1:5]]
        t = np.array([float(v) for v in f[5:8]])
        r = quat_to_rot(*q)
        centres[f[9]] = -r.T @ t
    return centres


def umeyama(src, dst):
    """Scale s, rotation R, translation t minimising |dst - (s R src + t)|^2
    (Umeyama 1991, "Least-squares estimation of transformation parameters
    between two point patterns", IEEE PAMI 13(4), eq. 40-42)."""
    n = src.shape[0]
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    var_s = (xs * xs).sum() / n
    cov = xd.T @ xs / n
    u, d, vt = np.linalg.svd(cov)
    s_mat = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s_mat[2, 2] = -1
    rot = u @ s_mat @ vt
    scale = np.trace(np.diag(d) @ s_mat) / var_s
    trans = mu_d - scale * rot @ mu_s
    return scale, rot, trans


def main():
    photos, footprints_path, work = sys.argv[1], sys.argv[2], sys.argv[3]
    max_features = int(sys.argv[4]) if len(sys.argv) > 4 else 2048
    os.makedirs(work, exist_ok=True)
    w, h, params = read_cameras(os.path.join(photos, "cameras.txt"))
    planned = read_planned_centres(os.path.join(photos, "images.txt"))
    names = sorted(planned)
    footprints = json.load(open(footprints_path))
    timing = {}

    db = os.path.join(work, "database.db")
    if os.path.exists(db):
        os.remove(db)
    t = time.time()
    ro = pycolmap.ImageReaderOptions()
    ro.camera_model = "PINHOLE"
    ro.camera_params = ",".join(repr(p) for p in params)
    eo = pycolmap.FeatureExtractionOptions()
    eo.sift.max_num_features = max_features
    eo.num_threads = 2
    pycolmap.extract_features(
        db,
        photos,
        image_names=names,
        camera_mode=pycolmap.CameraMode.SINGLE,
        reader_options=ro,
        extraction_options=eo,
        device=pycolmap.Device.cpu,
    )
    timing["extract_s"] = time.time() - t

    # Pairs whose footprints overlap (positive area of intersection).
    polys = {n: Polygon(footprints[n]) for n in names}
    pairs = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            if polys[a].intersection(polys[b]).area > 1e-6:
                pairs.append((a, b))
    pair_file = os.path.join(work, "pairs.txt")
    with open(pair_file, "w") as f:
        for a, b in pairs:
            f.write(f"{a} {b}\n")
    t = time.time()
    po = pycolmap.ImportedPairingOptions()
    po.match_list_path = pair_file
    mo = pycolmap.FeatureMatchingOptions()
    mo.num_threads = 2
    pycolmap.match_image_pairs(db, pairing_options=po, matching_options=mo, device=pycolmap.Device.cpu)
    timing["match_s"] = time.time() - t

    t = time.time()
    mp = pycolmap.IncrementalPipelineOptions()
    mp.ba_refine_focal_length = False
    mp.ba_refine_principal_point = False
    mp.ba_refine_extra_params = False
    mp.num_threads = 2
    out = os.path.join(work, "sparse")
    os.makedirs(out, exist_ok=True)
    models = pycolmap.incremental_mapping(db, photos, out, options=mp)
    timing["map_s"] = time.time() - t

    result = {
        "images": len(names),
        "pairs": len(pairs),
        "models": len(models),
        "registered": 0,
        "timing": timing,
    }
    if models:
        rec = max(models.values(), key=lambda r: r.num_reg_images())
        reg = [im for im in rec.images.values() if im.has_pose]
        result["registered"] = len(reg)
        result["registered_in_models"] = [m.num_reg_images() for m in models.values()]
        cam = rec.cameras[reg[0].camera_id]
        result["camera_params_after"] = list(cam.params)
        src = np.array([im.projection_center() for im in reg])
        dst = np.array([planned[im.name] for im in reg])
        # Centred on the planned mean: UTM coordinates need no more precision than this keeps.
        origin = dst.mean(0)
        scale, rot, trans = umeyama(src, dst - origin)
        aligned = (scale * (rot @ src.T)).T + trans
        err = np.linalg.norm(aligned - (dst - origin), axis=1)
        result["scale"] = scale
        result["centre_rms_m"] = float(np.sqrt((err ** 2).mean()))
        result["centre_max_m"] = float(err.max())
        result["mean_reprojection_px"] = rec.compute_mean_reprojection_error()
        pts = np.array([p.xyz for p in rec.points3D.values()])
        if len(pts):
            pts = (scale * (rot @ pts.T)).T + trans + origin
        result["points"] = [[float(v) for v in p] for p in pts]
    print(json.dumps(result))


if __name__ == "__main__":
    main()
