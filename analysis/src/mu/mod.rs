//! Structured singular value µ of a complex matrix: certified bounds.
//!
//! µ_Δ(M) = 1 / min{ σ̄(Δ) : Δ ∈ 𝚫, det(I − M Δ) = 0 } (Doyle 1982; Packard &
//! Doyle 1993, "The complex structured singular value", Automatica 29(1)).
//! Computing it exactly is NP-hard, so [`mu_bounds`] returns
//! - an upper bound from the mixed-µ D-G scaling LMI of Fan, Tits & Doyle
//!   (1991), solved by bisection with one clarabel SDP per step
//!   ([`upper`]), each value *certified* by an independent Hermitian
//!   eigenvalue computation with the final D and G;
//! - a lower bound with the destabilising Δ that proves it ([`lower`]):
//!   the eigenvector-alignment power iteration (Packard & Doyle 1993 for
//!   complex blocks, Young & Doyle 1990 for mixed ones) and, for real and
//!   mixed structures where that iteration stalls at 0, a Newton search on
//!   the singularity surface det(I − M Δ) = 0.
//!
//! Block structures follow MATLAB `mussv` ([`structure`]).
pub mod balance;
pub mod descent;
pub mod lower;
pub mod quasi_newton;
pub mod scalar_dg;
pub mod structure;
pub mod upper;

#[cfg(test)]
mod tests;

use faer::{c64, Mat, MatRef};
use thiserror::Error;

pub use lower::{check_destabilising, LowerBound};
pub use structure::{Block, BlockStructure};
pub use upper::{certify_upper_bound, UpperBound};

