//! The simulation: the only module that wires the stages together (ARCHITECTURE.md).
//!
//! - `chain` — one fibre's rigid segments, joints and anchor eliminated per fibre;
//! - `roles` — held / gripped / carded / free and the CF ≥ EG rule (docs/model.md §6);
//! - `teeth` — tooth columns and hooking (docs/model.md §4);
//! - `assemble` — contact rows and the Stewart–Trinkle LCP (docs/model.md §7);
//! - `contact_pgs` — block PGS on that LCP without assembling it (fibre velocities kept instead);
//! - `islands` — contact islands, the static-island test and the cone check;
//! - `scene` — the state and one sub-step: classify → dynamics → detect → solve → integrate,
//!   one child module per stage where it is long (`classify`, `detect`, `solve`);
//! - `projection` — the contact post-stabilisation, and the new overlap a step left (its error);
//! - `case` — one case end to end, W, and the cases that need no dynamics;
//! - `stats` — solver statistics, invariants (and which broke), stage times;
//! - `dump` — a case's LCPs written to files (`tuftsweep case --dump-lcp`);
//! - `summary` — what a sweep keeps of a case: sent by its worker, journalled, reported;
//! - `synthetic` — seeded friction LCPs of a sub-step's form, built on `chain`, for the solver's
//!   tests and `tuftsweep lcp bench`.

pub mod assemble;
pub mod case;
pub mod chain;
pub mod contact_pgs;
pub mod dump;
pub mod islands;
pub mod projection;
pub mod roles;
pub mod scene;
pub mod stats;
pub mod summary;
pub mod synthetic;
pub mod teeth;

pub use case::{below_gauge, run_case, run_case_dumping, run_case_within, CaseOverBudget, CaseResult, Frame, Reason};
pub use summary::{CaseStatus, CaseSummary};

/// The version of the model: bump it whenever a change of the physics or the numerics changes a
/// case's results. It enters every case key and a sweep's configuration hash, so results of an
/// earlier model are never mistaken for this one's (a run folder of an older model is refused).
pub const MODEL_VERSION: u32 = 7;
#[cfg(test)]
mod hard_tests;
#[cfg(test)]
mod tests;
