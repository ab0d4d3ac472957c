//! The smallest real parameter perturbation that puts a pole on the imaginary axis: a lower
//! bound of real µ (an upper bound of the robust stability margin k_max) found in parameter
//! space rather than in Δ space.
//!
//! For a state matrix A(δ) depending on q real parameters normalised to [−1, 1], k_max is the
//! smallest ‖δ‖∞ at which A(δ) has an eigenvalue with Re ≥ 0 (A(0) stable). With the LFT
//! A(δ) = F_u(M, Δ(δ)), Δ(δ) = diag(δ_i I), such a δ with its crossing eigenvalue jω makes
//! I − M(jω)Δ singular, so 1/‖δ‖∞ is a lower bound of µ_Δ(M(jω)) with its perturbation — the
//! "pole-assignment" view of the real-µ lower bound (Magni, *Robust Modal Control with a
//! Toolbox for Use with MATLAB*, 2002, ch. 11; Zhou, Doyle & Glover 1996, Thm 11.8 for the
//! equivalence). With a handful of parameters this is far cheaper than the power and
//! singularity-surface iterations of `mu::lower`, which work on Δ's dozens of rows.
//!
//! The search: along a ray δ = s·d (‖d‖∞ = 1) the first crossing s*(d) is located by a scan of
//! the spectral abscissa α(s·d) = max Re λ(A(s·d)) and a bisection to round-off, so every
//! reported point lies exactly on the stability boundary (α = 0) and is a valid bound whatever
//! the search misses. The rays start on a grid over every face of the unit box; the best one
//! is then refined by a compass search over the direction (Kolda, Lewis & Torczon, SIAM
//! Review 45, 2003), since the nearest boundary point in the ∞-norm need not lie on a vertex
//! ray. A narrow unstable interval between two scan points can be missed (the bound is then
//! less tight, never wrong); the test suite compares the result with a brute-force sweep of the
//! whole box, interior included.

use faer::prelude::Solve;
use faer::Mat;
use num_complex::Complex64;

use crate::schur::eigenvalues;

/// Why the search could not run.
#[derive(Debug, thiserror::Error)]
pub enum CrossingError {
    #[error(
        "the nominal state matrix A(0) is not stable (eigenvalue {re:+.6e} {im:+.6e}j): a margin needs a stable centre"
    )]
    NominallyUnstable { re: f64, im: f64 },
    #[error("at δ = {delta:?}: {message}")]
    Evaluation { delta: Vec<f64>, message: String },
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting { name: &'static str, reason: String },
    #[error(
        "the system has {outputs} outputs and {inputs} inputs, Δ's structure needs {delta_cols} and {delta_rows} (Σ columns and Σ rows of its blocks)"
    )]
    DimensionMismatch { outputs: usize, inputs: usize, delta_rows: usize, delta_cols: usize },
}

/// Settings of [`smallest_destabilising`]; checked up front.
#[derive(Debug, Clone)]
pub struct CrossingSettings {
    /// Largest ‖δ‖∞ searched: no crossing below it gives `None`.
    pub k_box: f64,
    /// Points of the scan along each ray.
    pub scan_steps: usize,
    /// The compass search stops when its step falls below this (on the direction's coordinates).
    pub direction_tol: f64,
    /// Most direction evaluations of the compass search.
    pub max_refinements: usize,
}

impl Default for CrossingSettings {
    fn default() -> Self {
        Self { k_box: 4.0, scan_steps: 40, direction_tol: 1e-4, max_refinements: 400 }
    }
}

impl CrossingSettings {
    pub fn validate(&self) -> Result<(), CrossingError> {
        let bad = |name, reason: &str| Err(CrossingError::InvalidSetting { name, reason: reason.into() });
        if !(self.k_box.is_finite() && self.k_box > 0.0) {
            return bad("k_box", "must be finite and positive");
        }
        if self.scan_steps < 2 {
            return bad("scan_steps", "must be at least 2");
        }
        if !(self.direction_tol > 0.0 && self.direction_tol < 1.0) {
            return bad("direction_tol", "must be in (0, 1)");
        }
        Ok(())
    }
}

