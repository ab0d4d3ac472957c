//! Frequency responses G(jω) = C (jωI − A)⁻¹ B + D of a [`StateSpace`].
//!
//! Speed matters (margins of a 30-state loop over thousands of frequencies), so A is diagonalised
//! once, A = V Λ V⁻¹, and the response is evaluated in pole–residue form
//! G(jω) = D + Σₖ Rₖ / (jω − λₖ) with Rₖ = (C V)₍:,ₖ₎ (V⁻¹ B)₍ₖ,:₎, O(n·p·m) per frequency
//! instead of the O(n³) of a solve (Laub, "Efficient multivariable frequency response
//! computations", IEEE TAC 26(2), 1981, pp. 407–408, who uses the Hessenberg form for the
//! same purpose). The modal form is only as accurate as V is well conditioned: the
//! rounding error of V⁻¹ is amplified by κ(V) (Golub & Van Loan, Matrix Computations, 4th ed.,
//! §7.2, the Bauer–Fike bound), so when κ₁(V) exceeds
//! [`MODAL_CONDITION_LIMIT`] (defective or nearly defective A, e.g. a double integrator) every
//! frequency is evaluated by a complex LU solve of (jωI − A) X = B instead. The modal sum also
//! loses digits where its terms cancel (far above the bandwidth of a loop of high relative
//! degree); the checked evaluations ([`StateSpace::frequency_response`],
//! [`FrequencyEvaluator::eval_accurate`]) estimate that error and solve at those frequencies,
//! while the margin searches use the fast sum and only report values through the checked one.

use faer::Mat;
use num_complex::Complex64;
use serde::Serialize;

use crate::state_space::{AnalysisError, StateSpace};

/// Above this 1-norm condition number of the eigenvector matrix V the modal form is abandoned
/// for a per-frequency LU solve: with κ = 1e8 the modal response keeps about 8 digits.
pub const MODAL_CONDITION_LIMIT: f64 = 1e8;

/// Above this backward error of an eigenpair, ‖A v − λ v‖₁ / (‖A‖₁ ‖v‖₁), the modal form is
/// abandoned for the LU solve as above. A backward-stable eigensolver leaves about n·ε (Golub &
/// Van Loan §7.5.6), and the condition test alone assumes that it did. faer 0.24's eigenvectors
/// at an exactly repeated complex pair can be far off (their back-substitution through the
/// Schur form's singular 2 × 2 block; the same observation in SauersML/gam issue 2951): on the
/// flexible launcher's loop at the plant input, whose two channels carry identical roll-off
/// filters, 3.2e-4 at (5 s, −30 deg/s), with κ₁(V) = 1.1e6 well inside its limit, and the modal
/// response 7.4 times off at 8.4 rad/s; at (5 s, +30 deg/s) 2.2e-5 and 4e-4 off (2026-12-25).
pub const MODAL_RESIDUAL_LIMIT: f64 = 1e-10;

/// A pole λ counts as lying on the imaginary axis at the grid frequency ω when
/// |jω − λ| ≤ AXIS_TOLERANCE · max(1, ω). Set near √ε because the eigenvalues of a
/// defective block are only that accurate (Golub & Van Loan §7.2).
pub const AXIS_TOLERANCE: f64 = 1e-7;

/// Errors of frequency-response evaluation.
#[derive(Debug, thiserror::Error)]
pub enum FreqError {
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    #[error("pole {pole} lies on the imaginary axis at the grid frequency ω = {omega_rad_s} rad/s")]
    PoleOnAxis { omega_rad_s: f64, pole: Complex64 },
}

/// G(jω) for every ω (rad/s) of the grid: one p×m complex matrix per frequency.
#[derive(Debug, Clone)]
pub struct FrequencyResponse {
    pub omega_rad_s: Vec<f64>,
    pub values: Vec<Mat<Complex64>>,
}

/// One term of the SISO modal sum.
#[derive(Debug, Clone, Copy)]
enum Section {
    /// r/(s − λ).
    Single { pole: Complex64, residue: Complex64 },
    /// A conjugate pair r/(s − λ) + r̄/(s − λ̄) = (n₁s + n₀)/(s² + d₁s + d₀) with n₁ = 2Re r,
    /// n₀ = −2Re(r λ̄), d₁ = −2Re λ, d₀ = |λ|²: one complex division instead of two.
    Pair { n0: f64, n1: f64, d0: f64, d1: f64 },
}

/// The pole–residue form: `residues[k·p·m + i·m + j]` is (Rₖ)ᵢⱼ; `sections` the SISO sum.
#[derive(Debug, Clone)]
struct Modal {
    residues: Vec<Complex64>,
    sections: Vec<Section>,
    condition: f64,
}

/// Relative accuracy asked of the checked evaluations ([`FrequencyEvaluator::eval_accurate`]).
/// The modal sum Σ Rₖ/(jω − λₖ) carries an absolute error of about ε·(κ(V) + n)·Σ|Rₖ/(jω − λₖ)|
/// (rounding of V⁻¹ amplified by κ, Golub & Van Loan §7.2, plus the summation, Higham,
/// Accuracy and Stability of Numerical Algorithms, 2nd ed., §4.2); far above the bandwidth of a
/// loop of high relative degree the terms cancel to a tiny G, and the LU solve (backward stable,
/// Higham §9.3) takes over at that frequency.
pub const MODAL_ACCURACY: f64 = 1e-8;

