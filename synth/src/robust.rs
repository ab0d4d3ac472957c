//! The launcher's closed loop as an uncertain-parameter model, ready for µ analysis.
//!
//! The uncertain parameters (defaults after the dispersions of the paper's Table 5-1):
//! - `p0`: the roll rate, P0 ± 10 deg/s about the model's value;
//! - `t`: the flight time, T ± 5 s (mass, inertia, thrust, dynamic pressure, Mach);
//! - `cna`: the aerodynamic coefficients, ±20 % (run 1);
//! - `omega`: the bending frequencies, −15 % (run 2);
//! - `zeta`: the bending damping, −20 % (run 3).
//!
//! P0 and T move the plant and, through the scheduling variables, the gain K(δP0, δt) as the
//! flight software would (it schedules on the measured roll rate and the clock). `omega` and
//! `zeta` only enter flexible models. The closed-loop state matrix A + B K C (roll-off filter
//! included) is sampled on NOLILA3D's trim and linearisation at the points of a quadratic fit
//! with bilinear cross terms ([`ParametricModel::fit_quadratic`]); how well that polynomial
//! reproduces the true closed loop away from the fit points is measured and reported
//! ([`RobustModel::fit_error`]), since the µ bounds are bounds for the polynomial model.

use analysis::crossing::{smallest_destabilising, CrossingSettings};
use analysis::freq::FrequencyEvaluator;
use analysis::mu::lower::SINGULARITY_TOL;
use analysis::mu::{check_destabilising, BlockStructure};
use analysis::uncertain::{Lft, ParametricModel, UncertainError, UncertainParameter};
use faer::{c64, Mat};
use models::lila3d::lila3d_of;
use models::{Kind, Trajectory, Vehicle};
use num_complex::Complex64;
use serde::Serialize;

use crate::gains::GainSchedule;
use crate::rmc::{analysed_plant, gain_matrix};

/// Singular values of each term below this fraction of its parameters' largest are dropped from
/// the LFT (see `ParametricModel::to_lft`). On the final table at (55 s, 20 deg/s) it leaves Δ
/// 26 rows (rigid) and 72 (flexible) after the exact reduction of [`RobustModel::lft`], from 155
/// and 433 untruncated. It was 1e-4 (23 and 59 rows, 3e-6 relative error in the closed-loop
/// matrix) until 2026-12-22: small in the matrix, but the slow drift pole's real part is 1e-4 of
/// ‖A‖, and that truncation moved its crossing by up to 20 % (rigid 15 s: k_max upper 2.1974
/// against 1.7590 at 1e-6 and the fitted model's sweep 1.80) and made one the fitted model does
/// not have (flexible 55 s: k_max upper 0.8502, the fitted model stable to 1.0 on a 9⁵ grid;
/// 1.1236 at 1e-6). At 1e-6 both sweeps agree at 15 and 55 s (docs/mu.md).
pub const DEFAULT_RANK_TOL: f64 = 1e-6;

/// Relative singular-value tolerance of the exact reduction of the LFT ([`Lft::reduced`]).
pub const LFT_REDUCTION_TOL: f64 = 1e-12;

/// Sizes of the uncertain parameters; `None` leaves one out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uncertainty {
    /// ± deg/s about the model's roll rate.
    pub p0_deg_s: Option<f64>,
    /// ± s about the model's flight time.
    pub t_s: Option<f64>,
    /// Relative range of the aerodynamic coefficients, e.g. (−0.2, 0.2).
    pub cna: Option<(f64, f64)>,
    /// Relative range of the bending frequencies, e.g. (−0.15, 0).
    pub omega: Option<(f64, f64)>,
    /// Relative range of the bending damping ratios, e.g. (−0.2, 0).
    pub zeta: Option<(f64, f64)>,
}

impl Default for Uncertainty {
    fn default() -> Self {
        Self {
            p0_deg_s: Some(10.0),
            t_s: Some(5.0),
            cna: Some((-0.2, 0.2)),
            omega: Some((-0.15, 0.0)),
            zeta: Some((-0.2, 0.0)),
        }
    }
}

impl Uncertainty {
    /// The parameters a model of `kind` carries, in their order, with their sizes: p0 and t as
    /// (−d, d), the relative ranges as given; omega and zeta only on flexible models.
    fn parameters(&self, kind: Kind) -> Vec<(Acts, (f64, f64))> {
        let symmetric = |d: Option<f64>| d.map(|d| (-d, d));
        let bending = kind.has_bending();
        [
            (Acts::P0, symmetric(self.p0_deg_s)),
            (Acts::T, symmetric(self.t_s)),
            (Acts::Cna, self.cna),
            (Acts::Omega, self.omega.filter(|_| bending)),
            (Acts::Zeta, self.zeta.filter(|_| bending)),
        ]
        .into_iter()
        .filter_map(|(a, size)| size.map(|s| (a, s)))
        .collect()
    }

    /// How many uncertain parameters [`RobustModel::build`] gives a model of `kind`.
    pub fn parameter_count(&self, kind: Kind) -> usize {
        self.parameters(kind).len()
    }
}

/// What a parameter acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Acts {
    P0,
    T,
    Cna,
    Omega,
    Zeta,
}

/// The closed loop of one model as a polynomial in the normalised parameters.
#[derive(Debug, Clone)]
pub struct RobustModel {
    pub t_s: f64,
    pub p0_deg_s: f64,
    pub kind: Kind,
    pub model: ParametricModel,
    nominal: Nominal,
}

/// The model's nominal point and what each parameter acts on.
#[derive(Debug, Clone)]
struct Nominal {
    t_s: f64,
    p0_deg_s: f64,
    kind: Kind,
    acts: Vec<Acts>,
}

impl Nominal {
    /// The true closed loop (re-trimmed and re-linearised) at normalised δ.
    fn sample(
        &self,
        vehicle: &Vehicle,
        trajectory: &Trajectory,
        gains: &GainSchedule,
        params: &[UncertainParameter],
        delta: &[f64],
    ) -> Result<Mat<f64>, RobustError> {
        let (mut t, mut p0, mut cna, mut om, mut ze) = (self.t_s, self.p0_deg_s, 1.0, 1.0, 1.0);
        for ((a, p), &d) in self.acts.iter().zip(params).zip(delta) {
            let v = p.value(d);
            match a {
                Acts::P0 => p0 = v,
                Acts::T => t = v,
                Acts::Cna => cna = v,
                Acts::Omega => om = v,
                Acts::Zeta => ze = v,
            }
        }
        closed_loop_at(vehicle, trajectory, gains, self.kind, t, p0, cna, om, ze).map_err(|message| {
            RobustError::Sample { t_s: self.t_s, p0_deg_s: self.p0_deg_s, delta: delta.to_vec(), message }
        })
    }
}

