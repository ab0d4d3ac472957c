//! Robust stability margin of an uncertain system: k_max = 1 / sup_ω µ_Δ(M(jω)), ω = 0 included.
//!
//! With the nominal system stable, the loop of M(s) and Δ stays stable for every Δ in the
//! structure with σ̄(Δ) < k exactly when µ_Δ(M(jω)) < 1/k at every frequency (the small-µ
//! theorem: Zhou, Doyle & Glover, *Robust and Optimal Control*, 1996, Thm 11.8; Skogestad &
//! Postlethwaite, 2nd ed., 2005, §8.5). For real parameters normalised to [−1, 1], k_max is the
//! factor by which the parameter box can grow about its centre before a pole reaches the
//! imaginary axis (k_max ≥ 1: the whole box is stable).
//!
//! Bounds:
//! - k_max ≤ 1 / µ_lower(ω*) at any ω*: the lower bound's Δ is a destabilising perturbation of
//!   that size, so the worst-case parameter values come with it (and a test re-evaluates the
//!   plant there and finds a pole on the imaginary axis);
//! - k_max ≥ 1 / sup over the grid of µ_upper, which holds between grid points only if the grid
//!   resolves every peak: the grid here is dense where peaks can be narrow (around every lightly
//!   damped pole's frequency, bending modes included) and is refined around the highest peaks
//!   until the upper bound stops growing. That lower margin is a grid result, and says so
//!   ([`RobustMargin::grid_only`]). A second one holds for every ω
//!   ([`RobustMargin::k_max_lower_certified`]): on each grid interval, the scalings of one of
//!   its ends shown by a Hamiltonian test to bound µ on the whole interval, the better of two
//!   certificates kept: the balanced (D only) bound ([`crate::interval`], the real parameters
//!   counted as complex) and the D-G bound with the D and G computed at the ends
//!   ([`crate::interval_dg`]; Osborne's D with G = 0 where none was). Where it reaches the grid
//!   margin it replaces it, and `grid_only` is false.
//!
//! Speed: the cheap balanced bound σ̄(D M D⁻¹) ≥ µ_upper is computed at every frequency; the SDP
//! upper bound only where the balanced bound exceeds the best certified value so far
//! (branch and bound over the frequencies, valid because the D-G bound never exceeds it). The
//! quasi-Newton bound being a local descent, its points above the best lower bound are then
//! re-started from their neighbours' scalings (continuation along the curve, docs/mu.md). A
//! descent stops at the first certified bound at or below the best lower bound found so far:
//! such a point cannot set the supremum, and stopping there changed no flexible peak
//! (docs/mu.md, "Descents that stop at the best lower bound"). The grid's D-G bounds (in
//! batches of one point per core) and the continuation's forward and backward sweeps (side by
//! side) use every core, with the same result on every run; the certificate's new frequencies
//! start, like the continuation, from their neighbours' scalings.

use faer::{c64, Mat};
use serde::Serialize;

use crate::freq::{log_grid, FrequencyEvaluator};
use crate::interval_dg::{certified_dg_upper, osborne_scalings, DgScalings, Refinement};
use crate::mu::descent::DescentSettings;
use crate::mu::quasi_newton::{upper_bound_quasi_newton, upper_bound_quasi_newton_from};
use crate::mu::{mu_bounds, BlockStructure, MuError, MuSettings};
use crate::StateSpace;

/// Largest Δ (rows) for which the D-G upper bound is the clarabel SDP; the quasi-Newton bound beyond.
pub const SDP_MAX_ROWS: usize = 8;

/// The quasi-Newton D-G bound beyond [`SDP_MAX_ROWS`], 60 L-BFGS steps a point: the continuation
/// along the curve re-starts every point that can set k_max from its neighbours' scalings, so a
/// point's own descent need not converge. Against 200 steps (docs/mu.md, "Sixty steps a grid
/// point"), on the flexible model and the three rigid ones, the eight lower bounds of k_max (grid
/// and certified) moved by −2.6 % to +3.2 % (five higher, three lower), the certified ones higher
/// on three models and 0.16 % lower on the fourth, in 18 % and 43 % less time.
const QUASI_NEWTON: DescentSettings = DescentSettings { max_iterations: 60, rel_tol: 1e-9, stop_below: 0.0 };

