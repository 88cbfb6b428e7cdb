//! A photo's footprint as projected onto the terrain, reduced to what the
//! front overlap needs, and the front overlap of two photos of one line.
//!
//! The camera is the pinhole of [`super::pinhole`]: at
//! O = C + d·n, looking along −n, in the frame of [`super::gimbal::camera_frame`]
//! for the line's course. (Which way the vehicle faces does not matter: turned
//! around, the image's right and up both flip, and the footprint is the same set.)
//!
//! Six rays are cast onto the surface: the image's front and back edges at its
//! left side, middle and right side (x = −1, 0, 1). Each hit is found by
//! Newton's method on the tangent planes of the surface, started from the
//! tangent-plane footprint's corner, in the surface's parameters (no planar
//! inversion). The hits are expressed in the line's frame: τ along the line
//! from its start, ξ across.
//!
//! The overlap model measures plan-view areas, as the analysis counts grid
//! cells: per column j the along-track overlap `min(f) − max(b)` of the two
//! footprints, Simpson-weighted over the three columns, times the overlap of
//! their cross-track extents, over each footprint's own area. The front
//! overlap of the pair is the smaller of the two fractions (the analysis takes
//! the earlier photo in flight order, and every other line is flown backwards).

use glam::DVec3;

use super::gimbal::{camera_frame, solve};
use super::Camera;
use crate::surface::{Surface, SurfacePoint};

/// Image columns sampled across the footprint, and their Simpson weights.
const COLUMNS: [f64; 3] = [-1.0, 0.0, 1.0];
const SIMPSON: [f64; 3] = [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0];

/// Number of values in [`Edges::to_array`].
pub const EDGE_VALUES: usize = 10;

/// The projected footprint of one photo in the line's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edges {
    /// τ of the back edge's hits at columns x = −1, 0, 1.
    pub back: [f64; 3],
    /// τ of the front edge's hits.
    pub front: [f64; 3],
    /// ξ of the back corners (x = −1, 1).
    pub xi_back: [f64; 2],
    /// ξ of the front corners.
    pub xi_front: [f64; 2],
}

impl Edges {
    pub fn to_array(&self) -> [f64; EDGE_VALUES] {
        [
            self.back[0],
            self.back[1],
            self.back[2],
            self.front[0],
            self.front[1],
            self.front[2],
            self.xi_back[0],
            self.xi_back[1],
            self.xi_front[0],
            self.xi_front[1],
        ]
    }

    pub fn from_array(a: &[f64; EDGE_VALUES]) -> Edges {
        Edges {
            back: [a[0], a[1], a[2]],
            front: [a[3], a[4], a[5]],
            xi_back: [a[6], a[7]],
            xi_front: [a[8], a[9]],
        }
    }

    /// The cross-track interval at τ: the side edges are the straight lines
    /// between their back and front corners. A camera rolled and pitched at
    /// once shears the footprint in plan, so that the side edges are not
    /// parallel to the line, and photos a step apart along it overlap over
    /// less than the full width.
    fn across(&self, tau: f64) -> [f64; 2] {
        let side = |k: usize, j: usize| {
            let (t0, t1) = (self.back[j], self.front[j]);
            let f = if t1 > t0 { (tau - t0) / (t1 - t0) } else { 0.5 };
            self.xi_back[k] + f * (self.xi_front[k] - self.xi_back[k])
        };
        let (a, b) = (side(0, 0), side(1, 2));
        [a.min(b), a.max(b)]
    }

    /// Plan-view area in the model: Simpson mean length times the width at
    /// the middle.
    pub fn area(&self) -> f64 {
        let len: f64 = (0..3)
            .map(|j| SIMPSON[j] * (self.front[j] - self.back[j]))
            .sum();
        let mid = 0.5 * (self.front[1] + self.back[1]);
        let [lo, hi] = self.across(mid);
        len * (hi - lo)
    }
}

