//! The mixed-µ (D-G) upper bound certified between grid frequencies: the Hamiltonian test for a
//! constant (D, G) over an interval.
//!
//! For scalings (D_w, D_z, G) and a level β, the D-G certificate at ω is the Hermitian matrix
//!
//!   Φ_β(jω) = M(jω)* D_z M(jω) + j(G M(jω) − M(jω)* G*) − β² D_w  ≺ 0
//!
//! (Fan, Tits & Doyle 1991; [`crate::mu::certify_upper_bound`] gives the smallest β it proves).
//! Φ_β(jω) = [M; I]* Π [M; I] with Π = [[D_z, −jG*], [jG, −β² D_w]], a Popov function of the
//! state-space M(s) = C (sI − A)⁻¹ B + D_m. It is singular at jω exactly when jω is an
//! eigenvalue of the (complex) Hamiltonian matrix
//!
//!   H = [ A − B R⁻¹ S*      B R⁻¹ B*         ]   Q = C* D_z C,  S = C* (D_z D_m − jG*),
//!       [ Q − S R⁻¹ S*      −A* + S R⁻¹ B*   ]   R = Φ_β(∞) = D_m* D_z D_m + j(G D_m − D_m* G*) − β² D_w,
//!
//! (eliminate u from jωx = Ax + Bu, jωλ = −A*λ + Qx + Su, 0 = −B*λ + S*x + Ru; the same
//! construction as the bounded-real Hamiltonian of Boyd, Balakrishnan & Kabamba 1989, with the
//! quadratic form Π in place of γ²I − G*G). So with Φ_β ≺ 0 at one end of an interval and no
//! eigenvalue jω of H inside it, Φ_β stays negative definite on the whole interval: β bounds µ
//! at every frequency of it, with the real parameters' G, where the balanced (D only)
//! certificate of [`crate::interval`] treats them as complex.

use faer::{c64, Mat, MatRef};

use crate::freq::{to_complex, FrequencyEvaluator};
use crate::interval::IntervalError;
use crate::mu::certify_upper_bound;
use crate::StateSpace;

/// Scalings (D_w, D_z, G) of the D-G certificate, as the bounds of [`crate::mu`] return them.
#[derive(Clone, Debug)]
pub struct DgScalings {
    pub d_w: Mat<c64>,
    pub d_z: Mat<c64>,
    pub g: Mat<c64>,
}

impl DgScalings {
    /// The scalings of a structure with square blocks, D_w = D_z = D (the quasi-Newton and
    /// descent bounds' D and G).
    pub fn square(d: Mat<c64>, g: Mat<c64>) -> Self {
        DgScalings { d_w: d.clone(), d_z: d, g }
    }
}

fn inverse(x: &Mat<c64>) -> Result<Mat<c64>, IntervalError> {
    use faer::linalg::solvers::DenseSolveCore;
    let y = x.partial_piv_lu().inverse();
    if x.nrows() > 0 && !y.norm_l2().is_finite() {
        return Err(IntervalError::Numerical("R = Φ_β(∞) is singular".into()));
    }
    Ok(y)
}

/// The squared levels the scalings have at ω = ∞: the eigenvalues of the whitened pencil at
/// M(∞) = D_m, D_w^{-1/2}(D_m* D_z D_m + j(G D_m − D_m* G*))D_w^{-1/2}. The largest, if positive,
/// is the squared level the scalings prove there; R = Φ_β(∞) is singular where β² is any of them.
/// Constant for given scalings, so computed once per interval and not per β.
fn levels_squared_at_infinity(sys: &StateSpace, s: &DgScalings) -> Result<Vec<f64>, IntervalError> {
    let failed = |e: String| IntervalError::Numerical(format!("levels at ω = ∞: {e}"));
    let dm = to_complex(&sys.d);
    let (k, _) = crate::mu::upper::whitened_pencil(dm.as_ref(), s.d_w.as_ref(), s.d_z.as_ref(), s.g.as_ref())
        .map_err(|e| failed(e.to_string()))?;
    k.self_adjoint_eigenvalues(faer::Side::Lower).map_err(|e| failed(format!("{e:?}")))
}

/// The level the scalings prove at ω = ∞, from [`levels_squared_at_infinity`].
fn level_at_infinity(levels2: &[f64]) -> f64 {
    levels2.iter().copied().fold(0.0, f64::max).sqrt()
}

/// Refuses a β within 1e-9 (relative) of a level the scalings have at ω = ∞, where R = Φ_β(∞)
/// is singular. Measured in the whitened frame, since H does not change when the input is
/// rescaled and a plain condition number of R would refuse every ill-conditioned D_w: the
/// optimised scalings of the launcher's loops have them.
fn check_distance_from_levels_at_infinity(levels2: &[f64], beta: f64) -> Result<(), IntervalError> {
    let b2 = beta * beta;
    let scale = levels2.iter().fold(b2, |m, l| m.max(l.abs()));
    match levels2.iter().map(|l| (l - b2).abs()).fold(f64::INFINITY, f64::min) {
        gap if gap >= 1e-9 * scale => Ok(()),
        gap => Err(IntervalError::SingularAtInfinity { beta, gap }),
    }
}

