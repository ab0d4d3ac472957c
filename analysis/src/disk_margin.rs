//! Symmetric disk margins, single-loop and multi-loop.
//!
//! Seiler, Packard & Gahinet, "An introduction to disk margins", IEEE Control Systems Magazine
//! 40(5), 2020, pp. 78–95. The loop L is perturbed by f = (1 + (1−σ)/2·δ)/(1 − (1+σ)/2·δ),
//! |δ| < α, the disk D(α, σ) of complex gain/phase variations. Substituting in 1 + f L = 0:
//! (1 − (1+σ)/2·δ) + (1 + (1−σ)/2·δ) L = (1 + L)(1 + δ((1−σ)/2 − S)) with S = 1/(1 + L),
//! so the loop stays stable for all |δ| < α iff α ≤ α_max = 1/‖S + (σ − 1)/2‖∞ (their eq. for
//! the σ-family). This module uses the balanced disk σ = 0: α_max = 1/‖S − 1/2‖∞ = 2/‖S − T‖∞,
//! the disk being symmetric under f → 1/f, so gain increase and decrease are treated alike.
//!
//! Multi-loop: perturbing every channel at once, F = diag(fᵢ), the same algebra gives
//! det(I + L F) = 0 ⇔ det(I − (S − I/2) Δ) = 0, Δ = diag(δᵢ) complex, so
//! α_mimo = 1/sup_ω µ_Δ(S(jω) − I/2) (Seiler et al. 2020, multiloop section). µ is bounded above by
//! inf_D σ̄(D M D⁻¹) over positive diagonal D, with equality for up to three complex scalar blocks
//! (Doyle, "Analysis of feedback systems with structured uncertainties", IEE Proc. D 129(6), 1982,
//! pp. 242–250), and σ̄(e^X M e^{−X}) is convex in the diagonal X (Sezginer & Overton, "The largest
//! singular value of e^X A e^{−X} is convex on convex sets of commuting matrices", IEEE TAC 35(2),
//! 1990, pp. 229–230), so golden-section searches over ln d cannot be trapped in a local minimum.

use faer::Mat;
use num_complex::Complex64;

use crate::freq::FrequencyEvaluator;
use crate::margins::{check_grid, golden_max, is_hurwitz, poles_and_scale, sorted_grid, MarginError};
use crate::state_space::StateSpace;

/// Real-gain interval guaranteed by a σ = 0 disk margin α: f = (1 + δ/2)/(1 − δ/2) for real
/// δ ∈ (−α, α) spans ((1 − α/2)/(1 + α/2), (1 + α/2)/(1 − α/2)). For α ≥ 2 the upper end is
/// infinite and the lower one ≤ 0 (the disk contains gain zero).
pub fn disk_gain_range(alpha: f64) -> (f64, f64) {
    let h = 0.5 * alpha;
    let upper = if h >= 1.0 { f64::INFINITY } else { (1.0 + h) / (1.0 - h) };
    ((1.0 - h) / (1.0 + h), upper)
}

/// Phase variation (deg, ±) guaranteed by a σ = 0 disk margin α: |f| = 1 needs δ = jt, and
/// f = (1 + jt/2)/(1 − jt/2) = e^{j·2atan(t/2)}, so the range is ±2·atan(α/2).
pub fn disk_phase_deg(alpha: f64) -> f64 {
    (2.0 * (0.5 * alpha).atan()).to_degrees()
}

/// |S − 1/2| = |1 − L| / (2|1 + L|); 1/2 for an infinite L.
fn s_minus_half(l: Complex64) -> f64 {
    if !(l.re.is_finite() && l.im.is_finite()) {
        return 0.5;
    }
    (1.0 - l).norm() / (2.0 * (1.0 + l).norm())
}