/// Forward-and-backward sweeps of warm re-starts along the curve's D-G points (at most).
const CONTINUATION_SWEEPS: usize = 4;

/// New frequencies (each one D-G bound) the interval certificate may add where its supremum
/// sits on an interval it bounds loosely.
const CERTIFICATE_REFINEMENTS: usize = 16;

/// Failures of the margin computation.
#[derive(Debug, thiserror::Error)]
pub enum MarginError {
    #[error("the nominal system is not stable (pole {re:+.6} {im:+.6}j): a stability margin needs a stable centre")]
    NominallyUnstable { re: f64, im: f64 },
    #[error("at ω = {omega_rad_s} rad/s: {source}")]
    Mu {
        omega_rad_s: f64,
        #[source]
        source: MuError,
    },
    #[error("{0}")]
    Numerical(String),
}

/// One frequency of the µ curve.
#[derive(Debug, Clone, Serialize)]
pub struct MuPoint {
    pub omega_rad_s: f64,
    pub lower: f64,
    /// Certified D-G upper bound where it was computed, else the balanced bound (≥ it). Where
    /// it is below the best lower bound of the curve it is the first such value the descent
    /// found, not the point's own minimum.
    pub upper: f64,
    /// Whether `upper` is the SDP bound.
    pub sdp: bool,
}

/// k_max bounds, the critical frequency and the worst-case perturbation.
#[derive(Debug, Clone, Serialize)]
pub struct RobustMargin {
    pub k_max_lower: f64,
    pub k_max_upper: f64,
    /// Where the lower bound of µ peaks (the destabilising perturbation's frequency).
    pub critical_frequency_rad_s: f64,
    /// Diagonal of the destabilising Δ (real parts; one entry per Δ row), scaled to its size
    /// 1/µ_lower: the normalised parameter values that put a pole at ±j·critical_frequency.
    pub worst_delta: Vec<f64>,
    pub curve: Vec<MuPoint>,
    /// The lower margin holds on the frequency grid only (see the module comment); false when
    /// the certified margin reaches it, which then becomes `k_max_lower`.
    pub grid_only: bool,
    /// A lower bound of k_max that holds between grid points too: 1 / the upper bound of µ
    /// certified on every interval of the grid by a Hamiltonian test, the better of the
    /// balanced (D only, [`crate::interval`]) and the D-G ([`crate::interval_dg`]) certificates;
    /// None when an interval could not be certified by either.
    pub k_max_lower_certified: Option<f64>,
    /// Where µ's lower bound (k_max_upper) comes from: "Δ-space iteration" (`mu::lower`) or
    /// "parameter-space crossing" (given, [`KnownLower`]).
    pub lower_bound_method: &'static str,
}

/// The frequency grid: 0, a log grid over the poles' range, and points around every lightly
/// damped pole (where peaks are narrow).
fn frequency_grid(sys: &StateSpace, points: usize) -> Result<Vec<f64>, MarginError> {
    let poles = sys.poles().map_err(|e| MarginError::Numerical(e.to_string()))?;
    let mags: Vec<f64> = poles.iter().map(|p| p.norm()).filter(|&m| m > 0.0).collect();
    let lo = mags.iter().cloned().fold(f64::INFINITY, f64::min).min(1.0) * 0.1;
    let hi = mags.iter().cloned().fold(0.0_f64, f64::max).max(1.0) * 10.0;
    let mut w = vec![0.0];
    w.extend(log_grid(lo, hi, points));
    for p in &poles {
        let wn = p.norm();
        if p.im.abs() > 0.0 && wn > 0.0 {
            let zeta = (-p.re / wn).clamp(0.0, 1.0);
            let width = (zeta * wn).max(1e-6 * wn);
            for f in [-2.0, -1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 1.0, 2.0] {
                let x = p.im.abs() + f * width;
                if x > 0.0 {
                    w.push(x);
                }
            }
            // The natural frequency too: where a damping perturbation puts the pole on the axis.
            w.push(wn);
        }
    }
    w.sort_by(f64::total_cmp);
    w.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs().max(1e-12));
    Ok(w)
}

