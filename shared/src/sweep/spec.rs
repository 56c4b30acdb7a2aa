//! The sweep file (TOML): named series and/or a grid of (speed, gauge) points, and overrides of
//! any field of the case configuration. `sweeps/paper.toml` documents the format.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::SweepError;
use crate::config::CaseConfig;

/// The embedded default sweep (the paper's speed and gauge series), as TOML text; the same text
/// as `sweeps/paper.toml`.
pub const DEFAULT_SWEEP_TOML: &str = include_str!("paper.toml");

/// The name errors give the embedded default sweep in place of a file.
pub const DEFAULT_SWEEP_NAME: &str = "(the default sweep)";

/// The series name of grid points.
pub const GRID: &str = "grid";

/// A sweep: the configuration every point starts from, and the points.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The case configuration of every point, before the point sets
    /// `machine.taker_in_speed_rpm` and `machine.gauge_thou` [the defaults].
    #[serde(default)]
    pub config: CaseConfig,
    /// Named series: each varies speed or gauge, the other has one value.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub series: Vec<SeriesSpec>,
    /// Every speed × every gauge; its points belong to the series named [`GRID`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<GridSpec>,
}

/// A named series of points: one parameter varies, the other is fixed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesSpec {
    /// Its name in reports (not empty, unique, not [`GRID`]).
    pub name: String,
    /// Taker-in speeds, rpm (finite, > 0).
    pub speed_rpm: Vec<f64>,
    /// Gauges, thou (finite, > 0).
    pub gauge_thou: Vec<f64>,
}

/// A grid of points: every speed × every gauge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Taker-in speeds, rpm (finite, > 0).
    pub speed_rpm: Vec<f64>,
    /// Gauges, thou (finite, > 0).
    pub gauge_thou: Vec<f64>,
}

fn field_error(file: &Path, field: String, expected: &str, found: impl ToString) -> SweepError {
    SweepError::Field { file: file.to_path_buf(), field, expected: expected.to_string(), found: found.to_string() }
}

/// Checks one list of speeds or gauges: not empty, every value finite and > 0, none twice.
fn check_values(file: &Path, field: &str, values: &[f64]) -> Result<(), SweepError> {
    if values.is_empty() {
        return Err(field_error(file, field.to_string(), "at least one value", "[]"));
    }
    for (i, &v) in values.iter().enumerate() {
        if !(v.is_finite() && v > 0.0) {
            return Err(field_error(file, format!("{field}[{i}]"), "a finite number > 0", v));
        }
        if values[..i].contains(&v) {
            return Err(field_error(file, format!("{field}[{i}]"), "each value once", format!("{v} again")));
        }
    }
    Ok(())
}

impl SweepSpec {
    /// Parses TOML text (`file` names it in errors) and validates it.
    pub fn from_toml_str(text: &str, file: &Path) -> Result<Self, SweepError> {
        let spec: SweepSpec =
            toml::from_str(text).map_err(|e| SweepError::Parse { file: file.to_path_buf(), message: e.to_string() })?;
        spec.validate(file)?;
        Ok(spec)
    }

