//! The side overlap of two neighbouring lines as the analysis measures it,
//! at the samples where the swath model is not to be trusted.
//!
//! The swath model ([`super::swath`]) takes each footprint's cross-section
//! at its middle row and a trapezoid between its edges' depths. Over a sharp
//! crest crossed obliquely that misses what the image corners see: a photo
//! on the flank whose corner looks over the crest sees a long tongue of
//! ground on the far side that the neighbouring line does not, and its
//! shared fraction falls below v (issue 10; docs/method.md). So, once a line
//! is solved on the model, the samples where an edge's depth differs from d
//! by more than [`SHARP_DEPTH`] and the model's share is near v are looked
//! at again: the image's side columns are cast at their front and back
//! rows (first hit, as the analysis casts; the middle row's depth is the
//! swath edge's), and where a column bends
//! ([`Pinhole::bends`], more than [`BEND`]) the shared fraction is measured
//! as the analysis does ([`crate::analysis::coverage`]): on a plan-view
//! grid, the cells a pinhole at the sample sees (inside the image, facing
//! it, not occluded), and of those the share that some camera of the other
//! line sees. The other line's cameras are taken at every layout sample
//! (denser than its photos, so its strip is slightly wider than the photos'
//! union); [`SHARE_MARGIN`] is kept against that and the grid's rounding.
//! The thresholds are measured: on the crests the random runs found, every
//! sample under v had a bend over 0.5; on 1 km² of the Big Tujunga tile at
//! d = 50 m no bend reached 0.3, so there the check costs only the casts.

use glam::DVec3;

use super::direction::ScanDirection;
use crate::surface::Surface;

/// Relative difference of an edge's depth from d beyond which a sample is
/// checked with the pinhole: gentle terrain stays on the model alone.
pub const SHARP_DEPTH: f64 = 0.05;
/// Share above v the pinhole check asks for (the analysis' tolerance is 0.01).
pub const SHARE_MARGIN: f64 = 0.005;
/// The side columns' bend beyond which the grid is measured ([`Pinhole::bends`]).
pub const BEND: f64 = 0.3;
/// Grid cells across the nominal footprint width.
const CELLS_ACROSS: f64 = 30.0;

/// One camera: centre, optical axis, image right and up.
#[derive(Debug, Clone, Copy)]
pub struct Cam {
    o: DVec3,
    a: DVec3,
    r: DVec3,
    u: DVec3,
}

/// The pinhole of the plan and the steps of its casts.
#[derive(Debug, Clone, Copy)]
pub struct Pinhole {
    pub d: f64,
    pub tan: [f64; 2],
    /// Nominal footprint width (sets the grid cell).
    pub w: f64,
    /// Ray-marching step (the analysis': half a DEM cell).
    pub march: f64,
    /// A planar box and the surface's slope bound over it
    /// ([`Surface::slope_bound`]): occlusion rays with both ends inside pass
    /// over the samples the bound proves above the surface, as the analysis'
    /// march does (same samples, same answer). None: every sample is evaluated.
    pub slope: Option<([f64; 4], [f64; 2])>,
}

impl Pinhole {
    /// The camera of the line at offset `o`, along `t`: at C + d·n, looking
    /// along −n, right perpendicular to the course (the swath's frame).
    pub fn cam(&self, surface: &Surface, dir: &ScanDirection, t: f64, o: f64) -> Option<Cam> {
        let p = dir.point(t, o);
        let sp = surface.at_xy(p[0], p[1])?;
        let n = sp.normal();
        let (a, r) = super::swath::nadir_frame(n, dir.t);
        let u = r.cross(a);
        Some(Cam {
            o: sp.p + self.d * n,
            a,
            r,
            u,
        })
    }

