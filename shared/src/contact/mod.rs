//! Contact detection (MODEL.md §7): a broad phase that proposes segment pairs, then the narrow
//! phase (`geometry::capsule_gap`) on those.

pub mod broad_phase;

pub use broad_phase::{candidate_pairs, candidate_pairs_of, segments_of, Segment};
