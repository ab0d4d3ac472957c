//! Invariant zeros: the finite λ at which the Rosenbrock system matrix
//! S(λ) = [[A − λI, B], [C, D]] loses rank below its normal rank.
//!
//! Feeding S(λ) straight to QZ as the pencil ([[A, B], [C, D]], [[I, 0], [0, 0]]) works only for
//! square systems and leaves the infinite eigenvalues to a threshold on |β|/|α|: infinite
//! eigenvalues in a Jordan block of size k (high relative degree) are perturbed by rounding to
//! |β/α| ≈ u^{1/k}. For 1/(s + 1)⁵ in a dense realisation faer's QZ returns three spurious
//! eigenvalues of modulus 1e5 with |β/α| ≈ 1e-5 (test `high_relative_degree_dense_realisation`),
//! which no fixed threshold separates from a genuine large zero.
//!
//! We therefore use the reduction of Emami-Naeini & Van Dooren, "Computation of zeros of linear
//! multivariable systems", Automatica 18(4):415–430, 1982: orthogonal transformations and rank
//! decisions strip the infinite and the singular (non-square) structure off S(λ), leaving a
//! pencil A_z − λB_z with B_z invertible whose generalized eigenvalues are exactly the invariant
//! zeros. It works for any m and p (for p ≠ m the zeros are the points of
//! rank drop below the normal rank), and only orthogonal transformations touch the data.
//!
//! For a minimal realisation the invariant zeros are the transmission zeros; a non-minimal one
//! also reports its input- and output-decoupling zeros (uncontrollable/unobservable modes), see
//! [`crate::structure`]. Rank decisions use the tolerance 10·(n + max(m, p))·u·‖S(0)‖_F.

use faer::Mat;
use num_complex::Complex64;

use crate::state_space::StateSpace;

/// Failures of the zero computation (the numerical kernels did not converge).
#[derive(Debug, thiserror::Error)]
pub enum ZerosError {
    #[error("singular value decomposition did not converge")]
    Svd,
    #[error("generalized eigenvalue (QZ) iteration did not converge")]
    Qz,
}

/// A system quadruple during the reduction.
struct Quad {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
}

impl Quad {
    /// The dual (Aᵀ, Cᵀ, Bᵀ, Dᵀ): its system matrix is S(λ)ᵀ, so it has the same zeros.
    fn dual(&self) -> Quad {
        Quad {
            a: self.a.transpose().to_owned(),
            b: self.c.transpose().to_owned(),
            c: self.b.transpose().to_owned(),
            d: self.d.transpose().to_owned(),
        }
    }
}

/// (U, σ, V) of a full SVD.
type SvdParts = (Mat<f64>, Vec<f64>, Mat<f64>);

/// Full SVD (U, σ, V) of `m`; empty matrices give identity factors and no singular values.
fn svd(m: &Mat<f64>) -> Result<SvdParts, ZerosError> {
    let (r, c) = (m.nrows(), m.ncols());
    if r == 0 || c == 0 {
        return Ok((Mat::identity(r, r), Vec::new(), Mat::identity(c, c)));
    }
    let s = m.svd().map_err(|_| ZerosError::Svd)?;
    let sv = s.S().column_vector().iter().copied().collect();
    Ok((s.U().to_owned(), sv, s.V().to_owned()))
}

fn rank(sv: &[f64], tol: f64) -> usize {
    sv.iter().filter(|&&s| s > tol).count()
}

/// Rows `r0..r1`, columns `c0..c1` of `m` as an owned matrix.
fn block(m: &Mat<f64>, r0: usize, r1: usize, c0: usize, c1: usize) -> Mat<f64> {
    Mat::from_fn(r1 - r0, c1 - c0, |i, j| m[(r0 + i, c0 + j)])
}

/// Stacks `top` over `bottom` (same number of columns).
fn vstack(top: &Mat<f64>, bottom: &Mat<f64>) -> Mat<f64> {
    let t = top.nrows();
    Mat::from_fn(t + bottom.nrows(), top.ncols(), |i, j| if i < t { top[(i, j)] } else { bottom[(i - t, j)] })
}

