//! Multi-model eigenstructure assignment by static output feedback
//! (paper section 4.2.1; Magni, *Robust Modal Control*, 2002, ch. 3 and 5).
//!
//! For a model (A, B, C) and a wanted eigenvalue λ, every closed-loop
//! eigenvector v with its input direction w = K C v satisfies
//! [A − λI, B] [v; w] = 0, so the admissible pairs span the null space N(λ)
//! of that n × (n + m) matrix (dimension m for λ not an eigenvalue of A).
//! The design picks, in N(λ), the member closest to the wanted shape. The
//! gain then follows from the linear equations K C v_i = w_i, one per
//! assigned eigenvalue (complex pairs through their real and imaginary
//! parts). Several models share one K through the augmented outputs
//! [C; δ1 C; δ2 C] of Eq. 4-37, 4-42, 4-44: K = [K0 K1 K2].

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};
use num_complex::Complex64;

/// The eigenvector shape wanted for one eigenvalue.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Decoupled: the mode has no component in the other plane's states
    /// (as small as the admissible subspace allows, least squares), the
    /// `own` and `other` index sets naming the two planes.
    Decoupled { own: Vec<usize>, other: Vec<usize> },
    /// As close as possible (least squares) to a given vector, for example
    /// the LQR seed's closed-loop eigenvector.
    Like(Vec<Complex64>),
    /// As close as possible (least squares) to `v` on the states `rows` (one entry of `v` per
    /// row), the other states free: the LQR seed's eigenvector of the rigid design model,
    /// wanted on a plant that has more states (the roll-off filter ahead of its inputs).
    LikeOn { rows: Vec<usize>, v: Vec<Complex64> },
}

/// One eigenvalue to assign (a complex λ stands for its conjugate pair).
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub lambda: Complex64,
    pub shape: Shape,
    /// For messages: "λ1,2", "lqr:3", ...
    pub label: String,
}

/// One treated model: its matrices, its augmented output matrix, its targets.
#[derive(Debug, Clone)]
pub struct ModelAssignment {
    pub label: String,
    pub a: Mat<f64>,
    pub b: Mat<f64>,
    /// [C; δ1 C; δ2 C; ...] at this model's scheduling values.
    pub c_aug: Mat<f64>,
    pub targets: Vec<Target>,
}

/// Failures of the assignment, each naming the model and the eigenvalue.
#[derive(Debug, thiserror::Error)]
pub enum AssignmentError {
    #[error("model {model}: {count} eigenvalues requested (conjugates counted) but the model has {n} states")]
    TooManyEigenvalues { model: String, count: usize, n: usize },
    #[error("model {model}, eigenvalue {label} = {re}{im:+}j is in the right half plane")]
    Unstable { model: String, label: String, re: f64, im: f64 },
    #[error("model {model}, eigenvalue {label}: the admissible subspace is degenerate ({reason})")]
    Degenerate { model: String, label: String, reason: String },
    #[error("the assignment equations are incompatible: model {model}, eigenvalue {label} is met only to a relative residual of {residual:.2e}")]
    Incompatible { model: String, label: String, residual: f64 },
    #[error("numerical failure: {0}")]
    Numerical(String),
}

/// The admissible vectors chosen for one target.
#[derive(Debug, Clone)]
pub struct Chosen {
    pub v: Vec<Complex64>,
    pub w: Vec<Complex64>,
}

/// The gain found and how well each constraint is met.
#[derive(Debug, Clone)]
pub struct Assignment {
    /// m × q, q = rows of the augmented output matrices
    pub k: Mat<f64>,
    /// max over constraints of ‖K C v − w‖ / ‖w‖
    pub residual_rel: f64,
    /// (model, target label, residual) per constraint
    pub residuals: Vec<(String, String, f64)>,
    pub equations: usize,
    pub unknowns: usize,
}

