//! Bounded resources: inputs that claim (or are) absurdly large are refused
//! with a clear message, quickly and within a memory bound, by the real
//! binary. Each case is run as a child whose peak resident memory is read from
//! wait4(2). The limits are documented in docs/reliability.md.
#![cfg(unix)]

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What one run cost.
struct Cost {
    code: i32,
    stderr: String,
    rss_mb: f64,
    took: Duration,
}

// The child is reaped by wait4 (for its rusage), not by Child::wait.
#[allow(clippy::zombie_processes)]
fn run(args: &[&str]) -> Cost {
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut err, &mut s).unwrap();
        s
    });
    let mut status = 0;
    // SAFETY: zeroed rusage is a valid out-parameter; the pid is our child,
    // waited exactly once here (never through `child.wait`).
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = child.id() as libc::pid_t;
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    assert_eq!(r, pid, "wait4");
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        -libc::WTERMSIG(status)
    };
    Cost {
        code,
        stderr: reader.join().unwrap(),
        rss_mb: ru.ru_maxrss as f64 / 1024.0,
        took: t0.elapsed(),
    }
}

/// The bound of docs/reliability.md: 100 MB plus twice the input.
fn check(c: &Cost, input_bytes: u64, what: &str, expect: &[&str]) {
    eprintln!(
        "{what}: exit {}, {:.0} MB peak, {:?}: {}",
        c.code,
        c.rss_mb,
        c.took,
        c.stderr.trim()
    );
    assert_eq!(c.code, 2, "{what}: bad input must exit 2: {}", c.stderr);
    for e in expect {
        assert!(c.stderr.contains(e), "{what}: {e:?} not in: {}", c.stderr);
    }
    let bound = 100.0 + 2.0 * input_bytes as f64 / 1e6;
    assert!(
        c.rss_mb <= bound,
        "{what}: {:.0} MB peak over the bound {bound:.0} MB",
        c.rss_mb
    );
    assert!(
        c.took < Duration::from_secs(10),
        "{what}: took {:?}",
        c.took
    );
}

fn path(p: &Path) -> &str {
    p.to_str().expect("UTF-8 temp path")
}

/// A little-endian single-strip GeoTIFF (1 m cells, a tiepoint) claiming
/// `w × h` i16 samples, with `data` bytes of pixels.
fn tiff_claiming(w: u32, h: u32, compression: u16, data: usize) -> Vec<u8> {
    let ifd_end = 8 + 2 + 12 * 12 + 4;
    let (scale_at, tie_at) = (ifd_end, ifd_end + 24);
    let strip_at = tie_at + 48;
    // (tag, type, count, value or offset)
    let entries: [(u16, u16, u32, u32); 12] = [
        (256, 4, 1, w),
        (257, 4, 1, h),
        (258, 3, 1, 16),
        (259, 3, 1, compression as u32),
        (262, 3, 1, 1),
        (273, 4, 1, strip_at),
        (277, 3, 1, 1),
        (278, 4, 1, h),
        (
            279,
            4,
            1,
            (w as u64 * h as u64 * 2).min(u32::MAX as u64) as u32,
        ),
        (339, 3, 1, 2),
        (33550, 12, 3, scale_at),
        (33922, 12, 6, tie_at),
    ];
    let mut b = b"II*\0".to_vec();
    b.extend(8u32.to_le_bytes());
    b.extend((entries.len() as u16).to_le_bytes());
    for (tag, ty, n, v) in entries {
        b.extend(tag.to_le_bytes());
        b.extend(ty.to_le_bytes());
        b.extend(n.to_le_bytes());
        if ty == 3 {
            b.extend((v as u16).to_le_bytes());
            b.extend([0, 0]);
        } else {
            b.extend(v.to_le_bytes());
        }
    }
    b.extend(0u32.to_le_bytes());
    assert_eq!(b.len() as u32, scale_at);
    for v in [1.0f64, 1.0, 0.0, 0.0, 0.0, 0.0, 500_000.0, 3_800_000.0, 0.0] {
        b.extend(v.to_le_bytes());
    }
    assert_eq!(b.len() as u32, strip_at);
    b.resize(b.len() + data, 7);
    b
}

#[test]
fn dem_headers_claiming_huge_rasters_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // 10⁶ × 10⁶ = 10¹² cells.
    let tif = dir.path().join("huge.tif");
    std::fs::write(&tif, tiff_claiming(1_000_000, 1_000_000, 1, 64)).unwrap();
    let c = run(&["plan", "--dem", path(&tif), "-o", "-"]);
    check(
        &c,
        200,
        "TIFF of 10¹² cells",
        &["huge.tif", "exceeds the limit"],
    );

    // Under the cell limit (1.96·10⁸ cells) but a file of a few bytes: refused
    // before the 392 MB of samples it claims are allocated.
    let tif = dir.path().join("short.tif");
    std::fs::write(&tif, tiff_claiming(14_000, 14_000, 1, 64)).unwrap();
    let c = run(&["plan", "--dem", path(&tif), "-o", "-"]);
    check(
        &c,
        200,
        "TIFF of 1.96·10⁸ cells in 300 bytes",
        &[
            "short.tif",
            "14000×14000 uncompressed 16-bit samples",
            "truncated",
        ],
    );

    let asc = dir.path().join("huge.asc");
    std::fs::write(
        &asc,
        "ncols 1000000\nnrows 1000000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3 4\n",
    )
    .unwrap();
    let c = run(&["plan", "--dem", path(&asc), "-o", "-"]);
    check(
        &c,
        100,
        "ASC of 10¹² cells",
        &["huge.asc", "exceeds the limit"],
    );
}

