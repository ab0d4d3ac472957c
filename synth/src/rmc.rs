//! Robust modal control (paper section 4.2, Figure 4-5): the LQR seed, the
//! multi-model self-scheduled eigenstructure assignment, and the multi-model
//! analysis of the result over a grid of (T, P0).

use analysis::lqr::lqr;
use analysis::StateSpace;
use faer::Mat;
use models::{design_model, Kind, ModelGrid, Trajectory, Vehicle};
use num_complex::Complex64;
use serde::Serialize;

use crate::closed_loop::{analyse, ClosedLoopMetrics};
use crate::design_file::{Channel, Design, EigenValueSpec, IterationCriteria, ShapeSpec};
use crate::eigenstructure::{assign, AssignmentError, ModelAssignment, Shape, Target};
use crate::gains::{GainSchedule, Mirror, Provenance, TreatedModel, SCHEMA_VERSION};

/// Failures of a design, each naming the model, the eigenvalue or the constraint.
#[derive(Debug, thiserror::Error)]
pub enum RmcError {
    #[error(transparent)]
    Model(#[from] models::ModelError),
    #[error(transparent)]
    Assignment(#[from] AssignmentError),
    #[error("LQR seed on the model at T = {t_s} s, P0 = {p0_deg_s} deg/s: {message}")]
    Lqr { t_s: f64, p0_deg_s: f64, message: String },
    #[error("model at T = {t_s} s, P0 = {p0_deg_s} deg/s: `lqr = {n}` but the LQR seed has {available} poles (pairs counted once)")]
    NoSuchLqrPole { t_s: f64, p0_deg_s: f64, n: usize, available: usize },
    #[error("classic design: the {plane} plane needs exactly 4 eigenvalues (conjugates counted), got {count}")]
    ClassicCount { plane: &'static str, count: usize },
    #[error("model at T = {t_s} s, P0 = {p0_deg_s} deg/s: eigenvalue {label} was placed at {achieved} instead of {wanted} (relative error {error:.1e})")]
    NotPlaced { t_s: f64, p0_deg_s: f64, label: String, wanted: String, achieved: String, error: f64 },
    #[error("{0}")]
    Numerical(String),
}

/// One treated model: eigenvalues wanted against achieved.
#[derive(Debug, Clone)]
pub struct TreatedReport {
    pub t_s: f64,
    pub p0_deg_s: f64,
    pub wanted: Vec<Complex64>,
    pub achieved: Vec<Complex64>,
    pub max_relative_error: f64,
}

/// One pass of the (Mu-µ) iteration (Figure 4-5, steps B.1 and B.2).
#[derive(Debug, Clone, Serialize)]
pub struct IterationStep {
    pub iteration: usize,
    pub worst_t_s: f64,
    pub worst_p0_deg_s: f64,
    /// the criterion that fails worst and its value
    pub criterion: String,
    pub value: f64,
    /// the critical eigenvalue and what it was replaced by
    pub triplet: String,
    pub outcome: String,
}

/// A design in progress: K = [K0 K1 K2], its gain table and grid analysis, and the models
/// treated so far with their assignments (the plants they were assigned on).
pub(crate) struct DesignState {
    pub k_full: Mat<f64>,
    pub gains: GainSchedule,
    pub treated: Vec<TreatedReport>,
    pub grid: Vec<ClosedLoopMetrics>,
    pub assignments: Vec<ModelAssignment>,
    pub plants: Vec<StateSpace>,
    pub treated_at: Vec<(f64, f64)>,
}

/// The result of `synth rmc`.
#[derive(Debug, Clone)]
pub struct RmcOutcome {
    pub gains: GainSchedule,
    pub treated: Vec<TreatedReport>,
    pub grid: Vec<ClosedLoopMetrics>,
    pub log: Vec<String>,
    pub iterations: Vec<IterationStep>,
    pub assignment_residual: f64,
}

/// The name of the real-µ criterion in the iteration log.
pub const MU_CRITERION: &str = "robust stability margin k_max";

/// How far a model is from the specification in the criteria `use_`: the sum of the relative violations (0 when it passes;
/// instability always counts and dominates), the worst criterion and its value.
pub fn violation(m: &ClosedLoopMetrics, design: &Design, use_: &IterationCriteria) -> (f64, String, f64) {
    let spec = &design.spec;
    if !m.stable {
        return (1e6 + m.max_real, "largest real part".into(), m.max_real);
    }
    let over = |v: f64, lim: f64| (v / lim - 1.0).max(0.0);
    let settle = |s: Option<f64>| s.unwrap_or(spec.step_duration_s * 2.0);
    let mut terms = vec![("smallest damping", 0.0, m.min_damping_spec)];
    if use_.poles {
        terms[0].1 = (spec.min_damping - m.min_damping_spec).max(0.0) / spec.min_damping.max(1e-9);
    }
    if use_.time {
        terms.extend([
            ("theta settling", over(settle(m.theta.settling_time_s), spec.settling_s), settle(m.theta.settling_time_s)),
            ("psi settling", over(settle(m.psi.settling_time_s), spec.settling_s), settle(m.psi.settling_time_s)),
            ("theta overshoot", over(m.theta.overshoot_pct, spec.overshoot_pct), m.theta.overshoot_pct),
            ("psi overshoot", over(m.psi.overshoot_pct, spec.overshoot_pct), m.psi.overshoot_pct),
            ("coupling theta to psi", over(m.coupling_theta_to_psi, spec.coupling), m.coupling_theta_to_psi),
            ("coupling psi to theta", over(m.coupling_psi_to_theta, spec.coupling), m.coupling_psi_to_theta),
        ]);
    }
    if let (true, Some(r), Some(k)) = (use_.mu, &design.robustness, m.mu.as_ref().and_then(|mu| mu.judged_k_max())) {
        terms.push((MU_CRITERION, (1.0 - k / r.min_k_max).max(0.0), k));
    }
    let total: f64 = terms.iter().map(|t| t.1).sum();
    let worst = terms.iter().max_by(|a, b| a.1.total_cmp(&b.1)).expect("terms");
    (total, worst.0.to_string(), worst.2)
}

/// The plane index sets of the design model's states.
fn planes(ss: &StateSpace) -> (Vec<usize>, Vec<usize>, Vec<usize>, Vec<usize>) {
    let idx = |names: &[&str]| names.iter().map(|n| ss.state_index(n).expect("design state")).collect::<Vec<_>>();
    (
        idx(&["w", "q", "theta", "int_theta"]),
        idx(&["v", "r", "psi", "int_psi"]),
        idx(&["theta", "int_theta"]),
        idx(&["psi", "int_psi"]),
    )
}

/// Half-width of the mirror's passage through P0 = 0 (`gains::Mirror`): below every treated
/// model's nonzero roll rate and the analysis grid's 10 deg/s steps, above the roll-rate noise.
pub const MIRROR_BLEND_P0_DEG_S: f64 = 1.0;

/// The channels the mirror y → −y changes in sign: the yaw-plane states (v, r, ψ, ∫ψ) among the
/// measurements and the yaw deflection ε among the inputs (`gains::Mirror`; the symmetry itself is
/// checked on the LILA3D models in tests/tests/rmc.rs).
pub fn mirror_of(inputs: &[String], measurements: &[String]) -> Mirror {
    let keep =
        |names: &[String], plane: &[&str]| names.iter().filter(|n| plane.contains(&n.as_str())).cloned().collect();
    Mirror {
        flip_inputs: keep(inputs, &["eps"]),
        flip_measurements: keep(measurements, &["v", "r", "psi", "int_psi"]),
        blend_p0_deg_s: MIRROR_BLEND_P0_DEG_S,
    }
}

/// The rigid design model at (T, P0), its C restricted to the measurements.
pub fn design_plant(
    vehicle: &Vehicle,
    trajectory: &Trajectory,
    t_s: f64,
    p0_deg_s: f64,
    measurements: &[String],
) -> Result<StateSpace, RmcError> {
    let lila = models::lila3d(vehicle, trajectory, t_s, p0_deg_s, Kind::Rigid)?;
    Ok(restrict_outputs(&design_model(&lila), measurements))
}

/// The plant the assignment of a design file is made on at (T, P0): the rigid design model,
/// with the file's roll-off ahead of its inputs when `[rolloff] in_design` asks for it (then the
/// same plant as [`analysed_plant`]).
pub fn assignment_plant(
    design: &Design,
    vehicle: &Vehicle,
    trajectory: &Trajectory,
    t_s: f64,
    p0_deg_s: f64,
) -> Result<StateSpace, RmcError> {
    let rigid = design_plant(vehicle, trajectory, t_s, p0_deg_s, &design.measurements)?;
    Ok(assignment_plant_of(design, &rigid))
}

/// [`assignment_plant`] from the rigid design plant already built.
fn assignment_plant_of(design: &Design, rigid: &StateSpace) -> StateSpace {
    if design.rolloff_in_design {
        crate::rolloff::with_rolloff(rigid, design.rolloff.as_ref())
    } else {
        rigid.clone()
    }
}

/// The plant a gain table is judged on: the design model of `lila` with the table's
/// measurements, the table's roll-off filter (if any) ahead of its inputs.
pub fn analysed_plant(gains: &GainSchedule, lila: &models::Lila3d) -> StateSpace {
    crate::rolloff::with_rolloff(&restrict_outputs(&design_model(lila), &gains.measurements), gains.rolloff.as_ref())
}

/// Keep the named outputs only, in the given order.
pub fn restrict_outputs(ss: &StateSpace, names: &[String]) -> StateSpace {
    let rows: Vec<usize> =
        names.iter().map(|n| ss.outputs.iter().position(|o| o == n).expect("validated measurement")).collect();
    let c = Mat::from_fn(rows.len(), ss.n_states(), |i, j| ss.c[(rows[i], j)]);
    let d = Mat::from_fn(rows.len(), ss.inputs.len(), |i, j| ss.d[(rows[i], j)]);
    StateSpace::new(ss.a.clone(), ss.b.clone(), c, d, ss.states.clone(), ss.inputs.clone(), names.to_vec())
        .expect("rows selected")
}

/// LQR closed-loop poles, pairs once (positive imaginary part), by modulus,
/// with their eigenvectors.
fn lqr_seed(
    plant: &StateSpace,
    q: &[f64],
    r: &[f64],
    t_s: f64,
    p0_deg_s: f64,
) -> Result<Vec<(Complex64, Vec<Complex64>)>, RmcError> {
    let qm = Mat::from_fn(q.len(), q.len(), |i, j| if i == j { q[i] } else { 0.0 });
    let rm = Mat::from_fn(r.len(), r.len(), |i, j| if i == j { r[i] } else { 0.0 });
    let seed = lqr(plant, &qm, &rm).map_err(|e| RmcError::Lqr { t_s, p0_deg_s, message: e.to_string() })?;
    let mut out: Vec<(Complex64, Vec<Complex64>)> = seed
        .poles
        .iter()
        .enumerate()
        .filter(|(_, p)| p.im >= 0.0)
        .map(|(i, p)| (*p, (0..plant.n_states()).map(|r| seed.eigenvectors[(r, i)]).collect()))
        .collect();
    out.sort_by(|a, b| a.0.norm().total_cmp(&b.0.norm()));
    Ok(out)
}

/// Run the design of a file: assignment, gain table, grid analysis.
pub fn run(design: &Design, vehicle: &Vehicle, trajectory: &Trajectory) -> Result<RmcOutcome, RmcError> {
    let mut log = Vec::new();
    let mut assignments = Vec::new();
    let mut plants: Vec<StateSpace> = Vec::new();
    let mut treated_at: Vec<(f64, f64)> = Vec::new();
    for tm in &design.models {
        let rigid = design_plant(vehicle, trajectory, tm.t_s, tm.p0_deg_s, &design.measurements)?;
        let plant = assignment_plant_of(design, &rigid);
        // with_rolloff puts the filter states first: the rigid states are the last ones
        let rigid_rows: Vec<usize> = (plant.n_states() - rigid.n_states()..plant.n_states()).collect();
        let (theta_plane, psi_plane, theta_out, psi_out) = planes(&plant);
        // The seed is the LQR of the rigid design model (the file's Q weighs its states), whatever
        // plant the assignment is made on: the paper's starting point (Step A.1).
        let seed = match &design.lqr {
            Some((q, r)) => Some(lqr_seed(&rigid, q, r, tm.t_s, tm.p0_deg_s)?),
            None => None,
        };
        if let Some(seed) = &seed {
            let poles: Vec<String> = seed.iter().map(|(p, _)| fmt_c(*p)).collect();
            log.push(format!("LQR seed at T = {} s, P0 = {} deg/s: {}", tm.t_s, tm.p0_deg_s, poles.join(", ")));
        }
        let mut targets = Vec::new();
        for (j, e) in tm.eigen.iter().enumerate() {
            let (lambda, label) = match e.value {
                EigenValueSpec::Lqr(n) => {
                    let s = seed.as_ref().expect("validated: lqr needs the seed");
                    let p = s.get(n - 1).ok_or(RmcError::NoSuchLqrPole {
                        t_s: tm.t_s,
                        p0_deg_s: tm.p0_deg_s,
                        n,
                        available: s.len(),
                    })?;
                    (p.0, format!("eigen[{j}] (lqr {n})"))
                }
                EigenValueSpec::Value { re, im } => {
                    (Complex64::new(re, im), format!("eigen[{j}] ({})", fmt_c(Complex64::new(re, im))))
                }
            };
            let shape = match e.shape {
                ShapeSpec::Lqr => {
                    let s = seed.as_ref().expect("validated");
                    // the seed vector of the LQR pole nearest to the wanted value
                    let near = s
                        .iter()
                        .min_by(|a, b| (a.0 - lambda).norm().total_cmp(&(b.0 - lambda).norm()))
                        .expect("seed poles");
                    let v = if lambda.im == 0.0 && near.0.im != 0.0 {
                        near.1.iter().map(|x| Complex64::new(x.re, 0.0)).collect()
                    } else {
                        near.1.clone()
                    };
                    Shape::LikeOn { rows: rigid_rows.clone(), v }
                }
                ShapeSpec::Decoupled => match e.channel {
                    Channel::Theta => Shape::Decoupled { own: theta_plane.clone(), other: psi_out.clone() },
                    Channel::Psi => Shape::Decoupled { own: psi_plane.clone(), other: theta_out.clone() },
                },
            };
            targets.push(Target { lambda, shape, label });
        }
        let deltas: Vec<f64> = design.schedule.iter().map(|s| s.delta(tm.p0_deg_s, tm.t_s)).collect();
        assignments.push(ModelAssignment {
            label: format!("(T = {} s, P0 = {} deg/s)", tm.t_s, tm.p0_deg_s),
            a: plant.a.clone(),
            b: plant.b.clone(),
            c_aug: augmented_outputs(&plant, &deltas),
            targets,
        });
        plants.push(plant);
        treated_at.push((tm.t_s, tm.p0_deg_s));
    }

    let (k_full, residual) = solve_gain(design, &assignments, &mut log)?;
    let (gains, treated) = tabulate(design, vehicle, &k_full, &assignments, &plants, &treated_at)?;
    let grid = analyse_grid(&gains, vehicle, trajectory, &design.grid_t_s, &design.grid_p0_deg_s, design)?;
    let mut state = DesignState { k_full, gains, treated, grid, assignments, plants, treated_at };
    let iterations = crate::iteration::iterate(&mut state, design, vehicle, trajectory, &mut log)?;
    let DesignState { gains, treated, grid, .. } = state;
    Ok(RmcOutcome { gains, treated, grid, log, iterations, assignment_residual: residual })
}

/// Damping ratio of a pole (1 for a real stable pole).
pub fn damping(z: Complex64) -> f64 {
    analysis::damping_and_frequency(z).0
}

/// Solve the assignment of every treated model for K = [K0 K1 K2], with the largest relative
/// residual of its equations.
fn solve_gain(
    design: &Design,
    assignments: &[ModelAssignment],
    log: &mut Vec<String>,
) -> Result<(Mat<f64>, f64), RmcError> {
    if design.classic {
        return classic_gain(assignments);
    }
    let asg = assign(assignments)?;
    log.push(format!(
        "assignment: {} equations, {} unknowns, largest relative residual {:.2e}",
        asg.equations, asg.unknowns, asg.residual_rel
    ));
    asg.require_exact(1e-6)?;
    Ok((asg.k, asg.residual_rel))
}

/// The measurements of `plant` stacked for the whole schedule: [C; δ1·C; δ2·C] (Eq. 4-42).
pub(crate) fn augmented_outputs(plant: &StateSpace, deltas: &[f64]) -> Mat<f64> {
    let p = plant.outputs.len();
    Mat::from_fn(p * (1 + deltas.len()), plant.n_states(), |i, j| {
        let (block, row) = (i / p, i % p);
        (if block == 0 { 1.0 } else { deltas[block - 1] }) * plant.c[(row, j)]
    })
}

/// The gain table of K = [K0 K1 K2] and the eigenvalues it achieves on each treated model
/// (every assigned one checked to 1e-6).
pub(crate) fn tabulate(
    design: &Design,
    vehicle: &Vehicle,
    k_full: &Mat<f64>,
    assignments: &[ModelAssignment],
    plants: &[StateSpace],
    treated_at: &[(f64, f64)],
) -> Result<(GainSchedule, Vec<TreatedReport>), RmcError> {
    let ns = design.schedule.len();
    let m = plants[0].inputs.len();
    let p = design.measurements.len();
    let block =
        |b: usize| -> Vec<Vec<f64>> { (0..m).map(|i| (0..p).map(|j| k_full[(i, b * p + j)]).collect()).collect() };
    let gains = GainSchedule {
        schema_version: SCHEMA_VERSION,
        name: design.name.clone(),
        convention: "u = K y".into(),
        inputs: plants[0].inputs.clone(),
        measurements: design.measurements.clone(),
        schedule: design.schedule.clone(),
        k0: block(0),
        k1: (ns >= 1).then(|| block(1)),
        k2: (ns >= 2).then(|| block(2)),
        rolloff: design.rolloff,
        mirror: design.mirror_p0.then(|| mirror_of(&plants[0].inputs, &design.measurements)),
        treated: Vec::new(),
        provenance: Provenance {
            tool: "synth".into(),
            tool_version: env!("CARGO_PKG_VERSION").into(),
            created_utc: crate::gains::utc_now(),
            vehicle: vehicle.origin.display().to_string(),
            vehicle_hash: vehicle.data_hash.clone(),
            design_file: design.file.display().to_string(),
            design_hash: design.hash.clone(),
        },
    };

    // eigenvalues achieved on each treated model
    let mut treated = Vec::new();
    let mut gains = gains;
    for ((&(t_s, p0_deg_s), plant), asg) in treated_at.iter().zip(plants).zip(assignments) {
        let k = gain_matrix(&gains, p0_deg_s, t_s);
        let acl = &plant.a + &plant.b * &k * &plant.c;
        let cl = eigenvalues(&acl)?;
        let (labels, wanted): (Vec<&str>, Vec<Complex64>) = asg
            .targets
            .iter()
            .flat_map(|t| {
                let pair = if t.lambda.im != 0.0 { vec![t.lambda, t.lambda.conj()] } else { vec![t.lambda] };
                pair.into_iter().map(move |lam| (t.label.as_str(), lam))
            })
            .unzip();
        let achieved = match_poles(&wanted, &cl);
        let mut worst: f64 = 0.0;
        for ((label, &lam), &got) in labels.iter().zip(&wanted).zip(&achieved) {
            let err = (got - lam).norm() / lam.norm();
            if err > 1e-6 {
                return Err(RmcError::NotPlaced {
                    t_s,
                    p0_deg_s,
                    label: label.to_string(),
                    wanted: fmt_c(lam),
                    achieved: fmt_c(got),
                    error: err,
                });
            }
            worst = worst.max(err);
        }
        gains.treated.push(TreatedModel {
            t_s,
            p0_deg_s,
            assigned: wanted.iter().map(|z| [z.re, z.im]).collect(),
            achieved: achieved.iter().map(|z| [z.re, z.im]).collect(),
        });
        treated.push(TreatedReport { t_s, p0_deg_s, wanted, achieved, max_relative_error: worst });
    }

    Ok((gains, treated))
}

/// The closed-loop pole matched to each wanted eigenvalue, every pole used at most once:
/// the closest (wanted, pole) pairs are taken first. Matching each wanted value to its nearest
/// pole on its own would let a repeated wanted eigenvalue that the loop achieves only once pass
/// on that one pole. Needs `poles.len() >= wanted.len()` (the assignment never asks more).
fn match_poles(wanted: &[Complex64], poles: &[Complex64]) -> Vec<Complex64> {
    let mut pairs: Vec<(f64, usize, usize)> = wanted
        .iter()
        .enumerate()
        .flat_map(|(i, w)| poles.iter().enumerate().map(move |(j, p)| ((p - w).norm() / w.norm(), i, j)))
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut got, mut used) = (vec![None; wanted.len()], vec![false; poles.len()]);
    for (_, i, j) in pairs {
        if got[i].is_none() && !used[j] {
            got[i] = Some(poles[j]);
            used[j] = true;
        }
    }
    got.into_iter().map(|g| g.expect("as many poles as wanted eigenvalues")).collect()
}

/// Whether a target's shape lies mostly in the plane of `states` (the angle third): more than
/// half of a unit shape's energy there.
fn in_plane(shape: &Shape, states: &[usize; 4]) -> bool {
    match shape {
        Shape::Decoupled { own, .. } => own.contains(&states[2]),
        Shape::Like(v) => states.iter().map(|&i| v[i].norm_sqr()).sum::<f64>() > 0.5,
        // LikeOn's shape is indexed by position in `rows`, not by state
        Shape::LikeOn { rows, v } => {
            rows.iter().zip(v).filter(|(r, _)| states.contains(r)).map(|(_, x)| x.norm_sqr()).sum::<f64>() > 0.5
        }
    }
}

/// The classic decoupled controller (Eq. 4-38): each plane designed alone,
/// the pitch row on [w, q, θ, ∫θ], the yaw row on [v, r, ψ, ∫ψ].
fn classic_gain(assignments: &[ModelAssignment]) -> Result<(Mat<f64>, f64), RmcError> {
    let model = &assignments[0];
    let q = model.c_aug.nrows();
    let mut k = Mat::<f64>::zeros(2, q);
    let mut residual: f64 = 0.0;
    for (plane, row, states) in [("pitch", 0usize, [4usize, 5, 6, 7]), ("yaw", 1usize, [0usize, 1, 2, 3])] {
        let targets: Vec<Target> = model
            .targets
            .iter()
            .filter(|t| in_plane(&t.shape, &states))
            .map(|t| Target {
                lambda: t.lambda,
                shape: Shape::Like(vec![Complex64::new(1.0, 0.0); 4]),
                label: t.label.clone(),
            })
            .collect();
        let count: usize = targets.iter().map(|t| if t.lambda.im != 0.0 { 2 } else { 1 }).sum();
        if count != 4 {
            return Err(RmcError::ClassicCount { plane, count });
        }
        let sub = ModelAssignment {
            label: format!("{} {plane} plane", model.label),
            a: Mat::from_fn(4, 4, |i, j| model.a[(states[i], states[j])]),
            b: Mat::from_fn(4, 1, |i, _| model.b[(states[i], row)]),
            c_aug: Mat::identity(4, 4),
            targets,
        };
        let asg = assign(&[sub])?;
        asg.require_exact(1e-6)?;
        residual = residual.max(asg.residual_rel);
        for (jj, &s) in states.iter().enumerate() {
            // measurement columns of the design model follow its states
            k[(row, s)] = asg.k[(0, jj)];
        }
    }
    Ok((k, residual))
}

/// K(δ) of a gain table as a matrix.
pub fn gain_matrix(g: &GainSchedule, p0_deg_s: f64, t_s: f64) -> Mat<f64> {
    let k = g.eval(p0_deg_s, t_s);
    Mat::from_fn(k.len(), k[0].len(), |i, j| k[i][j])
}

fn eigenvalues(a: &Mat<f64>) -> Result<Vec<Complex64>, RmcError> {
    a.eigenvalues()
        .map(|v| v.iter().map(|z| Complex64::new(z.re, z.im)).collect())
        .map_err(|e| RmcError::Numerical(format!("closed-loop eigenvalues: {e:?}")))
}

/// Closed-loop metrics of a gain table on every model of a grid.
pub fn analyse_grid(
    gains: &GainSchedule,
    vehicle: &Vehicle,
    trajectory: &Trajectory,
    t_s: &[f64],
    p0_deg_s: &[f64],
    design: &Design,
) -> Result<Vec<ClosedLoopMetrics>, RmcError> {
    let grid = ModelGrid::build(vehicle, trajectory, t_s, p0_deg_s, Kind::Rigid)?;
    let mut out = Vec::with_capacity(grid.models.len());
    for lila in &grid.models {
        let plant = analysed_plant(gains, lila);
        let k = gain_matrix(gains, lila.p0_deg_s, lila.t_s);
        let mut m = analyse(&plant, &k, lila.t_s, lila.p0_deg_s, &design.spec).map_err(RmcError::Numerical)?;
        if let (Some(r), true) = (&design.robustness, m.stable) {
            let mu = crate::robust::mu_criterion(vehicle, trajectory, gains, lila.t_s, lila.p0_deg_s, r)
                .map_err(|e| RmcError::Numerical(e.to_string()))?;
            m.meets_spec &= mu.judged_k_max().is_none_or(|k| k >= r.min_k_max);
            m.mu = Some(mu);
        }
        out.push(m);
    }
    Ok(out)
}

/// "a ± bj" for messages.
pub fn fmt_c(z: Complex64) -> String {
    if z.im == 0.0 {
        format!("{:.4}", z.re)
    } else {
        format!("{:.4}{:+.4}j", z.re, z.im)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    /// A shape given on some rows is judged by the states those rows are: here rows 2..10 of a
    /// plant with two lag states ahead, the shape all on the pitch plane's states 4..8.
    #[test]
    fn a_shape_on_some_rows_is_placed_in_the_plane_of_its_states() {
        let (pitch, yaw) = ([4usize, 5, 6, 7], [0usize, 1, 2, 3]);
        let rows: Vec<usize> = (2..10).collect();
        // positions 2..6 of the shape are states 4..8
        let v: Vec<Complex64> = (0..8).map(|p| c(if (2..6).contains(&p) { 0.5 } else { 0.0 }, 0.0)).collect();
        let on = Shape::LikeOn { rows, v: v.clone() };
        assert!(in_plane(&on, &pitch) && !in_plane(&on, &yaw));
        // the same numbers read as a full-state shape lie on states 2..6: neither plane's majority
        assert!(!in_plane(&Shape::Like(v.clone()), &pitch));
        let full: Vec<Complex64> = (0..10).map(|i| c(if (4..8).contains(&i) { 0.5 } else { 0.0 }, 0.0)).collect();
        assert!(in_plane(&Shape::Like(full), &pitch));
        assert!(in_plane(&Shape::Decoupled { own: vec![4, 5, 6, 7], other: vec![0, 1, 2, 3] }, &pitch));
    }

    /// A double wanted eigenvalue achieved once must come out unmatched on its second copy:
    /// matching each wanted value to its own nearest pole gave −1 twice here.
    #[test]
    fn a_repeated_wanted_eigenvalue_needs_two_poles() {
        let poles = [c(-1.0, 0.0), c(-1.5, 0.0), c(-2.0, 3.0), c(-2.0, -3.0)];
        let got = match_poles(&[c(-1.0, 0.0), c(-1.0, 0.0)], &poles);
        assert_eq!(got[0], c(-1.0, 0.0));
        assert_eq!(got[1], c(-1.5, 0.0));
        // a conjugate pair takes both of its poles, whatever the order asked
        let got = match_poles(&[c(-2.0, -3.0), c(-1.0, 0.0), c(-2.0, 3.0)], &poles);
        assert_eq!(got, vec![c(-2.0, -3.0), c(-1.0, 0.0), c(-2.0, 3.0)]);
        // the closest pairs first: −1.4 must not take −1.5 before −1.49 does
        let got = match_poles(&[c(-1.4, 0.0), c(-1.49, 0.0)], &[c(-1.5, 0.0), c(-1.3, 0.0)]);
        assert_eq!(got, vec![c(-1.3, 0.0), c(-1.5, 0.0)]);
    }
}
