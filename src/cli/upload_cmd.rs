//! `terracover upload`: send the mission over MAVLink and verify it by read-back.

use anyhow::Result;
use clap::Args;

use terracover::mission::mavlink::geofence::{self, FenceParams};
use terracover::mission::mavlink::transport::{self, Endpoint};
use terracover::mission::mavlink::upload::{
    Gcs, Phase, UploadOptions, UploadReport, Vehicle, AUTOPILOT_ARDUPILOT, AUTOPILOT_PX4,
    MISSION_TYPE_FENCE,
};
use terracover::mission::{self, MissionError};
use terracover::progress::Stage;

use super::mission_args::{self, MissionArgs};
use super::{BadInput, PlanArgs};

#[derive(Args, Debug)]
pub struct UploadCmd {
    #[command(flatten)]
    pub plan: PlanArgs,
    #[command(flatten)]
    pub mission: MissionArgs,
    /// udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT or serial:DEVICE:BAUD.
    #[arg(long, value_name = "LINK")]
    pub connect: String,
    /// Seconds to wait for the vehicle's heartbeat.
    #[arg(long, default_value_t = 10, value_name = "S")]
    pub wait: u64,
    /// Milliseconds per protocol exchange before a retry.
    #[arg(long, default_value_t = 1500, value_name = "MS")]
    pub item_timeout_ms: u64,
    /// Retries of one exchange before giving up (QGC uses 5).
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub retries: u32,
    /// Which part of a split mission to upload (1-based).
    #[arg(long, value_name = "N")]
    pub part: Option<usize>,
    /// When the plan has no no-fly zones: remove the fence the vehicle holds
    /// from an earlier upload (it is otherwise kept, with a warning). A plan
    /// with zones replaces the vehicle's fence anyway.
    #[arg(long)]
    pub clear_fence: bool,
}

/// The upload's and read-back's progress, drawn by the CLI's progress
/// listener (src/cli/progress.rs): a bar on a terminal, nothing otherwise.
#[derive(Default)]
struct Bar {
    cur: Option<(Phase, Stage)>,
}

impl Bar {
    fn show(&mut self, phase: Phase, done: usize, total: usize) {
        if self.cur.as_ref().map(|c| c.0) != Some(phase) {
            self.cur = None; // ends the previous phase's bar first
            let what = match phase {
                Phase::Upload => "upload items",
                Phase::ReadBack => "read back items",
            };
            self.cur = Some((phase, Stage::new(what, total as u64)));
        }
        if let Some((_, st)) = &self.cur {
            st.set(done as u64);
        }
        if done >= total {
            self.cur = None;
        }
    }
}

