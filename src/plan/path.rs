//! The back-and-forth path: γ = {γ1, γ2, …}, consecutive lines flown in
//! opposite directions, and the cells of a decomposed area joined by transits.
//!
//! Cells are visited greedily: from where the previous cell ended, the next is
//! the unvisited cell whose nearest possible entry (its first or last line,
//! entered at either end) is closest. Each cell is then swept line by line from
//! that entry, so the transit between cells is short and no line is flown twice.
//! The greedy order is tried from every first cell and entry, and the one with
//! the shortest transits plus way back to the first photo is kept: the path
//! ends near home (the ground under the first photo) where the cells allow.

use glam::DVec2;

use super::direction::{bearing_deg, ScanDirection};
use super::footprints::{Centre, LineCentres};
use super::lines::Lines;

/// One pass along a scan line, in flight order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    pub cell: usize,
    pub line_in_cell: usize,
    /// Index of the leg over the whole plan.
    pub global_line: usize,
    /// Flown from b to a.
    pub reversed: bool,
    /// Direction of travel, degrees clockwise from grid north.
    pub heading_deg: f64,
}

impl Leg {
    /// The line's centres in the order this leg flies them.
    pub fn take<'a>(&self, lc: &'a LineCentres) -> Box<dyn Iterator<Item = &'a Centre> + 'a> {
        if self.reversed {
            Box::new(lc.centres.iter().rev())
        } else {
            Box::new(lc.centres.iter())
        }
    }
}

type Swath = (ScanDirection, Lines, Vec<LineCentres>);

fn dist(a: DVec2, b: DVec2) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

/// Planar end points of a line's first and last centre, in line order.
fn ends(lc: &LineCentres) -> Option<(DVec2, DVec2)> {
    let (f, l) = (lc.centres.first()?, lc.centres.last()?);
    Some((f.point.truncate(), l.point.truncate()))
}

/// The order of a cell's non-empty lines and each one's direction, starting
/// from its first or last line (`from_last`) with the first leg reversed or not.
fn sweep(lines: &[LineCentres], from_last: bool, first_reversed: bool) -> Vec<(usize, bool)> {
    let mut idx: Vec<usize> = (0..lines.len())
        .filter(|&i| !lines[i].centres.is_empty())
        .collect();
    if from_last {
        idx.reverse();
    }
    idx.into_iter()
        .enumerate()
        .map(|(k, i)| (i, first_reversed ^ (k % 2 == 1)))
        .collect()
}

/// Orders every line of every cell into legs: the greedy order below from
/// every possible first cell and entry, keeping the one whose transits plus
/// the way back from its end to its first photo (home, by default) are
/// shortest, so the path ends near home where the cells allow it. Ties keep
/// the first cell with lines, entered at its first line's start.
pub fn order(swaths: &[Swath]) -> Vec<Leg> {
    let cells: Vec<Cell> = swaths.iter().map(|sw| (sw.0.t, &sw.2[..])).collect();
    order_cells(&cells)
}

/// A cell as the ordering sees it: its line direction and its lines.
type Cell<'a> = (DVec2, &'a [LineCentres]);

fn order_cells(swaths: &[Cell]) -> Vec<Leg> {
    let mut best: Option<(f64, Vec<Leg>)> = None;
    for c in 0..swaths.len() {
        for from_last in [false, true] {
            for rev in [false, true] {
                let Some((cost, legs)) = greedy(swaths, (c, from_last, rev)) else {
                    continue;
                };
                if best.as_ref().is_none_or(|(bc, _)| cost < bc - 1e-9) {
                    best = Some((cost, legs));
                }
            }
        }
    }
    best.map(|(_, l)| l).unwrap_or_default()
}

/// Where a leg enters and leaves its line, planar.
fn leg_ends(swaths: &[Cell], leg: &Leg) -> Option<(DVec2, DVec2)> {
    let (a, b) = ends(&swaths[leg.cell].1[leg.line_in_cell])?;
    Some(if leg.reversed { (b, a) } else { (a, b) })
}

