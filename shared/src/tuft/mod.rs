//! Virtual tufts (MODEL.md §10) [R; the paper's generator is lost]: random crimped chains placed
//! in a box, then compacted until they form one touching assembly.

mod compact;
mod generate;

use nalgebra::Vector3;

pub use compact::{compact, CompactParams, Compaction};
pub use generate::{generate, tuft_seed};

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
}

impl Tuft {
    /// The x-extent L of the tuft, mm (MODEL.md §3).
    pub fn length(&self) -> f64 {
        let xs = self.fibres.iter().flatten().map(|p| p.x);
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        hi - lo
    }
}

/// Why a tuft could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TuftError {
    /// A fibre could not be placed without overlapping the others.
    #[error("tuft seed {seed}: fibre {fibre} could not be placed without overlap in {attempts} attempts")]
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
         a tuft must be one assembly"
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::CaseConfig;
    use crate::evaluate::{largest_assembly, touching_pairs};
    use crate::model::FibreProps;

    fn default_tuft(index: u32) -> Tuft {
        let c = CaseConfig::default();
        let f = FibreProps::new(&c.material.resolve(), c.tuft.segment_length_mm);
        generate(&c.tuft, index, f.radius(), c.fidelity.touching_tolerance * f.diameter).unwrap()
    }

    /// MODEL.md §10: the generated tuft is one touching assembly (W = 100 %), bit for bit
    /// reproducible, with no real overlap, and its fibres keep their segment lengths.
    #[test]
    fn a_default_tuft_is_one_assembly_reproducibly() {
        let t = default_tuft(0);
        assert_eq!(t, default_tuft(0), "same seed, same tuft");
        assert_ne!(t.fibres, default_tuft(1).fibres);
        assert_eq!(t.fibres.len(), 200);
        assert_eq!((t.compaction.assemblies, t.compaction.isolated), (1, 0));
        assert!(t.compaction.max_penetration < 0.01, "{:?}", t.compaction);
        let touching = touching_pairs(&t.fibres, t.radius, 0.05 * 2.0 * t.radius);
        assert_eq!(largest_assembly(200, &touching).len(), 200);
        for f in &t.fibres {
            for w in f.windows(2) {
                assert!(((w[1] - w[0]).norm() - 1.0).abs() < 1e-9);
            }
        }
        eprintln!("tuft 0: {:?}, L = {:.2} mm", t.compaction, t.length());
    }
}