/// Evaluates G(jω) of one model at any frequency; built once, used for grids and root refinement.
#[derive(Debug, Clone)]
pub struct FrequencyEvaluator {
    p: usize,
    m: usize,
    d: Mat<f64>,
    a: Mat<f64>,
    b: Mat<Complex64>,
    c: Mat<Complex64>,
    poles: Option<Vec<Complex64>>,
    /// The poles that can be within the axis tolerance of some jω: |Re λ| ≤ 2·tol·max(1, |Im λ|).
    axis_poles: Vec<Complex64>,
    modal: Option<Modal>,
}

/// A real matrix as a complex one.
pub(crate) fn to_complex(x: &Mat<f64>) -> Mat<Complex64> {
    Mat::from_fn(x.nrows(), x.ncols(), |i, j| Complex64::new(x[(i, j)], 0.0))
}

fn norm1(x: &Mat<Complex64>) -> f64 {
    (0..x.ncols()).map(|j| (0..x.nrows()).map(|i| x[(i, j)].norm()).sum::<f64>()).fold(0.0, f64::max)
}

/// The largest backward error ‖A vₖ − λₖ vₖ‖₁ / (‖A‖₁ ‖vₖ‖₁) over the eigenpairs (NaN-propagating).
fn eigenpair_backward_error(a: &Mat<f64>, v: &Mat<Complex64>, poles: &[Complex64]) -> f64 {
    let norm_a = (0..a.ncols()).map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>()).fold(0.0, f64::max);
    let av = &to_complex(a) * v;
    let mut worst: f64 = 0.0;
    for (k, &l) in poles.iter().enumerate() {
        let r: f64 = (0..v.nrows()).map(|i| (av[(i, k)] - v[(i, k)] * l).norm()).sum();
        let vk: f64 = (0..v.nrows()).map(|i| v[(i, k)].norm()).sum();
        let e = r / (norm_a * vk);
        worst = if e.is_nan() || worst.is_nan() { f64::NAN } else { worst.max(e) };
    }
    if norm_a == 0.0 {
        0.0
    } else {
        worst
    }
}

/// |re| + |im|: a modulus within √2, without the square root.
fn l1(z: Complex64) -> f64 {
    z.re.abs() + z.im.abs()
}

fn check_dimensions(ss: &StateSpace) -> Result<(), AnalysisError> {
    let n = ss.a.nrows();
    let (p, m) = (ss.d.nrows(), ss.d.ncols());
    let ok = ss.a.ncols() == n && ss.b.nrows() == n && ss.b.ncols() == m && ss.c.nrows() == p && ss.c.ncols() == n;
    if ok {
        Ok(())
    } else {
        Err(AnalysisError::Dimension(format!(
            "A {}x{}, B {}x{}, C {}x{}, D {}x{} do not form a state-space model",
            ss.a.nrows(),
            ss.a.ncols(),
            ss.b.nrows(),
            ss.b.ncols(),
            ss.c.nrows(),
            ss.c.ncols(),
            p,
            m
        )))
    }
}

impl FrequencyEvaluator {
    /// Modal form when the eigenvectors are well conditioned, LU solves otherwise.
    pub fn new(ss: &StateSpace) -> Result<Self, FreqError> {
        check_dimensions(ss)?;
        let n = ss.a.nrows();
        let (p, m) = (ss.d.nrows(), ss.d.ncols());
        if n == 0 {
            return Ok(Self::assemble(ss, Some(vec![]), None));
        }
        let Ok(evd) = ss.a.eigen() else {
            // No eigenvectors: the LU path needs none, and the axis check falls back on the solve.
            return Ok(Self::assemble(ss, None, None));
        };
        let v = evd.U().to_owned();
        let poles: Vec<Complex64> = (0..n).map(|k| evd.S()[k]).collect();
        let backward = eigenpair_backward_error(&ss.a, &v, &poles);
        if backward.is_nan() || backward > MODAL_RESIDUAL_LIMIT {
            return Ok(Self::assemble(ss, Some(poles), None));
        }
        // κ₁(V) = ‖V‖₁‖V⁻¹‖₁ exactly, from the explicit inverse that V⁻¹B needs anyway; a singular
        // V yields inf/NaN and so fails the test below.
        let v_inv = faer::linalg::solvers::DenseSolveCore::inverse(&v.partial_piv_lu());
        let condition = norm1(&v) * norm1(&v_inv);
        if condition.is_nan() || condition > MODAL_CONDITION_LIMIT {
            return Ok(Self::assemble(ss, Some(poles), None));
        }
        let cv = &to_complex(&ss.c) * &v;
        let w = &v_inv * &to_complex(&ss.b);
        let mut residues = vec![Complex64::new(0.0, 0.0); n * p * m];
        for k in 0..n {
            for i in 0..p {
                for j in 0..m {
                    residues[k * p * m + i * m + j] = cv[(i, k)] * w[(k, j)];
                }
            }
        }
        let sections = if p == 1 && m == 1 { sections(&poles, &residues) } else { vec![] };
        Ok(Self::assemble(ss, Some(poles), Some(Modal { residues, sections, condition })))
    }

