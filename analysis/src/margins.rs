//! Classical stability margins of one SISO loop, "the launcher way".
//!
//! The loop L (1 input, 1 output) is a NEGATIVE-feedback loop broken at one actuator input with
//! every other loop closed. With a scalar gain k inserted the closed loop is
//! A_cl(k) = A − k B (1 + k D)⁻¹ C. An aerodynamically unstable launcher is only conditionally
//! stable: its loop has both a lower and an upper gain margin, so the gain margins are taken as
//! the interval of k around 1 for which A_cl(k) is Hurwitz, not as "−20log|L| at the −180°
//! crossing" of textbook stable loops.
//!
//! Frequency data only give candidates: a closed-loop pole crosses the imaginary axis at jω for the
//! gain k exactly when 1 + k L(jω) = 0, i.e. L(jω) real and k = −1/L(jω), at ω = 0 (DC) and at
//! ω → ∞ (k = −1/D, where the loop becomes ill-posed and poles go through infinity)
//! (Nyquist criterion, e.g. Franklin, Powell & Emami-Naeini, Feedback Control of Dynamic Systems,
//! 7th ed., §6.3). Between two consecutive candidates the number of unstable poles cannot change,
//! so one eigenvalue check per stretch decides; the eigenvalues are the truth.

use faer::Mat;
use num_complex::Complex64;
use serde::Serialize;

use crate::disk_margin::siso_disk_alpha;
use crate::freq::{wrap_deg, FreqError, FrequencyEvaluator};
use crate::state_space::StateSpace;

/// Gains are searched within [1/GAIN_LIMIT, GAIN_LIMIT] (±120 dB): beyond that a margin counts
/// as unbounded unless a frequency-domain candidate names it.
pub const GAIN_LIMIT: f64 = 1e6;

/// A closed-loop pole counts as stable when Re λ < −STABILITY_TOL·(1 + max|A_cl|): a pole on
/// the axis within rounding (an uncontrollable integrator, say) is not asymptotically stable.
pub const STABILITY_TOL: f64 = 1e-13;

/// Errors of the margin computations.
#[derive(Debug, thiserror::Error)]
pub enum MarginError {
    #[error("dimension: {0}")]
    Dimension(String),
    #[error("pole {pole} lies on the imaginary axis at the grid frequency ω = {omega_rad_s} rad/s")]
    PoleOnAxis { omega_rad_s: f64, pole: Complex64 },
    #[error("eigenvalue computation did not converge for {what}")]
    Eigen { what: String },
    #[error("{what} is not finite at ω = {omega_rad_s} rad/s (an ill-conditioned I + L(jω) or a failed SVD)")]
    NotFinite { what: String, omega_rad_s: f64 },
}

impl From<FreqError> for MarginError {
    fn from(e: FreqError) -> Self {
        match e {
            FreqError::PoleOnAxis { omega_rad_s, pole } => MarginError::PoleOnAxis { omega_rad_s, pole },
            FreqError::Analysis(crate::state_space::AnalysisError::Dimension(s)) => MarginError::Dimension(s),
            FreqError::Analysis(crate::state_space::AnalysisError::Eigen { model }) => {
                MarginError::Eigen { what: model }
            }
        }
    }
}

/// Which condition a crossing satisfies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CrossingKind {
    /// |L(jω)| = 1.
    Gain,
    /// ∠L(jω) = −180° mod 360°.
    Phase,
}

/// One refined crossing of the loop's frequency response.
#[derive(Debug, Clone, Serialize)]
pub struct Crossing {
    pub omega_rad_s: f64,
    pub kind: CrossingKind,
    /// Phase margin (deg, in (−180, 180]) for Gain crossings; gain margin −20log10|L| (dB) for Phase crossings.
    pub value: f64,
}

/// All classical margins of one loop.
#[derive(Debug, Clone, Serialize)]
pub struct LoopMargins {
    /// ≤ 0: the largest gain REDUCTION (dB, negative) that keeps the loop stable; None if any reduction to 0 keeps it stable.
    pub gm_lower_db: Option<f64>,
    /// ≥ 0: the largest gain INCREASE (dB); None if unbounded (within ±120 dB, see [`GAIN_LIMIT`]).
    pub gm_upper_db: Option<f64>,
    /// The phase margin of smallest magnitude over all gain crossovers (sign kept).
    pub pm_deg: Option<f64>,
    /// The smallest pure delay that destabilises: min over crossovers of (PM mod 360°)/ω.
    pub delay_margin_s: Option<f64>,
    /// Symmetric (σ = 0) disk margin α (Seiler, Packard & Gahinet 2020); 0 when nominally unstable.
    pub disk_alpha: f64,
    pub crossings: Vec<Crossing>,
    pub nominally_stable: bool,
}

/// Stabilisation margins of one flexible mode.
#[derive(Debug, Clone, Serialize)]
pub struct BendingMargin {
    pub mode_omega_rad_s: f64,
    /// max |L| (dB) over the ±20 % band around the mode.
    pub peak_db: f64,
    /// The peak is below 0 dB.
    pub gain_stabilised: bool,
    /// −peak when gain-stabilised.
    pub attenuation_db: Option<f64>,
    /// When not gain-stabilised: the phase margin of smallest magnitude at the crossovers inside the band.
    pub phase_margin_deg: Option<f64>,
}

impl BendingMargin {
    /// How the mode is stabilised: `"gain"` (the peak below 0 dB), `"phase"` (a crossover inside
    /// the band, its margin `phase_margin_deg`), or neither within the band: |L| above 0 dB across
    /// it, where no in-band margin exists and the loop's stability is the Nyquist criterion's
    /// (`LoopMargins::nominally_stable`).
    pub fn stabilisation(&self) -> &'static str {
        match (self.gain_stabilised, self.phase_margin_deg) {
            (true, _) => "gain",
            (false, Some(_)) => "phase",
            (false, None) => "above 0 dB across ±20 %",
        }
    }
}

