//! The virtual tuft generator's parameters (docs/model.md §10).

use serde::{Deserialize, Serialize};

use super::{check_fields, ConfigError, Fields, Range};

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
    /// The tuft's box (x, y, z), mm [4.3 × 1.2 × 0.35, R]: every fibre's x-range lies inside
    /// the box's x-range (so the tuft's x-extent L is about the box's length) and its centre of
    /// mass's (y, z) inside the box's y–z cross-section; its ends may leave the box in y and z.
    pub box_mm: [f64; 3],
    /// von Mises–Fisher concentration κ of the first segment's direction around ±x [3, R].
    pub kappa: f64,
    /// Standard deviation of the bend between consecutive segments, degrees [30, R].
    pub bend_sd_deg: f64,
    /// Compaction's gap closing: fibre pairs whose gap after placement is at most this many fibre
    /// diameters are brought to touching by rigid moves of whole fibres, in d_f [2.0, R; sets
    /// the contacts per fibre: measured 5.0–5.6 at 2.0 over tufts 0–9]. 0 turns gap closing off.
    pub closing_gap_diameters: f64,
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
            closing_gap_diameters: 2.0,
            seed: 1,
        }
    }
}

/// Each side of the tuft's box.
const BOX: Range = Range::real("tuft.box_mm", 0.01, 100.0, "mm", "each side; 4.3 × 1.2 × 0.35 [R]");

/// The generator's numeric fields and their ranges.
pub(super) const FIELDS: &Fields<TuftParams> = &[
    (Range::int("tuft.fibres", 2, 5000, "", "the paper's 200"), |t| Some(f64::from(t.fibres))),
    (Range::int("tuft.segments", 1, 20, "", "the paper's 3"), |t| Some(f64::from(t.segments))),
    (Range::real("tuft.segment_length_mm", 0.05, 10.0, "mm", "the paper's 1"), |t| Some(t.segment_length_mm)),
    (Range::int("tuft.tufts", 1, 10_000, "", "the paper's 10"), |t| Some(f64::from(t.tufts))),
    (BOX, |t| Some(t.box_mm[0])),
    (BOX, |t| Some(t.box_mm[1])),
    (BOX, |t| Some(t.box_mm[2])),
    (Range::real("tuft.kappa", 0.0, 1000.0, "", "3 [R]; 1000 is all but straight along x"), |t| Some(t.kappa)),
    (Range::real("tuft.bend_sd_deg", 0.0, 180.0, "°", "30 [R]"), |t| Some(t.bend_sd_deg)),
    (Range::real("tuft.closing_gap_diameters", 0.0, 100.0, "d_f", "2 [R]"), |t| Some(t.closing_gap_diameters)),
];

impl TuftParams {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields(self, FIELDS)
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
        assert_eq!(t.closing_gap_diameters, 2.0);
    }

    #[test]
    fn a_negative_closing_gap_is_refused_by_name() {
        let t = TuftParams { closing_gap_diameters: -1.0, ..TuftParams::default() };
        let e = t.validate().unwrap_err();
        assert!(e.to_string().starts_with("tuft.closing_gap_diameters"), "{e}");
        assert!(TuftParams { closing_gap_diameters: 0.0, ..TuftParams::default() }.validate().is_ok());
    }
}
