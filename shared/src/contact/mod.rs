//! Contact detection (docs/model.md §7): a broad phase that proposes segment pairs, a near-pair list
//! kept across steps on top of it, then the narrow phase (`geometry::capsule_gap`) on those.

pub mod broad_phase;
pub mod near_list;

pub use broad_phase::{all_pairs, candidate_pairs, candidate_pairs_of, segments_of, Segment};
pub use near_list::NearList;