/// A destabilising perturbation found by other means (for real parameters,
/// [`crate::crossing::smallest_destabilising`]), checked by the caller: µ(M(jω)) ≥ `mu_lower`
/// with Δ = `delta`, det(I − M(jω)Δ) = 0.
#[derive(Debug, Clone)]
pub struct KnownLower {
    pub mu_lower: f64,
    pub omega_rad_s: f64,
    pub delta: Mat<c64>,
}

/// k_max of the loop of `sys` (nominally stable) with Δ of structure `blocks`.
pub fn robust_stability_margin(
    sys: &StateSpace,
    blocks: &BlockStructure,
    settings: &MuSettings,
    grid_points: usize,
) -> Result<RobustMargin, MarginError> {
    margin(sys, blocks, settings, grid_points, None)
}

/// As [`robust_stability_margin`], with the lower bound of µ (the upper bound of k_max) given:
/// no lower-bound iteration runs at the grid's frequencies (the µ curve's `lower` is 0 there,
/// and `mu_lower` at the given frequency, added to the grid), and the D-G upper bounds are only
/// computed where the balanced bound exceeds `mu_lower`. For purely real structures the
/// Δ-space iterations are the cost of the whole margin, and a parameter-space crossing is both
/// cheaper and tighter (docs/mu.md).
pub fn robust_stability_margin_given_lower(
    sys: &StateSpace,
    blocks: &BlockStructure,
    settings: &MuSettings,
    grid_points: usize,
    known: KnownLower,
) -> Result<RobustMargin, MarginError> {
    margin(sys, blocks, settings, grid_points, Some(known))
}

