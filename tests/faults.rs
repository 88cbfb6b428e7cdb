//! No data lost on faults: `plan -o`, `export` and `analyze` killed with
//! SIGKILL at random moments and just after their temporary file appears
//! (mid-write) leave each target either the complete old or the complete new
//! version; a file-size limit (RLIMIT_FSIZE, as a full disk would) gives a
//! clear error and leaves the old file intact.
#![cfg(unix)]

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_terracover"));
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

fn run_ok(args: &[String]) {
    let out = bin().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

/// Temporary files of src/atomic.rs beside `target` (".NAME.tmp-PID").
fn temps(target: &Path) -> Vec<PathBuf> {
    let name = format!(".{}.tmp-", target.file_name().unwrap().to_string_lossy());
    std::fs::read_dir(target.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(&name))
        })
        .collect()
}

/// A small xorshift, so each run kills at reproducible moments.
struct Rng(u64);
impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0 % n.max(1)
    }
}

/// Makes the old version of every target with `old`, learns the new one from
/// `new`, then kills `new` again and again; after each kill every target must
/// be byte for byte the old or the new version. Returns (kills that left the
/// old version, the new one, kills made while a temporary file existed).
fn kill_test(old: &[String], new: &[String], targets: &[PathBuf], seed: u64) -> [usize; 3] {
    run_ok(old);
    let olds: Vec<Vec<u8>> = targets.iter().map(|t| std::fs::read(t).unwrap()).collect();
    let t0 = Instant::now();
    run_ok(new);
    let took = t0.elapsed();
    let news: Vec<Vec<u8>> = targets.iter().map(|t| std::fs::read(t).unwrap()).collect();
    for (t, (a, b)) in targets.iter().zip(olds.iter().zip(&news)) {
        assert_ne!(a, b, "{}: old and new versions must differ", t.display());
    }
    let mut rng = Rng(seed);
    let mut tally = [0; 3];
    for round in 0..40 {
        for (t, a) in targets.iter().zip(&olds) {
            std::fs::write(t, a).unwrap();
        }
        let mut child = bin().args(new).stderr(Stdio::null()).spawn().unwrap();
        if round % 2 == 0 {
            // Anywhere in the run, and past its end as often (the timed run can be faster
            // than a fresh child, and 1.2× left some runs with no kill after the rename).
            let us = rng.below(took.as_micros() as u64 * 2);
            std::thread::sleep(Duration::from_micros(us));
        } else {
            // Mid-write: as soon as a temporary file of the first target exists.
            let give_up = Instant::now() + took * 4 + Duration::from_secs(2);
            while temps(&targets[0]).is_empty() && Instant::now() < give_up {
                std::hint::spin_loop();
            }
        }
        let mid = targets.iter().any(|t| !temps(t).is_empty());
        let _ = child.kill();
        let _ = child.wait();
        tally[2] += mid as usize;
        for (k, t) in targets.iter().enumerate() {
            let now = std::fs::read(t)
                .unwrap_or_else(|e| panic!("round {round}: {} is gone: {e}", t.display()));
            if now == olds[k] {
                tally[0] += 1;
            } else if now == news[k] {
                tally[1] += 1;
            } else {
                panic!(
                    "round {round}: {} is neither version ({} bytes; old {}, new {})",
                    t.display(),
                    now.len(),
                    olds[k].len(),
                    news[k].len()
                );
            }
            // A killed writer cannot remove its temporary file; clear it.
            for tmp in temps(t) {
                let _ = std::fs::remove_file(tmp);
            }
        }
    }
    tally
}

fn path_str(p: &Path) -> String {
    p.to_str().expect("UTF-8 temp path").to_string()
}

