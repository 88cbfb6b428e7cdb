//! The no-fly fence on the vehicle (issue 17): upload and read-back as
//! MAV_MISSION_TYPE_FENCE, and what ArduPilot's FENCE_* parameters say about
//! whether the stored fence is enforced.
//!
//! terracover stores the fence but sets no parameter: FENCE_ENABLE 1 would
//! also switch on every other fence in FENCE_TYPE (Copter's default 7: the
//! FENCE_ALT_MAX altitude and FENCE_RADIUS circle fences too) with
//! FENCE_ACTION's response, which is the pilot's set-up, not the plan's. It
//! reads them back and says what they mean (`AC_Fence::var_info`).

use super::frame::Message;
use super::upload::{Gcs, Phase, UploadReport, Vehicle, MISSION_TYPE_FENCE};
use crate::mission::fence::Fence;
use crate::mission::MissionError;

/// AC_FENCE_TYPE_POLYGON: FENCE_TYPE bit 2, inclusion/exclusion polygons and circles.
pub const FENCE_TYPE_POLYGON: u32 = 4;

/// Uploads the fence items and reads them back (the mission protocol's
/// retries and restarts, an exact comparison); errors come wrapped in
/// [`MissionError::Fence`].
pub fn upload(
    gcs: &mut Gcs,
    v: &Vehicle,
    fence: &Fence,
    progress: &mut dyn FnMut(Phase, usize, usize),
) -> Result<UploadReport, MissionError> {
    gcs.upload_typed(v, MISSION_TYPE_FENCE, &fence.items, progress)
        .map_err(|e| MissionError::Fence(Box::new(e)))
}

impl Gcs<'_> {
    /// One parameter's value by name (PARAM_REQUEST_READ, resent until the
    /// PARAM_VALUE of that name).
    pub fn read_param(&mut self, v: &Vehicle, name: &str) -> Result<f32, MissionError> {
        let req = Message::ParamRequestRead {
            target_system: v.sysid,
            target_component: v.compid,
            param_id: name.to_string(),
            param_index: -1,
        };
        // A parameter read is not a mission transfer: its resends are not
        // the report's.
        let mut resent = 0;
        self.ask(
            v,
            &req,
            &format!("reading the parameter {name}"),
            &mut resent,
            |_, m| match m {
                Message::ParamValue {
                    param_id, value, ..
                } if param_id == name => Ok(Some(value)),
                _ => Ok(None),
            },
        )
    }
}

/// ArduPilot's fence parameters, as read from the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceParams {
    pub enable: f32,
    pub fence_type: f32,
    pub action: f32,
}

impl FenceParams {
    /// Reads FENCE_ENABLE, FENCE_TYPE and FENCE_ACTION.
    pub fn read(gcs: &mut Gcs, v: &Vehicle) -> Result<FenceParams, MissionError> {
        Ok(FenceParams {
            enable: gcs.read_param(v, "FENCE_ENABLE")?,
            fence_type: gcs.read_param(v, "FENCE_TYPE")?,
            action: gcs.read_param(v, "FENCE_ACTION")?,
        })
    }

    /// Whether a stored polygon fence is checked in flight.
    pub fn enforced(&self) -> bool {
        self.enable != 0.0 && self.fence_type as u32 & FENCE_TYPE_POLYGON != 0
    }

    /// Warnings for a fence the vehicle holds but will not act on; none when
    /// it will.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.fence_type as u32 & FENCE_TYPE_POLYGON == 0 {
            w.push(format!(
                "FENCE_TYPE is {}: without bit 2 (value {FENCE_TYPE_POLYGON}, polygons) the vehicle stores the no-fly zones but never checks them",
                self.fence_type
            ));
        }
        if self.enable == 0.0 {
            w.push(
                "FENCE_ENABLE is 0: the vehicle holds the no-fly zones but does not enforce them unless fences are turned on another way (FENCE_AUTOENABLE, an RC switch, MAV_CMD_DO_FENCE_ENABLE); set FENCE_ENABLE 1 after checking FENCE_ACTION and the other fences in FENCE_TYPE (FENCE_ALT_MAX, FENCE_RADIUS), which it switches on too"
                    .into(),
            );
        }
        if self.enforced() && self.action == 0.0 {
            w.push(
                "FENCE_ACTION is 0 (report only): a breach of a no-fly zone is reported, not acted on"
                    .into(),
            );
        }
        w
    }

    /// One line for the report.
    pub fn describe(&self) -> String {
        format!(
            "FENCE_ENABLE {} FENCE_TYPE {} FENCE_ACTION {}: {}",
            self.enable,
            self.fence_type,
            self.action,
            if self.enforced() {
                "the no-fly zones are enforced"
            } else {
                "stored, NOT enforced"
            }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enforcement_follows_enable_and_the_polygon_bit() {
        let p = |enable, fence_type, action| FenceParams {
            enable,
            fence_type,
            action,
        };
        // Copter's defaults: FENCE_ENABLE 0, FENCE_TYPE 7, FENCE_ACTION 1.
        let d = p(0.0, 7.0, 1.0);
        assert!(!d.enforced());
        assert_eq!(d.warnings().len(), 1);
        assert!(d.warnings()[0].contains("FENCE_ENABLE is 0"));
        let on = p(1.0, 7.0, 1.0);
        assert!(on.enforced() && on.warnings().is_empty());
        assert!(on.describe().contains("enforced"));
        let no_poly = p(1.0, 3.0, 1.0);
        assert!(!no_poly.enforced());
        assert!(
            no_poly.warnings()[0].contains("bit 2"),
            "{:?}",
            no_poly.warnings()
        );
        assert!(p(1.0, 4.0, 0.0).warnings()[0].contains("report only"));
    }
}
