//! Small symmetric positive-definite systems of the articulated-body algorithm: the joint
//! inertia `D = Sᵀ IA S` (nᵢ × nᵢ, nᵢ ≤ 6) and the free joint's `IA` itself.
//!
//! * [`spd_inverse2`]: the universal joints' 2 × 2 in closed form.
//! * [`spd_inverse6`]: the 6 × 6 inverse in 3 × 3 blocks, each inverted in closed form by its
//!   cofactors. The simulator's launcher meets two 6 × 6 systems per derivative (the free
//!   joint's IA and the modal joint's D); an LDLᵀ factorisation of them is a chain of six
//!   dependent divisions and substitutions, and its solves two more triangular chains, where
//!   the blocks need two divisions and then products that run side by side.
//! * [`small_ldl`], [`ldl_solve`] and [`small_spd_inverse`]: LDLᵀ for any size up to six
//!   (the joints of three to five dofs), and the second method the block inverse is tested
//!   against.
//!
//! Both refuse a matrix that is not positive definite with the same pivot: the `j`-th pivot of
//! the LDLᵀ factorisation, `d_j = Δ_j / Δ_{j−1}` with `Δ_j` the `j`-th leading principal minor
//! (Golub and Van Loan, *Matrix Computations*, 4th ed., Theorem 4.2.1 and §4.1.1), refused when
//! it is NaN or at most 1e-14 of the largest diagonal entry.

use nalgebra::{Matrix2, Matrix3, Matrix6, Vector6};

/// Relative size under which a pivot counts as zero (of the largest diagonal entry).
const PIVOT_TOLERANCE: f64 = 1e-14;

/// The inverse of a symmetric 6 × 6 matrix, or the first offending LDLᵀ pivot if it is not
/// positive definite. With `m = [A B; Bᵀ C]` (3 × 3 blocks), `F = A⁻¹ B` and the Schur
/// complement `S = C − Bᵀ F`:
/// `m⁻¹ = [A⁻¹ + F S⁻¹ Fᵀ, −F S⁻¹; −S⁻¹ Fᵀ, S⁻¹]` (Golub and Van Loan §3.2.10 and §4.2.6).
/// The pivots of `m` are those of `A` and then those of `S`.
pub(crate) fn spd_inverse6(m: &Matrix6<f64>) -> Result<Matrix6<f64>, f64> {
    let tol = PIVOT_TOLERANCE * (0..6).map(|k| m[(k, k)].abs()).fold(0.0, f64::max);
    let (a, b, c) = (block3(m, 0, 0), block3(m, 0, 3), block3(m, 3, 3));
    let a_inv = sym3_inverse(&a, tol)?;
    let f = a_inv * b;
    let s = symmetrised(&(c - b.transpose() * f));
    let s_inv = sym3_inverse(&s, tol)?;
    let f_s = f * s_inv;
    let top_left = symmetrised(&(a_inv + f_s * f.transpose()));
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&top_left);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-f_s));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-f_s.transpose()));
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&s_inv);
    Ok(out)
}

/// The inverse of a symmetric 2 × 2 matrix in closed form from its LDLᵀ pivots `d₁₁` and
/// `d₂₂ − d₂₁² / d₁₁`, or the first of them that is NaN or at most the tolerance (of the larger
/// diagonal entry): the universal joints' D.
pub(crate) fn spd_inverse2(d: &Matrix2<f64>) -> Result<Matrix2<f64>, f64> {
    let tol = PIVOT_TOLERANCE * d[(0, 0)].abs().max(d[(1, 1)].abs());
    let refused = |x: f64| x.is_nan() || x <= tol;
    if refused(d[(0, 0)]) {
        return Err(d[(0, 0)]);
    }
    let s1 = d[(1, 1)] - d[(1, 0)] * d[(1, 0)] / d[(0, 0)];
    if refused(s1) {
        return Err(s1);
    }
    let det = d[(0, 0)] * s1;
    Ok(Matrix2::new(d[(1, 1)], -d[(1, 0)], -d[(0, 1)], d[(0, 0)]) / det)
}

/// The 3 × 3 block of `m` from `(r, c)`, entry by entry: a view's `into_owned` goes through
/// nalgebra's generic iterator copy, which was 2 % of a modal flight.
#[inline]
fn block3(m: &Matrix6<f64>, r: usize, c: usize) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m[(r + i, c + j)])
}