pub(crate) fn check_siso(l: &StateSpace) -> Result<(), MarginError> {
    if l.d.nrows() != 1 || l.d.ncols() != 1 {
        return Err(MarginError::Dimension(format!(
            "the loop must be SISO, got {} outputs x {} inputs",
            l.d.nrows(),
            l.d.ncols()
        )));
    }
    Ok(())
}

/// The grid sorted and deduplicated; every frequency must be finite and ≥ 0.
pub(crate) fn sorted_grid(omega_rad_s: &[f64]) -> Result<Vec<f64>, MarginError> {
    if omega_rad_s.is_empty() || omega_rad_s.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
        return Err(MarginError::Dimension("the frequency grid must be non-empty, finite and >= 0".into()));
    }
    let mut g = omega_rad_s.to_vec();
    g.sort_by(f64::total_cmp);
    g.dedup();
    Ok(g)
}

/// Refuses a grid frequency that sits on an open-loop pole.
pub(crate) fn check_grid(ev: &FrequencyEvaluator, grid: &[f64]) -> Result<(), MarginError> {
    for &w in grid {
        if let Some(pole) = ev.pole_at(w) {
            return Err(MarginError::PoleOnAxis { omega_rad_s: w, pole });
        }
    }
    Ok(())
}

/// Poles of A_cl(k) = A − k B (1 + kD)⁻¹ C and max|A_cl| (for the tolerance); None when
/// 1 + kD = 0, an ill-posed loop.
pub(crate) fn closed_loop_poles_siso(l: &StateSpace, k: f64) -> Result<Option<(Vec<Complex64>, f64)>, MarginError> {
    let d = l.d[(0, 0)];
    let den = 1.0 + k * d;
    if den.abs() <= 1e-14 * (1.0 + (k * d).abs()) {
        return Ok(None);
    }
    let g = k / den;
    let n = l.a.nrows();
    let acl = Mat::from_fn(n, n, |i, j| l.a[(i, j)] - g * l.b[(i, 0)] * l.c[(0, j)]);
    Ok(Some(poles_and_scale(&acl)?))
}

pub(crate) fn poles_and_scale(acl: &Mat<f64>) -> Result<(Vec<Complex64>, f64), MarginError> {
    let n = acl.nrows();
    let scale = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|ij| acl[ij].abs()).fold(0.0, f64::max);
    if n == 0 {
        return Ok((vec![], 0.0));
    }
    let p = acl.eigenvalues().map_err(|_| MarginError::Eigen { what: "the closed-loop A matrix".into() })?;
    Ok((p, scale))
}

pub(crate) fn is_hurwitz(poles: &[Complex64], scale: f64) -> bool {
    poles.iter().all(|p| p.re < -STABILITY_TOL * (1.0 + scale))
}

fn stable_at(l: &StateSpace, k: f64) -> Result<bool, MarginError> {
    Ok(closed_loop_poles_siso(l, k)?.is_some_and(|(p, s)| is_hurwitz(&p, s)))
}

/// Illinois (modified regula falsi) root of f in the bracket [a, b] with f(a)·f(b) < 0 (Dowell &
/// Jarratt, "A modified regula falsi method for computing the root of an equation", BIT 11, 1971,
/// pp. 168–174): superlinear, and unlike the secant method it never leaves the bracket.
pub(crate) fn illinois(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, mut fa: f64, mut fb: f64) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    for _ in 0..200 {
        let mut c = (a * fb - b * fa) / (fb - fa);
        let (lo, hi) = (a.min(b), a.max(b));
        if !(c > lo && c < hi) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if fc == 0.0 || !fc.is_finite() {
            return c;
        }
        if (fc < 0.0) != (fb < 0.0) {
            a = b;
            fa = fb;
        } else {
            fa *= 0.5;
        }
        b = c;
        fb = fc;
        if (b - a).abs() <= 4.0 * f64::EPSILON * b.abs().max(a.abs()) {
            break;
        }
    }
    b
}