    /// Whether `cam` sees the surface point `p` of normal `nrm`.
    fn sees(&self, surface: &Surface, cam: &Cam, p: DVec3, nrm: DVec3) -> bool {
        let ray = p - cam.o;
        let depth = ray.dot(cam.a);
        if depth <= 0.0
            || ray.dot(cam.r).abs() > self.tan[0] * depth
            || ray.dot(cam.u).abs() > self.tan[1] * depth
        {
            return false;
        }
        let range = ray.length();
        if -ray.dot(nrm) <= 0.0 {
            return false;
        }
        // Occlusion, marched as the analysis does (its last metre skipped);
        // the slope bound holds only for rays inside its box.
        let inside =
            |b: &[f64; 4], x: f64, y: f64| x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3];
        let slope = match self.slope {
            Some((b, sl)) if inside(&b, cam.o.x, cam.o.y) && inside(&b, p.x, p.y) => sl,
            _ => [f64::INFINITY; 2],
        };
        !occluded(surface, cam.o, ray, range, self.march, slope)
    }

    /// Whether the image's side columns bend along: at either side (x = ±1)
    /// the front and back rows' first hits lie deeper or shallower than
    /// the middle row's by more than [`BEND`] of it in their mean (a second
    /// difference, 0 on a plane and small on smooth ground, large where a
    /// corner looks over a crest). Only then is the grid measured.
    ///
    /// `mid` holds the middle row's depths at x = −1 and x = 1, the swath's
    /// edges ([`super::swath::Edges`]), so only the front and back rows are
    /// cast here.
    pub fn bends(&self, surface: &Surface, cam: &Cam, mid: [f64; 2]) -> bool {
        [(-1.0, mid[0]), (1.0, mid[1])].into_iter().any(|(x, mid)| {
            let depth = |y: f64| {
                let h = self.cast(surface, cam, x, y);
                (h - cam.o).dot(cam.a)
            };
            (depth(1.0) + depth(-1.0) - 2.0 * mid).abs() > 2.0 * BEND * mid
        })
    }

    /// Whether the image's right (x = 1) edge lies at the higher offset of
    /// `dir` (which of a swath's edges is which column).
    pub fn right_is_high(&self, dir: &ScanDirection, cam: &Cam) -> bool {
        cam.r.x * dir.m[0] + cam.r.y * dir.m[1] > 0.0
    }

    /// Where the ray from `cam` through image point (x, y) (in ±1) first
    /// meets the surface.
    fn cast(&self, surface: &Surface, cam: &Cam, x: f64, y: f64) -> DVec3 {
        let dir = cam.a + x * self.tan[0] * cam.r + y * self.tan[1] * cam.u;
        // 0.5 % of d: the bend test compares depths to a tenth of its
        // threshold, the bounding box is grown more.
        let step = self.march.min(0.25 * self.d);
        surface.first_hit_bounded(cam.o, dir, step, 20.0 * self.d, 5e-3 * self.d, self.slope)
    }

    /// The fraction of the cells `cam` sees that one of `others` sees too
    /// (None: it sees none).
    pub fn shared(
        &self,
        surface: &Surface,
        dir: &ScanDirection,
        cam: &Cam,
        others: &[Cam],
    ) -> Option<f64> {
        // The footprint's extent in the line's frame: the image's corners
        // and edge midpoints cast, grown as the analysis grows its box.
        let mut bb = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for (x, y) in super::camera::RIM.into_iter().chain([(0.0, 0.0)]) {
            let h = self.cast(surface, cam, x, y);
            let h = h.truncate().to_array();
            let (t, o) = (dir.along(h), dir.offset(h));
            bb = [bb[0].min(t), bb[1].min(o), bb[2].max(t), bb[3].max(o)];
        }
        let cell = self.w / CELLS_ACROSS;
        let gt = 0.15 * (bb[2] - bb[0]) + cell;
        let go = 0.15 * (bb[3] - bb[1]) + cell;
        let (t0, o0) = (bb[0] - gt, bb[1] - go);
        let nt = ((bb[2] + gt - t0) / cell).ceil() as usize;
        let no = ((bb[3] + go - o0) / cell).ceil() as usize;
        let (mut mine, mut both) = (0usize, 0usize);
        for i in 0..nt {
            for j in 0..no {
                let q = dir.point(t0 + (i as f64 + 0.5) * cell, o0 + (j as f64 + 0.5) * cell);
                let Some(sp) = surface.at_xy(q[0], q[1]) else {
                    continue;
                };
                let nrm = sp.normal();
                if !self.sees(surface, cam, sp.p, nrm) {
                    continue;
                }
                mine += 1;
                if others.iter().any(|c| self.sees(surface, c, sp.p, nrm)) {
                    both += 1;
                }
            }
        }
        (mine > 0).then(|| both as f64 / mine as f64)
    }
}

/// Whether the ray from `o` to `o + ray` dips below the surface before its
/// last metre (which is skipped: the target itself lies on the surface).
/// The side check's pinhole and the analysis' coverage march alike.
///
/// Samples every `step` metres; `slope` bounds |∂z/∂x|, |∂z/∂y| along the whole
/// ray ([`Surface::slope_bound`]), so where the ray is g metres above the
/// surface, the gap cannot close for g / L metres (L: the gap's largest rate
/// of change along the ray) and the samples there are passed over, not
/// evaluated. The samples are the same `t += step` sequence as without the
/// skip, and a skipped one is provably above the surface by more than
/// rounding, so the answer is the plain march's, at a fraction of its cost
/// where the camera is far above the ground.
pub fn occluded(
    surface: &Surface,
    o: DVec3,
    ray: DVec3,
    range: f64,
    step: f64,
    slope: [f64; 2],
) -> bool {
    let end = range - 1.0;
    let rate = (ray.z.abs() + ray.x.abs() * slope[0] + ray.y.abs() * slope[1]) / range;
    let mut t = step.min(end);
    while t > 0.0 && t <= end {
        let f = t / range;
        let DVec3 { x, y, z: zr } = o + f * ray;
        if let Some(h) = surface.height_at(x, y) {
            if zr < h {
                return true;
            }
            let safe = crate::surface::clear_until(t, zr - h, rate);
            if rate.is_finite() && rate > 0.0 {
                t += step;
                while t < safe && t <= end {
                    t += step;
                }
                continue;
            }
        }
        t += step;
    }
    false
}