/// `(m + mᵀ) / 2`: a product of symmetric factors is symmetric only to rounding; the inverse is
/// returned exactly symmetric (its test checks it), as the matrix it inverts is.
fn symmetrised(m: &Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

/// The inverse of a symmetric 3 × 3 matrix by its cofactors (the upper triangle read), or the
/// first LDLᵀ pivot at most `tol`: `a₁₁`, `Δ₂ / a₁₁`, `det / Δ₂`. The pivots are compared
/// multiplied out (`Δ₂ ≤ tol a₁₁`, with `a₁₁ > 0` by then), so that the only division on the
/// way to the inverse is `1 / det`.
fn sym3_inverse(m: &Matrix3<f64>, tol: f64) -> Result<Matrix3<f64>, f64> {
    let (a, b, c) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (d, e, f) = (m[(1, 1)], m[(1, 2)], m[(2, 2)]);
    let refused = |x: f64, floor: f64| x.is_nan() || x <= floor;
    if refused(a, tol) {
        return Err(a);
    }
    // cofactors; c22 = Δ₂
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    if refused(c22, tol * a) {
        return Err(c22 / a);
    }
    let det = a * c00 + b * c01 + c * c02;
    if refused(det, tol * c22) {
        return Err(det / c22);
    }
    let inv_det = 1.0 / det;
    Ok(Matrix3::new(c00, c01, c02, c01, c11, c12, c02, c12, c22) * inv_det)
}

/// Inverse of the symmetric positive-definite top-left `n × n` block of `d`
/// (n ≤ 6) by LDLᵀ, in a fixed-size matrix (no allocation). Returns the
/// offending pivot if the block is not positive definite.
pub(crate) fn small_spd_inverse(d: &Matrix6<f64>, n: usize) -> Result<Matrix6<f64>, f64> {
    let mut out = Matrix6::zeros();
    if n == 1 {
        // The common revolute case.
        if d[(0, 0)].is_nan() || d[(0, 0)] <= 0.0 {
            return Err(d[(0, 0)]);
        }
        out[(0, 0)] = 1.0 / d[(0, 0)];
        return Ok(out);
    }
    let l = small_ldl(d, n)?;
    for c in 0..n {
        let mut e = Vector6::zeros();
        e[c] = 1.0;
        out.set_column(c, &ldl_solve(&l, n, &e));
    }
    Ok(out)
}

/// The factorisation `L diag(d) Lᵀ` of the top-left `n × n` block of `m`
/// (L unit lower triangular), stored in one matrix: L below the diagonal and
/// `1 / d_j` on it, so that [`ldl_solve`] multiplies where a Cholesky solve
/// would take square roots and divide. `d_j` is the square of the Cholesky
/// pivot `L_jj`; the offending `d_j` is returned if the block is not positive
/// definite (relative to its largest diagonal entry).
pub(crate) fn small_ldl(m: &Matrix6<f64>, n: usize) -> Result<Matrix6<f64>, f64> {
    // the size known at compile time: the loops unroll
    match n {
        6 => small_ldl_n::<6>(m),
        5 => small_ldl_n::<5>(m),
        4 => small_ldl_n::<4>(m),
        3 => small_ldl_n::<3>(m),
        2 => small_ldl_n::<2>(m),
        1 => small_ldl_n::<1>(m),
        _ => Ok(Matrix6::zeros()),
    }
}

fn small_ldl_n<const N: usize>(m: &Matrix6<f64>) -> Result<Matrix6<f64>, f64> {
    let n = N;
    let scale = (0..n).map(|k| m[(k, k)].abs()).fold(0.0, f64::max);
    let mut f = Matrix6::zeros();
    let mut d = [0.0; 6];
    for j in 0..n {
        // w_k = L_jk d_k
        let mut w = [0.0; 6];
        let mut dj = m[(j, j)];
        for k in 0..j {
            w[k] = f[(j, k)] * d[k];
            dj -= f[(j, k)] * w[k];
        }
        if dj.is_nan() || dj <= PIVOT_TOLERANCE * scale {
            return Err(dj);
        }
        d[j] = dj;
        let inv = 1.0 / dj;
        f[(j, j)] = inv;
        for i in j + 1..n {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= f[(i, k)] * w[k];
            }
            f[(i, j)] = s * inv;
        }
    }
    Ok(f)
}

/// `x` with `L diag(d) Lᵀ x = b` on the top `n` entries, the factors from [`small_ldl`].
pub(crate) fn ldl_solve(f: &Matrix6<f64>, n: usize, b: &Vector6<f64>) -> Vector6<f64> {
    match n {
        6 => ldl_solve_n::<6>(f, b),
        5 => ldl_solve_n::<5>(f, b),
        4 => ldl_solve_n::<4>(f, b),
        3 => ldl_solve_n::<3>(f, b),
        2 => ldl_solve_n::<2>(f, b),
        1 => ldl_solve_n::<1>(f, b),
        _ => Vector6::zeros(),
    }
}