/// Why the uncertain closed loop could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RobustError {
    #[error("model T = {t_s} s, P0 = {p0_deg_s} deg/s at δ = {delta:?}: {message}")]
    Sample { t_s: f64, p0_deg_s: f64, delta: Vec<f64>, message: String },
    #[error(transparent)]
    Uncertain(#[from] UncertainError),
}

/// The closed-loop state matrix at physical parameter values.
#[allow(clippy::too_many_arguments)]
fn closed_loop_at(
    vehicle: &Vehicle,
    trajectory: &Trajectory,
    gains: &GainSchedule,
    kind: Kind,
    t_s: f64,
    p0_deg_s: f64,
    aero_scale: f64,
    omega_scale: f64,
    zeta_scale: f64,
) -> Result<Mat<f64>, String> {
    // the aeroelastic coupling takes the beam's shapes at the nominal modes; the scaled
    // frequencies and damping keep those shapes
    let mut model = models::lila3d::nolila3d_for(vehicle, t_s, kind).map_err(|e| e.to_string())?;
    for m in &mut model.modes {
        m.omega_rad_s *= omega_scale;
        m.damping_ratio *= zeta_scale;
    }
    model.aero_scale = aero_scale;
    let lila = lila3d_of(&model, trajectory, p0_deg_s, kind).map_err(|e| e.to_string())?;
    let plant = analysed_plant(gains, &lila);
    let k = gain_matrix(gains, p0_deg_s, t_s);
    Ok(&plant.a + &plant.b * &k * &plant.c)
}

impl RobustModel {
    /// Samples and fits the uncertain closed loop of `gains` at (T, P0).
    pub fn build(
        vehicle: &Vehicle,
        trajectory: &Trajectory,
        gains: &GainSchedule,
        kind: Kind,
        t_s: f64,
        p0_deg_s: f64,
        unc: &Uncertainty,
    ) -> Result<Self, RobustError> {
        let mut parameters = Vec::new();
        let mut acts = Vec::new();
        for (a, size) in unc.parameters(kind) {
            parameters.push(match a {
                Acts::P0 => UncertainParameter::new("p0", p0_deg_s, p0_deg_s - size.1, p0_deg_s + size.1)?,
                Acts::T => UncertainParameter::new("t", t_s, t_s - size.1, t_s + size.1)?,
                Acts::Cna => UncertainParameter::relative("cna", 1.0, size.0, size.1)?,
                Acts::Omega => UncertainParameter::relative("omega", 1.0, size.0, size.1)?,
                Acts::Zeta => UncertainParameter::relative("zeta", 1.0, size.0, size.1)?,
            });
            acts.push(a);
        }
        let nominal = Nominal { t_s, p0_deg_s, kind, acts };
        let zero = vec![0.0; parameters.len()];
        let n_states = nominal.sample(vehicle, trajectory, gains, &parameters, &zero)?.nrows();
        let params = parameters.clone();
        let model = ParametricModel::fit_quadratic(parameters, n_states, true, |delta| {
            nominal
                .sample(vehicle, trajectory, gains, &params, delta)
                .map_err(|e| UncertainError::Dimension(e.to_string()))
        })?;
        Ok(Self { t_s, p0_deg_s, kind, model, nominal })
    }

    /// The true closed loop at normalised δ (for checks of a worst case).
    pub fn true_closed_loop(
        &self,
        vehicle: &Vehicle,
        trajectory: &Trajectory,
        gains: &GainSchedule,
        delta: &[f64],
    ) -> Result<Mat<f64>, RobustError> {
        self.nominal.sample(vehicle, trajectory, gains, &self.model.parameters, delta)
    }

    /// The largest real part (rad/s) of the true closed loop's poles at normalised δ: the
    /// model re-trimmed and re-linearised there, the gain law evaluated exactly. A failed or
    /// non-finite eigenvalue computation is an error naming δ.
    pub fn true_abscissa(
        &self,
        vehicle: &Vehicle,
        trajectory: &Trajectory,
        gains: &GainSchedule,
        delta: &[f64],
    ) -> Result<f64, RobustError> {
        let a = self.true_closed_loop(vehicle, trajectory, gains, delta)?;
        let fail = |message: String| RobustError::Sample {
            t_s: self.t_s,
            p0_deg_s: self.p0_deg_s,
            delta: delta.to_vec(),
            message,
        };
        let top = largest_real_part(&a).map_err(|e| fail(format!("true closed-loop eigenvalues: {e}")))?;
        if top.is_finite() {
            Ok(top)
        } else {
            Err(fail(format!("true closed-loop eigenvalues: largest real part {top}")))
        }
    }

    /// [`CornerCheck`] of the true closed loop at the corners of the box of size `size` (box
    /// units): a failed model or eigenvalue computation at a corner is counted out and named.
    pub fn true_corners(
        &self,
        vehicle: &Vehicle,
        trajectory: &Trajectory,
        gains: &GainSchedule,
        size: f64,
    ) -> CornerCheck {
        check_corners(self.model.parameters.len(), size, |d| {
            self.true_abscissa(vehicle, trajectory, gains, d).map_err(|e| e.to_string())
        })
    }

    /// Largest relative error ‖A_fit(δ) − A_true(δ)‖/‖A_true(δ)‖ over the box's corners and
    /// `extra` deterministic interior points.
    pub fn fit_error(
        &self,
        vehicle: &Vehicle,
        trajectory: &Trajectory,
        gains: &GainSchedule,
        extra: usize,
    ) -> Result<f64, RobustError> {
        let q = self.model.parameters.len();
        let mut points: Vec<Vec<f64>> = (0..(1usize << q))
            .map(|bits| (0..q).map(|i| if bits >> i & 1 == 1 { 1.0 } else { -1.0 }).collect())
            .collect();
        // Interior points on a low-discrepancy (Halton-like) sequence.
        let primes = [2u32, 3, 5, 7, 11, 13];
        for k in 1..=extra {
            points.push(
                (0..q)
                    .map(|i| {
                        let (mut f, mut r, mut n, b) = (1.0, 0.0, k as u32, primes[i % primes.len()]);
                        while n > 0 {
                            f /= b as f64;
                            r += f * (n % b) as f64;
                            n /= b;
                        }
                        2.0 * r - 1.0
                    })
                    .collect(),
            );
        }
        let mut worst = 0.0_f64;
        for d in &points {
            let truth = self.true_closed_loop(vehicle, trajectory, gains, d)?;
            let fit = self.model.eval(d);
            worst = worst.max((&fit - &truth).norm_l2() / truth.norm_l2());
        }
        Ok(worst)
    }

    /// k_max of the fitted model by brute force (see [`brute_force_k_max`]).
    pub fn brute_force_k_max(&self, k_box: f64, per_axis: usize) -> Option<(f64, Vec<f64>)> {
        brute_force_k_max(|d| Some(self.model.eval(d)), self.model.parameters.len(), k_box, per_axis)
    }