/// σ = 0 disk margin of a nominally stable SISO loop from the samples of `margins`, with the DC
/// value (None: a pole at s = 0) and D for ω → ∞. The largest local maxima are refined by golden section.
pub(crate) fn siso_disk_alpha(
    f: &dyn Fn(f64) -> Complex64,
    samples: &[(f64, Complex64)],
    dc: Option<Complex64>,
    d: f64,
) -> f64 {
    let h: Vec<f64> = samples.iter().map(|(_, l)| s_minus_half(*l)).collect();
    let mut peak = s_minus_half(Complex64::new(d, 0.0)).max(dc.map_or(0.5, s_minus_half));
    let mut maxima: Vec<usize> =
        (0..h.len()).filter(|&i| (i == 0 || h[i] >= h[i - 1]) && (i + 1 == h.len() || h[i] >= h[i + 1])).collect();
    maxima.sort_by(|&i, &j| h[j].total_cmp(&h[i]));
    for &i in maxima.iter().take(5) {
        peak = peak.max(h[i]);
        let (a, b) = (samples[i.saturating_sub(1)].0, samples[(i + 1).min(h.len() - 1)].0);
        if b > a {
            peak = peak.max(golden_max(|x| s_minus_half(f(x)), a, b, 1e-10 * b).1);
        }
    }
    if peak > 0.0 {
        1.0 / peak
    } else {
        f64::INFINITY
    }
}

/// σ̄ of a small complex matrix: closed forms for n ≤ 3, the SVD beyond.
fn sigma_max(m: &Mat<Complex64>) -> f64 {
    let n = m.nrows();
    match n {
        0 => 0.0,
        1 => m[(0, 0)].norm(),
        2 => {
            // σ₁² + σ₂² = ‖M‖F², σ₁σ₂ = |det M|.
            let f = (0..2).flat_map(|i| (0..2).map(move |j| (i, j))).map(|ij| m[ij].norm_sqr()).sum::<f64>();
            let det = (m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)]).norm();
            (0.5 * (f + (f * f - 4.0 * det * det).max(0.0).sqrt())).sqrt()
        }
        3 => lambda_max_hermitian3(&gram(m)).max(0.0).sqrt(),
        _ => m.singular_values().map_or(f64::NAN, |s| s[0]),
    }
}

/// Mᴴ M.
fn gram(m: &Mat<Complex64>) -> [[Complex64; 3]; 3] {
    let mut h = [[Complex64::new(0.0, 0.0); 3]; 3];
    for (i, row) in h.iter_mut().enumerate() {
        for (j, hij) in row.iter_mut().enumerate() {
            *hij = (0..3).map(|k| m[(k, i)].conj() * m[(k, j)]).sum();
        }
    }
    h
}

/// Largest eigenvalue of a 3×3 Hermitian matrix by the trigonometric solution of its
/// characteristic cubic (Smith, "Eigenvalues of a symmetric 3×3 matrix", CACM 4(4), 1961, p. 168),
/// whose three roots are real.
fn lambda_max_hermitian3(h: &[[Complex64; 3]; 3]) -> f64 {
    let q = (h[0][0].re + h[1][1].re + h[2][2].re) / 3.0;
    let p1 = h[0][1].norm_sqr() + h[0][2].norm_sqr() + h[1][2].norm_sqr();
    let p2 = (h[0][0].re - q).powi(2) + (h[1][1].re - q).powi(2) + (h[2][2].re - q).powi(2) + 2.0 * p1;
    if p2 <= 0.0 {
        return q;
    }
    let p = (p2 / 6.0).sqrt();
    let b = |i: usize, j: usize| (h[i][j] - if i == j { Complex64::new(q, 0.0) } else { Complex64::new(0.0, 0.0) }) / p;
    let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1)) - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    let phi = (0.5 * det.re).clamp(-1.0, 1.0).acos() / 3.0;
    q + 2.0 * p * phi.cos()
}

/// D M D⁻¹ with D = diag(e^{xᵢ}).
fn scaled(m: &Mat<Complex64>, x: &[f64]) -> Mat<Complex64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] * (x[i] - x[j]).exp())
}

/// Scalings kept within e^{±30}: beyond, the infimum (approached at infinity for a reducible M)
/// is reached to rounding anyway.
const MAX_LOG_SCALE: f64 = 30.0;
/// Half-width of each golden-section search around the Osborne scaling, in ln d.
const SEARCH_HALF_WIDTH: f64 = 15.0;