/// A point of the stability boundary: A(delta) has the eigenvalue ≈ j·omega.
#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    /// ‖delta‖∞: an upper bound of k_max, 1/k a lower bound of real µ at `omega_rad_s`.
    pub k: f64,
    pub delta: Vec<f64>,
    /// The crossing eigenvalue (real part at round-off level).
    pub eigenvalue: Complex64,
    /// |Im| of the crossing eigenvalue, rad/s.
    pub omega_rad_s: f64,
}

/// What [`smallest_destabilising`] found, and what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossingSearch {
    /// None when no ray crosses the axis below `k_box`.
    pub crossing: Option<Crossing>,
    /// State-matrix evaluations (one eigenvalue computation each) spent.
    pub evaluations: usize,
}

struct Search<'a, F> {
    a_of: &'a F,
    evaluations: usize,
    /// α(0) < 0, the left end of every bracket.
    centre_abscissa: f64,
}

impl<F, E> Search<'_, F>
where
    F: Fn(&[f64]) -> Result<Mat<f64>, E>,
    E: std::fmt::Display,
{
    /// The eigenvalue of largest real part of A(δ).
    fn abscissa(&mut self, delta: &[f64]) -> Result<Complex64, CrossingError> {
        self.evaluations += 1;
        let err = |message: String| CrossingError::Evaluation { delta: delta.to_vec(), message };
        let a = (self.a_of)(delta).map_err(|e| err(e.to_string()))?;
        if !a.norm_l2().is_finite() {
            return Err(err("A(δ) is not finite".into()));
        }
        let ev = eigenvalues(&a).map_err(|_| err("the Schur form did not converge".into()))?;
        Ok(ev.into_iter().max_by(|x, y| x.re.total_cmp(&y.re)).unwrap_or_default())
    }

    /// First crossing along the ray s·d for s ≤ s_max, scanned with steps of `ds` and then
    /// located to round-off.
    fn first_crossing(&mut self, d: &[f64], s_max: f64, ds: f64) -> Result<Option<(f64, Complex64)>, CrossingError> {
        let at = |s: f64| d.iter().map(|x| s * x).collect::<Vec<f64>>();
        let steps = ((s_max / ds).ceil() as usize).max(1);
        let (mut lo, mut f_lo) = (0.0, self.centre_abscissa);
        let mut hit = None;
        for i in 1..=steps {
            let s = s_max * i as f64 / steps as f64;
            let lam = self.abscissa(&at(s))?;
            if lam.re >= 0.0 {
                hit = Some((s, lam));
                break;
            }
            (lo, f_lo) = (s, lam.re);
        }
        let Some((mut hi, mut lam_hi)) = hit else { return Ok(None) };
        // α(lo) < 0 ≤ α(hi): the Illinois variant of regula falsi (Dowell & Jarratt, BIT 11,
        // 1971), with a bisection whenever it fails to halve the bracket, to the last digit of s.
        let mut f_hi = lam_hi.re;
        let mut side = 0i8;
        let mut width = hi - lo;
        while hi - lo > 4.0 * f64::EPSILON * hi {
            let secant = hi - f_hi * (hi - lo) / (f_hi - f_lo);
            let mid = if secant > lo && secant < hi && (hi - lo) < 0.5 * width { secant } else { 0.5 * (lo + hi) };
            width = hi - lo;
            if mid <= lo || mid >= hi {
                break;
            }
            let lam = self.abscissa(&at(mid))?;
            if lam.re >= 0.0 {
                (hi, f_hi, lam_hi) = (mid, lam.re, lam);
                if side == 1 {
                    f_lo *= 0.5;
                }
                side = 1;
            } else {
                (lo, f_lo) = (mid, lam.re);
                if side == -1 {
                    f_hi *= 0.5;
                }
                side = -1;
            }
        }
        Ok(Some((hi, lam_hi)))
    }
}

/// Scales `d` to ‖d‖∞ = 1 (None for the zero vector).
fn unit(d: &[f64]) -> Option<Vec<f64>> {
    let m = d.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    (m > 0.0 && m.is_finite()).then(|| d.iter().map(|x| x / m).collect())
}