    /// The LFT of the fitted model, each term truncated to the singular values above
    /// `rank_tol`·‖A₀‖ (see [`ParametricModel::to_lft`]), then each block of Δ cut to its
    /// reachable and observable part ([`Lft::reduced`], exact to rounding): the terms share
    /// the rows of the dynamics they move, and the term-by-term LFT repeats them.
    pub fn lft(&self, rank_tol: f64) -> Result<Lft, RobustError> {
        Ok(self.model.to_lft(rank_tol)?.reduced(LFT_REDUCTION_TOL)?)
    }

    /// The worst case of a margin of `lft` (normalised δ, one per parameter) checked on the
    /// fitted model. The LFT closed at its destabilising δ has a pole on the axis by
    /// construction; the fitted polynomial differs from it by the LFT's truncation, and a
    /// pole can be sensitive enough for the crossing to be the truncation's, not the model's.
    pub fn check_worst_case(&self, lft: &Lft, delta: &[f64]) -> Result<WorstCaseCheck, RobustError> {
        let q = self.model.parameters.len();
        if delta.len() != q || delta.iter().any(|d| !d.is_finite()) {
            return Err(RobustError::Sample {
                t_s: self.t_s,
                p0_deg_s: self.p0_deg_s,
                delta: delta.to_vec(),
                message: format!("a worst case needs {q} finite normalised parameters"),
            });
        }
        let abscissa = |a: &Mat<f64>| -> Result<f64, RobustError> {
            largest_real_part(a).map_err(|e| RobustError::Sample {
                t_s: self.t_s,
                p0_deg_s: self.p0_deg_s,
                delta: delta.to_vec(),
                message: format!("eigenvalues of the closed loop at the worst case: {e}"),
            })
        };
        let closed = lft.close(delta)?;
        let n = lft.n_states;
        let abscissa_lft_rad_s = abscissa(&Mat::from_fn(n, n, |i, j| closed[(i, j)]))?;
        let abscissa_fit_rad_s = abscissa(&self.model.eval(delta))?;
        Ok(WorstCaseCheck {
            abscissa_lft_rad_s,
            abscissa_fit_rad_s,
            confirmed: abscissa_fit_rad_s >= -WORST_CASE_CONFIRM_RAD_S,
            abscissa_true_rad_s: None,
            true_unavailable: None,
        })
    }
}

/// The largest real part of the eigenvalues of `a` (rad/s for a state matrix); the eigenvalue
/// solver's failure as text.
fn largest_real_part(a: &Mat<f64>) -> Result<f64, String> {
    let ev = a.eigenvalues().map_err(|e| format!("{e:?}"))?;
    Ok(ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max))
}

/// How far from the imaginary axis (rad/s) the fitted model's nearest pole may sit at the LFT's
/// worst case for the crossing to count as the model's: a pole at −1e-3 rad/s decays by 10 %
/// over a whole flight (110 s), indistinguishable from one on the axis for the autopilot.
pub const WORST_CASE_CONFIRM_RAD_S: f64 = 1e-3;

/// [`RobustModel::check_worst_case`]: the largest real part of the closed-loop poles at the
/// worst case, of the LFT and of the fitted model, and (filled by the caller that has the
/// vehicle, [`RobustModel::true_abscissa`]) of the true closed loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorstCaseCheck {
    pub abscissa_lft_rad_s: f64,
    pub abscissa_fit_rad_s: f64,
    /// The fitted model's pole is within [`WORST_CASE_CONFIRM_RAD_S`] of the axis (or beyond).
    pub confirmed: bool,
    /// The true closed loop (re-trimmed, gain law exact) at the worst case: how far the fit
    /// and the truncation together moved the boundary. None where it cannot be computed.
    pub abscissa_true_rad_s: Option<f64>,
    /// Why `abscissa_true_rad_s` is None.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub true_unavailable: Option<String>,
}

/// k_max by brute force: the smallest ‖δ‖∞ over a grid of `per_axis` points per parameter on
/// [−k_box, k_box]^q (interior included: an unstable region can be an island) at which the state
/// matrix `a_of(δ)` has an eigenvalue with Re ≥ 0 (or is not defined: None from `a_of`); None if
/// no grid point is unstable. Resolution 2 k_box / (per_axis − 1) per axis.
pub fn brute_force_k_max(
    a_of: impl Fn(&[f64]) -> Option<Mat<f64>>,
    q: usize,
    k_box: f64,
    per_axis: usize,
) -> Option<(f64, Vec<f64>)> {
    let per_axis = per_axis.max(2);
    let total = per_axis.pow(q as u32);
    let mut best: Option<(f64, Vec<f64>)> = None;
    for idx in 0..total {
        let mut rest = idx;
        let delta: Vec<f64> = (0..q)
            .map(|_| {
                let i = rest % per_axis;
                rest /= per_axis;
                -k_box + 2.0 * k_box * i as f64 / (per_axis - 1) as f64
            })
            .collect();
        let size = delta.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
        if best.as_ref().is_some_and(|(b, _)| size >= *b) {
            continue;
        }
        let unstable = match a_of(&delta) {
            Some(a) => a.eigenvalues().map(|ev| ev.iter().any(|e| e.re >= 0.0)).unwrap_or(true),
            None => true,
        };
        if unstable {
            best = Some((size, delta));
        }
    }
    best
}

/// k_max of an LFT's state matrix by brute force ([`brute_force_k_max`]): the model the µ
/// bounds of `synth mu` are about, where the fitted model differs from it by the truncation.
pub fn brute_force_k_max_lft(lft: &Lft, k_box: f64, per_axis: usize) -> Option<(f64, Vec<f64>)> {
    let n = lft.n_states;
    let a_of = |d: &[f64]| lft.close(d).ok().map(|m| Mat::from_fn(n, n, |i, j| m[(i, j)]));
    brute_force_k_max(a_of, lft.parameters.len(), k_box, per_axis)
}