/// Orthonormal basis of the null space of [A − λI, B], split as (N_v, N_w).
pub fn admissible_subspace(
    a: &Mat<f64>,
    b: &Mat<f64>,
    lambda: Complex64,
) -> Result<(Mat<Complex64>, Mat<Complex64>), String> {
    let (n, m) = (a.nrows(), b.ncols());
    let mut s = Mat::<Complex64>::zeros(n, n + m);
    for i in 0..n {
        for j in 0..n {
            s[(i, j)] = Complex64::new(a[(i, j)], 0.0) - if i == j { lambda } else { Complex64::new(0.0, 0.0) };
        }
        for j in 0..m {
            s[(i, n + j)] = Complex64::new(b[(i, j)], 0.0);
        }
    }
    let svd = s.svd().map_err(|e| format!("SVD failed: {e:?}"))?;
    let v = svd.V();
    // singular values in non-increasing order: the last m right vectors span the null space
    let sv: Vec<f64> = (0..n).map(|i| svd.S()[i].re).collect();
    if sv[n - 1] < 1e-12 * sv[0] {
        return Err(format!("[A − λI, B] loses rank (σ_min/σ_max = {:.1e}): λ is uncontrollable", sv[n - 1] / sv[0]));
    }
    let nv = Mat::from_fn(n, m, |i, j| v[(i, n + j)]);
    let nw = Mat::from_fn(m, m, |i, j| v[(n + i, n + j)]);
    Ok((nv, nw))
}

/// The admissible (v, w) closest to the wanted shape.
pub fn choose(a: &Mat<f64>, b: &Mat<f64>, target: &Target) -> Result<Chosen, String> {
    let (nv, nw) = admissible_subspace(a, b, target.lambda)?;
    let (n, m) = (nv.nrows(), nv.ncols());
    let z: Vec<Complex64> = match &target.shape {
        Shape::Decoupled { own, other } => {
            // min ‖E_other N_v z‖² relative to ‖E_own N_v z‖²: the smallest
            // eigenpair of the Hermitian pencil (G_other, G_own + G_other). The
            // sum is positive definite even where one admissible direction has
            // no component in the wanted plane (decoupled planes at P0 = 0).
            let gram = |rows: &[usize]| {
                Mat::from_fn(m, m, |i, j| rows.iter().map(|&r| nv[(r, i)].conj() * nv[(r, j)]).sum::<Complex64>())
            };
            let (g_other, g_own) = (gram(other), gram(own));
            let g_den = &g_own + &g_other;
            let llt = g_den
                .llt(Side::Lower)
                .map_err(|_| "neither plane is reachable in the admissible subspace".to_string())?;
            let l = llt.L();
            // H = L⁻¹ G_other L⁻ᴴ, solved column by column with triangular solves
            let linv = l.to_owned().partial_piv_lu().inverse();
            let h = &linv * &g_other * linv.adjoint();
            let h = Mat::from_fn(m, m, |i, j| 0.5 * (h[(i, j)] + h[(j, i)].conj()));
            let eig = h.self_adjoint_eigen(Side::Lower).map_err(|e| format!("eigen failed: {e:?}"))?;
            let y = eig.U().col(0).to_owned();
            let z = linv.adjoint() * &y;
            (0..m).map(|i| z[i]).collect()
        }
        Shape::Like(vd) => {
            if vd.len() != n {
                return Err(format!("wanted vector has {} entries, the model {n} states", vd.len()));
            }
            closest_on(&nv, &(0..n).collect::<Vec<_>>(), vd)
        }
        Shape::LikeOn { rows, v: vd } => {
            if vd.len() != rows.len() || rows.iter().any(|&r| r >= n) {
                return Err(format!(
                    "wanted vector has {} entries on {} rows (largest {:?}), the model {n} states",
                    vd.len(),
                    rows.len(),
                    rows.iter().max()
                ));
            }
            closest_on(&nv, rows, vd)
        }
    };
    let mut v: Vec<Complex64> = (0..n).map(|r| (0..m).map(|j| nv[(r, j)] * z[j]).sum()).collect();
    let mut w: Vec<Complex64> = (0..m).map(|r| (0..m).map(|j| nw[(r, j)] * z[j]).sum()).collect();
    // scale: unit norm, largest component real positive (for a real λ the
    // vector is then real up to rounding)
    let norm = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    if norm.is_nan() || norm <= 1e-300 {
        return Err("the chosen eigenvector vanishes".into());
    }
    let big = v.iter().copied().max_by(|x, y| x.norm().total_cmp(&y.norm())).expect("n > 0");
    let phase = big.conj() / big.norm() / norm;
    for x in v.iter_mut().chain(w.iter_mut()) {
        *x *= phase;
    }
    if target.lambda.im == 0.0 {
        // [A − λI, B] is real, so the real part of an admissible pair is admissible; it is also
        // as close to a real wanted shape, but no longer of unit norm when the subspace gave a
        // complex combination (a repeated direction): scale it again, then check the pair.
        let dropped = v.iter().chain(&w).map(|x| x.im * x.im).sum::<f64>().sqrt();
        for x in v.iter_mut().chain(w.iter_mut()) {
            x.im = 0.0;
        }
        let norm = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= 1e-6 {
            return Err(format!("the real eigenvector vanishes once its imaginary part ({dropped:.2e}) is dropped"));
        }
        for x in v.iter_mut().chain(w.iter_mut()) {
            *x /= norm;
        }
    }
    let residual = admissibility_residual(a, b, target.lambda, &v, &w);
    if residual.is_nan() || residual > 1e-9 {
        return Err(format!("the chosen pair leaves ‖(A − λI) v + B w‖ = {residual:.2e} (unit v)"));
    }
    Ok(Chosen { v, w })
}

