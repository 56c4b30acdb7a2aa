//! A parameter point: the taker-in speed and the gauge, the two inputs a sweep varies (the
//! paper's speed and gauge series), and the configuration at one.

use serde::{Deserialize, Serialize};

use super::{CaseConfig, ConfigError};

/// A parameter point (speed, gauge), in the machine's user-facing units.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Taker-in speed N_t, rpm.
    pub speed_rpm: f64,
    /// Gauge g, thou.
    pub gauge_thou: f64,
}

impl Point {
    /// The point (speed, gauge).
    pub const fn new(speed_rpm: f64, gauge_thou: f64) -> Self {
        Self { speed_rpm, gauge_thou }
    }
}

impl CaseConfig {
    /// This configuration at `point`: its machine's speed and gauge set, validated. The one place
    /// a point is applied to a configuration (the sweep's points, a worker's cases, `case`,
    /// `trends`, `bench`).
    pub fn at(&self, point: Point) -> Result<CaseConfig, ConfigError> {
        let mut cfg = self.clone();
        cfg.machine.taker_in_speed_rpm = point.speed_rpm;
        cfg.machine.gauge_thou = point.gauge_thou;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The point this configuration is at.
    pub fn point(&self) -> Point {
        Point::new(self.machine.taker_in_speed_rpm, self.machine.gauge_thou)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_configuration_at_a_point_has_its_speed_and_gauge_and_is_validated() {
        let base = CaseConfig::default();
        let at = base.at(Point::new(900.0, 16.0)).unwrap();
        assert_eq!(at.point(), Point::new(900.0, 16.0));
        assert_eq!(CaseConfig { machine: base.machine, ..at.clone() }, base, "nothing else changes");
        let e = base.at(Point::new(-5.0, 8.0)).unwrap_err();
        assert!(e.to_string().starts_with("machine.taker_in_speed_rpm"), "{e}");
    }
}
