//! A cheap D-G upper bound: one scalar d_i and one scalar g_i per block.
//!
//! Fan, Tits & Doyle's bound holds for any D in the commutant of Δ and any Hermitian G that
//! commutes with it and vanishes off the real blocks: µ_Δ(M) ≤ β when
//! M* D M + j(G M − M* G) − β² D ≼ 0. Restricting D to d_i I and G to g_i I per block keeps it a
//! valid bound (a smaller set of scalings, so a higher β than [`super::upper`] or
//! [`super::quasi_newton`] find), with only 2·(blocks) − 1 unknowns: a derivative-free search
//! (Nelder & Mead, *Computer Journal* 7, 1965) of the pencil's top eigenvalue finds it in a few
//! hundred 28 × 28 eigenvalue problems. For a real parameter whose effect is mostly a rotation
//! of a lightly damped pole (the roll rate moves the drift pair along the imaginary axis), G is
//! what separates the real bound from the complex one; this is the certificate the branch and
//! bound of [`crate::branch_bound`] uses on its boxes where the balanced bound fails.

use faer::{c64, Mat, MatRef, Side};

use super::balance::osborne_block_scaling;
use super::structure::{Block, BlockStructure};
use super::MuError;

/// Scalar scalings per block and the level β they prove.
#[derive(Debug, Clone)]
pub struct ScalarDg {
    /// d_i > 0 per block (D = d_i I on block i's rows; square blocks only).
    pub d: Vec<f64>,
    /// g_i per block (0 on complex blocks).
    pub g: Vec<f64>,
    /// The smallest β these scalings prove (exact for them).
    pub level: f64,
}

/// λ̄ of D^{-1/2} (M* D M + j(G M − M* G)) D^{-1/2} for per-row d and g (β² of the scalings).
fn top_eigenvalue(m: MatRef<c64>, d_row: &[f64], g_row: &[f64]) -> Result<f64, MuError> {
    let n = m.nrows();
    let j = c64::new(0.0, 1.0);
    let dm = Mat::from_fn(n, n, |r, c| m[(r, c)] * d_row[r]);
    let mdm = m.adjoint() * &dm;
    let k = Mat::from_fn(n, n, |a, b| {
        let v = mdm[(a, b)] + j * (m[(a, b)] * g_row[a] - m[(b, a)].conj() * g_row[b]);
        v / (d_row[a] * d_row[b]).sqrt()
    });
    let eig = k.self_adjoint_eigenvalues(Side::Lower).map_err(|e| MuError::Linalg {
        what: "Hermitian eigenvalues of the scalar D-G pencil",
        detail: format!("{e:?}"),
    })?;
    Ok(eig.last().copied().unwrap_or(0.0))
}

/// Per-row values of per-block scalars.
fn rows_of(blocks: &BlockStructure, per_block: &[f64]) -> Vec<f64> {
    blocks.blocks().iter().zip(per_block).flat_map(|(b, &v)| std::iter::repeat_n(v, b.rows())).collect()
}

/// The scalar D-G bound of M (square blocks only), searched from Osborne's D with G = 0, at most
/// `max_evaluations` eigenvalue problems; stops early once the level is below `stop_below`.
pub fn scalar_dg_bound(
    m: MatRef<c64>,
    blocks: &BlockStructure,
    max_evaluations: usize,
    stop_below: f64,
) -> Result<ScalarDg, MuError> {
    let nb = blocks.blocks().len();
    if let Some(i) = blocks.blocks().iter().position(|b| b.rows() != b.cols()) {
        return Err(MuError::InvalidStructure(format!(
            "block {i} is not square: the scalar D-G bound needs square blocks"
        )));
    }
    let real: Vec<bool> = blocks.blocks().iter().map(|b| matches!(b, Block::RepeatedReal(_))).collect();
    // Osborne's d balances D M D⁻¹; the pencil's D is its square.
    // (kept within 1e3 of each other: where a channel of M vanishes Osborne's d can reach
    // 1e-16, and the pencil's eigenvalues lose their accuracy)
    let d0: Vec<f64> = osborne_block_scaling(m, blocks, 50).into_iter().map(|x| x.max(1e-3).powi(2)).collect();
    let sigma = m.norm_l2().max(1e-300);
    // Coordinates: ln(d_i / d0_i) for i ≥ 1 (d_0 fixed: β is invariant to D, G → cD, cG), then
    // g_i / σ for the real blocks.
    let g_index: Vec<usize> = (0..nb).filter(|&i| real[i]).collect();
    let dim = nb - 1 + g_index.len();
    let unpack = |x: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let mut d = d0.clone();
        for i in 1..nb {
            d[i] = d0[i] * x[i - 1].clamp(-7.0, 7.0).exp();
        }
        let mut g = vec![0.0; nb];
        for (k, &i) in g_index.iter().enumerate() {
            g[i] = x[nb - 1 + k] * sigma * d[i];
        }
        (d, g)
    };
    let evaluations = std::cell::Cell::new(0_usize);
    let f = |x: &[f64]| -> Result<f64, MuError> {
        evaluations.set(evaluations.get() + 1);
        let (d, g) = unpack(x);
        top_eigenvalue(m, &rows_of(blocks, &d), &rows_of(blocks, &g))
    };
    let stop = if stop_below > 0.0 { stop_below * stop_below } else { f64::NEG_INFINITY };
    let finish = |x: &[f64], top: f64| {
        let (d, g) = unpack(x);
        ScalarDg { d, g, level: top.max(0.0).sqrt() }
    };
    // Nelder–Mead on the simplex (x0, x0 + h e_k): reflection 1, expansion 2, contraction ½,
    // shrink ½.
    let mut simplex: Vec<Vec<f64>> = vec![vec![0.0; dim]];
    for k in 0..dim {
        let mut v = vec![0.0; dim];
        v[k] = if k < nb - 1 { 1.0 } else { 0.3 };
        simplex.push(v);
    }
    let mut values = Vec::with_capacity(dim + 1);
    for v in &simplex {
        values.push(f(v)?);
    }
    if dim == 0 {
        return Ok(finish(&simplex[0], values[0]));
    }
    while evaluations.get() < max_evaluations {
        let mut order: Vec<usize> = (0..=dim).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        simplex = order.iter().map(|&i| simplex[i].clone()).collect();
        values = order.iter().map(|&i| values[i]).collect();
        if values[0] < stop {
            break;
        }
        let spread = (values[dim] - values[0]).abs();
        if spread <= 1e-10 * values[0].abs().max(1e-300) {
            break;
        }
        let centroid: Vec<f64> =
            (0..dim).map(|k| simplex[..dim].iter().map(|v| v[k]).sum::<f64>() / dim as f64).collect();
        let along =
            |t: f64| -> Vec<f64> { (0..dim).map(|k| centroid[k] + t * (simplex[dim][k] - centroid[k])).collect() };
        let xr = along(-1.0);
        let fr = f(&xr)?;
        if fr < values[0] {
            let xe = along(-2.0);
            let fe = f(&xe)?;
            (simplex[dim], values[dim]) = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < values[dim - 1] {
            (simplex[dim], values[dim]) = (xr, fr);
        } else {
            let (xc, fc) = if fr < values[dim] {
                let x = along(-0.5);
                let v = f(&x)?;
                (x, v)
            } else {
                let x = along(0.5);
                let v = f(&x)?;
                (x, v)
            };
            if fc < values[dim].min(fr) {
                (simplex[dim], values[dim]) = (xc, fc);
            } else {
                for i in 1..=dim {
                    let v: Vec<f64> = (0..dim).map(|k| simplex[0][k] + 0.5 * (simplex[i][k] - simplex[0][k])).collect();
                    values[i] = f(&v)?;
                    simplex[i] = v;
                }
            }
        }
    }
    let best = (0..=dim).min_by(|&a, &b| values[a].total_cmp(&values[b])).expect("a simplex");
    Ok(finish(&simplex[best], values[best]))
}

