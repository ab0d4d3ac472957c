//! A fast mixed-µ upper bound: the D-G scaling found by descent on its own certificate.
//!
//! For any D ∈ 𝒟 and G ∈ 𝒢 (the sets of [`super::upper`]), Fan, Tits & Doyle (1991) give
//! µ_Δ(M) ≤ β(D, G) with β² = λ̄(D^{-1/2} H D^{-1/2}), H = M* D M + j(G M − M* G): the largest
//! eigenvalue of the Hermitian pencil (H, D). β is a quasi-convex function of (D, G) (its
//! sublevel sets are the LMI's feasible sets), and its gradient is available in closed form from
//! the top eigenvector v (H v = β² D v, v* D v = 1, w = M v; Overton 1988 for the derivative of
//! a simple eigenvalue):
//!
//! ```text
//! ∂β²/∂D_i = P_i (w w* − β² v v*) P_i,    ∂β²/∂G_i = P_i j (w v* − v w*) P_i,
//! ```
//!
//! P_i the projection on block i. Descending β² from the Osborne-balanced D (G = 0) by steepest
//! descent with Armijo backtracking reaches the LMI optimum where the top eigenvalue is simple,
//! and stalls somewhat above it where eigenvalues coalesce (a non-smooth point): the result is
//! then *less tight* than the SDP of [`super::upper`], never invalid, since every reported value
//! is the certificate β(D, G) of the D and G returned, recomputed by
//! [`super::certify_upper_bound`].
//!
//! Why it exists: clarabel's interior point method factors a dense KKT system of the size of the
//! LMI's svec (n(2n+1) for an n-row Δ), about 0.6 s per SDP at n = 14 and minutes at the launcher's
//! n = 28 to 78; one descent step costs one n×n Hermitian eigen-decomposition. Only square blocks
//! (repeated real and complex scalars, square full blocks) are handled. Where D must span many
//! orders of magnitude this steepest descent stalls far above the optimum; [`super::quasi_newton`]
//! is the tighter bound there, and starts from this one.

use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{c64, Mat, MatRef, Par, Side};

use super::balance::osborne_dg_scaling;
use super::structure::{Block, BlockStructure};
use super::{certify_upper_bound, MuError};

/// Settings of [`upper_bound_descent`].
#[derive(Clone, Debug)]
pub struct DescentSettings {
    pub max_iterations: usize,
    /// Stop when an iteration lowers β² by less than this fraction.
    pub rel_tol: f64,
    /// Stop as soon as a certified bound is at or below this value (0: never). A frequency sweep
    /// needs only the peak of µ: a point whose bound falls below a known lower bound of that
    /// peak (the margin uses the best lower bound of µ found) is done with
    /// ([`super::quasi_newton::upper_bound_quasi_newton`] honours it; steepest descent does not).
    pub stop_below: f64,
}

impl Default for DescentSettings {
    fn default() -> Self {
        Self { max_iterations: 900, rel_tol: 1e-9, stop_below: 0.0 }
    }
}

/// A certified upper bound with its scalings.
#[derive(Clone, Debug)]
pub struct DescentBound {
    pub value: f64,
    pub d: Mat<c64>,
    pub g: Mat<c64>,
    pub iterations: usize,
}

/// β², the top eigenvector v (v* D v = 1) and w = M v; None if D is not positive definite.
#[cfg(test)]
fn pencil_top(
    m: MatRef<c64>,
    blocks: &BlockStructure,
    d: &Mat<c64>,
    g: &Mat<c64>,
) -> Option<(f64, Vec<c64>, Vec<c64>)> {
    let (lams, v, w) = pencil_all(m, blocks, d, g)?;
    let n = lams.len();
    Some((lams[n - 1], (0..n).map(|i| v[(i, n - 1)]).collect(), (0..n).map(|i| w[(i, n - 1)]).collect()))
}

/// All eigenvalues of the pencil (H, D) with their eigenvectors v_i (v_i* D v_i = 1) as columns
/// of V, and W = M V; None if D is not positive definite.
#[cfg(test)]
fn pencil_all(
    m: MatRef<c64>,
    blocks: &BlockStructure,
    d: &Mat<c64>,
    g: &Mat<c64>,
) -> Option<(Vec<f64>, Mat<c64>, Mat<c64>)> {
    let eig = PencilEigen::new(m, blocks, d, g)?;
    let (v, w) = eig.vectors();
    Some((eig.lams, v, w))
}