/// The reduction step of Emami-Naeini & Van Dooren (1982): returns a system with the same
/// invariant zeros and D of full row rank.
///
/// One pass: (i) an orthogonal W compresses the rows of D, W[C D] = [[C₁, D₁], [C₂, 0]] with D₁
/// of full row rank σ; if σ = p we are done. (ii) The SVD C₂ = U₂ Σ V₂ᵀ gives the rank ρ of C₂ and
/// an orthogonal T = [null(C₂), range(C₂ᵀ)] with U₂ᵀ C₂ T = [[0, C̃₂], [0, 0]], C̃₂ ρ×ρ
/// invertible; zero rows of the pencil (ρ < p − σ) are dropped, they do not affect rank drops.
/// (iii) With Tᵀ on the state rows and T on the state columns the pencil becomes
///   [[A₁₁ − λI, A₁₂, B₁], [A₂₁, A₂₂ − λI, B₂], [C₁₁, C₁₂, D₁], [0, C̃₂, 0]];
/// the columns of x₂ are cleared by unimodular row operations with the invertible C̃₂ as pivot,
/// which leave the other columns untouched, so the zeros are those of the smaller system
/// (A₁₁, B₁, [A₂₁; C₁₁], [B₂; D₁]) with n − ρ states. Each pass removes ρ ≥ 1 states or stops.
fn reduce(mut q: Quad, tol: f64) -> Result<Quad, ZerosError> {
    loop {
        let (n, p) = (q.a.nrows(), q.c.nrows());
        if p == 0 {
            return Ok(q);
        }
        let (u, sv, _) = svd(&q.d)?;
        let sigma = rank(&sv, tol);
        if sigma == p {
            return Ok(q);
        }
        let ut = u.transpose().to_owned();
        let wc = &ut * &q.c;
        let wd = &ut * &q.d;
        let c1 = block(&wc, 0, sigma, 0, n);
        let d1 = block(&wd, 0, sigma, 0, wd.ncols());
        let c2 = block(&wc, sigma, p, 0, n);
        let (_, sv2, v2) = svd(&c2)?;
        let rho = rank(&sv2, tol);
        if rho == 0 {
            // [C₂ 0] is (numerically) zero: those rows carry no information.
            return Ok(Quad { a: q.a, b: q.b, c: c1, d: d1 });
        }
        // T = [V₂(:, ρ..n), V₂(:, 0..ρ)]: null space of C₂ first, its row space last.
        let t = Mat::from_fn(n, n, |i, j| if j < n - rho { v2[(i, rho + j)] } else { v2[(i, j - (n - rho))] });
        let tt = t.transpose().to_owned();
        let at = &(&tt * &q.a) * &t;
        let bt = &tt * &q.b;
        let c1t = &c1 * &t;
        let k = n - rho;
        q = Quad {
            a: block(&at, 0, k, 0, k),
            b: block(&bt, 0, k, 0, bt.ncols()),
            c: vstack(&block(&at, k, n, 0, k), &block(&c1t, 0, sigma, 0, k)),
            d: vstack(&block(&bt, k, n, 0, bt.ncols()), &d1),
        };
    }
}

