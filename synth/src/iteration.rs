//! The (Mu-µ) iteration of Figure 4-5 after the initial design (step A.1):
//!
//! - B.1, multi-model analysis: every model of the grid against the specification (pole map,
//!   step responses and, when the design file asks for it, the real-µ robust stability margin
//!   of [`crate::robust::mu_criterion`]); the worst model is the one furthest from it, its
//!   critical triplet the eigenvalue behind the criterion it fails worst;
//! - B.2, the triplet replaced by one meeting the specification while the eigenvalues of every
//!   model treated before are kept ([`crate::reassign`]); accepted only when the grid as a
//!   whole gets closer to the specification in the iteration's criteria (`[iteration]
//!   criteria`; the others are reported, not weighed), with the move shortened twice before
//!   giving up.

use models::{Kind, Trajectory, Vehicle};
use num_complex::Complex64;

use crate::closed_loop::ClosedLoopMetrics;
use crate::design_file::Design;
use crate::eigenstructure::{ModelAssignment, Shape, Target};
use crate::reassign::{reassign, EigenvalueTargets, ReassignSettings};
use crate::rmc::{
    analyse_grid, analysed_plant, augmented_outputs, damping, fmt_c, tabulate, violation, DesignState, IterationStep,
    RmcError, MU_CRITERION,
};

/// Fractions of the wanted move tried in turn at step B.2.
const MOVE_FRACTIONS: [f64; 3] = [1.0, 0.5, 0.25];

/// The sum of every model's violation of the iteration's criteria: a step is only accepted
/// when the grid as a whole gets closer to the specification in them.
fn total_violation(grid: &[ClosedLoopMetrics], design: &Design) -> f64 {
    grid.iter().map(|m| violation(m, design, &design.criteria).0).sum()
}

/// The critical eigenvalue of the worst model for the criterion it fails, and where step B.2
/// should move it.
fn critical_triplet(worst: &ClosedLoopMetrics, criterion: &str, design: &Design) -> (Complex64, Complex64) {
    let poles: Vec<Complex64> =
        worst.poles.iter().map(|z| Complex64::new(z[0], z[1])).filter(|z| z.im >= 0.0).collect();
    let zeta = design.spec.min_damping.max(0.05) * 1.2;
    let to_damping = |c: Complex64| {
        let wd = c.im.abs();
        let re = if wd > 0.0 { (-zeta * wd / (1.0 - zeta * zeta).sqrt()).min(c.re) } else { c.re.min(-0.1) };
        Complex64::new(re, c.im)
    };
    let slowest = || *poles.iter().max_by(|a, b| a.re.total_cmp(&b.re)).expect("poles");
    match (&worst.mu, criterion) {
        (Some(mu), MU_CRITERION) if mu.critical_pole.is_some() => {
            // The nominal pole the worst parameters carry onto the axis. To first order the
            // perturbation of size k moves it by about |Re c|, so a margin of min_k_max needs
            // |Re c| scaled by min_k_max / k; the step is bounded to a factor of 2.
            let [re, im] = mu.critical_pole.expect("checked");
            let c = Complex64::new(re, im);
            let need = design.robustness.map_or(1.0, |r| r.min_k_max) / mu.judged_k_max().unwrap_or(1.0);
            (c, Complex64::new(c.re * (1.2 * need).clamp(1.2, 2.0), c.im))
        }
        _ if !worst.stable => {
            let c = slowest();
            (c, to_damping(Complex64::new(-c.re.abs().max(0.05), c.im)))
        }
        // the slowest pole, twice as fast
        (_, c) if c.ends_with("settling") => {
            let c = slowest();
            (c, Complex64::new(2.0 * c.re, c.im))
        }
        _ => {
            // the least damped of the poles the damping floor applies to
            let c = *poles
                .iter()
                .filter(|z| z.norm() >= design.spec.damping_min_frequency_rad_s)
                .min_by(|a, b| damping(**a).total_cmp(&damping(**b)))
                .unwrap_or(&poles[0]);
            (c, to_damping(c))
        }
    }
}

fn record(iterations: &mut Vec<IterationStep>, log: &mut Vec<String>, step: IterationStep) {
    log.push(log_line(&step));
    iterations.push(step);
}