/// Golden-section search for the maximum of a unimodal f on [a, b] (Kiefer 1953; Press et al.,
/// Numerical Recipes, 3rd ed., §10.2); stops when the bracket is below `tol` (absolute).
pub(crate) fn golden_max(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> (f64, f64) {
    const R: f64 = 0.618_033_988_749_894_9;
    let mut x1 = b - R * (b - a);
    let mut x2 = a + R * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    while (b - a).abs() > tol {
        if f1 >= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - R * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + R * (b - a);
            f2 = f(x2);
        }
    }
    if f1 >= f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// Phase turn (deg) and magnitude step (dB) above which a sample interval is bisected.
const MAX_TURN_DEG: f64 = 10.0;
const MAX_STEP_DB: f64 = 2.0;

/// Samples (ω, L(jω)) over [lo, hi] for the crossing and peak searches: the given frequencies,
/// nine points across every lightly damped pole (ζ < 0.3; the response of a pole at −σ ± jω_p
/// changes over |ω − ω_p| ~ σ, which a log grid may step over), and bisection of every interval
/// over which L turns more than 10° or changes more than 2 dB, so a resonance loop cannot hide
/// a crossing between two samples.
pub(crate) fn sample_siso(
    f: &dyn Fn(f64) -> Complex64,
    base: &[f64],
    poles: &[Complex64],
    lo: f64,
    hi: f64,
) -> Vec<(f64, Complex64)> {
    let mut w: Vec<f64> = base.iter().copied().filter(|&x| x >= lo && x <= hi).collect();
    for p in poles {
        let (wp, sigma) = (p.im, p.re.abs());
        if wp <= 0.0 || sigma > 0.3 * p.norm() {
            continue;
        }
        let s = sigma.max(1e-9 * wp);
        for t in [-4.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0] {
            let x = wp + t * s;
            if x >= lo && x <= hi {
                w.push(x);
            }
        }
    }
    w.sort_by(f64::total_cmp);
    w.dedup();
    let finite = |z: &Complex64| z.re.is_finite() && z.im.is_finite();
    let pts: Vec<(f64, Complex64)> = w.iter().map(|&x| (x, f(x))).filter(|(_, z)| finite(z)).collect();
    let mut out = Vec::with_capacity(pts.len() * 2);
    let mut budget = 50 * pts.len() + 1000;
    for (i, &pt) in pts.iter().enumerate() {
        if i > 0 {
            subdivide(f, pts[i - 1], pt, 14, &mut budget, &mut out);
        }
        out.push(pt);
    }
    out
}

fn subdivide(
    f: &dyn Fn(f64) -> Complex64,
    a: (f64, Complex64),
    b: (f64, Complex64),
    depth: u32,
    budget: &mut usize,
    out: &mut Vec<(f64, Complex64)>,
) {
    if depth == 0 || *budget == 0 || b.0 - a.0 <= 1e-10 * b.0 {
        return;
    }
    let turn = (b.1 / a.1).arg().abs().to_degrees();
    let step = 20.0 * (b.1.norm() / a.1.norm()).log10().abs();
    // NaN (a zero sample) compares false: nothing to refine there.
    if !(turn > MAX_TURN_DEG || step > MAX_STEP_DB) {
        return;
    }
    let wm = if a.0 > 0.0 { (a.0 * b.0).sqrt() } else { 0.5 * (a.0 + b.0) };
    let lm = f(wm);
    if !(lm.re.is_finite() && lm.im.is_finite()) {
        return;
    }
    *budget -= 1;
    subdivide(f, a, (wm, lm), depth - 1, budget, out);
    out.push((wm, lm));
    subdivide(f, (wm, lm), b, depth - 1, budget, out);
}

/// Phase margin (deg, in (−180, 180]) of a point on the unit circle.
fn phase_margin_deg(l: Complex64) -> f64 {
    wrap_deg(l.arg().to_degrees() + 180.0)
}

/// Refined gain crossovers |L| = 1 between consecutive samples, root of ln|L(jω)| found with the
/// fast evaluation `f`, reported with the accurate one `fa`.
pub(crate) fn gain_crossings(
    f: &dyn Fn(f64) -> Complex64,
    fa: &dyn Fn(f64) -> Complex64,
    s: &[(f64, Complex64)],
) -> Vec<Crossing> {
    let g = |z: Complex64| z.norm().ln();
    let mut out = vec![];
    for pair in s.windows(2) {
        let ((wa, la), (wb, lb)) = (pair[0], pair[1]);
        let (ga, gb) = (g(la), g(lb));
        if (ga < 0.0) != (gb < 0.0) {
            let w = illinois(|x| g(f(x)), wa, wb, ga, gb);
            out.push(Crossing { omega_rad_s: w, kind: CrossingKind::Gain, value: phase_margin_deg(fa(w)) });
        }
    }
    out
}

/// Refined crossings of the negative real axis: roots of sin∠L = Im L/|L| with Re L < 0 there.
/// Returns the crossings and the candidate gains k = −1/L(jω) (as for gain crossings, `f` searches
/// and `fa` reports).
fn phase_crossings(
    f: &dyn Fn(f64) -> Complex64,
    fa: &dyn Fn(f64) -> Complex64,
    s: &[(f64, Complex64)],
) -> (Vec<Crossing>, Vec<f64>) {
    let h = |z: Complex64| z.im / z.norm();
    let (mut out, mut k) = (vec![], vec![]);
    for pair in s.windows(2) {
        let ((wa, la), (wb, lb)) = (pair[0], pair[1]);
        let (ha, hb) = (h(la), h(lb));
        if (ha < 0.0) != (hb < 0.0) {
            let w = illinois(|x| h(f(x)), wa, wb, ha, hb);
            let lw = fa(w);
            if lw.re < 0.0 {
                out.push(Crossing { omega_rad_s: w, kind: CrossingKind::Phase, value: -20.0 * lw.norm().log10() });
                k.push(-1.0 / lw.re);
            }
        }
    }
    (out, k)
}

/// Interval bisection on the eigenvalue truth between a stable and an unstable log-gain.
fn bisect_boundary(l: &StateSpace, sign: f64, mut xs: f64, mut xu: f64) -> Result<f64, MarginError> {
    while (xu - xs).abs() > 1e-11 {
        let xm = 0.5 * (xs + xu);
        if stable_at(l, (sign * xm).exp())? {
            xs = xm;
        } else {
            xu = xm;
        }
    }
    Ok(0.5 * (xs + xu))
}

/// The stability boundary above (sign = +1) or below (sign = −1) k = 1, given that k = 1 is
/// stable; works in x = sign·ln k > 0. Walking outwards, the stretch just beyond each candidate
/// is tested at its middle: stable means the candidate was a touch (stability kept across it);
/// unstable makes the candidate the boundary, once a test just before it confirms that nothing
/// the frequency data missed broke stability earlier (else bisection on the eigenvalues finds it).
/// Without any candidate, a test at the search limit decides between "unbounded" and a missed one.
fn gain_boundary(l: &StateSpace, candidates: &[f64], sign: f64) -> Result<Option<f64>, MarginError> {
    let mut xs: Vec<f64> = candidates
        .iter()
        .filter(|k| k.is_finite() && **k > 0.0)
        .map(|k| sign * k.ln())
        .filter(|&x| x > 1e-12 && x <= GAIN_LIMIT.ln())
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() <= 1e-12);
    let stable = |x: f64| stable_at(l, (sign * x).exp());
    let mut last_stable = 0.0;
    for (j, &c) in xs.iter().enumerate() {
        let beyond = if j + 1 < xs.len() { 0.5 * (c + xs[j + 1]) } else { c + 4f64.ln() };
        if stable(beyond)? {
            last_stable = beyond;
            continue;
        }
        let before = c - 1e-4f64.min(0.5 * (c - last_stable));
        return if stable(before)? { Ok(Some(c)) } else { Ok(Some(bisect_boundary(l, sign, last_stable, before)?)) };
    }
    let x_lim = GAIN_LIMIT.ln();
    if x_lim > last_stable && !stable(x_lim)? {
        return Ok(Some(bisect_boundary(l, sign, last_stable, x_lim)?));
    }
    Ok(None)
}