/// Invariant zeros of `ss`, sorted by real then imaginary part.
///
/// Any shape (m ≠ p allowed). After the reduction of the system and then of its dual, D_f is
/// square and invertible; the orthogonal V with [C_f D_f]V = [0, D̂] (the null space of
/// [C_f D_f] from its SVD) gives [A_f − λI, B_f]·V(:, null) = A_z − λB_z, an n_f × n_f pencil
/// with B_z invertible (the final step of Emami-Naeini & Van Dooren 1982), solved by QZ. β is
/// therefore bounded away from zero in exact arithmetic; an eigenvalue with
/// |β| ≤ 100·n·u·‖B_z‖_F is still discarded as infinite.
pub fn invariant_zeros(ss: &StateSpace) -> Result<Vec<Complex64>, ZerosError> {
    let (n, m, p) = (ss.a.nrows(), ss.b.ncols(), ss.c.nrows());
    let sys_norm = {
        let sq = |x: &Mat<f64>| x.norm_l2().powi(2);
        (sq(&ss.a) + sq(&ss.b) + sq(&ss.c) + sq(&ss.d)).sqrt()
    };
    let tol = 10.0 * (n + m.max(p)) as f64 * f64::EPSILON * sys_norm.max(f64::MIN_POSITIVE);

    let q = Quad { a: ss.a.clone(), b: ss.b.clone(), c: ss.c.clone(), d: ss.d.clone() };
    let q = reduce(q, tol)?;
    let q = reduce(q.dual(), tol)?.dual();

    let nf = q.a.nrows();
    if nf == 0 {
        return Ok(Vec::new());
    }
    // D_f is square: `reduce` left it of full row rank, the dual pass of full column rank, and
    // the dual pass keeps the row rank (its new D, [B₂; D₁]ᵀ, contains the old one).
    let r = q.d.nrows();
    debug_assert_eq!(q.d.ncols(), r);
    let width = nf + q.d.ncols();
    let cd = Mat::from_fn(r, width, |i, j| if j < nf { q.c[(i, j)] } else { q.d[(i, j - nf)] });
    // [C_f D_f] has rank r (it contains the invertible D_f), so the last nf right singular
    // vectors span its null space N; A_z = [A_f B_f]N and B_z = [I 0]N.
    let (_, _, v) = svd(&cd)?;
    let null = block(&v, 0, width, width - nf, width);
    let ab = Mat::from_fn(nf, width, |i, j| if j < nf { q.a[(i, j)] } else { q.b[(i, j - nf)] });
    let az = &ab * &null;
    let bz = block(&null, 0, nf, 0, nf);
    square_pencil_zeros(&az, &bz)
}

/// Generalized eigenvalues (α, β) of a real square pencil, λ = α/β, through faer's QZ.
///
/// The low-level `gevd_real` is called without eigenvectors: `Mat::generalized_eigen` always
/// asks for right eigenvectors and, in faer 0.24.4, under-sizes its scratch for that step on
/// small pencils (a panic in `qz_to_gevd_real`, seen for n = 1 and 2); we need only the
/// eigenvalues.
fn generalized_eigenvalues(a: &Mat<f64>, b: &Mat<f64>) -> Result<Vec<(Complex64, f64)>, ZerosError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd::ComputeEigenvectors;
    use faer::linalg::gevd;
    let n = a.nrows();
    let (mut a, mut b) = (a.clone(), b.clone());
    let mut re = faer::diag::Diag::<f64>::zeros(n);
    let mut im = faer::diag::Diag::<f64>::zeros(n);
    let mut beta = faer::diag::Diag::<f64>::zeros(n);
    let par = faer::Par::Seq;
    let req = gevd::gevd_scratch::<f64>(n, ComputeEigenvectors::No, ComputeEigenvectors::No, par, Default::default());
    let mut buf = MemBuffer::new(req.or(faer::linalg::temp_mat_scratch::<f64>(n, 2)));
    gevd::gevd_real(
        a.as_mut(),
        b.as_mut(),
        re.as_mut(),
        im.as_mut(),
        beta.as_mut(),
        None,
        None,
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|_| ZerosError::Qz)?;
    // A complex pair occupies two consecutive slots; only the first slot's (α, β) is reliable
    // in faer 0.24.4 (the second β repeats the first while α₂ is rescaled), so the second is
    // taken as the conjugate of the first — as faer's own `real_to_cplx` does.
    let (re, im, beta) = (re.column_vector(), im.column_vector(), beta.column_vector());
    let mut out = Vec::with_capacity(n);
    let mut j = 0;
    while j < n {
        let alpha = Complex64::new(re[j], im[j]);
        out.push((alpha, beta[j]));
        if im[j] != 0.0 && j + 1 < n {
            out.push((alpha.conj(), beta[j]));
            j += 1;
        }
        j += 1;
    }
    Ok(out)
}