/// The scalings as the Hermitian matrices (D_w = D_z = D, G) of the D-G certificate.
pub fn scalar_dg_matrices(blocks: &BlockStructure, s: &ScalarDg) -> (Mat<c64>, Mat<c64>) {
    let d = rows_of(blocks, &s.d);
    let g = rows_of(blocks, &s.g);
    let n = d.len();
    (
        Mat::from_fn(n, n, |r, c| if r == c { c64::new(d[r], 0.0) } else { c64::new(0.0, 0.0) }),
        Mat::from_fn(n, n, |r, c| if r == c { c64::new(g[r], 0.0) } else { c64::new(0.0, 0.0) }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mu::certify_upper_bound;

    /// M = a bᵀ (rank one) with one real scalar per row: real µ = |Σ a_i b_i| in closed form
    /// (Young, Newlin & Doyle 1995 for rank-one µ; the bound is exact there with G), where the
    /// complex µ is Σ |a_i b_i|. The scalar D-G bound reaches the real value to 1e-3 and
    /// its level agrees with the general certificate to round-off.
    #[test]
    fn rank_one_real_mu_is_reached() {
        let a = [c64::new(1.0, 0.5), c64::new(-0.7, 0.2), c64::new(0.3, -0.9)];
        let b = [c64::new(0.4, -0.1), c64::new(0.8, 0.3), c64::new(-0.5, 0.6)];
        let m = Mat::from_fn(3, 3, |r, c| a[r] * b[c]);
        let blocks = BlockStructure::from_mussv(&[[-1, 0], [-1, 0], [-1, 0]]).unwrap();
        // det(I − MΔ) = 1 − Σ δ_i z_i, z_i = a_i b_i: real µ is 1 / min ‖δ‖∞ subject to
        // Σ δ_i Re z_i = 1, Σ δ_i Im z_i = 0, whose LP dual gives µ = min over x of
        // Σ |Re z_i + x Im z_i| (Young, Newlin & Doyle, IEEE TAC 40, 1995), a piecewise-linear
        // function: its minimum is at a breakpoint x = −Re z_i / Im z_i.
        let z: Vec<c64> = (0..3).map(|i| a[i] * b[i]).collect();
        let exact = z
            .iter()
            .map(|zk| -zk.re / zk.im)
            .map(|x| z.iter().map(|zi| (zi.re + x * zi.im).abs()).sum::<f64>())
            .fold(f64::INFINITY, f64::min);
        let complex: f64 = z.iter().map(|zi| zi.norm()).sum();
        let s = scalar_dg_bound(m.as_ref(), &blocks, 2_000, 0.0).unwrap();
        println!("scalar D-G {} against real µ {exact}, complex µ {complex}", s.level);
        assert!(s.level >= exact * (1.0 - 1e-9), "{} below µ = {exact}", s.level);
        assert!(s.level <= exact * 1.001, "{} against {exact}", s.level);
        let (d, g) = scalar_dg_matrices(&blocks, &s);
        let level = certify_upper_bound(m.as_ref(), d.as_ref(), d.as_ref(), g.as_ref()).unwrap();
        assert!((level - s.level).abs() <= 1e-9 * s.level, "{level} against {}", s.level);
    }
}
