//! Simulated against measured values, pair by pair: mean absolute error, its relative form,
//! root-mean-square error and the largest deviation.
//!
//! With dᵢ = simᵢ − measᵢ over n pairs:
//! MAE = Σ|dᵢ| / n (in the values' unit: percentage points for W in %),
//! relative MAE = Σ(|dᵢ| / |measᵢ|) / n (a fraction, `None` if a measured value is 0),
//! RMSE = √(Σ dᵢ² / n), and the largest deviation is the dᵢ of largest |dᵢ| (the first such),
//! signed, with its index. Sums run in the order given.

use serde::Serialize;

use super::finite;

/// The pair with the largest absolute deviation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LargestDeviation {
    /// Index of the pair in the input.
    pub index: usize,
    /// sim − meas at that pair (signed: positive when the simulation is above).
    pub deviation: f64,
}

/// Deviation statistics of simulated against measured values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Deviations {
    /// Number of pairs.
    pub n: usize,
    /// Mean absolute error, in the values' unit.
    pub mae: f64,
    /// Mean of |sim − meas| / |meas|; `None` when a measured value is zero.
    pub relative_mae: Option<f64>,
    /// Root-mean-square error, in the values' unit.
    pub rmse: f64,
    /// The largest deviation and where it is.
    pub largest: LargestDeviation,
}

/// The deviation statistics of `sim` against `meas`, pair by pair. `None` when the lengths
/// differ, there are no pairs, or a value or a result is not finite.
pub fn deviations(sim: &[f64], meas: &[f64]) -> Option<Deviations> {
    if sim.len() != meas.len() || sim.is_empty() || sim.iter().chain(meas).any(|v| !v.is_finite()) {
        return None;
    }
    let n = sim.len() as f64;
    let (mut abs, mut rel, mut sq) = (0.0, 0.0, 0.0);
    let mut rel_defined = true;
    let mut largest = LargestDeviation { index: 0, deviation: 0.0 };
    for (i, (&s, &m)) in sim.iter().zip(meas).enumerate() {
        let d = s - m;
        abs += d.abs();
        sq += d * d;
        if m == 0.0 {
            rel_defined = false;
        } else {
            rel += d.abs() / m.abs();
        }
        if i == 0 || d.abs() > largest.deviation.abs() {
            largest = LargestDeviation { index: i, deviation: d };
        }
    }
    Some(Deviations {
        n: sim.len(),
        mae: finite(abs / n)?,
        relative_mae: if rel_defined { finite(rel / n) } else { None },
        rmse: finite((sq / n).sqrt())?,
        largest,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// sim 10, 12, 9, 15 against meas 11, 12, 6, 16: d = −1, 0, 3, −1; MAE = 5/4 = 1.25,
    /// relative = (1/11 + 0 + 3/6 + 1/16)/4 = 0.163352272…, RMSE = √(11/4) = 1.658312…,
    /// largest = +3 at index 2.
    #[test]
    fn hand_computed_deviations() {
        let d = deviations(&[10.0, 12.0, 9.0, 15.0], &[11.0, 12.0, 6.0, 16.0]).expect("defined");
        assert_eq!(d.n, 4);
        assert_eq!(d.mae, 1.25);
        let rel = (1.0 / 11.0 + 0.5 + 1.0 / 16.0) / 4.0;
        assert!((d.relative_mae.expect("no zero measured") - rel).abs() < 1e-15);
        assert!((d.rmse - 2.75_f64.sqrt()).abs() < 1e-15);
        assert_eq!(d.largest, LargestDeviation { index: 2, deviation: 3.0 });
    }

    #[test]
    fn largest_keeps_its_sign_and_edge_cases_are_none() {
        let d = deviations(&[1.0, 2.0], &[1.5, 6.0]).expect("defined");
        assert_eq!(d.largest, LargestDeviation { index: 1, deviation: -4.0 });
        let zero = deviations(&[1.0, 2.0], &[0.0, 2.0]).expect("defined");
        assert_eq!(zero.relative_mae, None);
        assert_eq!(zero.mae, 0.5);
        assert_eq!(deviations(&[], &[]), None);
        assert_eq!(deviations(&[1.0], &[1.0, 2.0]), None);
        assert_eq!(deviations(&[f64::NAN], &[1.0]), None);
    }
}
