//! Geometry: the closest points of two segments, and the capsule gap and contact normal built on them.
//!
//! This module depends on nothing else in the crate (ARCHITECTURE.md's dependency rule: `contact` will build on
//! `geometry`, never the reverse), so it defines its own [`Real`] rather than borrowing `lcp`'s; the two
//! are the same `f64`. Vectors are `nalgebra::Vector3<Real>`.

pub mod line_contact;
pub mod segment_segment;

pub use line_contact::facing_ends;
pub use segment_segment::{apart_beyond, capsule_gap, closest_points, contact_normal, ClosestPoints};

/// The scalar type of all geometry (`f64`, as everywhere in the crate).
pub type Real = f64;
