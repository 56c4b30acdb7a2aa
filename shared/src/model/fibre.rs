//! A fibre's physical properties in model units (docs/model.md §5) [C].
//!
//! λ = dtex × 0.1 µg/mm; d_f = √(4λ / (πρ)) with ρ in µg/mm³ (1 g/cm³ = 1000 µg/mm³);
//! segment mass m = λ l; rod inertia I⊥ = m (l²/12 + r²/4), I∥ = m r²/2.

use crate::config::{CaseConfig, MaterialProps};

/// Derived fibre properties.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FibreProps {
    /// Linear density λ, µg/mm.
    pub linear_density: f64,
    /// Diameter d_f, mm.
    pub diameter: f64,
    /// Segment length l, mm.
    pub segment_length: f64,
    /// Segment mass m, µg.
    pub segment_mass: f64,
    /// Transverse moment of inertia I⊥ of a segment, µg·mm².
    pub inertia_perp: f64,
    /// Axial moment of inertia I∥ of a segment, µg·mm².
    pub inertia_axial: f64,
    /// Fibre–fibre friction coefficient μ.
    pub friction: f64,
}

impl FibreProps {
    /// From a material and the segment length (mm).
    pub fn new(m: &MaterialProps, segment_length: f64) -> Self {
        let linear_density = m.dtex * 0.1;
        let rho = m.density_g_cm3 * 1000.0;
        let diameter = (4.0 * linear_density / (std::f64::consts::PI * rho)).sqrt();
        let r = 0.5 * diameter;
        let segment_mass = linear_density * segment_length;
        Self {
            linear_density,
            diameter,
            segment_length,
            segment_mass,
            inertia_perp: segment_mass * (segment_length * segment_length / 12.0 + r * r / 4.0),
            inertia_axial: segment_mass * r * r / 2.0,
            friction: m.friction,
        }
    }

    /// A case configuration's fibre: its material (preset and overrides) and segment length.
    pub fn of_case(cfg: &CaseConfig) -> Self {
        Self::new(&cfg.material.resolve(), cfg.tuft.segment_length_mm)
    }

    /// Radius r_f, mm.
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
    }

    /// The gap below which two of these fibres touch at the configuration's
    /// `fidelity.touching_tolerance` (in diameters), mm.
    pub fn touching_mm(&self, cfg: &CaseConfig) -> f64 {
        cfg.fidelity.touching_tolerance * self.diameter
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MaterialPreset;

    /// docs/model.md §5: d_f ≈ 12 µm (polyester, viscose), 11.8 µm (cotton); I∥/I⊥ ≈ 2e-4.
    #[test]
    fn diameters_and_inertia_ratio_match_model_md() {
        let d = |p: MaterialPreset| FibreProps::new(&p.props(), 1.0).diameter * 1000.0;
        assert!((d(MaterialPreset::Polyester) - 12.0).abs() < 0.1, "{}", d(MaterialPreset::Polyester));
        assert!((d(MaterialPreset::Cotton) - 11.8).abs() < 0.1, "{}", d(MaterialPreset::Cotton));
        assert!((d(MaterialPreset::Viscose) - 12.0).abs() < 0.1, "{}", d(MaterialPreset::Viscose));
        let f = FibreProps::new(&MaterialPreset::Polyester.props(), 1.0);
        assert!((f.segment_mass - 0.156).abs() < 1e-12);
        let ratio = f.inertia_axial / f.inertia_perp;
        assert!((1e-4..3e-4).contains(&ratio), "{ratio}");
    }
}
