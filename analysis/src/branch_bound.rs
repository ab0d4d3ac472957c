//! A lower bound of the robust stability margin k_max by branch and bound in parameter space,
//! for a Δ of repeated real scalars (one real parameter per block).
//!
//! The µ upper bound of the whole box is conservative for real parameters: it bounds µ over
//! complex perturbations and over all the box at once (on the launcher the bound of k_max
//! from below stays 2 to 10 times under the destabilising point found by
//! [`crate::crossing`], docs/mu.md). Cut the box into sub-boxes and the conservatism of each
//! shrinks with its size, so that only the sub-boxes near the stability boundary need to be
//! small (Ferreres, *A Practical Approach to Robustness Analysis with Aeronautical
//! Applications*, Kluwer 1999, ch. 6; Zhou, Doyle & Glover 1996, §11.3 for the LFT algebra).
//!
//! A sub-box δ = c + r∘δ', δ' ∈ [−1, 1]^q, is again an LFT in δ' (its centre absorbed into
//! the state equation, [`box_system`]), and it is certified stable when its centre A(c) is
//! stable and an upper bound of µ of its own M(jω) stays below 1 at every frequency ω ≥ 0. That
//! is shown piece by piece along the frequency axis from ω = 0: at the frontier x, scalings
//! computed at M(jx) hold the bound below 1 up to the first imaginary eigenvalue of their
//! Hamiltonian above x ([`crate::interval::balanced_piece`], [`crate::interval_dg::dg_piece`]),
//! so the certificate holds between frequencies, not only on a grid. The scalings, cheapest
//! first: the balanced (complex-µ) D; one d_i and g_i per block; the quasi-Newton bound's full
//! D and G (needed near the drift pair, where the roll-rate parameter turns the pole along the
//! imaginary axis and only G sees that the parameter is real).
//!
//! The search: boxes of [−U, U]^q (U the best destabilising ‖δ‖∞ known, an upper bound of
//! k_max) are examined nearest the origin first in the ∞-norm, each first cut to the cube of
//! radius U / target (only that cube must be covered for the target gap, and a box reaching
//! past it towards the instability at U could never be certified). One that cannot be
//! certified is halved along its widest side; one whose centre or a corner is unstable (the
//! corners are checked before the certificate is tried) also gives a crossing on the ray from
//! the origin, which lowers U when it is nearer. When the nearest box left open is
//! at distance L, every δ with ‖δ‖∞ < L lies in a certified box: L ≤ k_max ≤ U, whenever the
//! search stops. With a cube [−k0, k0]^q known stable, a box left open that is not inside it
//! holds no point with ‖δ‖∞ < k0 that the cube does not already cover, so L is then the larger
//! of that distance and k0. It stops when U / L reaches the target ratio or the box budget is
//! spent.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use faer::prelude::Solve;
use faer::Mat;

use crate::freq::FrequencyEvaluator;
use crate::interval::{balanced_piece, IntervalError};
use crate::interval_dg::{dg_piece, PieceScalings};
use crate::mu::{Block, BlockStructure};
use crate::schur::eigenvalues;
use crate::StateSpace;

/// Why the search could not run.
#[derive(Debug, thiserror::Error)]
pub enum BranchBoundError {
    #[error("block {index} of Δ is not a repeated real scalar: branch and bound works in real parameter space")]
    NotReal { index: usize },
    #[error("the nominal state matrix is not stable (eigenvalue {re:+.6e} {im:+.6e}j)")]
    NominallyUnstable { re: f64, im: f64 },
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting { name: &'static str, reason: String },
    #[error("the known upper bound of k_max must be finite and positive, got {0}")]
    InvalidUpper(f64),
    #[error("on the box centred at {centre:?} with half-widths {radius:?}: {message}")]
    Box { centre: Vec<f64>, radius: Vec<f64>, message: String },
}

/// Settings of [`branch_and_bound`]; checked up front.
#[derive(Debug, Clone)]
pub struct BranchBoundSettings {
    /// Stop when k_max's upper bound over its lower bound is at most this (1.05: a 5 % gap).
    pub target_ratio: f64,
    /// Most boxes examined (each one stability check and one certificate).
    pub max_boxes: usize,
    /// Most scalings chained over the frequency axis in one box's certificate.
    pub max_pieces: usize,
    /// Also try the full D-G scalings of the quasi-Newton bound where the balanced and the
    /// scalar D-G pieces fail (repeated blocks: far tighter, far dearer).
    pub full_dg: bool,
    /// Half-width of a cube about the origin already known to be stable (a certified k_max
    /// lower bound of the whole box, valid at every frequency; 0: none). Boxes inside it are
    /// counted certified without being examined.
    pub known_stable: f64,
}

impl Default for BranchBoundSettings {
    fn default() -> Self {
        Self { target_ratio: 1.05, max_boxes: 20_000, max_pieces: 200, full_dg: true, known_stable: 0.0 }
    }
}

impl BranchBoundSettings {
    pub fn validate(&self) -> Result<(), BranchBoundError> {
        if !(self.target_ratio.is_finite() && self.target_ratio > 1.0) {
            return Err(BranchBoundError::InvalidSetting {
                name: "target_ratio",
                reason: format!("{} is not a finite number above 1", self.target_ratio),
            });
        }
        if !(self.known_stable.is_finite() && self.known_stable >= 0.0) {
            return Err(BranchBoundError::InvalidSetting {
                name: "known_stable",
                reason: format!("{} is not a finite non-negative number", self.known_stable),
            });
        }
        for (name, v) in [("max_boxes", self.max_boxes), ("max_pieces", self.max_pieces)] {
            if v == 0 {
                return Err(BranchBoundError::InvalidSetting { name, reason: "must be at least 1".into() });
            }
        }
        Ok(())
    }
}

/// How the search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum BranchBoundStatus {
    /// upper / lower ≤ the target ratio.
    Converged,
    /// The box budget ran out first; the bounds hold, with a wider gap.
    BudgetExhausted,
}

