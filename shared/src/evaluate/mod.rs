//! The end of a case (docs/model.md §8): which fibres touch, the assemblies, the carded tuftlet and
//! its weight percentage W.

pub mod assemblies;

pub use assemblies::{largest_assembly, touching_pairs, UnionFind};