/// ‖(A − λI) v + B w‖ for an admissible pair (v, w), 0 up to rounding.
fn admissibility_residual(a: &Mat<f64>, b: &Mat<f64>, lambda: Complex64, v: &[Complex64], w: &[Complex64]) -> f64 {
    (0..a.nrows())
        .map(|i| {
            let av: Complex64 = (0..a.ncols()).map(|j| a[(i, j)] * v[j]).sum();
            let bw: Complex64 = (0..b.ncols()).map(|j| b[(i, j)] * w[j]).sum();
            (av - lambda * v[i] + bw).norm_sqr()
        })
        .sum::<f64>()
        .sqrt()
}

/// The combination z of the admissible directions `nv` whose rows `rows` come closest to `vd`
/// (least squares min ‖E N_v z − v_d‖, normal equations of size m × m).
fn closest_on(nv: &Mat<Complex64>, rows: &[usize], vd: &[Complex64]) -> Vec<Complex64> {
    let m = nv.ncols();
    let g = Mat::from_fn(m, m, |i, j| rows.iter().map(|&r| nv[(r, i)].conj() * nv[(r, j)]).sum::<Complex64>());
    let rhs = Mat::from_fn(m, 1, |i, _| rows.iter().zip(vd).map(|(&r, &x)| nv[(r, i)].conj() * x).sum::<Complex64>());
    let z = g.partial_piv_lu().solve(&rhs);
    (0..m).map(|i| z[(i, 0)]).collect()
}

/// Solve K [C_aug,j v_i] = [w_i] over every model j and target i.
pub fn assign(models: &[ModelAssignment]) -> Result<Assignment, AssignmentError> {
    let m = models.first().map(|x| x.b.ncols()).ok_or_else(|| AssignmentError::Numerical("no model".into()))?;
    let q = models[0].c_aug.nrows();
    // columns of the real equations: (model, label, C_aug v column, w column)
    let mut cols: Vec<(usize, usize, Vec<f64>, Vec<f64>)> = Vec::new();
    for (jm, model) in models.iter().enumerate() {
        let n = model.a.nrows();
        let count: usize = model.targets.iter().map(|t| if t.lambda.im != 0.0 { 2 } else { 1 }).sum();
        if count > n {
            return Err(AssignmentError::TooManyEigenvalues { model: model.label.clone(), count, n });
        }
        for (it, t) in model.targets.iter().enumerate() {
            if t.lambda.re >= 0.0 {
                return Err(AssignmentError::Unstable {
                    model: model.label.clone(),
                    label: t.label.clone(),
                    re: t.lambda.re,
                    im: t.lambda.im,
                });
            }
            let ch = choose(&model.a, &model.b, t).map_err(|reason| AssignmentError::Degenerate {
                model: model.label.clone(),
                label: t.label.clone(),
                reason,
            })?;
            let cv: Vec<Complex64> =
                (0..q).map(|r| (0..n).map(|c| Complex64::new(model.c_aug[(r, c)], 0.0) * ch.v[c]).sum()).collect();
            cols.push((jm, it, cv.iter().map(|x| x.re).collect(), ch.w.iter().map(|x| x.re).collect()));
            if t.lambda.im != 0.0 {
                cols.push((jm, it, cv.iter().map(|x| x.im).collect(), ch.w.iter().map(|x| x.im).collect()));
            }
        }
    }
    let ne = cols.len();
    // Mᵀ Kᵀ = Wᵀ: ne equations for each of the m rows of K, q unknowns each
    let mt = Mat::from_fn(ne, q, |i, j| cols[i].2[j]);
    let wt = Mat::from_fn(ne, m, |i, j| cols[i].3[j]);
    let svd =
        mt.thin_svd().map_err(|e| AssignmentError::Numerical(format!("SVD of the assignment equations: {e:?}")))?;
    let (u, s, v) = (svd.U(), svd.S(), svd.V());
    let r = s.column_vector().nrows();
    let smax = (0..r).map(|i| s[i]).fold(0.0, f64::max);
    let tol = smax * 1e-12 * (ne.max(q) as f64);
    // pseudo-inverse solve: minimum norm when under-determined, least squares when over
    let mut kt = Mat::<f64>::zeros(q, m);
    for i in 0..r {
        if s[i] > tol {
            for c in 0..m {
                let coef: f64 = (0..ne).map(|e| u[(e, i)] * wt[(e, c)]).sum::<f64>() / s[i];
                for j in 0..q {
                    kt[(j, c)] += coef * v[(j, i)];
                }
            }
        }
    }
    let k = kt.transpose().to_owned();
    let mut residuals = Vec::with_capacity(ne);
    let mut worst: f64 = 0.0;
    for (jm, it, cv, w) in &cols {
        let mut err = 0.0;
        let mut wn = 0.0;
        for c in 0..m {
            let kc: f64 = (0..q).map(|j| k[(c, j)] * cv[j]).sum();
            err += (kc - w[c]).powi(2);
            wn += w[c] * w[c];
        }
        let rel = (err / wn.max(1e-300)).sqrt();
        worst = worst.max(rel);
        residuals.push((models[*jm].label.clone(), models[*jm].targets[*it].label.clone(), rel));
    }
    Ok(Assignment { k, residual_rel: worst, residuals, equations: ne * m, unknowns: q * m })
}

