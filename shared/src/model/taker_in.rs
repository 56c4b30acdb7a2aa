//! The geometry and timing of one parameter point (docs/model.md §2–§3).
//!
//! Surface speeds [C]: v_t = π D_t N_t / 60, v_f = π D_f N_fr / 60. Layers [P/R]: z_k = k d / N_L.
//! A layer below the gauge is not carded [P]. Gripping distance [R, the paper's eq. (1) is lost]:
//! L_x(z) = L_A − k_β (z − g) for z ≥ g, k_β = 1 / cos β by default. Carding length [P]:
//! L_c = L − L_x. Tooth columns [R, eq. (2)]: n = ⌈L_c / Δx_K⌉, Δx_K = K v_f p_x / v_t. Time scheme B
//! [R]: a tooth step lasts h = p_x / v_t; the gripped points advance Δx_K in it.

use crate::config::Machine;

/// One thou, mm.
pub const THOU_MM: f64 = 0.0254;

/// A parameter point's derived quantities, model units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TakerIn {
    /// Tooth (taker-in surface) speed v_t, mm/ms.
    pub tooth_speed: f64,
    /// Feed (feed-roller surface) speed v_f, mm/ms.
    pub feed_speed: f64,
    /// Feed advance between two tooth columns after the ×K scale-up, Δx_K, mm.
    pub column_advance: f64,
    /// Tooth step h = p_x / v_t, ms.
    pub tooth_step: f64,
    /// Gauge g, mm.
    pub gauge: f64,
    /// Slope k_β of L_x.
    pub lx_slope: f64,
    /// L_A, mm.
    pub gripping_distance: f64,
    /// Lap thickness d, mm.
    pub lap_thickness: f64,
    /// Layers N_L.
    pub layers: u32,
}

/// What a layer's case needs to know before any dynamics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Layer {
    /// Below the gauge: the teeth cannot reach it [P].
    BelowGauge,
    /// The tuft does not reach the teeth: L_c ≤ 0.
    NoCardingLength {
        /// L_x, mm.
        gripping_distance: f64,
    },
    /// Carded.
    Carded {
        /// L_x, mm: the initial carding point x₀.
        gripping_distance: f64,
        /// L_c, mm.
        carding_length: f64,
        /// Tooth columns n.
        columns: u32,
    },
}

impl TakerIn {
    /// The derived quantities of a machine configuration.
    pub fn new(m: &Machine) -> Self {
        let tooth_speed = std::f64::consts::PI * m.taker_in_diameter_mm * m.taker_in_speed_rpm / 60.0 / 1000.0;
        let feed_speed = std::f64::consts::PI * m.feed_roller_diameter_mm * m.feed_roller_speed_rpm / 60.0 / 1000.0;
        let beta = m.plate_angle_deg.to_radians();
        Self {
            tooth_speed,
            feed_speed,
            column_advance: m.scale_up * feed_speed * m.tooth_pitch_mm / tooth_speed,
            tooth_step: m.tooth_pitch_mm / tooth_speed,
            gauge: m.gauge_thou * THOU_MM,
            lx_slope: m.lx_slope.unwrap_or(1.0 / beta.cos()),
            gripping_distance: m.gripping_distance_mm,
            lap_thickness: m.lap_thickness_mm,
            layers: m.layers,
        }
    }

    /// Height z_k of layer k (1-based), mm.
    pub fn layer_height(&self, k: u32) -> f64 {
        f64::from(k) * self.lap_thickness / f64::from(self.layers)
    }

    /// Gripping distance L_x at height z ≥ g, mm.
    pub fn gripping_distance_at(&self, z: f64) -> f64 {
        self.gripping_distance - self.lx_slope * (z - self.gauge)
    }

