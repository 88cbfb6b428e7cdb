//! Where a ray meets the terrain: on the surface ([`ray_hit`]) and on the
//! drawn mesh ([`mesh_point`]).

use super::{Mesh, TerrainVertex};
use crate::surface::Surface;

/// First point where `o + t·d` goes below the surface, by marching then
/// bisecting; None if it leaves the domain first.
pub fn ray_hit(surface: &Surface, o: [f64; 3], d: [f64; 3], max_t: f64) -> Option<[f64; 3]> {
    let above = |t: f64| -> Option<f64> {
        let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
        surface.height_at(p[0], p[1]).map(|h| p[2] - h)
    };
    let steps = 200;
    let dt = max_t / steps as f64;
    let mut t0 = 0.0;
    if above(0.0)? <= 0.0 {
        return Some(o);
    }
    for k in 1..=steps {
        let t1 = k as f64 * dt;
        let g1 = above(t1)?;
        if g1 <= 0.0 {
            let (mut a, mut b) = (t0, t1);
            // To a tenth of a millimetre (d is a unit vector): 60 halvings
            // were most of the cost of a frustum, and every photo has one.
            for _ in 0..60 {
                if b - a < 1e-4 {
                    break;
                }
                let m = 0.5 * (a + b);
                if above(m)? > 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            let t = 0.5 * (a + b);
            return Some([o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]]);
        }
        t0 = t1;
    }
    None
}

/// The point of the drawn mesh at local (x, y) (on its triangles, split
/// along each cell's a–d diagonal as [`super::mesh()`] splits them), lifted `lift`
/// along the interpolated normal; None off the mesh.
pub fn mesh_point(m: &Mesh, x: f32, y: f32, lift: f32) -> Option<[f32; 3]> {
    let [nx, ny] = m.size;
    if nx < 2 || ny < 2 || m.vertices.len() != nx * ny {
        return None;
    }
    let (x0, x1) = (m.vertices[0].pos[0], m.vertices[nx - 1].pos[0]);
    let (y0, y1) = (m.vertices[0].pos[1], m.vertices[(ny - 1) * nx].pos[1]);
    let fi = (x - x0) / (x1 - x0) * (nx - 1) as f32;
    let fj = (y - y0) / (y1 - y0) * (ny - 1) as f32;
    if !(fi >= 0.0 && fj >= 0.0 && fi <= (nx - 1) as f32 && fj <= (ny - 1) as f32) {
        return None;
    }
    let (i, j) = ((fi as usize).min(nx - 2), (fj as usize).min(ny - 2));
    let (u, v) = (fi - i as f32, fj - j as f32);
    let at = |di: usize, dj: usize| &m.vertices[(j + dj) * nx + i + di];
    let (a, b, c, d) = (at(0, 0), at(1, 0), at(0, 1), at(1, 1));
    // Barycentric on triangle a-b-d (u ≥ v) or a-d-c.
    let (wa, wb, wc, wd) = if u >= v {
        (1.0 - u, u - v, 0.0, v)
    } else {
        (1.0 - v, 0.0, v - u, u)
    };
    let mix = |f: fn(&TerrainVertex) -> [f32; 3]| {
        let (pa, pb, pc, pd) = (f(a), f(b), f(c), f(d));
        [0, 1, 2].map(|k| wa * pa[k] + wb * pb[k] + wc * pc[k] + wd * pd[k])
    };
    let z = mix(|v| v.pos)[2];
    let n = mix(|v| v.normal);
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-6);
    Some([
        x + lift * n[0] / len,
        y + lift * n[1] / len,
        z + lift * n[2] / len,
    ])
}
