//! A scaled singular-value bound that holds between grid frequencies, not only on them: the
//! Hamiltonian test.
//!
//! For G(s) = C (sI − A)⁻¹ B + D with A free of imaginary-axis eigenvalues and γ > σ̄(D), γ is a
//! singular value of G(jω) exactly when jω is an eigenvalue of
//!
//!   H(γ) = [ A − B R⁻¹ Dᵀ C       −γ B R⁻¹ Bᵀ      ]     R = DᵀD − γ² I,
//!          [ γ Cᵀ S⁻¹ C          −Aᵀ + Cᵀ D R⁻¹ Bᵀ ],    S = D Dᵀ − γ² I
//!
//! (Boyd, Balakrishnan & Kabamba, *Math. Control Signals Systems* 2, 1989, Thm 1). So if
//! σ̄(G(jω)) < γ at one frequency of an interval and H(γ) has no eigenvalue jω inside it, σ̄ stays
//! below γ on the whole interval (it is continuous and never equals γ there). Applied to the
//! scaled system D M D⁻¹ with one constant diagonal D per interval (Osborne's, from an end of
//! the interval), this turns the complex-µ (balanced) upper bound of a frequency grid into one
//! that holds for every ω ≥ 0: a certified lower bound of k_max. The D-G bound of mixed µ is
//! certified the same way with its own Hamiltonian in [`crate::interval_dg`].

use faer::linalg::solvers::DenseSolveCore;
use faer::{c64, Mat};

use crate::freq::FrequencyEvaluator;
use crate::mu::balance::osborne_block_scaling;
use crate::mu::BlockStructure;
use crate::schur::eigenvalues;
use crate::StateSpace;

/// Why a certificate could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum IntervalError {
    #[error("γ = {gamma} is not above σ̄(D) = {sigma_d}: the Hamiltonian test needs γ > σ̄(D)")]
    GammaTooSmall { gamma: f64, sigma_d: f64 },
    #[error("R = Φ_β(∞) is singular at β = {beta}: β² is {gap:.3e} from a level² the D-G scalings have at ω = ∞")]
    SingularAtInfinity { beta: f64, gap: f64 },
    #[error("{0}")]
    Numerical(String),
}

/// The frequencies ω ≥ 0 at which some singular value of G(jω) equals γ (the imaginary
/// eigenvalues of H(γ), taken with a generous tolerance: a spurious one only makes a
/// certificate more cautious, a missed one would make it wrong).
pub fn crossing_frequencies(sys: &StateSpace, gamma: f64) -> Result<Vec<f64>, IntervalError> {
    let response = FrequencyEvaluator::new(sys).map_err(|e| IntervalError::Numerical(e.to_string()))?;
    crossings_with(sys, &response, gamma)
}