fn margin(
    sys: &StateSpace,
    blocks: &BlockStructure,
    settings: &MuSettings,
    grid_points: usize,
    known: Option<KnownLower>,
) -> Result<RobustMargin, MarginError> {
    settings.validate().map_err(|source| MarginError::Mu { omega_rad_s: f64::NAN, source })?;
    let poles = sys.poles().map_err(|e| MarginError::Numerical(e.to_string()))?;
    if let Some(p) = poles.iter().find(|p| p.re >= 0.0) {
        return Err(MarginError::NominallyUnstable { re: p.re, im: p.im });
    }
    let mut grid = frequency_grid(sys, grid_points.max(2))?;
    if let Some(k) = &known {
        grid.push(k.omega_rad_s);
        grid.sort_by(f64::total_cmp);
        grid.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs().max(1e-12));
    }
    let settings = &MuSettings { lower_bound: settings.lower_bound && known.is_none(), ..settings.clone() };
    let response = FrequencyEvaluator::new(sys).map_err(|e| MarginError::Numerical(e.to_string()))?;
    // M(jω) = C (jωI − A)⁻¹ B + D
    let evaluate = |w: f64| response.eval_checked(w).map_err(|e| MarginError::Numerical(e.to_string()));
    // Lower bounds and balanced upper bounds everywhere.
    let cheap = MuSettings { balanced_only: true, ..settings.clone() };
    let mut curve = Vec::with_capacity(grid.len());
    let mut best_lower: Option<(f64, f64, Mat<c64>)> =
        known.as_ref().map(|k| (k.mu_lower, k.omega_rad_s, k.delta.clone()));
    let mu_at = |w: f64, s: &MuSettings| -> Result<crate::mu::MuBounds, MarginError> {
        let m = evaluate(w)?;
        mu_bounds(m.as_ref(), blocks, s).map_err(|source| MarginError::Mu { omega_rad_s: w, source })
    };
    for &w in &grid {
        let b = mu_at(w, &cheap)?;
        if best_lower.as_ref().is_none_or(|(l, _, _)| b.lower > *l) {
            best_lower = Some((b.lower, w, b.delta.clone()));
        }
        let lower = match &known {
            Some(k) if w == k.omega_rad_s => k.mu_lower,
            _ => b.lower,
        };
        curve.push(MuPoint { omega_rad_s: w, lower, upper: b.upper, sdp: false });
    }
    // D-G upper bounds, highest balanced bound first, while it can still beat the best: the SDP
    // (clarabel) for small Δ, the quasi-Newton bound of `mu::quasi_newton` beyond (the SDP's dense KKT
    // system costs seconds per solve from about 14 rows of Δ on, 19 min at 28 rows).
    // (The quasi-Newton bound needs square blocks: anything else goes to the SDP.)
    let use_sdp = blocks.delta_rows() <= SDP_MAX_ROWS || blocks.blocks().iter().any(|b| b.rows() != b.cols());
    // `floor`: the quasi-Newton descent may stop at the first certified bound at or below it (a
    // point bounded by the best lower bound cannot set k_max's lower bound; 0 runs it out).
    let dg_upper = |w: f64, floor: f64| -> Result<(f64, f64, Mat<c64>, DgScalings), MarginError> {
        let m = evaluate(w)?;
        let mu_err = |source| MarginError::Mu { omega_rad_s: w, source };
        if use_sdp {
            let b = mu_bounds(m.as_ref(), blocks, settings).map_err(mu_err)?;
            Ok((b.upper, b.lower, b.delta, DgScalings { d_w: b.d, d_z: b.d_z, g: b.g }))
        } else {
            let qn = DescentSettings { stop_below: floor, ..QUASI_NEWTON };
            let up = upper_bound_quasi_newton(m.as_ref(), blocks, &qn).map_err(mu_err)?;
            let low = mu_bounds(m.as_ref(), blocks, &MuSettings { balanced_only: true, ..settings.clone() })
                .map_err(mu_err)?;
            if up.value <= low.upper {
                Ok((up.value, low.lower, low.delta, DgScalings { d_w: up.d.clone(), d_z: up.d, g: up.g }))
            } else {
                Ok((low.upper, low.lower, low.delta, DgScalings { d_w: low.d, d_z: low.d_z, g: low.g }))
            }
        }
    };
    // The scalings of every frequency where a D-G bound was computed (for the interval
    // certificate below).
    let mut scalings: Vec<(f64, DgScalings)> = Vec::new();
    let mut order: Vec<usize> = (0..curve.len()).collect();
    order.sort_by(|&i, &j| curve[j].upper.total_cmp(&curve[i].upper));
    let mut best_upper = floor_of(&best_lower);
    // In batches of one point per core, highest balanced bound first: a batch may hold a point
    // the sequential order would have skipped (the batch's first bound raising the best above
    // it), which costs a core, never a bound.
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut next = 0;
    while next < order.len() && curve[order[next]].upper > best_upper {
        let batch: Vec<usize> =
            order[next..].iter().copied().take_while(|&i| curve[i].upper > best_upper).take(threads).collect();
        next += batch.len();
        let floor = floor_of(&best_lower);
        let bounds = parallel_map(&batch, |&i| dg_upper(curve[i].omega_rad_s, floor));
        for (&i, bound) in batch.iter().zip(bounds) {
            best_upper = best_upper.max(take_dg(&mut curve[i], bound?, &mut scalings, &mut best_lower));
        }
    }
    // Refine around the highest upper bound: bisect the neighbouring intervals until the peak
    // stops growing by more than 0.1 %.
    for _ in 0..6 {
        let (i, _) =
            curve
                .iter()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |m, (i, p)| if p.upper > m.1 { (i, p.upper) } else { m });
        let mut grew = false;
        let neighbours: Vec<f64> = [i.checked_sub(1), Some(i + 1)]
            .into_iter()
            .flatten()
            .filter(|&j| j < curve.len())
            .map(|j| 0.5 * (curve[i].omega_rad_s + curve[j].omega_rad_s))
            .collect();
        for w in neighbours {
            let (upper, lower, delta, sc) = dg_upper(w, floor_of(&best_lower))?;
            scalings.push((w, sc));
            if upper > best_upper * 1.001 {
                grew = true;
            }
            best_upper = best_upper.max(upper);
            if best_lower.as_ref().is_none_or(|(l, _, _)| lower > *l) {
                best_lower = Some((lower, w, delta));
            }
            curve.push(MuPoint { omega_rad_s: w, lower, upper, sdp: true });
            curve.sort_by(|a, b| a.omega_rad_s.total_cmp(&b.omega_rad_s));
        }
        if !grew {
            break;
        }
    }
    // The quasi-Newton bound at ω started from given scalings, with its certified value.
    let warm = |w: f64, from: &DgScalings, floor: f64| -> Result<(f64, DgScalings), MarginError> {
        let m = evaluate(w)?;
        let qn = DescentSettings { stop_below: floor, ..QUASI_NEWTON };
        let up = upper_bound_quasi_newton_from(m.as_ref(), blocks, &qn, &from.d_w, &from.g)
            .map_err(|source| MarginError::Mu { omega_rad_s: w, source })?;
        Ok((up.value, DgScalings { d_w: up.d.clone(), d_z: up.d, g: up.g }))
    };
    // Continuation along the curve: the quasi-Newton bound is a local descent from Osborne's D,
    // and the same descent started from a neighbouring frequency's final scalings often ends
    // lower (the launcher's flexible curve jumped by 50 % between neighbours). Sweep the D-G
    // points above the best lower bound (only they can set k_max's lower bound), forward then
    // backward, re-starting each from the previous one's scalings and keeping what is lower,
    // until the peak holds; then give a D-G bound to every grid point whose balanced bound is
    // above the new peak, and sweep again.
    if !use_sdp {
        let scaled_at = |scalings: &[(f64, DgScalings)], w: f64| scalings.iter().position(|(x, _)| *x == w);
        for _ in 0..CONTINUATION_SWEEPS {
            let floor = floor_of(&best_lower);
            let peak_before = best_upper;
            // One sweep in one direction: each point re-started from the previous one's
            // scalings (the improved ones where the previous point was improved in this
            // sweep). Returns the improvements: (point, bound, scalings).
            let sweep = |order: &Vec<usize>| -> Result<Vec<(usize, f64, DgScalings)>, MarginError> {
                let mut improved: Vec<(usize, f64, DgScalings)> = Vec::new();
                for pair in order.windows(2) {
                    let (from, to) = (pair[0], pair[1]);
                    if !(curve[from].sdp && curve[to].sdp) || curve[to].upper <= floor {
                        continue;
                    }
                    let start = match improved.last() {
                        Some((i, _, sc)) if *i == from => sc,
                        _ => match scaled_at(&scalings, curve[from].omega_rad_s) {
                            Some(k) => &scalings[k].1,
                            None => continue,
                        },
                    };
                    let (value, sc) = warm(curve[to].omega_rad_s, start, floor)?;
                    if value < curve[to].upper * (1.0 - 1e-3) {
                        improved.push((to, value, sc));
                    }
                }
                Ok(improved)
            };
            // The forward and the backward sweeps run side by side from the same curve, and
            // each point keeps the lower of what they found.
            let forward: Vec<usize> = (0..curve.len()).collect();
            let backward: Vec<usize> = forward.iter().rev().copied().collect();
            for found in parallel_map(&[forward, backward], sweep) {
                for (to, value, sc) in found? {
                    if value < curve[to].upper {
                        curve[to].upper = value;
                        let w = curve[to].omega_rad_s;
                        match scaled_at(&scalings, w) {
                            Some(at) => scalings[at].1 = sc,
                            None => scalings.push((w, sc)),
                        }
                    }
                }
            }
            best_upper = curve.iter().filter(|p| p.sdp).map(|p| p.upper).fold(floor, f64::max);
            // The grid's D-G bounds may now be needed further down the balanced ranking.
            while let Some(i) = (0..curve.len())
                .filter(|&i| !curve[i].sdp && curve[i].upper > best_upper)
                .max_by(|&a, &b| curve[a].upper.total_cmp(&curve[b].upper))
            {
                let bound = dg_upper(curve[i].omega_rad_s, floor_of(&best_lower))?;
                best_upper = best_upper.max(take_dg(&mut curve[i], bound, &mut scalings, &mut best_lower));
            }
            if best_upper >= peak_before * (1.0 - 1e-3) {
                break;
            }
        }
    }
    let omegas: Vec<f64> = curve.iter().map(|p| p.omega_rad_s).collect();
    let balanced_pieces = crate::interval::certified_balanced_pieces(sys, blocks, &omegas)
        .map_err(|e| MarginError::Numerical(format!("interval certificate: {e}")))?;
    let balanced = balanced_pieces.iter().try_fold(0.0_f64, |worst, p| p.map(|g| worst.max(g)));
    // The D-G certificate: each interval with the scalings of its ends (Osborne's D where no
    // D-G bound was computed), capped interval by interval by the balanced one (both are
    // valid, so each interval keeps the lower).
    let grid_scalings: Vec<(f64, Option<DgScalings>)> =
        omegas.iter().map(|&w| (w, scalings.iter().find(|(x, _)| *x == w).map(|(_, s)| s.clone()))).collect();
    let fallback = |w: f64| -> Result<DgScalings, crate::interval::IntervalError> {
        let m = response.eval_checked(w).map_err(|e| crate::interval::IntervalError::Numerical(e.to_string()))?;
        Ok(osborne_scalings(m.as_ref(), blocks))
    };
    // A refinement's descent stops at the grid's peak: its scalings need to hold µ under the
    // peak, not at the point's own minimum (at 95 s this certified 0.0277 where running the
    // descents out certified 0.0104; docs/mu.md).
    // Started, like the continuation, from the scalings of the nearest frequencies below and
    // above that have them (the first that reaches the peak is kept), Osborne's D last.
    let scalings_at = |w: f64| -> Result<DgScalings, crate::interval::IntervalError> {
        let failed = |e: MarginError| crate::interval::IntervalError::Numerical(e.to_string());
        let nearest = |below: bool| {
            scalings
                .iter()
                .filter(|(x, _)| if below { *x < w } else { *x > w })
                .min_by(|a, b| (a.0 - w).abs().total_cmp(&(b.0 - w).abs()))
        };
        let mut best: Option<(f64, DgScalings)> = None;
        if !use_sdp {
            for (_, from) in [nearest(true), nearest(false)].into_iter().flatten() {
                let (value, sc) = warm(w, from, best_upper).map_err(failed)?;
                if best.as_ref().is_none_or(|b| value < b.0) {
                    best = Some((value, sc));
                }
                if value <= best_upper {
                    break;
                }
            }
        }
        match best {
            Some((value, sc)) if value <= best_upper => Ok(sc),
            _ => {
                let (value, _, _, cold) = dg_upper(w, best_upper).map_err(failed)?;
                Ok(match best {
                    Some((warm_value, sc)) if warm_value < value => sc,
                    _ => cold,
                })
            }
        }
    };
    let refinement = Refinement { scalings_at: &scalings_at, budget: CERTIFICATE_REFINEMENTS, tolerance: 0.01 };
    let dg = certified_dg_upper(sys, &grid_scalings, &balanced_pieces, &fallback, &refinement)
        .map_err(|e| MarginError::Numerical(format!("D-G interval certificate: {e}")))?;
    let certified = match (balanced, dg) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    let (mu_low, w_crit, delta) = best_lower.unwrap_or((0.0, 0.0, Mat::zeros(0, 0)));
    let worst_delta = (0..delta.nrows().min(delta.ncols())).map(|i| delta[(i, i)].re).collect();
    let k_grid = if best_upper > 0.0 { 1.0 / best_upper } else { f64::INFINITY };
    let k_certified = certified.map(|u| if u > 0.0 { 1.0 / u } else { f64::INFINITY });
    // A certified margin at least the grid's makes the grid's redundant: it holds for every ω.
    let certified_dominates = k_certified.is_some_and(|k| k >= k_grid);
    Ok(RobustMargin {
        k_max_lower: if certified_dominates { k_certified.unwrap_or(k_grid) } else { k_grid },
        k_max_upper: if mu_low > 0.0 { 1.0 / mu_low } else { f64::INFINITY },
        critical_frequency_rad_s: w_crit,
        worst_delta,
        curve,
        grid_only: !certified_dominates,
        k_max_lower_certified: k_certified,
        lower_bound_method: if known.is_some() { "parameter-space crossing" } else { "Δ-space iteration" },
    })
}

