//! The sweep file (TOML): named series and/or a grid of (speed, gauge) points, and overrides of
//! any field of the case configuration. `sweeps/paper.toml` documents the format.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::SweepError;
use crate::config::{CaseConfig, Point, Range, GAUGE_RANGE, SPEED_RANGE};

/// The embedded default sweep (the paper's speed and gauge series), as TOML text; the same text
/// as `sweeps/paper.toml`.
pub const DEFAULT_SWEEP_TOML: &str = include_str!("paper.toml");

/// The name errors give the embedded default sweep in place of a file.
pub const DEFAULT_SWEEP_NAME: &str = "(the default sweep)";

/// The series name of grid points.
pub const GRID: &str = "grid";

/// The most parameter points a sweep may list (its series' and grid's points, repeats counted).
pub const MAX_POINTS: u64 = 10_000;

/// The most cases a sweep may have (distinct points × `tuft.tufts` × `machine.layers`): a study
/// larger than that is several sweeps.
pub const MAX_CASES: u64 = 1_000_000;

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

/// Checks one list of speeds or gauges: not empty, not longer than [`MAX_POINTS`], every value in
/// its range, none twice.
fn check_values(file: &Path, field: &str, values: &[f64], range: &Range) -> Result<(), SweepError> {
    if values.is_empty() {
        return Err(field_error(file, field.to_string(), "at least one value", "[]"));
    }
    if values.len() as u64 > MAX_POINTS {
        return Err(field_error(file, field.to_string(), &format!("at most {MAX_POINTS} values"), values.len()));
    }
    for (i, &v) in values.iter().enumerate() {
        if !range.contains(v) {
            return Err(field_error(file, format!("{field}[{i}]"), &range.expected(), crate::config::range_found(v)));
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

    /// Reads (at most [`crate::config::MAX_FILE_BYTES`]) and validates a sweep file; returns it
    /// with its text (for the run folder).
    pub fn load(path: &Path) -> Result<(Self, String), SweepError> {
        let text = crate::files::read_text(path, crate::config::MAX_FILE_BYTES)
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
            check_values(file, &at("speed_rpm"), &s.speed_rpm, &SPEED_RANGE)?;
            check_values(file, &at("gauge_thou"), &s.gauge_thou, &GAUGE_RANGE)?;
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
            check_values(file, "grid.speed_rpm", &g.speed_rpm, &SPEED_RANGE)?;
            check_values(file, "grid.gauge_thou", &g.gauge_thou, &GAUGE_RANGE)?;
        }
        // Sizes before anything is built from them (each list is at most MAX_POINTS long, so the
        // products fit in a u64).
        let lists = self.series.iter().map(|s| (&s.speed_rpm, &s.gauge_thou));
        let listed: u64 = lists
            .chain(self.grid.iter().map(|g| (&g.speed_rpm, &g.gauge_thou)))
            .map(|(v, g)| v.len() as u64 * g.len() as u64)
            .sum();
        if listed > MAX_POINTS {
            let what = format!("at most {MAX_POINTS} parameter points (series and grid together)");
            return Err(field_error(file, "series".into(), &what, format!("{listed} points")));
        }
        let distinct: std::collections::HashSet<(u64, u64)> =
            self.raw_points().map(|p| (p.speed_rpm.to_bits(), p.gauge_thou.to_bits())).collect();
        let points = distinct.len() as u64;
        let cases = points * u64::from(self.config.tuft.tufts) * u64::from(self.config.machine.layers);
        if cases > MAX_CASES {
            return Err(field_error(
                file,
                "config.tuft.tufts × config.machine.layers × points".into(),
                &format!("at most {MAX_CASES} cases (split a larger study into several sweeps)"),
                format!("{} × {} × {points} = {cases} cases", self.config.tuft.tufts, self.config.machine.layers),
            ));
        }
        for p in self.raw_points() {
            self.point_config(p, file)?;
        }
        Ok(())
    }

    /// The configuration of point `at`: [`Self::config`] there (`file` names the sweep in errors).
    pub fn point_config(&self, at: Point, file: &Path) -> Result<CaseConfig, SweepError> {
        self.config.at(at).map_err(|source| SweepError::Point { file: file.to_path_buf(), at, source })
    }

    /// Every point of the series then the grid, repeats included.
    fn raw_points(&self) -> impl Iterator<Item = Point> + '_ {
        let series = self.series.iter().flat_map(|s| cross(&s.speed_rpm, &s.gauge_thou));
        series.chain(self.grid.iter().flat_map(|g| cross(&g.speed_rpm, &g.gauge_thou)))
    }

    /// Every (point, series name), series in file order then the grid.
    pub(super) fn named_points(&self) -> impl Iterator<Item = (Point, &str)> + '_ {
        let series = self.series.iter().flat_map(|s| cross(&s.speed_rpm, &s.gauge_thou).map(|p| (p, s.name.as_str())));
        series.chain(self.grid.iter().flat_map(|g| cross(&g.speed_rpm, &g.gauge_thou).map(|p| (p, GRID))))
    }
}