/// The whitened pencil's eigen-decomposition: the eigenvalues (ascending) and what maps its
/// eigenvectors back to the pencil's.
struct PencilEigen {
    lams: Vec<f64>,
    eig: faer::linalg::solvers::SelfAdjointEigen<c64>,
    pencil: BlockPencil,
}

impl PencilEigen {
    /// None if D is not positive definite or an eigenvalue is not finite.
    fn new(m: MatRef<c64>, blocks: &BlockStructure, d: &Mat<c64>, g: &Mat<c64>) -> Option<Self> {
        let pencil = BlockPencil::new(m, blocks, d, g)?;
        let eig = pencil.k.self_adjoint_eigen(Side::Lower).ok()?;
        let n = pencil.k.nrows();
        let lams: Vec<f64> = (0..n).map(|i| eig.S().column_vector()[i].re).collect();
        if lams.iter().any(|x| !x.is_finite()) {
            return None;
        }
        Some(Self { lams, eig, pencil })
    }

    /// The eigenvalues alone (ascending), for a line search's trial: None as [`Self::new`].
    /// The same bits as [`Self::new`]'s for n < 128, where faer decomposes both ways by the
    /// same tridiagonal QR sweeps (the eigenvectors' rotations merely not accumulated); from
    /// 128 on, faer finds the eigenvectors by divide and conquer and the two agree to rounding.
    fn values(m: MatRef<c64>, blocks: &BlockStructure, d: &Mat<c64>, g: &Mat<c64>) -> Option<Vec<f64>> {
        let pencil = BlockPencil::new(m, blocks, d, g)?;
        let lams = pencil.k.self_adjoint_eigenvalues(Side::Lower).ok()?;
        if lams.iter().any(|x| !x.is_finite()) {
            return None;
        }
        Some(lams)
    }

    /// V and W = M V: v = L⁻* u and w = M v = L⁻* (P u), since M L⁻* = L⁻* P.
    fn vectors(&self) -> (Mat<c64>, Mat<c64>) {
        let u = self.eig.U();
        let v = self.pencil.apply_l_inv_adjoint(u);
        let w = self.pencil.apply_l_inv_adjoint((&self.pencil.p * u).as_ref());
        (v, w)
    }
}

/// The whitened pencil K = L⁻¹ H L⁻* (D = L L*) built block by block. With P = L* M L⁻* and
/// G̃ = L⁻¹ G L⁻*, K = P* P + j(G̃ P − P* G̃): since L and G̃ are block diagonal, only P* P is an
/// n³ product, where forming H and two triangular solves of n columns (`upper::whitened_pencil`,
/// which the certificate keeps using) cost about four.
struct BlockPencil {
    k: Mat<c64>,
    p: Mat<c64>,
    /// L_b⁻¹ of each block, at the block's offset.
    l_inv: Vec<(usize, Mat<c64>)>,
}

