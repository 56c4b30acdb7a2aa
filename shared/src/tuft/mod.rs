//! Virtual tufts (docs/model.md §10) [R; the paper's generator is lost]: random crimped chains placed
//! in a box (`generate`), then compacted (`close`: near pairs brought to touching by rigid moves
//! of whole fibres; `compact`: outsiders pulled in) until they form one touching assembly with
//! several contacts per fibre.

mod close;
mod compact;
mod generate;

use nalgebra::Vector3;

use crate::config::CaseConfig;
use crate::model::FibreProps;

pub use compact::{compact, CompactParams, Compaction};
pub use generate::{generate, generate_within, tuft_seed};

use crate::budget::Budget;

/// One generated tuft.
#[derive(Clone, Debug, PartialEq)]
pub struct Tuft {
    /// Each fibre as its chain of N_s + 1 joint points (segment k joins points k and k + 1), mm.
    pub fibres: Vec<Vec<Vector3<f64>>>,
    /// Fibre radius, mm.
    pub radius: f64,
    /// The seed it was generated from.
    pub seed: u64,
    /// What compaction did.
    pub compaction: Compaction,
    /// The touching tolerance at which generation found the tuft one assembly with no fibre
    /// alone, mm: at this tolerance its largest assembly is all of it.
    pub connected_at: f64,
}

impl Tuft {
    /// The x-extent L of the tuft, mm (docs/model.md §3).
    pub fn length(&self) -> f64 {
        let xs = self.fibres.iter().flatten().map(|p| p.x);
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        hi - lo
    }
}

/// Tuft `index` of a case configuration: its fibres' radius from the material, touching at the
/// configuration's touching tolerance. What every command and the worker run a case on; its error
/// names the tuft, so that each caller reports it the same way.
pub fn for_case(cfg: &CaseConfig, index: u32) -> Result<Tuft, CaseTuftError> {
    for_case_within(cfg, index, Budget::UNLIMITED)
}

/// [`for_case`] within a time budget.
pub fn for_case_within(cfg: &CaseConfig, index: u32, budget: Budget) -> Result<Tuft, CaseTuftError> {
    let props = FibreProps::of_case(cfg);
    generate_within(&cfg.tuft, index, props.radius(), props.touching_mm(cfg), budget)
        .map_err(|reason| CaseTuftError { index, reason })
}

/// Tuft `index` of a case could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("generating tuft {index}: {reason}")]
pub struct CaseTuftError {
    /// The tuft's index τ.
    pub index: u32,
    /// Why.
    pub reason: TuftError,
}

/// Why a tuft could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TuftError {
    /// A fibre could not be placed without overlapping the others: the input's fault (the fibres
    /// do not fit their box).
    #[error(
        "tuft seed {seed}: fibre {fibre} could not be placed without overlap in {attempts} attempts: the fibres do \
         not fit their box (tuft.fibres, tuft.segments, tuft.segment_length_mm, tuft.box_mm)"
    )]
    Placement {
        /// The tuft's seed.
        seed: u64,
        /// The fibre index.
        fibre: usize,
        /// Attempts made.
        attempts: usize,
    },
    /// Compaction did not produce one touching assembly.
    #[error(
        "tuft seed {seed}: compaction left {assemblies} assemblies ({isolated} isolated fibres) after {iterations} iterations; \
         a tuft must be one assembly (tuft.box_mm, tuft.fibres, tuft.closing_gap_diameters)"
    )]
    NotConnected {
        /// The tuft's seed.
        seed: u64,
        /// Assemblies left.
        assemblies: usize,
        /// Fibres touching none.
        isolated: usize,
        /// Iterations run.
        iterations: usize,
    },
    /// Generation ran out of its time budget.
    #[error("tuft seed {seed}: {stage}: exceeded the time limit of {limit_s} s")]
    OverBudget {
        /// The tuft's seed.
        seed: u64,
        /// What it was doing.
        stage: &'static str,
        /// The limit, seconds.
        limit_s: f64,
    },
}

impl TuftError {
    /// True when the configuration is at fault (the same input fails the same way every time),
    /// not the time budget.
    pub fn is_input_fault(&self) -> bool {
        !matches!(self, TuftError::OverBudget { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TuftParams;
    use crate::evaluate::{largest_assembly, touching_pairs};

    fn default_tuft(index: u32) -> Tuft {
        for_case(&CaseConfig::default(), index).unwrap()
    }

    /// docs/model.md §10: the generated tuft is one touching assembly (W = 100 %) with several contacts
    /// per fibre and an x-extent about the box's length, bit for bit reproducible, with no real
    /// overlap, and its fibres keep their segment lengths.
    #[test]
    fn a_default_tuft_is_one_assembly_reproducibly() {
        let timed = |i| {
            let start = std::time::Instant::now();
            (default_tuft(i), start.elapsed().as_secs_f64())
        };
        let ((t0, s0), (t1, s1)) = (timed(0), timed(1));
        assert_eq!(t0, default_tuft(0), "same seed, same tuft");
        assert_ne!(t0.fibres, t1.fibres);
        let box_x = TuftParams::default().box_mm[0];
        for (i, t, seconds) in [(0, &t0, s0), (1, &t1, s1)] {
            let c = t.compaction;
            assert_eq!(t.fibres.len(), 200);
            assert_eq!((c.assemblies, c.isolated), (1, 0), "tuft {i}: {c:?}");
            assert!(c.max_penetration < 0.01, "tuft {i}: {c:?}");
            // The W of a case below the gauge is read off `connected_at` without this graph.
            assert_eq!(t.connected_at, 0.05 * 2.0 * t.radius);
            let touching = touching_pairs(&t.fibres, t.radius, t.connected_at);
            assert_eq!(largest_assembly(200, &touching).len(), 200);
            let per_fibre = 2.0 * touching.len() as f64 / 200.0;
            assert_eq!(per_fibre, c.contacts_per_fibre);
            assert!((3.0..=10.0).contains(&per_fibre), "tuft {i}: {per_fibre} contacts per fibre");
            // No fibre end lies exactly on the box's faces, and compaction moves fibres by a few
            // diameters at most: L is within a few per cent of the box's length.
            assert!((0.97 * box_x..=5.5).contains(&t.length()), "tuft {i}: L = {}", t.length());
            for f in &t.fibres {
                for w in f.windows(2) {
                    assert!(((w[1] - w[0]).norm() - 1.0).abs() < 1e-9);
                }
            }
            eprintln!("tuft {i}: {c:?}, L = {:.3} mm, {seconds:.2} s", t.length());
        }
    }
}
