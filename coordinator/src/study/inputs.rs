//! The inputs a study varies: each is named (`mu`) and is a field of the case configuration
//! (`material.friction`), with a default range around the base configuration's value.
//!
//! A default range is a pair of factors of the base value (×0.8 and ×1.2 for μ), so that it stays
//! around the base whatever the sweep sets. Nothing in ../shared gives measured ranges for these
//! [R] inputs; the factors are our choice and are documented in the README's study section.
//! `--range NAME=LO,HI` replaces them with absolute values.

use shared::config::overrides::Override;
use shared::config::{ranges, CaseConfig};

/// One input a study can vary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Input {
    /// Its short name (`--params`).
    pub name: &'static str,
    /// The configuration field it sets (`box` sets the y and z sides of `tuft.box_mm`).
    pub key: &'static str,
    /// The default low and high values as factors of the base value.
    pub factors: (f64, f64),
    /// What it is and why that range.
    pub doc: &'static str,
}

/// Every input a study knows, in the order tables list them: the seven first.
pub const INPUTS: [Input; 11] = [
    Input { name: "mu", key: "material.friction", factors: (0.8, 1.2), doc: "fibre–fibre friction μ; ±20 %" },
    Input { name: "kappa", key: "tuft.kappa", factors: (0.5, 2.0), doc: "orientation concentration κ; ½× and 2×" },
    Input { name: "fibres", key: "tuft.fibres", factors: (0.75, 1.25), doc: "fibres per tuft; ±25 %" },
    Input {
        name: "box",
        key: "tuft.box_mm",
        factors: (0.8, 1.25),
        doc: "the box's y and z sides × the value (its length kept), so the density × 1/value²",
    },
    Input {
        name: "K", key: "machine.scale_up", factors: (0.5, 2.0), doc: "time scale-up K between teeth; ½× and 2×"
    },
    Input {
        name: "grip",
        key: "machine.gripping_distance_mm",
        factors: (2.0 / 3.0, 4.0 / 3.0),
        doc: "gripping distance L_A; ±⅓",
    },
    Input {
        name: "lx_slope",
        key: "machine.lx_slope",
        factors: (0.5, 1.5),
        doc: "slope k_β of L_x over layer height (base 1/cos β); ±50 %",
    },
    Input { name: "bend", key: "tuft.bend_sd_deg", factors: (2.0 / 3.0, 4.0 / 3.0), doc: "SD of the bend; ±⅓" },
    Input {
        name: "gap",
        key: "tuft.closing_gap_diameters",
        factors: (0.5, 1.5),
        doc: "compaction's closing gap (sets the contacts per fibre); ±50 %",
    },
    Input {
        name: "tooth_spacing",
        key: "machine.tooth_spacing_mm",
        factors: (0.8, 1.25),
        doc: "tooth spacing p_y in a column; ×0.8 and ×1.25",
    },
    Input {
        name: "tip_radius",
        key: "machine.tip_radius_mm",
        factors: (0.5, 2.0),
        doc: "tooth-tip capture radius; ½× and 2×",
    },
];

/// The input named `name` (its short name or its key).
pub fn find(name: &str) -> Result<&'static Input, String> {
    INPUTS.iter().find(|i| i.name == name || i.key == name).ok_or_else(|| {
        let names: Vec<&str> = INPUTS.iter().map(|i| i.name).collect();
        format!("{name:?} is not an input a study can vary: expected one of {}", names.join(", "))
    })
}

impl Input {
    /// Its value in `cfg` (the factor 1 for `box`).
    pub fn base(&self, cfg: &CaseConfig) -> f64 {
        let (m, t) = (&cfg.machine, &cfg.tuft);
        match self.name {
            "mu" => cfg.material.resolve().friction,
            "kappa" => t.kappa,
            "fibres" => f64::from(t.fibres),
            "box" => 1.0,
            "K" => m.scale_up,
            "grip" => m.gripping_distance_mm,
            "lx_slope" => shared::model::TakerIn::new(m).lx_slope,
            "bend" => t.bend_sd_deg,
            "gap" => t.closing_gap_diameters,
            "tooth_spacing" => m.tooth_spacing_mm,
            "tip_radius" => m.tip_radius_mm,
            other => unreachable!("every input of INPUTS has a base: {other}"),
        }
    }

