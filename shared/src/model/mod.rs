//! The taker-in model's derived quantities, in model units (mm, ms, µg): what the configuration's
//! user-facing numbers mean for one case (docs/model.md §1–§5).

pub mod fibre;
pub mod taker_in;

pub use fibre::FibreProps;
pub use taker_in::{Layer, TakerIn};
