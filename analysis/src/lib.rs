//! Linear analysis core: state-space models, poles, and plots.
//!
//! Computing is kept apart from drawing: the analysis modules return data,
//! `plot` draws it.

pub mod branch_bound;
pub mod crossing;
pub mod disk_margin;
pub mod expm;
pub mod freq;
pub mod interconnect;
pub mod interval;
pub mod interval_dg;
pub mod lft_reduce;
pub mod lqr;
pub mod margins;
pub mod mu;
mod parallel;
pub mod plot;
pub mod riccati;
pub mod robust_margin;
pub mod schur;
pub mod state_space;
pub mod structure;
#[cfg(test)]
mod test_models;
pub mod time_response;
pub mod uncertain;
pub mod zeros;

pub use state_space::{damping_and_frequency, AnalysisError, StateSpace};

// clarabel's SDP cone calls Fortran BLAS/LAPACK symbols; by default they come
// from the faer-blas shim, which must be linked even though nothing in Rust
// names it.
#[cfg(feature = "faer-shim")]
use faer_blas as _;
#[cfg(all(feature = "faer-shim", feature = "openblas"))]
compile_error!("features `faer-shim` (default) and `openblas` both export dgemm_ etc.: build with --no-default-features --features openblas");