/// [`crossing_frequencies`] with the system's frequency response already at hand.
fn crossings_with(sys: &StateSpace, response: &FrequencyEvaluator, gamma: f64) -> Result<Vec<f64>, IntervalError> {
    let (n, m, p) = (sys.a.nrows(), sys.b.ncols(), sys.c.nrows());
    let sigma_d = if m > 0 && p > 0 {
        sys.d.singular_values().map_err(|e| IntervalError::Numerical(format!("σ(D): {e:?}")))?[0]
    } else {
        0.0
    };
    if gamma <= sigma_d * (1.0 + 1e-12) {
        return Err(IntervalError::GammaTooSmall { gamma, sigma_d });
    }
    let g2 = gamma * gamma;
    let r = sys.d.transpose() * &sys.d - Mat::<f64>::identity(m, m) * faer::Scale(g2);
    let s = &sys.d * sys.d.transpose() - Mat::<f64>::identity(p, p) * faer::Scale(g2);
    let inv = |x: &Mat<f64>, what: &str| -> Result<Mat<f64>, IntervalError> {
        let k = x.nrows();
        let y = x.partial_piv_lu().inverse();
        if k > 0 && !y.norm_l2().is_finite() {
            return Err(IntervalError::Numerical(format!("{what} is singular")));
        }
        Ok(y)
    };
    let (ri, si) = (inv(&r, "DᵀD − γ²I")?, inv(&s, "DDᵀ − γ²I")?);
    let h11 = &sys.a - &sys.b * &ri * sys.d.transpose() * &sys.c;
    let h12 = (&sys.b * &ri * sys.b.transpose()) * faer::Scale(-gamma);
    let h21 = (sys.c.transpose() * &si * &sys.c) * faer::Scale(gamma);
    let h22 = sys.a.transpose() * faer::Scale(-1.0) + sys.c.transpose() * &sys.d * &ri * sys.b.transpose();
    let h = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => h11[(i, j)],
        (true, false) => h12[(i, j - n)],
        (false, true) => h21[(i - n, j)],
        (false, false) => h22[(i - n, j - n)],
    });
    let scale = h.norm_l2().max(1.0);
    let ev = eigenvalues(&h).map_err(|_| IntervalError::Numerical("Schur form of H(γ) did not converge".into()))?;
    // On the axis to round-off: a crossing. Near it (|Re| up to 1e-6 ‖H‖, where an
    // ill-conditioned crossing can land): a crossing if a singular value of G(jω) is within
    // 1e-4 of γ there. Further off: a pole or zero of the loop, not a crossing.
    let near_gamma = |w: f64| -> bool {
        match response.eval_checked(w) {
            Ok(g) => g.singular_values().map(|sv| sv.iter().any(|x| (x - gamma).abs() <= 1e-4 * gamma)).unwrap_or(true),
            Err(_) => true,
        }
    };
    let mut w: Vec<f64> = ev
        .iter()
        .filter(|z| {
            z.re.abs() <= 1e-9 * scale.max(z.norm())
                || (z.re.abs() <= 1e-6 * scale.max(z.norm()) && near_gamma(z.im.abs()))
        })
        .map(|z| z.im.abs())
        .collect();
    w.sort_by(f64::total_cmp);
    w.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs().max(1e-12));
    Ok(w)
}

/// The smallest γ found, at most `max_tries` raises above the endpoints' largest singular
/// value, with σ̄(G(jω)) < γ on all of [lo, hi] (hi may be +∞); None if none was certified.
pub fn certify_interval(sys: &StateSpace, lo: f64, hi: f64, max_tries: usize) -> Result<Option<f64>, IntervalError> {
    let ev = FrequencyEvaluator::new(sys).map_err(|e| IntervalError::Numerical(e.to_string()))?;
    let smax = |w: f64| -> Result<f64, IntervalError> {
        let g = if w.is_finite() {
            ev.eval_checked(w).map_err(|e| IntervalError::Numerical(e.to_string()))?
        } else {
            Mat::from_fn(sys.d.nrows(), sys.d.ncols(), |i, j| c64::new(sys.d[(i, j)], 0.0))
        };
        if g.nrows() == 0 || g.ncols() == 0 {
            return Ok(0.0);
        }
        Ok(g.singular_values().map_err(|e| IntervalError::Numerical(format!("σ(G): {e:?}")))?[0])
    };
    let sigma_d = smax(f64::INFINITY)?;
    let mut gamma = smax(lo)?.max(smax(hi)?).max(sigma_d) * (1.0 + 1e-6) + 1e-300;
    // The extra margin doubles on each try: at a narrow peak the crossings come in pairs a few
    // 1e-10 rad/s apart and the midpoints' σ̄ is only round-off above γ.
    let mut slack = 1e-6;
    for _ in 0..max_tries {
        let inside: Vec<f64> = crossings_with(sys, &ev, gamma)?.into_iter().filter(|&w| w >= lo && w <= hi).collect();
        if inside.is_empty() {
            return Ok(Some(gamma));
        }
        // σ̄ exceeds γ between consecutive crossings: raise γ to the largest σ̄ at their
        // midpoints (the two-step iteration of Bruinsma & Steinbuch, *Systems & Control
        // Letters* 14, 1990, which converges quadratically to the peak), and a little more.
        let mut cuts = vec![lo];
        cuts.extend(&inside);
        if hi.is_finite() {
            cuts.push(hi);
        } else {
            cuts.push(2.0 * inside.last().copied().unwrap_or(lo).max(1.0));
        }
        let mut top = gamma;
        for pair in cuts.windows(2) {
            let mid = if pair[0] > 0.0 { (pair[0] * pair[1]).sqrt() } else { 0.5 * pair[1] };
            top = top.max(smax(mid)?);
        }
        gamma = top.max(gamma) * (1.0 + slack);
        slack *= 2.0;
    }
    Ok(None)
}