    /// Whole numbers only.
    pub fn integer(&self) -> bool {
        self.name == "fibres"
    }

    /// The value as the study uses it: rounded for an integer input, to 12 significant digits
    /// otherwise (so that a value written in the study's files reads back the same).
    pub fn round(&self, v: f64) -> f64 {
        if self.integer() {
            v.round()
        } else {
            format!("{v:.12e}").parse().unwrap_or(v)
        }
    }

    /// The allowed values of its field (`box`: a factor that keeps every side in its range).
    pub fn check(&self, v: f64, cfg: &CaseConfig) -> Result<(), String> {
        let range = ranges().into_iter().find(|r| r.name == self.key);
        let (value, what) = match self.name {
            "box" => {
                let b = cfg.tuft.box_mm;
                let worst = if v < 1.0 { b[1].min(b[2]) * v } else { b[1].max(b[2]) * v };
                (worst, format!("{}: the factor {v} makes a side {worst} mm", self.name))
            }
            _ => (v, format!("{} ({}) = {v}", self.name, self.key)),
        };
        match range {
            Some(r) if !r.contains(value) => Err(format!("{what}: expected {}", r.expected())),
            _ if !v.is_finite() || (self.name == "box" && v <= 0.0) => {
                Err(format!("{what}: expected a finite value > 0"))
            }
            _ => Ok(()),
        }
    }

    /// The configuration overrides that set it to `v` in `cfg`.
    pub fn overrides(&self, v: f64, cfg: &CaseConfig) -> Vec<Override> {
        let text = match self.name {
            "box" => {
                let b = cfg.tuft.box_mm;
                format!("{}=[{:e}, {:e}, {:e}]", self.key, b[0], b[1] * v, b[2] * v)
            }
            "fibres" => format!("{}={}", self.key, v as u64),
            _ => format!("{}={v:e}", self.key),
        };
        vec![text.parse().unwrap_or_else(|e| unreachable!("a study's override is well formed: {e}"))]
    }
}

/// An input with the low and high values a study takes for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ranged {
    /// The input.
    pub input: &'static Input,
    /// Its base value.
    pub base: f64,
    /// Its low value.
    pub low: f64,
    /// Its high value.
    pub high: f64,
}

impl Ranged {
    /// Its line in a study's printed plan.
    pub fn plan_line(&self) -> String {
        format!(
            "input            {:<14} {:<30} {} .. {} .. {}",
            self.input.name,
            self.input.key,
            shown(self.low),
            shown(self.base),
            shown(self.high)
        )
    }
}

/// `v` as a report shows it: six significant digits without trailing zeros, so that the L_x
/// slope's base 1/cos 10° reads 1.01543 (the files keep every digit).
pub fn shown(v: f64) -> String {
    format!("{}", format!("{v:.5e}").parse::<f64>().unwrap_or(v))
}

/// `v` to four significant digits.
fn sig4(v: f64) -> f64 {
    format!("{v:.3e}").parse().unwrap_or(v)
}

/// `--range NAME=LO,HI`, parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct RangeArg {
    /// The input.
    pub input: &'static Input,
    /// Low and high.
    pub low: f64,
    /// High.
    pub high: f64,
}

impl std::str::FromStr for RangeArg {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let expected = "expected NAME=LO,HI (e.g. mu=0.2,0.3)";
        let (name, values) = s.split_once('=').ok_or_else(|| format!("{s:?}: {expected}"))?;
        let input = find(name.trim())?;
        let (lo, hi) = values.split_once(',').ok_or_else(|| format!("{s:?}: {expected}"))?;
        let num = |t: &str| t.trim().parse::<f64>().ok().filter(|v| v.is_finite());
        match (num(lo), num(hi)) {
            (Some(low), Some(high)) if low < high => Ok(Self { input, low, high }),
            (Some(_), Some(_)) => Err(format!("{s:?}: expected LO < HI")),
            _ => Err(format!("{s:?}: {expected}, two finite numbers")),
        }
    }
}

