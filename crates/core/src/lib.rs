//! Kinematic simulation of the cardiac beating motion after Ijiri et al.,
//! "A Kinematic Approach for Efficient and Robust Simulation of the Cardiac Beating
//! Motion", PLoS ONE 7(5): e36706, 2012. Equation numbers in the docs are the paper's;
//! the full contract is `docs/algorithm.md`.
//!
//! Pure computation: no I/O, deterministic (bit-identical for any thread count: every
//! parallel loop is a gather whose sums run in a fixed order).

pub mod cavity;
pub mod contraction;
pub mod curve;
pub mod error;
pub mod lanes;
pub mod linalg;
mod momentum;
mod parallel;
mod precision;
mod quad;
pub mod regions;
pub mod reorder;
pub mod rotation;
pub mod solver;
pub mod supports;
pub mod volume;
pub mod weights;

pub use error::CoreError;
pub use precision::{Isa, Precision};
pub use regions::Regions;
pub use solver::{Solver, StepParams};
pub use supports::{SupportReport, SupportSpec};
pub use weights::WeightModel;