/// Errors of the µ computation; each names what failed.
#[derive(Debug, Error)]
pub enum MuError {
    #[error("invalid block structure: {0}")]
    InvalidStructure(String),
    #[error("M is {rows}×{cols} but the block structure needs {want_rows}×{want_cols} (Σ columns × Σ rows of Δ)")]
    DimensionMismatch { rows: usize, cols: usize, want_rows: usize, want_cols: usize },
    #[error("invalid setting {name}: {reason}")]
    InvalidSetting { name: &'static str, reason: String },
    #[error("M has a non-finite entry at ({0}, {1})")]
    NonFinite(usize, usize),
    #[error("{what} failed: {detail}")]
    Linalg { what: &'static str, detail: String },
    #[error("clarabel setup failed at bisection step {step} (β = {beta}): {detail}")]
    SolverSetup { step: usize, beta: f64, detail: String },
    #[error("lower-bound certificate rejected: {0}")]
    LowerCertificate(String),
}

/// How far the bounds got.
#[derive(Clone, Debug, PartialEq)]
pub enum MuStatus {
    /// `upper − lower ≤ gap_tol · upper`.
    Converged,
    /// The bisection converged but the lower bound is farther than
    /// `gap_tol` (µ may genuinely lie strictly inside: the D-G bound is not
    /// exact for more than three complex blocks, Packard & Doyle 1993).
    GapAboveTolerance { relative_gap: f64 },
    /// An SDP step ended with a status other than solved; the bounds are
    /// still valid (the upper one is certified) but the bisection stopped.
    SolverFailed { step: usize, beta: f64, status: String },
}

/// Settings of [`mu_bounds`]; check them with [`MuSettings::validate`].
#[derive(Clone, Debug)]
pub struct MuSettings {
    /// Bisection stops when `hi − lo ≤ bisection_tol · hi`.
    pub bisection_tol: f64,
    /// Maximum number of SDP bisection steps.
    pub max_bisection_steps: usize,
    /// Converged when `upper − lower ≤ gap_tol · upper`.
    pub gap_tol: f64,
    /// Number of starts of the lower-bound iteration.
    pub lower_starts: usize,
    /// Maximum iterations of each lower-bound power iteration.
    pub lower_iterations: usize,
    /// Skip the SDP and report the balanced σ̄ (complex-only D) bound.
    pub balanced_only: bool,
    /// Compute the lower bound (off: `lower` is 0 with a zero Δ, for callers that have a
    /// destabilising perturbation from elsewhere, e.g. `crate::crossing`).
    pub lower_bound: bool,
}

impl Default for MuSettings {
    fn default() -> Self {
        MuSettings {
            bisection_tol: 1e-5,
            max_bisection_steps: 40,
            gap_tol: 1e-3,
            lower_starts: 6,
            lower_iterations: 300,
            balanced_only: false,
            lower_bound: true,
        }
    }
}

impl MuSettings {
    pub fn validate(&self) -> Result<(), MuError> {
        let bad = |name, reason: &str| Err(MuError::InvalidSetting { name, reason: reason.into() });
        if !(self.bisection_tol > 1e-12 && self.bisection_tol < 1.0) {
            return bad("bisection_tol", "must be in (1e-12, 1)");
        }
        if self.max_bisection_steps == 0 {
            return bad("max_bisection_steps", "must be at least 1");
        }
        if !(self.gap_tol >= 0.0 && self.gap_tol.is_finite()) {
            return bad("gap_tol", "must be finite and non-negative");
        }
        if self.lower_starts == 0 || self.lower_iterations == 0 {
            return bad("lower_starts/lower_iterations", "must be at least 1");
        }
        Ok(())
    }
}

/// Certified bounds `lower ≤ µ_Δ(M) ≤ upper`.
#[derive(Clone, Debug)]
pub struct MuBounds {
    /// Certified upper bound (eigenvalue check with `d`, `d_z`, `g`).
    pub upper: f64,
    /// Lower bound `1/σ̄(delta)`; 0 when no destabilising Δ was found.
    pub lower: f64,
    /// Δ in the structure with `det(I − M Δ) = 0`, `σ̄(Δ) = 1/lower` (zero
    /// matrix when `lower = 0`).
    pub delta: Mat<c64>,
    /// D scaling on w-space (Σ r_i square): `M* D_z M + j(G M − M* G*) ⪯ upper² D`.
    pub d: Mat<c64>,
    /// D scaling on z-space (Σ c_i square); equal to `d` for square blocks.
    pub d_z: Mat<c64>,
    /// G scaling (Σ r_i × Σ c_i), nonzero only on repeated real blocks.
    pub g: Mat<c64>,
    /// Singularity residual of `delta`: σ_min(I − MΔ) / (1 + σ̄(M) σ̄(Δ)).
    pub lower_residual: f64,
    pub status: MuStatus,
    /// Number of SDPs solved.
    pub sdp_solves: usize,
}

/// Lower and upper bounds of µ_Δ(M) for the structure `blocks`.
pub fn mu_bounds(m: MatRef<c64>, blocks: &BlockStructure, settings: &MuSettings) -> Result<MuBounds, MuError> {
    settings.validate()?;
    let (want_rows, want_cols) = (blocks.delta_cols(), blocks.delta_rows());
    if !blocks.fits(m.nrows(), m.ncols()) {
        return Err(MuError::DimensionMismatch { rows: m.nrows(), cols: m.ncols(), want_rows, want_cols });
    }
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if !(m[(i, j)].re.is_finite() && m[(i, j)].im.is_finite()) {
                return Err(MuError::NonFinite(i, j));
            }
        }
    }
    let low = if settings.lower_bound {
        lower::lower_bound(m, blocks, settings)?
    } else {
        LowerBound { value: 0.0, delta: Mat::zeros(blocks.delta_rows(), blocks.delta_cols()), residual: 0.0 }
    };
    let up = upper::upper_bound(m, blocks, settings, low.value)?;
    let relative_gap = if up.value > 0.0 { (up.value - low.value) / up.value } else { 0.0 };
    let status = match up.failure.clone() {
        Some((step, beta, status)) => MuStatus::SolverFailed { step, beta, status },
        None if relative_gap <= settings.gap_tol => MuStatus::Converged,
        None => MuStatus::GapAboveTolerance { relative_gap },
    };
    Ok(MuBounds {
        upper: up.value,
        lower: low.value,
        delta: low.delta,
        d: up.d_w,
        d_z: up.d_z,
        g: up.g,
        lower_residual: low.residual,
        status,
        sdp_solves: up.sdp_solves,
    })
}

/// Largest singular value.
pub(crate) fn sigma_max(a: MatRef<c64>) -> Result<f64, MuError> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return Ok(0.0);
    }
    let s = a.singular_values().map_err(|e| MuError::Linalg { what: "singular values", detail: format!("{e:?}") })?;
    Ok(s.first().copied().unwrap_or(0.0))
}