/// The real-µ criterion of the (Mu-µ) iteration (Figure 4-5, step B.1) on one rigid model: the
/// smallest parameter perturbation, in units of the uncertainty box, that puts a closed-loop
/// pole on the imaginary axis.
#[derive(Debug, Clone, Serialize)]
pub struct MuCriterion {
    /// Upper bound of k_max (None: no crossing found up to `k_box`): a destabilising δ exists
    /// at ‖δ‖∞ = k_max_upper, so 1/k_max_upper is a lower bound of real µ.
    pub k_max_upper: Option<f64>,
    /// How far the search looked, in units of the box.
    pub k_box: f64,
    /// Where the destabilised pole crosses the axis, rad/s.
    pub omega_rad_s: Option<f64>,
    /// The destabilising normalised parameters (order of `parameters`).
    pub worst_delta: Vec<f64>,
    pub parameters: Vec<String>,
    /// The nominal closed-loop pole the perturbation carries onto the axis, [re, im] (im ≥ 0):
    /// the critical triplet's eigenvalue.
    pub critical_pole: Option<[f64; 2]>,
    /// σ_min(I − M(jω)Δ)/(1 + σ̄(M)σ̄(Δ)) of the LFT at the crossing: the µ certificate.
    pub singularity_residual: Option<f64>,
    /// The pole of the true closed loop at `worst_delta` nearest the crossing, [re, im]: the
    /// model re-trimmed and re-linearised there and the gain law evaluated exactly, not the
    /// quadratic fit the search ran on. On the axis when the fit holds at the crossing; its real
    /// part says how far the fit, which cannot follow the gain law's kinks (the schedule's clamps,
    /// the mirror at P0 = 0) and is extrapolated beyond the box, moved the boundary.
    pub true_pole_at_worst: Option<[f64; 2]>,
    /// Why there is no `true_pole_at_worst` for a crossing, or why the ray of `k_true_on_ray`
    /// stops short of `k_box`: the true model or its eigenvalues cannot be computed there (a
    /// flight time or roll rate outside the vehicle's data, the search having looked up to three
    /// boxes out).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub true_pole_unavailable: Option<String>,
    /// Along the ray of `worst_delta`, the smallest size ‖δ‖∞ at which the true closed loop
    /// (re-trimmed, re-linearised, the gain law evaluated exactly with its clamps and mirror)
    /// has a pole on the axis; None when it stays stable up to `true_ray_checked_to`. A point
    /// of the true system, so an upper bound of its k_max when the fit has missed a kink.
    pub k_true_on_ray: Option<f64>,
    /// How far along that ray the true closed loop was followed, in units of the box: to its
    /// crossing, to `k_box`, or less where the true model or its eigenvalues cannot be
    /// computed (reason in `true_pole_unavailable`; a crossing found before that is kept).
    pub true_ray_checked_to: f64,
    /// The true closed loop at the corners of the required box, whatever the fit found.
    pub corners: CornerCheck,
    /// Closed-loop eigenvalue computations the search spent.
    pub evaluations: usize,
}

/// The true closed loop (re-trimmed, re-linearised, the gain law evaluated exactly) at the 2^q
/// corners of the box of size `size` (‖δ‖∞ = size, the required k_max): the classic vertex
/// check, independent of the fit, so that a box the fit passes, or where it finds no crossing
/// at all, is still seen on the true system at the points where a real-parameter box is most
/// often worst. Corners are not the only candidates (an interior or edge point can be worse):
/// this adds 2^q points of the truth to the fitted search, it does not replace it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CornerCheck {
    /// The size of the box whose corners were checked, in units of the uncertainty box.
    pub size: f64,
    /// Corners whose true closed loop was computed, of `of` (2^q).
    pub computed: usize,
    pub of: usize,
    /// The largest real part of the true closed loop's poles over the computed corners, rad/s,
    /// and that corner (normalised δ).
    pub abscissa_rad_s: Option<f64>,
    pub worst_corner: Vec<f64>,
    /// The smallest size, over the rays of the unstable corners, at which the true closed loop
    /// has a pole on the axis (scan and bisection as on the worst-case ray); None when every
    /// computed corner is stable. An upper bound of the true k_max.
    pub k_true: Option<f64>,
    /// Why a corner or a corner's ray could not be computed (the first reason).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unavailable: Option<String>,
}

/// [`CornerCheck`] of the box of size `size` in `q` normalised parameters, `abscissa` the true
/// closed loop's largest real part at δ.
fn check_corners(q: usize, size: f64, mut abscissa: impl FnMut(&[f64]) -> Result<f64, String>) -> CornerCheck {
    let of = 1usize << q;
    let corner = |bits: usize| (0..q).map(|i| if bits >> i & 1 == 1 { size } else { -size }).collect::<Vec<f64>>();
    let mut check = CornerCheck {
        size,
        computed: 0,
        of,
        abscissa_rad_s: None,
        worst_corner: Vec::new(),
        k_true: None,
        unavailable: None,
    };
    let mut unstable = Vec::new();
    for bits in 0..of {
        let d = corner(bits);
        match abscissa(&d) {
            Ok(re) => {
                check.computed += 1;
                if check.abscissa_rad_s.is_none_or(|top| re > top) {
                    check.abscissa_rad_s = Some(re);
                    check.worst_corner = d.clone();
                }
                if re >= 0.0 {
                    unstable.push(d);
                }
            }
            Err(e) => {
                check.unavailable.get_or_insert(format!("corner {d:?}: {e}"));
            }
        }
    }
    for d in unstable {
        let dir: Vec<f64> = d.iter().map(|x| x / size).collect();
        let (k, _, why) = first_crossing_on_ray(&dir, size, &mut abscissa);
        if let Some(e) = why {
            check.unavailable.get_or_insert(format!("the ray of corner {d:?}: {e}"));
        }
        if let Some(k) = k {
            check.k_true = Some(check.k_true.map_or(k, |best: f64| best.min(k)));
        }
    }
    check
}

impl MuCriterion {
    /// The k_max the iteration and the specification judge: the smallest of the fitted model's
    /// crossing, the true closed loop's on the same ray and the true closed loop's on the rays
    /// of the required box's unstable corners, so that neither a fit that misses a kink of the
    /// gain law nor a truncation can pass a table the true loop fails there.
    pub fn judged_k_max(&self) -> Option<f64> {
        [self.k_max_upper, self.k_true_on_ray, self.corners.k_true].into_iter().flatten().reduce(f64::min)
    }
}

/// Points of the coarse scan of the true closed loop along the worst-case ray before the
/// first unstable one is bisected. An unstable stretch shorter than the spacing (k_box / 24,
/// 0.125 boxes at the default k_box of 3) lying between two stable scan points is missed.
const TRUE_RAY_SCAN: usize = 24;

/// The first size s ∈ (0, s_max] along the unit-∞-norm direction `dir` at which `abscissa`
/// (the true closed loop's largest real part, rad/s) reaches 0, to 1e-4 relative: a scan of
/// [`TRUE_RAY_SCAN`] points then bisection. Returns (crossing, checked_to, why it stopped short).
fn first_crossing_on_ray(
    dir: &[f64],
    s_max: f64,
    mut abscissa: impl FnMut(&[f64]) -> Result<f64, String>,
) -> (Option<f64>, f64, Option<String>) {
    let at = |s: f64| dir.iter().map(|d| s * d).collect::<Vec<f64>>();
    let mut stable_to = 0.0;
    for i in 1..=TRUE_RAY_SCAN {
        let s = s_max * i as f64 / TRUE_RAY_SCAN as f64;
        match abscissa(&at(s)) {
            Ok(re) if re < 0.0 => stable_to = s,
            Ok(_) => {
                let (mut lo, mut hi) = (stable_to, s);
                while hi - lo > 1e-4 * hi {
                    let mid = 0.5 * (lo + hi);
                    match abscissa(&at(mid)) {
                        Ok(re) if re < 0.0 => lo = mid,
                        Ok(_) => hi = mid,
                        // `hi` is still a destabilising point of the true loop: keep it as
                        // the bound and say why it was not narrowed
                        Err(e) => return (Some(hi), lo, Some(e)),
                    }
                }
                return (Some(hi), hi, None);
            }
            Err(e) => return (None, stable_to, Some(e)),
        }
    }
    (None, s_max, None)
}