/// A balanced (complex-µ) upper bound of µ_Δ(M(jω)) certified on each interval between the
/// points of `grid` (sorted, from 0): entry k bounds µ on [grid[k], grid[k + 1]] (the last on
/// [grid[last], ∞)) with a constant Osborne D from one of the interval's ends, the other tried
/// if the first fails; None where neither certified it. Their maximum bounds sup over ω ≥ 0.
/// Every real or complex scalar and full block is covered, since inf_D σ̄(D M D⁻¹) bounds µ for
/// any of them.
pub fn certified_balanced_pieces(
    sys: &StateSpace,
    blocks: &BlockStructure,
    grid: &[f64],
) -> Result<Vec<Option<f64>>, IntervalError> {
    let ev = FrequencyEvaluator::new(sys).map_err(|e| IntervalError::Numerical(e.to_string()))?;
    let scaled = |w: f64| balanced_at(sys, &ev, blocks, w, MAX_SCALING_RATIO);
    let mut points: Vec<f64> = grid.to_vec();
    points.push(f64::INFINITY);
    // the intervals are independent: on every core
    let intervals: Vec<(f64, f64)> = points.windows(2).map(|p| (p[0], p[1])).collect();
    crate::parallel::chunked_map(&intervals, |&(lo, hi)| {
        let ends = if hi.is_finite() { vec![lo, hi] } else { vec![lo] };
        let mut best: Option<f64> = None;
        for &at in &ends {
            if let Some(g) = certify_interval(&scaled(at)?, lo, hi, 30)? {
                best = Some(best.map_or(g, |b| b.min(g)));
            }
        }
        Ok(best)
    })
    .into_iter()
    .collect()
}

/// D M D⁻¹ as a state-space system, with Osborne's per-block D of M(jω) at `omega_rad_s`:
/// (A, B D⁻¹, D C, D Dm D⁻¹), d_i on block i's z rows and w columns; no d_i below
/// 1/`max_ratio` of the largest.
fn balanced_at(
    sys: &StateSpace,
    ev: &FrequencyEvaluator,
    blocks: &BlockStructure,
    omega_rad_s: f64,
    max_ratio: f64,
) -> Result<StateSpace, IntervalError> {
    let m = ev.eval_checked(omega_rad_s).map_err(|e| IntervalError::Numerical(e.to_string()))?;
    // (normalised to a largest d_i of 1; any positive D gives a valid bound)
    let d: Vec<f64> =
        osborne_block_scaling(m.as_ref(), blocks, 50).into_iter().map(|x| x.max(1.0 / max_ratio)).collect();
    let offsets = blocks.offsets();
    let mut dz = vec![1.0; sys.c.nrows()];
    let mut dw = vec![1.0; sys.b.ncols()];
    for (i, b) in blocks.blocks().iter().enumerate() {
        let (wo, zo) = offsets[i];
        for k in 0..b.cols() {
            dz[zo + k] = d[i];
        }
        for k in 0..b.rows() {
            dw[wo + k] = d[i];
        }
    }
    StateSpace::unnamed(
        sys.a.clone(),
        Mat::from_fn(sys.b.nrows(), sys.b.ncols(), |i, j| sys.b[(i, j)] / dw[j]),
        Mat::from_fn(sys.c.nrows(), sys.c.ncols(), |i, j| dz[i] * sys.c[(i, j)]),
        Mat::from_fn(sys.d.nrows(), sys.d.ncols(), |i, j| dz[i] * sys.d[(i, j)] / dw[j]),
    )
    .map_err(|e| IntervalError::Numerical(e.to_string()))
}

/// Largest ratio between two blocks' scalings in [`balanced_piece`] and
/// [`certified_balanced_pieces`]: beyond it H(γ) is too ill-conditioned for its imaginary
/// eigenvalues to be found reliably (an Osborne D at ω = 0, where a channel vanishes, reached
/// 1e16 on the oscillator of `branch_bound`'s test, and the crossings near its natural
/// frequency were missed).
const MAX_SCALING_RATIO: f64 = 1e3;

/// Whether σ̄(G(jω)) < γ at each of `points` (the safety check of a piece: a crossing lost to
/// round-off in an ill-conditioned Hamiltonian cannot pass for a proof).
pub(crate) fn below_at(ev: &FrequencyEvaluator, gamma: f64, points: &[f64]) -> Result<bool, IntervalError> {
    for &w in points {
        let g = ev.eval_checked(w).map_err(|e| IntervalError::Numerical(e.to_string()))?;
        if g.singular_values().map_err(|e| IntervalError::Numerical(format!("σ(G): {e:?}")))?[0] >= gamma {
            return Ok(false);
        }
    }
    Ok(true)
}