/// Cells visited greedily from the given first cell and entry: from where the
/// previous cell ended, the next is the unvisited cell whose nearest possible
/// entry is closest. With the cost: transits plus the way back to the start.
fn greedy(swaths: &[Cell], start: (usize, bool, bool)) -> Option<(f64, Vec<Leg>)> {
    let mut legs = Vec::new();
    let mut visited = vec![false; swaths.len()];
    let mut here: Option<DVec2> = None;
    let mut cost = 0.0;
    for _ in 0..swaths.len() {
        // Best (cost, cell, from_last, first_reversed).
        let mut best: Option<(f64, usize, bool, bool)> = None;
        for (c, sw) in swaths.iter().enumerate() {
            if visited[c] || (here.is_none() && c != start.0) {
                continue;
            }
            for from_last in [false, true] {
                for rev in [false, true] {
                    if here.is_none() && (from_last, rev) != (start.1, start.2) {
                        continue;
                    }
                    let seq = sweep(sw.1, from_last, rev);
                    let Some(&(i, r)) = seq.first() else { continue };
                    let Some((a, b)) = ends(&sw.1[i]) else {
                        continue;
                    };
                    let entry = if r { b } else { a };
                    let d = here.map_or(0.0, |h| dist(h, entry));
                    if best.is_none_or(|(bc, ..)| d < bc) {
                        best = Some((d, c, from_last, rev));
                    }
                }
            }
        }
        let Some((d, c, from_last, rev)) = best else {
            break;
        };
        cost += d;
        visited[c] = true;
        let sw = &swaths[c];
        for (i, r) in sweep(sw.1, from_last, rev) {
            let t = sw.0;
            let dir = if r { -t } else { t };
            legs.push(Leg {
                cell: c,
                line_in_cell: i,
                global_line: legs.len(),
                reversed: r,
                heading_deg: bearing_deg(dir),
            });
            if let Some((a, b)) = ends(&sw.1[i]) {
                here = Some(if r { a } else { b });
            }
        }
    }
    let first = leg_ends(swaths, legs.first()?)?.0;
    let last = leg_ends(swaths, legs.last()?)?.1;
    Some((cost + dist(first, last), legs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::footprints::Centre;
    use glam::DVec3;

    /// Lines along y from y0 to y0 + 100 at the given x.
    fn cell(xs: &[f64], y0: f64) -> Vec<LineCentres> {
        xs.iter()
            .map(|&x| LineCentres {
                centres: (0..=10)
                    .map(|k| Centre {
                        point: DVec3::new(x, y0 + 10.0 * k as f64, 0.0),
                        normal: DVec3::Z,
                        s: 10.0 * k as f64,
                    })
                    .collect(),
                arc_length: 100.0,
                planar_length: 100.0,
            })
            .collect()
    }

    #[test]
    fn the_path_ends_near_its_start_where_the_cells_allow() {
        // Cells A and B side by side, C above A: started at A, the greedy
        // order ends at C, 200 m from the start; from C it ends beside C.
        let (a, b, c) = (
            cell(&[0.0, 10.0], 0.0),
            cell(&[20.0, 30.0], 0.0),
            cell(&[0.0, 10.0], 200.0),
        );
        let t = DVec2::Y;
        let cells: Vec<Cell> = vec![(t, &a[..]), (t, &b[..]), (t, &c[..])];
        let legs = order_cells(&cells);
        assert_eq!(legs.len(), 6);
        let mut seen: Vec<(usize, usize)> = legs.iter().map(|l| (l.cell, l.line_in_cell)).collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), 6, "every line once");
        let first = leg_ends(&cells, &legs[0]).unwrap().0;
        let last = leg_ends(&cells, legs.last().unwrap()).unwrap().1;
        let back = dist(first, last);
        let from_a = greedy(&cells, (0, false, false)).unwrap().1;
        let a_back = dist(
            leg_ends(&cells, &from_a[0]).unwrap().0,
            leg_ends(&cells, from_a.last().unwrap()).unwrap().1,
        );
        assert!(a_back > 190.0, "from A the path ends {a_back} m away");
        assert!(
            back < 110.0,
            "the chosen order ends {back} m from its start"
        );
    }
}
