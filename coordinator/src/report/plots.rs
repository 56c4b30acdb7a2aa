//! The SVG plots beside `report.md`: mean W with its 95 % interval against speed
//! (`w_vs_speed.svg`) and against gauge (`w_vs_gauge.svg`), measured values drawn as open
//! circles when given. Drawn with `plotters`' SVG backend only (no system fonts: the SVG names a
//! font family and the viewer renders it).
//!
//! Which points: for speed, the points of the series that vary speed; when there is none, every
//! point at the most common gauge (the smaller on a tie). Likewise for gauge. Points are grouped
//! by the other parameter (one line and colour per gauge on the speed plot), and a measured row
//! is drawn when its other parameter matches a group's.

use plotters::prelude::*;

use super::measured::{same, Axis};
use super::{Measured, PointSummary};

/// The plot size, px.
const SIZE: (u32, u32) = (800, 500);
/// Line colours per group.
const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];
/// Width of an error bar's caps, px (the mean's dot has half of it as radius).
const CAP: u32 = 10;
/// Radius of a measured point's circle, px.
const MEASURED_RADIUS: u32 = 6;

/// x (along the axis) and the other parameter of a point.
fn coords(axis: Axis, speed: f64, gauge: f64) -> (f64, f64) {
    if axis == Axis::Gauge {
        (gauge, speed)
    } else {
        (speed, gauge)
    }
}

/// The points plotted along `axis` (see the module documentation).
pub(super) fn select(axis: Axis, points: &[PointSummary]) -> Vec<&PointSummary> {
    let along: Vec<&PointSummary> = points
        .iter()
        .filter(|p| {
            p.point.series.iter().any(|s| {
                let members: Vec<&PointSummary> = points.iter().filter(|q| q.point.series.contains(s)).collect();
                Axis::of(&members) == axis
            })
        })
        .collect();
    if !along.is_empty() {
        return along;
    }
    // The most common value of the other parameter.
    let mut others: Vec<(f64, usize)> = Vec::new();
    for p in points {
        let (_, o) = coords(axis, p.point.at.speed_rpm, p.point.at.gauge_thou);
        match others.iter_mut().find(|(v, _)| same(*v, o)) {
            Some((_, n)) => *n += 1,
            None => others.push((o, 1)),
        }
    }
    others.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.total_cmp(&b.0)));
    let Some(&(common, _)) = others.first() else {
        return Vec::new();
    };
    points.iter().filter(|p| same(coords(axis, p.point.at.speed_rpm, p.point.at.gauge_thou).1, common)).collect()
}

/// A padded range over `values` (±1 around a single value, [0, 1] for none).
fn range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = if hi > lo { 0.08 * (hi - lo) } else { 1.0 };
    (lo - pad)..(hi + pad)
}

fn plot_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow::anyhow!("drawing the plot: {e}")
}

/// Renders the plot of mean W against `axis` (Speed or Gauge) as SVG text.
pub(super) fn render(axis: Axis, points: &[PointSummary], measured: Option<&[Measured]>) -> anyhow::Result<String> {
    let chosen = select(axis, points);
    // Groups by the other parameter, ascending; each group's points ascending along the axis.
    let mut groups: Vec<(f64, Vec<&PointSummary>)> = Vec::new();
    for p in chosen.iter().filter(|p| p.w.mean.is_some()) {
        let (_, o) = coords(axis, p.point.at.speed_rpm, p.point.at.gauge_thou);
        match groups.iter_mut().find(|(v, _)| same(*v, o)) {
            Some((_, g)) => g.push(p),
            None => groups.push((o, vec![p])),
        }
    }
    groups.sort_by(|a, b| a.0.total_cmp(&b.0));
    let x_of = |p: &PointSummary| coords(axis, p.point.at.speed_rpm, p.point.at.gauge_thou).0;
    for (_, g) in &mut groups {
        g.sort_by(|a, b| x_of(a).total_cmp(&x_of(b)));
    }
    let shown_measured: Vec<(usize, f64, f64)> = measured
        .unwrap_or(&[])
        .iter()
        .filter_map(|m| {
            let (x, o) = coords(axis, m.at.speed_rpm, m.at.gauge_thou);
            groups.iter().position(|(v, _)| same(*v, o)).map(|gi| (gi, x, m.w_percent))
        })
        .collect();
    let sims = groups.iter().flat_map(|(_, g)| g.iter());
    let x_range = range(sims.clone().map(|p| x_of(p)).chain(shown_measured.iter().map(|m| m.1)));
    let y_range = range(
        sims.flat_map(|p| [p.w.mean, p.w.ci95_low, p.w.ci95_high].into_iter().flatten())
            .chain(shown_measured.iter().map(|m| m.2)),
    );
    let (what, unit, other_name, other_unit) = match axis {
        Axis::Gauge => ("gauge", "thou", "speed", "rpm"),
        _ => ("taker-in speed", "rpm", "gauge", "thou"),
    };

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let caption =
            if groups.is_empty() { format!("W against {what} (no data)") } else { format!("W against {what}") };
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(x_range, y_range)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(format!("{what} ({unit})"))
            .y_desc("W (%), mean ± 95 % interval")
            .draw()
            .map_err(plot_err)?;
        for (gi, (_, g)) in groups.iter().enumerate() {
            let colour = COLOURS[gi % COLOURS.len()];
            let line: Vec<(f64, f64)> = g.iter().filter_map(|p| p.w.mean.map(|m| (x_of(p), m))).collect();
            chart.draw_series(LineSeries::new(line, colour.stroke_width(2))).map_err(plot_err)?;
            for p in g {
                let (x, Some(mean)) = (x_of(p), p.w.mean) else { continue };
                match (p.w.ci95_low, p.w.ci95_high) {
                    (Some(lo), Some(hi)) => chart
                        .draw_series(std::iter::once(ErrorBar::new_vertical(x, lo, mean, hi, colour.filled(), CAP)))
                        .map_err(plot_err)?,
                    _ => chart
                        .draw_series(std::iter::once(Circle::new((x, mean), CAP / 2, colour.filled())))
                        .map_err(plot_err)?,
                };
            }
        }
        chart
            .draw_series(
                shown_measured.iter().map(|&(gi, x, w)| {
                    Circle::new((x, w), MEASURED_RADIUS, COLOURS[gi % COLOURS.len()].stroke_width(2))
                }),
            )
            .map_err(plot_err)?;
        let note = if shown_measured.is_empty() {
            "filled: simulated mean, bars: 95 % interval".to_string()
        } else {
            "filled: simulated mean, bars: 95 % interval; open: measured".to_string()
        };
        // The groups in colour order (a legend without plotters' font-dependent legend box).
        let legend: Vec<String> = groups.iter().map(|(o, _)| format!("{other_name} {o} {other_unit}")).collect();
        root.draw(&Text::new(
            format!("{note}   [{}]", legend.join(", ")),
            (80, SIZE.1 as i32 - 14),
            ("sans-serif", 13),
        ))
        .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