/// Runs the iteration on `state` (updated in place with every accepted step); returns the log
/// of each pass.
pub(crate) fn iterate(
    state: &mut DesignState,
    design: &Design,
    vehicle: &Vehicle,
    trajectory: &Trajectory,
    log: &mut Vec<String>,
) -> Result<Vec<IterationStep>, RmcError> {
    let mut iterations = Vec::new();
    for iteration in 1..=design.max_iterations {
        // B.1: the worst model of the grid
        let Some((worst, (_, criterion, value))) = state
            .grid
            .iter()
            .map(|m| (m, violation(m, design, &design.criteria)))
            .filter(|(_, v)| v.0 > 0.0)
            .max_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        else {
            log.push(format!("iteration {iteration}: every model of the grid meets the iteration's criteria"));
            break;
        };
        let worst = worst.clone();
        let step = |triplet: String, outcome: String| IterationStep {
            iteration,
            worst_t_s: worst.t_s,
            worst_p0_deg_s: worst.p0_deg_s,
            criterion: criterion.clone(),
            value,
            triplet,
            outcome,
        };
        if design.classic {
            record(&mut iterations, log, step(
                "-".into(),
                "the classic structure (Eq. 4-38) has its zero blocks fixed: the iteration only analyses it; stopping"
                    .into(),
            ));
            break;
        }
        let (crit, wanted) = critical_triplet(&worst, &criterion, design);
        if (wanted - crit).norm() <= 1e-9 * crit.norm() {
            record(&mut iterations, log, step(
                fmt_c(crit),
                "the critical eigenvalue already meets the damping specification: moving it cannot help the failing criterion; stopping"
                    .into(),
            ));
            break;
        }
        // B.2 on the analysed plant of the worst model (roll-off in the loop, where the
        // criteria are measured), every eigenvalue assigned before kept.
        // With the mirror, the loop at −P0 is the loop at |P0| seen in a mirror (the same
        // eigenvalues): the model at |P0| is the one the table's equations hold for.
        let p0_treated = if design.mirror_p0 { worst.p0_deg_s.abs() } else { worst.p0_deg_s };
        let lila = models::lila3d(vehicle, trajectory, worst.t_s, p0_treated, Kind::Rigid)?;
        let plant = analysed_plant(&state.gains, &lila);
        let deltas: Vec<f64> = design.schedule.iter().map(|s| s.delta(p0_treated, worst.t_s)).collect();
        let before = total_violation(&state.grid, design);
        let mut tried = Vec::new();
        let mut accepted = false;
        for f in MOVE_FRACTIONS {
            let new = crit + (wanted - crit) * f;
            let triplet = format!("{} -> {}", fmt_c(crit), fmt_c(new));
            let mut trial = state.assignments.clone();
            let mut trial_plants = state.plants.clone();
            let mut trial_at = state.treated_at.clone();
            let target =
                Target { lambda: new, shape: Shape::Like(Vec::new()), label: format!("iteration {iteration}") };
            // A model an earlier pass treated gets its triplet replaced; any other is added.
            let earlier = (0..trial.len())
                .find(|&i| trial_at[i] == (worst.t_s, p0_treated) && trial_plants[i].n_states() == plant.n_states());
            match earlier {
                Some(i) => {
                    let near = (0..trial[i].targets.len())
                        .min_by(|&a, &b| {
                            let d = |j: usize| (trial[i].targets[j].lambda - crit).norm();
                            d(a).total_cmp(&d(b))
                        })
                        .expect("targets");
                    if (trial[i].targets[near].lambda - crit).norm() <= 1e-6 * crit.norm() {
                        trial[i].targets[near] = target;
                    } else {
                        trial[i].targets.push(target);
                    }
                }
                None => {
                    trial.push(ModelAssignment {
                        label: format!("(T = {} s, P0 = {} deg/s, roll-off in the loop)", worst.t_s, p0_treated),
                        a: plant.a.clone(),
                        b: plant.b.clone(),
                        c_aug: augmented_outputs(&plant, &deltas),
                        targets: vec![target],
                    });
                    trial_plants.push(plant.clone());
                    trial_at.push((worst.t_s, p0_treated));
                }
            }
            let targets: Vec<EigenvalueTargets> = trial
                .iter()
                .map(|asg| EigenvalueTargets {
                    label: asg.label.clone(),
                    a: asg.a.clone(),
                    b: asg.b.clone(),
                    c_aug: asg.c_aug.clone(),
                    wanted: asg.targets.iter().map(|t| Complex64::new(t.lambda.re, t.lambda.im.abs())).collect(),
                    from: vec![(new, crit)],
                })
                .collect();
            let k_new = match reassign(&state.k_full, &targets, &ReassignSettings::default()) {
                Ok(r) => r.k,
                Err(e) => {
                    tried.push(format!(
                        "{triplet}: no admissible replacement preserving the models treated before ({e})"
                    ));
                    continue;
                }
            };
            // The table is checked on every treated model through its own evaluation: with the
            // mirror, a model at P0 = 0 loses its cross-plane gains there (gains::Mirror), which
            // the re-assignment's equations do not see; such a candidate is refused, with why.
            let (g, t) = match tabulate(design, vehicle, &k_new, &trial, &trial_plants, &trial_at) {
                Ok(x) => x,
                Err(e) => {
                    tried.push(format!("{triplet}: rejected, the table does not keep the treated eigenvalues ({e})"));
                    continue;
                }
            };
            let new_grid = analyse_grid(&g, vehicle, trajectory, &design.grid_t_s, &design.grid_p0_deg_s, design)?;
            let after = total_violation(&new_grid, design);
            if after < before * (1.0 - 1e-3) {
                let mut outcome = tried.join("; ");
                if !outcome.is_empty() {
                    outcome.push_str("; ");
                }
                outcome.push_str(&format!("accepted: total violation {before:.3} -> {after:.3}"));
                record(&mut iterations, log, step(triplet, outcome));
                *state = DesignState {
                    k_full: k_new,
                    gains: g,
                    treated: t,
                    grid: new_grid,
                    assignments: trial,
                    plants: trial_plants,
                    treated_at: trial_at,
                };
                accepted = true;
                break;
            }
            tried.push(format!("{triplet}: rejected, total violation would go {before:.3} -> {after:.3}"));
        }
        if !accepted {
            record(&mut iterations, log, step(fmt_c(crit), format!("{}; stopping", tried.join("; "))));
            break;
        }
    }
    Ok(iterations)
}

fn log_line(it: &IterationStep) -> String {
    format!(
        "iteration {}: worst model T = {} s, P0 = {} deg/s, {} = {:.4}; triplet {}; {}",
        it.iteration, it.worst_t_s, it.worst_p0_deg_s, it.criterion, it.value, it.triplet, it.outcome
    )
}