/// `f` of every item, one scoped thread per item (the callers pass at most one item per core).
fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    if items.len() <= 1 {
        return items.iter().map(&f).collect();
    }
    std::thread::scope(|scope| {
        let handles: Vec<_> = items.iter().map(|item| scope.spawn(|| f(item))).collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    })
}

/// The best lower bound of µ found so far (0 before any): no upper bound over the grid can
/// be below it.
fn floor_of(best_lower: &Option<(f64, f64, Mat<c64>)>) -> f64 {
    best_lower.as_ref().map_or(0.0, |b| b.0)
}

/// A grid point's D-G bound `(upper, lower, Δ, scalings)` taken into the curve: the point's
/// upper bound replaced, its scalings kept, a better lower bound kept there and, if it is the
/// best, as the margin's. Returns the upper bound.
fn take_dg(
    point: &mut MuPoint,
    (upper, lower, delta, sc): (f64, f64, Mat<c64>, DgScalings),
    scalings: &mut Vec<(f64, DgScalings)>,
    best_lower: &mut Option<(f64, f64, Mat<c64>)>,
) -> f64 {
    scalings.push((point.omega_rad_s, sc));
    point.upper = upper;
    point.sdp = true;
    if lower > point.lower {
        point.lower = lower;
        if best_lower.as_ref().is_none_or(|(l, _, _)| lower > *l) {
            *best_lower = Some((lower, point.omega_rad_s, delta));
        }
    }
    upper
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The damped oscillator of the two tests below (ω = 2, ζ = 0.1, a = 0.3, c = 0.2), its
    /// stability system and block structure, and its exact margin 2ζω / c.
    fn oscillator() -> (crate::uncertain::ParametricModel, StateSpace, BlockStructure, f64) {
        let (w, z, a, c) = (2.0, 0.1, 0.3, 0.2);
        let model = crate::uncertain::damped_oscillator(w, z, a, c);
        let lft = model.to_lft(0.0).unwrap();
        let sys = lft.stability_system().unwrap();
        let blocks = BlockStructure::from_mussv(&lft.mussv_blocks()).unwrap();
        (model, sys, blocks, 2.0 * z * w / c)
    }

    /// The quasi-Newton path (Δ beyond `SDP_MAX_ROWS`), continuation along the curve included,
    /// against brute force: on random three-parameter models whose exact LFT has more than 8
    /// rows, the margin's lower bound is never above the smallest unstable point of a 41³ sweep
    /// of [−2, 2]³ (interior included) and its upper bound never more than a grid step below it;
    /// every point of the curve has its upper bound at or above its lower bound.
    #[test]
    fn quasi_newton_margins_bracket_a_brute_force_sweep() {
        use crate::crossing::{lower_bound_of_system, CrossingSettings};
        use crate::test_models::{brute_force_k_max, exact_lft_system, random_three_parameter_model, Rng};
        let mut rng = Rng(11);
        let mut compared = 0;
        for _ in 0..3 {
            let model = random_three_parameter_model(&mut rng);
            let (sys, blocks) = exact_lft_system(&model);
            assert!(blocks.delta_rows() > SDP_MAX_ROWS, "Δ of {} rows", blocks.delta_rows());
            let crossing = CrossingSettings { k_box: 2.0, ..CrossingSettings::default() };
            let Some((known, _)) = lower_bound_of_system(&sys, &blocks, &crossing).unwrap() else { continue };
            let r = robust_stability_margin_given_lower(&sys, &blocks, &MuSettings::default(), 20, known).unwrap();
            let (brute, h) = brute_force_k_max(&model);
            println!(
                "Δ of {} rows: k_max in [{:.4}, {:.4}], sweep {brute:.4}",
                blocks.delta_rows(),
                r.k_max_lower,
                r.k_max_upper
            );
            assert!(r.k_max_lower <= brute, "lower {} above the sweep's unstable point {brute}", r.k_max_lower);
            assert!(r.k_max_upper >= brute - h, "upper {} below the sweep {brute} − {h}", r.k_max_upper);
            if let Some(c) = r.k_max_lower_certified {
                assert!(c <= brute, "certified {c} above the sweep's unstable point {brute}");
            }
            for p in &r.curve {
                assert!(
                    p.upper >= p.lower * (1.0 - 1e-9),
                    "at ω = {}: upper {} below lower {}",
                    p.omega_rad_s,
                    p.upper,
                    p.lower
                );
            }
            compared += 1;
        }
        assert!(compared >= 2, "only {compared} models had a crossing in the box");
    }

    /// ẋ = A(δ) x for the damped oscillator ẍ + 2ζω ẋ + ω²(1 + a δ) x = 0 with a stiffness
    /// uncertainty that cannot destabilise it (k_max = ∞ for the stiffness alone) plus a damping
    /// uncertainty c ẋ δ₂: stable while 2ζω − c k > 0, so k_max = 2ζω / c exactly, at the
    /// frequency where the undamped oscillator sits, ω·√(1 + a δ₁) — with δ₁ free in [−k, k],
    /// the critical perturbation has δ₂ = k_max and any δ₁ with 1 + a δ₁ > 0.
    #[test]
    fn damping_margin_of_an_oscillator_is_exact() {
        let (model, sys, blocks, exact) = oscillator();
        let margin = robust_stability_margin(&sys, &blocks, &MuSettings::default(), 60).unwrap();
        println!(
            "k_max in [{}, {}], exact {exact}, at {} rad/s",
            margin.k_max_lower, margin.k_max_upper, margin.critical_frequency_rad_s
        );
        assert!(margin.k_max_lower <= exact * (1.0 + 1e-6), "lower {} above exact {exact}", margin.k_max_lower);
        assert!(margin.k_max_upper >= exact * (1.0 - 1e-6), "upper {} below exact {exact}", margin.k_max_upper);
        assert!((margin.k_max_upper - margin.k_max_lower) / exact < 0.05, "gap {margin:?}");
        // the interval-certified margin: valid everywhere, so not above the exact one; with the
        // D-G certificate (interval_dg) within 1 % of it (1.9925 measured), where the balanced
        // (D only) certificate alone, the real parameters treated as complex, gives 0.4986
        let cert = margin.k_max_lower_certified.expect("every interval certified");
        println!("certified k_max ≥ {cert}");
        assert!(cert <= exact * (1.0 + 1e-9) && cert >= 0.99 * exact, "certified {cert}");
        // The worst case puts a pole on the imaginary axis.
        let d = &margin.worst_delta;
        let delta = [d[0], d[d.len() - 1]];
        let a_worst = model.eval(&delta);
        let ev = a_worst.eigenvalues().unwrap();
        let closest = ev.iter().map(|e| e.re.abs()).fold(f64::INFINITY, f64::min);
        assert!(closest < 1e-6, "worst δ {delta:?}: eigenvalues {ev:?}");
    }

    /// The same margin with µ's lower bound from the parameter-space crossing of the LFT's own
    /// state-space: k_max_upper is then exact (2ζω/c to 1e-12), the D-G bound still brackets it
    /// from below, and the worst δ puts a pole on the axis.
    #[test]
    fn crossing_lower_bound_gives_the_exact_upper_margin() {
        let (model, sys, blocks, exact) = oscillator();
        let (known, search) =
            crate::crossing::lower_bound_of_system(&sys, &blocks, &crate::crossing::CrossingSettings::default())
                .unwrap()
                .expect("a certified crossing");
        let margin = robust_stability_margin_given_lower(&sys, &blocks, &MuSettings::default(), 60, known).unwrap();
        println!("{:?} in {} evaluations", (margin.k_max_lower, margin.k_max_upper), search.evaluations);
        assert_eq!(margin.lower_bound_method, "parameter-space crossing");
        assert!((margin.k_max_upper - exact).abs() <= 1e-12 * exact, "upper {}", margin.k_max_upper);
        assert!(
            margin.k_max_lower <= exact * (1.0 + 1e-6) && margin.k_max_lower >= 0.95 * exact,
            "lower {}",
            margin.k_max_lower
        );
        let d = &margin.worst_delta;
        let ev = model.eval(&[d[0], d[d.len() - 1]]).eigenvalues().unwrap();
        assert!(ev.iter().map(|e| e.re.abs()).fold(f64::INFINITY, f64::min) < 1e-9, "{ev:?}");
        // a complex block: no parameter-space bound, the caller must use the Δ-space iteration
        assert_eq!(blocks.delta_rows(), 2, "one row per parameter");
        let complex = BlockStructure::from_mussv(&[[1, 0], [1, 0]]).unwrap();
        assert!(crate::crossing::lower_bound_of_system(&sys, &complex, &Default::default()).unwrap().is_none());
    }
}
