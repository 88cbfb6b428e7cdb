//! The plan-view edges of a line's swath, from the terrain.
//!
//! At a point of a scan line the camera sits at C + d·n and looks along −n
//! (the plan's design; `gimbal::camera_frame` rebuilds the same frame). The
//! image's right axis r is perpendicular to the optical axis and to the
//! course, so the two side edges of the footprint are where the rays
//! `−n ± tan_x·r` from the camera meet the terrain. On the tangent plane they
//! meet it at `C ± d·tan_x·r` exactly (w/2 from C); one Newton step on
//! `f(t) = z_ray(t) − S(x(t), y(t))` from there correct for the curvature:
//! the first step's error is second order in the tangent plane's miss (about
//! κ·step² for curvature κ: millimetres after a step under 20 cm on
//! DEM-scale curvature), so a second is taken only after a longer step. Occlusion of an edge by a
//! ridge in between is not modelled: the analysis measures what is seen.

use super::direction::ScanDirection;
use super::gimbal::{self, GimbalMode, GimbalRange};
use glam::{DVec2, DVec3};

use crate::surface::Surface;

/// Newton steps at most, and the step (metres along the ray) after which
/// the hit is taken as found.
const NEWTON_STEPS: usize = 4;
const NEWTON_TOL_M: f64 = 0.2;

/// The camera model of the edges.
#[derive(Debug, Clone, Copy)]
pub struct EdgeModel {
    /// Camera-to-ground distance d.
    pub d: f64,
    /// tan of half the horizontal field of view (across the line).
    pub tan_x: f64,
    /// A pitch-only gimbal turns each footprint with the slope
    /// ([`gimbal::footprint_rotation`]); None: pitch-roll, never turned.
    pub turned: Option<Turned>,
}

/// What a turned footprint needs: the gimbal, the footprint and the photo
/// step along the line.
#[derive(Debug, Clone, Copy)]
pub struct Turned {
    pub range: GimbalRange,
    pub w: f64,
    pub l: f64,
    pub step: f64,
}

impl EdgeModel {
    /// The model of a plan's camera and gimbal.
    pub fn new(d: f64, tan_x: f64, range: &GimbalRange, w: f64, l: f64, step: f64) -> Self {
        EdgeModel {
            d,
            tan_x,
            turned: (range.mode == GimbalMode::PitchOnly).then_some(Turned {
                range: *range,
                w,
                l,
                step,
            }),
        }
    }

    /// tan of the half width that counts across the line at a point of
    /// normal `n`: a turned footprint covers only the band in which its
    /// chords along the line still meet the next photo's
    /// ([`gimbal::covered_band`]), so it counts as that much narrower.
    fn tan_x_at(&self, n: DVec3, t: DVec2) -> f64 {
        let Some(tu) = self.turned else {
            return self.tan_x;
        };
        let course = t.x.atan2(t.y).to_degrees();
        let rot = gimbal::footprint_rotation(n, course, &tu.range).unwrap_or(0.0);
        let band = gimbal::covered_band(tu.w, tu.l, rot, tu.step);
        self.tan_x * (band / tu.w).clamp(0.0, 1.0)
    }
}

/// The swath at one sample: the offsets (across the lines, in `dir`'s
/// frame) of its two side edges, lower first, and the camera depth of each
/// edge's hit. The footprint's length along the line at an edge is
/// `2·tan_y·depth` (a pinhole sees ±tan_y of the depth), so over ground that
/// falls away on one side the plan-view footprint is a trapezoid, longer on
/// that side; the side overlap weighs the offsets by it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edges {
    pub lo: f64,
    pub hi: f64,
    pub depth_lo: f64,
    pub depth_hi: f64,
}

impl Edges {
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    /// The share of the footprint's plan area between offsets `a` and `b`,
    /// its length taken linear across from one edge's to the other's.
    pub fn share(&self, a: f64, b: f64) -> f64 {
        let w = self.width();
        if w <= 0.0 {
            return 0.0;
        }
        let len = |y: f64| self.depth_lo + (self.depth_hi - self.depth_lo) * (y - self.lo) / w;
        let (a, b) = (a.max(self.lo), b.min(self.hi));
        if b <= a {
            return 0.0;
        }
        let total = 0.5 * w * (self.depth_lo + self.depth_hi);
        0.5 * (b - a) * (len(a) + len(b)) / total
    }
}

/// The swath's camera frame at a point of unit normal `n` on a line along
/// the plan-view unit `t`: the optical axis −n and the image's right,
/// a × forward (a right-handed frame; the sign does not matter to the
/// swath, both edges are taken). The side check's cameras share it.
pub fn nadir_frame(n: DVec3, t: DVec2) -> (DVec3, DVec3) {
    let a = -n;
    let r = a.cross(t.extend(0.0));
    (a, r / r.length())
}