#[test]
fn huge_survey_areas_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // A ring of 25 000 vertices (1 MB): over the vertex limit.
    let kml = dir.path().join("many.kml");
    let mut coords = String::new();
    for i in 0..25_000 {
        let a = i as f64 / 25_000.0 * std::f64::consts::TAU;
        coords.push_str(&format!(
            "{:.7},{:.7},0 ",
            -118.27 + 0.01 * a.cos(),
            34.37 + 0.01 * a.sin()
        ));
    }
    let text = format!(
        "<kml><Placemark><Polygon><outerBoundaryIs><LinearRing><coordinates>{coords}\
         </coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></kml>"
    );
    std::fs::write(&kml, &text).unwrap();
    let c = run(&["plan", "--area", path(&kml), "-o", "-"]);
    check(
        &c,
        text.len() as u64,
        "KML of 25 000 vertices",
        &["many.kml", "more than 1000 vertices", "simplify"],
    );

    // The size 10⁸ vertices take ("x,y " ≥ 4 bytes each): a sparse file,
    // refused by its length without being read.
    let big = dir.path().join("big.kml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(400_000_000).unwrap();
    let c = run(&["plan", "--area", path(&big), "-o", "-"]);
    check(&c, 0, "KML of 400 MB", &["big.kml", "limit 64 MiB"]);

    // 1.1·10⁶ XML nodes in 4.4 MB: over roxmltree's node limit.
    let nodes = dir.path().join("nodes.kml");
    let text = format!("<kml>{}</kml>", "<a/>".repeat(1_100_000));
    std::fs::write(&nodes, &text).unwrap();
    let c = run(&["plan", "--area", path(&nodes), "-o", "-"]);
    check(
        &c,
        text.len() as u64,
        "KML of 1.1·10⁶ nodes",
        &["nodes.kml", "more than 1000000 XML nodes"],
    );

    // A CSV of 30 000 vertices.
    let csv = dir.path().join("many.csv");
    let text: String = (0..30_000).map(|i| format!("{i},{}\n", i % 7)).collect();
    std::fs::write(&csv, &text).unwrap();
    let c = run(&["plan", "--area", path(&csv), "-o", "-"]);
    check(
        &c,
        text.len() as u64,
        "CSV of 30 000 vertices",
        &["many.csv", "more than 1000 vertices"],
    );
}

#[test]
fn area_vertex_limit_is_exact() {
    use terracover::geo::area_file::{parse_area, MAX_VERTICES};
    use terracover::geo::crs::Crs;
    let ring = |n: usize| -> String {
        (0..n)
            .map(|i| {
                let a = i as f64 / n as f64 * std::f64::consts::TAU;
                format!("{:.3},{:.3}\n", 500.0 * a.cos(), 500.0 * a.sin())
            })
            .collect()
    };
    let p = parse_area(&ring(MAX_VERTICES), "csv", "ok.csv", &Crs::Local).unwrap();
    assert_eq!(p.pts.len(), MAX_VERTICES);
    let e = parse_area(&ring(MAX_VERTICES + 1), "csv", "big.csv", &Crs::Local)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("big.csv") && e.contains("more than 1000 vertices"),
        "{e}"
    );
}

#[test]
fn json_nested_100000_deep_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let deep = format!(
        "{{\"format\":\"terracover-plan\",\"version\":1,\"extra\":{}{}}}",
        "[".repeat(100_000),
        "]".repeat(100_000)
    );
    let plan = dir.path().join("deep.json");
    std::fs::write(&plan, &deep).unwrap();
    let c = run(&[
        "export",
        "--plan",
        path(&plan),
        "--format",
        "csv",
        "-o",
        "-",
    ]);
    // An unknown member is skipped without recursion (serde_json), so the
    // plan is refused for what it lacks.
    check(
        &c,
        deep.len() as u64,
        "plan JSON 10⁵ deep",
        &["plan file", "deep.json", "missing field"],
    );
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    std::fs::write(&plan, &deep).unwrap();
    let c = run(&[
        "export",
        "--plan",
        path(&plan),
        "--format",
        "csv",
        "-o",
        "-",
    ]);
    check(
        &c,
        deep.len() as u64,
        "plan JSON 10⁵ deep at the top",
        &["plan file", "deep.json", "invalid type"],
    );

    let area = dir.path().join("deep.geojson");
    let deep = format!(
        "{}{}",
        "{\"type\":\"Feature\",\"geometry\":".repeat(100_000),
        "}".repeat(100_000)
    );
    std::fs::write(&area, &deep).unwrap();
    let c = run(&["plan", "--area", path(&area), "-o", "-"]);
    check(
        &c,
        deep.len() as u64,
        "GeoJSON 10⁵ deep",
        &["deep.geojson", "recursion limit"],
    );
}