/// The inputs `names` (every input when empty) with their ranges in `cfg`: a `--range` where one
/// is given, the default factors otherwise. Each range must have its low value below the base and
/// its high value above it, both allowed.
pub fn ranged(names: &[String], given: &[RangeArg], cfg: &CaseConfig) -> Result<Vec<Ranged>, String> {
    let inputs: Vec<&'static Input> = if names.is_empty() {
        INPUTS.iter().collect()
    } else {
        names.iter().map(|n| find(n.trim())).collect::<Result<_, _>>()?
    };
    let mut out: Vec<Ranged> = Vec::new();
    for input in inputs {
        if out.iter().any(|r| r.input.name == input.name) {
            return Err(format!("--params: {} is named twice", input.name));
        }
        let base = input.base(cfg);
        let (low, high) = match given.iter().rev().find(|g| g.input.name == input.name) {
            Some(g) => (input.round(g.low), input.round(g.high)),
            // Four significant digits: a default range reads as it is written (0.5077, not
            // 0.5077133059429).
            None => (input.round(sig4(base * input.factors.0)), input.round(sig4(base * input.factors.1))),
        };
        if !(low < base && base < high) {
            return Err(format!(
                "{} ({}): its range {low} .. {high} does not hold its base value {base} strictly inside; give one with \
                 --range {}=LO,HI",
                input.name, input.key, input.name
            ));
        }
        input.check(low, cfg)?;
        input.check(high, cfg)?;
        out.push(Ranged { input, base, low, high });
    }
    if let Some(g) = given.iter().find(|g| !out.iter().any(|r| r.input.name == g.input.name)) {
        return Err(format!("--range {}: that input is not among --params", g.input.name));
    }
    Ok(out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn every_input_sets_its_field_to_the_value_asked() {
        let cfg = CaseConfig::default();
        for input in &INPUTS {
            let base = input.base(&cfg);
            let v = input.round(base * 1.5);
            let set =
                shared::config::overrides::apply("", std::path::Path::new("d"), &input.overrides(v, &cfg)).unwrap();
            assert!((input.base(&set) - if input.name == "box" { 1.0 } else { v }).abs() < 1e-12, "{}", input.name);
            if input.name == "box" {
                assert_eq!(set.tuft.box_mm, [4.3, 1.2 * 1.5, 0.35 * 1.5]);
            }
            assert_ne!(set, cfg, "{} changes the configuration", input.name);
        }
    }

    #[test]
    fn the_readme_lists_every_input_with_its_key() {
        let readme =
            std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md")).unwrap();
        for i in &INPUTS {
            let row = format!("| `{}` | `{}` |", i.name, i.key);
            assert!(readme.contains(&row), "README.md's study table lacks {row}");
        }
    }

    #[test]
    fn ranges_hold_the_base_inside_and_bad_ones_are_named() {
        let cfg = CaseConfig::default();
        let all = ranged(&[], &[], &cfg).unwrap();
        assert_eq!(all.len(), INPUTS.len());
        let mu = all.iter().find(|r| r.input.name == "mu").unwrap();
        assert_eq!((mu.low, mu.base, mu.high), (0.2, 0.25, 0.3));
        let f = all.iter().find(|r| r.input.name == "fibres").unwrap();
        assert_eq!((f.low, f.high), (150.0, 250.0));
        let given = vec!["kappa=1,10".parse::<RangeArg>().unwrap()];
        let k = ranged(&["kappa".into()], &given, &cfg).unwrap();
        assert_eq!((k[0].low, k[0].high), (1.0, 10.0));
        for (names, range, says) in [
            (vec!["muu"], None, "not an input"),
            (vec!["mu", "material.friction"], None, "twice"),
            (vec!["mu"], Some("mu=0.3,0.4"), "strictly inside"),
            (vec!["mu"], Some("kappa=1,10"), "not among"),
            (vec!["fibres"], Some("fibres=100,9000"), "expected an integer"),
        ] {
            let names: Vec<String> = names.into_iter().map(String::from).collect();
            let given: Vec<RangeArg> = range.into_iter().map(|r| r.parse().unwrap()).collect();
            let e = ranged(&names, &given, &cfg).unwrap_err();
            assert!(e.contains(says), "{e}");
        }
        for bad in ["mu", "mu=0.3", "mu=0.3,0.2", "mu=a,b", "mu=nan,1"] {
            assert!(bad.parse::<RangeArg>().is_err(), "{bad}");
        }
    }
}