impl BlockPencil {
    fn new(m: MatRef<c64>, blocks: &BlockStructure, d: &Mat<c64>, g: &Mat<c64>) -> Option<Self> {
        let n = m.nrows();
        let offs = blocks.offsets();
        let mut l_inv = Vec::with_capacity(offs.len());
        let mut p = Mat::<c64>::zeros(n, n);
        // L* M, row block by row block
        let mut lm = Mat::<c64>::zeros(n, n);
        for (bi, b) in blocks.blocks().iter().enumerate() {
            let (o, k) = (offs[bi].0, b.rows());
            let db = Mat::from_fn(k, k, |r, c| (d[(o + r, o + c)] + d[(o + c, o + r)].conj()) * 0.5);
            let llt = db.llt(Side::Lower).ok()?;
            let mut li = Mat::<c64>::identity(k, k);
            solve_lower_triangular_in_place(llt.L(), li.as_mut(), Par::Seq);
            lm.as_mut().subrows_mut(o, k).copy_from(llt.L().adjoint() * m.subrows(o, k));
            l_inv.push((o, li));
        }
        // P = (L* M) L⁻*, column block by column block
        for (o, li) in &l_inv {
            let k = li.nrows();
            p.as_mut().subcols_mut(*o, k).copy_from(lm.as_ref().subcols(*o, k) * li.adjoint());
        }
        // X = G̃ P, row block by row block; K = P* P + j(X − X*)
        let mut x = Mat::<c64>::zeros(n, n);
        for (o, li) in &l_inv {
            let k = li.nrows();
            let gt = li * g.as_ref().submatrix(*o, *o, k, k) * li.adjoint();
            x.as_mut().subrows_mut(*o, k).copy_from(&gt * p.as_ref().subrows(*o, k));
        }
        let ptp = p.adjoint() * &p;
        let jj = c64::new(0.0, 1.0);
        let k = Mat::from_fn(n, n, |r, c| {
            let a = ptp[(r, c)] + jj * (x[(r, c)] - x[(c, r)].conj());
            let b = ptp[(c, r)] + jj * (x[(c, r)] - x[(r, c)].conj());
            (a + b.conj()) * 0.5
        });
        if (0..n).any(|i| !k[(i, i)].re.is_finite()) {
            return None;
        }
        Some(Self { k, p, l_inv })
    }

    /// L⁻* X, row block by row block.
    fn apply_l_inv_adjoint(&self, x: MatRef<c64>) -> Mat<c64> {
        let mut out = Mat::<c64>::zeros(x.nrows(), x.ncols());
        for (o, li) in &self.l_inv {
            let k = li.nrows();
            out.as_mut().subrows_mut(*o, k).copy_from(li.adjoint() * x.subrows(*o, k));
        }
        out
    }
}

/// The soft maximum f_τ = λ̄ + τ log Σ exp((λ_i − λ̄)/τ) of the pencil's eigenvalues, and its
/// gradient in (D, G) projected on the structure (a smooth majorant of β², tight as τ → 0). The
/// optimisers use [`SoftPoint`], which forms the gradient only where it is needed.
#[cfg(test)]
fn soft_objective(
    m: MatRef<c64>,
    blocks: &BlockStructure,
    d: &Mat<c64>,
    g: &Mat<c64>,
    tau: f64,
) -> Option<(f64, f64, Mat<c64>, Mat<c64>)> {
    let point = SoftPoint::new(m, blocks, d, g, tau)?;
    let (gd, gg) = point.gradient(blocks);
    Some((point.f, point.eig.lams[point.eig.lams.len() - 1], gd, gg))
}

/// f_τ at one (D, G), with what its gradient needs: the eigenvectors of the whitened
/// pencil. A line search reads f at every trial and the gradient at the accepted one only (on
/// the launcher's bench about a third of the quasi-Newton's trials are refused), so the
/// eigenvectors are mapped back (`v = L⁻* u`, `w = L⁻* P u`) and the gradient assembled only
/// when asked for: the same operations as forming them at once, so the same bits.
pub(super) struct SoftPoint {
    pub(super) f: f64,
    weights: Vec<f64>,
    total: f64,
    eig: PencilEigen,
}

impl SoftPoint {
    pub(super) fn new(m: MatRef<c64>, blocks: &BlockStructure, d: &Mat<c64>, g: &Mat<c64>, tau: f64) -> Option<Self> {
        let eig = PencilEigen::new(m, blocks, d, g)?;
        let (f, _, weights, total) = soft_max(&eig.lams, tau);
        Some(Self { f, weights, total, eig })
    }

    /// `(f, top)` alone, from the eigenvalues alone: a trial whose gradient is not needed yet.
    fn value(m: MatRef<c64>, blocks: &BlockStructure, d: &Mat<c64>, g: &Mat<c64>, tau: f64) -> Option<(f64, f64)> {
        let lams = PencilEigen::values(m, blocks, d, g)?;
        let (f, top, _, _) = soft_max(&lams, tau);
        Some((f, top))
    }

