//! The joint-space inertia matrix by the composite-rigid-body algorithm,
//! Featherstone 2008 Table 6.2 (CRBA), and the "Lagrange route" of
//! forward dynamics: `H q̈ = τ − C` with `C` from RNEA (ch. 6, the joint-space equation of motion) solved by
//! a dense Cholesky factorisation, O(n³) — the formulation the paper
//! (Sec. 3.2.1, Eq. 3-17) compares with the Order(n) one.

use super::model::{MultibodyModel, Workspace};
use super::spatial::Force;
use super::MultibodyError;
use nalgebra::DMatrix;

/// `H(q)` by CRBA into the workspace (read it with
/// [`Workspace::mass_matrix`]). Runs the outward kinematics for `q`.
pub fn mass_matrix<'w>(
    model: &MultibodyModel,
    ws: &'w mut Workspace,
    q: &[f64],
) -> Result<&'w DMatrix<f64>, MultibodyError> {
    super::kinematics::position_pass(model, ws, q)?;
    crba(model, ws);
    Ok(&ws.h)
}

/// Table 6.2: `IC_i = I_i`; inward `IC_λ += Xupᵀ IC_i Xup`; then per joint
/// column `F = IC_i S_i`, `H_ii = Sᵢᵀ F`, and walking to the root
/// `F = Xup_jᵀ F`, `H_ij = Fᵀ S_j`, `H_ji = H_ijᵀ`. Needs `x_up` and `s`.
pub(crate) fn crba(model: &MultibodyModel, ws: &mut Workspace) {
    let n = model.nbodies();
    for i in 0..n {
        ws.ic[i] = model.body(i).inertia;
    }
    for i in (0..n).rev() {
        if let Some(p) = model.body(i).parent {
            let t = ws.ic[i].tr_transform(&ws.x_up[i]);
            ws.ic[p] = ws.ic[p].add(&t);
        }
    }
    ws.h.fill(0.0);
    for i in 0..n {
        let vi = model.v_range(i);
        for k in 0..vi.len() {
            let col = vi.start + k;
            let mut f: Force = ws.ic[i].mul_motion(&ws.s[i].column(k).into_owned());
            for l in 0..vi.len() {
                ws.h[(vi.start + l, col)] = ws.s[i].column(l).dot(&f);
            }
            // the joint's armature (a modal joint's generalised masses)
            ws.h[(col, col)] += model.body(i).joint.armature(k);
            let mut j = i;
            while let Some(p) = model.body(j).parent {
                f = ws.x_up[j].tr_apply_force(&f);
                j = p;
                let vj = model.v_range(j);
                for l in 0..vj.len() {
                    let hij = ws.s[j].column(l).dot(&f);
                    ws.h[(vj.start + l, col)] = hij;
                    ws.h[(col, vj.start + l)] = hij;
                }
            }
        }
    }
}

/// `q̈` by the Lagrange route: CRBA for `H`, RNEA for `C`, and the Cholesky
/// solve of `H q̈ = τ − C` (same inputs and conventions as
/// [`super::aba::aba`]).
pub fn forward_dynamics_crba(
    model: &MultibodyModel,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    f_ext: Option<&[Force]>,
    qdd: &mut [f64],
) -> Result<(), MultibodyError> {
    model.check_forward_dynamics_call(ws, q, qd, tau, f_ext, qdd)?;
    // C = RNEA(q, q̇, 0) − τ_passive (this also leaves Xup and S for CRBA).
    let mut bias = std::mem::take(&mut ws.bias);
    super::rnea::rnea(model, ws, q, qd, None, f_ext, &mut bias);
    for (k, x) in qdd.iter_mut().enumerate() {
        *x = tau[k] - bias[k];
    }
    ws.bias = bias;
    model.add_passive(q, qd, 1.0, qdd);
    crba(model, ws);
    ws.chol.copy_from(&ws.h);
    cholesky_in_place(&mut ws.chol).map_err(|(column, pivot)| MultibodyError::MassMatrixNotPd { column, pivot })?;
    cholesky_solve(&ws.chol, qdd);
    Ok(())
}

