//! The plan JSON loader, and the mission built from a plan it accepts.
#![no_main]
use libfuzzer_sys::fuzz_target;
use terracover::mission::items::{build, home_below_first, MissionOptions};
use terracover::plan::Plan;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(plan) = Plan::from_json(text, "fuzz.json") else {
        return;
    };
    if let Ok(home) = home_below_first(&plan) {
        let _ = build(&plan, &MissionOptions::new(home));
    }
});