    /// Classifies layer k of a tuft whose x-extent is `tuft_length` mm.
    pub fn layer(&self, k: u32, tuft_length: f64) -> Layer {
        let z = self.layer_height(k);
        if z < self.gauge {
            return Layer::BelowGauge;
        }
        let lx = self.gripping_distance_at(z);
        let lc = tuft_length - lx;
        if lc <= 0.0 {
            return Layer::NoCardingLength { gripping_distance: lx };
        }
        let columns = (lc / self.column_advance).ceil() as u32;
        Layer::Carded { gripping_distance: lx, carding_length: lc, columns }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(rpm: f64, thou: f64) -> TakerIn {
        TakerIn::new(&Machine { taker_in_speed_rpm: rpm, gauge_thou: thou, ..Machine::default() })
    }

    /// docs/model.md §2–§3's numbers: v_f = 2.388 mm/s, v_t = 4.948 mm/ms and Δx_K = 0.193 mm at 700 rpm.
    #[test]
    fn speeds_and_column_advance_match_model_md() {
        let t = at(700.0, 8.0);
        assert!((t.feed_speed - 2.388e-3).abs() < 5e-7, "{}", t.feed_speed);
        assert!((t.tooth_speed - 4.948).abs() < 5e-4, "{}", t.tooth_speed);
        assert!((t.column_advance - 0.193).abs() < 5e-4, "{}", t.column_advance);
        assert!((t.tooth_step - 0.8 / 4.948).abs() < 1e-4);
        // Δx_K ∝ 1 / N_t.
        assert!((at(500.0, 8.0).column_advance / at(900.0, 8.0).column_advance - 1.8).abs() < 1e-12);
    }

    /// The layer rule [P]: z = 0.32 mm (layer 16 of 50) is carded at 8–12 thou, not at 14 and 16;
    /// the top layer at every gauge.
    #[test]
    fn layer_rule() {
        for (thou, carded) in [(8.0, true), (10.0, true), (12.0, true), (14.0, false), (16.0, false)] {
            let t = at(700.0, thou);
            assert!((t.layer_height(16) - 0.32).abs() < 1e-15);
            assert_eq!(t.layer(16, 4.3) != Layer::BelowGauge, carded, "{thou} thou");
            assert!(matches!(t.layer(50, 4.3), Layer::Carded { .. }), "{thou} thou");
        }
        // 20 % of layers below the gauge at 8 thou, 40 % at 16 thou [P, docs/model.md §3].
        let below = |thou| (1..=50).filter(|&k| at(700.0, thou).layer(k, 4.3) == Layer::BelowGauge).count();
        assert_eq!((below(8.0), below(16.0)), (10, 20));
    }

    /// L_x grows with the gauge and is L_A at the lowest carded height; the top layer is met
    /// closer to the nip.
    #[test]
    fn gripping_distance_shape() {
        let t = at(700.0, 8.0);
        assert!((t.gripping_distance_at(t.gauge) - 3.0).abs() < 1e-15);
        assert!(t.gripping_distance_at(1.0) < t.gripping_distance_at(0.5));
        assert!(at(700.0, 16.0).gripping_distance_at(1.0) > at(700.0, 8.0).gripping_distance_at(1.0));
    }

    /// n over the paper's nine points and all carded layers, for a tuft as long as the default
    /// generator box (4.3 mm; the real L comes from each generated tuft): 5–15, the paper's "5–14".
    #[test]
    fn tooth_columns_over_the_paper_s_points() {
        let points = [
            (500.0, 8.0),
            (600.0, 8.0),
            (700.0, 8.0),
            (800.0, 8.0),
            (900.0, 8.0),
            (700.0, 10.0),
            (700.0, 12.0),
            (700.0, 14.0),
            (700.0, 16.0),
        ];
        let mut all = Vec::new();
        for (rpm, thou) in points {
            for k in 1..=50 {
                if let Layer::Carded { columns, .. } = at(rpm, thou).layer(k, 4.3) {
                    all.push(columns);
                }
            }
        }
        let (lo, hi) = (all.iter().min().copied(), all.iter().max().copied());
        assert_eq!((lo, hi), (Some(5), Some(15)));
    }

    #[test]
    fn a_short_tuft_needs_no_carding() {
        let t = at(700.0, 8.0);
        assert!(matches!(t.layer(50, 1.0), Layer::NoCardingLength { .. }));
    }
}
