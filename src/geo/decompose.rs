//! Decomposition of a non-convex polygon into convex cells (to be completed by the geo work).

use super::Polygon;

/// Convex cells covering `poly` exactly, without overlap. A convex polygon is
/// returned as its only cell.
pub fn convex_cells(poly: &Polygon) -> Vec<Polygon> {
    vec![poly.clone()]
}
