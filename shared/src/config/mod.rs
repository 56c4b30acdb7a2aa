//! The configuration of a case, as plain data with serde (TOML).
//!
//! One struct per concern — [`Machine`], [`Material`], [`TuftParams`], [`SolverParams`],
//! [`Fidelity`] — every field documented with its unit, its default and where the default comes
//! from: **[P]** the paper, **[C]** classical, **[R]** our reconstruction (docs/model.md's tags).
//! User-facing units (rpm, thou, dtex, degrees) live here and only here; the physics reads SI-ish
//! model units (mm, ms, µg) through the derived quantities of `model`.
//!
//! Unknown fields are errors (serde's `deny_unknown_fields`), out-of-range values too
//! ([`CaseConfig::validate`]); both name the field.

mod fidelity;
mod machine;
mod material;
pub mod overrides;
mod point;
mod range;
mod solver;
mod tuft;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use fidelity::{Fidelity, Hooking, Reductions};
pub use machine::{Machine, GAUGE_RANGE, SPEED_RANGE};
pub use material::{Material, MaterialPreset, MaterialProps};
pub use point::Point;
pub use range::{found as range_found, Range};
pub use tuft::TuftParams;

/// The largest configuration (or sweep) file read, bytes: a configuration is a few hundred bytes.
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Everything a case needs besides its (speed, gauge, tuft, layer).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaseConfig {
    /// The carding machine.
    pub machine: Machine,
    /// The fibre material.
    pub material: Material,
    /// The virtual tuft generator.
    pub tuft: TuftParams,
    /// The LCP solver (`[solver]`: its tolerance, method, Newton iterations, PGS warm-up and time
    /// limit; the rest of the solver's options at their defaults).
    #[serde(with = "solver")]
    pub solver: crate::lcp::SolveOptions,
    /// The fidelity knobs (sub-steps, friction directions, margins, scene reductions).
    pub fidelity: Fidelity,
}

/// A configuration that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {message}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The operating system's message.
        message: String,
    },
    /// Not valid TOML, an unknown field, or a value of the wrong type (toml's message names the
    /// field and the line).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// toml's message.
        message: String,
    },
    /// A file's value outside its range.
    #[error("{}: {source}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The range error, naming the field.
        source: Box<ConfigError>,
    },
    /// A value outside its range.
    #[error("{field}: expected {expected}, found {found}")]
    OutOfRange {
        /// Dotted path of the field, e.g. `machine.taker_in_speed_rpm`.
        field: &'static str,
        /// What was expected.
        expected: String,
        /// The value found.
        found: String,
    },
}

impl CaseConfig {
    /// Parses TOML text (`file` names it in errors) and validates it.
    pub fn from_toml_str(text: &str, file: &Path) -> Result<Self, ConfigError> {
        let cfg: CaseConfig = toml::from_str(text)
            .map_err(|e| ConfigError::Parse { file: file.to_path_buf(), message: e.to_string() })?;
        cfg.validate().map_err(|e| ConfigError::Invalid { file: file.to_path_buf(), source: Box::new(e) })?;
        Ok(cfg)
    }

    /// Reads (at most [`MAX_FILE_BYTES`]) and validates a TOML file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::from_toml_str(&read(path)?, path)
    }

    /// Checks every range; the first violation is returned, naming its field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.machine.validate()?;
        self.material.validate()?;
        self.tuft.validate()?;
        solver::validate(&self.solver)?;
        self.fidelity.validate()
    }
}

/// A configuration file's text (at most [`MAX_FILE_BYTES`]).
fn read(path: &Path) -> Result<String, ConfigError> {
    crate::files::read_text(path, MAX_FILE_BYTES)
        .map_err(|e| ConfigError::Io { file: path.to_path_buf(), message: e.to_string() })
}

/// A section's numeric fields: each one's range and how to read it (`None`: an optional field
/// left unset, which passes).
pub(crate) type Fields<T> = [(Range, fn(&T) -> Option<f64>)];

/// Every numeric field's range, section by section (the README's table).
pub fn ranges() -> Vec<Range> {
    let mut all: Vec<Range> = machine::FIELDS.iter().map(|f| f.0).collect();
    all.extend(material::FIELDS.iter().map(|f| f.0));
    all.extend(tuft::FIELDS.iter().map(|f| f.0));
    all.extend(solver::FIELDS.iter().map(|f| f.0));
    all.extend(fidelity::FIDELITY_FIELDS.iter().map(|f| f.0));
    // A field read several times (the box's three sides) is one row.
    all.dedup();
    all
}

/// Checks each field of a section against its range, in order; the first violation is returned.
pub(crate) fn check_fields<T>(section: &T, fields: &Fields<T>) -> Result<(), ConfigError> {
    fields.iter().try_for_each(|(range, get)| get(section).map_or(Ok(()), |v| range.check(v)))
}

