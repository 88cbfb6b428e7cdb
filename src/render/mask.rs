//! The survey polygon as a signed-distance mask: the terrain shader clips a
//! draped map to it per fragment. A texture of signed distances, sampled
//! bilinearly, puts the edge where the interpolated distance crosses zero:
//! exact along straight edges (the distance is linear there) and within a
//! texel at corners, at any zoom, for O(1) per fragment whatever the
//! polygon's vertex count (a point-in-polygon loop per fragment is not, on
//! a software rasteriser).

/// Distances are kept to this many texels either side of the edge: the
/// bilinear footprint (2×2 texels) never needs more.
pub const BAND_TEXELS: f32 = 4.0;

/// An R8 signed-distance texture: 128 on the edge, 255 at `BAND_TEXELS`
/// inside and beyond, 0 at as far outside; rows from the north.
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    /// Local x of the west edge, y of the north edge, metres.
    pub x0: f32,
    pub y1: f32,
    pub texel_m: f32,
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl Mask {
    /// The signed distance (metres, positive inside) stored at texel (i, j).
    pub fn distance_at(&self, i: u32, j: u32) -> f32 {
        let v = self.data[(j * self.width + i) as usize] as f32;
        (v / 255.0 * 2.0 - 1.0) * BAND_TEXELS * self.texel_m
    }
}

