//! The statistics as `key value` text: what tests compare between plans.

use super::ViewerState;

impl ViewerState {
    /// The coverage lines of [`ViewerState::stats_text`], once analysed.
    pub(super) fn coverage_text(&self) -> String {
        let Some(c) = &self.coverage else {
            return String::new();
        };
        let r = &c.report;
        let mut t = String::new();
        for k in ["1", "2", "3", "4"] {
            let f = r.seen_by_at_least.get(k).copied().unwrap_or(0.0);
            t.push_str(&format!("seen_by_{k} {f:.4}\n"));
        }
        t.push_str(&format!("min_clearance_m {:.3}\n", r.min_clearance_m));
        if let Some(n) = &r.no_fly {
            t.push_str(&format!(
                "no_fly_zones {}\nno_fly_ok {}\nno_fly_violations {}\nnot_coverable_m2 {:.1}\n",
                n.zones,
                n.ok,
                n.violations.len(),
                n.not_coverable_m2
            ));
        }
        t
    }

    /// The statistics as text, one `key value` per line.
    pub fn stats_text(&self) -> String {
        match &self.plan {
            Some(p) => {
                let s = &p.stats;
                format!(
                    "lines {}\nwaypoints {}\nphotos {}\npath_length_m {:.3}\nflight_time_s {:.3}\ngsd_cm {:.4}\nmin_agl_m {:.3}\nmax_agl_m {:.3}\nfront_overlap {:.4}\nside_overlap {:.4}\ndistance_m {:.4}\n",
                    s.lines,
                    s.waypoints,
                    s.photos,
                    s.path_length_m,
                    s.flight_time_s,
                    p.params.gsd_cm,
                    s.min_agl_m,
                    s.max_agl_m,
                    p.params.front_overlap,
                    p.params.side_overlap,
                    p.params.distance_m
                ) + &self.coverage_text()
            }
            None => format!("error {}\n", self.plan_error.clone().unwrap_or_default()),
        }
    }
}
