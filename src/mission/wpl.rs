//! QGC WPL 110 `.waypoints`: tab-separated, home as row 0, 8+ decimals.
//! The format has no comment line, so the frame and datum go to the CLI only.

use super::items::MissionItem;

/// `{}` of an f32 is its shortest round-trip decimal: reading it back as f32
/// gives the same bits.
fn f(v: f32) -> String {
    format!("{v}")
}

/// The file text of one mission part.
pub fn write(items: &[MissionItem]) -> String {
    let mut o = String::from("QGC WPL 110\n");
    for it in items {
        let (p5, p6) = it.param5_6();
        let [p1, p2, p3, p4] = it.params;
        o.push_str(&format!(
            "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.8}\t{:.8}\t{}\t{}\n",
            it.seq,
            it.current,
            it.frame,
            it.command,
            f(p1),
            f(p2),
            f(p3),
            f(p4),
            p5,
            p6,
            f(it.z),
            it.autocontinue
        ));
    }
    o
}
