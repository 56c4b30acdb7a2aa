//! `--snapshot`: a case's frames drawn as the paper's figures are (fibres as x–y lines, teeth as
//! dots, W in a corner), one panel per tooth step. `draw` does the drawing from plain data; this
//! file turns a case result into that data.

mod draw;

use std::path::Path;

use shared::config::CaseConfig;
use shared::sim::CaseResult;

pub use draw::{write_svg, FibreLine, Frame, Role, Snapshot};

fn role(name: &str) -> Role {
    match name {
        "held" | "gripped" => Role::Gripped,
        "carded" | "withdrawn" => Role::Carded,
        _ => Role::Free,
    }
}

/// Writes the frames of a case (run with frames recorded) to `path`.
pub fn write_case(path: &Path, r: &CaseResult, c: &CaseConfig, tuft: u32, layer: u32) -> anyhow::Result<()> {
    let frames = r
        .frames
        .iter()
        .map(|f| Frame {
            label: format!("step {} · t = {:.3} ms", f.tooth_step, f.time_ms),
            fibres: f
                .fibres
                .iter()
                .zip(&f.roles)
                .map(|(points, name)| FibreLine { points: points.clone(), role: role(name) })
                .collect(),
            teeth: f.teeth.clone(),
        })
        .collect();
    let m = &c.machine;
    let s = Snapshot {
        title: format!(
            "{} rpm, {} thou, tuft {tuft}, layer {layer}: {} tooth columns{}",
            m.taker_in_speed_rpm,
            m.gauge_thou,
            r.tooth_columns,
            if r.carded { String::new() } else { format!(" (not carded: {:?})", r.reason) }
        ),
        frames,
        w_percent: Some(r.w_percent),
        gripping_line_x: 0.0,
    };
    write_svg(path, &s)
}