/// The smallest β the scalings prove at ω (ω = ∞: at M(∞) = D_m).
fn level_at(ev: &FrequencyEvaluator, sys: &StateSpace, s: &DgScalings, w: f64) -> Result<f64, IntervalError> {
    let m = if w.is_finite() {
        ev.eval_checked(w).map_err(|e| IntervalError::Numerical(e.to_string()))?
    } else {
        to_complex(&sys.d)
    };
    certify_upper_bound(m.as_ref(), s.d_w.as_ref(), s.d_z.as_ref(), s.g.as_ref())
        .map_err(|e| IntervalError::Numerical(format!("D-G certificate at ω = {w}: {e}")))
}

/// The frequencies ω ≥ 0 where Φ_β(jω) is singular for these scalings (the imaginary
/// eigenvalues of H, taken with a generous tolerance: a spurious one only makes a certificate
/// more cautious). R = Φ_β(∞) must be nonsingular (an error otherwise); it need not be negative
/// definite, which it is only when β is above the level the scalings prove at ω = ∞.
pub fn dg_crossing_frequencies(
    sys: &StateSpace,
    ev: &FrequencyEvaluator,
    s: &DgScalings,
    beta: f64,
) -> Result<Vec<f64>, IntervalError> {
    crossings_given_levels(sys, ev, s, beta, &levels_squared_at_infinity(sys, s)?)
}

/// [`dg_crossing_frequencies`] with the scalings' squared levels at ω = ∞ already at hand.
fn crossings_given_levels(
    sys: &StateSpace,
    ev: &FrequencyEvaluator,
    s: &DgScalings,
    beta: f64,
    levels2_at_infinity: &[f64],
) -> Result<Vec<f64>, IntervalError> {
    check_distance_from_levels_at_infinity(levels2_at_infinity, beta)?;
    let n = sys.a.nrows();
    let j = c64::new(0.0, 1.0);
    let (a, b, c, dm) = (to_complex(&sys.a), to_complex(&sys.b), to_complex(&sys.c), to_complex(&sys.d));
    let gstar = s.g.adjoint().to_owned();
    let b2 = beta * beta;
    let r = dm.adjoint() * &s.d_z * &dm + (&s.g * &dm - dm.adjoint() * &gstar) * faer::Scale(j)
        - &s.d_w * faer::Scale(c64::new(b2, 0.0));
    let ri = inverse(&r)?;
    let q = c.adjoint() * &s.d_z * &c;
    let sm = c.adjoint() * (&s.d_z * &dm - &gstar * faer::Scale(j));
    let h11 = &a - &b * &ri * sm.adjoint();
    let h12 = &b * &ri * b.adjoint();
    let h21 = &q - &sm * &ri * sm.adjoint();
    let h22 = &sm * &ri * b.adjoint() - a.adjoint();
    let h = Mat::from_fn(2 * n, 2 * n, |i, k| match (i < n, k < n) {
        (true, true) => h11[(i, k)],
        (true, false) => h12[(i, k - n)],
        (false, true) => h21[(i - n, k)],
        (false, false) => h22[(i - n, k - n)],
    });
    let scale = h.norm_l2().max(1.0);
    let eig =
        h.eigenvalues().map_err(|e| IntervalError::Numerical(format!("eigenvalues of the D-G Hamiltonian: {e:?}")))?;
    // An eigenvalue jω is a crossing at ω (signed: Π is complex, so Φ at −ω is another
    // matrix). Near the axis (|Re| up to 1e-6 ‖H‖): a crossing if the scalings' level there is
    // within 1e-4 of β; on it to round-off: a crossing.
    let near = |w: f64| level_at(ev, sys, s, w).map(|l| (l - beta).abs() <= 1e-4 * beta).unwrap_or(true);
    let mut w: Vec<f64> = eig
        .iter()
        .filter(|z| z.im >= -1e-12 * scale)
        .filter(|z| {
            z.re.abs() <= 1e-9 * scale.max(z.norm())
                || (z.re.abs() <= 1e-6 * scale.max(z.norm()) && near(z.im.max(0.0)))
        })
        .map(|z| z.im.max(0.0))
        .collect();
    w.sort_by(f64::total_cmp);
    w.dedup_by(|x, y| (*x - *y).abs() <= 1e-9 * y.abs().max(1e-12));
    Ok(w)
}