/// Osborne's balancing (Osborne, "On pre-conditioning of matrices", JACM 7(4), 1960, p. 338):
/// equalise the off-diagonal 2-norms of row i and column i of D M D⁻¹ in turn; the fixed point
/// minimises ‖D M D⁻¹‖_F, a close upper bound of inf σ̄ and the start of its search.
fn osborne(m: &Mat<Complex64>) -> Vec<f64> {
    let n = m.nrows();
    let mut x = vec![0.0f64; n];
    for _ in 0..100 {
        let mut moved = 0.0f64;
        for i in 0..n {
            let (mut r2, mut c2) = (0.0f64, 0.0f64);
            for j in (0..n).filter(|&j| j != i) {
                r2 += m[(i, j)].norm_sqr() * (2.0 * (x[i] - x[j])).exp();
                c2 += m[(j, i)].norm_sqr() * (2.0 * (x[j] - x[i])).exp();
            }
            if r2 > 0.0 && c2 > 0.0 {
                // Row i scales by e^{dx}, column i by e^{−dx}: equal when e^{4dx} = c²/r².
                let dx = 0.25 * (c2 / r2).ln();
                x[i] = (x[i] + dx).clamp(-MAX_LOG_SCALE, MAX_LOG_SCALE);
                moved = moved.max(dx.abs());
            }
        }
        if moved < 1e-6 {
            break;
        }
    }
    let last = x[n - 1];
    x.iter_mut().for_each(|v| *v -= last);
    x
}

/// Golden-section minimum of f over [c − w, c + w].
fn golden_min(f: impl Fn(f64) -> f64, c: f64, w: f64) -> (f64, f64) {
    let (x, v) = golden_max(|x| -f(x), c - w, c + w, 1e-8);
    (x, -v)
}

/// inf over positive diagonal D of σ̄(D M D⁻¹): the upper bound of µ for diagonal complex Δ,
/// equal to µ for n ≤ 3 (Doyle 1982).
///
/// n = 2 in closed form: with d = d₁/d₂, ‖DMD⁻¹‖F² = |m₁₁|² + |m₂₂|² + |m₁₂|²d² + |m₂₁|²/d², the
/// determinant does not depend on d, and σ̄² = (F + √(F² − 4|det|²))/2 grows with F, so the optimum
/// is d² = |m₂₁|/|m₁₂| with F = |m₁₁|² + |m₂₂|² + 2|m₁₂m₂₁|. n = 3: nested golden sections in
/// (ln d₁, ln d₂), exact for a convex function (its partial minimum is convex too). n > 3: cyclic
/// coordinate searches, still an upper bound of µ (any D is).
pub fn mu_upper_bound_diagonal(m: &Mat<Complex64>) -> f64 {
    let n = m.nrows();
    assert_eq!(n, m.ncols(), "µ needs a square matrix");
    match n {
        0 => 0.0,
        1 => m[(0, 0)].norm(),
        2 => {
            let f = m[(0, 0)].norm_sqr() + m[(1, 1)].norm_sqr() + 2.0 * (m[(0, 1)] * m[(1, 0)]).norm();
            let det = (m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)]).norm();
            (0.5 * (f + (f * f - 4.0 * det * det).max(0.0).sqrt())).sqrt()
        }
        3 => {
            let x0 = osborne(m);
            let at = |a: f64, b: f64| sigma_max(&scaled(m, &[a, b, 0.0]));
            let inner = |a: f64| golden_min(|b| at(a, b), x0[1], SEARCH_HALF_WIDTH).1;
            let (_, v) = golden_min(inner, x0[0], SEARCH_HALF_WIDTH);
            v.min(at(x0[0], x0[1]))
        }
        _ => {
            let mut x = osborne(m);
            let mut best = sigma_max(&scaled(m, &x));
            for _ in 0..30 {
                let before = best;
                for i in 0..n - 1 {
                    let c = x[i];
                    let (xi, v) = golden_min(
                        |t| {
                            let mut y = x.clone();
                            y[i] = t;
                            sigma_max(&scaled(m, &y))
                        },
                        c,
                        SEARCH_HALF_WIDTH,
                    );
                    if v < best {
                        best = v;
                        x[i] = xi;
                    }
                }
                if before - best <= 1e-10 * before {
                    break;
                }
            }
            best
        }
    }
}