/// All classical margins and the σ = 0 disk margin of a SISO negative-feedback loop over a grid (rad/s).
pub fn loop_margins(l: &StateSpace, omega_rad_s: &[f64]) -> Result<LoopMargins, MarginError> {
    check_siso(l)?;
    let grid = sorted_grid(omega_rad_s)?;
    let ev = FrequencyEvaluator::new(l)?;
    check_grid(&ev, &grid)?;
    let f = |w: f64| ev.eval_entry(w, 0, 0);
    let fa = |w: f64| ev.eval_entry_accurate(w, 0, 0);
    let d = l.d[(0, 0)];

    let nominal = closed_loop_poles_siso(l, 1.0)?;
    let nominally_stable = nominal.as_ref().is_some_and(|(p, s)| is_hurwitz(p, *s));
    // Place samples at the open-loop poles (|L| peaks) and the closed-loop poles (|S| peaks).
    let mut poles: Vec<Complex64> = ev.poles().unwrap_or(&[]).to_vec();
    if let Some((p, _)) = &nominal {
        poles.extend_from_slice(p);
    }
    let samples = sample_siso(&f, &grid, &poles, grid[0], grid[grid.len() - 1]);

    let mut crossings = gain_crossings(&f, &fa, &samples);
    let (phase, mut candidates) = phase_crossings(&f, &fa, &samples);
    crossings.extend(phase);
    // DC: L(0) is real; a negative value is a −180° crossing at ω = 0 (the lower margin of an
    // unstable launcher). With a pole at s = 0, |L(0)| = ∞ and the candidate is k = 0.
    let dc = if ev.pole_at(0.0).is_none() { Some(fa(0.0)) } else { None };
    if let Some(l0) = dc.filter(|z| z.re.is_finite() && z.re < 0.0) {
        if !crossings.iter().any(|c| c.kind == CrossingKind::Phase && c.omega_rad_s <= 1e-12) {
            crossings.push(Crossing {
                omega_rad_s: 0.0,
                kind: CrossingKind::Phase,
                value: -20.0 * l0.re.abs().log10(),
            });
        }
        candidates.push(-1.0 / l0.re);
    }
    // ω → ∞: L → D.
    if d < 0.0 {
        candidates.push(-1.0 / d);
    }
    crossings.sort_by(|a, b| a.omega_rad_s.total_cmp(&b.omega_rad_s));
    crossings
        .dedup_by(|a, b| a.kind == b.kind && (a.omega_rad_s - b.omega_rad_s).abs() <= 1e-9 * b.omega_rad_s.max(1e-12));

    if !nominally_stable {
        return Ok(LoopMargins {
            gm_lower_db: None,
            gm_upper_db: None,
            pm_deg: None,
            delay_margin_s: None,
            disk_alpha: 0.0,
            crossings,
            nominally_stable,
        });
    }
    let k_hi = gain_boundary(l, &candidates, 1.0)?;
    let k_lo = gain_boundary(l, &candidates, -1.0)?;

    let gains = crossings.iter().filter(|c| c.kind == CrossingKind::Gain && c.omega_rad_s > 0.0);
    let pm_deg = gains.clone().map(|c| c.value).min_by(|a, b| a.abs().total_cmp(&b.abs()));
    // A delay τ turns L(jωc) clockwise by ωc·τ; it reaches −1 after PM (or PM + 360° for a
    // negative PM), and the first such contact is where stability is lost. With |D| > 1 the
    // delayed loop is of neutral type and any τ > 0 destabilises (1 + D e^{−sτ} = 0 has roots
    // with Re s = ln|D|/τ > 0).
    let mut delay_margin_s = gains
        .map(|c| c.value.to_radians().rem_euclid(2.0 * std::f64::consts::PI) / c.omega_rad_s)
        .min_by(f64::total_cmp);
    if d.abs() > 1.0 {
        delay_margin_s = Some(0.0);
    }
    let disk_alpha = siso_disk_alpha(&f, &samples, dc, d);
    Ok(LoopMargins {
        gm_lower_db: k_lo.map(|x| -20.0 * x / std::f64::consts::LN_10),
        gm_upper_db: k_hi.map(|x| 20.0 * x / std::f64::consts::LN_10),
        pm_deg,
        delay_margin_s,
        disk_alpha,
        crossings,
        nominally_stable,
    })
}