    /// Always the LU path (reference for tests, or for models known to be defective).
    pub fn direct(ss: &StateSpace) -> Result<Self, FreqError> {
        check_dimensions(ss)?;
        let poles = if ss.a.nrows() == 0 { Some(vec![]) } else { ss.a.eigenvalues().ok() };
        Ok(Self::assemble(ss, poles, None))
    }

    fn assemble(ss: &StateSpace, poles: Option<Vec<Complex64>>, modal: Option<Modal>) -> Self {
        let axis_poles = poles
            .iter()
            .flatten()
            .copied()
            .filter(|l| l.re.abs() <= 2.0 * AXIS_TOLERANCE * l.im.abs().max(1.0))
            .collect();
        Self {
            p: ss.d.nrows(),
            m: ss.d.ncols(),
            d: ss.d.clone(),
            a: ss.a.clone(),
            b: to_complex(&ss.b),
            c: to_complex(&ss.c),
            poles,
            axis_poles,
            modal,
        }
    }

    /// True when the pole–residue form is in use.
    pub fn is_modal(&self) -> bool {
        self.modal.is_some()
    }

    /// κ₁(V) of the eigenvector matrix when the modal form is in use.
    pub fn modal_condition(&self) -> Option<f64> {
        self.modal.as_ref().map(|md| md.condition)
    }

    /// Eigenvalues of A, when they could be computed.
    pub fn poles(&self) -> Option<&[Complex64]> {
        self.poles.as_deref()
    }

    /// (outputs, inputs).
    pub fn shape(&self) -> (usize, usize) {
        (self.p, self.m)
    }

    /// The pole lying on the imaginary axis at jω, if any (see [`AXIS_TOLERANCE`]).
    pub fn pole_at(&self, omega_rad_s: f64) -> Option<Complex64> {
        let s = Complex64::new(0.0, omega_rad_s);
        let tol = AXIS_TOLERANCE * omega_rad_s.abs().max(1.0);
        self.axis_poles.iter().copied().find(|&l| (s - l).norm() <= tol)
    }

    /// G(jω) by the LU solve of (jωI − A) X = B, G = C X + D.
    pub fn eval_direct(&self, omega_rad_s: f64) -> Mat<Complex64> {
        let n = self.a.nrows();
        let mut g = to_complex(&self.d);
        if n == 0 {
            return g;
        }
        let s = Complex64::new(0.0, omega_rad_s);
        let a = &self.a;
        let shifted = Mat::from_fn(n, n, |i, j| if i == j { s - a[(i, j)] } else { (-a[(i, j)]).into() });
        let x = faer::linalg::solvers::Solve::solve(&shifted.partial_piv_lu(), &self.b);
        g += &self.c * &x;
        g
    }

    /// Modal G(jω) with the entrywise bound Σ|Rₖ|/|jω − λₖ| + |D| of the summed terms.
    fn eval_modal(&self, md: &Modal, omega_rad_s: f64) -> (Mat<Complex64>, f64) {
        let (p, m) = (self.p, self.m);
        let s = Complex64::new(0.0, omega_rad_s);
        let mut g = to_complex(&self.d);
        let mut mass = (0..p).flat_map(|i| (0..m).map(move |j| (i, j))).map(|ij| self.d[ij].abs()).fold(0.0, f64::max);
        let poles = self.poles.as_deref().unwrap_or(&[]);
        let mut terms = vec![0.0; p * m];
        for (k, &l) in poles.iter().enumerate() {
            let r = (s - l).inv();
            let rk = &md.residues[k * p * m..(k + 1) * p * m];
            for i in 0..p {
                for j in 0..m {
                    let t = rk[i * m + j] * r;
                    g[(i, j)] += t;
                    terms[i * m + j] += l1(t);
                }
            }
        }
        mass = terms.iter().copied().fold(mass, f64::max);
        (g, mass)
    }

    /// G(jω) without any check, fastest path: near a pole the entries are huge or non-finite, and
    /// far above the bandwidth of a high relative degree the modal sum may lose digits (see
    /// [`MODAL_ACCURACY`]; [`Self::eval_accurate`] guards against that).
    pub fn eval(&self, omega_rad_s: f64) -> Mat<Complex64> {
        match &self.modal {
            Some(md) => self.eval_modal(md, omega_rad_s).0,
            None => self.eval_direct(omega_rad_s),
        }
    }

    /// G(jω) to about [`MODAL_ACCURACY`] relative to its largest entry: the modal sum when its
    /// error estimate allows, the LU solve at this frequency otherwise.
    pub fn eval_accurate(&self, omega_rad_s: f64) -> Mat<Complex64> {
        let Some(md) = &self.modal else {
            return self.eval_direct(omega_rad_s);
        };
        let (g, mass) = self.eval_modal(md, omega_rad_s);
        let size =
            (0..self.p).flat_map(|i| (0..self.m).map(move |j| (i, j))).map(|ij| g[ij].norm()).fold(0.0, f64::max);
        let n = self.a.nrows() as f64;
        if f64::EPSILON * (md.condition + n) * mass <= MODAL_ACCURACY * size {
            g
        } else {
            self.eval_direct(omega_rad_s)
        }
    }

