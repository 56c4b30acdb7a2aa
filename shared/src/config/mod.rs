//! The configuration of a case, as plain data with serde (TOML).
//!
//! One struct per concern — [`Machine`], [`Material`], [`TuftParams`], [`SolverParams`],
//! [`Fidelity`] — every field documented with its unit, its default and where the default comes
//! from: **[P]** the paper, **[C]** classical, **[R]** our reconstruction (MODEL.md's tags).
//! User-facing units (rpm, thou, dtex, degrees) live here and only here; the physics reads SI-ish
//! model units (mm, ms, µg) through the derived quantities of `model`.
//!
//! Unknown fields are errors (serde's `deny_unknown_fields`), out-of-range values too
//! ([`CaseConfig::validate`]); both name the field.

mod fidelity;
mod machine;
mod material;
mod tuft;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use fidelity::{Fidelity, Reductions, SolverParams};
pub use machine::Machine;
pub use material::{Material, MaterialPreset, MaterialProps};
pub use tuft::TuftParams;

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
    /// The LCP solver.
    pub solver: SolverParams,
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
    /// A value outside its range.
    #[error("{field}: expected {expected}, found {found}")]
    OutOfRange {
        /// Dotted path of the field, e.g. `machine.taker_in_speed_rpm`.
        field: &'static str,
        /// What was expected.
        expected: &'static str,
        /// The value found.
        found: String,
    },
}

impl CaseConfig {
    /// Parses TOML text (`file` names it in errors) and validates it.
    pub fn from_toml_str(text: &str, file: &Path) -> Result<Self, ConfigError> {
        let cfg: CaseConfig = toml::from_str(text)
            .map_err(|e| ConfigError::Parse { file: file.to_path_buf(), message: e.to_string() })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads and validates a TOML file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::Io { file: path.to_path_buf(), message: e.to_string() })?;
        Self::from_toml_str(&text, path)
    }

    /// Checks every range; the first violation is returned, naming its field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.machine.validate()?;
        self.material.validate()?;
        self.tuft.validate()?;
        self.solver.validate()?;
        self.fidelity.validate()
    }
}

/// `Ok` when `ok` holds, else the out-of-range error for `field`.
pub(crate) fn check(
    ok: bool,
    field: &'static str,
    expected: &'static str,
    found: impl ToString,
) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange { field, expected, found: found.to_string() })
    }
}

/// `Ok` when `v` is finite and > 0.
pub(crate) fn positive(v: f64, field: &'static str) -> Result<(), ConfigError> {
    check(v.is_finite() && v > 0.0, field, "a finite number > 0", v)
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
    fn out_of_range_values_name_the_field() {
        let e = parse("[machine]\ntaker_in_speed_rpm = -700.0\n").unwrap_err();
        assert!(matches!(e, ConfigError::OutOfRange { field: "machine.taker_in_speed_rpm", .. }), "{e}");
        let e = parse("[fidelity]\nfriction_directions = 3\n").unwrap_err();
        assert!(e.to_string().starts_with("fidelity.friction_directions"), "{e}");
        let e = parse("[tuft]\nfibres = 0\n").unwrap_err();
        assert!(e.to_string().starts_with("tuft.fibres"), "{e}");
        let e = parse("[material]\nfriction = nan\n").unwrap_err();
        assert!(e.to_string().starts_with("material.friction"), "{e}");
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