/// Gain or phase stabilisation of each flexible mode: the peak of |L| over ±20 % around the
/// mode frequency, and the phase margins of the crossovers inside that band when the peak is
/// not below 0 dB (the usual launcher rule: a mode is either attenuated, or phase-stabilised).
pub fn bending_margins(
    l: &StateSpace,
    omega_rad_s: &[f64],
    mode_frequencies_rad_s: &[f64],
) -> Result<Vec<BendingMargin>, MarginError> {
    check_siso(l)?;
    if mode_frequencies_rad_s.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
        return Err(MarginError::Dimension("mode frequencies must be finite and > 0".into()));
    }
    let grid = sorted_grid(omega_rad_s)?;
    let ev = FrequencyEvaluator::new(l)?;
    check_grid(&ev, &grid)?;
    let f = |w: f64| ev.eval_entry(w, 0, 0);
    let fa = |w: f64| ev.eval_entry_accurate(w, 0, 0);
    let poles = ev.poles().unwrap_or(&[]);
    let mut out = Vec::with_capacity(mode_frequencies_rad_s.len());
    for &wm in mode_frequencies_rad_s {
        let (lo, hi) = (0.8 * wm, 1.2 * wm);
        let mut base: Vec<f64> = grid.iter().copied().filter(|&x| x >= lo && x <= hi).collect();
        base.extend([lo, hi]);
        base.sort_by(f64::total_cmp);
        let s = sample_siso(&f, &base, poles, lo, hi);
        let db = |z: Complex64| 20.0 * z.norm().log10();
        let mut peak_db = f64::NEG_INFINITY;
        if let Some(i) = (0..s.len()).max_by(|&i, &j| s[i].1.norm().total_cmp(&s[j].1.norm())) {
            let (a, b) = (s[i.saturating_sub(1)].0, s[(i + 1).min(s.len() - 1)].0);
            let (x, _) = golden_max(|x| db(f(x)), a, b, 1e-9 * b);
            peak_db = db(fa(s[i].0)).max(db(fa(x)));
        }
        let gain_stabilised = peak_db < 0.0;
        let phase_margin_deg = if gain_stabilised {
            None
        } else {
            gain_crossings(&f, &fa, &s).iter().map(|c| c.value).min_by(|a, b| a.abs().total_cmp(&b.abs()))
        };
        out.push(BendingMargin {
            mode_omega_rad_s: wm,
            peak_db,
            gain_stabilised,
            attenuation_db: gain_stabilised.then_some(-peak_db),
            phase_margin_deg,
        });
    }
    Ok(out)
}

/// Transfer-function builders shared by the test modules.
#[cfg(test)]
pub(crate) mod test_util {
    use super::*;

