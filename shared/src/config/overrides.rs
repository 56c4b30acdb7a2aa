//! `KEY=VALUE` overrides of a configuration (`--set material.friction=0.35`): a one-at-a-time
//! change to a configuration without writing a file (what a sensitivity study's evaluation is:
//! docs/notes/2026-12-24-study-cost.md). The key is a dotted path, `section.field`. The value is a
//! TOML value. The override is set in the configuration's TOML before it is read, so an unknown
//! key, a value of the wrong type and a value out of its range are refused as a file's would be.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::{CaseConfig, ConfigError};

/// One `KEY=VALUE` override.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The dotted key, e.g. `material.friction`.
    pub key: String,
    /// The value, as TOML.
    pub value: toml::Value,
    /// The text it was read from, for messages.
    pub text: String,
}

impl FromStr for Override {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let expected = "expected KEY=VALUE with a dotted key (section.field, e.g. material.friction=0.35)";
        let (key, value) = s.split_once('=').ok_or_else(|| format!("{s:?}: {expected}"))?;
        let key = key.trim();
        let parts: Vec<&str> = key.split('.').collect();
        if parts.len() < 2
            || parts.iter().any(|p| p.is_empty() || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
        {
            return Err(format!("{s:?}: {expected}"));
        }
        let doc: toml::Table = toml::from_str(&format!("v = {}", value.trim())).map_err(|_| {
            format!("{s:?}: expected a TOML value after '=' (a number, true or false, a quoted string, or an array)")
        })?;
        let value = doc.get("v").cloned().ok_or_else(|| format!("{s:?}: {expected}"))?;
        Ok(Self { key: key.to_owned(), value, text: s.to_owned() })
    }
}

/// The configuration of `path` (the defaults when `None`) with each override set; with none, the
/// file is read as it always is.
pub fn load(path: Option<&Path>, overrides: &[Override]) -> Result<CaseConfig, ConfigError> {
    match (path, overrides.is_empty()) {
        (Some(p), true) => CaseConfig::load(p),
        (None, true) => Ok(CaseConfig::default()),
        (Some(p), false) => apply(&super::read(p)?, p, overrides),
        (None, false) => apply("", Path::new("the defaults"), overrides),
    }
}

/// A configuration with each override set (the last one wins), read and validated as one file:
/// `base` is its TOML (empty for the defaults), `file` names it in messages. The base is checked
/// as it stands first, so that its own faults are reported at its own lines; what is wrong after
/// the overrides are set is reported as the overrides'.
pub fn apply(base: &str, file: &Path, overrides: &[Override]) -> Result<CaseConfig, ConfigError> {
    let as_is = CaseConfig::from_toml_str(base, file)?;
    if overrides.is_empty() {
        return Ok(as_is);
    }
    let sets: Vec<&str> = overrides.iter().map(|o| o.text.as_str()).collect();
    let label = PathBuf::from(format!("{} with --set {}", file.display(), sets.join(" --set ")));
    let parse = |message: String| ConfigError::Parse { file: label.clone(), message };
    let mut doc: toml::Table = toml::from_str(base).map_err(|e| parse(e.to_string()))?;
    for o in overrides {
        let mut parts: Vec<&str> = o.key.split('.').collect();
        let leaf = parts.pop().unwrap_or_default();
        let mut table = &mut doc;
        for part in parts {
            let entry = table.entry(part).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table =
                entry.as_table_mut().ok_or_else(|| parse(format!("{}: {part} is a value, not a section", o.text)))?;
        }
        table.insert(leaf.to_owned(), o.value.clone());
    }
    let text = toml::to_string(&doc).map_err(|e| parse(e.to_string()))?;
    CaseConfig::from_toml_str(&text, &label)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn set(s: &str) -> Override {
        s.parse().unwrap()
    }

    #[test]
    fn an_override_sets_its_field_and_only_it() {
        let base = "[material]\nfriction = 0.3\n";
        let cfg = apply(base, Path::new("a.toml"), &[set("tuft.kappa=6"), set("material.friction = 0.35")]).unwrap();
        let mut expected = CaseConfig::from_toml_str(base, Path::new("a.toml")).unwrap();
        expected.tuft.kappa = 6.0;
        expected.material.friction = Some(0.35);
        assert_eq!(cfg, expected);
        // The last of two overrides of one key wins; no override is the file itself.
        let cfg = apply("", Path::new("defaults"), &[set("tuft.kappa=6"), set("tuft.kappa=2.5")]).unwrap();
        assert_eq!(cfg.tuft.kappa, 2.5);
        assert_eq!(
            apply(base, Path::new("a.toml"), &[]).unwrap(),
            CaseConfig::from_toml_str(base, Path::new("a.toml")).unwrap()
        );
    }

    #[test]
    fn bad_overrides_are_refused_naming_them() {
        for (text, says) in [
            ("material.friction", "KEY=VALUE"),
            ("friction=0.3", "dotted"),
            ("material.friction=", "TOML value"),
            ("a..b=1", "dotted"),
        ] {
            let e = text.parse::<Override>().unwrap_err();
            assert!(e.contains(says) && e.contains(text), "{text}: {e}");
        }
        let unknown = apply("", Path::new("defaults"), &[set("material.frictoin=0.3")]).unwrap_err().to_string();
        assert!(unknown.contains("--set material.frictoin=0.3") && unknown.contains("frictoin"), "{unknown}");
        let range = apply("", Path::new("defaults"), &[set("material.friction=9")]).unwrap_err().to_string();
        assert!(range.contains("material.friction") && range.contains("--set"), "{range}");
        let kind = apply("", Path::new("defaults"), &[set("tuft.kappa=\"high\"")]).unwrap_err().to_string();
        assert!(kind.contains("kappa"), "{kind}");
        // A fault of the file itself is reported at its own line, not at the rewritten text's.
        let own = apply("# a comment\n\n[tuft]\nkappa = \"high\"\n", Path::new("a.toml"), &[set("tuft.fibres=24")])
            .unwrap_err()
            .to_string();
        assert!(own.starts_with("a.toml: ") && own.contains("line 4"), "{own}");
        let not_section =
            apply("[tuft]\nkappa = 3.0\n", Path::new("a.toml"), &[set("tuft.kappa.x=1")]).unwrap_err().to_string();
        assert!(not_section.contains("kappa") && not_section.contains("not a section"), "{not_section}");
    }
}