/// The smallest level β, at most `max_tries` raises above the levels the scalings prove at the
/// ends, that they prove on all of [lo, hi] (hi may be +∞, and then at ω = ∞ too); None if none
/// was.
///
/// On a finite interval the level at ω = ∞ need not enter: Φ_β is continuous on [lo, hi] and
/// negative definite at lo, so it stays so unless it is singular somewhere inside, which is an
/// eigenvalue jω of H. That needs R = Φ_β(∞) nonsingular, not negative definite. Scalings
/// optimised at a low frequency can prove a level at ∞ a hundred times their level at ω
/// (the launcher's flexible loop at 0.35 rad/s: 169 against 0.89), and starting above it held
/// every interval up to it (docs/mu.md, "The D-G certificate without the level at ∞"). The
/// iteration from the ends' levels is tried first; where it fails, or ends above the level at
/// ∞, the one from above that level (R ≺ 0 throughout) is tried too and the lower kept, so the
/// result is never above what starting there alone gives.
pub fn certify_dg_interval(
    sys: &StateSpace,
    ev: &FrequencyEvaluator,
    s: &DgScalings,
    lo: f64,
    hi: f64,
    max_tries: usize,
) -> Result<Option<f64>, IntervalError> {
    let levels2 = levels_squared_at_infinity(sys, s)?;
    let ends = level_at(ev, sys, s, lo)?.max(level_at(ev, sys, s, hi)?);
    let above_infinity = ends.max(level_at_infinity(&levels2)) * (1.0 + 1e-6) + 1e-300;
    let from_ends = if hi.is_finite() {
        raise_until_certified(sys, ev, s, &levels2, (lo, hi), ends * (1.0 + 1e-6) + 1e-300, max_tries)?
    } else {
        None
    };
    if from_ends.is_some_and(|b| b <= above_infinity) {
        return Ok(from_ends);
    }
    let from_above = raise_until_certified(sys, ev, s, &levels2, (lo, hi), above_infinity, max_tries)?;
    Ok(match (from_ends, from_above) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    })
}

/// The level iteration of [`certify_dg_interval`] from β = `beta`.
fn raise_until_certified(
    sys: &StateSpace,
    ev: &FrequencyEvaluator,
    s: &DgScalings,
    levels2_at_infinity: &[f64],
    (lo, hi): (f64, f64),
    mut beta: f64,
    max_tries: usize,
) -> Result<Option<f64>, IntervalError> {
    let mut slack = 1e-6;
    for _ in 0..max_tries {
        let crossings = match crossings_given_levels(sys, ev, s, beta, levels2_at_infinity) {
            Ok(c) => c,
            // β at (or next to) a level the scalings have at ∞: R is singular there, so step past it
            Err(IntervalError::SingularAtInfinity { .. }) if hi.is_finite() => {
                beta *= 1.0 + 1e-4;
                continue;
            }
            Err(e) => return Err(e),
        };
        let inside: Vec<f64> = crossings.into_iter().filter(|&w| w >= lo && w <= hi).collect();
        if inside.is_empty() {
            return Ok(Some(beta));
        }
        // The level exceeds β between crossings: raise β to the largest level at their
        // midpoints (Bruinsma & Steinbuch's two-step iteration, as in crate::interval).
        let mut cuts = vec![lo];
        cuts.extend(&inside);
        cuts.push(if hi.is_finite() { hi } else { 2.0 * inside.last().copied().unwrap_or(lo).max(1.0) });
        let mut top = beta;
        for pair in cuts.windows(2) {
            let mid = if pair[0] > 0.0 { (pair[0] * pair[1]).sqrt() } else { 0.5 * pair[1] };
            top = top.max(level_at(ev, sys, s, mid)?);
        }
        beta = top * (1.0 + slack);
        slack *= 2.0;
    }
    Ok(None)
}

/// Which D-G scalings a piece of [`dg_piece`] searches at its frontier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PieceScalings {
    /// One d_i and one g_i per block ([`crate::mu::scalar_dg`]): a few milliseconds.
    Scalar,
    /// Full Hermitian D and G per block by the quasi-Newton bound
    /// ([`crate::mu::quasi_newton`], [`PIECE_QUASI_NEWTON_STEPS`] steps): tighter on repeated blocks, a hundred times
    /// dearer.
    QuasiNewton,
}