/// The mask of `rings` (local x, y; each closed implicitly), inside by the
/// even-odd rule (so holes, and islands in them, come out right), with at
/// most `max_side` texels on its longer side; None when no ring has 3
/// vertices.
pub fn area_mask(rings: &[Vec<[f32; 2]>], max_side: u32) -> Option<Mask> {
    let rings: Vec<&Vec<[f32; 2]>> = rings.iter().filter(|r| r.len() >= 3).collect();
    if rings.is_empty() {
        return None;
    }
    let edges: Vec<([f32; 2], [f32; 2])> = rings
        .iter()
        .flat_map(|r| (0..r.len()).map(move |e| (r[e], r[(e + 1) % r.len()])))
        .collect();
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for p in rings.iter().flat_map(|r| r.iter()) {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if !(span.is_finite() && span > 0.0) {
        return None;
    }
    // A margin of a band and two texels: clamp-to-edge then reads "outside".
    let margin = BAND_TEXELS as u32 + 2;
    let inner = max_side.max(4 * margin) - 2 * margin;
    let t = span / inner as f32;
    let width = (((hi[0] - lo[0]) / t).ceil() as u32 + 2 * margin).min(max_side.max(4 * margin));
    let height = (((hi[1] - lo[1]) / t).ceil() as u32 + 2 * margin).min(max_side.max(4 * margin));
    let x0 = lo[0] - margin as f32 * t;
    let y1 = hi[1] + margin as f32 * t;
    let (w, h) = (width as usize, height as usize);
    let centre = |i: usize, j: usize| [x0 + (i as f32 + 0.5) * t, y1 - (j as f32 + 0.5) * t];

    // Inside, even-odd, row by row from the edges' crossings of the row's centre line.
    let mut inside = vec![false; w * h];
    let mut xs = Vec::new();
    for j in 0..h {
        let y = centre(0, j)[1];
        xs.clear();
        for &(a, b) in &edges {
            if (a[1] > y) != (b[1] > y) {
                xs.push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
            }
        }
        xs.sort_by(f32::total_cmp);
        for pair in xs.chunks(2) {
            if let [xa, xb] = pair {
                let ia = ((xa - x0) / t - 0.5).ceil().max(0.0) as usize;
                let ib = ((xb - x0) / t - 0.5).floor();
                if ib < 0.0 {
                    continue;
                }
                for cell in inside[j * w..(j + 1) * w]
                    .iter_mut()
                    .take((ib as usize + 1).min(w))
                    .skip(ia)
                {
                    *cell = true;
                }
            }
        }
    }

    // Distance to the nearest edge, only within the band of each edge.
    let band = BAND_TEXELS * t;
    let mut dist = vec![band; w * h];
    for &(a, b) in &edges {
        let d = [b[0] - a[0], b[1] - a[1]];
        let len2 = (d[0] * d[0] + d[1] * d[1]).max(1e-12);
        let j0 = ((y1 - a[1].max(b[1]) - band) / t).floor().max(0.0) as usize;
        let j1 = (((y1 - a[1].min(b[1]) + band) / t).ceil() as usize).min(h);
        for j in j0..j1 {
            let y = centre(0, j)[1];
            // The part of the edge within the band's slab around this row.
            let (mut s0, mut s1) = (0.0f32, 1.0f32);
            if d[1].abs() > 1e-9 {
                let (ta, tb) = ((y - band - a[1]) / d[1], (y + band - a[1]) / d[1]);
                s0 = s0.max(ta.min(tb));
                s1 = s1.min(ta.max(tb));
            } else if (a[1] - y).abs() > band {
                continue;
            }
            if s0 > s1 {
                continue;
            }
            let (xa, xb) = (a[0] + s0 * d[0], a[0] + s1 * d[0]);
            let i0 = ((xa.min(xb) - band - x0) / t).floor().max(0.0) as usize;
            let i1 = (((xa.max(xb) + band - x0) / t).ceil() as usize).min(w);
            for i in i0..i1 {
                let p = centre(i, j);
                let s = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0);
                let q = [a[0] + s * d[0] - p[0], a[1] + s * d[1] - p[1]];
                let k = j * w + i;
                dist[k] = dist[k].min(q[0].hypot(q[1]));
            }
        }
    }
    let data = (0..w * h)
        .map(|k| {
            let sd = if inside[k] { dist[k] } else { -dist[k] } / band;
            ((sd.clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0).round() as u8
        })
        .collect();
    Some(Mask {
        x0,
        y1,
        texel_m: t,
        width,
        height,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_triangle_mask_is_signed_at_its_edges() {
        let ring = [[0.0, 0.0], [100.0, 0.0], [0.0, 60.0]];
        let m = area_mask(&[ring.to_vec()], 256).unwrap();
        assert!(m.width <= 256 && m.height <= 256);
        // Each texel's stored distance matches the exact signed distance to
        // the triangle, to the 8-bit step, within the band.
        let step = 2.0 * BAND_TEXELS * m.texel_m / 255.0;
        let band = BAND_TEXELS * m.texel_m;
        let seg = |p: [f32; 2], a: [f32; 2], b: [f32; 2]| {
            let d = [b[0] - a[0], b[1] - a[1]];
            let s = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1]))
                .clamp(0.0, 1.0);
            (a[0] + s * d[0] - p[0]).hypot(a[1] + s * d[1] - p[1])
        };
        let mut checked = 0;
        for j in 0..m.height {
            for i in 0..m.width {
                let p = [
                    m.x0 + (i as f32 + 0.5) * m.texel_m,
                    m.y1 - (j as f32 + 0.5) * m.texel_m,
                ];
                let inside = p[0] > 0.0 && p[1] > 0.0 && p[0] / 100.0 + p[1] / 60.0 < 1.0;
                let d = (0..3)
                    .map(|e| seg(p, ring[e], ring[(e + 1) % 3]))
                    .fold(f32::INFINITY, f32::min);
                let want = if inside { d } else { -d }.clamp(-band, band);
                let got = m.distance_at(i, j);
                assert!(
                    (got - want).abs() <= step,
                    "texel ({i}, {j}) at {p:?}: {got} m, want {want} m"
                );
                checked += (d < band) as usize;
            }
        }
        assert!(checked > 100, "only {checked} texels in the band");
        // The margin reads outside, so clamp-to-edge sampling is outside.
        assert_eq!(m.data[0], 0);
        assert!(area_mask(&[ring[..2].to_vec()], 256).is_none());
    }

    #[test]
    fn a_hole_reads_outside_and_an_island_in_it_inside() {
        let sq = |c: f32, r: f32| {
            vec![
                [c - r, c - r],
                [c + r, c - r],
                [c + r, c + r],
                [c - r, c + r],
            ]
        };
        let m = area_mask(&[sq(50.0, 50.0), sq(50.0, 20.0), sq(50.0, 5.0)], 256).unwrap();
        let at = |x: f32, y: f32| {
            let i = ((x - m.x0) / m.texel_m) as u32;
            let j = ((m.y1 - y) / m.texel_m) as u32;
            m.distance_at(i, j)
        };
        assert!(at(10.0, 50.0) > 0.0, "the area");
        assert!(at(40.0, 50.0) < 0.0, "the hole");
        assert!(at(50.0, 50.0) > 0.0, "the island in the hole");
    }
}
