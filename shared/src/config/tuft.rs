//! The virtual tuft generator's parameters (MODEL.md §10).

use serde::{Deserialize, Serialize};

use super::{check, positive, ConfigError};

/// How virtual tufts are made.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TuftParams {
    /// Fibres per tuft N_f [200, P].
    pub fibres: u32,
    /// Segments per fibre N_s [3, P].
    pub segments: u32,
    /// Segment length l, mm [1.0, P].
    pub segment_length_mm: f64,
    /// Virtual tufts per parameter point N_T, each from its own seed [10, P].
    pub tufts: u32,
    /// Start-point box (x, y, z), mm [4.3 × 1.2 × 0.35, R].
    pub box_mm: [f64; 3],
    /// von Mises–Fisher concentration κ of the first segment's direction around ±x [3, R].
    pub kappa: f64,
    /// Standard deviation of the bend between consecutive segments, degrees [30, R].
    pub bend_sd_deg: f64,
    /// Base seed; tuft τ uses a seed derived from it and τ [1].
    pub seed: u64,
}

impl Default for TuftParams {
    fn default() -> Self {
        Self {
            fibres: 200,
            segments: 3,
            segment_length_mm: 1.0,
            tufts: 10,
            box_mm: [4.3, 1.2, 0.35],
            kappa: 3.0,
            bend_sd_deg: 30.0,
            seed: 1,
        }
    }
}

impl TuftParams {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check(self.fibres >= 2, "tuft.fibres", "an integer ≥ 2", self.fibres)?;
        check(self.segments >= 1, "tuft.segments", "an integer ≥ 1", self.segments)?;
        positive(self.segment_length_mm, "tuft.segment_length_mm")?;
        check(self.tufts >= 1, "tuft.tufts", "an integer ≥ 1", self.tufts)?;
        for v in self.box_mm {
            positive(v, "tuft.box_mm")?;
        }
        let k = self.kappa;
        check(k.is_finite() && k >= 0.0, "tuft.kappa", "a finite number ≥ 0", k)?;
        let b = self.bend_sd_deg;
        check(b.is_finite() && (0.0..=180.0).contains(&b), "tuft.bend_sd_deg", "a number in [0, 180]", b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documented_defaults() {
        let t = TuftParams::default();
        assert_eq!((t.fibres, t.segments, t.segment_length_mm, t.tufts), (200, 3, 1.0, 10));
        assert_eq!((t.box_mm, t.kappa, t.bend_sd_deg, t.seed), ([4.3, 1.2, 0.35], 3.0, 30.0, 1));
    }
}