/// The sizes of the uncertainty box of the rigid µ criterion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustnessSpec {
    /// Required k_max: 1 asks the whole box to be stable.
    pub min_k_max: f64,
    /// ± deg/s about each model's roll rate.
    #[serde(default = "default_p0")]
    pub p0_deg_s: f64,
    /// ± s about each model's flight time.
    #[serde(default = "default_t")]
    pub t_s: f64,
    /// ± fraction of the aerodynamic coefficients.
    #[serde(default = "default_cna")]
    pub cna: f64,
}

fn default_p0() -> f64 {
    10.0
}
fn default_t() -> f64 {
    5.0
}
fn default_cna() -> f64 {
    0.2
}

impl RobustnessSpec {
    /// The first key whose value cannot be used, with the value.
    pub fn check(&self) -> Result<(), (&'static str, f64)> {
        for (key, v) in
            [("min_k_max", self.min_k_max), ("p0_deg_s", self.p0_deg_s), ("t_s", self.t_s), ("cna", self.cna)]
        {
            if !(v.is_finite() && v > 0.0) {
                return Err((key, v));
            }
        }
        if self.cna >= 1.0 {
            return Err(("cna", self.cna));
        }
        Ok(())
    }

    fn uncertainty(&self) -> Uncertainty {
        Uncertainty {
            p0_deg_s: Some(self.p0_deg_s),
            t_s: Some(self.t_s),
            cna: Some((-self.cna, self.cna)),
            omega: None,
            zeta: None,
        }
    }
}

/// How far beyond the required k_max the search looks, so that the margin is reported and not
/// only passed or failed.
pub const MU_SEARCH_FACTOR: f64 = 3.0;

/// The real-µ criterion of `gains` on the rigid model at (T, P0), its closed loop nominally
/// stable: [`analysis::crossing::smallest_destabilising`] on the LFT of the fitted closed loop,
/// certified as a µ lower bound at the crossing frequency, and the crossing pole followed back
/// to the nominal closed loop.
pub fn mu_criterion(
    vehicle: &Vehicle,
    trajectory: &Trajectory,
    gains: &GainSchedule,
    t_s: f64,
    p0_deg_s: f64,
    spec: &RobustnessSpec,
) -> Result<MuCriterion, MuCriterionError> {
    let ctx = |message: String| MuCriterionError { t_s, p0_deg_s, message };
    let rm = RobustModel::build(vehicle, trajectory, gains, Kind::Rigid, t_s, p0_deg_s, &spec.uncertainty())
        .map_err(|e| ctx(e.to_string()))?;
    let q = rm.model.parameters.len();
    let parameters = rm.model.parameters.iter().map(|p| p.name.clone()).collect();
    let k_box = MU_SEARCH_FACTOR * spec.min_k_max;
    let settings = CrossingSettings { k_box, ..CrossingSettings::default() };
    // The search runs on the fitted polynomial itself, and the certificate on its exact
    // (untruncated) LFT: a truncation at 1e-4 (`synth mu`'s default until 2026-12-22) moves
    // the slow drift pole's stability boundary by about 10 % (measured at 55 s, 20 deg/s).
    let eval = |d: &[f64]| -> Result<Mat<f64>, String> { Ok(rm.model.eval(d)) };
    let search = smallest_destabilising(&eval, q, &settings).map_err(|e| ctx(e.to_string()))?;
    let evaluations = search.evaluations;
    let corners = rm.true_corners(vehicle, trajectory, gains, spec.min_k_max);
    let Some(found) = search.crossing else {
        return Ok(MuCriterion {
            k_max_upper: None,
            k_box,
            omega_rad_s: None,
            worst_delta: Vec::new(),
            parameters,
            critical_pole: None,
            singularity_residual: None,
            true_pole_at_worst: None,
            true_pole_unavailable: None,
            k_true_on_ray: None,
            true_ray_checked_to: 0.0,
            corners,
            evaluations,
        });
    };
    // The µ certificate: I − M(jω)Δ(δ*) singular for the LFT's M.
    let lft = rm.lft(0.0).map_err(|e| ctx(e.to_string()))?;
    let sys = lft.stability_system().map_err(|e| ctx(e.to_string()))?;
    let blocks = BlockStructure::from_mussv(&lft.mussv_blocks()).map_err(|e| ctx(e.to_string()))?;
    let m = FrequencyEvaluator::new(&sys)
        .and_then(|f| f.eval_checked(found.omega_rad_s))
        .map_err(|e| ctx(e.to_string()))?;
    let d = lft.delta_matrix(&found.delta);
    let delta = Mat::from_fn(d.nrows(), d.ncols(), |i, j| c64::new(d[(i, j)], 0.0));
    let (_, residual) = check_destabilising(m.as_ref(), &blocks, delta.as_ref()).map_err(|e| ctx(e.to_string()))?;
    if residual > SINGULARITY_TOL {
        return Err(ctx(format!(
            "the crossing at δ = {:?} (ω = {:.4} rad/s) does not certify as a µ lower bound: σ_min(I − MΔ) residual {residual:.1e} > {SINGULARITY_TOL:.0e}",
            found.delta, found.omega_rad_s
        )));
    }
    // Follow the crossing eigenvalue back to δ = 0 along the ray, nearest-neighbour in small steps.
    let mut pole = Complex64::new(0.0, found.omega_rad_s);
    for i in (0..64).rev() {
        let s = i as f64 / 64.0;
        let a = rm.model.eval(&found.delta.iter().map(|x| s * x).collect::<Vec<_>>());
        let ev = a.eigenvalues().map_err(|e| ctx(format!("closed-loop eigenvalues: {e:?}")))?;
        pole = ev
            .iter()
            .map(|z| Complex64::new(z.re, z.im.abs()))
            .min_by(|x, y| (x - pole).norm().total_cmp(&(y - pole).norm()))
            .expect("eigenvalues");
    }
    // The true closed loop at the worst case: how well the fit placed the boundary there.
    let axis = Complex64::new(0.0, found.omega_rad_s);
    let (true_pole_at_worst, true_pole_unavailable) =
        match rm.true_closed_loop(vehicle, trajectory, gains, &found.delta) {
            Ok(truth) => {
                let p = truth
                    .eigenvalues()
                    .map_err(|e| ctx(format!("true closed-loop eigenvalues at the worst case: {e:?}")))?
                    .iter()
                    .map(|z| Complex64::new(z.re, z.im.abs()))
                    .min_by(|x, y| (x - axis).norm().total_cmp(&(y - axis).norm()))
                    .expect("eigenvalues");
                (Some([p.re, p.im]), None)
            }
            Err(e) => (None, Some(e.to_string())),
        };
    // The true closed loop along the same ray, out to the search's box.
    let dir: Vec<f64> = found.delta.iter().map(|d| d / found.k).collect();
    let (k_true_on_ray, true_ray_checked_to, stopped) = first_crossing_on_ray(&dir, k_box, |d| {
        rm.true_abscissa(vehicle, trajectory, gains, d).map_err(|e| e.to_string())
    });
    let true_pole_unavailable = true_pole_unavailable.or(stopped.map(|e| format!("along the worst-case ray: {e}")));
    Ok(MuCriterion {
        k_max_upper: Some(found.k),
        k_box,
        omega_rad_s: Some(found.omega_rad_s),
        worst_delta: found.delta,
        parameters,
        critical_pole: Some([pole.re, pole.im]),
        singularity_residual: Some(residual),
        true_pole_at_worst,
        true_pole_unavailable,
        k_true_on_ray,
        true_ray_checked_to,
        corners,
        evaluations,
    })
}