    /// One entry Gᵢⱼ(jω), fast and unchecked like [`Self::eval`]; the SISO hot path of the margin searches.
    pub fn eval_entry(&self, omega_rad_s: f64, output: usize, input: usize) -> Complex64 {
        match &self.modal {
            Some(md) if !md.sections.is_empty() => self.eval_sections(md, omega_rad_s).0,
            Some(md) => {
                let (p, m) = (self.p, self.m);
                let s = Complex64::new(0.0, omega_rad_s);
                let poles = self.poles.as_deref().unwrap_or(&[]);
                let mut g = Complex64::new(self.d[(output, input)], 0.0);
                for (k, &l) in poles.iter().enumerate() {
                    g += md.residues[k * p * m + output * m + input] / (s - l);
                }
                g
            }
            None => self.eval_direct(omega_rad_s)[(output, input)],
        }
    }

    /// One entry with the accuracy of [`Self::eval_accurate`].
    pub fn eval_entry_accurate(&self, omega_rad_s: f64, output: usize, input: usize) -> Complex64 {
        match &self.modal {
            Some(md) if !md.sections.is_empty() => {
                let (g, mass) = self.eval_sections(md, omega_rad_s);
                let n = self.a.nrows() as f64;
                if f64::EPSILON * (md.condition + n) * mass <= MODAL_ACCURACY * g.norm() {
                    g
                } else {
                    self.eval_direct(omega_rad_s)[(0, 0)]
                }
            }
            _ => self.eval_accurate(omega_rad_s)[(output, input)],
        }
    }

    /// The SISO sum by sections, with Σ|terms| for the error estimate.
    fn eval_sections(&self, md: &Modal, omega_rad_s: f64) -> (Complex64, f64) {
        let s = Complex64::new(0.0, omega_rad_s);
        let w2 = omega_rad_s * omega_rad_s;
        let mut g = Complex64::new(self.d[(0, 0)], 0.0);
        let mut mass = self.d[(0, 0)].abs();
        for sec in &md.sections {
            let t = match *sec {
                Section::Single { pole, residue } => residue / (s - pole),
                Section::Pair { n0, n1, d0, d1 } => {
                    Complex64::new(n0, n1 * omega_rad_s) / Complex64::new(d0 - w2, d1 * omega_rad_s)
                }
            };
            g += t;
            mass += l1(t);
        }
        (g, mass)
    }

    /// G(jω) with the imaginary-axis check of the grid, to the accuracy of [`Self::eval_accurate`].
    pub fn eval_checked(&self, omega_rad_s: f64) -> Result<Mat<Complex64>, FreqError> {
        if let Some(pole) = self.pole_at(omega_rad_s) {
            return Err(FreqError::PoleOnAxis { omega_rad_s, pole });
        }
        let g = self.eval_accurate(omega_rad_s);
        // Without eigenvalues (or with a defective pole missed by the tolerance) a singular
        // jωI − A shows up as non-finite entries.
        if (0..g.nrows()).any(|i| (0..g.ncols()).any(|j| !(g[(i, j)].re.is_finite() && g[(i, j)].im.is_finite()))) {
            return Err(FreqError::PoleOnAxis { omega_rad_s, pole: Complex64::new(0.0, omega_rad_s) });
        }
        Ok(g)
    }
}

/// Groups the conjugate pairs of a real model (faer returns them adjacent and exactly
/// conjugate); the residues of a pair are conjugate up to rounding and are symmetrised.
fn sections(poles: &[Complex64], residues: &[Complex64]) -> Vec<Section> {
    let mut out = Vec::with_capacity(poles.len());
    let mut k = 0;
    while k < poles.len() {
        let l = poles[k];
        if l.im != 0.0 && k + 1 < poles.len() && poles[k + 1] == l.conj() {
            let r = 0.5 * (residues[k] + residues[k + 1].conj());
            out.push(Section::Pair { n0: -2.0 * (r * l.conj()).re, n1: 2.0 * r.re, d0: l.norm_sqr(), d1: -2.0 * l.re });
            k += 2;
        } else {
            out.push(Section::Single { pole: l, residue: residues[k] });
            k += 1;
        }
    }
    out
}

impl StateSpace {
    /// G(jω) over a grid (rad/s); an error names the pole if one lies on the axis at a grid point.
    pub fn frequency_response(&self, omega_rad_s: &[f64]) -> Result<FrequencyResponse, FreqError> {
        let ev = FrequencyEvaluator::new(self)?;
        let values = omega_rad_s.iter().map(|&w| ev.eval_checked(w)).collect::<Result<Vec<_>, _>>()?;
        Ok(FrequencyResponse { omega_rad_s: omega_rad_s.to_vec(), values })
    }
}