/// The front overlap of photos `a` and `b` of one line in the model: the
/// smaller of |a ∩ b|/|a| and |a ∩ b|/|b|. The shared part is the Simpson
/// mean of the columns' along-track overlaps times the shared width at the
/// middle of the overlap (where the two photos' side edges are compared).
pub fn overlap(a: &Edges, b: &Edges) -> f64 {
    overlap_with(a, a.area(), b)
}

/// [`overlap`] with `a`'s area known.
pub fn overlap_with(a: &Edges, area_a: f64, b: &Edges) -> f64 {
    let along: f64 = (0..3)
        .map(|j| {
            let o = a.front[j].min(b.front[j]) - a.back[j].max(b.back[j]);
            SIMPSON[j] * o.max(0.0)
        })
        .sum();
    let mid = 0.5 * (a.front[1].min(b.front[1]) + a.back[1].max(b.back[1]));
    let ([alo, ahi], [blo, bhi]) = (a.across(mid), b.across(mid));
    let across = (ahi.min(bhi) - alo.max(blo)).max(0.0);
    let shared = along * across;
    let (aa, ab) = (area_a, b.area());
    if !(aa > 0.0 && ab > 0.0) {
        return 0.0;
    }
    (shared / aa).min(shared / ab)
}

/// The line's frame in plan: its start and unit direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFrame {
    pub a: [f64; 2],
    pub t: [f64; 2],
    /// Course of the line, degrees clockwise from grid north.
    pub course_deg: f64,
}

impl LineFrame {
    pub fn new(a: [f64; 2], t: [f64; 2]) -> LineFrame {
        LineFrame {
            a,
            t,
            course_deg: t[0].atan2(t[1]).to_degrees().rem_euclid(360.0),
        }
    }

    /// (τ, ξ) of planar (x, y): along the line from its start, and across
    /// (to the left of the course).
    fn local(&self, p: DVec3) -> (f64, f64) {
        let (dx, dy) = (p.x - self.a[0], p.y - self.a[1]);
        (
            dx * self.t[0] + dy * self.t[1],
            -dx * self.t[1] + dy * self.t[0],
        )
    }
}

/// Newton's iterations at most per ray, and the change in ray length under
/// which a hit is taken: convergence is quadratic, so after a last change δ
/// the hit is off the surface by about κδ²/2 (a tenth of a millimetre for
/// δ = 2 cm on a curvature radius of 2 m; the overlap needs centimetres: 1 %
/// of l is 15 cm at d = 15 m).
const MAX_NEWTON: usize = 6;
const RAY_TOL_M: f64 = 0.02;

/// The projected footprint of the photo whose centre is `c` on `surface`,
/// at distance `d` with camera `camera`, on the line `frame`.
pub fn edges(
    surface: &Surface,
    c: &SurfacePoint,
    camera: &Camera,
    d: f64,
    frame: &LineFrame,
) -> Edges {
    let n = c.normal();
    let o = c.p + d * n;
    // A degenerate normal (never upward on a valid surface) falls back to nadir.
    let (pitch, roll) = solve(n, frame.course_deg)
        .map(|g| (g.pitch_deg, g.roll_deg))
        .unwrap_or((-90.0, 0.0));
    let f = camera_frame(frame.course_deg, pitch, roll);
    let [tx, ty] = camera.half_fov_tan();
    let hit = |x: f64, y: f64| {
        let dir = f.axis + x * tx * f.right + y * ty * f.up;
        frame.local(cast(surface, c, o, dir, d))
    };
    let mut back = [0.0; 3];
    let mut front = [0.0; 3];
    let mut xi_back = [0.0; 2];
    let mut xi_front = [0.0; 2];
    for (j, &x) in COLUMNS.iter().enumerate() {
        let (tb, xb) = hit(x, -1.0);
        let (tf, xf) = hit(x, 1.0);
        back[j] = tb;
        front[j] = tf;
        if j != 1 {
            xi_back[j / 2] = xb;
            xi_front[j / 2] = xf;
        }
    }
    Edges {
        back,
        front,
        xi_back,
        xi_front,
    }
}