/// Cheap upper bound of µ: σ̄ after Osborne balancing (exact for n ≤ 2).
fn mu_cheap_bound(m: &Mat<Complex64>) -> f64 {
    if m.nrows() <= 2 {
        mu_upper_bound_diagonal(m)
    } else {
        sigma_max(&scaled(m, &osborne(m)))
    }
}

/// An error naming the first frequency whose value is not finite.
fn finite_at(values: &[f64], omega_rad_s: &[f64], what: &str) -> Result<(), MarginError> {
    match values.iter().zip(omega_rad_s).find(|(v, _)| !v.is_finite()) {
        Some((_, &w)) => Err(MarginError::NotFinite { what: what.into(), omega_rad_s: w }),
        None => Ok(()),
    }
}

/// S(jω) − I/2 = (I + L(jω))⁻¹ − I/2.
fn s_minus_half_matrix(l: &Mat<Complex64>) -> Mat<Complex64> {
    let n = l.nrows();
    let i_plus_l = Mat::from_fn(n, n, |i, j| l[(i, j)] + if i == j { 1.0 } else { 0.0 });
    let s = faer::linalg::solvers::DenseSolveCore::inverse(&i_plus_l.partial_piv_lu());
    Mat::from_fn(n, n, |i, j| s[(i, j)] - if i == j { 0.5 } else { 0.0 })
}