    /// ∂f/∂D and ∂f/∂G, block by block.
    pub(super) fn gradient(&self, blocks: &BlockStructure) -> (Mat<c64>, Mat<c64>) {
        let (lams, weights, total) = (&self.eig.lams, &self.weights, self.total);
        let n = lams.len();
        let (v, w) = self.eig.vectors();
        // The eigenvalues that weigh in the soft maximum, with their weights p_i.
        let active: Vec<usize> = (0..n).filter(|&i| weights[i] / total >= 1e-12).collect();
        let p: Vec<f64> = active.iter().map(|&i| weights[i] / total).collect();
        // Block by block, ∂f/∂D = W P W* − V P Λ V* and ∂f/∂G = j (W P V* − V P W*) (the gradient of
        // the module comment, weighted by the soft maximum), as products of the active columns:
        // one gemm each instead of a scalar loop over (eigenvalue, row, column).
        let w_act = Mat::from_fn(n, active.len(), |r, c| w[(r, active[c])]);
        let v_act = Mat::from_fn(n, active.len(), |r, c| v[(r, active[c])]);
        let w_p = Mat::from_fn(n, active.len(), |r, c| w_act[(r, c)] * p[c]);
        let v_pl = Mat::from_fn(n, active.len(), |r, c| v_act[(r, c)] * (p[c] * lams[active[c]]));
        let offs = blocks.offsets();
        let jj = c64::new(0.0, 1.0);
        let mut gd = Mat::<c64>::zeros(n, n);
        let mut gg = Mat::<c64>::zeros(n, n);
        for (bi, b) in blocks.blocks().iter().enumerate() {
            let (o, k) = (offs[bi].0, b.rows());
            let (wb, vb) = (w_act.as_ref().subrows(o, k), v_act.as_ref().subrows(o, k));
            let (wpb, vplb) = (w_p.as_ref().subrows(o, k), v_pl.as_ref().subrows(o, k));
            match b {
                Block::RepeatedReal(_) | Block::RepeatedComplex(_) => {
                    let dblk = wpb * wb.adjoint() - vplb * vb.adjoint();
                    gd.as_mut().submatrix_mut(o, o, k, k).copy_from(&dblk);
                    if matches!(b, Block::RepeatedReal(_)) {
                        let x = wpb * vb.adjoint();
                        for r in 0..k {
                            for c in 0..k {
                                gg[(o + r, o + c)] = jj * (x[(r, c)] - x[(c, r)].conj());
                            }
                        }
                    }
                }
                Block::FullComplex { .. } => {
                    let mut t = 0.0;
                    for c in 0..active.len() {
                        for r in 0..k {
                            t += (wpb[(r, c)] * wb[(r, c)].conj()).re - (vplb[(r, c)] * vb[(r, c)].conj()).re;
                        }
                    }
                    for r in 0..k {
                        gd[(o + r, o + r)] = c64::new(t / k as f64, 0.0);
                    }
                }
            }
        }
        (gd, gg)
    }
}

/// f_τ of ascending eigenvalues, the top one, the weights exp((λ_i − λ̄)/τ) and their sum.
fn soft_max(lams: &[f64], tau: f64) -> (f64, f64, Vec<f64>, f64) {
    let top = lams[lams.len() - 1];
    let weights: Vec<f64> = lams.iter().map(|l| ((l - top) / tau).exp()).collect();
    let total: f64 = weights.iter().sum();
    (top + tau * total.ln(), top, weights, total)
}