    /// Product of two polynomials (coefficients in descending powers).
    pub fn conv(a: &[f64], b: &[f64]) -> Vec<f64> {
        let mut c = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                c[i + j] += x * y;
            }
        }
        c
    }

    /// Controllable canonical realisation of num(s)/den(s), descending powers, deg num ≤ deg den
    /// (Kailath, Linear Systems, 1980, ch. 2): A companion, B = eₙ, C = numerator − d·denominator.
    pub fn tf(num: &[f64], den: &[f64]) -> StateSpace {
        let lead = den[0];
        let den: Vec<f64> = den.iter().map(|x| x / lead).collect();
        let n = den.len() - 1;
        let mut num_full = vec![0.0; n + 1 - num.len().min(n + 1)];
        num_full.extend(num.iter().map(|x| x / lead));
        let d = num_full[0];
        // Residual numerator b(s) = num − d·den, degree < n; C holds b₀ … b_{n−1} (ascending).
        let b: Vec<f64> = (0..=n).map(|i| num_full[i] - d * den[i]).collect();
        let a = Mat::from_fn(n, n, |i, j| {
            if i + 1 < n {
                if j == i + 1 {
                    1.0
                } else {
                    0.0
                }
            } else {
                -den[n - j]
            }
        });
        let bm = Mat::from_fn(n, 1, |i, _| if i + 1 == n { 1.0 } else { 0.0 });
        let c = Mat::from_fn(1, n, |_, j| b[n - j]);
        let names = |k: usize, p: &str| (0..k).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
        StateSpace::new(a, bm, c, Mat::from_fn(1, 1, |_, _| d), names(n, "x"), names(1, "u"), names(1, "y")).unwrap()
    }

    /// L(jω) of num/den directly from the polynomials (Horner), independent of the realisation.
    pub fn tf_eval(num: &[f64], den: &[f64], w: f64) -> Complex64 {
        let s = Complex64::new(0.0, w);
        let horner = |p: &[f64]| p.iter().fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c);
        horner(num) / horner(den)
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::{conv, tf, tf_eval};
    use super::*;
    use crate::freq::log_grid;

    fn grid() -> Vec<f64> {
        log_grid(1e-2, 1e3, 2000)
    }

    fn db(x: f64) -> f64 {
        20.0 * x.log10()
    }

    /// Root of a continuous function in [a, b] by plain bisection (test-side reference).
    fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
        let fa = f(a);
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if (f(m) < 0.0) == (fa < 0.0) {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    }

    /// The textbook loop L = k/(s(s+1)(s+2)) (Ogata, Modern Control Engineering, frequency-response chapter):
    /// ∠L = −180° where atan ω + atan(ω/2) = 90°, i.e. ω² = 2, and there |L| = k/6, so the upper
    /// gain margin is 6/k (k = 1: 20log10 6 = 15.563 dB). The crossover solves
    /// ω²(ω² + 1)(ω² + 4) = k², a cubic in u = ω² solved here by bisection; PM = 90° − atan ωc − atan(ωc/2).
    #[test]
    fn third_order_type_one_loop() {
        for k in [1.0, 2.0, 0.5] {
            let l = tf(&[k], &[1.0, 3.0, 2.0, 0.0]);
            let m = loop_margins(&l, &grid()).unwrap();
            assert!(m.nominally_stable);
            assert!((m.gm_upper_db.unwrap() - db(6.0 / k)).abs() < 1e-6, "{m:?}");
            assert!(m.gm_lower_db.is_none(), "{m:?}");
            let u = bisect(|u| u * (u + 1.0) * (u + 4.0) - k * k, 0.0, 10.0);
            let wc = u.sqrt();
            let pm = 90.0 - wc.atan().to_degrees() - (wc / 2.0).atan().to_degrees();
            assert!((m.pm_deg.unwrap() - pm).abs() < 1e-6, "{m:?} vs {pm}");
            assert!((m.delay_margin_s.unwrap() - pm.to_radians() / wc).abs() < 1e-6);
            let phase: Vec<_> = m.crossings.iter().filter(|c| c.kind == CrossingKind::Phase).collect();
            assert_eq!(phase.len(), 1);
            assert!((phase[0].omega_rad_s - 2f64.sqrt()).abs() < 1e-9);
            let gain: Vec<_> = m.crossings.iter().filter(|c| c.kind == CrossingKind::Gain).collect();
            assert!(gain.len() == 1 && (gain[0].omega_rad_s - wc).abs() < 1e-9);
        }
        assert!((db(6.0) - 15.563).abs() < 1e-3);
    }

    /// L = k/(s + a), k > a: |L| = 1 at ωc = √(k² − a²), ∠L = −atan(ωc/a) never reaches −180°:
    /// no gain margin on either side, PM = 180° − atan(ωc/a).
    #[test]
    fn first_order_loop() {
        let (k, a) = (5.0, 1.0);
        let m = loop_margins(&tf(&[k], &[1.0, a]), &grid()).unwrap();
        let wc = (k * k - a * a).sqrt();
        let pm = 180.0 - (wc / a).atan().to_degrees();
        assert!(m.gm_upper_db.is_none() && m.gm_lower_db.is_none(), "{m:?}");
        assert!((m.pm_deg.unwrap() - pm).abs() < 1e-9);
        assert!((m.delay_margin_s.unwrap() - pm.to_radians() / wc).abs() < 1e-9);
    }

    /// L = ωn²/(s(s + 2ζωn)) (Ogata; Franklin, Powell & Emami-Naeini, the PM–damping relation):
    /// |L(jω)| = 1 gives (ω/ωn)⁴ + 4ζ²(ω/ωn)² − 1 = 0, so ωc = ωn√(√(1 + 4ζ⁴) − 2ζ²), and
    /// PM = atan(2ζ/√(√(1 + 4ζ⁴) − 2ζ²)); no gain margin.
    #[test]
    fn standard_second_order_loop() {
        for (z, wn) in [(0.3, 2.0), (0.7, 10.0), (0.05, 1.0)] {
            let m = loop_margins(&tf(&[wn * wn], &[1.0, 2.0 * z * wn, 0.0]), &grid()).unwrap();
            let r = ((1.0 + 4.0 * z.powi(4)).sqrt() - 2.0 * z * z).sqrt();
            let pm = (2.0 * z / r).atan().to_degrees();
            assert!((m.pm_deg.unwrap() - pm).abs() < 1e-8, "{m:?} vs {pm}");
            assert!((m.delay_margin_s.unwrap() - pm.to_radians() / (wn * r)).abs() < 1e-9);
            assert!(m.gm_upper_db.is_none() && m.gm_lower_db.is_none());
        }
    }

    /// L = k(s + 1)/(s(s − 1)), unstable open loop. With a gain g the closed-loop polynomial is
    /// s² + (gk − 1)s + gk; Routh–Hurwitz: stable iff gk > 1. For k = 2: g > 1/2, a lower
    /// margin of 20log10(1/2) = −6.0206 dB and none above. The crossing is at ω = 1, L(j) = −k.
    #[test]
    fn unstable_open_loop_has_lower_margin() {
        let k = 2.0;
        let m = loop_margins(&tf(&[k, k], &[1.0, -1.0, 0.0]), &grid()).unwrap();
        assert!(m.nominally_stable);
        assert!((m.gm_lower_db.unwrap() - db(1.0 / k)).abs() < 1e-6, "{m:?}");
        assert!(m.gm_upper_db.is_none(), "{m:?}");
        let c = m.crossings.iter().find(|c| c.kind == CrossingKind::Phase).unwrap();
        assert!((c.omega_rad_s - 1.0).abs() < 1e-9 && (c.value - db(1.0 / k)).abs() < 1e-9);
    }

    /// The bare launcher loop L = K(1 + Ts)/(s² − μ): with a gain g the closed-loop polynomial is
    /// s² + gKT s + (gK − μ), stable iff g > μ/K (Routh, second order): a lower margin of
    /// 20log10(μ/K), reached at DC where L(0) = −K/μ, and none above.
    #[test]
    fn bare_launcher_loop_has_a_lower_margin_only() {
        let (mu, t, kk) = (4.0, 0.5, 8.0);
        let m = loop_margins(&tf(&[kk * t, kk], &[1.0, 0.0, -mu]), &grid()).unwrap();
        assert!(m.nominally_stable);
        assert!((m.gm_lower_db.unwrap() - db(mu / kk)).abs() < 1e-6, "{m:?}");
        assert!(m.gm_upper_db.is_none(), "{m:?}");
    }

    /// Launcher-like loop: rigid body 1/(s² − μ) (aerodynamically unstable, pole at √μ), PD-like
    /// lead K(1 + Ts), actuator p²/(s + p)². Closed-loop polynomial with gain g, x = gK:
    /// s⁴ + a₃s³ + a₂s² + a₁s + a₀, a₃ = 2p, a₂ = p² − μ, a₁ = xp²T − 2pμ, a₀ = p²(x − μ).
    /// Routh–Hurwitz for a quartic: all aᵢ > 0 and a₃a₂a₁ − a₁² − a₃²a₀ > 0, a quadratic in x
    /// solved below; the stable x-interval gives k_lo = x₁/K, k_hi = x₂/K (both margins exist).
    #[test]
    fn launcher_loop_has_both_margins() {
        let (mu, p, t, kk) = (4.0, 20.0, 0.5, 8.0);
        let num = conv(&[kk * p * p * t, kk * p * p], &[1.0]);
        let den = conv(&[1.0, 0.0, -mu], &conv(&[1.0, p], &[1.0, p]));
        let l = tf(&num, &den);
        let m = loop_margins(&l, &grid()).unwrap();
        assert!(m.nominally_stable);
        let (a3, a2) = (2.0 * p, p * p - mu);
        let (al, be) = (p * p * t, -2.0 * p * mu); // a₁ = al·x + be
                                                   // Q(x) = a₃a₂(al x + be) − (al x + be)² − a₃²p²(x − μ) = qa x² + qb x + qc.
        let qa = -al * al;
        let qb = a3 * a2 * al - 2.0 * al * be - a3 * a3 * p * p;
        let qc = a3 * a2 * be - be * be + a3 * a3 * p * p * mu;
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        let (r1, r2) = ((-qb + disc) / (2.0 * qa), (-qb - disc) / (2.0 * qa));
        let x_lo = r1.min(r2).max(mu).max(-be / al);
        let x_hi = r1.max(r2);
        assert!((x_lo - 4.0).abs() < 1e-9 && (x_hi - 64.8).abs() < 1e-9, "{x_lo} {x_hi}");
        assert!((m.gm_lower_db.unwrap() - db(x_lo / kk)).abs() < 1e-6, "{m:?}");
        assert!((m.gm_upper_db.unwrap() - db(x_hi / kk)).abs() < 1e-6, "{m:?}");
        // The lower margin comes from DC: L(0) = −K/μ.
        let dc = m.crossings.iter().find(|c| c.omega_rad_s == 0.0).unwrap();
        assert_eq!(dc.kind, CrossingKind::Phase);
        assert!((dc.value - db(mu / kk)).abs() < 1e-9);
        // Frequency-domain cross-check of the PM with the polynomial form: the gain crossover
        // found here by bisection of |L(jω)| − 1 on [0.1, 100] rad/s (|L| = 2 at DC, → 0 above
        // the actuator), the PM = 180° + ∠L(jω_c) there.
        let wc = m.crossings.iter().find(|c| c.kind == CrossingKind::Gain).unwrap().omega_rad_s;
        assert!((tf_eval(&num, &den, wc).norm() - 1.0).abs() < 1e-10);
        let (mut lo, mut hi) = (0.1_f64, 100.0_f64);
        assert!(tf_eval(&num, &den, lo).norm() > 1.0 && tf_eval(&num, &den, hi).norm() < 1.0);
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if tf_eval(&num, &den, mid).norm() > 1.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        assert!((lo - wc).abs() <= 1e-9 * wc, "crossover {lo} against the margin's {wc}");
        let pm = 180.0 + tf_eval(&num, &den, lo).arg().to_degrees();
        let pm = (pm + 180.0).rem_euclid(360.0) - 180.0;
        assert!((m.pm_deg.unwrap() - pm).abs() < 1e-6, "PM {:?} against {pm}", m.pm_deg);
    }

    /// K(1 + Ts)/s²: A is a Jordan block, so the LU path evaluates L. |L| = 1 where
    /// ω⁴ = K²(1 + ω²T²), ω² = (K²T² + √(K⁴T⁴ + 4K²))/2; ∠L = −180° + atan(ωT) gives PM = atan(ωcT);
    /// s² + gKTs + gK is stable for every g > 0: no gain margins.
    #[test]
    fn double_integrator_loop_uses_lu_path() {
        let (k, t) = (4.0, 0.8);
        let l = tf(&[k * t, k], &[1.0, 0.0, 0.0]);
        assert!(!FrequencyEvaluator::new(&l).unwrap().is_modal());
        let m = loop_margins(&l, &grid()).unwrap();
        let w2 = 0.5 * (k * k * t * t + (k.powi(4) * t.powi(4) + 4.0 * k * k).sqrt());
        let pm = (w2.sqrt() * t).atan().to_degrees();
        assert!((m.pm_deg.unwrap() - pm).abs() < 1e-7, "{m:?} vs {pm}");
        assert!(m.gm_lower_db.is_none() && m.gm_upper_db.is_none(), "{m:?}");
    }

    /// k = 10 > 6 in k/(s(s+1)(s+2)): the closed loop is unstable, the margins are None.
    #[test]
    fn unstable_closed_loop_is_reported() {
        let m = loop_margins(&tf(&[10.0], &[1.0, 3.0, 2.0, 0.0]), &grid()).unwrap();
        assert!(!m.nominally_stable);
        assert!(m.gm_upper_db.is_none() && m.pm_deg.is_none() && m.disk_alpha == 0.0);
        assert!(m.crossings.iter().any(|c| c.kind == CrossingKind::Phase && c.value < 0.0));
    }

    /// Negative D: L = 0.5 − 1/(s + 1)... written as (0.5s − 0.5)/(s + 1): L(∞) = 0.5 > 0 and
    /// L(0) = −0.5. Closed loop with gain g: (1 + 0.5g)s + (1 − 0.5g) → stable iff −2 < g < 2
    /// (Routh, first order), an upper margin of 20log10 2 from the DC candidate. With
    /// D = −0.5 instead, L = (−0.5s + 0.5)/(s + 1): (1 − 0.5g)s + (1 + 0.5g), stable iff g < 2
    /// again, now the candidate at ω → ∞ (k = −1/D) where the loop becomes ill-posed.
    #[test]
    fn feedthrough_candidates() {
        let m = loop_margins(&tf(&[0.5, -0.5], &[1.0, 1.0]), &grid()).unwrap();
        assert!((m.gm_upper_db.unwrap() - db(2.0)).abs() < 1e-6, "{m:?}");
        assert!(m.gm_lower_db.is_none());
        let m = loop_margins(&tf(&[-0.5, 0.5], &[1.0, 1.0]), &grid()).unwrap();
        assert!((m.gm_upper_db.unwrap() - db(2.0)).abs() < 1e-6, "{m:?}");
        assert!(m.gm_lower_db.is_none());
    }

    /// The eigenvalue walk does not depend on the candidates being complete: for
    /// k/(s(s+1)(s+2)) (stable for 0 < k < 6 by Routh: s³ + 3s² + 2s + k needs 3·2 > k) a missing
    /// candidate is found by bisection from the search limit, and a wrong one (10) is caught by the
    /// test just before it.
    #[test]
    fn gain_walk_recovers_from_missing_or_wrong_candidates() {
        let l = tf(&[1.0], &[1.0, 3.0, 2.0, 0.0]);
        for cands in [vec![], vec![10.0], vec![6.0]] {
            let x = gain_boundary(&l, &cands, 1.0).unwrap().unwrap();
            assert!((x.exp() - 6.0).abs() < 1e-9, "{cands:?}: {}", x.exp());
        }
        assert!(gain_boundary(&l, &[], -1.0).unwrap().is_none());
    }

    #[test]
    fn errors_name_the_problem() {
        // Not SISO.
        let mut l = tf(&[1.0], &[1.0, 1.0]);
        l.d = Mat::zeros(2, 1);
        l.c = Mat::zeros(2, 1);
        assert!(matches!(loop_margins(&l, &grid()), Err(MarginError::Dimension(_))));
        // An undamped mode at 3 rad/s with 3 on the grid.
        let l = tf(&[1.0], &conv(&[1.0, 0.0, 9.0], &[1.0, 1.0]));
        let e = loop_margins(&l, &[1.0, 3.0, 10.0]).unwrap_err();
        assert!(matches!(e, MarginError::PoleOnAxis { omega_rad_s, .. } if omega_rad_s == 3.0), "{e}");
        assert!(e.to_string().contains("ω = 3 rad/s"), "{e}");
    }

    /// Rigid unstable body with a PD law, a 2nd-order actuator and one bending mode of frequency
    /// ωb, damping ζb and modal gain g (the mode seen by the sensor adds g·ωb²/(s² + 2ζbωbs + ωb²)
    /// to the rigid 1/(s² − μ)): the peak over ±20 % is compared with a dense test-side scan of the
    /// same polynomials, and the crossovers with a test-side bisection.
    fn flexible_loop(g: f64) -> (Vec<f64>, Vec<f64>) {
        let (mu, kp, kd, wa, wb, zb) = (4.0, 13.0, 4.2, 40.0, 20.0, 0.005);
        let rigid = [1.0, 0.0, -mu];
        let mode = [1.0, 2.0 * zb * wb, wb * wb];
        // Plant = 1/(s² − μ) + g ωb²/(mode) = (mode + g ωb² (s² − μ)) / ((s² − μ) mode).
        let pn: Vec<f64> = mode.iter().zip(rigid.iter()).map(|(m, r)| m + g * wb * wb * r).collect();
        let pd = conv(&rigid, &mode);
        let act_d = [1.0, 2.0 * 0.7 * wa, wa * wa];
        let num = conv(&conv(&pn, &[kd, kp]), &[wa * wa]);
        let den = conv(&pd, &act_d);
        (num, den)
    }

    #[test]
    fn bending_mode_gain_and_phase_stabilisation() {
        for (g, expect_gain_stab) in [(2e-5, true), (0.002, false), (0.01, false)] {
            let (num, den) = flexible_loop(g);
            let l = tf(&num, &den);
            let m = loop_margins(&l, &grid()).unwrap();
            assert!(m.nominally_stable, "{m:?}");
            let b = &bending_margins(&l, &grid(), &[20.0]).unwrap()[0];
            // Dense scan of the band, 400 000 points, refined by golden section on the best.
            let n = 400_000;
            let mag = |w: f64| 20.0 * tf_eval(&num, &den, w).norm().log10();
            let (mut best_w, mut best) = (0.0, f64::NEG_INFINITY);
            for i in 0..=n {
                let w = 16.0 + 8.0 * i as f64 / n as f64;
                if mag(w) > best {
                    best = mag(w);
                    best_w = w;
                }
            }
            let (_, peak) = golden_max(mag, best_w - 2e-5, best_w + 2e-5, 1e-12);
            assert!((b.peak_db - peak).abs() < 1e-6, "{b:?} vs {peak}");
            assert_eq!(b.gain_stabilised, expect_gain_stab, "{b:?}");
            if expect_gain_stab {
                assert_eq!(b.attenuation_db, Some(-b.peak_db));
                assert!(b.phase_margin_deg.is_none());
            } else {
                // Crossovers inside the band by bisection of |L| − 1 on the dense scan.
                let mut pms = vec![];
                let step = 8.0 / n as f64;
                for i in 0..n {
                    let (wa, wb) = (16.0 + i as f64 * step, 16.0 + (i + 1) as f64 * step);
                    if (mag(wa) < 0.0) != (mag(wb) < 0.0) {
                        let wc = bisect(mag, wa, wb);
                        pms.push(wrap_deg(tf_eval(&num, &den, wc).arg().to_degrees() + 180.0));
                    }
                }
                // g = 0.01 keeps |L| > 1 over the whole band: no crossover there, no PM.
                match pms.iter().copied().min_by(|a, b| a.abs().total_cmp(&b.abs())) {
                    Some(pm) => assert!((b.phase_margin_deg.unwrap() - pm).abs() < 1e-6, "{b:?} vs {pms:?}"),
                    None => assert!(
                        b.phase_margin_deg.is_none()
                            && mag(16.0) > 0.0
                            && b.stabilisation() == "above 0 dB across ±20 %",
                        "{b:?}"
                    ),
                }
            }
        }
    }
}