fn ldl_solve_n<const N: usize>(f: &Matrix6<f64>, b: &Vector6<f64>) -> Vector6<f64> {
    let n = N;
    let mut y = Vector6::zeros();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= f[(i, k)] * y[k];
        }
        y[i] = s;
    }
    for i in 0..n {
        y[i] *= f[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= f[(k, i)] * y[k];
        }
        y[i] = s;
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::testutil::Rng;

    /// A random symmetric positive-definite matrix `G Gᵀ + ε 1` with a spread of scales
    /// (the launcher's IA mixes kg m² with kg).
    fn random_spd(rng: &mut Rng, eps: f64) -> Matrix6<f64> {
        let g = Matrix6::from_fn(|_, _| rng.uniform(-1.0, 1.0));
        let scale = Matrix6::from_diagonal(&Vector6::from_fn(|_, _| 10f64.powf(rng.uniform(-2.0, 3.0))));
        scale * (g * g.transpose() + Matrix6::identity() * eps) * scale
    }

    fn rel(a: &Matrix6<f64>, b: &Matrix6<f64>) -> f64 {
        (a - b).abs().max() / b.abs().max()
    }

    /// The block inverse against LDLᵀ (the second method) on random SPD matrices of scales
    /// spread over five decades, and `m m⁻¹ = 1`; symmetric to the last bit.
    #[test]
    fn multibody_spd_inverse6_matches_ldl_and_inverts() {
        let mut rng = Rng::new(61);
        let mut worst: f64 = 0.0;
        for _ in 0..500 {
            let m = random_spd(&mut rng, 0.1);
            let inv = spd_inverse6(&m).unwrap();
            let by_ldl = small_spd_inverse(&m, 6).unwrap();
            worst = worst.max(rel(&inv, &by_ldl));
            // m m⁻¹ = 1, row by row relative to the row's scale
            let prod = m * inv;
            for r in 0..6 {
                for c in 0..6 {
                    let want = if r == c { 1.0 } else { 0.0 };
                    let size: f64 = (0..6).map(|k| (m[(r, k)] * inv[(k, c)]).abs()).sum();
                    assert!((prod[(r, c)] - want).abs() <= 1e-11 * size.max(1.0), "({r}, {c}): {}", prod[(r, c)]);
                }
            }
            assert_eq!(inv, inv.transpose());
        }
        assert!(worst < 1e-9, "block inverse against LDLᵀ: {worst:e}");
    }

    /// Not positive definite: refused with the LDLᵀ pivot, whichever block holds it.
    #[test]
    fn multibody_spd_inverse6_refuses_with_the_ldl_pivot() {
        let mut rng = Rng::new(7);
        for j in 0..6 {
            let m = random_spd(&mut rng, 0.1);
            // make the j-th pivot negative: subtract more than it from the j-th diagonal entry
            let f = small_ldl(&m, 6).unwrap();
            let mut bad = m;
            bad[(j, j)] -= 2.0 / f[(j, j)];
            let want = small_ldl(&bad, 6).unwrap_err();
            let got = spd_inverse6(&bad).unwrap_err();
            assert!(want < 0.0, "pivot {j}: {want}");
            assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "pivot {j}: {got} against {want}");
        }
        let mut nan = Matrix6::identity();
        nan[(4, 4)] = f64::NAN;
        assert!(spd_inverse6(&nan).unwrap_err().is_nan());
        assert!(spd_inverse6(&Matrix6::zeros()).is_err());
    }

    /// The 2 × 2 closed form against LDLᵀ: the same inverse, and the same pivot refused.
    #[test]
    fn multibody_spd_inverse2_matches_ldl_and_refuses_its_pivots() {
        let mut rng = Rng::new(13);
        for _ in 0..200 {
            let m6 = random_spd(&mut rng, 0.1);
            let m = Matrix2::new(m6[(0, 0)], m6[(0, 1)], m6[(1, 0)], m6[(1, 1)]);
            let inv = spd_inverse2(&m).unwrap();
            let by_ldl = small_spd_inverse(&m6, 2).unwrap();
            for (r, c) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                assert!((inv[(r, c)] - by_ldl[(r, c)]).abs() <= 1e-9 * by_ldl.abs().max(), "{m}");
            }
            for j in 0..2 {
                let f = small_ldl(&m6, 2).unwrap();
                let mut bad = m6;
                bad[(j, j)] -= 2.0 / f[(j, j)];
                let want = small_ldl(&bad, 2).unwrap_err();
                let got = spd_inverse2(&Matrix2::new(bad[(0, 0)], bad[(0, 1)], bad[(1, 0)], bad[(1, 1)])).unwrap_err();
                assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "pivot {j}: {got} against {want}");
            }
        }
        assert!(spd_inverse2(&Matrix2::new(1.0, 0.0, 0.0, f64::NAN)).unwrap_err().is_nan());
        assert!(spd_inverse2(&Matrix2::zeros()).is_err());
    }
}