/// The D-G upper bound by descent; `blocks` must have square blocks only.
pub fn upper_bound_descent(
    m: MatRef<c64>,
    blocks: &BlockStructure,
    settings: &DescentSettings,
) -> Result<DescentBound, MuError> {
    let n = m.nrows();
    if m.ncols() != n || blocks.blocks().iter().any(|b| b.rows() != b.cols()) {
        return Err(MuError::InvalidStructure("the descent bound handles square blocks only".into()));
    }
    // Start: Osborne's balancing, D = diag(d_i² I), whichever orientation certifies lower.
    let (mut d, _) = osborne_dg_scaling(m, blocks, 50);
    let mut g = Mat::<c64>::zeros(n, n);
    let top0 = PencilEigen::values(m, blocks, &d, &g)
        .map(|lams| lams[lams.len() - 1])
        .ok_or_else(|| MuError::Linalg { what: "descent start", detail: "D not positive definite".into() })?;
    let (mut best, mut best_d, mut best_g) = (top0, d.clone(), g.clone());
    let mut iterations = 0;
    // Smoothing continuation: τ from 10 % of β² down to 10⁻⁵ of it.
    for tau_rel in [1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5] {
        let tau = tau_rel * best.max(1e-300);
        let Some(start) = SoftPoint::new(m, blocks, &d, &g, tau) else { break };
        let mut f = start.f;
        // Where the next iteration's gradient is taken: the level's start, evaluated, or the
        // accepted trial's scalings before their rescaling by c, with the factor 1/c the
        // gradient takes. A trial is evaluated for f alone, and the accepted one decomposed
        // again only if the level goes on (at one step a level, the start's case, it does not).
        let mut point = Some(start);
        let mut accepted_at: Option<(Mat<c64>, Mat<c64>)> = None;
        let mut grad_scale = 1.0;
        for _ in 0..settings.max_iterations / 9 + 1 {
            iterations += 1;
            let here = match (point.take(), accepted_at.take()) {
                (Some(p), _) => Some(p),
                (None, Some((d_acc, g_acc))) => SoftPoint::new(m, blocks, &d_acc, &g_acc, tau),
                (None, None) => None,
            };
            let Some(here) = here else { break };
            let (mut gd, mut gg) = here.gradient(blocks);
            if grad_scale != 1.0 {
                gd *= faer::Scale(c64::new(grad_scale, 0.0));
                gg *= faer::Scale(c64::new(grad_scale, 0.0));
            }
            let grad_norm2 = gd.squared_norm_l2() + gg.squared_norm_l2();
            if grad_norm2 == 0.0 || !grad_norm2.is_finite() {
                break;
            }
            let mut t = 0.5 * d.norm_l2() / grad_norm2.sqrt();
            let mut accepted = None;
            for _ in 0..40 {
                let d_new = &d - &gd * faer::Scale(c64::new(t, 0.0));
                let g_new = &g - &gg * faer::Scale(c64::new(t, 0.0));
                if let Some((f_trial, top_trial)) = SoftPoint::value(m, blocks, &d_new, &g_new, tau) {
                    if f_trial <= f - 1e-4 * t * grad_norm2 {
                        accepted = Some((d_new, g_new, f_trial, top_trial));
                        break;
                    }
                }
                t *= 0.5;
            }
            let Some((d_new, g_new, f_new, top_new)) = accepted else { break };
            // β² is invariant under (D, G) → c (D, G): keep ‖D‖ = √n (the gradient scales as 1/c).
            let c = (n as f64).sqrt() / d_new.norm_l2().max(1e-300);
            d = &d_new * faer::Scale(c64::new(c, 0.0));
            g = &g_new * faer::Scale(c64::new(c, 0.0));
            (accepted_at, grad_scale) = (Some((d_new, g_new)), 1.0 / c);
            let improvement = (f - f_new) / f.abs().max(1e-300);
            f = f_new;
            if top_new < best {
                (best, best_d, best_g) = (top_new, d.clone(), g.clone());
            }
            if improvement < settings.rel_tol {
                break;
            }
        }
    }
    let (d, g) = (best_d, best_g);
    let value = certify_upper_bound(m, d.as_ref(), d.as_ref(), g.as_ref())?;
    Ok(DescentBound { value, d, g, iterations })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mu::quasi_newton::upper_bound_quasi_newton;

    /// The gradient formula against central differences of β² along random Hermitian directions.
    #[test]
    fn descent_gradient_matches_finite_differences() {
        let mut rng = crate::test_models::XorShift(7);
        let mut rnd = || rng.centred();
        let n = 4;
        let m = Mat::from_fn(n, n, |_, _| c64::new(rnd(), rnd()));
        let d =
            Mat::from_fn(n, n, |i, j| if i == j { c64::new(1.0 + 0.2 * i as f64, 0.0) } else { c64::new(0.0, 0.0) });
        let g = Mat::from_fn(n, n, |i, j| if i == j { c64::new(0.1, 0.0) } else { c64::new(0.0, 0.0) });
        // one repeated real block of all four rows: D and G full Hermitian
        let one_block = BlockStructure::from_mussv(&[[-4, 0]]).unwrap();
        let (lam, v, w) = pencil_top(m.as_ref(), &one_block, &d, &g).unwrap();
        for _ in 0..5 {
            let mut dd = Mat::from_fn(n, n, |_, _| c64::new(rnd(), rnd()));
            dd = Mat::from_fn(n, n, |i, j| (dd[(i, j)] + dd[(j, i)].conj()) * 0.5);
            let mut dg = Mat::from_fn(n, n, |_, _| c64::new(rnd(), rnd()));
            dg = Mat::from_fn(n, n, |i, j| (dg[(i, j)] + dg[(j, i)].conj()) * 0.5);
            let h = 1e-6;
            let f = |t: f64| {
                pencil_top(
                    m.as_ref(),
                    &one_block,
                    &(&d + &dd * faer::Scale(c64::new(t, 0.0))),
                    &(&g + &dg * faer::Scale(c64::new(t, 0.0))),
                )
                .unwrap()
                .0
            };
            let fd = (f(h) - f(-h)) / (2.0 * h);
            let jj = c64::new(0.0, 1.0);
            let mut an = 0.0;
            for a in 0..n {
                for b in 0..n {
                    let gd = w[a] * w[b].conj() - v[a] * v[b].conj() * lam;
                    let gg = jj * (w[a] * v[b].conj() - v[a] * w[b].conj());
                    an += (dd[(a, b)].conj() * gd).re + (dg[(a, b)].conj() * gg).re;
                }
            }
            assert!(
                (an - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                "analytic {an} vs finite differences {fd} (β² = {lam})"
            );
        }
    }

    /// A line search's trials are judged on the eigenvalues alone (`PencilEigen::values`), its
    /// gradients taken from the full decomposition (`PencilEigen::new`): below 128 rows the two
    /// must give the same bits, or a bound would depend on which trials were refused. Checked on
    /// random pencils of the launcher's structure (61 rows) and of a small one, with G ≠ 0; a
    /// faer upgrade that changes this fails here.
    #[test]
    fn eigenvalues_alone_are_the_same_bits_as_with_the_eigenvectors() {
        let mut rng = crate::test_models::XorShift(41);
        let mut rnd = || rng.centred();
        for mussv in [&[[-10, 0], [-33, 0], [-6, 0], [-12, 0]][..], &[[-3, 0], [2, 0], [-2, 0]][..]] {
            let bs = BlockStructure::from_mussv(mussv).unwrap();
            let n = bs.delta_rows();
            for _ in 0..5 {
                let m = Mat::from_fn(n, n, |_, _| c64::new(rnd(), rnd()));
                let d = Mat::from_fn(
                    n,
                    n,
                    |i, j| if i == j { c64::new(1.0 + rnd().abs(), 0.0) } else { c64::new(0.0, 0.0) },
                );
                let g = Mat::from_fn(n, n, |i, j| if i == j { c64::new(0.3 * rnd(), 0.0) } else { c64::new(0.0, 0.0) });
                let full = PencilEigen::new(m.as_ref(), &bs, &d, &g).unwrap();
                let alone = PencilEigen::values(m.as_ref(), &bs, &d, &g).unwrap();
                assert_eq!(full.lams.len(), alone.len());
                for (a, b) in full.lams.iter().zip(&alone) {
                    assert_eq!(a.to_bits(), b.to_bits(), "n = {n}: {a:e} with the eigenvectors, {b:e} alone");
                }
            }
        }
    }

    /// The block-by-block pencil against the general one the certificate uses
    /// (`upper::whitened_pencil`: H formed, then two triangular solves): the same K to round-off,
    /// and its eigenvectors mapped back are the pencil's own, H v = λ D v with W = M V.
    #[test]
    fn block_pencil_equals_the_general_whitened_pencil() {
        let mut rng = crate::test_models::XorShift(23);
        let mut rnd = || rng.centred();
        let bs = BlockStructure::from_mussv(&[[-3, 0], [2, 0], [2, 2], [-1, 0]]).unwrap();
        let n = bs.delta_rows();
        let m = Mat::from_fn(n, n, |_, _| c64::new(rnd(), rnd()));
        // block-diagonal Hermitian D > 0 (d I on the full block) and G (repeated real blocks only)
        let mut d = Mat::<c64>::zeros(n, n);
        let mut g = Mat::<c64>::zeros(n, n);
        for (bi, b) in bs.blocks().iter().enumerate() {
            let (o, k) = (bs.offsets()[bi].0, b.rows());
            let a = Mat::from_fn(k, k, |_, _| c64::new(rnd(), rnd()));
            let blk = &a * a.adjoint() + Mat::<c64>::identity(k, k) * faer::Scale(c64::new(0.3, 0.0));
            for r in 0..k {
                for c in 0..k {
                    d[(o + r, o + c)] = match b {
                        Block::FullComplex { .. } => {
                            if r == c {
                                blk[(0, 0)]
                            } else {
                                c64::new(0.0, 0.0)
                            }
                        }
                        _ => blk[(r, c)],
                    };
                }
            }
            if let Block::RepeatedReal(_) = b {
                let x = Mat::from_fn(k, k, |_, _| c64::new(rnd(), rnd()));
                for r in 0..k {
                    for c in 0..k {
                        g[(o + r, o + c)] = (x[(r, c)] + x[(c, r)].conj()) * 0.5;
                    }
                }
            }
        }
        let (k_ref, _) = crate::mu::upper::whitened_pencil(m.as_ref(), d.as_ref(), d.as_ref(), g.as_ref()).unwrap();
        let pencil = BlockPencil::new(m.as_ref(), &bs, &d, &g).unwrap();
        assert!((&pencil.k - &k_ref).norm_l2() <= 1e-13 * k_ref.norm_l2(), "K differs");
        let (lams, v, w) = pencil_all(m.as_ref(), &bs, &d, &g).unwrap();
        let jj = c64::new(0.0, 1.0);
        let gm = &g * &m;
        let h = m.adjoint() * &d * &m + (&gm - gm.adjoint()) * faer::Scale(jj);
        for (i, &lam) in lams.iter().enumerate() {
            let vi = v.as_ref().col(i);
            let r = &h * vi - (&d * vi) * faer::Scale(c64::new(lam, 0.0));
            assert!(r.norm_l2() <= 1e-12 * h.norm_l2(), "H v = λ D v, residual {:e}", r.norm_l2());
            let vdv = (vi.adjoint() * &d * vi).re;
            assert!((vdv - 1.0).abs() <= 1e-12, "v* D v = {vdv}");
            assert!((&m * vi - w.as_ref().col(i)).norm_l2() <= 1e-12 * m.norm_l2());
        }
    }

    /// The soft maximum's gradient in (D, G), assembled block by block from the active
    /// eigenvectors, against central differences of f_τ along random directions in the
    /// structure (repeated real, repeated complex and full complex blocks; τ large enough for
    /// several eigenvalues to weigh).
    #[test]
    fn soft_objective_gradient_matches_finite_differences() {
        let mut rng = crate::test_models::XorShift(11);
        let mut rnd = || rng.centred();
        let blocks = BlockStructure::from_mussv(&[[-3, 0], [2, 0], [1, 1], [-2, 0]]).unwrap();
        let n = 8;
        let m = Mat::from_fn(n, n, |_, _| c64::new(rnd(), rnd()));
        let offs = blocks.offsets();
        // a Hermitian matrix in the structure: blocks only, full complex blocks scalar·I
        let mut structured = |with_full: bool| {
            let mut x = Mat::<c64>::zeros(n, n);
            for (bi, b) in blocks.blocks().iter().enumerate() {
                let (o, k) = (offs[bi].0, b.rows());
                match b {
                    Block::FullComplex { .. } => {
                        let a = if with_full { rnd() } else { 0.0 };
                        for r in 0..k {
                            x[(o + r, o + r)] = c64::new(a, 0.0);
                        }
                    }
                    Block::RepeatedComplex(_) if !with_full => {}
                    _ => {
                        for r in 0..k {
                            x[(o + r, o + r)] = c64::new(rnd(), 0.0);
                            for c in r + 1..k {
                                let z = c64::new(rnd(), rnd());
                                x[(o + r, o + c)] = z;
                                x[(o + c, o + r)] = z.conj();
                            }
                        }
                    }
                }
            }
            x
        };
        let d = &Mat::<c64>::identity(n, n) + &structured(true) * faer::Scale(c64::new(0.3, 0.0));
        let g = structured(false) * faer::Scale(c64::new(0.2, 0.0));
        for tau in [0.5, 0.05] {
            let (_, _, gd, gg) = soft_objective(m.as_ref(), &blocks, &d, &g, tau).unwrap();
            for _ in 0..4 {
                let (dd, dg) = (structured(true), structured(false));
                let h = 1e-6;
                let f = |t: f64| {
                    let dt = &d + &dd * faer::Scale(c64::new(t, 0.0));
                    let gt = &g + &dg * faer::Scale(c64::new(t, 0.0));
                    soft_objective(m.as_ref(), &blocks, &dt, &gt, tau).unwrap().0
                };
                let fd = (f(h) - f(-h)) / (2.0 * h);
                let mut an = 0.0;
                for a in 0..n {
                    for b in 0..n {
                        an += (dd[(a, b)].conj() * gd[(a, b)]).re + (dg[(a, b)].conj() * gg[(a, b)]).re;
                    }
                }
                assert!(
                    (an - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "τ = {tau}: analytic {an} vs finite differences {fd}"
                );
            }
        }
    }

    /// Against the SDP bound and the lower bound on random mixed problems: never below the lower
    /// bound (it is certified), and within a few per cent of the SDP optimum.
    #[test]
    fn descent_bound_is_valid_and_close_to_the_sdp_bound() {
        let mut rng = crate::test_models::XorShift(99);
        let mut rnd = || rng.centred();
        for (case, blocks) in [vec![[-2, 0], [-2, 0], [-2, 0]], vec![[-3, 0], [1, 0], [2, 0]], vec![[-4, 0], [-2, 0]]]
            .into_iter()
            .enumerate()
        {
            let bs = BlockStructure::from_mussv(&blocks).unwrap();
            let n = bs.delta_rows();
            let m = Mat::from_fn(n, n, |_, _| c64::new(rnd(), rnd()));
            let sdp = super::super::mu_bounds(m.as_ref(), &bs, &super::super::MuSettings::default()).unwrap();
            let fast = upper_bound_descent(m.as_ref(), &bs, &DescentSettings::default()).unwrap();
            println!(
                "case {case}: lower {:.6}, SDP upper {:.6}, descent {:.6} in {} iterations",
                sdp.lower, sdp.upper, fast.value, fast.iterations
            );
            assert!(fast.value >= sdp.lower * (1.0 - 1e-9), "below the lower bound");
            // Cases 0 and 1 reach the SDP optimum to 0.4 % and 0.01 %; case 2 stalls at a
            // non-smooth point 35 % above it (measured): valid, looser. The SDP stays the
            // reference where its cost allows.
            let allowed = if case == 2 { 1.4 } else { 1.01 };
            assert!(fast.value <= sdp.upper * allowed, "descent {} vs SDP {}", fast.value, sdp.upper);
            // The quasi-Newton bound (200 steps): measured 0.45 %, 0.02 % and 9.7 % above the
            // SDP (1.9 %, 0.1 % and 11 % before its first smoothing level became 10⁻³), and on
            // case 2 tighter than steepest descent (0.543 against 0.668).
            let qn = upper_bound_quasi_newton(
                m.as_ref(),
                &bs,
                &DescentSettings { max_iterations: 200, ..DescentSettings::default() },
            )
            .unwrap();
            println!("case {case}: quasi-Newton {:.6} in {} iterations", qn.value, qn.iterations);
            assert!(qn.value >= sdp.lower * (1.0 - 1e-9), "quasi-Newton below the lower bound");
            let allowed = [1.01, 1.005, 1.12][case];
            assert!(qn.value <= sdp.upper * allowed, "quasi-Newton {} vs SDP {}", qn.value, sdp.upper);
            if case == 2 {
                assert!(qn.value < 0.9 * fast.value, "quasi-Newton {} vs descent {}", qn.value, fast.value);
            }
            // the returned scalings certify the returned value on M itself
            let again = certify_upper_bound(m.as_ref(), qn.d.as_ref(), qn.d.as_ref(), qn.g.as_ref()).unwrap();
            assert!((again - qn.value).abs() <= 1e-12 * qn.value, "{again} vs {}", qn.value);
        }
    }
}
