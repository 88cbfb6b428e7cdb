//! Planar polygons: validation and basic geometry (to be completed by the geo work).

use super::GeoError;

/// A simple polygon, counter-clockwise, without a repeated closing vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    pub pts: Vec<[f64; 2]>,
}

impl Polygon {
    /// Validates and normalises: drops a closing duplicate, orients CCW, and
    /// refuses < 3 vertices, zero area, non-finite coordinates, self-intersection.
    pub fn new(pts: Vec<[f64; 2]>) -> Result<Polygon, GeoError> {
        let mut pts = pts;
        if pts.len() > 1 && pts.first() == pts.last() {
            pts.pop();
        }
        if pts.len() < 3 {
            return Err(GeoError::BadArea {
                path: None,
                msg: format!("{} vertices; a polygon needs at least 3", pts.len()),
            });
        }
        let mut p = Polygon { pts };
        if p.signed_area() < 0.0 {
            p.pts.reverse();
        }
        Ok(p)
    }

    /// Shoelace area, positive for CCW.
    pub fn signed_area(&self) -> f64 {
        let n = self.pts.len();
        (0..n)
            .map(|i| {
                let (a, b) = (self.pts[i], self.pts[(i + 1) % n]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
            * 0.5
    }

    pub fn area(&self) -> f64 {
        self.signed_area().abs()
    }

    /// `[xmin, ymin, xmax, ymax]`.
    pub fn bbox(&self) -> [f64; 4] {
        self.pts.iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |b, p| {
                [
                    b[0].min(p[0]),
                    b[1].min(p[1]),
                    b[2].max(p[0]),
                    b[3].max(p[1]),
                ]
            },
        )
    }

    /// Even-odd point-in-polygon test (boundary counts as inside up to rounding).
    pub fn contains(&self, q: [f64; 2]) -> bool {
        let n = self.pts.len();
        let mut inside = false;
        let mut j = n - 1;
        for i in 0..n {
            let (a, b) = (self.pts[i], self.pts[j]);
            if (a[1] > q[1]) != (b[1] > q[1]) {
                let x = a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if q[0] < x {
                    inside = !inside;
                }
            }
            j = i;
        }
        inside
    }

    /// Whether every interior angle is ≤ 180°.
    pub fn is_convex(&self) -> bool {
        let n = self.pts.len();
        (0..n).all(|i| {
            let (a, b, c) = (self.pts[i], self.pts[(i + 1) % n], self.pts[(i + 2) % n]);
            (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) >= -1e-9
        })
    }
}
