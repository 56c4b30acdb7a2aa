//! Dolan–Moré performance profiles of solver variants over a problem set (Dolan & Moré 2002):
//! ρ(τ) is the share of the problems a variant solved within τ times the fastest variant's time
//! on each. `tuftsweep lcp bench` writes them as CSV and SVG, for the synthetic set and the
//! recorded scenes.

use std::io::Write;
use std::path::Path;

use plotters::prelude::*;

/// The τ at which profiles are tabulated.
pub const TAUS: [f64; 7] = [1.0, 1.5, 2.0, 4.0, 10.0, 100.0, 1000.0];

/// Per variant, the sorted ratios t / t_best of the problems it solved; `times[v][p]` is variant
/// v's time on problem p if it solved it.
pub fn profile(times: &[Vec<Option<f64>>]) -> Vec<Vec<f64>> {
    let problems = times.first().map_or(0, Vec::len);
    let best: Vec<f64> =
        (0..problems).map(|p| times.iter().filter_map(|v| v[p]).fold(f64::INFINITY, f64::min).max(1e-9)).collect();
    times
        .iter()
        .map(|v| {
            let mut r: Vec<f64> =
                v.iter().enumerate().filter_map(|(p, t)| Some(t.as_ref()?.max(1e-9) / best[p])).collect();
            r.sort_by(f64::total_cmp);
            r
        })
        .collect()
}

/// ρ(τ): the share of the `problems` solved within τ × the best time.
pub fn rho(ratios: &[f64], tau: f64, problems: usize) -> f64 {
    ratios.iter().filter(|&&r| r <= tau * (1.0 + 1e-12)).count() as f64 / problems.max(1) as f64
}

/// The profile as CSV: ρ at every τ of [`TAUS`] and at every ratio where it steps.
pub fn write_csv(path: &Path, names: &[&str], profile: &[Vec<f64>], problems: usize) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "variant,tau,solved_share")?;
    for (name, ratios) in names.iter().zip(profile) {
        let mut taus: Vec<f64> = TAUS.to_vec();
        taus.extend(ratios.iter().copied());
        taus.sort_by(f64::total_cmp);
        taus.dedup();
        for tau in taus {
            writeln!(f, "\"{name}\",{tau:e},{:.4}", rho(ratios, tau, problems))?;
        }
    }
    f.flush()
}

/// The profile as an SVG plot: one step line a variant, τ on a log axis.
pub fn plot(path: &Path, names: &[&str], profile: &[Vec<f64>], problems: usize, title: &str) -> anyhow::Result<()> {
    let fail = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: cannot draw the profile: {e}", path.display());
    let top = profile.iter().flatten().copied().fold(10.0, f64::max) * 1.5;
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d((1.0..top).log_scale(), 0.0..1.02)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("τ: time within τ × the fastest variant's on the problem")
        .y_desc("share of problems solved")
        .draw()
        .map_err(|e| fail(&e))?;
    for (v, (name, ratios)) in names.iter().zip(profile).enumerate() {
        let colour = Palette99::pick(v).to_rgba();
        // A step function: up by 1/problems at each ratio.
        let mut pts = vec![(1.0, rho(ratios, 1.0, problems))];
        for &r in ratios {
            let r = r.max(1.0);
            pts.push((r, pts.last().map_or(0.0, |p| p.1)));
            pts.push((r, rho(ratios, r, problems)));
        }
        pts.push((top, rho(ratios, top, problems)));
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The best variant on a problem has ratio 1; an unsolved problem never counts.
    #[test]
    fn ratios_against_the_fastest_and_unsolved_problems_never_count() {
        let times = vec![vec![Some(1.0), Some(4.0), None], vec![Some(2.0), Some(2.0), Some(3.0)]];
        let p = profile(&times);
        assert_eq!(p[0], vec![1.0, 2.0]);
        assert_eq!(p[1], vec![1.0, 1.0, 2.0]);
        assert_eq!(rho(&p[0], 1.0, 3), 1.0 / 3.0);
        assert_eq!(rho(&p[0], 1000.0, 3), 2.0 / 3.0);
        assert_eq!(rho(&p[1], 2.0, 3), 1.0);
    }
}
