//! Achieved front and side overlap, measured on the terrain from what each
//! photo sees ([`super::coverage::CoverageGrid::seen`]).
//!
//! - Front overlap of photo k: the fraction of the cells k sees that the next
//!   photo on the same line also sees. On flat ground this is h exactly
//!   (`1 − step/l`), up to the cell size.
//! - Side overlap of photo k on line L: the fraction of the cells k sees that
//!   some photo of the next line of the same cell sees (the previous line
//!   for the cell's last). Comparing with the whole neighbouring strip (not
//!   one photo) makes it independent of how the photos of two lines are
//!   staggered; on flat ground it is `1 − spacing/w`. A photo at a line end
//!   past the neighbour's end (its centre beyond the neighbour's first or
//!   last centre, or its footprint reaching along the lines past all of the
//!   neighbour's) is excepted from the statistics and counted.
//!
//! Both are measured on the whole footprint, inside the survey area or not.

use serde::{Deserialize, Serialize};

use super::coverage::CoverageGrid;
use crate::plan::Plan;

/// Min / median of one overlap over its pairs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct OverlapStat {
    pub min: f64,
    pub median: f64,
    /// Number of photo pairs (front) or photos with a neighbouring line (side).
    pub pairs: usize,
    /// Side: photos with a neighbouring line left out as excepted (see
    /// [`Overlaps::side_excepted`]); 0 for front.
    #[serde(default)]
    pub excepted: usize,
}

/// Per-photo achieved overlaps (None: no next photo / next line).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Overlaps {
    pub front: Vec<Option<f64>>,
    pub side: Vec<Option<f64>>,
    /// Photos left out of the side-overlap statistics: their centre lies
    /// along the line beyond the first or last centre of the neighbouring
    /// line, or their footprint reaches along the lines more than a grid
    /// cell past all of the neighbour's footprints (an end photo over ground
    /// that falls away sees farther than its neighbour's), so part of their
    /// footprint has no neighbour to overlap.
    pub side_excepted: Vec<bool>,
}

/// How far (metres) a centre may lie past the neighbour's end centre and
/// still count: rounding, not geometry.
pub const EXCEPT_TOL_M: f64 = 1e-3;

impl Overlaps {
    pub fn front_stat(&self) -> OverlapStat {
        stat(self.front.iter().flatten().copied())
    }
    /// Side overlap over the photos that are not excepted; `excepted` counts
    /// the others (those with a value).
    pub fn side_stat(&self) -> OverlapStat {
        let counted = self
            .side
            .iter()
            .zip(&self.side_excepted)
            .filter_map(|(v, &x)| v.filter(|_| !x));
        let mut st = stat(counted);
        st.excepted = self
            .side
            .iter()
            .zip(&self.side_excepted)
            .filter(|(v, &x)| v.is_some() && x)
            .count();
        st
    }
}

fn stat(vals: impl Iterator<Item = f64>) -> OverlapStat {
    let mut v: Vec<f64> = vals.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return OverlapStat::default();
    }
    v.sort_by(f64::total_cmp);
    let m = v.len();
    let median = if m % 2 == 1 {
        v[m / 2]
    } else {
        0.5 * (v[m / 2 - 1] + v[m / 2])
    };
    OverlapStat {
        min: v[0],
        median,
        pairs: m,
        excepted: 0,
    }
}

/// Measures the overlaps of every photo of `plan` on `grid`.
pub fn measure(plan: &Plan, grid: &CoverageGrid) -> Overlaps {
    let wps = &plan.waypoints;
    let n = wps.len();
    let mut out = Overlaps {
        front: vec![None; n],
        side: vec![None; n],
        side_excepted: vec![false; n],
    };
    // Front: consecutive photos of one line (flight order = index order).
    for k in 0..n.saturating_sub(1) {
        if wps[k].line == wps[k + 1].line {
            out.front[k] = shared_fraction(&grid.seen[k], &grid.seen[k + 1]);
        }
    }
    // Side: photos grouped by line (legs are consecutive in flight order and
    // neighbouring legs of one cell are neighbouring lines).
    let mut lines: Vec<(usize, usize, std::ops::Range<usize>)> = Vec::new(); // (line, cell, photos)
    for (k, w) in wps.iter().enumerate() {
        match lines.last_mut() {
            Some((l, _, r)) if *l == w.line => r.end = k + 1,
            _ => lines.push((w.line, w.cell, k..k + 1)),
        }
    }
    let mut mark = vec![u32::MAX; grid.geom.len()];
    let mut pass = 0u32;
    // Each line against the next of its cell; the last line of a cell
    // against the one before it, so every photo with a neighbour has a value.
    for i in 0..lines.len() {
        let (_, ca, ra) = &lines[i];
        let next = lines.get(i + 1).filter(|l| l.1 == *ca);
        let prev = i.checked_sub(1).map(|j| &lines[j]).filter(|l| l.1 == *ca);
        let Some((_, _, rb)) = next.or(prev) else {
            continue;
        };
        for k in rb.clone() {
            for &c in &grid.seen[k] {
                mark[c as usize] = pass;
            }
        }
        // The neighbour's extent along the lines: its first to last centre,
        // and how far its footprints reach (the cells its photos see).
        let course = wps[ra.start].course_deg.to_radians();
        let t = [course.sin(), course.cos()];
        let along = |k: usize| wps[k].footprint[0] * t[0] + wps[k].footprint[1] * t[1];
        let reach = |k: usize| {
            grid.seen[k]
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| {
                    let c = c as usize;
                    let q = grid.geom.centre(c % grid.geom.cols, c / grid.geom.cols);
                    let x = q[0] * t[0] + q[1] * t[1];
                    (a.min(x), b.max(x))
                })
        };
        let span = |acc: (f64, f64), x: (f64, f64)| (acc.0.min(x.0), acc.1.max(x.1));
        let empty = (f64::INFINITY, f64::NEG_INFINITY);
        let centres = rb.clone().map(|k| (along(k), along(k))).fold(empty, span);
        let covered = rb.clone().map(reach).fold(empty, span);
        let cell = grid.geom.cell_m;
        for k in ra.clone() {
            let s = &grid.seen[k];
            if !s.is_empty() {
                let hit = s.iter().filter(|&&c| mark[c as usize] == pass).count();
                out.side[k] = Some(hit as f64 / s.len() as f64);
                let a = along(k);
                let (lo, hi) = reach(k);
                out.side_excepted[k] = a < centres.0 - EXCEPT_TOL_M
                    || a > centres.1 + EXCEPT_TOL_M
                    || lo < covered.0 - cell
                    || hi > covered.1 + cell;
            }
        }
        pass += 1;
    }
    out
}

/// |a ∩ b| / |a| for ascending index lists.
fn shared_fraction(a: &[u32], b: &[u32]) -> Option<f64> {
    if a.is_empty() {
        return None;
    }
    let (mut i, mut j, mut both) = (0, 0, 0usize);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                both += 1;
                i += 1;
                j += 1;
            }
        }
    }
    Some(both as f64 / a.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_fraction_counts_the_intersection() {
        assert_eq!(shared_fraction(&[1, 2, 3, 4], &[3, 4, 5]), Some(0.5));
        assert_eq!(shared_fraction(&[], &[1]), None);
        let s = stat([0.3, 0.1, 0.2, 0.4].into_iter());
        assert_eq!((s.min, s.median, s.pairs), (0.1, 0.25, 4));
    }
}
