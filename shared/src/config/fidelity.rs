//! The fidelity knobs of docs/model.md §8.

use serde::{Deserialize, Serialize};

use super::{check, check_fields, ConfigError, Fields, Range};

/// The "model only what the scene needs" rules (docs/model.md §8); each can be switched off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Reductions {
    /// Layers below the gauge need no dynamics [true, P]; off, they run with no tooth column.
    pub skip_unreachable_layers: bool,
    /// Fibres that left with a tooth and touch nothing leave the problem [true, R]: a carded
    /// fibre clear ahead (in x) of every other fibre then moves rigidly with its tooth and is
    /// kinematic (`sim::roles`' `Withdrawn`), so its whipping no longer shortens the steps.
    pub drop_withdrawn_fibres: bool,
    /// Contact islands are solved separately [true, C].
    pub split_islands: bool,
    /// Islands with no relative motion (all fibres with the feed, none carded) are not solved
    /// [true, R].
    pub skip_static_islands: bool,
    /// Contacts are culled by a broad phase sized to the step's motion [true, C]: a Verlet list
    /// over a uniform grid hands the narrow phase only the segment pairs that can be within the
    /// step's margin. Off, every pair goes to the narrow phase: the same contacts, at brute
    /// force's cost (a test checks that the answer is the same to the bit).
    pub broad_phase: bool,
}

impl Default for Reductions {
    fn default() -> Self {
        Self {
            skip_unreachable_layers: true,
            drop_withdrawn_fibres: true,
            split_islands: true,
            skip_static_islands: true,
            broad_phase: true,
        }
    }
}

/// Which pose of a segment a tooth's path is tested against for hooking (docs/model.md §4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Hooking {
    /// The segment's pose at the start of the step [P: the paper's test, per sub-step]: a segment
    /// moving along with a tooth is tested as if it stood still, so the test is first order in
    /// the segment's travel over the step.
    #[default]
    Start,
    /// The tooth's path relative to the segment: the segment moves by its centre's velocity at
    /// the start of the step times the step [R, issue 32: the step's own motion enters the test].
    Swept,
}

impl Hooking {
    /// The paper's test (the default).
    pub fn is_start(&self) -> bool {
        *self == Hooking::Start
    }
}

/// True for exactly 0 (a knob at its default "off", left out of the written configuration).
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The fidelity knobs: what the work–precision study varies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Fidelity {
    /// Sub-steps N_sub per tooth step [8, R: to be chosen from the work–precision front].
    pub substeps: u32,
    /// Friction directions n_d of the polyhedral cone [4, C; 8 is the finer option].
    pub friction_directions: u32,
    /// Speculative-contact margin: pairs with gap ≤ this are looked at (and enter the LCP when
    /// they would close), mm [0.1, R: about one sub-step's travel of a carded point, 0.8 mm / 8].
    /// A sub-step split into k steps uses this / k per step, or what two of the fastest points
    /// can close in the step if that is more.
    pub contact_margin_mm: f64,
    /// Baumgarte drift correction γ_B of the joints [0.2, R] (grips and cards close their whole
    /// error in a step, at a bounded speed: docs/model.md §6).
    pub baumgarte: f64,
    /// Two fibres touch when some segment pair has gap ≤ this × d_f [0.05, P].
    pub touching_tolerance: f64,
    /// Largest turn of a segment in one step, rad [0.00375, R: where mean W settles,
    /// docs/decisions.md]: a sub-step is split into equal steps so that none turns more (carded
    /// fibres whip about their hook at up to ~100 rad/ms).
    pub max_rotation_rad: f64,
    /// Steps at most per sub-step [512, R]: with the rotation limit, the cap holds up to a spin
    /// of 512 × 0.00375 rad per sub-step (about 68 rad/ms at 500 rpm).
    pub max_splits: u32,
    /// Compliance of grips and cards, as a fraction of a segment's inverse mass [0.01, R]: the
    /// anchored point yields like a body 100 times a segment's mass, so that two anchored fibres
    /// pressed together cannot make the contact LCP infeasible.
    pub anchor_compliance: f64,
    /// A step closes a card's position error with a correction velocity; split, that velocity
    /// moves the fibre in the step but is not kept as its velocity after it [true, R: a split
    /// impulse, as in Box2D's and Bullet's position correction; docs/decisions.md]. Kept, the
    /// correction becomes kinetic energy: a card whose hooked point a contact holds off turns it
    /// into spin step after step. A grip keeps its correction.
    pub split_card_correction: bool,
    /// Overlap left uncorrected, as a fraction of d_f [0.01, R].
    pub allowed_overlap: f64,
    /// What a tooth's path is tested against for hooking ["start", P; "swept", R]. Left out of
    /// the written configuration at its default, so that a configuration that does not set it
    /// keeps the case keys it had before the field existed (its run folders resume).
    #[serde(skip_serializing_if = "Hooking::is_start")]
    pub hooking: Hooking,
    /// A fibre's elimination (its A and the factors of its joint and anchor rows) is kept and
    /// reused in later steps while none of its segments has turned more than this since it was
    /// made, and its anchor is the same, rad [0: made anew every step, the paper's
    /// Stewart–Trinkle step; > 0, R: issue 32's item 3]. Left out of the written configuration at
    /// 0, so that the case keys stay those of the configurations before the field.
    #[serde(skip_serializing_if = "is_zero")]
    pub elimination_reuse_rad: f64,
    /// Fraction of a deeper overlap corrected per step [0.8, R].
    pub overlap_correction: f64,
    /// Contact-set rounds at most per step [10, R]: pairs that a solve's velocities would close
    /// join the LCP and it is solved again.
    pub contact_rounds: u32,
    /// The scene-reduction rules.
    pub reductions: Reductions,
}

