//! The carding machine: taker-in, feed roller, feed plate, teeth, the scale-up K.

use serde::{Deserialize, Serialize};

use super::{check, positive, ConfigError};

/// The machine, in user-facing units. Defaults: the paper's machine at its shared parameter
/// point (700 rpm, 8 thou).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Machine {
    /// Taker-in diameter D_t, mm [135, P].
    pub taker_in_diameter_mm: f64,
    /// Taker-in speed N_t, rpm [700, P: the speed series is 500–900].
    pub taker_in_speed_rpm: f64,
    /// Feed-roller diameter D_f, mm [57, P].
    pub feed_roller_diameter_mm: f64,
    /// Feed-roller speed N_fr, rpm [0.8, P].
    pub feed_roller_speed_rpm: f64,
    /// Gauge g between feed plate and taker-in, thou [8, P: the gauge series is 8–16].
    pub gauge_thou: f64,
    /// Feed-plate angle β to the vertical, degrees [10, P].
    pub plate_angle_deg: f64,
    /// Tooth pitch p_x along x, mm [0.8, P].
    pub tooth_pitch_mm: f64,
    /// y offset Δy between adjacent tooth columns, mm [0.5, P].
    pub column_offset_mm: f64,
    /// Tooth spacing p_y along y within a column, mm [1.0 = 2Δy, R].
    pub tooth_spacing_mm: f64,
    /// Tooth-tip capture radius r_tip, mm [0.02, R].
    pub tip_radius_mm: f64,
    /// Time-interval scale-up K between teeth [500, P].
    pub scale_up: f64,
    /// Gripping distance L_A at the lowest carded layer, mm [3.0, R].
    pub gripping_distance_mm: f64,
    /// Slope k_β of L_x over layer height; `None` means 1 / cos β [R].
    pub lx_slope: Option<f64>,
    /// Lap thickness d, mm [1.0, P].
    pub lap_thickness_mm: f64,
    /// Layers N_L across the lap [50, P].
    pub layers: u32,
}

impl Default for Machine {
    fn default() -> Self {
        Self {
            taker_in_diameter_mm: 135.0,
            taker_in_speed_rpm: 700.0,
            feed_roller_diameter_mm: 57.0,
            feed_roller_speed_rpm: 0.8,
            gauge_thou: 8.0,
            plate_angle_deg: 10.0,
            tooth_pitch_mm: 0.8,
            column_offset_mm: 0.5,
            tooth_spacing_mm: 1.0,
            tip_radius_mm: 0.02,
            scale_up: 500.0,
            gripping_distance_mm: 3.0,
            lx_slope: None,
            lap_thickness_mm: 1.0,
            layers: 50,
        }
    }
}

impl Machine {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive(self.taker_in_diameter_mm, "machine.taker_in_diameter_mm")?;
        positive(self.taker_in_speed_rpm, "machine.taker_in_speed_rpm")?;
        positive(self.feed_roller_diameter_mm, "machine.feed_roller_diameter_mm")?;
        positive(self.feed_roller_speed_rpm, "machine.feed_roller_speed_rpm")?;
        positive(self.gauge_thou, "machine.gauge_thou")?;
        let b = self.plate_angle_deg;
        check(b.is_finite() && (0.0..90.0).contains(&b), "machine.plate_angle_deg", "a number in [0, 90)", b)?;
        positive(self.tooth_pitch_mm, "machine.tooth_pitch_mm")?;
        let o = self.column_offset_mm;
        check(o.is_finite() && o >= 0.0, "machine.column_offset_mm", "a finite number ≥ 0", o)?;
        positive(self.tooth_spacing_mm, "machine.tooth_spacing_mm")?;
        positive(self.tip_radius_mm, "machine.tip_radius_mm")?;
        let k = self.scale_up;
        check(k.is_finite() && k >= 1.0, "machine.scale_up", "a finite number ≥ 1", k)?;
        positive(self.gripping_distance_mm, "machine.gripping_distance_mm")?;
        if let Some(s) = self.lx_slope {
            positive(s, "machine.lx_slope")?;
        }
        positive(self.lap_thickness_mm, "machine.lap_thickness_mm")?;
        check(self.layers >= 1, "machine.layers", "an integer ≥ 1", self.layers)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The documented defaults are the real ones (rapier's docs drifted from its code).
    #[test]
    fn documented_defaults() {
        let m = Machine::default();
        assert_eq!(
            (m.taker_in_diameter_mm, m.taker_in_speed_rpm, m.feed_roller_diameter_mm, m.feed_roller_speed_rpm),
            (135.0, 700.0, 57.0, 0.8)
        );
        assert_eq!((m.gauge_thou, m.plate_angle_deg, m.tooth_pitch_mm, m.column_offset_mm), (8.0, 10.0, 0.8, 0.5));
        assert_eq!((m.tooth_spacing_mm, m.tip_radius_mm, m.scale_up, m.gripping_distance_mm), (1.0, 0.02, 500.0, 3.0));
        assert_eq!((m.lx_slope, m.lap_thickness_mm, m.layers), (None, 1.0, 50));
    }
}
