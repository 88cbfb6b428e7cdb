//! Times point + normal evaluation of the B-spline surface at scattered points,
//! single-threaded, on the same grid and points as scripts/bench_scipy.py, and
//! prints one JSON line. Used by scripts/bench-vs-scipy.
//!
//! cargo run --release --example eval_throughput -- [grid_n] [points]

use std::time::Instant;

use terracover::surface::Surface;

/// The shared test function and point generator (must match bench_scipy.py).
fn height(i: usize, j: usize) -> f64 {
    let (x, y) = (i as f64, j as f64);
    (x * 0.05).sin() * (y * 0.03).cos() * 50.0 + 0.1 * x
}

fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let n = args.first().copied().unwrap_or(1000);
    let m = args.get(1).copied().unwrap_or(1_000_000);
    let xs: Vec<f64> = (0..n).map(|i| i as f64 * 30.0).collect();
    let ys = xs.clone();
    let mut z = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            z[i * n + j] = height(i, j);
        }
    }
    let s = Surface::from_control(xs, ys, z, [3, 3]).expect("valid grid");
    let mut st = 42u64;
    let uv: Vec<(f64, f64)> = (0..m).map(|_| (lcg(&mut st), lcg(&mut st))).collect();
    let mut best_uv = f64::INFINITY;
    let mut best_xy = f64::INFINITY;
    let mut sink = 0.0;
    let span = 30.0 * (n - 1) as f64;
    for _ in 0..5 {
        let t = Instant::now();
        for &(u, v) in &uv {
            let p = s.eval(u, v);
            let nn = p.normal();
            sink += p.p[2] + nn[0];
        }
        best_uv = best_uv.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        for &(u, v) in &uv {
            if let Some(p) = s.at_xy(u * span, v * span) {
                let nn = p.normal();
                sink += p.p[2] + nn[0];
            }
        }
        best_xy = best_xy.min(t.elapsed().as_secs_f64());
    }
    println!(
        "{{\"grid\": {n}, \"points\": {m}, \"uv_s\": {best_uv:.6}, \"xy_s\": {best_xy:.6}, \"checksum\": {sink:.3}}}"
    );
}