impl Default for Fidelity {
    fn default() -> Self {
        Self {
            substeps: 8,
            friction_directions: 4,
            contact_margin_mm: 0.1,
            baumgarte: 0.2,
            touching_tolerance: 0.05,
            max_rotation_rad: 0.00375,
            max_splits: 512,
            anchor_compliance: 0.01,
            split_card_correction: true,
            allowed_overlap: 0.01,
            hooking: Hooking::Start,
            elimination_reuse_rad: 0.0,
            overlap_correction: 0.8,
            contact_rounds: 10,
            reductions: Reductions::default(),
        }
    }
}

/// The fidelity knobs' numeric fields and their ranges.
pub(super) const FIDELITY_FIELDS: &Fields<Fidelity> = &[
    (Range::int("fidelity.substeps", 1, 1000, "", "8"), |f| Some(f64::from(f.substeps))),
    (Range::int("fidelity.friction_directions", 4, 64, "", "4; even"), |f| Some(f64::from(f.friction_directions))),
    (Range::real("fidelity.contact_margin_mm", 0.0, 10.0, "mm", "0.1"), |f| Some(f.contact_margin_mm)),
    (Range::real("fidelity.baumgarte", 0.0, 1.0, "", "0.2"), |f| Some(f.baumgarte)),
    (Range::positive("fidelity.touching_tolerance", 10.0, "d_f", "the paper's 0.05"), |f| Some(f.touching_tolerance)),
    (Range::real("fidelity.max_rotation_rad", 1e-5, 1.0, "rad", "0.00375"), |f| Some(f.max_rotation_rad)),
    (Range::int("fidelity.max_splits", 1, 100_000, "", "512"), |f| Some(f64::from(f.max_splits))),
    (Range::real("fidelity.anchor_compliance", 0.0, 1000.0, "", "0.01"), |f| Some(f.anchor_compliance)),
    (Range::real("fidelity.allowed_overlap", 0.0, 1.0, "d_f", "0.01"), |f| Some(f.allowed_overlap)),
    (Range::real("fidelity.overlap_correction", 0.0, 1.0, "", "0.8"), |f| Some(f.overlap_correction)),
    (Range::real("fidelity.elimination_reuse_rad", 0.0, 0.1, "rad", "0 (off)"), |f| Some(f.elimination_reuse_rad)),
    (Range::int("fidelity.contact_rounds", 1, 1000, "", "10"), |f| Some(f64::from(f.contact_rounds))),
];

impl Fidelity {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields(self, FIDELITY_FIELDS)?;
        let nd = self.friction_directions;
        check(nd.is_multiple_of(2), "fidelity.friction_directions", "an even integer", nd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documented_defaults() {
        let f = Fidelity::default();
        assert_eq!(
            (f.substeps, f.friction_directions, f.contact_margin_mm, f.baumgarte, f.touching_tolerance),
            (8, 4, 0.1, 0.2, 0.05)
        );
        assert_eq!(
            (
                f.max_rotation_rad,
                f.max_splits,
                f.anchor_compliance,
                f.split_card_correction,
                f.allowed_overlap,
                f.overlap_correction,
                f.contact_rounds
            ),
            (0.00375, 512, 0.01, true, 0.01, 0.8, 10)
        );
        assert_eq!(f.hooking, Hooking::Start);
        assert_eq!(f.elimination_reuse_rad, 0.0);
        let r = Reductions::default();
        assert!(
            r.skip_unreachable_layers
                && r.drop_withdrawn_fibres
                && r.split_islands
                && r.skip_static_islands
                && r.broad_phase
        );
    }
}