/// The bounds found, and what they cost.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BranchBound {
    /// Every δ with ‖δ‖∞ below it is in a certified box.
    pub k_max_lower: f64,
    /// The smallest destabilising ‖δ‖∞ known (given, or found by the search).
    pub k_max_upper: f64,
    /// The destabilising δ of `k_max_upper` (one value per block), when the search found it;
    /// None when the given bound stood.
    pub worst_delta: Option<Vec<f64>>,
    /// |Im| of the eigenvalue on the imaginary axis at `worst_delta`.
    pub worst_omega_rad_s: Option<f64>,
    pub boxes_examined: usize,
    pub boxes_certified: usize,
    /// Boxes still open when the search stopped (each at distance ≥ `k_max_lower`, or straddling
    /// the cube of `known_stable`).
    pub boxes_open: usize,
    /// The nearest of them, (centre, half-widths), one value per block: where the search
    /// stalled (`k_max_lower` is its distance, or `known_stable` where that is larger); None
    /// when none is left.
    pub nearest_open: Option<(Vec<f64>, Vec<f64>)>,
    pub status: BranchBoundStatus,
}

/// A sub-box: centre, half-widths, and its ∞-norm distance from the origin.
#[derive(Debug, Clone)]
struct ParamBox {
    centre: Vec<f64>,
    radius: Vec<f64>,
    distance: f64,
}

impl ParamBox {
    fn new(centre: Vec<f64>, radius: Vec<f64>) -> Self {
        // min over the box of ‖δ‖∞: each coordinate at its own nearest point to 0
        let distance = centre.iter().zip(&radius).map(|(c, r)| (c.abs() - r).max(0.0)).fold(0.0, f64::max);
        Self { centre, radius, distance }
    }

    /// Whether the box lies in the cube [−k, k]^q.
    fn inside(&self, k: f64) -> bool {
        self.centre.iter().zip(&self.radius).all(|(c, r)| c.abs() + r <= k)
    }

    /// The part of the box inside the cube [−k, k]^q (its distance is unchanged), or None when
    /// nothing of it is inside; the flag says whether anything was cut off.
    fn clipped(&self, k: f64) -> Option<(ParamBox, bool)> {
        let (mut centre, mut radius, mut cut) = (self.centre.clone(), self.radius.clone(), false);
        for (c, r) in centre.iter_mut().zip(radius.iter_mut()) {
            let (lo, hi) = ((*c - *r).max(-k), (*c + *r).min(k));
            if lo >= hi {
                return None;
            }
            if lo > *c - *r || hi < *c + *r {
                cut = true;
                (*c, *r) = (0.5 * (lo + hi), 0.5 * (hi - lo));
            }
        }
        Some((ParamBox::new(centre, radius), cut))
    }

    /// The 2^q corners.
    fn vertices(&self) -> impl Iterator<Item = Vec<f64>> + '_ {
        let q = self.centre.len();
        (0..1usize << q).map(move |k| {
            (0..q).map(|i| self.centre[i] + if k >> i & 1 == 1 { self.radius[i] } else { -self.radius[i] }).collect()
        })
    }

    fn halves(&self) -> [ParamBox; 2] {
        let (i, _) = self.radius.iter().enumerate().fold((0, 0.0), |m, (i, &r)| if r > m.1 { (i, r) } else { m });
        let mut radius = self.radius.clone();
        radius[i] *= 0.5;
        let mut lo = self.centre.clone();
        let mut hi = self.centre.clone();
        lo[i] -= radius[i];
        hi[i] += radius[i];
        [ParamBox::new(lo, radius.clone()), ParamBox::new(hi, radius)]
    }
}

