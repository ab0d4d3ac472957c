//! Linearised free-vibration analysis of the simulator's launcher: the
//! joint-space inertia `H(q₀)` of the multibody engine (CRBA) at the
//! undeformed configuration and the joint stiffness `K` (diagonal, the
//! spring joints), then `K x = ω² H x` by the Cholesky reduction
//! `L⁻¹ K L⁻ᵀ` (`H = L Lᵀ`). The free joint and roll give six zero
//! eigenvalues; the bending modes come in equal pitch/yaw pairs.

use nalgebra::DMatrix;

use super::launcher::Launcher;
use super::SimError;
use crate::multibody::{mass_matrix, JointKind, Workspace};

/// The matrices of the linearised chain H q̈ + C q̇ + K q = 0.
struct LinearisedChain {
    /// Joint-space inertia H(q₀), the CRBA at the undeformed configuration.
    h: DMatrix<f64>,
    /// The spring joints' stiffness (diagonal).
    k: DMatrix<f64>,
    /// The spring joints' damping (diagonal).
    c: DMatrix<f64>,
}

fn linearised_chain(launcher: &Launcher) -> Result<LinearisedChain, SimError> {
    let model = &launcher.model;
    let mut ws = Workspace::new(model);
    let q0 = model.neutral_q();
    let h = mass_matrix(model, &mut ws, &q0)?.clone();
    let n = model.nv();
    let (mut k, mut c) = (DMatrix::<f64>::zeros(n, n), DMatrix::<f64>::zeros(n, n));
    for (i, body) in model.bodies().iter().enumerate() {
        if let (JointKind::Universal { .. } | JointKind::Revolute { .. }, Some(s)) =
            (body.joint.kind, body.joint.spring)
        {
            for (d, col) in model.v_range(i).enumerate() {
                k[(col, col)] = s.stiffness[d];
                c[(col, col)] = s.damping[d];
            }
        }
        if let JointKind::Modal(m) = body.joint.kind {
            for (d, col) in model.v_range(i).enumerate() {
                k[(col, col)] = m.stiffness[d];
                c[(col, col)] = m.damping[d];
            }
        }
    }
    Ok(LinearisedChain { h, k, c })
}

/// All eigen-frequencies (rad/s) of the linearised chain, ascending,
/// including the near-zero rigid-body ones.
pub fn chain_frequencies_rad_s(launcher: &Launcher) -> Result<Vec<f64>, SimError> {
    let LinearisedChain { h, k, .. } = linearised_chain(launcher)?;
    let chol = h.cholesky().ok_or_else(|| SimError::Config("joint-space inertia is not positive definite".into()))?;
    let sym = mass_normalised(&chol.l(), &k);
    let mut w: Vec<f64> = sym.symmetric_eigenvalues().iter().map(|l| l.max(0.0).sqrt()).collect();
    w.sort_by(f64::total_cmp);
    Ok(w)
}

/// `L⁻¹ X L⁻ᵀ` for the Cholesky factor `L` of `H` (symmetrised): the chain's stiffness or
/// damping in mass-normalised coordinates.
fn mass_normalised(l: &DMatrix<f64>, x: &DMatrix<f64>) -> DMatrix<f64> {
    let a = l.solve_lower_triangular(x).expect("non-singular L");
    let b = l.solve_lower_triangular(&a.transpose()).expect("non-singular L");
    0.5 * (&b + b.transpose())
}

