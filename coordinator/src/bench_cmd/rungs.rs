//! The fidelity ladder of the work–precision study: the reference, the shipped default, and
//! cheaper or different settings, each one knob (or one reduction) away from the default so that
//! its cost and its error can be read on their own.

use shared::config::CaseConfig;

/// One rung: a name, what it changes, and the change.
pub struct Rung {
    /// Short name (the CSV's `rung`).
    pub name: &'static str,
    /// What it changes from the default.
    pub change: &'static str,
    /// Applies the change to a point's configuration.
    pub apply: fn(&mut CaseConfig),
}

/// The reference's name.
pub const REFERENCE: &str = "reference";
/// The shipped default's name.
pub const DEFAULT: &str = "default";
/// The control: the default with its tolerance 10 % tighter. A converged answer cannot feel
/// that, so its errors against the default are the chaos of a case's trajectory alone: any
/// rung's case RMS at or below the control's says nothing about that rung's fidelity.
pub const CONTROL: &str = "control";

/// The reference's solver tolerance: the tightest at which every reference solve still converges
/// at an affordable cost (below it the matrix-free PGS stalls on big islands and Lemke's dense
/// pivots carry the step; docs/decisions.md, "Solver tolerance").
pub const REFERENCE_TOLERANCE: f64 = 1e-8;

/// The reference fidelity: solver tolerance [`REFERENCE_TOLERANCE`], twice the sub-steps, 8
/// friction directions, half the rotation limit (with room for the splits it asks for), and no
/// scene reduction that can change a carded case (the layer rule is not one: a carded case is
/// above the gauge either way; nor is the broad phase, which finds the same contacts as brute
/// force, to the bit). The rotation limit is the knob whose effect on mean W is
/// resolved: halving 0.0075 rad moved mean W by −2.6 ± 0.5 pp at 500/8, and halving the
/// default, 0.00375, to the reference's 0.001875 (at 2× the steps) moved it by −0.4 ± 0.4 there
/// (docs/notes/2026-12-23-default-and-cost.md, "The default rotation limit: 0.00375").
fn reference(c: &mut CaseConfig) {
    c.solver.tol = REFERENCE_TOLERANCE;
    c.fidelity.substeps *= 2;
    c.fidelity.friction_directions = 8;
    c.fidelity.max_rotation_rad /= 2.0;
    c.fidelity.max_splits *= 2;
    let r = &mut c.fidelity.reductions;
    r.drop_withdrawn_fibres = false;
    r.split_islands = false;
    r.skip_static_islands = false;
}

/// The ladder, reference first, then the default.
pub fn ladder() -> Vec<Rung> {
    vec![
        Rung {
            name: REFERENCE,
            change: "tolerance 1e-8, 2x sub-steps, 8 directions, rotation limit / 2, no reduction that can change W",
            apply: reference,
        },
        Rung { name: DEFAULT, change: "the shipped configuration", apply: |_| {} },
        Rung {
            name: CONTROL,
            change: "solver.tolerance x 0.9: a change no converged answer can feel (the chaos floor)",
            apply: |c| c.solver.tol *= 0.9,
        },
        Rung { name: "tolerance-1e-4", change: "solver.tolerance 1e-4", apply: |c| c.solver.tol = 1e-4 },
        Rung { name: "tolerance-1e-6", change: "solver.tolerance 1e-6", apply: |c| c.solver.tol = 1e-6 },
        Rung { name: "substeps-half", change: "fidelity.substeps / 2", apply: |c| c.fidelity.substeps /= 2 },
        Rung { name: "substeps-double", change: "fidelity.substeps x 2", apply: |c| c.fidelity.substeps *= 2 },
        Rung {
            name: "directions-8",
            change: "fidelity.friction_directions 8",
            apply: |c| c.fidelity.friction_directions = 8,
        },
        Rung {
            name: "margin-half",
            change: "fidelity.contact_margin_mm / 2",
            apply: |c| c.fidelity.contact_margin_mm /= 2.0,
        },
        Rung {
            name: "rotation-half",
            change: "fidelity.max_rotation_rad / 2 (max_splits x 2)",
            apply: |c| {
                c.fidelity.max_rotation_rad /= 2.0;
                c.fidelity.max_splits *= 2;
            },
        },
        Rung {
            name: "rotation-double",
            change: "fidelity.max_rotation_rad x 2",
            apply: |c| c.fidelity.max_rotation_rad *= 2.0,
        },
        Rung {
            name: "no-drop-withdrawn",
            change: "reductions.drop_withdrawn_fibres off",
            apply: |c| c.fidelity.reductions.drop_withdrawn_fibres = false,
        },
        Rung {
            name: "no-split-islands",
            change: "reductions.split_islands off",
            apply: |c| c.fidelity.reductions.split_islands = false,
        },
        Rung {
            name: "no-skip-static",
            change: "reductions.skip_static_islands off",
            apply: |c| c.fidelity.reductions.skip_static_islands = false,
        },
        Rung {
            name: "no-broad-phase",
            change: "reductions.broad_phase off (the same contacts by brute force)",
            apply: |c| c.fidelity.reductions.broad_phase = false,
        },
        Rung {
            name: "scale-up-250",
            change: "machine.scale_up 250 (the model's K, not a fidelity: how far x500 moves W)",
            apply: |c| c.machine.scale_up = 250.0,
        },
    ]
}

/// The rungs named in `names` (the reference, the default and the control always), in ladder order; an
/// unknown name is an error that lists the known ones.
pub fn select(names: Option<&[String]>) -> Result<Vec<Rung>, String> {
    let all = ladder();
    let Some(names) = names else { return Ok(all) };
    if let Some(bad) = names.iter().find(|n| !all.iter().any(|r| r.name == n.as_str())) {
        let known: Vec<&str> = all.iter().map(|r| r.name).collect();
        return Err(format!("--rungs: no rung named {bad:?}; the rungs are {}", known.join(", ")));
    }
    Ok(all
        .into_iter()
        .filter(|r| [REFERENCE, DEFAULT, CONTROL].contains(&r.name) || names.iter().any(|n| n == r.name))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rung_is_a_valid_configuration_and_only_the_default_changes_nothing() {
        let base = CaseConfig::default();
        let mut names = std::collections::BTreeSet::new();
        for r in ladder() {
            assert!(names.insert(r.name), "{} twice", r.name);
            let mut c = base.clone();
            (r.apply)(&mut c);
            c.validate().unwrap_or_else(|e| panic!("{}: {e}", r.name));
            assert_eq!(c == base, r.name == DEFAULT, "{}", r.name);
        }
    }

    #[test]
    fn a_selection_keeps_the_reference_the_default_and_the_control_and_refuses_unknown_names() {
        let picked = select(Some(&["substeps-half".to_owned()])).expect("known");
        let names: Vec<&str> = picked.iter().map(|r| r.name).collect();
        assert_eq!(names, vec![REFERENCE, DEFAULT, CONTROL, "substeps-half"]);
        let err = select(Some(&["fast".to_owned()])).err().expect("unknown");
        assert!(err.contains("\"fast\"") && err.contains("tolerance-1e-4"), "{err}");
    }
}