pub fn run(cmd: &UploadCmd) -> Result<()> {
    let ep = Endpoint::parse(&cmd.connect)?;
    // Open the link first: a missing device or a busy port fails before planning.
    let mut link = transport::open(&ep)?;
    let loaded = mission_args::load(&cmd.mission, &cmd.plan)?;
    let home = mission_args::home(&cmd.mission, &loaded)?;
    if cmd.item_timeout_ms == 0 {
        return Err(BadInput("--item-timeout-ms: must be positive".into()).into());
    }
    let opts = UploadOptions {
        item_timeout: std::time::Duration::from_millis(cmd.item_timeout_ms),
        heartbeat_timeout: std::time::Duration::from_secs(cmd.wait),
        retries: cmd.retries,
        ..UploadOptions::default()
    };
    let name = ep.to_string();
    let mut gcs = Gcs::new(link.as_mut(), &name, opts);
    eprintln!("waiting for a vehicle heartbeat on {name} …");
    let v = gcs.find_vehicle()?;
    println!(
        "vehicle          system {} component {} ({} autopilot, MAV_TYPE {})",
        v.sysid,
        v.compid,
        v.autopilot_name(),
        v.mav_type
    );
    let mut opt = cmd.mission.options(home)?;
    // PX4 keeps home out of the mission; ArduPilot (and the QGC WPL convention) has it at seq 0.
    opt.include_home = v.autopilot != AUTOPILOT_PX4;
    let height = |x: f64, y: f64| loaded.terrain.as_ref().and_then(|t| t.ground_at(x, y));
    if loaded.terrain.is_some() {
        opt.terrain = Some(&height);
    }
    mission_args::terrain_options(&loaded, &mut opt);
    // `build` refuses a mission whose legs enter a zone in 3D.
    let m = mission::build(&loaded.plan, &opt).map_err(mission_args::flagged)?;
    // The fence is built before anything is sent: a bad zone fails first.
    let fence = mission::fence::for_plan(&loaded.plan, &m).map_err(mission_args::flagged)?;
    println!("plan             {}", loaded.source);
    print!("{}", mission_args::describe(&m));
    let idx = match (cmd.part, m.parts.len()) {
        (None, 1) => 0,
        (None, n) => {
            return Err(BadInput(format!(
                "--part: the mission is split into {n} parts; upload one at a time with --part 1 … --part {n}"
            ))
            .into())
        }
        (Some(p), n) if (1..=n).contains(&p) => p - 1,
        (Some(p), n) => {
            return Err(BadInput(format!("--part: {p} is not between 1 and {n}")).into())
        }
    };
    let items = &m.parts[idx].items;
    // A second, independent look, as the vehicle's 2D fence will see the
    // path: no leg may cross a fenced outline (the fence policy keeps out
    // the banded zones the plan flies under or over).
    let into: Vec<String> = mission::fence::path_entries(&fence, items)
        .into_iter()
        .map(|(z, from, to)| {
            format!(
                "the leg from item {from} to item {to} crosses the fence polygon of no-fly zone {:?}; re-plan around it",
                fence.zones[z].0
            )
        })
        .collect();
    if !into.is_empty() {
        return Err(MissionError::Unsafe(into.join("; ")).into());
    }
    let mut bar = Bar::default();
    let rep = gcs.upload(&v, items, &mut |ph, d, t| bar.show(ph, d, t))?;
    for n in &rep.notes {
        println!("note             {n}");
    }
    println!(
        "uploaded {} items in {:.2} s and verified them by read-back in {:.2} s ({} retransmission(s), {} upload and {} read-back restart(s))",
        rep.items, rep.upload_s, rep.readback_s, rep.resent, rep.upload_restarts, rep.readback_restarts
    );
    if fence.items.is_empty() {
        stale_fence(&mut gcs, &v, cmd.clear_fence)?;
        return Ok(());
    }
    for w in &fence.warnings {
        println!("warning          {w}");
    }
    let frep = geofence::upload(&mut gcs, &v, &fence, &mut |ph, d, t| bar.show(ph, d, t))?;
    for n in &frep.notes {
        println!("note             {n}");
    }
    let names: Vec<String> = fence
        .zones
        .iter()
        .map(|(z, n)| format!("{z:?} ({n})"))
        .collect();
    println!(
        "fence            {} no-fly zone(s) as exclusion polygons, {} vertices: {}",
        fence.zones.len(),
        frep.items,
        names.join(", ")
    );
    println!(
        "uploaded the fence in {:.2} s and verified it by read-back in {:.2} s ({} retransmission(s), {} upload and {} read-back restart(s))",
        frep.upload_s, frep.readback_s, frep.resent, frep.upload_restarts, frep.readback_restarts
    );
    fence_params(&mut gcs, &v);
    Ok(())
}

/// What ArduPilot's FENCE_* parameters say about the fence just stored.
fn fence_params(gcs: &mut Gcs, v: &Vehicle) {
    if v.autopilot != AUTOPILOT_ARDUPILOT {
        println!("note             fence enforcement not checked: only ArduPilot's FENCE_* parameters are known here");
        return;
    }
    match FenceParams::read(gcs, v) {
        Ok(p) => {
            println!("fence params     {}", p.describe());
            for w in p.warnings() {
                println!("warning          {w}");
            }
        }
        Err(e) => println!(
            "warning          could not read FENCE_ENABLE/FENCE_TYPE/FENCE_ACTION ({e}): check in a GCS that the fence is enabled"
        ),
    }
}

/// The plan has no zones: the vehicle's fence from an earlier upload is
/// cleared on request, or reported (ArduPilot and PX4, which both keep a
/// fence across missions; other vehicles are not asked).
fn stale_fence(gcs: &mut Gcs, v: &Vehicle, clear: bool) -> Result<()> {
    let mut rep = UploadReport::default();
    if clear {
        gcs.clear_typed(v, MISSION_TYPE_FENCE, &mut rep)
            .map_err(|e| MissionError::Fence(Box::new(e)))?;
        println!("fence            cleared: the vehicle now reports 0 fence items");
        return Ok(());
    }
    if v.autopilot != AUTOPILOT_ARDUPILOT && v.autopilot != AUTOPILOT_PX4 {
        return Ok(());
    }
    match gcs.count_typed(v, MISSION_TYPE_FENCE, &mut rep) {
        Ok(0) => println!("fence            none on the vehicle, none in the plan"),
        Ok(n) => println!(
            "warning          the vehicle holds a fence of {n} item(s) from an earlier upload, and this plan has no no-fly zones: it stays on the vehicle (and is enforced if fences are enabled); check it in a GCS, or pass --clear-fence to remove it"
        ),
        Err(e) => println!("note             could not ask the vehicle for its fence: {e}"),
    }
    Ok(())
}