fn cross<'a>(speeds: &'a [f64], gauges: &'a [f64]) -> impl Iterator<Item = Point> + 'a {
    speeds.iter().flat_map(move |&v| gauges.iter().map(move |&g| Point::new(v, g)))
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
        s.config.solver.time_limit = Some(0.1 + 0.2);
        let text = s.to_toml();
        assert_eq!(parse(&text).unwrap(), s, "{text}");
        let d = SweepSpec::default_sweep();
        assert_eq!(parse(&d.to_toml()).unwrap(), d);
    }

    #[test]
    fn unknown_fields_are_named() {
        let m =
            message("[config.fidelity]\nsubstep = 2\n[[series]]\nname = \"a\"\nspeed_rpm = [600]\ngauge_thou = [10]\n");
        assert!(m.contains("my.toml") && m.contains("substep"), "{m}");
        let m = message("[[series]]\nname = \"a\"\nspeeds = [1]\nspeed_rpm = [600]\ngauge_thou = [10]\n");
        assert!(m.contains("speeds"), "{m}");
        let m = message("[grids]\n");
        assert!(m.contains("grids"), "{m}");
    }

    #[test]
    fn bad_values_name_the_file_field_and_index() {
        let series = |speeds: &str, gauges: &str| {
            format!("[[series]]\nname = \"a\"\nspeed_rpm = [600]\ngauge_thou = [10]\n[[series]]\nname = \"b\"\nspeed_rpm = {speeds}\ngauge_thou = {gauges}\n")
        };
        let m = message(&series("[500, -600]", "[8]"));
        assert!(
            m.starts_with("my.toml: series[1].speed_rpm[1]: expected a number in [10, 5000] rpm, found -600"),
            "{m}"
        );
        let m = message(&series("[500, 1e18]", "[8]"));
        assert!(m.contains("series[1].speed_rpm[1]: expected a number in [10, 5000] rpm, found 1e18"), "{m}");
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
        assert!(m.starts_with("my.toml: config.fidelity.substeps: expected an integer in 1 ..= 1000"), "{m}");
    }

    #[test]
    fn series_names_are_checked() {
        let two = |a: &str, b: &str| {
            format!("[[series]]\nname = \"{a}\"\nspeed_rpm = [600]\ngauge_thou = [10]\n[[series]]\nname = \"{b}\"\nspeed_rpm = [700]\ngauge_thou = [10]\n")
        };
        assert!(message(&two("a", "a")).contains("series[1].name: expected a name no other series has"));
        assert!(message(&two("a", "")).contains("series[1].name"));
        assert!(message(&two("grid", "a")).contains("series[0].name"));
        assert!(parse(&two("a", "b")).is_ok());
    }

    /// A sweep's size is checked before anything is built from it: too many points or cases is
    /// an error naming the fields, found at once (not after minutes of planning).
    #[test]
    fn a_sweep_too_large_is_refused_before_it_is_built() {
        let list = |n: usize, from: f64| {
            let v: Vec<String> = (0..n).map(|i| format!("{}", from + 0.01 * i as f64)).collect();
            format!("[{}]", v.join(", "))
        };
        let start = std::time::Instant::now();
        let m = message(&format!("[grid]\nspeed_rpm = {}\ngauge_thou = {}\n", list(300, 500.0), list(300, 8.0)));
        assert!(m.contains("series: expected at most 10000 parameter points") && m.contains("90000 points"), "{m}");
        let m = message(&format!("[grid]\nspeed_rpm = {}\ngauge_thou = [8]\n", list(10_001, 500.0)));
        assert!(m.contains("grid.speed_rpm: expected at most 10000 values, found 10001"), "{m}");
        let m = message("[config.tuft]\ntufts = 10000\n[config.machine]\nlayers = 1000\n[grid]\nspeed_rpm = [500]\ngauge_thou = [8]\n");
        assert!(m.contains("expected at most 1000000 cases") && m.contains("10000 × 1000 × 1 = 10000000 cases"), "{m}");
        assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
        // Repeated points count once: 1000 points of 10 tufts × 100 layers is the most.
        let ok = format!("[config.machine]\nlayers = 100\n[[series]]\nname = \"a\"\nspeed_rpm = {}\ngauge_thou = [8]\n[[series]]\nname = \"b\"\nspeed_rpm = [500]\ngauge_thou = [8]\n", list(1000, 500.0));
        assert!(parse(&ok).is_ok());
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