/// `n` frequencies log-spaced from `w_min` to `w_max` inclusive (0 < w_min ≤ w_max).
pub fn log_grid(w_min: f64, w_max: f64, n: usize) -> Vec<f64> {
    assert!(w_min > 0.0 && w_max >= w_min, "log_grid needs 0 < w_min <= w_max, got {w_min}, {w_max}");
    match n {
        0 => vec![],
        1 => vec![w_min],
        _ => {
            let (l0, l1) = (w_min.ln(), w_max.ln());
            let mut w: Vec<f64> = (0..n).map(|i| (l0 + (l1 - l0) * i as f64 / (n - 1) as f64).exp()).collect();
            w[0] = w_min;
            w[n - 1] = w_max;
            w
        }
    }
}

/// Singular values of G(jω) at each frequency, largest first.
pub fn singular_values(fr: &FrequencyResponse) -> Vec<Vec<f64>> {
    fr.values
        .iter()
        .map(|g| {
            if g.nrows() == 1 || g.ncols() == 1 {
                // A vector's only singular value is its 2-norm.
                let s: f64 =
                    (0..g.nrows()).flat_map(|i| (0..g.ncols()).map(move |j| (i, j))).map(|ij| g[ij].norm_sqr()).sum();
                if g.nrows() == 0 || g.ncols() == 0 {
                    vec![]
                } else {
                    vec![s.sqrt()]
                }
            } else {
                g.singular_values().unwrap_or_else(|_| vec![f64::NAN; g.nrows().min(g.ncols())])
            }
        })
        .collect()
}

/// SISO Bode data: magnitude (dB), phase (deg, unwrapped continuously along the grid) and Nichols (phase, dB) pairs.
#[derive(Debug, Clone, Serialize)]
pub struct Bode {
    pub omega_rad_s: Vec<f64>,
    pub magnitude_db: Vec<f64>,
    pub phase_deg: Vec<f64>,
}

impl Bode {
    /// Nichols chart points (phase deg, magnitude dB).
    pub fn nichols(&self) -> Vec<(f64, f64)> {
        self.phase_deg.iter().copied().zip(self.magnitude_db.iter().copied()).collect()
    }
}

/// Removes the 360° jumps of a phase sequence (deg): each step is taken as the wrapped
/// difference in (−180°, 180°], so the first value keeps its principal branch.
pub fn unwrap_phase_deg(raw: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(raw.len());
    let mut prev_raw = 0.0;
    let mut prev = 0.0;
    for (i, &r) in raw.iter().enumerate() {
        let u = if i == 0 { r } else { prev + wrap_deg(r - prev_raw) };
        out.push(u);
        prev_raw = r;
        prev = u;
    }
    out
}

/// Wraps an angle (deg) into (−180°, 180°].
pub fn wrap_deg(x: f64) -> f64 {
    let y = x.rem_euclid(360.0);
    if y > 180.0 {
        y - 360.0
    } else {
        y
    }
}