/// Multi-loop symmetric (σ = 0) disk margin α_mimo = 1/sup_ω µ_Δ(S(jω) − I/2) of a square
/// negative-feedback loop L (n×n, broken at the plant input or output, all channels perturbed
/// at once); 0 when the nominal closed loop A − B(I + D)⁻¹C is not stable.
pub fn disk_margin_multiloop(l: &StateSpace, omega_rad_s: &[f64]) -> Result<f64, MarginError> {
    let n = l.d.nrows();
    if n == 0 || l.d.ncols() != n {
        return Err(MarginError::Dimension(format!("the loop must be square, got {}x{}", n, l.d.ncols())));
    }
    let grid = sorted_grid(omega_rad_s)?;
    let ev = FrequencyEvaluator::new(l)?;
    check_grid(&ev, &grid)?;

    // Nominal closed loop A − B (I + D)⁻¹ C.
    let i_plus_d = Mat::from_fn(n, n, |i, j| l.d[(i, j)] + if i == j { 1.0 } else { 0.0 });
    let sv = i_plus_d.singular_values().map_err(|_| MarginError::Eigen { what: "I + D".into() })?;
    if sv[n - 1].is_nan() || sv[n - 1] <= 1e-14 * sv[0] {
        return Ok(0.0);
    }
    let x = faer::linalg::solvers::Solve::solve(&i_plus_d.partial_piv_lu(), &l.c);
    let acl = &l.a - &l.b * &x;
    let (cl_poles, scale) = poles_and_scale(&acl)?;
    if !is_hurwitz(&cl_poles, scale) {
        return Ok(0.0);
    }

    // Grid plus points across each lightly damped closed-loop pole, where |S| peaks.
    let (lo, hi) = (grid[0], grid[grid.len() - 1]);
    let mut w = grid.clone();
    for p in cl_poles.iter().filter(|p| p.im > 0.0 && -p.re < 0.3 * p.norm()) {
        for t in [-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0] {
            let x = p.im + t * p.re.abs();
            if x >= lo && x <= hi {
                w.push(x);
            }
        }
    }
    // DC, or just above it when a loop has an integrator (S has a limit there all the same).
    w.push(if ev.pole_at(0.0).is_none() { 0.0 } else { 1e-6 * lo });
    w.sort_by(f64::total_cmp);
    w.dedup();
    let m_at = |x: f64| s_minus_half_matrix(&ev.eval(x));
    let ms: Vec<Mat<Complex64>> = w.iter().map(|&x| m_at(x)).collect();

    // Branch and bound over the frequencies: the exact D-scaled bound only where the cheap
    // Osborne bound could beat the best so far.
    let cheap: Vec<f64> = ms.iter().map(mu_cheap_bound).collect();
    // A NaN bound would lose every comparison below and drop its frequency silently, leaving α
    // too large: refuse it instead.
    finite_at(&cheap, &w, "the multi-loop µ bound of S − I/2")?;
    let mut order: Vec<usize> = (0..w.len()).collect();
    order.sort_by(|&i, &j| cheap[j].total_cmp(&cheap[i]));
    // ω → ∞: L → D.
    let d_c = Mat::from_fn(n, n, |i, j| Complex64::new(l.d[(i, j)], 0.0));
    let mut best = mu_upper_bound_diagonal(&s_minus_half_matrix(&d_c));
    let mut best_idx = None;
    for &i in &order {
        if cheap[i] <= best {
            break;
        }
        let mu = mu_upper_bound_diagonal(&ms[i]);
        finite_at(&[mu], &w[i..=i], "the multi-loop µ bound of S − I/2")?;
        if mu > best {
            best = mu;
            best_idx = Some(i);
        }
    }
    if let Some(i) = best_idx {
        let (a, b) = (w[i.saturating_sub(1)], w[(i + 1).min(w.len() - 1)]);
        if b > a {
            best = best.max(golden_max(|x| mu_upper_bound_diagonal(&m_at(x)), a, b, 1e-9 * b).1);
        }
    }
    Ok(if best > 0.0 { 1.0 / best } else { f64::INFINITY })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::freq::log_grid;
    use crate::margins::loop_margins;
    use crate::margins::test_util::{conv, tf};

    fn grid() -> Vec<f64> {
        log_grid(1e-2, 1e3, 2000)
    }

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    /// Poles of A − f B (1 + f D)⁻¹ C for a complex loop gain f (SISO).
    fn poles_with_gain(l: &StateSpace, f: Complex64) -> Vec<Complex64> {
        let n = l.a.nrows();
        let g = f / (1.0 + f * l.d[(0, 0)]);
        let a = Mat::from_fn(n, n, |i, j| l.a[(i, j)] - g * l.b[(i, 0)] * l.c[(0, j)]);
        a.eigenvalues().unwrap()
    }

    /// Block-diagonal connection of SISO loops: diag(L₁, …, L_k).
    fn block_diag(loops: &[StateSpace]) -> StateSpace {
        let n: usize = loops.iter().map(|l| l.a.nrows()).sum();
        let k = loops.len();
        let (mut a, mut b, mut cm, mut d) = (Mat::zeros(n, n), Mat::zeros(n, k), Mat::zeros(k, n), Mat::zeros(k, k));
        let mut o = 0;
        for (q, l) in loops.iter().enumerate() {
            let m = l.a.nrows();
            for i in 0..m {
                for j in 0..m {
                    a[(o + i, o + j)] = l.a[(i, j)];
                }
                b[(o + i, q)] = l.b[(i, 0)];
                cm[(q, o + i)] = l.c[(0, i)];
            }
            d[(q, q)] = l.d[(0, 0)];
            o += m;
        }
        let names = |k: usize, p: &str| (0..k).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
        StateSpace::new(a, b, cm, d, names(n, "x"), names(k, "u"), names(k, "y")).unwrap()
    }

    /// A non-finite µ bound is an error naming its frequency, never a frequency dropped.
    #[test]
    fn a_non_finite_bound_names_its_frequency() {
        assert!(finite_at(&[1.0, 2.0], &[0.1, 1.0], "x").is_ok());
        let e = finite_at(&[1.0, f64::NAN, 3.0], &[0.1, 2.5, 7.0], "the bound").unwrap_err();
        assert!(matches!(e, MarginError::NotFinite { omega_rad_s, .. } if omega_rad_s == 2.5), "{e}");
        assert!(e.to_string().contains("the bound is not finite at ω = 2.5 rad/s"), "{e}");
    }

    /// The σ = 0 ranges for α = 2/3 (the loop below): (1 − 1/3)/(1 + 1/3) = 1/2, its inverse 2,
    /// and 2·atan(1/3) = 36.87°; α = 2: (0, ∞) and 90°.
    #[test]
    fn disk_ranges() {
        let (lo, hi) = disk_gain_range(2.0 / 3.0);
        assert!((lo - 0.5).abs() < 1e-15 && (hi - 2.0).abs() < 1e-15);
        assert!((disk_phase_deg(2.0 / 3.0) - 36.869_897_645_844_02).abs() < 1e-12);
        assert_eq!(disk_gain_range(2.0), (0.0, f64::INFINITY));
        assert!((disk_phase_deg(2.0) - 90.0).abs() < 1e-12);
        // Symmetric disk: the two gain ends are reciprocal.
        let (lo, hi) = disk_gain_range(0.37);
        assert!((lo * hi - 1.0).abs() < 1e-15);
    }

    /// L = k/s: S − 1/2 = s/(s + k) − 1/2 = (s − k)/(2(s + k)), an all-pass of modulus 1/2
    /// (equivalently S − T = (s − k)/(s + k), |S − T| = 1), so α = 2 for every k. The phase
    /// range ±90° is tight: with f = e^{∓j90°} the closed-loop pole −f·k = ±jk is on the axis;
    /// the gain range (0, ∞) is tight at g = 0 (the integrator itself).
    #[test]
    fn integrator_disk_margin_is_two() {
        for k in [1.0, 3.0] {
            let l = tf(&[k], &[1.0, 0.0]);
            let alpha = loop_margins(&l, &grid()).unwrap().disk_alpha;
            assert!((alpha - 2.0).abs() < 1e-9, "{alpha}");
            let ph = disk_phase_deg(alpha).to_radians();
            for sgn in [-1.0, 1.0] {
                let p = poles_with_gain(&l, Complex64::from_polar(1.0, sgn * ph));
                assert!(p[0].re.abs() < 1e-6 && (p[0].im.abs() - k).abs() < 1e-6, "{p:?}");
            }
            let p = poles_with_gain(&l, c(disk_gain_range(alpha).0, 0.0));
            assert!(p[0].norm() < 1e-6);
        }
    }

    /// L = k/(s + 1), −1 < k < 0: S − 1/2 = (s + 1 − k)/(2(s + 1 + k)),
    /// |S − 1/2|² = (ω² + (1 − k)²)/(4(ω² + (1 + k)²)), largest at ω = 0 since (1 − k)² > (1 + k)²:
    /// α = 2(1 + k)/(1 − k), 2/3 for k = −1/2. The worst δ is real and positive, so the UPPER gain
    /// end g = 2 is tight: the pole −(1 + g k) sits at 0; the lower end g = 1/2 leaves it at −0.75.
    #[test]
    fn dc_limited_disk_margin_is_tight_at_the_gain_end() {
        let k = -0.5;
        let l = tf(&[k], &[1.0, 1.0]);
        let alpha = loop_margins(&l, &grid()).unwrap().disk_alpha;
        assert!((alpha - 2.0 * (1.0 + k) / (1.0 - k)).abs() < 1e-9, "{alpha}");
        let (lo, hi) = disk_gain_range(alpha);
        let p_hi = poles_with_gain(&l, c(hi, 0.0));
        assert!(p_hi[0].norm() < 1e-6, "{p_hi:?}");
        let p_lo = poles_with_gain(&l, c(lo, 0.0));
        assert!((p_lo[0].re + 0.75).abs() < 1e-6, "{p_lo:?}");
    }

    /// Dense reference: 1/max|S − 1/2| over 200 000 log-spaced points and DC (where the launcher
    /// loop peaks: L(0) = −K/μ = −2 gives |1 − L|/(2|1 + L|) = 3/2, α = 2/3), and the worst-case
    /// perturbation δ* = 1/(S(jω*) − 1/2) (the root of 1 + δ(1/2 − S) = 0) of modulus α whose
    /// f* = (1 + δ*/2)/(1 − δ*/2) puts a closed-loop pole at jω*.
    #[test]
    fn disk_margin_matches_dense_search() {
        let (mu, p, t, kk) = (4.0, 20.0, 0.5, 8.0);
        let launcher = tf(&[kk * p * p * t, kk * p * p], &conv(&[1.0, 0.0, -mu], &conv(&[1.0, p], &[1.0, p])));
        for l in [tf(&[1.0], &[1.0, 3.0, 2.0, 0.0]), launcher] {
            let alpha = loop_margins(&l, &grid()).unwrap().disk_alpha;
            let ev = FrequencyEvaluator::direct(&l).unwrap();
            let h = |w: f64| {
                let s = 1.0 / (1.0 + ev.eval_entry(w, 0, 0));
                (s - 0.5, w)
            };
            let (worst, w_star) = log_grid(1e-2, 1e3, 200_000)
                .into_iter()
                .chain([0.0])
                .map(h)
                .filter(|(z, _)| z.norm().is_finite())
                .max_by(|a, b| a.0.norm().total_cmp(&b.0.norm()))
                .unwrap();
            assert!((alpha * worst.norm() - 1.0).abs() < 1e-9, "α = {alpha}, dense {}", 1.0 / worst.norm());
            let delta = 1.0 / worst;
            let f = (1.0 + delta / 2.0) / (1.0 - delta / 2.0);
            let poles = poles_with_gain(&l, f);
            assert!(poles.iter().any(|z| z.re.abs() < 1e-6 && (z.im - w_star).abs() < 1e-6), "{poles:?}");
        }
    }

    /// Brute-force µ of a 2×2 M for diagonal complex Δ: det(I − MΔ) = 1 − m₁₁δ₁ − m₂₂δ₂ + det M·δ₁δ₂,
    /// so δ₂ = (1 − m₁₁δ₁)/(m₂₂ − det M·δ₁). A radius r is feasible when some |δ₁| ≤ r gives
    /// |δ₂| ≤ r; |δ₂| is a Möbius modulus, smallest on the circle |δ₁| = r unless its zero 1/m₁₁ is
    /// inside. Bisection on r over 720 phases; µ = 1/r_min.
    fn mu_brute_2x2(m: &Mat<Complex64>) -> f64 {
        let (a, d) = (m[(0, 0)], m[(1, 1)]);
        let det = a * d - m[(0, 1)] * m[(1, 0)];
        let feasible = |r: f64| {
            if a.norm() > 0.0 && 1.0 / a.norm() <= r {
                return true;
            }
            (0..720).any(|q| {
                let d1 = Complex64::from_polar(r, q as f64 * std::f64::consts::PI / 360.0);
                ((1.0 - a * d1) / (d - det * d1)).norm() <= r
            })
        };
        let (mut lo, mut hi) = (-20.0f64, 20.0f64);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if feasible(mid.exp()) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        (-0.5 * (lo + hi)).exp()
    }

    #[test]
    fn mu_of_known_matrices() {
        // 2×2 closed form against the brute force.
        let ms = [
            [c(0.3, 0.1), c(2.0, -1.0), c(0.05, 0.2), c(-0.4, 0.7)],
            [c(1.0, 0.0), c(0.0, 3.0), c(-0.5, 0.5), c(0.2, 0.0)],
            [c(0.1, 0.0), c(10.0, 0.0), c(0.0, 0.0), c(0.5, 0.0)],
        ];
        for v in ms {
            let m = Mat::from_fn(2, 2, |i, j| v[2 * i + j]);
            let (mu, brute) = (mu_upper_bound_diagonal(&m), mu_brute_2x2(&m));
            assert!((mu - brute).abs() < 2e-3 * brute, "{mu} vs {brute}");
        }
        // Rank one M = a bᵀ: µ = Σ|aᵢbᵢ| (Doyle 1982; inf_D ‖Da‖‖D⁻¹b‖ by Cauchy–Schwarz).
        let a = [c(1.0, 0.0), c(0.0, 2.0), c(-0.5, 0.3), c(0.2, -0.1)];
        let b = [c(0.3, 0.0), c(1.0, 1.0), c(2.0, 0.0), c(-1.0, 0.5)];
        for n in [3, 4] {
            let m = Mat::from_fn(n, n, |i, j| a[i] * b[j]);
            let exact: f64 = (0..n).map(|i| a[i].norm() * b[i].norm()).sum();
            let mu = mu_upper_bound_diagonal(&m);
            assert!((mu - exact).abs() < 1e-6 * exact, "n = {n}: {mu} vs {exact}");
        }
        // Triangular: µ = max|mᵢᵢ| (Δ only sees the diagonal), reached as D → ∞.
        let m = Mat::from_fn(3, 3, |i, j| if j >= i { c(1.0 + i as f64, 0.5 * j as f64) } else { c(0.0, 0.0) });
        let mu = mu_upper_bound_diagonal(&m);
        assert!((mu - m[(2, 2)].norm()).abs() < 1e-5, "{mu}");
        // 3×3 σ̄ closed form against the SVD.
        let m = Mat::from_fn(3, 3, |i, j| c((i * 3 + j) as f64 * 0.37 - 1.0, (i as f64 - j as f64) * 0.8));
        let sv = m.singular_values().unwrap()[0];
        assert!((sigma_max(&m) - sv).abs() < 1e-12 * sv);
    }

    /// diag(L₁, L₂, L₃): S − I/2 is diagonal, µ = max|Sᵢ − 1/2|, so α_mimo = min αᵢ.
    #[test]
    fn diagonal_loops_give_the_smallest_single_loop_margin() {
        let (mu, p, t, kk) = (4.0, 20.0, 0.5, 8.0);
        let loops = [
            tf(&[1.0], &[1.0, 3.0, 2.0, 0.0]),
            tf(&[kk * p * p * t, kk * p * p], &conv(&[1.0, 0.0, -mu], &conv(&[1.0, p], &[1.0, p]))),
            tf(&[5.0], &[1.0, 1.0]),
        ];
        let alphas: Vec<f64> = loops.iter().map(|l| loop_margins(l, &grid()).unwrap().disk_alpha).collect();
        for k in [2, 3] {
            let a = disk_margin_multiloop(&block_diag(&loops[..k]), &grid()).unwrap();
            let expect = alphas[..k].iter().copied().fold(f64::INFINITY, f64::min);
            assert!((a - expect).abs() < 1e-9 * expect, "{k} loops: {a} vs {alphas:?}");
        }
    }

    /// The spinning satellite (Doyle's example; Seiler, Packard & Gahinet 2020 use it too):
    /// P = 1/(s² + a²)·[[s − a², a(s + 1)], [−a(s + 1), s − a²]], K = I, realised as A = [[0, a], [−a, 0]],
    /// B = I, C = [[1, a], [−a, 1]]; the closed loop A − BC = −I is stable. Each loop alone has
    /// large margins, both together a small one; compared with the brute-force µ on a frequency grid.
    #[test]
    fn coupled_loops_match_brute_force() {
        let a = 10.0;
        let m = |v: [f64; 4]| Mat::from_fn(2, 2, |i, j| v[2 * i + j]);
        let names = |p: &str| vec![format!("{p}0"), format!("{p}1")];
        let l = StateSpace::new(
            m([0.0, a, -a, 0.0]),
            m([1.0, 0.0, 0.0, 1.0]),
            m([1.0, a, -a, 1.0]),
            m([0.0; 4]),
            names("x"),
            names("u"),
            names("y"),
        )
        .unwrap();
        let alpha = disk_margin_multiloop(&l, &grid()).unwrap();
        let ev = FrequencyEvaluator::direct(&l).unwrap();
        let mu_max = log_grid(1e-2, 1e3, 400)
            .into_iter()
            .chain([0.0])
            .map(|w| mu_brute_2x2(&s_minus_half_matrix(&ev.eval(w))))
            .fold(0.0, f64::max);
        let brute = 1.0 / mu_max;
        assert!((alpha - brute).abs() < 0.01 * brute, "{alpha} vs brute force {brute}");
        // Far below the single-loop margins: loop 1 alone (loop 2 open) is 1/s (α = 2).
        assert!(alpha < 0.5, "{alpha}");
    }

    #[test]
    fn multiloop_errors_and_unstable() {
        let l = tf(&[1.0], &[1.0, 1.0]);
        let mut wide = l.clone();
        wide.d = Mat::zeros(1, 2);
        wide.b = Mat::zeros(1, 2);
        assert!(matches!(disk_margin_multiloop(&wide, &grid()), Err(MarginError::Dimension(_))));
        // k = 10 > 6 in k/(s(s+1)(s+2)): unstable closed loop, no margin.
        assert_eq!(disk_margin_multiloop(&tf(&[10.0], &[1.0, 3.0, 2.0, 0.0]), &grid()).unwrap(), 0.0);
    }
}