/// The points a piece [x, end) is checked at besides its Hamiltonian: the poles' frequencies
/// inside it (where σ̄ can peak) and its midpoint.
pub(crate) fn check_points(peaks: &[f64], x: f64, end: f64) -> Vec<f64> {
    let mid = if end.is_finite() { 0.5 * (x + end) } else { 2.0 * x.max(1.0) };
    peaks.iter().copied().filter(|&w| w > x && w < end).chain([mid]).collect()
}

/// One piece of a frequency-axis certificate with the balanced (complex-µ) bound: with
/// Osborne's D of M(jx), σ̄(D M D⁻¹) < γ from x up to the first crossing of γ above x that its
/// Hamiltonian has (+∞ when none). The end of the piece, or None when the scaled bound reaches
/// γ at x (or at a check point, or γ ≤ σ̄ of the scaled D). `ev` is M's evaluator; `peaks` the
/// frequencies of M's poles, sorted.
pub fn balanced_piece(
    sys: &StateSpace,
    ev: &FrequencyEvaluator,
    blocks: &BlockStructure,
    x: f64,
    gamma: f64,
    peaks: &[f64],
) -> Result<Option<f64>, IntervalError> {
    let scaled = balanced_at(sys, ev, blocks, x, MAX_SCALING_RATIO)?;
    let scaled_ev = FrequencyEvaluator::new(&scaled).map_err(|e| IntervalError::Numerical(e.to_string()))?;
    if !below_at(&scaled_ev, gamma, &[x])? {
        return Ok(None);
    }
    let crossings = match crossings_with(&scaled, &scaled_ev, gamma) {
        Ok(c) => c,
        Err(IntervalError::GammaTooSmall { .. }) => return Ok(None),
        Err(e) => return Err(e),
    };
    // σ̄ < γ at x and no crossing in (x, end): below γ on [x, end).
    let end = crossings.into_iter().filter(|&w| w > x).fold(f64::INFINITY, f64::min);
    if !below_at(&scaled_ev, gamma, &check_points(peaks, x, end))? {
        return Ok(None);
    }
    Ok(Some(end))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ss(a: Vec<Vec<f64>>, b: Vec<Vec<f64>>, c: Vec<Vec<f64>>, d: Vec<Vec<f64>>) -> StateSpace {
        let m = |x: &Vec<Vec<f64>>, r: usize, k: usize| Mat::from_fn(r, k, |i, j| x[i][j]);
        let (n, nu, ny) = (a.len(), b[0].len(), c.len());
        StateSpace::unnamed(m(&a, n, n), m(&b, n, nu), m(&c, ny, n), m(&d, ny, nu)).unwrap()
    }

    /// G(s) = ω² / (s² + 2ζω s + ω²).
    fn second_order(w: f64, z: f64) -> StateSpace {
        ss(
            vec![vec![0.0, 1.0], vec![-w * w, -2.0 * z * w]],
            vec![vec![0.0], vec![w * w]],
            vec![vec![1.0, 0.0]],
            vec![vec![0.0]],
        )
    }

    /// G(s) = ω² / (s² + 2ζω s + ω²) peaks at 1 / (2ζ√(1 − ζ²)) at ω√(1 − 2ζ²) (closed form):
    /// H(γ) has imaginary eigenvalues just below the peak and none just above, they are where
    /// |G(jω)| = γ, and the certified bound over [0, ∞) lies within 1e-3 above the peak.
    #[test]
    fn second_order_peak_is_certified() {
        let (w, z) = (3.0, 0.1);
        let g = second_order(w, z);
        let peak = 1.0 / (2.0 * z * (1.0 - z * z).sqrt());
        let below = crossing_frequencies(&g, 0.999 * peak).unwrap();
        assert_eq!(below.len(), 2, "{below:?}");
        let ev = FrequencyEvaluator::new(&g).unwrap();
        for &x in &below {
            let mag = ev.eval_checked(x).unwrap()[(0, 0)].norm();
            assert!((mag - 0.999 * peak).abs() < 1e-8 * peak, "|G(j{x})| = {mag}");
        }
        assert!(crossing_frequencies(&g, 1.001 * peak).unwrap().is_empty());
        let cert = certify_interval(&g, 0.0, f64::INFINITY, 30).unwrap().unwrap();
        println!("peak {peak}, certified {cert}");
        assert!(cert >= peak && cert <= peak * 1.001, "{cert} against {peak}");
        // an interval away from the peak certifies near its own endpoint values
        let mag = |x: f64| ev.eval_checked(x).unwrap()[(0, 0)].norm();
        let low = certify_interval(&g, 0.0, 1.0, 30).unwrap().unwrap();
        assert!(low >= mag(1.0) && low <= 1.01 * mag(1.0), "{low}");
    }

    /// The same G with one real scalar block: Osborne's D is 1, so each interval's balanced
    /// level is its peak of |G(jω)|: never below a dense sweep inside it, within 1 % above on
    /// the intervals away from the resonance, and the largest within 1e-3 of the closed-form
    /// peak 1 / (2ζ√(1 − ζ²)).
    #[test]
    fn balanced_pieces_bound_each_interval() {
        let (w, z) = (3.0, 0.1);
        let g = second_order(w, z);
        let blocks = BlockStructure::from_mussv(&[[-1, 0]]).unwrap();
        let grid = vec![0.0, 1.0, 2.0, 2.9, 3.1, 5.0, 20.0];
        let pieces = certified_balanced_pieces(&g, &blocks, &grid).unwrap();
        assert_eq!(pieces.len(), grid.len());
        let ev = FrequencyEvaluator::new(&g).unwrap();
        let mag = |x: f64| ev.eval_checked(x).unwrap()[(0, 0)].norm();
        let peak = 1.0 / (2.0 * z * (1.0 - z * z).sqrt());
        let mut top = 0.0_f64;
        for (k, p) in pieces.iter().enumerate() {
            let level = p.expect("every interval certified");
            let (lo, hi) = (grid[k], grid.get(k + 1).copied().unwrap_or(1e4));
            let dense = (0..=2_000).map(|i| mag(lo + (hi - lo) * i as f64 / 2_000.0)).fold(0.0, f64::max);
            assert!(level >= dense * (1.0 - 1e-9), "[{lo}, {hi}]: {level} below the sweep's {dense}");
            if hi < 2.9 || lo > 3.1 {
                assert!(level <= 1.01 * dense, "[{lo}, {hi}]: {level} far above {dense}");
            }
            top = top.max(level);
        }
        assert!(top >= peak && top <= peak * 1.001, "largest {top}, peak {peak}");
    }

    /// Random stable 4-state, 2 × 2 systems: the bound certified over a few coarse intervals is
    /// never below a dense sweep of σ̄ (10,000 points) and never far above its maximum.
    #[test]
    fn certified_bound_dominates_a_dense_sweep() {
        let mut seed = 0x1234_5678_u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for case in 0..6 {
            let a0: Vec<Vec<f64>> = (0..4).map(|_| (0..4).map(|_| rnd()).collect()).collect();
            let am = Mat::from_fn(4, 4, |i, j| a0[i][j]);
            let alpha = eigenvalues(&am).unwrap().iter().map(|e| e.re).fold(f64::NEG_INFINITY, f64::max);
            let a: Vec<Vec<f64>> =
                (0..4).map(|i| (0..4).map(|j| a0[i][j] - if i == j { alpha + 0.05 } else { 0.0 }).collect()).collect();
            let b = (0..4).map(|_| (0..2).map(|_| rnd()).collect()).collect();
            let c = (0..2).map(|_| (0..4).map(|_| rnd()).collect()).collect();
            let d = (0..2).map(|_| (0..2).map(|_| 0.2 * rnd()).collect()).collect();
            let g = ss(a, b, c, d);
            let ev = FrequencyEvaluator::new(&g).unwrap();
            let dense = (0..10_000)
                .map(|k| 10f64.powf(-3.0 + 6.0 * k as f64 / 9_999.0))
                .map(|x| ev.eval_checked(x).unwrap().singular_values().unwrap()[0])
                .fold(0.0, f64::max);
            let cert = certify_interval(&g, 0.0, f64::INFINITY, 30).unwrap().unwrap();
            println!("case {case}: dense {dense}, certified {cert}");
            assert!(cert >= dense * (1.0 - 1e-9), "case {case}: certified {cert} below the sweep's {dense}");
            assert!(cert <= dense * 1.05, "case {case}: certified {cert} far above {dense}");
        }
    }
}