/// The largest |λ| (rad/s) of the linearised chain with its joint damping, H q̈ + C q̇ + K q = 0
/// at the undeformed configuration: what bounds an explicit integrator's step. It exceeds the
/// highest undamped frequency where a joint's damping makes a local mode overdamped (one real
/// root beyond ω).
///
/// Computed in the undamped modes of the elastic joints: with K̃ = L⁻¹KL⁻ᵀ = Φ Ω² Φᵀ (H = LLᵀ)
/// and C̃ = L⁻¹CL⁻ᵀ, the free joint's six rigid-body directions are the common null space of
/// K̃ and C̃ (every spring joint has both a stiffness and a damping) and carry λ = 0 only, so
/// the spectrum that matters is that of [[0, Ω], [−Ω, −Φᵀ C̃ Φ]] on the elastic modes (similar to
/// [[0, I], [−Ω², −Φᵀ C̃ Φ]] by diag(Ω, I)). The first-order matrix of all the joints instead
/// holds a defective zero eigenvalue (six 2 × 2 Jordan blocks, q̇ = v, v̇ = 0 along the
/// rigid-body directions), on which the QR iterations of nalgebra (uncapped:
/// `synth validate --segments 10` hung) and of faer (`NoConvergence` at 1 s, 10 segments) both
/// failed (2026-12-22).
pub fn chain_spectral_radius_rad_s(launcher: &Launcher) -> Result<f64, SimError> {
    let LinearisedChain { h, k, c } = linearised_chain(launcher)?;
    let chol = h.cholesky().ok_or_else(|| SimError::Config("joint-space inertia is not positive definite".into()))?;
    let l = chol.l();
    let (kt, ct) = (mass_normalised(&l, &k), mass_normalised(&l, &c));
    let n = kt.nrows();
    let eig = kt.symmetric_eigen();
    let top = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    // The rigid-body directions: K̃'s null space, to round-off of the largest ω².
    let elastic: Vec<usize> = (0..eig.eigenvalues.len()).filter(|&i| eig.eigenvalues[i] > 1e-10 * top).collect();
    let m = elastic.len();
    if m == 0 {
        return Ok(0.0);
    }
    let phi = DMatrix::from_fn(n, m, |r, c| eig.eigenvectors[(r, elastic[c])]);
    let c_modal = phi.transpose() * &ct * &phi;
    let omega: Vec<f64> = elastic.iter().map(|&i| eig.eigenvalues[i].sqrt()).collect();
    let a = faer::Mat::<f64>::from_fn(2 * m, 2 * m, |i, j| match (i < m, j < m) {
        (true, true) => 0.0,
        (true, false) => {
            if j - m == i {
                omega[i]
            } else {
                0.0
            }
        }
        (false, true) => {
            if i - m == j {
                -omega[j]
            } else {
                0.0
            }
        }
        (false, false) => -c_modal[(i - m, j - m)],
    });
    let eigenvalues = a.eigenvalues().map_err(|e| {
        SimError::Config(format!(
            "spectral radius of the linearised {}-body chain ({m} elastic modes): the eigenvalue iteration failed ({e:?})",
            launcher.model.nbodies()
        ))
    })?;
    Ok(eigenvalues.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

/// The first `count` bending frequencies (rad/s): the chain's eigenvalues
/// above the rigid-body ones, one of each pitch/yaw pair.
pub fn bending_frequencies_rad_s(launcher: &Launcher, count: usize) -> Result<Vec<f64>, SimError> {
    let all = chain_frequencies_rad_s(launcher)?;
    let rigid = if launcher.model.has_free_joint() { 6 } else { 0 };
    Ok(all.iter().skip(rigid).step_by(2).take(count).copied().collect())
}

/// The largest relative error of the first three bending frequencies that a calibration may
/// leave (the simulator issue's 2 %): a flight whose chain cannot be calibrated closer fails.
pub const CALIBRATION_LIMIT: f64 = 0.02;

/// Legendre profile of the stiffness calibration at normalised station ξ ∈ [−1, 1].
fn profile(c: &[f64; 3], xi: f64) -> f64 {
    (c[0] + c[1] * xi + c[2] * (1.5 * xi * xi - 0.5)).exp()
}

/// Set the chain's joint stiffnesses to the discretisation's `k_j` times
/// `exp(c₀ + c₁ P₁(ξ_j) + c₂ P₂(ξ_j))` (ξ the joint station mapped to
/// [−1, 1]), damping `β k` as built.
pub fn apply_stiffness_profile(launcher: &mut Launcher, c: &[f64; 3]) -> Result<(), SimError> {
    let segs = &launcher.chain.segments;
    let (a, b) = (segs[0].start_m, segs[segs.len() - 1].end_m);
    let starts: Vec<f64> = segs.iter().map(|s| s.start_m).collect();
    for (i, start_m) in starts.iter().enumerate().skip(1) {
        let xi = 2.0 * (start_m - a) / (b - a) - 1.0;
        let k = launcher.chain.joint_stiffness_n_m_rad[i - 1] * profile(c, xi);
        let mut joint = launcher.model.body(i).joint;
        if let Some(s) = joint.spring.as_mut() {
            s.stiffness = [k; 2];
            s.damping = [launcher.beta_s * k; 2];
        }
        launcher.model.set_joint(i, joint)?;
    }
    launcher.stiffness_profile = *c;
    Ok(())
}

/// Calibrate the stiffness profile so that the first three bending
/// frequencies of `launcher` (its nozzle locked: the beam's configuration)
/// equal `targets_rad_s`: Newton on ln(ω_sim/ω_target) with a
/// forward-difference Jacobian, each step halved until the residual falls
/// (a full step from a coarse chain's start overshoots to profiles whose
/// frequencies are not finite: 10 segments at 1 s, found 2026-12-22).
/// Returns the coefficients and the largest remaining relative error; the
/// caller decides whether that is close enough ([`CALIBRATION_LIMIT`]).
pub fn calibrate_stiffness(launcher: &mut Launcher, targets_rad_s: &[f64]) -> Result<([f64; 3], f64), SimError> {
    if targets_rad_s.len() < 3 {
        return Err(SimError::Config("stiffness calibration needs three target modes".into()));
    }
    let residual = |l: &mut Launcher, c: &[f64; 3]| -> Result<[f64; 3], SimError> {
        apply_stiffness_profile(l, c)?;
        let w = bending_frequencies_rad_s(l, 3)?;
        Ok(std::array::from_fn(|k| (w.get(k).copied().unwrap_or(f64::NAN) / targets_rad_s[k]).ln()))
    };
    let norm = |f: &[f64; 3]| {
        let n = f.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n.is_finite() {
            n
        } else {
            f64::INFINITY
        }
    };
    let mut c = launcher.stiffness_profile;
    let mut f = residual(launcher, &c)?;
    if !norm(&f).is_finite() {
        return Err(SimError::Config(format!(
            "stiffness calibration: the start profile {c:?} gives frequencies that are not finite"
        )));
    }
    'newton: for _ in 0..20 {
        if f.iter().all(|x| x.abs() < 1e-5) {
            break;
        }
        let h = 1e-4;
        let mut jac = nalgebra::Matrix3::zeros();
        for j in 0..3 {
            let mut cj = c;
            cj[j] += h;
            let fj = residual(launcher, &cj)?;
            for i in 0..3 {
                jac[(i, j)] = (fj[i] - f[i]) / h;
            }
        }
        let step = jac
            .lu()
            .solve(&nalgebra::Vector3::from(f))
            .ok_or_else(|| SimError::Config("stiffness calibration: singular Jacobian".into()))?;
        let mut scale = 1.0;
        loop {
            let trial: [f64; 3] = std::array::from_fn(|j| c[j] - scale * step[j]);
            let f_trial = residual(launcher, &trial)?;
            if norm(&f_trial) < norm(&f) {
                (c, f) = (trial, f_trial);
                break;
            }
            scale *= 0.5;
            if scale < 1e-4 {
                break 'newton;
            }
        }
    }
    // leave the launcher at the best profile found (the last trial may be another)
    apply_stiffness_profile(launcher, &c)?;
    let worst = f.iter().map(|x| x.exp_m1().abs()).fold(0.0, f64::max);
    Ok((c, worst))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::launcher::LauncherConfig;
    use crate::vehicle::Vehicle;
    use nalgebra::Vector3;

    /// The modal route against the first-order matrix [[0, I], [−H⁻¹K, −H⁻¹C]] of all the joints,
    /// on chains where faer's QR converges on that matrix: the same spectral radius to 1e-8.
    #[test]
    fn sim_spectral_radius_in_elastic_modes_matches_the_full_first_order_matrix() {
        let v = Vehicle::embedded().unwrap();
        for (segments, t) in [(12, 50.0), (20, 50.0), (20, 99.0)] {
            let mut l =
                Launcher::build(&v, 1.0, LauncherConfig { segments, ..LauncherConfig::default() }, Vector3::zeros())
                    .unwrap();
            l.update_mass(&v, t).unwrap();
            l.calibrate(&v, t).unwrap();
            let rho = chain_spectral_radius_rad_s(&l).unwrap();
            let LinearisedChain { h, k, c } = linearised_chain(&l).unwrap();
            let n = h.nrows();
            let chol = h.cholesky().unwrap();
            let (hk, hc) = (chol.solve(&k), chol.solve(&c));
            let a = faer::Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
                (true, true) => 0.0,
                (true, false) => f64::from(j - n == i),
                (false, true) => -hk[(i - n, j)],
                (false, false) => -hc[(i - n, j - n)],
            });
            let full = a.eigenvalues().unwrap().iter().map(|z| z.norm()).fold(0.0, f64::max);
            println!("{segments} segments at {t} s: modal {rho:.3} rad/s, full {full:.3} rad/s");
            assert!((rho - full).abs() <= 1e-8 * full, "{segments} segments at {t} s: {rho} against {full}");
        }
    }
}