// The heap keeps the nearest box on top.
impl PartialEq for ParamBox {
    fn eq(&self, other: &Self) -> bool {
        self.distance == other.distance
    }
}
impl Eq for ParamBox {}
impl PartialOrd for ParamBox {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for ParamBox {
    fn cmp(&self, other: &Self) -> Ordering {
        other.distance.total_cmp(&self.distance)
    }
}

/// The sizes of Δ's repeated real blocks (one parameter each).
fn real_sizes(blocks: &BlockStructure) -> Result<Vec<usize>, BranchBoundError> {
    blocks
        .blocks()
        .iter()
        .enumerate()
        .map(|(index, b)| match b {
            Block::RepeatedReal(n) => Ok(*n),
            _ => Err(BranchBoundError::NotReal { index }),
        })
        .collect()
}

/// Δ's diagonal for one value per block.
fn diagonal(sizes: &[usize], values: &[f64]) -> Vec<f64> {
    sizes.iter().zip(values).flat_map(|(&n, &v)| std::iter::repeat_n(v, n)).collect()
}

/// The stability system of the sub-box δ = c + r∘δ': with Δ = Δc + Δr Δ' and E = (I − D Δc)⁻¹,
/// A' = A + B Δc E C, B' = B (I − Δc D)⁻¹ Δr = B (I + Δc E D) Δr, C' = E C, D' = E D Δr
/// (the loop through Δc closed; Zhou, Doyle & Glover 1996, §10.2 on LFT algebra), so that
/// F_u(M', Δ') = F_u(M, Δ). Its Δ' has the structure of the original.
pub fn box_system(sys: &StateSpace, sizes: &[usize], centre: &[f64], radius: &[f64]) -> Result<StateSpace, String> {
    let nw = sys.d.nrows();
    let dc = diagonal(sizes, centre);
    let dr = diagonal(sizes, radius);
    let mut lhs = Mat::<f64>::identity(nw, nw);
    for i in 0..nw {
        for j in 0..nw {
            lhs[(i, j)] -= sys.d[(i, j)] * dc[j];
        }
    }
    let lu = lhs.partial_piv_lu();
    let ec = lu.solve(&sys.c);
    let ed = lu.solve(&sys.d);
    if !(ec.norm_l2().is_finite() && ed.norm_l2().is_finite()) {
        return Err("I − D Δc is singular: the loop is not well posed at the centre".into());
    }
    // B Δc, then A' = A + (B Δc) E C and B' = (B + (B Δc) E D) Δr
    let b_dc = Mat::from_fn(sys.b.nrows(), nw, |i, j| sys.b[(i, j)] * dc[j]);
    let a = &sys.a + &b_dc * &ec;
    let bb = &sys.b + &b_dc * &ed;
    let b = Mat::from_fn(bb.nrows(), nw, |i, j| bb[(i, j)] * dr[j]);
    let d = Mat::from_fn(nw, nw, |i, j| ed[(i, j)] * dr[j]);
    StateSpace::unnamed(a, b, ec, d).map_err(|e| e.to_string())
}

/// The eigenvalue of largest real part of A(δ) = A + B Δ (I − D Δ)⁻¹ C.
fn abscissa(sys: &StateSpace, sizes: &[usize], delta: &[f64]) -> Result<num_complex::Complex64, String> {
    let a = crate::crossing::closed_state_matrix(sys, sizes, delta)?;
    let ev = eigenvalues(&a).map_err(|_| "the Schur form did not converge".to_string())?;
    Ok(ev.into_iter().max_by(|x, y| x.re.total_cmp(&y.re)).unwrap_or_default())
}

/// The first crossing on the ray s·d, s ∈ (0, 1], given A(d) unstable: bisection to 1e-12;
/// the point and |Im| of its eigenvalue on the axis.
fn crossing_on_ray(sys: &StateSpace, sizes: &[usize], d: &[f64]) -> Result<(Vec<f64>, f64), String> {
    let (mut lo, mut hi) = (0.0, 1.0);
    // the scan first: the ray can leave and re-enter the stable region
    const SCAN: usize = 16;
    for i in 1..=SCAN {
        let s = i as f64 / SCAN as f64;
        let at: Vec<f64> = d.iter().map(|x| s * x).collect();
        if abscissa(sys, sizes, &at)?.re >= 0.0 {
            hi = s;
            break;
        }
        lo = s;
    }
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        let at: Vec<f64> = d.iter().map(|x| mid * x).collect();
        if abscissa(sys, sizes, &at)?.re >= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let at: Vec<f64> = d.iter().map(|x| hi * x).collect();
    let omega = abscissa(sys, sizes, &at)?.im.abs();
    Ok((at, omega))
}

/// A piece shorter than this (relative, and in rad/s) counts as no progress.
const MIN_PROGRESS: f64 = 1e-3;

/// Whether µ of the box's M(jω) stays below 1 at every ω ≥ 0: a chain of pieces from ω = 0,
/// each certified by the balanced bound where it holds, else by the scalar D-G bound (the real
/// parameters' G), else (`full_dg`, repeated blocks) by the quasi-Newton bound's full D and G;
/// false when none certifies the frontier or after `max_pieces` pieces.
fn certify_box(
    sys: &StateSpace,
    blocks: &BlockStructure,
    max_pieces: usize,
    full_dg: bool,
) -> Result<bool, IntervalError> {
    let ev = FrequencyEvaluator::new(sys).map_err(|e| IntervalError::Numerical(e.to_string()))?;
    let mut peaks: Vec<f64> = ev.poles().map_or_else(Vec::new, |p| p.iter().map(|z| z.im.abs()).collect());
    peaks.sort_by(f64::total_cmp);
    // The full scalings only where a block is repeated: on scalar blocks the scalar ones are
    // already the whole set.
    let full = full_dg && blocks.blocks().iter().any(|b| b.rows() > 1);
    let mut x = 0.0_f64;
    for _ in 0..max_pieces {
        // The balanced piece first (cheap), then the scalar D-G one, then the full D-G one,
        // each where the one before fails or barely moves (at the edge of where a bound stays
        // below 1 its pieces shrink to nothing); the longest piece found is taken.
        let short = |end: f64| end < x * (1.0 + MIN_PROGRESS) + MIN_PROGRESS;
        let mut best = balanced_piece(sys, &ev, blocks, x, 1.0, &peaks)?;
        for kind in [PieceScalings::Scalar, PieceScalings::QuasiNewton] {
            if best.is_some_and(|end| !short(end)) || (kind == PieceScalings::QuasiNewton && !full) {
                break;
            }
            if let Some(end) = dg_piece(sys, &ev, blocks, x, 1.0, &peaks, kind)? {
                best = Some(best.map_or(end, |b| b.max(end)));
            }
        }
        let Some(end) = best else { return Ok(false) };
        if end == f64::INFINITY {
            return Ok(true);
        }
        // the next scalings are taken just inside the piece, which holds on [x, end)
        let frontier = end * (1.0 - 1e-9);
        if frontier <= x {
            return Ok(false);
        }
        x = frontier;
    }
    Ok(false)
}

/// What the examination of one box found.
enum Outcome {
    /// Stable on the whole box.
    Certified,
    /// The centre is unstable: the first crossing on the ray from the origin to it.
    Unstable { hit: Vec<f64>, omega_rad_s: f64 },
    /// Neither: the box is split.
    Open,
}

fn examine(
    sys: &StateSpace,
    blocks: &BlockStructure,
    sizes: &[usize],
    b: &ParamBox,
    settings: &BranchBoundSettings,
) -> Result<Outcome, BranchBoundError> {
    let fail = |message: String| BranchBoundError::Box { centre: b.centre.clone(), radius: b.radius.clone(), message };
    // The centre, then the corners (2^q eigenvalue problems, far cheaper than a certificate
    // that must fail): an unstable one gives the crossing on its ray.
    for point in std::iter::once(b.centre.clone()).chain(b.vertices()) {
        if abscissa(sys, sizes, &point).map_err(fail)?.re >= 0.0 {
            let (hit, omega_rad_s) = crossing_on_ray(sys, sizes, &point).map_err(fail)?;
            return Ok(Outcome::Unstable { hit, omega_rad_s });
        }
    }
    let boxed = box_system(sys, sizes, &b.centre, &b.radius).map_err(fail)?;
    match certify_box(&boxed, blocks, settings.max_pieces, settings.full_dg) {
        Ok(true) => Ok(Outcome::Certified),
        Ok(false) | Err(IntervalError::GammaTooSmall { .. }) => Ok(Outcome::Open),
        Err(e) => Err(fail(e.to_string())),
    }
}

/// Bounds of k_max for the stability system `sys` (nominally stable) with Δ of repeated real
/// scalars, given a destabilising ‖δ‖∞ `k_upper` already known (from
/// [`crate::crossing::lower_bound_of_system`]). See the module comment.
pub fn branch_and_bound(
    sys: &StateSpace,
    blocks: &BlockStructure,
    k_upper: f64,
    settings: &BranchBoundSettings,
) -> Result<BranchBound, BranchBoundError> {
    settings.validate()?;
    if !(k_upper.is_finite() && k_upper > 0.0) {
        return Err(BranchBoundError::InvalidUpper(k_upper));
    }
    let sizes = real_sizes(blocks)?;
    let q = sizes.len();
    let nominal = abscissa(sys, &sizes, &vec![0.0; q]).map_err(|message| BranchBoundError::Box {
        centre: vec![0.0; q],
        radius: vec![0.0; q],
        message,
    })?;
    if nominal.re >= 0.0 {
        return Err(BranchBoundError::NominallyUnstable { re: nominal.re, im: nominal.im });
    }
    let mut upper = k_upper;
    let mut worst: Option<(Vec<f64>, f64)> = None;
    let mut heap = BinaryHeap::new();
    heap.push(ParamBox::new(vec![0.0; q], vec![upper; q]));
    let (mut examined, mut certified) = (0, 0);
    // The largest cube that every box cut so far still covers (boxes are cut to it).
    let mut covered = f64::INFINITY;
    // The nearest boxes are examined a batch at a time, one per core (they are independent;
    // the bounds hold whatever the order).
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(settings.max_boxes);
    let status = loop {
        let Some(b) = heap.peek() else { break BranchBoundStatus::Converged };
        if upper <= settings.target_ratio * b.distance.max(settings.known_stable) {
            break BranchBoundStatus::Converged;
        }
        if examined >= settings.max_boxes {
            break BranchBoundStatus::BudgetExhausted;
        }
        let mut batch = Vec::with_capacity(threads);
        while batch.len() < threads && examined < settings.max_boxes {
            match heap.peek() {
                Some(b) if upper > settings.target_ratio * b.distance.max(settings.known_stable) => {
                    // Only the cube of radius U / target matters for convergence: the part of
                    // a box beyond it is cut off (a box straddling it could never be certified
                    // when the instability at U lies just outside it).
                    let reach = upper / settings.target_ratio;
                    let Some((b, cut)) = heap.pop().expect("peeked").clipped(reach) else { continue };
                    if cut {
                        covered = covered.min(reach);
                    }
                    if b.inside(settings.known_stable) {
                        certified += 1;
                        continue;
                    }
                    batch.push(b);
                    examined += 1;
                }
                _ => break,
            }
        }
        let outcomes: Vec<Result<Outcome, BranchBoundError>> = std::thread::scope(|scope| {
            let handles: Vec<_> =
                batch.iter().map(|b| scope.spawn(|| examine(sys, blocks, &sizes, b, settings))).collect();
            handles.into_iter().map(|h| h.join().expect("a box examination panicked")).collect()
        });
        for (b, outcome) in batch.into_iter().zip(outcomes) {
            match outcome? {
                Outcome::Certified => {
                    certified += 1;
                    continue;
                }
                Outcome::Unstable { hit, omega_rad_s } => {
                    let k = hit.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                    if k < upper {
                        upper = k;
                        worst = Some((hit, omega_rad_s));
                    }
                }
                Outcome::Open => {}
            }
            for h in b.halves() {
                if h.distance < upper {
                    heap.push(h);
                }
            }
        }
    };
    // The lower bound: the nearest open box (U when none is left below it), or the known cube
    // where that box straddles it (its points nearer the origin than k0 are the cube's), and no
    // further than the cube the boxes were cut to.
    let lower = heap.peek().map_or(upper, |b| b.distance.max(settings.known_stable).min(upper)).min(covered);
    Ok(BranchBound {
        k_max_lower: lower,
        k_max_upper: upper,
        worst_omega_rad_s: worst.as_ref().map(|w| w.1),
        worst_delta: worst.map(|w| w.0),
        boxes_examined: examined,
        boxes_certified: certified,
        boxes_open: heap.len(),
        nearest_open: heap.peek().map(|b| (b.centre.clone(), b.radius.clone())),
        status,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crossing::{lower_bound_of_system, CrossingSettings};
    use crate::test_models::{brute_force_k_max, random_three_parameter_model, Rng};
    use crate::uncertain::ParametricModel;

    /// A + B Δ (I − D Δ)⁻¹ C written out, for the check of `box_system`.
    fn closed(sys: &StateSpace, diag: &[f64]) -> Mat<f64> {
        let nw = diag.len();
        let delta = Mat::from_fn(nw, nw, |i, j| if i == j { diag[i] } else { 0.0 });
        let lhs = Mat::<f64>::identity(nw, nw) - &sys.d * &delta;
        let x = lhs.partial_piv_lu().solve(&sys.c);
        &sys.a + &sys.b * &delta * &x
    }

    /// The LFT of a sub-box closed at δ' is the original closed at c + r∘δ' (random systems
    /// and boxes, to 1e-10 relative).
    #[test]
    fn box_system_reproduces_the_original_loop() {
        let mut rng = Rng(11);
        let sizes = [2, 1, 3];
        let (n, nw) = (5, 6);
        for _ in 0..10 {
            let a = Mat::from_fn(n, n, |_, _| rng.next());
            let b = Mat::from_fn(n, nw, |_, _| rng.next());
            let c = Mat::from_fn(nw, n, |_, _| rng.next());
            let d = Mat::from_fn(nw, nw, |_, _| 0.3 * rng.next());
            let sys = StateSpace::unnamed(a, b, c, d).unwrap();
            let centre: Vec<f64> = (0..3).map(|_| 0.5 * rng.next()).collect();
            let radius: Vec<f64> = (0..3).map(|_| 0.5 * rng.next().abs()).collect();
            let boxed = box_system(&sys, &sizes, &centre, &radius).unwrap();
            let dp: Vec<f64> = (0..3).map(|_| rng.next()).collect();
            let full: Vec<f64> = (0..3).map(|i| centre[i] + radius[i] * dp[i]).collect();
            let a_orig = closed(&sys, &diagonal(&sizes, &full));
            let a_box = closed(&boxed, &diagonal(&sizes, &dp));
            let err = (&a_orig - &a_box).norm_l2() / a_orig.norm_l2();
            assert!(err < 1e-10, "relative error {err:e}");
        }
    }

    /// The block sizes, stability system and structure of a model's exact LFT, when every one
    /// of its three parameters has a block (a parameter can drop out of a random model).
    fn three_block_system(model: &ParametricModel) -> Option<(Vec<usize>, StateSpace, BlockStructure)> {
        let lft = model.to_lft(0.0).unwrap();
        let sys = lft.stability_system().unwrap();
        let blocks = BlockStructure::from_mussv(&lft.mussv_blocks()).unwrap();
        let sizes: Vec<usize> = lft.blocks.iter().map(|b| b.1).collect();
        (sizes.len() == 3).then_some((sizes, sys, blocks))
    }

    /// The box certificate itself, against sampling: on random three-parameter models and
    /// random boxes of every size (half-widths 0.02 to 1, centres within [−1.5, 1.5]³), every box
    /// certified is stable at its 8 corners and 60 random points inside (the model's own A(δ),
    /// not its LFT), and boxes holding an unstable sample are never certified. Enough boxes of
    /// both kinds occur for the test to mean something.
    #[test]
    fn certified_boxes_are_stable_where_sampled() {
        let mut rng = Rng(23);
        let (mut certified, mut refused_unstable) = (0, 0);
        for _ in 0..4 {
            let model = random_three_parameter_model(&mut rng);
            let Some((sizes, sys, blocks)) = three_block_system(&model) else { continue };
            for _ in 0..25 {
                let half = 0.02 * 50f64.powf(0.5 * (rng.next() + 1.0));
                let centre: Vec<f64> = (0..3).map(|_| 1.5 * rng.next()).collect();
                let radius = vec![half; 3];
                let mut points: Vec<Vec<f64>> = (0..8)
                    .map(|k| (0..3).map(|i| centre[i] + if k >> i & 1 == 1 { half } else { -half }).collect())
                    .collect();
                points.extend((0..60).map(|_| (0..3).map(|i| centre[i] + half * rng.next()).collect()));
                let any_unstable =
                    points.iter().any(|d| eigenvalues(&model.eval(d)).unwrap().iter().any(|e| e.re >= 0.0));
                let centre_stable = abscissa(&sys, &sizes, &centre).unwrap().re < 0.0;
                let ok = centre_stable && {
                    let boxed = box_system(&sys, &sizes, &centre, &radius).unwrap();
                    certify_box(&boxed, &blocks, 200, true).unwrap_or(false)
                };
                assert!(!(ok && any_unstable), "box at {centre:?} ± {half} certified with an unstable sample");
                certified += usize::from(ok);
                refused_unstable += usize::from(any_unstable);
            }
        }
        println!("{certified} boxes certified, {refused_unstable} with unstable samples refused");
        assert!(certified >= 10 && refused_unstable >= 10, "{certified} certified, {refused_unstable} unstable");
    }

    /// The damped oscillator (ω = 2, ζ = 0.1, stiffness ×(1 + 0.3 δ₁), damping − 0.2 δ₂):
    /// k_max = 2ζω/c = 2 exactly. The balanced bound of the whole box proves only 0.4986
    /// (`robust_margin`'s test); the boxes bring the lower bound within 5 % of 2.
    #[test]
    fn oscillator_margin_is_bracketed_within_five_percent() {
        let model = crate::uncertain::damped_oscillator(2.0, 0.1, 0.3, 0.2);
        let lft = model.to_lft(0.0).unwrap();
        let sys = lft.stability_system().unwrap();
        let blocks = BlockStructure::from_mussv(&lft.mussv_blocks()).unwrap();
        // The box [−3, 3]² holds unstable points (δ₂ > 2) and must not be certified (it was, when
        // Osborne's D at ω = 0 reached a ratio of 1e16 and the Hamiltonian lost its crossings);
        // [−1.9, 1.9]² is stable and is certified.
        let boxed = |r: f64| box_system(&sys, &[1, 1], &[0.0, 0.0], &[r, r]).unwrap();
        assert!(!certify_box(&boxed(3.0), &blocks, 200, true).unwrap());
        assert!(certify_box(&boxed(1.9), &blocks, 200, true).unwrap());
        let bb = branch_and_bound(&sys, &blocks, 2.0, &BranchBoundSettings::default()).unwrap();
        println!("{bb:?}");
        assert_eq!(bb.status, BranchBoundStatus::Converged);
        assert!(bb.k_max_lower <= 2.0 && bb.k_max_lower >= 2.0 / 1.05, "{bb:?}");
        assert_eq!(bb.k_max_upper, 2.0);
        // a 0.5 % gap: with the boxes cut to the cube [−U/1.005, U/1.005]² the one cube is
        // certified at once (scalar blocks: the D-G scalings are the whole set)
        let fine = BranchBoundSettings { target_ratio: 1.005, ..BranchBoundSettings::default() };
        let bb = branch_and_bound(&sys, &blocks, 2.0, &fine).unwrap();
        println!("{bb:?}");
        assert_eq!(bb.status, BranchBoundStatus::Converged);
        assert!(bb.k_max_lower <= 2.0 && bb.k_max_lower >= 2.0 / 1.005, "{bb:?}");
        // a too-optimistic upper bound is corrected by the search itself, to the exact value
        let bb = branch_and_bound(&sys, &blocks, 3.0, &BranchBoundSettings::default()).unwrap();
        println!("{bb:?}");
        assert!((bb.k_max_upper - 2.0).abs() < 1e-9, "{bb:?}");
        assert!(bb.k_max_lower <= 2.0 && bb.k_max_lower >= 2.0 / 1.05, "{bb:?}");
    }

    /// Random stable 4-state systems with three parameters entering linearly, quadratically and
    /// bilinearly (the generator of `crossing`'s test): the lower bound is never above the
    /// smallest unstable point of a 41³ sweep of the whole box [−2, 2]³, interior included
    /// (every δ nearer the origin than the lower bound is certified stable), the upper bound
    /// never more than one grid step below it, and where the search converges the gap is
    /// within 5 %.
    #[test]
    fn random_models_are_bracketed_around_a_brute_force_sweep() {
        let mut rng = Rng(7);
        let (mut compared, mut converged, mut seeded_cases, mut gained) = (0, 0, 0, 0);
        for case in 0..4 {
            let model = random_three_parameter_model(&mut rng);
            let Some((_, sys, blocks)) = three_block_system(&model) else { continue };
            let crossing = CrossingSettings { k_box: 2.0, ..CrossingSettings::default() };
            let Some((known, _)) = lower_bound_of_system(&sys, &blocks, &crossing).unwrap() else { continue };
            let settings = BranchBoundSettings { max_boxes: 600, ..BranchBoundSettings::default() };
            let bb = branch_and_bound(&sys, &blocks, 1.0 / known.mu_lower, &settings).unwrap();
            let (brute, h) = brute_force_k_max(&model);
            println!(
                "case {case}: k_max in [{:.5}, {:.5}], brute force {brute}, {} boxes ({} certified), {:?}",
                bb.k_max_lower, bb.k_max_upper, bb.boxes_examined, bb.boxes_certified, bb.status
            );
            assert!(bb.k_max_lower <= brute + 1e-12, "case {case}: lower {} above the sweep's {brute}", bb.k_max_lower);
            assert!(bb.k_max_upper >= brute - h - 1e-12, "case {case}: upper {} vs {brute}", bb.k_max_upper);
            assert!(bb.k_max_lower <= bb.k_max_upper, "case {case}: {bb:?}");
            if bb.status == BranchBoundStatus::Converged {
                assert!(bb.k_max_upper <= 1.05 * bb.k_max_lower, "case {case}: {bb:?}");
                converged += 1;
            }
            // On the first two cases, the cube of 90 % of the lower bound known stable: the same
            // bounds or better in as many boxes or fewer. (Without the full D-G pieces and to
            // 0.5 %, so that the search needs many boxes: with them, since a finite interval's
            // D-G certificate no longer needs the level at ω = ∞, it takes one to three.)
            if seeded_cases < 2 {
                let weak = BranchBoundSettings { full_dg: false, target_ratio: 1.005, ..settings.clone() };
                let plain = branch_and_bound(&sys, &blocks, 1.0 / known.mu_lower, &weak).unwrap();
                assert!(plain.k_max_lower <= plain.k_max_upper.min(brute + 1e-12), "case {case}: {plain:?}");
                let cube = 0.9 * plain.k_max_lower;
                let with_cube = BranchBoundSettings { known_stable: cube, ..weak };
                let seeded = branch_and_bound(&sys, &blocks, 1.0 / known.mu_lower, &with_cube).unwrap();
                println!(
                    "  without full D-G: [{:.5}, {:.5}] in {} boxes; seeded with [−{cube:.4}, {cube:.4}]³: [{:.5}, {:.5}] in {}",
                    plain.k_max_lower,
                    plain.k_max_upper,
                    plain.boxes_examined,
                    seeded.k_max_lower,
                    seeded.k_max_upper,
                    seeded.boxes_examined
                );
                assert!(seeded.k_max_lower >= plain.k_max_lower * (1.0 - 1e-12), "case {case}: {seeded:?}");
                assert!(seeded.k_max_lower <= seeded.k_max_upper.min(brute + 1e-12), "case {case}: {seeded:?}");
                assert!(seeded.boxes_examined <= plain.boxes_examined, "case {case}: {seeded:?}");
                // a search stopped after one box still keeps the known cube: the open boxes that
                // straddle it hold no uncertified point nearer than its half-width (it reported
                // 0 until 2026-12-25, when the halves of the first box touched the origin)
                let one = BranchBoundSettings { max_boxes: 1, ..with_cube.clone() };
                let early = branch_and_bound(&sys, &blocks, 1.0 / known.mu_lower, &one).unwrap();
                assert!(
                    early.k_max_lower >= cube && early.k_max_lower <= early.k_max_upper.min(brute + 1e-12),
                    "case {case}: {early:?}"
                );
                if seeded.k_max_lower > plain.k_max_lower || seeded.boxes_examined < plain.boxes_examined {
                    gained += 1;
                }
                seeded_cases += 1;
            }
            compared += 1;
        }
        // (with the 600-box budget of the test all four converge, in 1, 1, 3 and 1 boxes; to
        // 0.5 %, in 5, 1, 9 and 1. Before 2026-12-24 cases 0, 1 and 3 converged to 5 %, in 163,
        // 1 and 1 boxes, and case 2 did not. Seeded, without the full D-G pieces: case 0 from
        // 0.38952 to 0.45444 in 600 boxes, case 1 the same bounds in 307 boxes instead of 315)
        assert!(compared == 4 && converged >= 3, "{compared} compared, {converged} converged");
        assert!(seeded_cases == 2 && gained >= 1, "{seeded_cases} seeded, {gained} gained");
    }

    #[test]
    fn bad_settings_and_inputs_are_refused() {
        let model = crate::uncertain::damped_oscillator(2.0, 0.1, 0.3, 0.2);
        let lft = model.to_lft(0.0).unwrap();
        let sys = lft.stability_system().unwrap();
        let blocks = BlockStructure::from_mussv(&lft.mussv_blocks()).unwrap();
        let bad = BranchBoundSettings { target_ratio: 1.0, ..Default::default() };
        let e = branch_and_bound(&sys, &blocks, 2.0, &bad).unwrap_err();
        assert!(e.to_string().contains("target_ratio"), "{e}");
        let bad = BranchBoundSettings { known_stable: -1.0, ..Default::default() };
        let e = branch_and_bound(&sys, &blocks, 2.0, &bad).unwrap_err();
        assert!(e.to_string().contains("known_stable"), "{e}");
        let e = branch_and_bound(&sys, &blocks, f64::NAN, &Default::default()).unwrap_err();
        assert!(matches!(e, BranchBoundError::InvalidUpper(_)), "{e}");
        let complex = BlockStructure::from_mussv(&[[1, 0], [1, 0]]).unwrap();
        let e = branch_and_bound(&sys, &complex, 2.0, &Default::default()).unwrap_err();
        assert!(matches!(e, BranchBoundError::NotReal { index: 0 }), "{e}");
    }
}