/// The swath's edges at (along `t`, offset `o`), or None outside the surface.
pub fn edges(
    surface: &Surface,
    dir: &ScanDirection,
    m: &EdgeModel,
    t: f64,
    o: f64,
) -> Option<Edges> {
    let p = dir.point(t, o);
    let sp = surface.at_xy(p[0], p[1])?;
    let n = sp.normal();
    let (a, r) = nadir_frame(n, dir.t);
    let tan_x = m.tan_x_at(n, dir.t);
    let cam = sp.p + m.d * n;
    let mut offs = [0.0; 2];
    let mut depth = [m.d; 2];
    for (k, sgn) in [-1.0, 1.0].into_iter().enumerate() {
        let ray = a + sgn * tan_x * r;
        // The tangent-plane hit: t = d, since ray·n = −1.
        let mut hit = cam + m.d * ray;
        for _ in 0..NEWTON_STEPS {
            let Some(q) = surface.at_xy(hit.x, hit.y) else {
                break;
            };
            let g = q.gradient();
            let f = hit.z - q.p.z;
            let df = ray.z - g[0] * ray.x - g[1] * ray.y;
            // The ray must go down through the terrain; a grazing one keeps
            // the last hit.
            if df >= -1e-3 {
                break;
            }
            let step = (-f / df).clamp(-m.d, m.d);
            hit += step * ray;
            // ray·a = 1: the ray parameter is the depth.
            depth[k] += step;
            // The next step's size is about κ·step²: a small first step
            // needs no second evaluation.
            if step.abs() < NEWTON_TOL_M {
                break;
            }
        }
        offs[k] = dir.offset(hit.truncate().to_array());
    }
    let (i, j) = if offs[0] <= offs[1] { (0, 1) } else { (1, 0) };
    Some(Edges {
        lo: offs[i],
        hi: offs[j],
        depth_lo: depth[i],
        depth_hi: depth[j],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Polygon;
    use crate::plan::direction;
    use crate::plan::projected::tests::flat;

    fn plane(gx: f64, gy: f64) -> Surface {
        flat(30, 10.0, |x, y| gx * x + gy * y)
    }

    #[test]
    fn a_cross_slope_narrows_the_swath_by_its_cosine() {
        // Lines along x (the rectangle's long side), slope 0.7 across them (in y).
        let rect = Polygon::new(vec![[50., 50.], [250., 50.], [250., 100.], [50., 100.]]).unwrap();
        let dir = direction::optimal(&rect);
        let m = EdgeModel {
            d: 15.0,
            tan_x: 0.75,
            turned: None,
        };
        for (gy, want) in [(0.0, 22.5), (0.7, 22.5 / (1.0f64 + 0.49).sqrt())] {
            let s = plane(0.2, gy);
            let e = edges(&s, &dir, &m, 100.0, 20.0).unwrap();
            assert!(
                (e.width() - want).abs() < 1e-6,
                "{gy}: {} vs {want}",
                e.width()
            );
            assert!(((e.lo + e.hi) / 2.0 - 20.0).abs() < 1e-6);
            // A plane: a rectangle, every depth d.
            assert!((e.depth_lo - 15.0).abs() < 1e-6 && (e.depth_hi - 15.0).abs() < 1e-6);
            assert!((e.share(e.lo, e.lo + 0.25 * e.width()) - 0.25).abs() < 1e-9);
        }
    }

    #[test]
    fn a_valley_widens_and_a_ridge_narrows_the_swath() {
        // z = ±0.01·(y − 150)²: across the lines the terrain curves up (valley)
        // or down (ridge); the camera's side rays meet it nearer or farther.
        let build = |sign: f64| flat(30, 10.0, |_, y| sign * 0.01 * (y - 150.0).powi(2));
        let rect = Polygon::new(vec![[50., 50.], [250., 50.], [250., 250.], [50., 250.]]).unwrap();
        let dir = direction::optimal(&rect);
        let m = EdgeModel {
            d: 15.0,
            tan_x: 0.75,
            turned: None,
        };
        let o = 100.0; // y = 150, the valley floor / ridge crest
        let valley = edges(&build(1.0), &dir, &m, 100.0, o).unwrap().width();
        let e = edges(&build(-1.0), &dir, &m, 100.0, o).unwrap();
        let ridge = e.width();
        assert!(
            valley < 22.5 - 0.5 && ridge > 22.5 + 0.5,
            "{valley} {ridge}"
        );
        // Off the crest the far side falls away: deeper, so longer along.
        let e = edges(&build(-1.0), &dir, &m, 100.0, o + 10.0).unwrap();
        assert!(e.depth_lo > e.depth_hi + 0.1, "{e:?}");
        assert!(e.share(e.lo, 0.5 * (e.lo + e.hi)) > 0.5);
    }
}