/// One piece of a frequency-axis certificate with a D-G bound: with the scalings searched at
/// M(jx), the level stays below γ from x up to the first eigenvalue jω of the D-G Hamiltonian
/// above x (+∞ when none). The end of the piece, or None when the scalings do not bring the
/// level below γ at x, at ω = ∞ or at a check point (the poles' frequencies inside the piece
/// and its midpoint, as in [`crate::interval::balanced_piece`]). `peaks`: the frequencies of
/// M's poles, sorted.
pub fn dg_piece(
    sys: &StateSpace,
    ev: &FrequencyEvaluator,
    blocks: &crate::mu::BlockStructure,
    x: f64,
    gamma: f64,
    peaks: &[f64],
    kind: PieceScalings,
) -> Result<Option<f64>, IntervalError> {
    use crate::mu::scalar_dg::{scalar_dg_bound, scalar_dg_matrices};
    let m = ev.eval_checked(x).map_err(|e| IntervalError::Numerical(e.to_string()))?;
    let failed = |e: crate::mu::MuError| IntervalError::Numerical(format!("D-G bound at ω = {x}: {e}"));
    let (level, s) = match kind {
        PieceScalings::Scalar => {
            let found = scalar_dg_bound(m.as_ref(), blocks, SCALAR_DG_EVALUATIONS, 0.5 * gamma).map_err(failed)?;
            let (d, g) = scalar_dg_matrices(blocks, &found);
            (found.level, DgScalings::square(d, g))
        }
        PieceScalings::QuasiNewton => {
            let settings = crate::mu::descent::DescentSettings {
                max_iterations: PIECE_QUASI_NEWTON_STEPS,
                ..crate::mu::descent::DescentSettings::default()
            };
            let up =
                crate::mu::quasi_newton::upper_bound_quasi_newton(m.as_ref(), blocks, &settings).map_err(failed)?;
            (up.value, DgScalings::square(up.d, up.g))
        }
    };
    if level >= gamma {
        return Ok(None);
    }
    // R = Φ_γ(∞) need not be negative definite for a piece that ends before ∞ (see
    // certify_dg_interval); one that reaches ∞ needs it.
    let levels2 = levels_squared_at_infinity(sys, &s)?;
    let crossings = match crossings_given_levels(sys, ev, &s, gamma, &levels2) {
        Ok(c) => c,
        // γ at a level the scalings have at ∞: no piece from these scalings at this γ
        Err(IntervalError::SingularAtInfinity { .. }) => return Ok(None),
        Err(e) => return Err(e),
    };
    let end = crossings.into_iter().filter(|&w| w > x).fold(f64::INFINITY, f64::min);
    if !end.is_finite() && level_at_infinity(&levels2) >= gamma {
        return Ok(None);
    }
    for w in crate::interval::check_points(peaks, x, end) {
        if level_at(ev, sys, &s, w)? >= gamma {
            return Ok(None);
        }
    }
    Ok(Some(end))
}

/// L-BFGS steps of the quasi-Newton scalings of a [`dg_piece`]. Fewer than the margin's 200:
/// on the launcher at (55 s, 20 deg/s) the branch and bound reached 0.8385 in 300 boxes and
/// 59 s with 60 steps, against 0.5590 in 1 min 56 s with 200 (a piece needs the level below 1,
/// not at its minimum; docs/performance.md).
const PIECE_QUASI_NEWTON_STEPS: usize = 60;

/// Eigenvalue problems the scalar D-G search of [`dg_piece`] may spend per piece.
const SCALAR_DG_EVALUATIONS: usize = 400;

/// One interval of [`certified_dg_upper`] with the scalings of its ends and its certified level.
struct Piece {
    lo: f64,
    hi: f64,
    s_lo: Vec<DgScalings>,
    /// Empty for the interval that reaches ∞.
    s_hi: Vec<DgScalings>,
    /// The certified level on [lo, hi] (∞ if neither end's scalings certified it) and the
    /// larger of the levels the ends' own scalings prove there (both ∞ for an interval left to
    /// its cap).
    level: f64,
    ends: f64,
    /// The D-G level certified on the interval this one was split from (∞ for a grid
    /// interval).
    cap: f64,
    /// The level the caller's other certificate proves on the grid interval this one lies in
    /// (the balanced one; ∞ if none).
    other: f64,
    /// Not certified yet: left to `other` while that is below the supremum (`level`, `ends`
    /// are ∞ until it is).
    pending: bool,
    /// Certified with its ends' first scalings only, others left to try.
    untried: bool,
}

impl Piece {
    /// What the D-G scalings certify on [lo, hi]: its own level, or its parent's if lower.
    fn dg(&self) -> f64 {
        self.level.min(self.cap)
    }

    /// What is certified on [lo, hi]: the D-G level, or the other certificate's if lower.
    fn effective(&self) -> f64 {
        self.dg().min(self.other)
    }
}

/// How [`certified_dg_upper`] refines: `scalings_at(ω)` computes D-G scalings at a new
/// frequency (an optimised bound), used on the interval that holds the supremum while its
/// certified level is more than `tolerance` above its ends' levels, at most `budget` times.
pub struct Refinement<'a> {
    pub scalings_at: &'a dyn Fn(f64) -> Result<DgScalings, IntervalError>,
    pub budget: usize,
    pub tolerance: f64,
}