/// `Ok` when `ok` holds, else the out-of-range error for `field`.
pub(crate) fn check(ok: bool, field: &'static str, expected: &str, found: impl ToString) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange { field, expected: expected.to_owned(), found: found.to_string() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<CaseConfig, ConfigError> {
        CaseConfig::from_toml_str(text, Path::new("case.toml"))
    }

    #[test]
    fn an_empty_file_is_the_default() {
        assert_eq!(parse("").unwrap(), CaseConfig::default());
        assert!(CaseConfig::default().validate().is_ok());
    }

    #[test]
    fn fields_override_defaults() {
        let c = parse("[machine]\ntaker_in_speed_rpm = 900.0\ngauge_thou = 16.0\n[material]\npreset = \"cotton\"\n")
            .unwrap();
        assert_eq!(c.machine.taker_in_speed_rpm, 900.0);
        assert_eq!(c.machine.gauge_thou, 16.0);
        assert_eq!(c.material.resolve().friction, 0.5);
        assert_eq!(c.tuft, TuftParams::default());
    }

    #[test]
    fn unknown_fields_are_errors_that_name_the_field_and_file() {
        let e = parse("[machine]\ntaker_in_sped_rpm = 900.0\n").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("case.toml") && msg.contains("taker_in_sped_rpm"), "{msg}");
        let e = parse("[machin]\n").unwrap_err().to_string();
        assert!(e.contains("machin"), "{e}");
    }

    #[test]
    fn out_of_range_values_name_the_file_and_field() {
        let e = parse("[machine]\ntaker_in_speed_rpm = -700.0\n").unwrap_err();
        let ConfigError::Invalid { file, source } = &e else { panic!("{e}") };
        assert_eq!(file, Path::new("case.toml"));
        assert!(matches!(**source, ConfigError::OutOfRange { field: "machine.taker_in_speed_rpm", .. }), "{e}");
        let e = parse("[fidelity]\nfriction_directions = 3\n").unwrap_err();
        assert!(e.to_string().starts_with("case.toml: fidelity.friction_directions"), "{e}");
        let e = parse("[tuft]\nfibres = 0\n").unwrap_err();
        assert!(e.to_string().starts_with("case.toml: tuft.fibres"), "{e}");
        let e = parse("[material]\nfriction = nan\n").unwrap_err();
        assert!(e.to_string().starts_with("case.toml: material.friction"), "{e}");
    }

    /// The values of issue 29 that aborted on allocation or ran without end are refused by name,
    /// with the value and the range.
    #[test]
    fn values_that_would_make_work_unbounded_are_refused() {
        for (text, field, found) in [
            ("[machine]\nlayers = 4294967295\n", "machine.layers", "4294967295"),
            ("[tuft]\nfibres = 4294967295\n", "tuft.fibres", "4294967295"),
            ("[tuft]\nsegment_length_mm = 1e5\n", "tuft.segment_length_mm", "100000"),
            ("[material]\nfriction = 100\n", "material.friction", "100"),
            ("[material]\ndensity_g_cm3 = 1000\n", "material.density_g_cm3", "1000"),
            ("[fidelity]\nsubsteps = 1000000000\n", "fidelity.substeps", "1000000000"),
            ("[machine]\ntaker_in_speed_rpm = 1e300\n", "machine.taker_in_speed_rpm", "1e300"),
            ("[tuft]\nbox_mm = [4.3, 1e9, 0.35]\n", "tuft.box_mm", "1000000000"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.starts_with(&format!("case.toml: {field}: expected ")), "{e}");
            assert!(e.contains(" in ") && e.ends_with(found), "{e}");
        }
    }

    /// Every range is one row of the README's table, so that the documented ranges are the
    /// enforced ones; the default configuration lies inside every range.
    #[test]
    fn every_range_is_in_the_readme_and_holds_the_default() {
        let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md")).unwrap();
        let rows: Vec<String> = ranges().iter().map(Range::doc_row).collect();
        let missing: Vec<&String> = rows.iter().filter(|r| !readme.contains(r.as_str())).collect();
        assert!(missing.is_empty(), "README.md lacks these rows (the table should read):\n{}", rows.join("\n"));
        assert!(CaseConfig::default().validate().is_ok());
    }

    #[test]
    fn wrong_types_are_errors() {
        let e = parse("[machine]\ngauge_thou = \"eight\"\n").unwrap_err().to_string();
        assert!(e.contains("gauge_thou"), "{e}");
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let e = CaseConfig::load(Path::new("/nonexistent/case.toml")).unwrap_err();
        assert!(matches!(e, ConfigError::Io { .. }) && e.to_string().contains("/nonexistent/case.toml"));
    }

    #[test]
    fn the_default_round_trips_through_toml() {
        let text = toml::to_string(&CaseConfig::default()).unwrap();
        assert_eq!(parse(&text).unwrap(), CaseConfig::default());
    }
}