/// The smallest ‖δ‖∞ ≤ `settings.k_box` found at which A(δ) = `a_of(δ)` has an eigenvalue on
/// the imaginary axis (see the module comment), or none when no ray crosses below `k_box`.
pub fn smallest_destabilising<F, E>(
    a_of: &F,
    n_parameters: usize,
    settings: &CrossingSettings,
) -> Result<CrossingSearch, CrossingError>
where
    F: Fn(&[f64]) -> Result<Mat<f64>, E>,
    E: std::fmt::Display,
{
    settings.validate()?;
    let q = n_parameters;
    let mut search = Search { a_of, evaluations: 0, centre_abscissa: -1.0 };
    let centre = search.abscissa(&vec![0.0; q])?;
    if centre.re >= 0.0 {
        return Err(CrossingError::NominallyUnstable { re: centre.re, im: centre.im });
    }
    search.centre_abscissa = centre.re;
    if q == 0 {
        return Ok(CrossingSearch { crossing: None, evaluations: search.evaluations });
    }
    // Starting rays: a grid on every face of the unit box (its vertices, edges and face centres
    // included), 5 points per free coordinate up to 3 parameters, 3 beyond.
    let per: usize = if q <= 3 { 5 } else { 3 };
    let free = (q - 1) as u32;
    let mut rays: Vec<Vec<f64>> = Vec::new();
    for face in 0..q {
        for sign in [1.0, -1.0] {
            for idx in 0..per.pow(free) {
                let mut rest = idx;
                let d: Vec<f64> = (0..q)
                    .map(|j| {
                        if j == face {
                            sign
                        } else {
                            let i = rest % per;
                            rest /= per;
                            -1.0 + 2.0 * i as f64 / (per - 1) as f64
                        }
                    })
                    .collect();
                rays.push(d);
            }
        }
    }
    // Every ray is scanned at the same resolution, only as far as the best crossing so far.
    let ds = settings.k_box / settings.scan_steps as f64;
    let mut best: Option<(f64, Complex64, Vec<f64>)> = None;
    for d in rays {
        let reach = best.as_ref().map_or(settings.k_box, |b| b.0);
        if let Some((s, lam)) = search.first_crossing(&d, reach, ds)? {
            if best.as_ref().is_none_or(|b| s < b.0) {
                best = Some((s, lam, d));
            }
        }
    }
    let Some((mut k, mut lam, mut dir)) = best else {
        return Ok(CrossingSearch { crossing: None, evaluations: search.evaluations });
    };
    // Compass search on the direction: a trial ray only has to be scanned up to the best k.
    let mut step = 0.25;
    let mut refinements = 0;
    while step >= settings.direction_tol && refinements < settings.max_refinements {
        let mut improved = false;
        'coords: for i in 0..q {
            for sign in [1.0, -1.0] {
                let mut trial = dir.clone();
                trial[i] += sign * step;
                let Some(trial) = unit(&trial) else { continue };
                refinements += 1;
                if let Some((s, l)) = search.first_crossing(&trial, k, 4.0 * ds)? {
                    if s < k * (1.0 - 1e-12) {
                        (k, lam, dir) = (s, l, trial);
                        improved = true;
                        break 'coords;
                    }
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    let delta: Vec<f64> = dir.iter().map(|x| k * x).collect();
    Ok(CrossingSearch {
        crossing: Some(Crossing { k, delta, eigenvalue: lam, omega_rad_s: lam.im.abs() }),
        evaluations: search.evaluations,
    })
}

/// A(δ) = A + B Δ (I − D Δ)⁻¹ C of a stability LFT whose Δ is one repeated real scalar per
/// block (`sizes` its rows), δ one value per block.
pub(crate) fn closed_state_matrix(sys: &crate::StateSpace, sizes: &[usize], d: &[f64]) -> Result<Mat<f64>, String> {
    let nw: usize = sizes.iter().sum();
    let mut dm = Mat::<f64>::zeros(nw, nw);
    let mut at = 0;
    for (p, &n) in sizes.iter().enumerate() {
        for _ in 0..n {
            dm[(at, at)] = d[p];
            at += 1;
        }
    }
    let lhs = Mat::<f64>::identity(nw, nw) - &sys.d * &dm;
    let x = lhs.partial_piv_lu().solve(&sys.c);
    if !x.norm_l2().is_finite() {
        return Err("I − DΔ is singular: the loop is not well posed".into());
    }
    Ok(&sys.a + &sys.b * &dm * &x)
}

/// The µ lower bound of a stability LFT M(s) = C (sI − A)⁻¹ B + D whose Δ is made of repeated
/// real scalars only (one parameter per block): the smallest crossing of
/// A(δ) = A + B Δ(δ) (I − D Δ(δ))⁻¹ C, checked as a destabilising perturbation of M at the
/// crossing frequency. None when the structure has a complex block, when no crossing lies
/// within `settings.k_box`, or when the point does not certify (residual above
/// [`crate::mu::lower::SINGULARITY_TOL`]); the caller then needs another lower bound.
pub fn lower_bound_of_system(
    sys: &crate::StateSpace,
    blocks: &crate::mu::BlockStructure,
    settings: &CrossingSettings,
) -> Result<Option<(crate::robust_margin::KnownLower, CrossingSearch)>, CrossingError> {
    use crate::mu::Block;
    use faer::c64;
    let (outputs, inputs) = (sys.outputs.len(), sys.inputs.len());
    let (delta_rows, delta_cols) = (blocks.delta_rows(), blocks.delta_cols());
    if !blocks.fits(outputs, inputs) {
        return Err(CrossingError::DimensionMismatch { outputs, inputs, delta_rows, delta_cols });
    }
    let sizes: Option<Vec<usize>> = blocks
        .blocks()
        .iter()
        .map(|b| match b {
            Block::RepeatedReal(n) => Some(*n),
            _ => None,
        })
        .collect();
    let Some(sizes) = sizes else { return Ok(None) };
    let nw: usize = sizes.iter().sum();
    let delta_of = |d: &[f64]| {
        let mut m = Mat::<f64>::zeros(nw, nw);
        let mut at = 0;
        for (p, &n) in sizes.iter().enumerate() {
            for _ in 0..n {
                m[(at, at)] = d[p];
                at += 1;
            }
        }
        m
    };
    let a_of = |d: &[f64]| closed_state_matrix(sys, &sizes, d);
    let search = smallest_destabilising(&a_of, sizes.len(), settings)?;
    let Some(found) = search.crossing.clone() else { return Ok(None) };
    let m = crate::freq::FrequencyEvaluator::new(sys)
        .and_then(|f| f.eval_checked(found.omega_rad_s))
        .map_err(|e| CrossingError::Evaluation { delta: found.delta.clone(), message: e.to_string() })?;
    let d = delta_of(&found.delta);
    let delta = Mat::from_fn(nw, nw, |i, j| c64::new(d[(i, j)], 0.0));
    let (_, residual) = crate::mu::check_destabilising(m.as_ref(), blocks, delta.as_ref())
        .map_err(|e| CrossingError::Evaluation { delta: found.delta.clone(), message: e.to_string() })?;
    if residual > crate::mu::lower::SINGULARITY_TOL {
        return Ok(None);
    }
    let known = crate::robust_margin::KnownLower { mu_lower: 1.0 / found.k, omega_rad_s: found.omega_rad_s, delta };
    Ok(Some((known, search)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mu::lower::check_destabilising;
    use crate::mu::BlockStructure;
    use crate::test_models::{brute_force_k_max, random_three_parameter_model, Rng};
    use crate::uncertain::{ParametricModel, UncertainParameter};
    use faer::c64;

    fn a_of(model: &ParametricModel) -> impl Fn(&[f64]) -> Result<Mat<f64>, String> + '_ {
        move |d: &[f64]| Ok(model.eval(d))
    }

    /// The damped oscillator of `robust_margin`'s test: ẍ + (2ζω − c δ₂) ẋ + ω²(1 + a δ₁) x = 0
    /// is stable exactly while 2ζω − c δ₂ > 0, so k_max = 2ζω/c, reached at δ₂ = k_max with any
    /// δ₁ that keeps the stiffness positive, at ω√(1 + a δ₁).
    #[test]
    fn oscillator_damping_margin_is_found_exactly() {
        let (w, z, a, c) = (2.0, 0.1, 0.3, 0.2);
        let model = crate::uncertain::damped_oscillator(w, z, a, c);
        let found = smallest_destabilising(&a_of(&model), 2, &CrossingSettings::default()).unwrap().crossing.unwrap();
        let exact = 2.0 * z * w / c;
        println!("{found:?}");
        assert!((found.k - exact).abs() <= 1e-12 * exact, "k {} against {exact}", found.k);
        assert!((found.delta[1] - exact).abs() <= 1e-12 * exact);
        let omega = w * (1.0 + a * found.delta[0]).sqrt();
        assert!((found.omega_rad_s - omega).abs() <= 1e-9 * omega, "ω {} against {omega}", found.omega_rad_s);
        assert!(found.eigenvalue.re.abs() < 1e-12);

        // The same point is a µ lower bound of the LFT at that frequency: I − M(jω)Δ singular.
        let lft = model.to_lft(0.0).unwrap();
        let sys = lft.stability_system().unwrap();
        let blocks = BlockStructure::from_mussv(&lft.mussv_blocks()).unwrap();
        let m = crate::freq::FrequencyEvaluator::new(&sys).unwrap().eval_checked(found.omega_rad_s).unwrap();
        let d = lft.delta_matrix(&found.delta);
        let delta = Mat::from_fn(d.nrows(), d.ncols(), |i, j| c64::new(d[(i, j)], 0.0));
        let (size, residual) = check_destabilising(m.as_ref(), &blocks, delta.as_ref()).unwrap();
        assert!((size - exact).abs() <= 1e-12 * exact);
        assert!(residual < 1e-9, "residual {residual:e}");
    }

    /// Random stable 4-state systems with three parameters entering linearly, quadratically and
    /// bilinearly: the search agrees with a brute-force sweep of the whole box (interior
    /// included) to the sweep's resolution, and never claims less than the sweep's minimum
    /// could hide.
    #[test]
    fn random_models_agree_with_a_brute_force_sweep() {
        let mut rng = Rng(7);
        let mut compared = 0;
        for case in 0..12 {
            let model = random_three_parameter_model(&mut rng);
            let settings = CrossingSettings { k_box: 2.0, ..CrossingSettings::default() };
            let found = smallest_destabilising(&a_of(&model), 3, &settings).unwrap().crossing;
            let (brute, h) = brute_force_k_max(&model);
            println!("case {case}: search {:?}, brute force {brute}", found.as_ref().map(|f| f.k));
            match found {
                Some(f) => {
                    // a boundary point: A(δ*) has an eigenvalue on the axis
                    let top = eigenvalues(&model.eval(&f.delta)).unwrap();
                    let re = top.iter().map(|e| e.re).fold(f64::NEG_INFINITY, f64::max);
                    assert!(re.abs() < 1e-9 * model.eval(&f.delta).norm_l2(), "case {case}: abscissa {re:e}");
                    // the true k_max lies within one grid step below the sweep's minimum
                    assert!(f.k >= brute - h - 1e-12 || brute.is_infinite(), "case {case}: {} vs {brute}", f.k);
                    assert!(
                        f.k <= brute + 1e-9,
                        "case {case}: the search missed the sweep's point ({} vs {brute})",
                        f.k
                    );
                    compared += 1;
                }
                None => assert!(brute.is_infinite() || brute > 2.0 - h, "case {case}: the sweep found {brute}"),
            }
        }
        assert!(compared >= 6, "only {compared} cases had a crossing in the box");
    }

    #[test]
    fn unstable_centre_and_bad_settings_are_refused() {
        let model = ParametricModel::new(
            vec![UncertainParameter::new("p", 0.0, -1.0, 1.0).unwrap()],
            1,
            Mat::from_fn(1, 1, |_, _| 0.5),
            vec![],
        )
        .unwrap();
        let e = smallest_destabilising(&a_of(&model), 1, &CrossingSettings::default()).unwrap_err();
        assert!(matches!(e, CrossingError::NominallyUnstable { .. }), "{e}");
        let bad = CrossingSettings { k_box: f64::NAN, ..CrossingSettings::default() };
        assert!(smallest_destabilising(&a_of(&model), 1, &bad).is_err());
    }
}