/// The µ criterion of one model could not be computed.
#[derive(Debug, thiserror::Error)]
#[error("real-µ criterion on the model at T = {t_s} s, P0 = {p0_deg_s} deg/s: {message}")]
pub struct MuCriterionError {
    pub t_s: f64,
    pub p0_deg_s: f64,
    pub message: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn final_gains() -> GainSchedule {
        // The bundled Step 3 design, designed afresh (as `synth rmc` does).
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let path = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../gains/final.toml"));
        let design = crate::design_file::Design::from_file(&path, (0.0, 110.0)).unwrap();
        crate::rmc::run(&design, &v, &tr).unwrap().gains
    }

    /// The polynomial reproduces the true (re-trimmed, re-linearised) closed loop: exactly at
    /// the fit points, and within a few per cent at the box's corners and inside it.
    #[test]
    fn fitted_closed_loop_follows_the_true_one() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let gains = final_gains();
        for kind in [Kind::Rigid, Kind::Flexible] {
            let rm = RobustModel::build(&v, &tr, &gains, kind, 55.0, 20.0, &Uncertainty::default()).unwrap();
            let q = rm.model.parameters.len();
            assert_eq!(q, if kind == Kind::Rigid { 3 } else { 5 });
            // at a fit point
            let mut d = vec![0.0; q];
            d[0] = 1.0;
            let truth = rm.true_closed_loop(&v, &tr, &gains, &d).unwrap();
            assert!((&rm.model.eval(&d) - &truth).norm_l2() <= 1e-10 * truth.norm_l2());
            let err = rm.fit_error(&v, &tr, &gains, 8).unwrap();
            println!("{kind:?}: {q} parameters, {} terms, worst fit error {err:e}", rm.model.terms.len());
            assert!(err < 0.02, "{kind:?}: fit error {err:e}");
            let lft = rm.lft(DEFAULT_RANK_TOL).unwrap();
            let mut worst = 0.0_f64;
            for d in [vec![0.3; q], vec![1.0; q], vec![-1.0; q]] {
                let back = lft.close(&d).unwrap();
                worst = worst.max((&back - &rm.model.eval(&d)).norm_l2() / back.norm_l2());
            }
            println!("{kind:?}: Δ blocks {:?}, truncation error {worst:e}", lft.mussv_blocks());
            assert!(worst < 1e-4, "{kind:?}: truncation error {worst:e}");
        }
    }

    /// The µ criterion of the iteration: a certified boundary point whose size agrees with a
    /// brute-force sweep of the whole box (interior included) of the same fitted model, and
    /// whose parameters put a pole of the true (re-trimmed, re-linearised) closed loop close to
    /// the axis, within the fit's accuracy.
    #[test]
    fn mu_criterion_agrees_with_a_brute_force_sweep_and_the_true_plant() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let gains = final_gains();
        let spec = RobustnessSpec { min_k_max: 1.0, p0_deg_s: 10.0, t_s: 5.0, cna: 0.2 };
        for (t, p0) in [(55.0, 20.0), (75.0, -30.0)] {
            let mu = mu_criterion(&v, &tr, &gains, t, p0, &spec).unwrap();
            let k = mu.k_max_upper.expect("a crossing within 3 boxes");
            assert!(mu.singularity_residual.unwrap() <= SINGULARITY_TOL);
            let rm = RobustModel::build(&v, &tr, &gains, Kind::Rigid, t, p0, &spec.uncertainty()).unwrap();
            let (per_axis, k_box) = (41, 3.0);
            let step = 2.0 * k_box / (per_axis - 1) as f64;
            let (brute, at) = rm.brute_force_k_max(k_box, per_axis).expect("the sweep finds instability");
            println!(
                "({t} s, {p0} deg/s): search {k:.4} at ω = {:?} ({} evaluations), sweep {brute:.4} at {at:?}",
                mu.omega_rad_s, mu.evaluations
            );
            assert!(k <= brute + 1e-9, "the search missed the sweep's point: {k} > {brute}");
            assert!(k >= brute - step, "below the sweep's resolution: {k} < {brute} − {step}");
            let fitted = rm.model.eval(&mu.worst_delta).eigenvalues().unwrap();
            let closest = fitted.iter().map(|z| z.re.abs()).fold(f64::INFINITY, f64::min);
            assert!(closest < 1e-9, "fitted model at δ*: nearest pole {closest:e} from the axis");
            let truth = rm.true_closed_loop(&v, &tr, &gains, &mu.worst_delta).unwrap().eigenvalues().unwrap();
            let w = mu.omega_rad_s.unwrap();
            // the pole whose frequency is nearest the critical one
            let nearest = |poles: &[Complex64]| {
                *poles.iter().min_by(|a, b| (a.im.abs() - w).abs().total_cmp(&(b.im.abs() - w).abs())).unwrap()
            };
            let near = nearest(&truth);
            // the same pole of the true plant at δ = 0: δ* must have carried it most of the way
            let nominal =
                rm.true_closed_loop(&v, &tr, &gains, &vec![0.0; mu.worst_delta.len()]).unwrap().eigenvalues().unwrap();
            let near0 = nearest(&nominal);
            println!("  true plant at δ*: pole {near:?}; at δ = 0: {near0:?}");
            // measured: 4.8e-4 rad/s from the axis at (55 s, 20 deg/s), against 0.035 at δ = 0;
            // 4.8e-5 against 0.0033 at (75 s, −30 deg/s)
            assert!(near.re.abs() < 1e-3 && (near.im.abs() - w).abs() < 0.05, "true plant at δ*: {near:?}");
            // and the criterion reports that pole itself (analysis.json's `true_pole_at_worst`)
            let [re, im] = mu.true_pole_at_worst.expect("a crossing has its true pole");
            assert!(re.abs() < 1e-3 && (im - w).abs() < 0.05, "reported true pole [{re}, {im}]");
            assert!(near.re.abs() < 0.1 * near0.re.abs(), "true plant: {near:?} at δ*, {near0:?} at δ = 0");
            // the true loop along the same ray crosses where the fit does, to the fit's accuracy,
            // and the criterion judges the smaller of the two
            let kt = mu.k_true_on_ray.expect("the true loop crosses on the ray");
            println!("  true closed loop on the ray: crossing at {kt:.4} (fit {k:.4})");
            assert!((kt - k).abs() < 0.05 * k, "true crossing {kt} against the fit's {k}");
            assert_eq!(mu.judged_k_max(), Some(k.min(kt)));
            assert_eq!(mu.true_ray_checked_to, kt);
            let truth_at = |s: f64| {
                let d: Vec<f64> = mu.worst_delta.iter().map(|x| s / k * x).collect();
                rm.true_closed_loop(&v, &tr, &gains, &d).unwrap().eigenvalues().unwrap()
            };
            let top = |ev: Vec<Complex64>| ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
            assert!(top(truth_at(0.999 * kt)) < 0.0 && top(truth_at(1.001 * kt)) > 0.0);
            // the true loop at the required box's eight corners, recomputed here
            let c = &mu.corners;
            let tops: Vec<f64> = (0..8)
                .map(|bits| {
                    let d: Vec<f64> = (0..3).map(|i| if bits >> i & 1 == 1 { 1.0 } else { -1.0 }).collect();
                    top(rm.true_closed_loop(&v, &tr, &gains, &d).unwrap().eigenvalues().unwrap())
                })
                .collect();
            println!("  true closed loop at the box's corners: {tops:?}; reported {c:?}");
            assert_eq!((c.computed, c.of, c.size), (8, 8, 1.0));
            assert_eq!(c.abscissa_rad_s, Some(tops.iter().copied().fold(f64::NEG_INFINITY, f64::max)));
            assert_eq!(c.k_true.is_some(), tops.iter().any(|&re| re >= 0.0));
            assert!(mu.judged_k_max().unwrap() <= c.k_true.unwrap_or(f64::INFINITY));
        }
    }

    /// The scan and bisection along a ray, on an abscissa known in closed form:
    /// re(δ) = ‖δ‖² − 0.25 on the direction (1, −0.5) crosses at s = 0.5 / √1.25.
    #[test]
    fn the_first_crossing_on_a_ray_is_found_and_a_failure_stops_the_scan() {
        let dir = [1.0, -0.5];
        let quadratic = |d: &[f64]| Ok(d.iter().map(|x| x * x).sum::<f64>() - 0.25);
        let (k, to, why) = first_crossing_on_ray(&dir, 3.0, quadratic);
        let exact = 0.5 / 1.25_f64.sqrt();
        let k = k.expect("a crossing");
        assert!(k >= exact && k - exact <= 1e-4 * k, "{k} against {exact}");
        assert_eq!((to, why), (k, None));
        // the first of two crossings, an unstable island beyond a stable gap
        let island = |d: &[f64]| Ok(if (1.0..1.2).contains(&d[0]) || d[0] > 2.0 { 1.0 } else { -1.0 });
        let (k, _, _) = first_crossing_on_ray(&dir, 3.0, island);
        assert!((k.unwrap() - 1.0).abs() <= 1e-4, "{k:?}");
        // stable throughout: checked to the end
        assert_eq!(first_crossing_on_ray(&dir, 3.0, |_| Ok(-1.0)), (None, 3.0, None));
        // a model that cannot be built beyond 1.3: stable to the last built point, and why
        let partial = |d: &[f64]| if d[0] > 1.3 { Err("T outside the data".to_string()) } else { Ok(-1.0) };
        let (k, to, why) = first_crossing_on_ray(&dir, 3.0, partial);
        assert_eq!((k, to), (None, 1.25));
        assert_eq!(why.as_deref(), Some("T outside the data"));
        // a failure inside the bisection keeps the unstable point found, and says why
        let gap = |d: &[f64]| match d[0] {
            x if x >= 1.0 => Ok(1.0),
            x if x > 0.9 => Err("no convergence".to_string()),
            _ => Ok(-1.0),
        };
        let (k, to, why) = first_crossing_on_ray(&dir, 3.0, gap);
        assert_eq!((k, why.as_deref()), (Some(1.0), Some("no convergence")));
        assert!((0.875..=0.9).contains(&to), "{to}");
    }

    /// The corner check on an abscissa known in closed form: re(δ) = δ₀ + δ₁ − 1.5 is unstable
    /// at the corner (1, 1) of the unit box only, and crosses on its ray at s = 0.75.
    #[test]
    fn the_corner_check_finds_the_unstable_corner_and_its_crossing() {
        let plane = |d: &[f64]| Ok(d[0] + d[1] - 1.5);
        let c = check_corners(2, 1.0, plane);
        assert_eq!((c.computed, c.of, c.worst_corner.as_slice()), (4, 4, &[1.0, 1.0][..]));
        assert_eq!(c.abscissa_rad_s, Some(0.5));
        let k = c.k_true.expect("the corner (1, 1) is unstable");
        assert!(k >= 0.75 && k - 0.75 <= 1e-4 * k, "{k}");
        assert_eq!(c.unavailable, None);
        // a smaller box is stable at its corners: no crossing, the largest real part reported
        let c = check_corners(2, 0.5, plane);
        assert_eq!((c.k_true, c.abscissa_rad_s), (None, Some(-0.5)));
        // two unstable corners: the nearer crossing is kept
        let tilted = |d: &[f64]| Ok((d[0] + d[1] - 1.5).max(-d[0] + d[1] - 0.5));
        let c = check_corners(2, 1.0, tilted);
        let k = c.k_true.unwrap();
        assert!(k >= 0.25 && k - 0.25 <= 1e-4 * k, "{k}: the ray (−1, 1) crosses at 0.25, (1, 1) at 0.75");
        assert_eq!((c.abscissa_rad_s, c.worst_corner.as_slice()), (Some(1.5), &[-1.0, 1.0][..]));
        // a corner that cannot be computed is counted out and named; the others still judged
        let partial =
            |d: &[f64]| if d[0] < 0.0 && d[1] < 0.0 { Err("T outside the data".to_string()) } else { plane(d) };
        let c = check_corners(2, 1.0, partial);
        assert_eq!(c.computed, 3);
        assert!(c.unavailable.as_deref().unwrap().contains("[-1.0, -1.0]: T outside the data"), "{:?}", c.unavailable);
        assert!(c.k_true.is_some());
        // and the criterion judges the smallest of the three crossings
        let mut mu = MuCriterion {
            k_max_upper: Some(1.2),
            k_box: 3.0,
            omega_rad_s: Some(0.5),
            worst_delta: vec![1.2, -1.2],
            parameters: vec!["p0".into(), "t".into()],
            critical_pole: None,
            singularity_residual: None,
            true_pole_at_worst: None,
            true_pole_unavailable: None,
            k_true_on_ray: Some(1.1),
            true_ray_checked_to: 1.1,
            corners: c,
            evaluations: 0,
        };
        assert!((mu.judged_k_max().unwrap() - 0.75).abs() < 1e-3);
        mu.corners.k_true = None;
        assert_eq!(mu.judged_k_max(), Some(1.1));
        mu.k_max_upper = None;
        mu.k_true_on_ray = None;
        assert_eq!(mu.judged_k_max(), None);
    }

    /// Issue 5's cross-check on a launcher case: the rigid closed loop of the final table at
    /// (55 s, 20 deg/s), three parameters (p0, t, cna), its LFT at the rank tolerance 1e-6 (where
    /// the LFT and the fitted model agree: docs/mu.md). The branch and bound's bounds bracket a
    /// brute-force sweep of the whole box [−1.5, 1.5]³ (interior included, 31 points per axis) of
    /// the same LFT, and are within 5 % of each other.
    #[test]
    fn launcher_k_max_is_bracketed_within_five_percent_around_a_brute_force_sweep() {
        use analysis::branch_bound::{branch_and_bound, BranchBoundSettings, BranchBoundStatus};
        use analysis::crossing::lower_bound_of_system;
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let gains = final_gains();
        let rm = RobustModel::build(&v, &tr, &gains, Kind::Rigid, 55.0, 20.0, &Uncertainty::default()).unwrap();
        let lft = rm.lft(1e-6).unwrap();
        let sys = lft.stability_system().unwrap();
        let blocks = BlockStructure::from_mussv(&lft.mussv_blocks()).unwrap();
        let (known, search) =
            lower_bound_of_system(&sys, &blocks, &CrossingSettings::default()).unwrap().expect("a crossing");
        let bb = branch_and_bound(&sys, &blocks, 1.0 / known.mu_lower, &BranchBoundSettings::default()).unwrap();
        let (k_box, per_axis) = (1.5, 31);
        let step = 2.0 * k_box / (per_axis - 1) as f64;
        let (brute, at) = brute_force_k_max_lft(&lft, k_box, per_axis).expect("the sweep finds instability");
        println!(
            "Δ {:?}: k_max in [{:.4}, {:.4}], {} boxes, {:?}; sweep {brute:.4} at {at:?}",
            lft.mussv_blocks(),
            bb.k_max_lower,
            bb.k_max_upper,
            bb.boxes_examined,
            bb.status
        );
        assert_eq!(bb.status, BranchBoundStatus::Converged, "{bb:?}");
        assert!(bb.k_max_upper <= 1.05 * bb.k_max_lower, "gap above 5 %: {bb:?}");
        assert!(bb.k_max_lower <= brute, "lower bound {} above the sweep's unstable point {brute}", bb.k_max_lower);
        assert!(bb.k_max_upper >= brute - step, "upper bound {} below the sweep {brute} − {step}", bb.k_max_upper);
        // the destabilising point is one: the LFT closed there has a pole on the axis
        let per_block = bb.worst_delta.clone().unwrap_or_else(|| search.crossing.expect("the crossing").delta);
        let mut worst = vec![0.0; lft.parameters.len()];
        for (&(parameter, _), d) in lft.blocks.iter().zip(per_block) {
            worst[parameter] = d;
        }
        let a = lft.close(&worst).unwrap();
        let nearest = a.eigenvalues().unwrap().iter().map(|z| z.re.abs()).fold(f64::INFINITY, f64::min);
        assert!(nearest < 1e-6, "closed at the worst case, nearest pole {nearest:e} from the axis");
        // and the fitted model has its pole there too
        let check = rm.check_worst_case(&lft, &worst).unwrap();
        println!("worst case on the fitted model: {check:?}");
        assert!(check.confirmed, "{check:?}");
        // and the true closed loop near the axis there, to the fit's accuracy; its nominal
        // (δ = 0) is well inside
        let truth = rm.true_abscissa(&v, &tr, &gains, &worst).unwrap();
        let nominal = rm.true_abscissa(&v, &tr, &gains, &[0.0; 3]).unwrap();
        println!("true closed loop at the worst case: abscissa {truth:e} rad/s (nominal {nominal:e})");
        assert!(truth.abs() < 0.1 * nominal.abs(), "true abscissa {truth:e}, nominal {nominal:e}");
    }

    /// The flexible LFT at the rank tolerance 1e-4 (the default until 2026-12-22) puts a crossing
    /// where the fitted model has none: at the worst case that `synth mu --flex` reported at
    /// (55 s, 20 deg/s) (|δ| = 0.85 on every parameter, k_max upper 0.8502) the LFT's nearest pole is 4e-6 rad/s from
    /// the axis, the fitted model's 5.5e-3 rad/s inside, and the LFT at 1e-6 is stable there too
    /// (6.6e-3 inside). `check_worst_case` says so.
    #[test]
    fn flexible_worst_case_of_the_truncated_lft_is_not_the_fitted_models() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let gains = final_gains();
        let rm = RobustModel::build(&v, &tr, &gains, Kind::Flexible, 55.0, 20.0, &Uncertainty::default()).unwrap();
        let worst = [0.8502, 0.8502, -0.85, 0.8507, -0.85];
        let coarse = rm.check_worst_case(&rm.lft(1e-4).unwrap(), &worst).unwrap();
        let fine = rm.check_worst_case(&rm.lft(1e-6).unwrap(), &worst).unwrap();
        println!("rank tolerance 1e-4: {coarse:?}; 1e-6: {fine:?}");
        assert!(coarse.abscissa_lft_rad_s.abs() < 1e-4 && !coarse.confirmed, "{coarse:?}");
        assert!(coarse.abscissa_fit_rad_s < -WORST_CASE_CONFIRM_RAD_S, "{coarse:?}");
        assert!(fine.abscissa_lft_rad_s < -WORST_CASE_CONFIRM_RAD_S, "{fine:?}");
        assert!(rm.check_worst_case(&rm.lft(1e-6).unwrap(), &worst[..4]).is_err());
    }
}