/// Dense Cholesky `H = L Lᵀ` in place (lower triangle; the strict upper
/// triangle is left as it was and never read), left-looking on the
/// column-major storage so that every inner loop runs down a contiguous
/// column. No allocation. Returns the column and pivot where `H` fails to
/// be positive definite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), (usize, f64)> {
    let n = a.nrows();
    assert_eq!(n, a.ncols(), "cholesky_in_place needs a square matrix");
    let scale = (0..n).map(|k| a[(k, k)].abs()).fold(0.0, f64::max);
    let s = a.as_mut_slice();
    for j in 0..n {
        let (left, right) = s.split_at_mut(j * n);
        let col_j = &mut right[..n];
        // Column j (diagonal included) minus Σ_k<j L_jk · column k.
        for k in 0..j {
            let col_k = &left[k * n..(k + 1) * n];
            let ljk = col_k[j];
            if ljk != 0.0 {
                for (x, y) in col_j[j..].iter_mut().zip(&col_k[j..]) {
                    *x -= y * ljk;
                }
            }
        }
        let d = col_j[j];
        if d.is_nan() || d <= 1e-14 * scale {
            return Err((j, d));
        }
        let ljj = d.sqrt();
        col_j[j] = ljj;
        for x in &mut col_j[j + 1..] {
            *x /= ljj;
        }
    }
    Ok(())
}

/// Solve `L Lᵀ x = b` in place with the factor of [`cholesky_in_place`]
/// (both sweeps walk contiguous columns of `L`).
pub fn cholesky_solve(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    let s = l.as_slice();
    // L y = b, column by column.
    for k in 0..n {
        let col = &s[k * n..(k + 1) * n];
        let yk = b[k] / col[k];
        b[k] = yk;
        for (x, lik) in b[k + 1..].iter_mut().zip(&col[k + 1..]) {
            *x -= lik * yk;
        }
    }
    // Lᵀ x = y: x_i = (y_i − Σ_k>i L_ki x_k) / L_ii.
    for i in (0..n).rev() {
        let col = &s[i * n..(i + 1) * n];
        let dot: f64 = col[i + 1..].iter().zip(&b[i + 1..]).map(|(a, x)| a * x).sum();
        b[i] = (b[i] - dot) / col[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::energy::kinetic_energy;
    use crate::multibody::rnea::inverse_dynamics;
    use crate::multibody::testutil::Rng;
    use nalgebra::Vector3;

    #[test]
    fn multibody_crba_mass_matrix_is_spd_and_matches_rnea_columns() {
        let mut rng = Rng::new(31);
        for t in 0..30 {
            let n = 2 + rng.below(20);
            // No gravity or springs: then ID(q, 0, e_j) is column j of H.
            let model = rng.tree(n, t % 3 != 2, false, Vector3::zeros());
            let mut ws = Workspace::new(&model);
            let (q, v) = rng.state(&model, 1.0);
            let h = mass_matrix(&model, &mut ws, &q).unwrap().clone();
            let nv = model.nv();
            let scale = h.abs().max();
            assert!((&h - h.transpose()).abs().max() <= 1e-14 * scale, "H not symmetric");
            let eig = h.clone().symmetric_eigen().eigenvalues;
            assert!(eig.min() > 0.0, "tree {t}: H not positive definite, λmin = {}", eig.min());
            let zero = vec![0.0; nv];
            let mut col = vec![0.0; nv];
            for j in 0..nv {
                let mut e = vec![0.0; nv];
                e[j] = 1.0;
                inverse_dynamics(&model, &mut ws, &q, &zero, &e, None, &mut col).unwrap();
                for i in 0..nv {
                    assert!(
                        (col[i] - h[(i, j)]).abs() < 1e-11 * scale,
                        "H[{i},{j}] = {} vs RNEA {}",
                        h[(i, j)],
                        col[i]
                    );
                }
            }
            // ½ vᵀ H v is the kinetic energy.
            let vv = nalgebra::DVector::from_column_slice(&v);
            let t_h = 0.5 * vv.dot(&(&h * &vv));
            let t_b = kinetic_energy(&model, &mut ws, &q, &v).unwrap();
            assert!((t_h - t_b).abs() < 1e-12 * t_b.max(1.0), "½vᵀHv = {t_h}, Σ½vᵀIv = {t_b}");
        }
    }

    #[test]
    fn multibody_crba_cholesky_solves() {
        let mut rng = Rng::new(33);
        for n in [1, 2, 7, 30] {
            let a = nalgebra::DMatrix::from_fn(n, n, |_, _| rng.uniform(-1.0, 1.0));
            let spd = &a * a.transpose() + nalgebra::DMatrix::identity(n, n) * 0.1;
            let b: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let mut l = spd.clone();
            cholesky_in_place(&mut l).unwrap();
            let mut x = b.clone();
            cholesky_solve(&l, &mut x);
            let r = &spd * nalgebra::DVector::from_column_slice(&x) - nalgebra::DVector::from_column_slice(&b);
            assert!(r.norm() < 1e-12, "n = {n}: residual {}", r.norm());
        }
        let mut bad = nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert_eq!(cholesky_in_place(&mut bad).unwrap_err().0, 1);
    }
}
