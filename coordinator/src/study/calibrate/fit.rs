//! A calibration's loss and the interval of its fitted inputs.
//!
//! The loss over the measured rows r (each row counts, so replicates weigh as they should) is
//! the RMSE of W_sim(point of r) − W_r, or, when every row gives its `sd`, the RMS of the
//! standardised residuals (W_sim − W_r) / sd_r.
//!
//! The interval is the linearised one of non-linear least squares (Bates & Watts 1988, §2.3):
//! with J the derivatives of each row's W_sim by each input at the fit (central differences on
//! common random numbers), Cov = (Jᵀ Σ⁻¹ J)⁻¹. With `sd` given, Σ_r = sd_r² + SE_sim², the
//! simulated mean's own SE added (with two tufts or more the larger of its cases' and its tufts'
//! as clusters: `sim_se`), and the interval is ±1.96 √Cov_ii; without,
//! Σ = σ² I with σ² = Σ e_r² / (m − k) and the interval uses Student's t on m − k degrees of
//! freedom. It says how well the rows pin the inputs down near the fit; it does not see a second
//! minimum elsewhere.

use nalgebra::DMatrix;

use crate::report::Measured;

/// The simulated mean W at each study point, with its SE over the cases.
#[derive(Clone, Debug, PartialEq)]
pub struct PointMeans {
    /// Mean W over the done cases, %, by study point.
    pub mean: Vec<f64>,
    /// Its SE, pp.
    pub se: Vec<f64>,
}

/// The loss of `sim` against the rows (`point_of[r]` is row r's study point).
pub fn loss(sim: &PointMeans, rows: &[Measured], point_of: &[usize]) -> f64 {
    let weighted = rows.iter().all(|r| r.sd.is_some());
    let sq: f64 = rows
        .iter()
        .zip(point_of)
        .map(|(r, &p)| {
            let e = sim.mean[p] - r.w_percent;
            match (weighted, r.sd) {
                (true, Some(sd)) => (e / sd).powi(2),
                _ => e * e,
            }
        })
        .sum();
    (sq / rows.len().max(1) as f64).sqrt()
}

/// One fitted input's interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// The SE.
    pub se: f64,
    /// The 95 % interval's ends.
    pub low: f64,
    /// Its upper end.
    pub high: f64,
}

/// Why there is no interval.
#[derive(Clone, Debug, PartialEq)]
pub enum NoInterval {
    /// No more rows than inputs, and no `sd` to weigh them by.
    TooFewRows,
    /// JᵀΣ⁻¹J is singular: W does not move with some input near the fit (or two move it alike).
    NotIdentified,
}

/// The intervals of the inputs fitted at `x` (real units) from `jacobian[r][i]` (∂W_sim of row
/// r by input i, real units), the residuals at the fit and the simulated means' SEs by row.
pub fn intervals(
    x: &[f64],
    jacobian: &[Vec<f64>],
    residuals: &[f64],
    sim_se: &[f64],
    rows: &[Measured],
) -> Result<Vec<Interval>, NoInterval> {
    let (m, k) = (rows.len(), x.len());
    let weighted = rows.iter().all(|r| r.sd.is_some());
    if jacobian.iter().flatten().chain(residuals).any(|v| !v.is_finite()) {
        return Err(NoInterval::NotIdentified);
    }
    if !weighted && m <= k {
        return Err(NoInterval::TooFewRows);
    }
    let weight: Vec<f64> = if weighted {
        rows.iter().zip(sim_se).map(|(r, se)| 1.0 / (r.sd.unwrap_or(1.0).powi(2) + se * se)).collect()
    } else {
        vec![1.0; m]
    };
    let j = DMatrix::from_fn(m, k, |r, i| jacobian[r][i]);
    let w = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(weight));
    let info = j.transpose() * &w * &j;
    let scale = if weighted { 1.0 } else { residuals.iter().map(|e| e * e).sum::<f64>() / (m - k) as f64 };
    // Singular, or so close that an input's variance is not a number.
    let cov = info.clone().try_inverse().ok_or(NoInterval::NotIdentified)? * scale;
    let q = if weighted {
        1.959_963_984_540_054
    } else {
        shared::stats::t_quantile(0.975, (m - k) as f64).ok_or(NoInterval::TooFewRows)?
    };
    (0..k)
        .map(|i| {
            let v = cov[(i, i)];
            if !(v.is_finite() && v > 0.0) || info[(i, i)] <= 1e-12 * info.amax().max(f64::MIN_POSITIVE) {
                return Err(NoInterval::NotIdentified);
            }
            let se = v.sqrt();
            Ok(Interval { se, low: x[i] - q * se, high: x[i] + q * se })
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::report::Point;

    fn row(w: f64, sd: Option<f64>) -> Measured {
        Measured { at: Point::new(500.0, 8.0), w_percent: w, sd }
    }

    #[test]
    fn the_loss_is_the_rmse_or_the_rms_of_standardised_residuals() {
        let sim = PointMeans { mean: vec![50.0, 30.0], se: vec![1.0, 1.0] };
        let rows = [row(47.0, None), row(34.0, None), row(50.0, None)];
        assert!((loss(&sim, &rows, &[0, 1, 0]) - (25.0f64 / 3.0).sqrt()).abs() < 1e-12);
        let rows = [row(47.0, Some(3.0)), row(34.0, Some(2.0))];
        assert!((loss(&sim, &rows, &[0, 1]) - (2.5f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_straight_line_fit_gets_the_textbook_interval() {
        // W = a·x at rows x = 1, 2, 3 with residuals e: SE(a) = sqrt(Σe² / (m − 1) / Σx²).
        let jac = vec![vec![1.0], vec![2.0], vec![3.0]];
        let e = [0.5, -1.0, 0.5];
        let rows = [row(1.0, None), row(2.0, None), row(3.0, None)];
        let iv = intervals(&[2.0], &jac, &e, &[0.0; 3], &rows).unwrap();
        let se = (1.5f64 / 2.0 / 14.0).sqrt();
        assert!((iv[0].se - se).abs() < 1e-12);
        let t = shared::stats::t_quantile(0.975, 2.0).unwrap();
        assert!((iv[0].high - (2.0 + t * se)).abs() < 1e-9 && (iv[0].low - (2.0 - t * se)).abs() < 1e-9);
        // Known sd: the simulated SE adds to it.
        let rows = [row(1.0, Some(3.0)), row(2.0, Some(3.0)), row(3.0, Some(3.0))];
        let iv = intervals(&[2.0], &jac, &e, &[4.0; 3], &rows).unwrap();
        assert!((iv[0].se - (25.0f64 / 14.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn an_input_that_moves_nothing_or_too_few_rows_has_no_interval() {
        let rows = [row(1.0, None), row(2.0, None), row(3.0, None)];
        let flat = vec![vec![1.0, 0.0], vec![2.0, 0.0], vec![3.0, 0.0]];
        assert_eq!(intervals(&[1.0, 1.0], &flat, &[0.1, 0.2, 0.3], &[0.0; 3], &rows), Err(NoInterval::NotIdentified));
        let two = [row(1.0, None), row(2.0, None)];
        let jac = vec![vec![1.0, 0.5], vec![2.0, 0.1]];
        assert_eq!(intervals(&[1.0, 1.0], &jac, &[0.1, 0.2], &[0.0; 2], &two), Err(NoInterval::TooFewRows));
    }
}
