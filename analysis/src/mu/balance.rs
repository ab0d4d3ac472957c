//! Osborne balancing of the block-norm matrix: a cheap diagonal D with
//! σ̄(D M D⁻¹) close to inf_D σ̄(D M D⁻¹), the complex-µ upper bound
//! (Osborne 1960; used for µ by Packard & Doyle 1993, §9). It starts the
//! bisection with a good upper end and preconditions M for the SDP.
//!
//! With a_ij = ‖M_{z_i, w_j}‖_F (the block of M from Δ_j's output w_j to
//! Δ_i's input z_i) and one positive scalar d_i per uncertainty block, the
//! scaled block is a_ij d_i / d_j. Osborne's iteration minimises the
//! Frobenius norm Σ a_ij² d_i² / d_j² one d_i at a time; the minimiser in
//! u = d_i² of u R + C / u is u = √(C / R).
use faer::{c64, Mat, MatRef, Side};

use super::structure::BlockStructure;
use super::upper::whitened_pencil;

/// Per-block scaling d_i > 0 (normalised to max 1).
pub fn osborne_block_scaling(m: MatRef<c64>, blocks: &BlockStructure, sweeps: usize) -> Vec<f64> {
    let nb = blocks.blocks().len();
    let offs = blocks.offsets();
    let mut a = vec![vec![0.0f64; nb]; nb];
    for (i, bi) in blocks.blocks().iter().enumerate() {
        for (j, bj) in blocks.blocks().iter().enumerate() {
            let blk = m.submatrix(offs[i].1, offs[j].0, bi.cols(), bj.rows());
            a[i][j] = blk.norm_l2();
        }
    }
    let mut d = vec![1.0f64; nb];
    for _ in 0..sweeps {
        let mut changed = 0.0f64;
        for i in 0..nb {
            let (mut r, mut c) = (0.0, 0.0);
            for j in 0..nb {
                if j != i {
                    r += a[i][j].powi(2) / d[j].powi(2);
                    c += a[j][i].powi(2) * d[j].powi(2);
                }
            }
            if r > 0.0 && c > 0.0 {
                let new = (c / r).sqrt().sqrt();
                changed = changed.max((new / d[i] - 1.0).abs());
                d[i] = new;
            }
        }
        if changed < 1e-10 {
            break;
        }
    }
    let top = d.iter().copied().fold(0.0, f64::max);
    d.iter().map(|x| x / top).collect()
}

/// Osborne's scaling as the D of the D-G bound with G = 0: D_w = diag(d_i^{±2} I) on Δ's w
/// rows, D_z the same on its z columns, in whichever orientation gives the lower top
/// eigenvalue of the pencil (M* D_z M, D_w) (the start of the descent bounds, and the
/// scalings of the interval certificate where no D-G bound was computed).
pub fn osborne_dg_scaling(m: MatRef<c64>, blocks: &BlockStructure, sweeps: usize) -> (Mat<c64>, Mat<c64>) {
    let d = osborne_block_scaling(m, blocks, sweeps);
    let offs = blocks.offsets();
    let (nw, nz) = (blocks.delta_rows(), blocks.delta_cols());
    let with = |pow: f64| {
        let mut d_w = Mat::<c64>::zeros(nw, nw);
        let mut d_z = Mat::<c64>::zeros(nz, nz);
        for (i, b) in blocks.blocks().iter().enumerate() {
            let (wo, zo) = offs[i];
            for k in 0..b.rows() {
                d_w[(wo + k, wo + k)] = c64::new(d[i].powf(pow), 0.0);
            }
            for k in 0..b.cols() {
                d_z[(zo + k, zo + k)] = c64::new(d[i].powf(pow), 0.0);
            }
        }
        (d_w, d_z)
    };
    let top = |(d_w, d_z): &(Mat<c64>, Mat<c64>)| -> f64 {
        let g = Mat::<c64>::zeros(nw, nz);
        whitened_pencil(m, d_w.as_ref(), d_z.as_ref(), g.as_ref())
            .ok()
            .and_then(|(k, _)| k.self_adjoint_eigen(Side::Lower).ok())
            .map(|e| (0..nw).map(|i| e.S().column_vector()[i].re).collect::<Vec<f64>>())
            .filter(|l| l.iter().all(|x| x.is_finite()))
            .and_then(|l| l.last().copied())
            .unwrap_or(f64::INFINITY)
    };
    let (plus, minus) = (with(2.0), with(-2.0));
    if top(&plus) <= top(&minus) {
        plus
    } else {
        minus
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mu_osborne_balances_a_two_by_two_to_the_geometric_mean() {
        // M = [[0, 4], [1, 0]] with two scalar blocks: d1²·4/d2²... the
        // balanced off-diagonals are both √(4·1) = 2 (closed form).
        let m = Mat::from_fn(2, 2, |i, j| {
            c64::new(
                if (i, j) == (0, 1) {
                    4.0
                } else if (i, j) == (1, 0) {
                    1.0
                } else {
                    0.0
                },
                0.0,
            )
        });
        let s = BlockStructure::from_mussv(&[[1, 1], [1, 1]]).unwrap();
        let d = osborne_block_scaling(m.as_ref(), &s, 50);
        let scaled01 = 4.0 * d[0] / d[1];
        let scaled10 = d[1] / d[0];
        assert!((scaled01 - 2.0).abs() < 1e-9 && (scaled10 - 2.0).abs() < 1e-9);
    }
}