/// Bode data of the entry (output, input); panics if the indices are out of range.
pub fn bode(fr: &FrequencyResponse, output: usize, input: usize) -> Bode {
    let g: Vec<Complex64> = fr.values.iter().map(|v| v[(output, input)]).collect();
    let raw: Vec<f64> = g.iter().map(|z| z.arg().to_degrees()).collect();
    Bode {
        omega_rad_s: fr.omega_rad_s.clone(),
        magnitude_db: g.iter().map(|z| 20.0 * z.norm().log10()).collect(),
        phase_deg: unwrap_phase_deg(&raw),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ss(a: Mat<f64>, b: Mat<f64>, c: Mat<f64>, d: Mat<f64>) -> StateSpace {
        StateSpace::unnamed(a, b, c, d).unwrap()
    }

    fn mat(r: usize, c: usize, v: &[f64]) -> Mat<f64> {
        Mat::from_fn(r, c, |i, j| v[i * c + j])
    }

    fn j(w: f64) -> Complex64 {
        Complex64::new(0.0, w)
    }

    /// k/(s + a): G(jω) = k/(jω + a) by definition.
    #[test]
    fn first_order_matches_closed_form_on_both_paths() {
        let (k, a) = (3.0, 2.0);
        let sys = ss(mat(1, 1, &[-a]), mat(1, 1, &[k]), mat(1, 1, &[1.0]), mat(1, 1, &[0.0]));
        let w = log_grid(1e-3, 1e3, 61);
        for ev in [FrequencyEvaluator::new(&sys).unwrap(), FrequencyEvaluator::direct(&sys).unwrap()] {
            for &x in &w {
                let exact = k / (j(x) + a);
                assert!((ev.eval_entry(x, 0, 0) - exact).norm() <= 1e-13 * exact.norm(), "ω = {x}");
            }
        }
        assert!(FrequencyEvaluator::new(&sys).unwrap().is_modal());
    }

    /// Two identical second-order filters (the roll-off of both loops: an exactly repeated,
    /// semisimple complex pair, −11.2 ± 11.43j) and a first-order lag, mixed by a similarity T:
    /// the response is C T blkdiag((jω − F)⁻¹, (jω − F)⁻¹, 1/(jω + 3)) T⁻¹ B in closed form, whatever
    /// the eigensolver returns for the repeated pair (the modal form is used only where its
    /// eigenpairs pass the backward-error test; the LU solve otherwise). Measured: the worst
    /// relative error over the seeds is printed.
    #[test]
    fn repeated_complex_pair_response_matches_closed_form() {
        let (wn, z) = (16.0, 0.7);
        let f = [[0.0, 1.0], [-wn * wn, -2.0 * z * wn]];
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut rejected = 0;
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let t = Mat::from_fn(5, 5, |i, j| if i == j { 2.0 } else { 0.0 } + rnd());
            let t_inv = faer::linalg::solvers::DenseSolveCore::inverse(&t.partial_piv_lu());
            let mut blk = Mat::<f64>::zeros(5, 5);
            for k in 0..2 {
                for (i, row) in f.iter().enumerate() {
                    for (j, &x) in row.iter().enumerate() {
                        blk[(2 * k + i, 2 * k + j)] = x;
                    }
                }
            }
            blk[(4, 4)] = -3.0;
            let (b, c) = (Mat::from_fn(5, 2, |_, _| rnd()), Mat::from_fn(2, 5, |_, _| rnd()));
            let sys = ss(&(&t * &blk) * &t_inv, b.clone(), c.clone(), Mat::zeros(2, 2));
            let ev = FrequencyEvaluator::new(&sys).unwrap();
            rejected += usize::from(!ev.is_modal());
            let (ct, tb) = (to_complex(&(&c * &t)), to_complex(&(&t_inv * &b)));
            for w in [1.0, 8.4, 11.43, 16.0, 40.0] {
                // (jω − F)⁻¹ = adj / det for the companion block
                let s = j(w);
                let det = s * s + 2.0 * z * wn * s + wn * wn;
                let inv_f = [[(s + 2.0 * z * wn) / det, 1.0 / det], [-wn * wn / det, s / det]];
                let mut resolvent = Mat::<Complex64>::zeros(5, 5);
                for k in 0..2 {
                    for (i, row) in inv_f.iter().enumerate() {
                        for (jj, &x) in row.iter().enumerate() {
                            resolvent[(2 * k + i, 2 * k + jj)] = x;
                        }
                    }
                }
                resolvent[(4, 4)] = (s + 3.0).inv();
                let exact = &(&ct * &resolvent) * &tb;
                let got = ev.eval(w);
                let size =
                    (0..2).flat_map(|i| (0..2).map(move |jj| (i, jj))).map(|ij| exact[ij].norm()).fold(0.0, f64::max);
                let err = (0..2)
                    .flat_map(|i| (0..2).map(move |jj| (i, jj)))
                    .map(|ij| (got[ij] - exact[ij]).norm())
                    .fold(0.0, f64::max);
                worst = worst.max(err / size);
                assert!(err <= 1e-9 * size, "ω = {w}: error {err:e} of {size:e} (modal form {})", ev.is_modal());
            }
        }
        println!("20 mixed repeated pairs: worst relative error {worst:e}, {rejected} left to the LU solve");
        // the control: the same mixing of two different filters (ωn 16 and 17 rad/s) keeps the
        // modal form, so the test above does not pass by refusing every decomposition
        let mut kept = 0;
        for _ in 0..20 {
            let t = Mat::from_fn(4, 4, |i, j| if i == j { 2.0 } else { 0.0 } + rnd());
            let t_inv = faer::linalg::solvers::DenseSolveCore::inverse(&t.partial_piv_lu());
            let mut blk = Mat::<f64>::zeros(4, 4);
            for (k, w) in [16.0, 17.0].into_iter().enumerate() {
                blk[(2 * k, 2 * k + 1)] = 1.0;
                blk[(2 * k + 1, 2 * k)] = -w * w;
                blk[(2 * k + 1, 2 * k + 1)] = -2.0 * z * w;
            }
            let a = &(&t * &blk) * &t_inv;
            let evd = a.eigen().unwrap();
            let poles: Vec<Complex64> = (0..4).map(|k| evd.S()[k]).collect();
            let backward = eigenpair_backward_error(&a, &evd.U().to_owned(), &poles);
            let sys = ss(a, Mat::from_fn(4, 1, |_, _| rnd()), Mat::from_fn(1, 4, |_, _| rnd()), Mat::zeros(1, 1));
            kept += usize::from(FrequencyEvaluator::new(&sys).unwrap().is_modal());
            assert!(backward < 1e-13, "distinct pairs: backward error {backward:e}");
        }
        assert_eq!(kept, 20, "distinct pairs keep the modal form");
    }

    /// A wrong eigenvector fails the backward-error test that keeps such a basis out of the modal
    /// form: the test itself, on a hand-made decomposition.
    #[test]
    fn eigenpair_backward_error_sees_a_wrong_eigenvector() {
        let a = mat(2, 2, &[-1.0, 0.0, 0.0, -2.0]);
        let poles = [Complex64::new(-1.0, 0.0), Complex64::new(-2.0, 0.0)];
        let good = to_complex(&mat(2, 2, &[1.0, 0.0, 0.0, 1.0]));
        assert_eq!(eigenpair_backward_error(&a, &good, &poles), 0.0);
        // the second column tilted by 1e-3 towards the first: ‖A v − λ v‖₁ = 1e-3, ‖A‖₁ = 2
        let tilted = to_complex(&mat(2, 2, &[1.0, 1e-3, 0.0, 1.0]));
        let e = eigenpair_backward_error(&a, &tilted, &poles);
        assert!((e - 1e-3 / (2.0 * 1.001)).abs() < 1e-15, "{e}");
        assert!(eigenpair_backward_error(&a, &to_complex(&mat(2, 2, &[f64::NAN, 0.0, 0.0, 1.0])), &poles).is_nan());
    }

    /// ωn²/(s² + 2ζωn s + ωn²) in companion form, plus a feed-through D.
    #[test]
    fn second_order_matches_closed_form_on_both_paths() {
        let (wn, z, d) = (5.0, 0.05, 0.3);
        let sys = ss(
            mat(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * z * wn]),
            mat(2, 1, &[0.0, wn * wn]),
            mat(1, 2, &[1.0, 0.0]),
            mat(1, 1, &[d]),
        );
        let w = log_grid(1e-2, 1e3, 301);
        let modal = sys.frequency_response(&w).unwrap();
        let direct = FrequencyEvaluator::direct(&sys).unwrap();
        for (x, g) in w.iter().zip(&modal.values) {
            let s = j(*x);
            let exact = wn * wn / (s * s + 2.0 * z * wn * s + wn * wn) + d;
            assert!((g[(0, 0)] - exact).norm() <= 1e-12 * exact.norm(), "ω = {x}");
            assert!((direct.eval_entry(*x, 0, 0) - exact).norm() <= 1e-12 * exact.norm(), "ω = {x}");
        }
    }

    /// The double integrator is a Jordan block: V is singular, the LU path must take over,
    /// and 1/(jω)² = −1/ω².
    #[test]
    fn double_integrator_falls_back_to_lu() {
        let sys =
            ss(mat(2, 2, &[0.0, 1.0, 0.0, 0.0]), mat(2, 1, &[0.0, 1.0]), mat(1, 2, &[1.0, 0.0]), mat(1, 1, &[0.0]));
        let ev = FrequencyEvaluator::new(&sys).unwrap();
        assert!(!ev.is_modal());
        let w = log_grid(1e-2, 1e2, 41);
        let fr = sys.frequency_response(&w).unwrap();
        for (x, g) in w.iter().zip(&fr.values) {
            let exact = Complex64::new(-1.0 / (x * x), 0.0);
            assert!((g[(0, 0)] - exact).norm() <= 1e-12 * exact.norm(), "ω = {x}");
        }
        let e = sys.frequency_response(&[0.0, 1.0]).unwrap_err();
        assert!(matches!(e, FreqError::PoleOnAxis { omega_rad_s, .. } if omega_rad_s == 0.0), "{e}");
    }

    /// An undamped oscillator at 2 rad/s has poles ±2j: a grid point at 2 must be refused.
    #[test]
    fn pole_on_axis_is_named() {
        let sys =
            ss(mat(2, 2, &[0.0, 1.0, -4.0, 0.0]), mat(2, 1, &[0.0, 1.0]), mat(1, 2, &[1.0, 0.0]), mat(1, 1, &[0.0]));
        let e = sys.frequency_response(&[1.0, 2.0, 3.0]).unwrap_err();
        match e {
            FreqError::PoleOnAxis { omega_rad_s, pole } => {
                assert_eq!(omega_rad_s, 2.0);
                assert!((pole - j(2.0)).norm() < 1e-9, "{pole}");
            }
            other => panic!("{other}"),
        }
        let msg = sys.frequency_response(&[2.0]).unwrap_err().to_string();
        assert!(msg.contains("ω = 2 rad/s"), "{msg}");
    }

    /// A coupled 4-state 2×2 model: the modal and LU paths agree.
    #[test]
    fn mimo_modal_and_lu_agree() {
        let a = mat(4, 4, &[-1.0, 2.0, 0.0, 0.3, -2.0, -1.0, 0.5, 0.0, 0.0, 0.1, -0.2, 7.0, 0.4, 0.0, -7.0, -0.2]);
        let b = mat(4, 2, &[1.0, 0.0, 0.0, 1.0, 0.5, -0.3, 0.0, 2.0]);
        let c = mat(2, 4, &[1.0, 0.0, 1.0, 0.0, 0.0, 1.0, -1.0, 0.5]);
        let d = mat(2, 2, &[0.0, 0.1, 0.0, 0.0]);
        let sys = ss(a, b, c, d);
        let modal = FrequencyEvaluator::new(&sys).unwrap();
        assert!(modal.is_modal());
        let direct = FrequencyEvaluator::direct(&sys).unwrap();
        for x in log_grid(1e-2, 1e2, 101) {
            let (g1, g2) = (modal.eval(x), direct.eval(x));
            for (i, k) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                assert!((g1[(i, k)] - g2[(i, k)]).norm() <= 1e-11 * (1.0 + g2[(i, k)].norm()), "ω = {x}");
            }
        }
        let fr = sys.frequency_response(&[0.5, 7.0]).unwrap();
        let sv = singular_values(&fr);
        assert_eq!(sv.len(), 2);
        // For a 2 × 2 G: σ₁² + σ₂² = ‖G‖_F² and σ₁ σ₂ = |det G|.
        for (g, s) in fr.values.iter().zip(&sv) {
            assert!(s[0] >= s[1] && s[1] >= 0.0, "{s:?}");
            let frob: f64 = [(0, 0), (0, 1), (1, 0), (1, 1)].iter().map(|&ij| g[ij].norm_sqr()).sum();
            let det = (g[(0, 0)] * g[(1, 1)] - g[(0, 1)] * g[(1, 0)]).norm();
            assert!((s[0] * s[0] + s[1] * s[1] - frob).abs() <= 1e-12 * frob, "{s:?} against ‖G‖_F² = {frob}");
            assert!((s[0] * s[1] - det).abs() <= 1e-12 * frob, "{s:?} against |det G| = {det}");
        }
        // A 1 × 2 response (the first output alone): its one singular value is its 2-norm.
        let row =
            FrequencyResponse { omega_rad_s: vec![0.5], values: vec![Mat::from_fn(1, 2, |_, k| fr.values[0][(0, k)])] };
        let s_row = singular_values(&row);
        let norm = (fr.values[0][(0, 0)].norm_sqr() + fr.values[0][(0, 1)].norm_sqr()).sqrt();
        assert_eq!(s_row[0].len(), 1);
        assert!((s_row[0][0] - norm).abs() <= 1e-15 * norm, "{s_row:?} against {norm}");
    }

    /// 1/((s+1)(s+2)…(s+8)) as a chain of lags, ẋ₁ = −x₁ + u, ẋₖ = −k xₖ + xₖ₋₁, y = x₈: distinct
    /// poles, so the modal form is used, but far above them its terms (each ~1/ω) cancel down to
    /// ~1/ω⁸ and the sum alone loses every digit, while the solve keeps the exact zero structure of
    /// the chain (backward stable): the checked evaluation must switch at those frequencies.
    #[test]
    fn high_relative_degree_is_evaluated_accurately() {
        let n = 8;
        let sys = ss(
            Mat::from_fn(n, n, |i, j| {
                if i == j {
                    -((i + 1) as f64)
                } else if i == j + 1 {
                    1.0
                } else {
                    0.0
                }
            }),
            Mat::from_fn(n, 1, |i, _| if i == 0 { 1.0 } else { 0.0 }),
            Mat::from_fn(1, n, |_, j| if j == n - 1 { 1.0 } else { 0.0 }),
            mat(1, 1, &[0.0]),
        );
        let ev = FrequencyEvaluator::new(&sys).unwrap();
        assert!(ev.is_modal());
        let w = log_grid(1e-2, 1e3, 101);
        let fr = sys.frequency_response(&w).unwrap();
        for (x, g) in w.iter().zip(&fr.values) {
            let exact = (1..=n).map(|k| 1.0 / (j(*x) + k as f64)).product::<Complex64>();
            assert!((g[(0, 0)] - exact).norm() <= 1e-8 * exact.norm(), "ω = {x}");
            assert!((ev.eval_entry_accurate(*x, 0, 0) - exact).norm() <= 1e-8 * exact.norm(), "ω = {x}");
        }
        // The fast sum really is wrong up there (what the guard is for).
        let exact = (1..=n).map(|k| 1.0 / (j(1e3) + k as f64)).product::<Complex64>();
        assert!((ev.eval_entry(1e3, 0, 0) - exact).norm() > 1e-2 * exact.norm());
    }

    /// 1/(s+1)⁴: the phase runs continuously from 0 to −360° (−4·atan ω) without jumps.
    #[test]
    fn bode_phase_is_unwrapped() {
        let sys = ss(
            mat(4, 4, &[-1.0, 1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0, -1.0]),
            mat(4, 1, &[0.0, 0.0, 0.0, 1.0]),
            mat(1, 4, &[1.0, 0.0, 0.0, 0.0]),
            mat(1, 1, &[0.0]),
        );
        let w = log_grid(1e-2, 1e3, 200);
        let b = bode(&sys.frequency_response(&w).unwrap(), 0, 0);
        for (k, x) in w.iter().enumerate() {
            assert!((b.phase_deg[k] + 4.0 * x.atan().to_degrees()).abs() < 1e-6, "ω = {x}");
            // |1/(1 + jω)⁴| = (1 + ω²)⁻², i.e. −40·log10(1 + ω²) dB.
            assert!((b.magnitude_db[k] + 40.0 * (1.0 + x * x).log10()).abs() < 1e-6, "ω = {x}");
        }
        assert_eq!(b.nichols()[5], (b.phase_deg[5], b.magnitude_db[5]));
        let g = log_grid(0.1, 10.0, 3);
        assert_eq!((g[0], g[2]), (0.1, 10.0));
        assert!((g[1] - 1.0).abs() < 1e-15);
    }
}