/// Finite generalized eigenvalues of a square pencil (A, B) whose B is (near) invertible.
fn square_pencil_zeros(az: &Mat<f64>, bz: &Mat<f64>) -> Result<Vec<Complex64>, ZerosError> {
    let k = az.nrows();
    if k == 0 {
        return Ok(Vec::new());
    }
    let inf_tol = 100.0 * k as f64 * f64::EPSILON * bz.norm_l2();
    let mut zeros: Vec<Complex64> = generalized_eigenvalues(az, bz)?
        .into_iter()
        .filter(|(_, beta)| beta.abs() > inf_tol)
        .map(|(alpha, beta)| alpha / beta)
        .collect();
    zeros.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    Ok(zeros)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::c64;

    fn ss(a: Mat<f64>, b: Mat<f64>, c: Mat<f64>, d: Mat<f64>) -> StateSpace {
        StateSpace::unnamed(a, b, c, d).unwrap()
    }

    fn from_rows(rows: &[&[f64]]) -> Mat<f64> {
        let c = rows.first().map_or(0, |r| r.len());
        Mat::from_fn(rows.len(), c, |i, j| rows[i][j])
    }

    /// Smallest singular value of S(z) relative to ‖S(0)‖: ~u at a true zero.
    fn rank_drop(sys: &StateSpace, z: Complex64) -> f64 {
        let (n, m, p) = (sys.a.nrows(), sys.b.ncols(), sys.c.nrows());
        let s = Mat::<c64>::from_fn(n + p, n + m, |i, j| {
            let v = match (i < n, j < n) {
                (true, true) => sys.a[(i, j)],
                (true, false) => sys.b[(i, j - n)],
                (false, true) => sys.c[(i - n, j)],
                (false, false) => sys.d[(i - n, j - n)],
            };
            c64::new(v, 0.0) - if i == j && i < n { z } else { c64::new(0.0, 0.0) }
        });
        let sv = s.singular_values().unwrap();
        sv[sv.len() - 1] / sv[0]
    }

    fn assert_zeros(found: &[Complex64], expected: &[Complex64], tol: f64) {
        assert_eq!(found.len(), expected.len(), "found {found:?}, expected {expected:?}");
        for e in expected {
            assert!(found.iter().any(|f| (f - e).norm() <= tol * e.norm().max(1.0)), "{e} not in {found:?}");
        }
    }

    /// (s + 2)/((s + 1)(s + 3)) = (s + 2)/(s² + 4s + 3), controllable canonical form.
    #[test]
    fn siso_zero() {
        let sys = ss(
            from_rows(&[&[0.0, 1.0], &[-3.0, -4.0]]),
            from_rows(&[&[0.0], &[1.0]]),
            from_rows(&[&[2.0, 1.0]]),
            Mat::zeros(1, 1),
        );
        let z = invariant_zeros(&sys).unwrap();
        assert_zeros(&z, &[Complex64::new(-2.0, 0.0)], 1e-12);
    }

    /// Relative degree 3 (three infinite zeros) and no finite zero, and a biproper system whose
    /// zeros are the eigenvalues of A − B D⁻¹ C.
    #[test]
    fn infinite_structure_and_biproper() {
        let a = from_rows(&[&[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0], &[-6.0, -11.0, -6.0]]);
        let b = from_rows(&[&[0.0], &[0.0], &[1.0]]);
        let sys = ss(a.clone(), b.clone(), from_rows(&[&[1.0, 0.0, 0.0]]), Mat::zeros(1, 1));
        assert!(invariant_zeros(&sys).unwrap().is_empty());
        // (s³ + 6s² + 11s + 6 + s² + 5s + 4)/den: D = 1, C = [4, 5, 1] → zeros of s³ + 7s² + 16s + 10
        // = (s + 1)(s² + 6s + 10): −1, −3 ± j.
        let bip = ss(a, b, from_rows(&[&[4.0, 5.0, 1.0]]), from_rows(&[&[1.0]]));
        let z = invariant_zeros(&bip).unwrap();
        assert_zeros(&z, &[Complex64::new(-1.0, 0.0), Complex64::new(-3.0, 1.0), Complex64::new(-3.0, -1.0)], 1e-10);
    }

    /// (s − 1000)/(s + 1)⁴: a large zero behind three infinite zeros — where thresholding |β| of
    /// the raw Rosenbrock QZ is fragile — is found to full accuracy; random tall and wide
    /// systems (generically zero-free) give none.
    #[test]
    fn large_zero_and_generic_non_square() {
        // Controllable canonical form: den s⁴ + 4s³ + 6s² + 4s + 1, num s − 1000.
        let a = from_rows(&[
            &[0.0, 1.0, 0.0, 0.0],
            &[0.0, 0.0, 1.0, 0.0],
            &[0.0, 0.0, 0.0, 1.0],
            &[-1.0, -4.0, -6.0, -4.0],
        ]);
        let sys = ss(
            a,
            from_rows(&[&[0.0], &[0.0], &[0.0], &[1.0]]),
            from_rows(&[&[-1000.0, 1.0, 0.0, 0.0]]),
            Mat::zeros(1, 1),
        );
        assert_zeros(&invariant_zeros(&sys).unwrap(), &[Complex64::new(1000.0, 0.0)], 1e-12);
        let mut rng = crate::test_models::XorShift(0x1234_5678_9abc_def1u64);
        let mut rnd = || rng.uniform();
        for (n, m, p) in [(5, 1, 2), (6, 3, 2), (4, 2, 3)] {
            let sys = ss(
                Mat::from_fn(n, n, |_, _| rnd()),
                Mat::from_fn(n, m, |_, _| rnd()),
                Mat::from_fn(p, n, |_, _| rnd()),
                Mat::zeros(p, m),
            );
            assert!(invariant_zeros(&sys).unwrap().is_empty(), "{n} {m} {p}");
        }
    }

    /// The 2×2 plant of Skogestad & Postlethwaite, Multivariable Feedback Control, 2nd ed.,
    /// ch. 4 (zeros of MIMO systems): G(s) = 1/(s + 2)·[[s − 1, 4], [4.5, 2(s − 1)]], whose
    /// det G = (2(s − 1)² − 18)/(s + 2)² = 2(s − 4)/(s + 2) gives a transmission zero at s = 4
    /// although no element has a zero there.
    #[test]
    fn mimo_zero_skogestad_postlethwaite() {
        // G = D + N/(s + 2) with D = diag(1, 2), N = [[−3, 4], [4.5, −6]] = [1; −1.5]·[−3, 4]:
        // N has rank 1, so the minimal realisation has one state.
        let sys = ss(
            from_rows(&[&[-2.0]]),
            from_rows(&[&[-3.0, 4.0]]),
            from_rows(&[&[1.0], &[-1.5]]),
            from_rows(&[&[1.0, 0.0], &[0.0, 2.0]]),
        );
        let z = invariant_zeros(&sys).unwrap();
        assert_zeros(&z, &[Complex64::new(4.0, 0.0)], 1e-12);
        // A 2-state realisation (A = −2I, B = I, C = N) is not minimal: the extra mode at −2 is
        // a decoupling zero and shows up as well.
        let nonmin = ss(
            from_rows(&[&[-2.0, 0.0], &[0.0, -2.0]]),
            from_rows(&[&[1.0, 0.0], &[0.0, 1.0]]),
            from_rows(&[&[-3.0, 4.0], &[4.5, -6.0]]),
            from_rows(&[&[1.0, 0.0], &[0.0, 2.0]]),
        );
        assert_zeros(&invariant_zeros(&nonmin).unwrap(), &[Complex64::new(4.0, 0.0), Complex64::new(-2.0, 0.0)], 1e-10);
        // Strictly proper, minimal (McMillan degree 3): G(s)/(s + 5), i.e. G followed by the lags
        // ẋ_f = −5x_f + y_G; same transmission zero, now with relative degree one per channel.
        let strict = ss(
            from_rows(&[&[-2.0, 0.0, 0.0], &[1.0, -5.0, 0.0], &[-1.5, 0.0, -5.0]]),
            from_rows(&[&[-3.0, 4.0], &[1.0, 0.0], &[0.0, 2.0]]),
            from_rows(&[&[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0]]),
            Mat::zeros(2, 2),
        );
        assert_zeros(&invariant_zeros(&strict).unwrap(), &[Complex64::new(4.0, 0.0)], 1e-10);
    }

    /// By construction: z, x_z, u_z with (A − zI)x_z + B u_z = 0 and C x_z + D u_z = 0 put a zero
    /// at z for a random 4-state, 2×2 system (C chosen to annihilate [x_z; u_z]).
    #[test]
    fn zero_by_construction() {
        let z = -0.7;
        let a = Mat::from_fn(4, 4, |i, j| ((i * 4 + j) as f64 * 1.3).sin() - if i == j { 2.0 } else { 0.0 });
        let b = Mat::from_fn(4, 2, |i, j| ((i + 5 * j) as f64 * 0.9).cos());
        let uz = [1.0, -0.5];
        // x_z = −(A − zI)⁻¹ B u_z.
        use faer::linalg::solvers::Solve;
        let azi = Mat::from_fn(4, 4, |i, j| a[(i, j)] - if i == j { z } else { 0.0 });
        let bu = Mat::from_fn(4, 1, |i, _| -(b[(i, 0)] * uz[0] + b[(i, 1)] * uz[1]));
        let xz = azi.partial_piv_lu().solve(&bu);
        let mut c = Mat::from_fn(2, 4, |i, j| ((2 * i + 3 * j) as f64 * 0.71).sin());
        let d = Mat::zeros(2, 2);
        // Make C x_z = 0 by removing the component along x_z from each row.
        let xn: f64 = (0..4).map(|i| xz[(i, 0)].powi(2)).sum();
        for r in 0..2 {
            let proj: f64 = (0..4).map(|j| c[(r, j)] * xz[(j, 0)]).sum::<f64>() / xn;
            for j in 0..4 {
                c[(r, j)] -= proj * xz[(j, 0)];
            }
        }
        let sys = ss(a, b, c, d);
        let zs = invariant_zeros(&sys).unwrap();
        assert!(zs.iter().any(|w| (w - Complex64::new(z, 0.0)).norm() < 1e-10), "{zs:?}");
        for w in &zs {
            assert!(rank_drop(&sys, *w) < 1e-12, "{w} is not a zero: {:e}", rank_drop(&sys, *w));
        }
    }

    /// (s + 1)/((s + 1)(s + 2)) realised with 2 states keeps −1 as an invariant (decoupling) zero,
    /// the minimal realisation 1/(s + 2) has none.
    #[test]
    fn pole_zero_cancellation() {
        // Controllable canonical form of (s + 1)/(s² + 3s + 2): mode −1 is unobservable.
        let nonmin = ss(
            from_rows(&[&[0.0, 1.0], &[-2.0, -3.0]]),
            from_rows(&[&[0.0], &[1.0]]),
            from_rows(&[&[1.0, 1.0]]),
            Mat::zeros(1, 1),
        );
        assert_zeros(&invariant_zeros(&nonmin).unwrap(), &[Complex64::new(-1.0, 0.0)], 1e-10);
        let min = ss(from_rows(&[&[-2.0]]), from_rows(&[&[1.0]]), from_rows(&[&[1.0]]), Mat::zeros(1, 1));
        assert!(invariant_zeros(&min).unwrap().is_empty());
        // Diagonal form with an uncontrollable mode −5 (B row zero): a zero at −5.
        let unc = ss(
            from_rows(&[&[-1.0, 0.0], &[0.0, -5.0]]),
            from_rows(&[&[1.0], &[0.0]]),
            from_rows(&[&[1.0, 1.0]]),
            Mat::zeros(1, 1),
        );
        assert_zeros(&invariant_zeros(&unc).unwrap(), &[Complex64::new(-5.0, 0.0)], 1e-10);
    }

    /// Non-square: y = [x₁; x₂] of two decoupled lags driven by one input has no zero (the rows
    /// never drop together); two outputs (s + 3)/(s + 1) and (s + 3)/(s + 2) share the zero −3.
    #[test]
    fn non_square() {
        let a = from_rows(&[&[-1.0, 0.0], &[0.0, -2.0]]);
        let b = from_rows(&[&[1.0], &[1.0]]);
        let tall = ss(a.clone(), b.clone(), from_rows(&[&[1.0, 0.0], &[0.0, 1.0]]), Mat::zeros(2, 1));
        assert!(invariant_zeros(&tall).unwrap().is_empty());
        // (s + 3)/(s + 1) = 1 + 2/(s + 1), (s + 3)/(s + 2) = 1 + 1/(s + 2).
        let shared = ss(a, b, from_rows(&[&[2.0, 0.0], &[0.0, 1.0]]), from_rows(&[&[1.0], &[1.0]]));
        assert_zeros(&invariant_zeros(&shared).unwrap(), &[Complex64::new(-3.0, 0.0)], 1e-10);
        // Its transpose (2 inputs, 1 output) has the same zero.
        let wide = ss(
            shared.a.transpose().to_owned(),
            shared.c.transpose().to_owned(),
            shared.b.transpose().to_owned(),
            shared.d.transpose().to_owned(),
        );
        assert_zeros(&invariant_zeros(&wide).unwrap(), &[Complex64::new(-3.0, 0.0)], 1e-10);
    }

    /// Random strictly proper square systems: n − m·(relative degree 1) = n − m finite zeros,
    /// each a genuine rank drop of S(z).
    #[test]
    fn random_square_systems_zeros_are_rank_drops() {
        let mut rng = crate::test_models::XorShift(0x2545_f491_4f6c_dd1du64);
        let mut rnd = || rng.uniform();
        for (n, m) in [(4, 1), (6, 2), (8, 2), (7, 3)] {
            let a = Mat::from_fn(n, n, |_, _| rnd());
            let b = Mat::from_fn(n, m, |_, _| rnd());
            let c = Mat::from_fn(m, n, |_, _| rnd());
            let sys = ss(a, b, c, Mat::zeros(m, m));
            let z = invariant_zeros(&sys).unwrap();
            // Generic CB invertible: exactly n − m finite zeros.
            assert_eq!(z.len(), n - m, "n {n} m {m}: {z:?}");
            for w in &z {
                assert!(rank_drop(&sys, *w) < 1e-11, "n {n} m {m}: {w} gives {:e}", rank_drop(&sys, *w));
            }
        }
    }

    /// 1/(s + 1)ⁿ in a dense realisation (a Householder similarity of the companion form) has
    /// no finite zero. QZ on the raw Rosenbrock pencil returns spurious finite eigenvalues here
    /// (measured: two at ±5.8e7 with |β/α| = 1.7e-8 for n = 4, three of modulus 1.0e5 with
    /// |β/α| = 9.8e-6 for n = 5); the reduction leaves none.
    #[test]
    fn high_relative_degree_dense_realisation() {
        for n in 2..=6usize {
            // Companion form of (s + 1)ⁿ: last row −C(n, j).
            let binom = |k: usize| (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64);
            let a = Mat::from_fn(n, n, |i, j| {
                if i + 1 == j {
                    1.0
                } else if i == n - 1 {
                    -binom(j)
                } else {
                    0.0
                }
            });
            let v: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 * 1.7).sin()).collect();
            let vv: f64 = v.iter().map(|x| x * x).sum();
            let t = Mat::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 } - 2.0 * v[i] * v[j] / vv);
            let b = Mat::from_fn(n, 1, |i, _| if i == n - 1 { 1.0 } else { 0.0 });
            let c = Mat::from_fn(1, n, |_, j| if j == 0 { 1.0 } else { 0.0 });
            let sys = ss(&(&t * &a) * &t, &t * &b, &c * &t, Mat::zeros(1, 1));
            assert!(invariant_zeros(&sys).unwrap().is_empty(), "n = {n}");
            // A zero at −3 put in the numerator survives the same treatment.
            let c3 = Mat::from_fn(1, n, |_, j| [3.0, 1.0].get(j).copied().unwrap_or(0.0));
            let sys = ss(&(&t * &a) * &t, &t * &b, &c3 * &t, Mat::zeros(1, 1));
            assert_zeros(&invariant_zeros(&sys).unwrap(), &[Complex64::new(-3.0, 0.0)], 1e-9);
        }
    }
}
