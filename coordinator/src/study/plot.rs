//! A study's plots: the tornado of the one-at-a-time effects (one panel a point, the inputs in
//! rank order, the low and high value's ΔW as bars with their 95 % intervals), and Morris's μ*
//! against σ.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::analysis::{OatRow, Screening};
use super::plan::Study;

/// The tornado plot.
pub const TORNADO_SVG: &str = "tornado.svg";
/// Morris's μ* against σ.
pub const MORRIS_SVG: &str = "morris.svg";

const LOW: RGBColor = RGBColor(70, 110, 200);
const HIGH: RGBColor = RGBColor(210, 80, 60);
/// The tornado's key band above its panels, px.
const HEADER: u32 = 34;

fn fail(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("{}: cannot draw the plot: {e}", path.display())
}

/// The tornado: `rank` gives the inputs' order, top first.
pub fn tornado(path: &Path, study: &Study, rows: &[OatRow], rank: &[(usize, f64)]) -> anyhow::Result<()> {
    let fail = fail(path);
    let k = rank.len();
    let panels = study.points.len();
    let panel_h = 90 + 34 * k as u32;
    let root = SVGBackend::new(path, (820, HEADER + panel_h * panels as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    // The key in a band of its own above the panels, where no bar can reach it.
    let (header, body) = root.split_vertically(HEADER);
    let key = "bar: the mean ΔW;  line: its 95 % interval;  pale: the interval holds 0";
    header.draw(&Text::new(key, (20, 12), ("sans-serif", 13))).map_err(|e| fail(&e))?;
    for (n, (label, colour)) in [("low value", LOW), ("high value", HIGH)].into_iter().enumerate() {
        let x = 560 + 110 * n as i32;
        header.draw(&Rectangle::new([(x, 12), (x + 14, 22)], colour.filled())).map_err(|e| fail(&e))?;
        header.draw(&Text::new(label, (x + 20, 11), ("sans-serif", 13))).map_err(|e| fail(&e))?;
    }
    // Far enough for every mean and every interval's ends.
    let reach = rows
        .iter()
        .flat_map(|r| [r.effect.dw.mean, r.effect.dw.ci95_low, r.effect.dw.ci95_high])
        .flatten()
        .map(f64::abs)
        .fold(1.0, f64::max)
        * 1.1;
    for (p, area) in body.split_evenly((panels, 1)).iter().enumerate() {
        let at = &study.points[p];
        let title = format!("ΔW at {} rpm, {} thou", at.speed_rpm, at.gauge_thou);
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 17))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(110)
            .build_cartesian_2d(-reach..reach, -0.5..(k as f64 - 0.5))
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(0)
            .x_desc("ΔW = W(value) − W(base), pp")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| fail(&e))?;
        for (row, &(i, _)) in rank.iter().enumerate() {
            let y = (k - 1 - row) as f64;
            for (high, colour, dy) in [(false, LOW, 0.2), (true, HIGH, -0.2)] {
                let Some(r) = rows.iter().find(|r| r.input == i && r.point == p && r.high == high) else { continue };
                let Some(m) = r.effect.dw.mean else { continue };
                let (y0, y1) = (y + dy - 0.17, y + dy + 0.17);
                let fill = if r.effect.resolved() { colour.filled() } else { colour.mix(0.35).filled() };
                chart.draw_series(std::iter::once(Rectangle::new([(0.0, y0), (m, y1)], fill))).map_err(|e| fail(&e))?;
                if let (Some(lo), Some(hi)) = (r.effect.dw.ci95_low, r.effect.dw.ci95_high) {
                    let whisker = vec![(lo, y + dy), (hi, y + dy)];
                    chart.draw_series(LineSeries::new(whisker, BLACK.stroke_width(1))).map_err(|e| fail(&e))?;
                }
            }
            let name = &study.inputs[i].input.name;
            let (px, py) = chart.backend_coord(&(-reach, y));
            let style = ("sans-serif", 14).into_font().color(&BLACK).pos(Pos::new(HPos::Right, VPos::Center));
            area.draw(&Text::new(
                name.to_string(),
                (px - 8 - area.get_base_pixel().0, py - area.get_base_pixel().1),
                style,
            ))
            .map_err(|e| fail(&e))?;
        }
        chart
            .draw_series(LineSeries::new(vec![(0.0, -0.5), (0.0, k as f64 - 0.5)], BLACK.stroke_width(1)))
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

/// μ* against σ, one marker an (input, point), labelled with the input, one colour a point.
pub fn morris(path: &Path, study: &Study, s: &[Vec<Screening>]) -> anyhow::Result<()> {
    let fail = fail(path);
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let top_x = s.iter().flatten().map(|m| finite(m.mu_star)).fold(1.0, f64::max) * 1.15;
    let top_y = s.iter().flatten().map(|m| finite(m.sigma)).fold(1.0, f64::max) * 1.15;
    let root = SVGBackend::new(path, (820, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Morris screening: μ* against σ (pp over each input's range)", ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..top_x, 0.0..top_y)
        .map_err(|e| fail(&e))?;
    chart.configure_mesh().x_desc("μ* = mean |EE|, pp").y_desc("σ = SD of EE, pp").draw().map_err(|e| fail(&e))?;
    for p in 0..study.points.len() {
        let colour = Palette99::pick(p).to_rgba();
        let at = &study.points[p];
        let marks: Vec<(f64, f64, &str)> = s
            .iter()
            .enumerate()
            .filter(|(_, m)| m[p].mu_star.is_finite() && m[p].sigma.is_finite())
            .map(|(i, m)| (m[p].mu_star, m[p].sigma, study.inputs[i].input.name))
            .collect();
        chart
            .draw_series(marks.iter().map(|&(x, y, name)| {
                EmptyElement::at((x, y))
                    + Circle::new((0, 0), 4, colour.filled())
                    + Text::new(name.to_string(), (6, -6), ("sans-serif", 12))
            }))
            .map_err(|e| fail(&e))?
            .label(format!("{} rpm / {} thou", at.speed_rpm, at.gauge_thou))
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, colour.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}