/// Where the ray `o + λ·dir` meets the surface near the centre `c`: Newton on
/// the tangent planes from λ = d (the tangent plane at C), in the surface's
/// parameters (X depends on u only and Y on v only). Outside the surface's
/// domain the last estimate stands.
fn cast(surface: &Surface, c: &SurfacePoint, o: DVec3, dir: DVec3, d: f64) -> DVec3 {
    let at = |l: f64| o + l * dir;
    let mut lambda = d;
    let mut q = at(lambda);
    let (mut u, mut v) = (c.u + (q.x - c.p.x) / c.su.x, c.v + (q.y - c.p.y) / c.sv.y);
    for _ in 0..MAX_NEWTON {
        if !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v) {
            break;
        }
        let s = surface.eval(u, v);
        let nn = s.su.cross(s.sv);
        let den = dir.dot(nn);
        if den.abs() < 1e-12 {
            break;
        }
        let next = (s.p - o).dot(nn) / den;
        if !(next.is_finite() && next > 0.0) {
            break;
        }
        let moved = (next - lambda).abs();
        lambda = next;
        q = at(lambda);
        u += (q.x - s.p.x) / s.su.x;
        v += (q.y - s.p.y) / s.sv.y;
        if moved <= RAY_TOL_M {
            break;
        }
    }
    q
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The surface z = f(x, y) on an n × n control grid `cell` apart from
    /// the origin (the plan's unit tests share it).
    pub(crate) fn flat(n: usize, cell: f64, f: impl Fn(f64, f64) -> f64) -> Surface {
        let xs: Vec<f64> = (0..n).map(|i| i as f64 * cell).collect();
        let ys = xs.clone();
        let mut z = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                z[i * n + j] = f(xs[i], ys[j]);
            }
        }
        Surface::from_control(xs, ys, z, [3, 3]).unwrap()
    }

    #[test]
    fn flat_ground_gives_the_rectangle_and_one_minus_step_over_l() {
        let s = flat(30, 10.0, |_, _| 100.0);
        let cam = Camera::preset("phantom4pro").unwrap();
        let fr = LineFrame::new([20.0, 150.0], [1.0, 0.0]);
        let at = |tau: f64| s.at_xy(20.0 + tau, 150.0).unwrap();
        let e = edges(&s, &at(50.0), &cam, 15.0, &fr);
        for j in 0..3 {
            assert!((e.back[j] - 42.5).abs() < 1e-9 && (e.front[j] - 57.5).abs() < 1e-9);
        }
        for k in 0..2 {
            assert!((e.xi_back[k].abs() - 11.25).abs() < 1e-9);
            assert!((e.xi_front[k] - e.xi_back[k]).abs() < 1e-9);
        }
        let e2 = edges(&s, &at(59.66), &cam, 15.0, &fr);
        assert!((overlap(&e, &e2) - (1.0 - 9.66 / 15.0)).abs() < 1e-9);
        assert_eq!(overlap(&e, &edges(&s, &at(80.0), &cam, 15.0, &fr)), 0.0);
    }

    #[test]
    fn hits_lie_on_the_curved_surface() {
        // A bowl: the footprint shrinks against the tangent plane.
        let s = flat(40, 10.0, |x, y| {
            0.004 * ((x - 200.0).powi(2) + (y - 200.0).powi(2))
        });
        let c = s.at_xy(230.0, 190.0).unwrap();
        let n = c.normal();
        let o = c.p + 15.0 * n;
        let g = solve(n, 90.0).unwrap();
        let f = camera_frame(90.0, g.pitch_deg, g.roll_deg);
        let dir = f.axis + 0.75 * f.right - 0.5 * f.up;
        let q = cast(&s, &c, o, dir, 15.0);
        let z = s.height_at(q.x, q.y).unwrap();
        assert!((q.z - z).abs() < 1e-3, "hit {q:?} vs surface {z}");
        // On the ray.
        let r = q - o;
        let k = r.z / dir.z;
        assert!((r.x - k * dir.x).abs() < 1e-9 && (r.y - k * dir.y).abs() < 1e-9);
    }
}
