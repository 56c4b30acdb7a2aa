//! The fibre material: a preset (polyester, cotton, viscose) with optional overrides.

use serde::{Deserialize, Serialize};

use super::{check_fields, ConfigError, Fields, Range};

/// The materials of docs/model.md §5.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaterialPreset {
    /// Polyester: 1.56 dtex, 1.38 g/cm³, μ 0.25 (low confidence; sweep 0.15–0.35). The paper's
    /// material [P].
    #[default]
    Polyester,
    /// Cotton: 1.65 dtex, 1.52 g/cm³, μ 0.5 (the paper ranks its friction largest).
    Cotton,
    /// Viscose: 1.67 dtex, 1.49 g/cm³, μ 0.3 (the paper ranks its friction small).
    Viscose,
}

/// The resolved material properties, in user-facing units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialProps {
    /// Linear density, dtex (1 dtex = 1 g per 10 km).
    pub dtex: f64,
    /// Density, g/cm³ [C].
    pub density_g_cm3: f64,
    /// Fibre–fibre Coulomb friction coefficient μ.
    pub friction: f64,
}

impl MaterialPreset {
    /// The preset's properties (docs/model.md §5 table).
    pub fn props(self) -> MaterialProps {
        match self {
            MaterialPreset::Polyester => MaterialProps { dtex: 1.56, density_g_cm3: 1.38, friction: 0.25 },
            MaterialPreset::Cotton => MaterialProps { dtex: 1.65, density_g_cm3: 1.52, friction: 0.5 },
            MaterialPreset::Viscose => MaterialProps { dtex: 1.67, density_g_cm3: 1.49, friction: 0.3 },
        }
    }
}

/// The material section: a preset and, optionally, any of its properties overridden.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// The preset [polyester, P].
    pub preset: MaterialPreset,
    /// Overrides the preset's dtex.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dtex: Option<f64>,
    /// Overrides the preset's density, g/cm³.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density_g_cm3: Option<f64>,
    /// Overrides the preset's friction coefficient.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<f64>,
}

impl Material {
    /// The preset with the overrides applied.
    pub fn resolve(&self) -> MaterialProps {
        let p = self.preset.props();
        MaterialProps {
            dtex: self.dtex.unwrap_or(p.dtex),
            density_g_cm3: self.density_g_cm3.unwrap_or(p.density_g_cm3),
            friction: self.friction.unwrap_or(p.friction),
        }
    }

    /// Checks every range (of the preset with its overrides).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields(&self.resolve(), FIELDS)
    }
}

/// The material's numeric fields (as resolved) and their ranges.
pub(super) const FIELDS: &Fields<MaterialProps> = &[
    (Range::real("material.dtex", 0.1, 100.0, "dtex", "textile fibres are 0.5–20 dtex"), |p| Some(p.dtex)),
    (
        Range::real(
            "material.density_g_cm3",
            0.5,
            10.0,
            "g/cm³",
            "polymers 0.9–1.6, glass 2.5, steel 7.9; a fibre's diameter falls with it",
        ),
        |p| Some(p.density_g_cm3),
    ),
    (
        Range::real("material.friction", 0.0, 2.0, "", "fibre–fibre μ is 0.1–0.8; a solve's work grows fast with it"),
        |p| Some(p.friction),
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_model_md_s_table_and_overrides_apply() {
        assert_eq!(Material::default().resolve(), MaterialProps { dtex: 1.56, density_g_cm3: 1.38, friction: 0.25 });
        let m = Material { preset: MaterialPreset::Viscose, friction: Some(0.2), ..Material::default() };
        assert_eq!(m.resolve(), MaterialProps { dtex: 1.67, density_g_cm3: 1.49, friction: 0.2 });
        // The paper's ranking: cotton's friction is the largest, viscose's small.
        let mu = |p: MaterialPreset| p.props().friction;
        assert!(mu(MaterialPreset::Cotton) > mu(MaterialPreset::Viscose));
        assert!(mu(MaterialPreset::Cotton) > mu(MaterialPreset::Polyester));
    }
}
