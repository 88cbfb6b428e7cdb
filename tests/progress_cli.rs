//! Progress bars and timing lines of the binary (src/cli/progress.rs): drawn on
//! a terminal only, never on stdout, and nothing at all when stderr is a pipe.

use std::process::Command;

fn plan(envs: &[(&str, &str)], out: &std::path::Path) -> (i32, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_terracover"));
    c.args(["plan", "-o"]).arg(out);
    c.env_remove("TERRACOVER_TIMINGS")
        .env_remove("TERRACOVER_PROGRESS");
    for (k, v) in envs {
        c.env(k, v);
    }
    let o = c.output().expect("run terracover");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn piped_stderr_gets_no_progress_and_timings_only_reach_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        dir.path().join("a.json"),
        dir.path().join("b.json"),
        dir.path().join("c.json"),
    );
    let (code, out, err) = plan(&[], &a);
    assert_eq!(code, 0, "{err}");
    // Bars forced off must change nothing when stderr is not a terminal anyway.
    let (code2, out2, err2) = plan(&[("TERRACOVER_PROGRESS", "never")], &b);
    assert_eq!(code2, 0, "{err2}");
    assert_eq!(err, err2, "stderr differs with bars off");
    assert!(
        !err.contains('\r') && !err.contains("[#") && !err.contains("coverage"),
        "progress output on a pipe: {err:?}"
    );
    let strip = |s: &str, p: &std::path::Path| s.replace(&p.display().to_string(), "OUT");
    assert_eq!(strip(&out, &a), strip(&out2, &b));
    // Timings: one line per stage on stderr; stdout and the plan unchanged.
    let (code3, out3, err3) = plan(&[("TERRACOVER_TIMINGS", "1")], &c);
    assert_eq!(code3, 0, "{err3}");
    assert_eq!(strip(&out, &a), strip(&out3, &c));
    for stage in ["read_DEM", "plan", "analysis", "coverage", "clearance"] {
        assert!(
            err3.lines()
                .any(|l| l.starts_with(&format!("timing {stage} wall "))),
            "no timing line for {stage}: {err3}"
        );
    }
    assert!(!out3.contains("timing "));
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&c).unwrap(),
        "the plan JSON changed with timings on"
    );
}

/// On a pseudo-terminal (util-linux `script`, in Debian's essential set) the
/// bars are drawn, and the summary is still printed.
#[test]
fn a_terminal_gets_progress_bars() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.json");
    let cmd = format!(
        "{} plan -o {}",
        env!("CARGO_BIN_EXE_terracover"),
        out.display()
    );
    let o = Command::new("script")
        .args(["-qefc", &cmd, "/dev/null"])
        .env("TERM", "xterm")
        .env_remove("TERRACOVER_PROGRESS")
        .output()
        .expect("run script (util-linux)");
    let tty = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{tty}");
    // The summary says "coverage" too: look for a counted bar itself (the
    // grid's or the coverage's: a fast stage may end between two redraws,
    // as the coverage did in a CI run, so either shows the bars work).
    assert!(
        (tty.contains("coverage [") || tty.contains("coverage grid [")) && tty.contains(" left)"),
        "no coverage bar drawn: {tty:?}"
    );
    assert!(tty.contains("plan written to"), "{tty:?}");
    // The bars are cleared, and the plan is the same as on a pipe.
    let piped = dir.path().join("q.json");
    let (code, _, err) = plan(&[], &piped);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&piped).unwrap());
}