/// sup over ω ≥ 0 of a D-G upper bound of µ(M(jω)) certified between the points of `grid`
/// (sorted, from 0; each with the scalings computed there: none, or several, e.g. from
/// several descent paths): on each interval the scalings of both ends tried, the best kept
/// (a point's second and later scalings only once the interval holds the supremum);
/// `fallback(ω)` gives scalings where a point has none (e.g. Osborne's D with G = 0). The
/// interval holding the supremum is split at its midpoint, with new scalings there, while
/// that tightens it ([`Refinement`]). `caps[k]`, where
/// given, is a level already certified on grid interval k by another certificate (the balanced
/// one of [`crate::interval::certified_balanced_pieces`]): each interval keeps the lower of
/// the two, so the supremum is that of the better certificate interval by interval, never
/// above either one's. None if an interval could be certified by neither.
pub fn certified_dg_upper(
    sys: &StateSpace,
    grid: &[(f64, Vec<DgScalings>)],
    caps: &[Option<f64>],
    fallback: &dyn Fn(f64) -> Result<DgScalings, IntervalError>,
    refinement: &Refinement,
) -> Result<Option<f64>, IntervalError> {
    let ev = FrequencyEvaluator::new(sys).map_err(|e| IntervalError::Numerical(e.to_string()))?;
    // `s_hi` is empty for the interval that reaches ∞. With `all` false only each end's first
    // scalings are tried: the others are tried when the piece comes to hold the supremum (no
    // piece below it can change the result).
    let certify =
        |lo: f64, hi: f64, s_lo: Vec<DgScalings>, s_hi: Vec<DgScalings>, all: bool| -> Result<Piece, IntervalError> {
            let take = if all { usize::MAX } else { 1 };
            let mut level = f64::INFINITY;
            for s in s_lo.iter().take(take).chain(s_hi.iter().take(take)) {
                // scalings that fail on this interval (R not negative definite, no level found)
                // leave it to the others
                if let Ok(Some(b)) = certify_dg_interval(sys, &ev, s, lo, hi, 30) {
                    level = level.min(b);
                }
            }
            // each end's own level: the best of its scalings there
            let own = |at: f64, set: &[DgScalings]| -> Result<f64, IntervalError> {
                set.iter().take(take).try_fold(f64::INFINITY, |m, s| Ok(m.min(level_at(&ev, sys, s, at)?)))
            };
            let untried = !all && (s_lo.len() > 1 || s_hi.len() > 1);
            let mut ends = own(lo, &s_lo)?;
            if !s_hi.is_empty() {
                ends = ends.max(own(hi, &s_hi)?);
            }
            let inf = f64::INFINITY;
            Ok(Piece { lo, hi, s_lo, s_hi, level, ends, cap: inf, other: inf, pending: false, untried })
        };
    let scalings = |k: usize| -> Result<Vec<DgScalings>, IntervalError> {
        if grid[k].1.is_empty() {
            Ok(vec![fallback(grid[k].0)?])
        } else {
            Ok(grid[k].1.clone())
        }
    };
    // The intervals in decreasing order of their caps: once the next cap is at or below the
    // supremum certified so far, no interval left can raise it, and each keeps its cap (the
    // same supremum as certifying them all; on the launcher's flexible model the balanced caps
    // sit below most D-G levels).
    let cap = |k: usize| caps.get(k).copied().flatten().unwrap_or(f64::INFINITY);
    let mut order: Vec<usize> = (0..grid.len()).collect();
    order.sort_by(|&a, &b| cap(b).total_cmp(&cap(a)));
    let mut pieces = Vec::with_capacity(grid.len() + refinement.budget);
    let mut sup = 0.0_f64;
    for k in order {
        let hi = grid.get(k + 1).map_or(f64::INFINITY, |p| p.0);
        let s_hi = if k + 1 < grid.len() { scalings(k + 1)? } else { Vec::new() };
        let piece = if cap(k) <= sup {
            let inf = f64::INFINITY;
            Piece {
                lo: grid[k].0,
                hi,
                s_lo: scalings(k)?,
                s_hi,
                level: inf,
                ends: inf,
                cap: inf,
                other: cap(k),
                pending: true,
                untried: false,
            }
        } else {
            Piece { other: cap(k), ..certify(grid[k].0, hi, scalings(k)?, s_hi, false)? }
        };
        sup = sup.max(piece.effective());
        pieces.push(piece);
    }
    let mut budget = refinement.budget;
    while let Some(i) = (0..pieces.len()).max_by(|&a, &b| pieces[a].effective().total_cmp(&pieces[b].effective())) {
        if pieces[i].pending {
            // The supremum came down to an interval left to its cap: certify it now.
            let p = pieces.swap_remove(i);
            pieces.push(Piece { other: p.other, ..certify(p.lo, p.hi, p.s_lo, p.s_hi, false)? });
            continue;
        }
        if pieces[i].untried {
            // It holds the supremum with its ends' first scalings: try the others too.
            let p = pieces.swap_remove(i);
            pieces.push(Piece { cap: p.cap, other: p.other, ..certify(p.lo, p.hi, p.s_lo, p.s_hi, true)? });
            continue;
        }
        if budget == 0 {
            break;
        }
        budget -= 1;
        let p = &pieces[i];
        if !p.hi.is_finite() || p.effective() <= p.ends * (1.0 + refinement.tolerance) || p.hi - p.lo <= 1e-9 * p.hi {
            break;
        }
        let mid = if p.lo > 0.0 { (p.lo * p.hi).sqrt() } else { 0.5 * p.hi };
        let s_mid = (refinement.scalings_at)(mid)?;
        let (cap, other) = (p.dg(), p.other);
        let p = pieces.swap_remove(i);
        let halves =
            [certify(p.lo, mid, p.s_lo, vec![s_mid.clone()], false)?, certify(mid, p.hi, vec![s_mid], p.s_hi, false)?];
        for mut half in halves {
            // the parent's certificates still hold on each half
            (half.cap, half.other) = (cap, other);
            pieces.push(half);
        }
    }
    let worst = pieces.iter().map(Piece::effective).fold(0.0, f64::max);
    Ok(worst.is_finite().then_some(worst))
}