    /// Reads and validates a sweep file; returns it with its text (for the run folder).
    pub fn load(path: &Path) -> Result<(Self, String), SweepError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SweepError::Io { file: path.to_path_buf(), message: e.to_string() })?;
        Ok((Self::from_toml_str(&text, path)?, text))
    }

    /// The embedded default: the paper's speed series (500–900 rpm at 8 thou) and gauge series
    /// (8–16 thou at 700 rpm), [`DEFAULT_SWEEP_TOML`].
    pub fn default_sweep() -> Self {
        Self::from_toml_str(DEFAULT_SWEEP_TOML, Path::new(DEFAULT_SWEEP_NAME))
            .unwrap_or_else(|e| unreachable!("the embedded default sweep is valid (tested): {e}"))
    }

    /// The sweep as TOML with every field written, defaults included; [`Self::from_toml_str`]
    /// reads it back to an equal sweep.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| unreachable!("a sweep serialises to TOML (tested): {e}"))
    }

    /// Checks the configuration, every series and the grid, and every point's configuration;
    /// the first problem is returned, naming `file` and the field.
    pub fn validate(&self, file: &Path) -> Result<(), SweepError> {
        self.config.validate().map_err(|source| SweepError::Config { file: file.to_path_buf(), source })?;
        if self.series.is_empty() && self.grid.is_none() {
            return Err(field_error(file, "series".into(), "at least one [[series]] or a [grid]", "neither"));
        }
        for (i, s) in self.series.iter().enumerate() {
            let at = |f: &str| format!("series[{i}].{f}");
            if s.name.trim().is_empty() {
                return Err(field_error(file, at("name"), "a name", format!("{:?}", s.name)));
            }
            if s.name == GRID {
                return Err(field_error(file, at("name"), "a name other than \"grid\" (the grid's)", "\"grid\""));
            }
            if self.series[..i].iter().any(|o| o.name == s.name) {
                return Err(field_error(file, at("name"), "a name no other series has", format!("{:?} again", s.name)));
            }
            check_values(file, &at("speed_rpm"), &s.speed_rpm)?;
            check_values(file, &at("gauge_thou"), &s.gauge_thou)?;
            if s.speed_rpm.len() > 1 && s.gauge_thou.len() > 1 {
                return Err(field_error(
                    file,
                    format!("series[{i}]"),
                    "one varying parameter: speed_rpm or gauge_thou with one value (a [grid] runs every speed × every gauge)",
                    format!("{} speeds × {} gauges", s.speed_rpm.len(), s.gauge_thou.len()),
                ));
            }
        }
        if let Some(g) = &self.grid {
            check_values(file, "grid.speed_rpm", &g.speed_rpm)?;
            check_values(file, "grid.gauge_thou", &g.gauge_thou)?;
        }
        for (speed_rpm, gauge_thou) in self.raw_points() {
            self.point_config(speed_rpm, gauge_thou).validate().map_err(|source| SweepError::Point {
                file: file.to_path_buf(),
                speed_rpm,
                gauge_thou,
                source,
            })?;
        }
        Ok(())
    }

    /// The configuration of the point (speed, gauge): [`Self::config`] with those two set.
    pub fn point_config(&self, speed_rpm: f64, gauge_thou: f64) -> CaseConfig {
        let mut cfg = self.config.clone();
        cfg.machine.taker_in_speed_rpm = speed_rpm;
        cfg.machine.gauge_thou = gauge_thou;
        cfg
    }

    /// Every (speed, gauge) of the series then the grid, repeats included.
    fn raw_points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let series = self.series.iter().flat_map(|s| cross(&s.speed_rpm, &s.gauge_thou));
        series.chain(self.grid.iter().flat_map(|g| cross(&g.speed_rpm, &g.gauge_thou)))
    }

    /// Every (speed, gauge, series name), series in file order then the grid.
    pub(super) fn named_points(&self) -> impl Iterator<Item = (f64, f64, &str)> + '_ {
        let series =
            self.series.iter().flat_map(|s| cross(&s.speed_rpm, &s.gauge_thou).map(|(v, g)| (v, g, s.name.as_str())));
        series.chain(self.grid.iter().flat_map(|g| cross(&g.speed_rpm, &g.gauge_thou).map(|(v, g)| (v, g, GRID))))
    }
}