#[test]
fn sigkill_during_plan_export_and_analyze_leaves_old_or_new() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plan = d.join("plan.json");
    let p = path_str(&plan);

    let t = kill_test(
        &s(&["plan", "-o", &p]),
        &s(&["plan", "--speed", "4", "-o", &p]),
        std::slice::from_ref(&plan),
        1,
    );
    eprintln!("plan -o: {t:?} (old, new, mid-write)");
    assert!(t[0] > 0 && t[1] > 0 && t[2] > 0, "plan -o: {t:?}");

    // Two plans to export and analyse: the old and the new input.
    let (pa, pb) = (d.join("a.json"), d.join("b.json"));
    run_ok(&s(&["plan", "-o", &path_str(&pa)]));
    run_ok(&s(&[
        "plan",
        "--speed",
        "4",
        "--front-overlap",
        "0.8",
        "-o",
        &path_str(&pb),
    ]));

    let way = d.join("m.geojson");
    let export = |plan: &Path| {
        s(&[
            "export",
            "--plan",
            &path_str(plan),
            "--format",
            "geojson",
            "--max-items",
            "5000",
            "-o",
            &path_str(&way),
        ])
    };
    let t = kill_test(&export(&pa), &export(&pb), std::slice::from_ref(&way), 2);
    eprintln!("export: {t:?}");
    assert!(t[0] > 0 && t[1] > 0 && t[2] > 0, "export: {t:?}");

    let (rep, tif) = (d.join("report.json"), d.join("overlap.tif"));
    let analyze = |plan: &Path| {
        s(&[
            "analyze",
            "--plan",
            &path_str(plan),
            "-o",
            &path_str(&rep),
            "--overlap-tif",
            &path_str(&tif),
        ])
    };
    let t = kill_test(&analyze(&pa), &analyze(&pb), &[rep.clone(), tif.clone()], 3);
    eprintln!("analyze: {t:?}");
    assert!(t[0] > 0 && t[1] > 0 && t[2] > 0, "analyze: {t:?}");
}

/// Runs `args` with a file-size limit of `bytes` (RLIMIT_FSIZE).
fn run_fsize_limited(args: &[String], bytes: u64) -> (i32, String) {
    let mut c = bin();
    c.args(args);
    // SAFETY: setrlimit is async-signal-safe; nothing else runs in the child
    // between fork and exec.
    unsafe {
        c.pre_exec(move || {
            let lim = libc::rlimit {
                rlim_cur: bytes as libc::rlim_t,
                rlim_max: bytes as libc::rlim_t,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let out = c.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn full_disk_is_a_clear_error_and_keeps_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plan = d.join("plan.json");
    let p = path_str(&plan);
    run_ok(&s(&["plan", "-o", &p]));
    let old_plan = std::fs::read(&plan).unwrap();
    let way = d.join("m.geojson");
    let w = path_str(&way);
    let export = s(&[
        "export",
        "--plan",
        &p,
        "--format",
        "geojson",
        "--max-items",
        "5000",
        "-o",
        &w,
    ]);
    run_ok(&export);
    let old_way = std::fs::read(&way).unwrap();
    std::fs::write(&way, b"old mission").unwrap();
    let rep = d.join("report.json");
    let r = path_str(&rep);
    std::fs::write(&rep, b"old report").unwrap();

    // Limits well below each output's size (the outputs are 100s of kB).
    let cases: [(Vec<String>, &Path, &[u8]); 3] = [
        (s(&["plan", "--speed", "4", "-o", &p]), &plan, &old_plan),
        (export, &way, b"old mission"),
        (s(&["analyze", "--plan", &p, "-o", &r]), &rep, b"old report"),
    ];
    assert!(old_way.len() > 50_000 && old_plan.len() > 50_000);
    for (args, target, old) in cases {
        let (code, err) = run_fsize_limited(&args, 16 * 1024);
        assert_eq!(code, 1, "{args:?}: exit {code}, {err}");
        assert!(
            err.contains("File too large") && err.contains(&path_str(target)),
            "{args:?}: the error must name the file and the cause: {err}"
        );
        assert_eq!(
            std::fs::read(target).unwrap(),
            old,
            "{args:?}: old file changed"
        );
        assert!(temps(target).is_empty(), "{args:?}: temporary file left");
    }
}

#[test]
fn temporary_files_of_killed_writers_are_cleared_by_the_next_write() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    // A writer that is gone, and one that is alive (this test).
    let mut gone = Command::new("true").spawn().unwrap();
    let gone_pid = gone.id();
    gone.wait().unwrap();
    let stale = dir.path().join(format!(".plan.json.tmp-{gone_pid}"));
    let live = dir
        .path()
        .join(format!(".plan.json.tmp-{}", std::process::id()));
    std::fs::write(&stale, b"half a plan").unwrap();
    std::fs::write(&live, b"being written").unwrap();
    run_ok(&s(&["plan", "-o", &path_str(&plan)]));
    assert!(
        !stale.exists(),
        "the dead writer's temporary file is still there"
    );
    assert!(live.exists(), "a live writer's temporary file was removed");
    assert!(std::fs::read(&plan).unwrap().starts_with(b"{"));
}