/// Osborne's block scaling at M(jω) as D-G scalings with G = 0 (the balanced bound's).
pub fn osborne_scalings(m: MatRef<c64>, blocks: &crate::mu::BlockStructure) -> DgScalings {
    let (d_w, d_z) = crate::mu::balance::osborne_dg_scaling(m, blocks, 50);
    DgScalings { g: Mat::zeros(d_w.nrows(), d_z.nrows()), d_w, d_z }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The certificate tests' grid: ω = 0 and 25 log-spaced points from 0.01 to 100 rad/s.
    fn test_grid() -> Vec<f64> {
        let mut grid = vec![0.0];
        grid.extend(crate::freq::log_grid(0.01, 100.0, 25));
        grid
    }

    /// Osborne's scalings at `w`, the certificate's fallback where no D-G bound was computed.
    fn osborne_at(
        ev: &FrequencyEvaluator,
        blocks: &crate::mu::BlockStructure,
        w: f64,
    ) -> Result<DgScalings, IntervalError> {
        Ok(osborne_scalings(ev.eval_checked(w).unwrap().as_ref(), blocks))
    }

    /// The quasi-Newton bound's scalings at M(jω) after `steps` L-BFGS steps.
    fn descent_at(ev: &FrequencyEvaluator, blocks: &crate::mu::BlockStructure, w: f64, steps: usize) -> DgScalings {
        let m = ev.eval_checked(w).unwrap();
        let settings = crate::mu::descent::DescentSettings { max_iterations: steps, ..Default::default() };
        let up = crate::mu::quasi_newton::upper_bound_quasi_newton(m.as_ref(), blocks, &settings).unwrap();
        DgScalings::square(up.d, up.g)
    }

    /// The balanced certificate as caps, interval by interval: the capped D-G certificate is
    /// at most the uncapped one and at most the balanced one, and still at least 1 / the
    /// smallest unstable point of a 41³ brute-force sweep of [−2, 2]³ (a certificate of sup µ
    /// cannot be below a µ that a destabilising parameter value attains), on random
    /// three-parameter models.
    #[test]
    fn balanced_caps_never_loosen_and_never_break_the_certificate() {
        use crate::test_models::{brute_force_k_max, exact_lft_system, random_three_parameter_model, Rng};
        let mut rng = Rng(5);
        let mut compared = 0;
        for _ in 0..3 {
            let model = random_three_parameter_model(&mut rng);
            let (sys, blocks) = exact_lft_system(&model);
            let grid = test_grid();
            let ev = FrequencyEvaluator::new(&sys).unwrap();
            let fallback = |w: f64| osborne_at(&ev, &blocks, w);
            // D-G scalings from 60 quasi-Newton steps, so that the two certificates differ
            let scalings_at = |w: f64| -> Result<DgScalings, IntervalError> { Ok(descent_at(&ev, &blocks, w, 60)) };
            let refinement = Refinement { scalings_at: &scalings_at, budget: 4, tolerance: 0.01 };
            let points: Vec<(f64, Vec<DgScalings>)> =
                grid.iter().map(|&w| (w, vec![scalings_at(w).unwrap()])).collect();
            let caps = crate::interval::certified_balanced_pieces(&sys, &blocks, &grid).unwrap();
            let balanced = caps.iter().try_fold(0.0_f64, |m, p| p.map(|g| m.max(g)));
            let free = certified_dg_upper(&sys, &points, &[], &fallback, &refinement).unwrap();
            let capped = certified_dg_upper(&sys, &points, &caps, &fallback, &refinement).unwrap().unwrap();
            let (brute, _) = brute_force_k_max(&model);
            println!("certified µ: capped {capped:.4}, D-G {free:?}, balanced {balanced:?}; sweep k {brute:.4}");
            for other in [free, balanced].into_iter().flatten() {
                assert!(capped <= other * (1.0 + 1e-12), "capped {capped} above {other}");
            }
            if brute.is_finite() {
                assert!(capped >= (1.0 / brute) * (1.0 - 1e-9), "capped {capped} below 1/{brute}");
                compared += 1;
            }
        }
        assert!(compared >= 2, "only {compared} models were unstable in the sweep's box");
    }

    /// Several scalings per grid point (as the margin's two descent paths give): with no
    /// refinement, the certificate with both sets is at most the one with either set alone
    /// (each interval keeps its best scalings, and a set tried only on the intervals that
    /// come to hold the supremum changes nothing below it), and still at least 1 / the
    /// smallest unstable point of a 41³ sweep of [−2, 2]³, on random three-parameter models.
    /// The sets hold the descent's scalings at alternate points, so both together are
    /// tighter than either.
    #[test]
    fn several_scalings_a_point_certify_at_most_either_set() {
        use crate::test_models::{brute_force_k_max, exact_lft_system, random_three_parameter_model, Rng};
        let mut rng = Rng(7);
        let (mut compared, mut tighter) = (0, 0);
        for _ in 0..3 {
            let model = random_three_parameter_model(&mut rng);
            let (sys, blocks) = exact_lft_system(&model);
            let grid = test_grid();
            let ev = FrequencyEvaluator::new(&sys).unwrap();
            let fallback = |w: f64| osborne_at(&ev, &blocks, w);
            let none = |_: f64| -> Result<DgScalings, IntervalError> { unreachable!("no refinement") };
            let refinement = Refinement { scalings_at: &none, budget: 0, tolerance: 0.01 };
            // each set with the descent's scalings at every other point, Osborne's at the rest
            let set = |parity: usize| -> Vec<DgScalings> {
                grid.iter()
                    .enumerate()
                    .map(|(k, &w)| if k % 2 == parity { descent_at(&ev, &blocks, w, 60) } else { fallback(w).unwrap() })
                    .collect()
            };
            let (a, b) = (set(0), set(1));
            let with = |sets: &[&Vec<DgScalings>]| -> f64 {
                let points: Vec<(f64, Vec<DgScalings>)> =
                    grid.iter().enumerate().map(|(k, &w)| (w, sets.iter().map(|s| s[k].clone()).collect())).collect();
                certified_dg_upper(&sys, &points, &[], &fallback, &refinement).unwrap().unwrap_or(f64::INFINITY)
            };
            let (only_a, only_b, both, both_b_first) = (with(&[&a]), with(&[&b]), with(&[&a, &b]), with(&[&b, &a]));
            println!(
                "certified µ: even points {only_a:.5}, odd points {only_b:.5}, both {both:.5} ({both_b_first:.5})"
            );
            for both in [both, both_b_first] {
                assert!(both <= only_a.min(only_b) * (1.0 + 1e-12), "both {both} above {only_a} or {only_b}");
            }
            if both < only_a.min(only_b) * (1.0 - 1e-6) {
                tighter += 1;
            }
            let (brute, _) = brute_force_k_max(&model);
            if brute.is_finite() {
                assert!(both >= (1.0 / brute) * (1.0 - 1e-9), "both {both} below 1/{brute}");
                compared += 1;
            }
        }
        assert!(compared >= 2, "only {compared} models were unstable in the sweep's box");
        assert!(tighter >= 1, "both sets were never tighter than the better one alone");
    }

    /// M(s) = ω²/(s² + 2ζωs + ω²) with one real scalar block, D = 1 and a constant G = g: the
    /// level is √(|M|² − 2g Im M) (scalar Φ = |M|² + j g (M − M̄) − β²). Every crossing the
    /// Hamiltonian reports lies where that level equals β, a dense sweep changes sign exactly
    /// there, and the certified level of an interval is at least the sweep's maximum on it.
    #[test]
    fn dg_crossings_are_where_the_level_meets_beta() {
        let (w0, z, g) = (3.0, 0.1, 0.8);
        let sys = StateSpace::unnamed(
            Mat::from_fn(2, 2, |i, j| [[0.0, 1.0], [-w0 * w0, -2.0 * z * w0]][i][j]),
            Mat::from_fn(2, 1, |i, _| [0.0, w0 * w0][i]),
            Mat::from_fn(1, 2, |_, j| [1.0, 0.0][j]),
            Mat::zeros(1, 1),
        )
        .unwrap();
        let ev = FrequencyEvaluator::new(&sys).unwrap();
        let s = DgScalings {
            d_w: Mat::from_fn(1, 1, |_, _| c64::new(1.0, 0.0)),
            d_z: Mat::from_fn(1, 1, |_, _| c64::new(1.0, 0.0)),
            g: Mat::from_fn(1, 1, |_, _| c64::new(g, 0.0)),
        };
        let level = |w: f64| {
            let m = ev.eval_checked(w).unwrap()[(0, 0)];
            (m.norm_sqr() - 2.0 * g * m.im).max(0.0).sqrt()
        };
        // the closed form against the certificate's own level
        for w in [0.5, 2.9, 3.1, 7.0] {
            assert!((level(w) - level_at(&ev, &sys, &s, w).unwrap()).abs() < 1e-12 * level(w));
        }
        let sweep: Vec<(f64, f64)> =
            (0..20_000).map(|k| 1e-2 * 1e4f64.powf(k as f64 / 19_999.0)).map(|w| (w, level(w))).collect();
        let peak = sweep.iter().map(|p| p.1).fold(0.0, f64::max);
        let beta = 0.6 * peak;
        let crossings = dg_crossing_frequencies(&sys, &ev, &s, beta).unwrap();
        let sign_changes = sweep.windows(2).filter(|p| (p[0].1 - beta).signum() != (p[1].1 - beta).signum()).count();
        println!("peak {peak}, β {beta}: crossings {crossings:?}, sweep sign changes {sign_changes}");
        assert_eq!(crossings.len(), sign_changes, "{crossings:?}");
        for &w in &crossings {
            assert!((level(w) - beta).abs() < 1e-8 * beta, "level {} at {w} against β {beta}", level(w));
        }
        let cert = certify_dg_interval(&sys, &ev, &s, 0.0, f64::INFINITY, 30).unwrap().unwrap();
        println!("certified {cert} against the sweep's {peak}");
        assert!(cert >= peak * (1.0 - 1e-9) && cert <= peak * 1.001, "{cert} against {peak}");
    }

    /// A finite interval is certified without the level at ω = ∞. With
    /// M(s) = k ω₁²/(s² + 2ζω₁s + ω₁²) + d s/(s + a), one real scalar block, D = 1 and G = g: a
    /// resonance at ω₁ = 0.05 rad/s (peak about 1.5) under a high-pass whose level at ∞ is
    /// d = 100. On [0.01, 0.1], which holds the resonance, the certified level lies between the
    /// maximum of a dense sweep of the closed form √(|M|² − 2g Im M) and 0.1 % above it, with
    /// R = Φ_β(∞) indefinite the whole time; on [0.01, ∞) it is at least d.
    #[test]
    fn finite_intervals_do_not_need_the_level_at_infinity() {
        let (w1, z, k, a, d, g) = (0.05, 0.1, -0.2, 10.0, 100.0, 0.02);
        let sys = StateSpace::unnamed(
            Mat::from_fn(3, 3, |i, j| [[0.0, 1.0, 0.0], [-w1 * w1, -2.0 * z * w1, 0.0], [0.0, 0.0, -a]][i][j]),
            Mat::from_fn(3, 1, |i, _| [0.0, k * w1 * w1, 1.0][i]),
            Mat::from_fn(1, 3, |_, j| [1.0, 0.0, -d * a][j]),
            Mat::from_fn(1, 1, |_, _| d),
        )
        .unwrap();
        let ev = FrequencyEvaluator::new(&sys).unwrap();
        let one = || Mat::from_fn(1, 1, |_, _| c64::new(1.0, 0.0));
        let s = DgScalings { d_w: one(), d_z: one(), g: Mat::from_fn(1, 1, |_, _| c64::new(g, 0.0)) };
        let level = |w: f64| {
            let jw = c64::new(0.0, w);
            let m = c64::new(k * w1 * w1, 0.0) / (c64::new(w1 * w1 - w * w, 2.0 * z * w1 * w)) + jw * d / (jw + a);
            (m.norm_sqr() - 2.0 * g * m.im).max(0.0).sqrt()
        };
        let (lo, hi) = (0.01_f64, 0.1_f64);
        let sweep_max = (0..20_000).map(|i| lo * (hi / lo).powf(i as f64 / 19_999.0)).map(level).fold(0.0, f64::max);
        let at_infinity = level_at(&ev, &sys, &s, f64::INFINITY).unwrap();
        assert!((at_infinity - d).abs() < 1e-9 * d, "level at ∞ {at_infinity}");
        assert!(level(lo).max(level(hi)) < 0.9 * sweep_max, "the peak must lie inside the interval");
        let cert = certify_dg_interval(&sys, &ev, &s, lo, hi, 30).unwrap().expect("certified");
        println!("[{lo}, {hi}]: certified {cert}, sweep {sweep_max}, level at ∞ {at_infinity}");
        assert!(cert >= sweep_max * (1.0 - 1e-9) && cert <= sweep_max * 1.001, "{cert} against {sweep_max}");
        let to_infinity = certify_dg_interval(&sys, &ev, &s, lo, f64::INFINITY, 30).unwrap().expect("certified");
        assert!(to_infinity >= d, "[{lo}, ∞) certified {to_infinity} below the level at ∞");
    }
}