fn cross<'a>(speeds: &'a [f64], gauges: &'a [f64]) -> impl Iterator<Item = (f64, f64)> + 'a {
    speeds.iter().flat_map(move |&v| gauges.iter().map(move |&g| (v, g)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<SweepSpec, SweepError> {
        SweepSpec::from_toml_str(text, Path::new("my.toml"))
    }

    fn message(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn the_default_is_the_papers_two_series() {
        let s = SweepSpec::default_sweep();
        assert_eq!(s.config, CaseConfig::default());
        assert_eq!(s.series.len(), 2);
        assert_eq!((s.series[0].name.as_str(), s.series[1].name.as_str()), ("speed", "gauge"));
        assert_eq!(s.series[0].speed_rpm, [500.0, 600.0, 700.0, 800.0, 900.0]);
        assert_eq!(s.series[0].gauge_thou, [8.0]);
        assert_eq!(s.series[1].speed_rpm, [700.0]);
        assert_eq!(s.series[1].gauge_thou, [8.0, 10.0, 12.0, 14.0, 16.0]);
        assert_eq!(s.grid, None);
    }

    #[test]
    fn the_repository_file_is_the_embedded_default() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sweeps/paper.toml");
        let (spec, text) = SweepSpec::load(&path).unwrap();
        assert_eq!(text, DEFAULT_SWEEP_TOML);
        assert_eq!(spec, SweepSpec::default_sweep());
    }

    #[test]
    fn config_overrides_keep_the_other_defaults() {
        let s = parse(
            "[config.fidelity]\nsubsteps = 2\n[config.tuft]\ntufts = 3\n[grid]\nspeed_rpm = [500, 900]\ngauge_thou = [8.5]\n",
        )
        .unwrap();
        assert_eq!(s.config.fidelity.substeps, 2);
        assert_eq!(s.config.tuft.tufts, 3);
        assert_eq!(s.config.machine, CaseConfig::default().machine);
        assert_eq!(s.grid.as_ref().map(|g| g.speed_rpm.clone()), Some(vec![500.0, 900.0]));
    }

    #[test]
    fn the_resolved_toml_reads_back_equal() {
        let mut s = parse("[config.machine]\nlx_slope = 1.1\n[[series]]\nname = \"a\"\nspeed_rpm = [650.5]\ngauge_thou = [8, 9]\n[grid]\nspeed_rpm = [1e3]\ngauge_thou = [0.1]\n").unwrap();
        s.config.solver.time_limit_s = Some(0.1 + 0.2);
        let text = s.to_toml();
        assert_eq!(parse(&text).unwrap(), s, "{text}");
        let d = SweepSpec::default_sweep();
        assert_eq!(parse(&d.to_toml()).unwrap(), d);
    }

    #[test]
    fn unknown_fields_are_named() {
        let m =
            message("[config.fidelity]\nsubstep = 2\n[[series]]\nname = \"a\"\nspeed_rpm = [1]\ngauge_thou = [1]\n");
        assert!(m.contains("my.toml") && m.contains("substep"), "{m}");
        let m = message("[[series]]\nname = \"a\"\nspeeds = [1]\nspeed_rpm = [1]\ngauge_thou = [1]\n");
        assert!(m.contains("speeds"), "{m}");
        let m = message("[grids]\n");
        assert!(m.contains("grids"), "{m}");
    }

    #[test]
    fn bad_values_name_the_file_field_and_index() {
        let series = |speeds: &str, gauges: &str| {
            format!("[[series]]\nname = \"a\"\nspeed_rpm = [1]\ngauge_thou = [1]\n[[series]]\nname = \"b\"\nspeed_rpm = {speeds}\ngauge_thou = {gauges}\n")
        };
        let m = message(&series("[500, -600]", "[8]"));
        assert!(m.starts_with("my.toml: series[1].speed_rpm[1]: expected a finite number > 0, found -600"), "{m}");
        let m = message(&series("[500]", "[0]"));
        assert!(m.contains("series[1].gauge_thou[0]"), "{m}");
        let m = message(&series("[500, nan]", "[8]"));
        assert!(m.contains("series[1].speed_rpm[1]") && m.contains("NaN"), "{m}");
        let m = message(&series("[500, inf]", "[8]"));
        assert!(m.contains("series[1].speed_rpm[1]"), "{m}");
        let m = message(&series("[]", "[8]"));
        assert!(m.contains("series[1].speed_rpm: expected at least one value"), "{m}");
        let m = message(&series("[500, 500]", "[8]"));
        assert!(m.contains("series[1].speed_rpm[1]: expected each value once"), "{m}");
        let m = message(&series("[500, 600]", "[8, 10]"));
        assert!(m.contains("series[1]: expected one varying parameter"), "{m}");
        let m = message("[grid]\nspeed_rpm = [500]\ngauge_thou = [-8]\n");
        assert!(m.contains("grid.gauge_thou[0]"), "{m}");
        let m = message("[config.fidelity]\nsubsteps = 0\n[grid]\nspeed_rpm = [500]\ngauge_thou = [8]\n");
        assert!(m.starts_with("my.toml: config.fidelity.substeps: expected an integer ≥ 1"), "{m}");
    }

    #[test]
    fn series_names_are_checked() {
        let two = |a: &str, b: &str| {
            format!("[[series]]\nname = \"{a}\"\nspeed_rpm = [1]\ngauge_thou = [1]\n[[series]]\nname = \"{b}\"\nspeed_rpm = [2]\ngauge_thou = [1]\n")
        };
        assert!(message(&two("a", "a")).contains("series[1].name: expected a name no other series has"));
        assert!(message(&two("a", "")).contains("series[1].name"));
        assert!(message(&two("grid", "a")).contains("series[0].name"));
        assert!(parse(&two("a", "b")).is_ok());
    }

    #[test]
    fn an_empty_sweep_is_refused() {
        assert!(message("").contains("at least one [[series]] or a [grid]"));
    }

    #[test]
    fn an_unreadable_file_is_named() {
        let e = SweepSpec::load(Path::new("/nonexistent/sweep.toml")).unwrap_err();
        assert!(
            matches!(e, SweepError::Io { .. }) && e.to_string().starts_with("/nonexistent/sweep.toml: cannot read"),
            "{e}"
        );
    }
}
