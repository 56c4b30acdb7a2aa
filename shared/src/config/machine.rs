//! The carding machine: taker-in, feed roller, feed plate, teeth, the scale-up K.

use serde::{Deserialize, Serialize};

use super::{check_fields, ConfigError, Fields, Range};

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

/// The taker-in speed's range (a sweep's points and `case --speed` are checked against it).
pub const SPEED_RANGE: Range = Range::real(
    "machine.taker_in_speed_rpm",
    10.0,
    5000.0,
    "rpm",
    "taker-ins run at 400–1500 rpm; the tooth columns of a case grow with the speed",
);
/// The gauge's range.
pub const GAUGE_RANGE: Range =
    Range::positive("machine.gauge_thou", 100.0, "thou", "gauges are 7–40 thou; the paper's 8–16");

/// The machine's numeric fields and their ranges.
pub(super) const FIELDS: &Fields<Machine> = &[
    (
        Range::real("machine.taker_in_diameter_mm", 10.0, 1000.0, "mm", "taker-ins are 150–300 mm; the paper's 135"),
        |m| Some(m.taker_in_diameter_mm),
    ),
    (SPEED_RANGE, |m| Some(m.taker_in_speed_rpm)),
    (Range::real("machine.feed_roller_diameter_mm", 5.0, 500.0, "mm", "the paper's 57"), |m| {
        Some(m.feed_roller_diameter_mm)
    }),
    (
        Range::real(
            "machine.feed_roller_speed_rpm",
            0.01,
            100.0,
            "rpm",
            "the paper's 0.8; the tooth columns of a case grow as it falls",
        ),
        |m| Some(m.feed_roller_speed_rpm),
    ),
    (GAUGE_RANGE, |m| Some(m.gauge_thou)),
    (Range::real("machine.plate_angle_deg", 0.0, 80.0, "°", "the paper's 10"), |m| Some(m.plate_angle_deg)),
    (
        Range::real(
            "machine.tooth_pitch_mm",
            0.1,
            20.0,
            "mm",
            "the paper's 0.8; the tooth columns of a case grow as it falls",
        ),
        |m| Some(m.tooth_pitch_mm),
    ),
    (Range::real("machine.column_offset_mm", 0.0, 10.0, "mm", "the paper's 0.5"), |m| Some(m.column_offset_mm)),
    (
        Range::real("machine.tooth_spacing_mm", 0.05, 20.0, "mm", "1.0 [R]; the teeth of a column grow as it falls"),
        |m| Some(m.tooth_spacing_mm),
    ),
    (Range::positive("machine.tip_radius_mm", 1.0, "mm", "0.02 [R]"), |m| Some(m.tip_radius_mm)),
    (
        Range::real(
            "machine.scale_up",
            1.0,
            100_000.0,
            "",
            "the paper's 500; at 1 a case is about 3 000 tooth columns",
        ),
        |m| Some(m.scale_up),
    ),
    (Range::positive("machine.gripping_distance_mm", 100.0, "mm", "3 [R]"), |m| Some(m.gripping_distance_mm)),
    (Range::positive("machine.lx_slope", 100.0, "", "1 / cos β [R]"), |m| m.lx_slope),
    (Range::positive("machine.lap_thickness_mm", 100.0, "mm", "the paper's 1"), |m| Some(m.lap_thickness_mm)),
    (Range::int("machine.layers", 1, 1000, "", "the paper's 50"), |m| Some(f64::from(m.layers))),
];

impl Machine {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields(self, FIELDS)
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