impl Assignment {
    /// Refuse a solution that leaves a constraint unmet beyond `tol`.
    pub fn require_exact(&self, tol: f64) -> Result<(), AssignmentError> {
        if let Some((model, label, r)) = self.residuals.iter().filter(|x| x.2 > tol).max_by(|a, b| a.2.total_cmp(&b.2))
        {
            return Err(AssignmentError::Incompatible { model: model.clone(), label: label.clone(), residual: *r });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    fn eig_close(a: &Mat<f64>, want: Complex64) -> f64 {
        let ev = a.eigenvalues().unwrap();
        ev.iter().map(|z| (Complex64::new(z.re, z.im) - want).norm()).fold(f64::INFINITY, f64::min) / want.norm()
    }

    /// SISO state feedback on a double integrator: s² + k2 s + k1 with u = K x.
    /// Placing the poles −1 ± j (s² + 2s + 2) needs K = [−2, −2] (closed form).
    #[test]
    fn double_integrator_pole_placement_matches_the_closed_form() {
        let a = Mat::from_fn(2, 2, |i, j| if i == 0 && j == 1 { 1.0 } else { 0.0 });
        let b = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
        let model = ModelAssignment {
            label: "di".into(),
            a: a.clone(),
            b: b.clone(),
            c_aug: Mat::identity(2, 2),
            targets: vec![Target {
                lambda: c(-1.0, 1.0),
                shape: Shape::Like(vec![c(1.0, 0.0), c(-1.0, 1.0)]),
                label: "l".into(),
            }],
        };
        let asg = assign(&[model]).unwrap();
        assert!((asg.k[(0, 0)] + 2.0).abs() < 1e-12 && (asg.k[(0, 1)] + 2.0).abs() < 1e-12, "{:?}", asg.k);
        assert!(asg.residual_rel < 1e-12);
    }

    /// Two decoupled double integrators (pitch-like and yaw-like planes):
    /// decoupled shapes are exactly achievable, and the closed loop has the
    /// wanted eigenvalues with eigenvectors confined to their plane.
    #[test]
    fn decoupled_assignment_on_two_planes() {
        // states [x1, v1, x2, v2], inputs [u1, u2], a small coupling in A
        let mut a = Mat::<f64>::zeros(4, 4);
        a[(0, 1)] = 1.0;
        a[(2, 3)] = 1.0;
        a[(1, 3)] = 0.3; // coupling, as a roll rate would
        a[(3, 1)] = -0.3;
        let b = Mat::from_fn(4, 2, |i, j| if (i, j) == (1, 0) || (i, j) == (3, 1) { 1.0 } else { 0.0 });
        let p1 = vec![0, 1];
        let p2 = vec![2, 3];
        let d1 = Shape::Decoupled { own: p1.clone(), other: p2.clone() };
        let d2 = Shape::Decoupled { own: p2, other: p1 };
        let targets = vec![
            Target { lambda: c(-2.0, 1.0), shape: d1, label: "λ1,2".into() },
            Target { lambda: c(-3.0, 2.0), shape: d2, label: "λ3,4".into() },
        ];
        let model = ModelAssignment {
            label: "m".into(),
            a: a.clone(),
            b: b.clone(),
            c_aug: Mat::identity(4, 4),
            targets: targets.clone(),
        };
        let asg = assign(&[model]).unwrap();
        asg.require_exact(1e-10).unwrap();
        let acl = &a + &b * &asg.k;
        assert!(eig_close(&acl, c(-2.0, 1.0)) < 1e-10);
        assert!(eig_close(&acl, c(-3.0, -2.0)) < 1e-10);
        // The chosen eigenvectors are confined to their plane, where exact decoupling exists
        // (v = [1, λ] on the own plane, w = [λ², ∓0.3 λ]: A v − λ v + B w = 0), and they are
        // eigenvectors of the closed loop.
        for (t, own, other) in [(&targets[0], [0, 1], [2, 3]), (&targets[1], [2, 3], [0, 1])] {
            let v = choose(&a, &b, t).unwrap().v;
            let norm = v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            for r in other {
                assert!(v[r].norm() < 1e-12 * norm, "{}: v[{r}] = {} off its plane", t.label, v[r]);
            }
            let (x, rate) = (v[own[0]], v[own[1]]);
            assert!((rate - t.lambda * x).norm() < 1e-12 * norm, "{}: v = {v:?} is not ∝ [1, λ]", t.label);
            let av: Vec<Complex64> =
                (0..4).map(|i| (0..4).map(|j| v[j] * acl[(i, j)]).sum::<Complex64>() - t.lambda * v[i]).collect();
            let res = av.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            assert!(res < 1e-10 * norm, "{}: (A + BK) v − λ v = {res:e}", t.label);
        }
    }

    /// Self-scheduling: two models differing by the coupling, one K0 + δ K1
    /// placing the same poles on both (Eq. 4-36, 4-37).
    #[test]
    fn scheduled_gain_serves_two_models() {
        let make = |k: f64| {
            let mut a = Mat::<f64>::zeros(2, 2);
            a[(0, 1)] = 1.0;
            a[(1, 0)] = k; // an aerodynamic-instability-like term
            a
        };
        let b = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
        let mut models = Vec::new();
        for (k, delta) in [(1.0, -1.0), (4.0, 1.0)] {
            let c_aug = Mat::from_fn(4, 2, |i, j| {
                if i % 2 == j {
                    if i < 2 {
                        1.0
                    } else {
                        delta
                    }
                } else {
                    0.0
                }
            });
            let ev = vec![c(1.0, 0.0), c(-1.5, 1.0)];
            models.push(ModelAssignment {
                label: format!("k={k}"),
                a: make(k),
                b: b.clone(),
                c_aug,
                targets: vec![Target { lambda: c(-1.5, 1.0), shape: Shape::Like(ev), label: "λ".into() }],
            });
        }
        let asg = assign(&models).unwrap();
        asg.require_exact(1e-10).unwrap();
        for (k, delta) in [(1.0, -1.0), (4.0, 1.0)] {
            let kk = Mat::from_fn(1, 2, |_, j| asg.k[(0, j)] + delta * asg.k[(0, 2 + j)]);
            let acl = make(k) + &b * &kk;
            assert!(eig_close(&acl, c(-1.5, 1.0)) < 1e-10, "k={k}");
        }
        // and K0 alone cannot do both: the scheduled term is really used
        assert!((0..2).map(|j| asg.k[(0, 2 + j)].abs()).sum::<f64>() > 1e-3);
    }

    #[test]
    fn refusals_name_the_model_and_eigenvalue() {
        let a = Mat::<f64>::zeros(2, 2);
        let b = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
        let t = |re: f64, im: f64, l: &str| Target {
            lambda: c(re, im),
            shape: Shape::Like(vec![c(1.0, 0.0); 2]),
            label: l.into(),
        };
        let m = |targets| ModelAssignment {
            label: "(55 s, 20 deg/s)".into(),
            a: a.clone(),
            b: b.clone(),
            c_aug: Mat::identity(2, 2),
            targets,
        };
        let e = assign(&[m(vec![t(1.0, 0.0, "λ5")])]).unwrap_err().to_string();
        assert!(e.contains("(55 s, 20 deg/s)") && e.contains("λ5") && e.contains("right half plane"), "{e}");
        let e = assign(&[m(vec![t(-1.0, 1.0, "a"), t(-2.0, 0.0, "b")])]).unwrap_err().to_string();
        assert!(e.contains("3 eigenvalues") && e.contains("2 states") && e.contains("(55 s, 20 deg/s)"), "{e}");
        // two real eigenvalues with one input and full-state feedback on a 2-state
        // system, asking for a third constraint through a second model that
        // contradicts the first: over-determined, residual reported
        let m2 = ModelAssignment {
            label: "other".into(),
            a: a.clone(),
            b: b.clone(),
            c_aug: Mat::identity(2, 2),
            targets: vec![t(-5.0, 0.0, "λx")],
        };
        let asg = assign(&[m(vec![t(-1.0, 0.0, "λ1"), t(-2.0, 0.0, "λ2")]), m2]).unwrap();
        let e = asg.require_exact(1e-8).unwrap_err().to_string();
        assert!(e.contains("incompatible"), "{e}");
        // the worst residual, named by its model and eigenvalue, and its value
        let (model, label, r) =
            asg.residuals.iter().max_by(|a, b| a.2.total_cmp(&b.2)).expect("residuals are reported").clone();
        assert!(r > 1e-8, "{:?}", asg.residuals);
        assert!(
            ["(55 s, 20 deg/s)", "other"].contains(&model.as_str()) && ["λ1", "λ2", "λx"].contains(&label.as_str()),
            "{model} {label}"
        );
        assert!(
            e.contains(&format!("model {model}, eigenvalue {label}")) && e.contains(&format!("residual of {r:.2e}")),
            "{e}"
        );
    }

    /// A real eigenvalue whose decoupled optimum is a whole plane (three integrators, every
    /// state an input, the wanted plane two of them): any member of that plane is optimal, and
    /// the one returned must still be real, of unit norm, admissible and out of the other plane.
    #[test]
    fn a_real_eigenvalue_with_a_repeated_optimum_gets_a_real_unit_admissible_vector() {
        let (a, b) = (Mat::<f64>::zeros(3, 3), Mat::<f64>::identity(3, 3));
        let lambda = c(-2.0, 0.0);
        let t = Target { lambda, shape: Shape::Decoupled { own: vec![0, 1], other: vec![2] }, label: "λ".into() };
        let ch = choose(&a, &b, &t).unwrap();
        let norm = ch.v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-12, "‖v‖ = {norm}");
        assert!(ch.v.iter().chain(&ch.w).all(|x| x.im == 0.0), "{:?}", ch.v);
        assert!(ch.v[2].norm() < 1e-12, "{:?}", ch.v);
        // here (A − λI) v + B w = 2 v + w
        assert!(ch.v.iter().zip(&ch.w).all(|(v, w)| (2.0 * v + w).norm() < 1e-12), "{:?} {:?}", ch.v, ch.w);
        assert!(admissibility_residual(&a, &b, lambda, &ch.v, &ch.w) < 1e-12);
        assert!(admissibility_residual(&a, &b, lambda, &ch.v, &[c(1.0, 0.0); 3]) > 0.1);
    }

    /// Two double integrators, each behind a first-order lag (the roll-off ahead of the plant):
    /// states [f1, f2, x1, v1, x2, v2], the lags unmeasured. A shape wanted on the rigid rows
    /// only ([x1, v1] = [1, λ], the other plane 0) is reached exactly there, the lag rows left
    /// to the dynamics (f1 = λ² x1); the closed loop has the eigenvalues and that eigenvector.
    #[test]
    fn shape_on_some_rows_leaves_the_others_free() {
        let lag = 8.0;
        let mut a = Mat::<f64>::zeros(6, 6);
        a[(0, 0)] = -lag;
        a[(1, 1)] = -lag;
        a[(2, 3)] = 1.0;
        a[(4, 5)] = 1.0;
        a[(3, 0)] = 1.0;
        a[(5, 1)] = 1.0;
        a[(3, 5)] = 0.2; // a coupling the decoupled shape must undo
        let b = Mat::from_fn(6, 2, |i, j| if i == j { lag } else { 0.0 });
        let c_aug = Mat::from_fn(4, 6, |i, j| if j == i + 2 { 1.0 } else { 0.0 });
        let rows = vec![2, 3, 4, 5];
        let (l1, l2) = (c(-1.0, 1.0), c(-1.5, 0.5));
        let targets = vec![
            Target {
                lambda: l1,
                shape: Shape::LikeOn { rows: rows.clone(), v: vec![c(1.0, 0.0), l1, c(0.0, 0.0), c(0.0, 0.0)] },
                label: "λ1,2".into(),
            },
            Target {
                lambda: l2,
                shape: Shape::LikeOn { rows: rows.clone(), v: vec![c(0.0, 0.0), c(0.0, 0.0), c(1.0, 0.0), l2] },
                label: "λ3,4".into(),
            },
        ];
        let chosen = choose(&a, &b, &targets[0]).unwrap();
        let r = chosen.v[3] / chosen.v[2];
        assert!((r - l1).norm() < 1e-12, "v1/x1 = {r}");
        assert!(chosen.v[4].norm() + chosen.v[5].norm() < 1e-12 * chosen.v[2].norm(), "{:?}", chosen.v);
        // the lag row is what the dynamics make it (v̇1 = f1), not the 0 a full-row shape would ask
        assert!((chosen.v[0] / chosen.v[2] - l1 * l1).norm() < 1e-12, "{:?}", chosen.v);
        let model = ModelAssignment { label: "m".into(), a: a.clone(), b: b.clone(), c_aug: c_aug.clone(), targets };
        let asg = assign(&[model]).unwrap();
        asg.require_exact(1e-10).unwrap();
        let acl = &a + &b * &asg.k * &c_aug;
        assert!(eig_close(&acl, l1) < 1e-10 && eig_close(&acl, l2) < 1e-10);
        // the same wanted vector on every row is the plain Like shape
        let full = Target {
            lambda: l1,
            shape: Shape::Like(vec![c(0.3, 0.0), c(0.1, 0.2), c(1.0, 0.0), l1, c(0.0, 0.0), c(0.0, 0.0)]),
            label: "x".into(),
        };
        let on = Target {
            shape: Shape::LikeOn {
                rows: (0..6).collect(),
                v: vec![c(0.3, 0.0), c(0.1, 0.2), c(1.0, 0.0), l1, c(0.0, 0.0), c(0.0, 0.0)],
            },
            ..full.clone()
        };
        let (x, y) = (choose(&a, &b, &full).unwrap(), choose(&a, &b, &on).unwrap());
        assert!(x.v.iter().zip(&y.v).all(|(p, q)| (p - q).norm() < 1e-13));
        // and that choice is the least-squares one, checked without the SVD's subspace: the
        // admissible v are the range of (λI − A)⁻¹ B, and the best multiple α v of the returned
        // direction leaves a residual orthogonal to that whole range
        let Shape::Like(vd) = &full.shape else { unreachable!() };
        let resolvent = Mat::from_fn(6, 6, |i, j| c(if i == j { 1.0 } else { 0.0 }, 0.0) * l1 - c(a[(i, j)], 0.0))
            .partial_piv_lu()
            .solve(Mat::from_fn(6, 2, |i, j| c(b[(i, j)], 0.0)));
        let dot = |p: &[Complex64], q: &[Complex64]| p.iter().zip(q).map(|(p, q)| p.conj() * q).sum::<Complex64>();
        let alpha = dot(&x.v, vd) / dot(&x.v, &x.v);
        let r: Vec<Complex64> = x.v.iter().zip(vd).map(|(v, d)| alpha * v - d).collect();
        for j in 0..2 {
            let col: Vec<Complex64> = (0..6).map(|i| resolvent[(i, j)]).collect();
            let cos = dot(&col, &r).norm() / (dot(&col, &col).norm().sqrt() * dot(&r, &r).norm().sqrt());
            assert!(cos < 1e-10, "residual not orthogonal to admissible direction {j}: {cos:.1e}");
        }
        let bad = Target { shape: Shape::LikeOn { rows: vec![9], v: vec![c(1.0, 0.0)] }, ..full };
        assert!(choose(&a, &b, &bad).unwrap_err().contains("6 states"));
    }
}
