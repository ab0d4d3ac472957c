//! Joint models (Featherstone 2008, ch. 4, joint models and Table 4.1):
//! for each joint type, the joint transform `X_J(q)`, the motion subspace
//! `S(q)` in successor (child) coordinates, the velocity-product term
//! `c_J = S̊ q̇` and the map from the velocity variables to `q̇`.
//!
//! | joint | nq | nv | q | q̇ / v |
//! |---|---|---|---|---|
//! | `Fixed` | 0 | 0 | – | – |
//! | `Revolute(axis)` | 1 | 1 | angle | angle rate |
//! | `Universal(a1, a2)` | 2 | 2 | angles about `a1` then `a2` | their rates |
//! | `Free` | 7 | 6 | position `p` in the parent, unit quaternion `[w, x, y, z]` | body-frame spatial velocity `[ω; v]` |
//! | `Modal(shapes)` | n ≤ 6 | n | modal coordinates of a flexible body | their rates |
//!
//! The free joint's velocity is not the derivative of its position
//! variables (nq = 7 ≠ nv = 6): `ṗ = R v`, `q̇uat = ½ quat ⊗ [0, ω]`, with
//! `R` the rotation of the quaternion (child axes to parent axes). Its
//! motion subspace is the identity in child coordinates, so `c_J = 0` and
//! the joint acceleration is the derivative of the body-frame components
//! (ch. 4, the free joint of a floating base).
//!
//! Revolute and universal joints may carry a linear spring-damper per
//! degree of freedom, `τ_passive = −k (q − q_rest) − c q̇`: a flexible
//! structure is a chain of rigid segments joined by such joints.
//!
//! The modal joint is the other way to carry a flexible structure (Jain and
//! Rodriguez's modal flexible body, in the small-deformation form): between a
//! flexible body's reference frame (the parent, which carries the body's
//! rigid mass and inertia) and one of its nodes (the child, where another
//! body hangs), the node moves with the body's modes. Mode `k` with
//! coordinate `η_k` translates the node by `d_k η_k` and turns it by
//! `θy_k η_k` about the joint frame's Y axis and `θz_k η_k` about Z; the
//! turn is composed as the universal joint's, `R = R_y(Σ θy η) R_z(Σ θz η)`,
//! so that `X_J(q)`, `S(q)` and `c_J` are exact derivatives of one another
//! (a holonomic joint: the energy and momentum of a tree with modal joints are
//! conserved). Each mode carries its generalised mass `m_k` (the joint's
//! armature: kinetic energy `½ m_k η̇_k²`, no momentum, which is the mean-axis
//! property of free-free modes: `∫ ρ φ = 0`, `∫ ρ (r × φ) = 0`), stiffness
//! `m_k ω_k²` and damping `2 ζ_k m_k ω_k`.

use nalgebra::{Matrix3, Matrix6, Quaternion, UnitQuaternion, Vector3};

use super::spatial::{axis_angle, skew, Motion, Xform};
use super::MultibodyError;

/// The kinematic type of a joint.
// The modal variant holds its shapes inline (about 400 bytes): one joint per body, and
// `Joint` stays `Copy` for the simulator's per-step updates of rest angles and modes.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Rigid attachment, no degree of freedom.
    Fixed,
    /// Rotation by `q` about a unit axis of the joint frame.
    Revolute { axis: Vector3<f64> },
    /// Two successive rotations (a gimbal, e.g. the nozzle hinge): `q₀`
    /// about `axis1` of the joint frame, then `q₁` about `axis2` of the
    /// intermediate frame. Child axes to joint axes: `R = R(a1, q₀) R(a2, q₁)`.
    Universal { axis1: Vector3<f64>, axis2: Vector3<f64> },
    /// Six degrees of freedom: `q = [p; quat]`, `v = [ω; v]` in child axes.
    Free,
    /// The modes of a flexible body seen at one node (module doc).
    Modal(ModalShapes),
}

/// The modes of a flexible body at one node, for [`JointKind::Modal`]: per mode (entries
/// beyond `n` unused) the node's turn about the joint frame's Y and Z axes (rad per unit
/// coordinate), its translation (joint frame, m per unit coordinate), and the mode's
/// generalised mass, stiffness and damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalShapes {
    pub n: usize,
    pub turn_y: [f64; 6],
    pub turn_z: [f64; 6],
    pub translation: [Vector3<f64>; 6],
    pub mass: [f64; 6],
    pub stiffness: [f64; 6],
    pub damping: [f64; 6],
}

impl Default for ModalShapes {
    fn default() -> Self {
        Self {
            n: 0,
            turn_y: [0.0; 6],
            turn_z: [0.0; 6],
            translation: [Vector3::zeros(); 6],
            mass: [0.0; 6],
            stiffness: [0.0; 6],
            damping: [0.0; 6],
        }
    }
}

/// The modal joint's turn: `R = R_y(θy) R_z(θz)` (child axes to joint axes), and the Y axis
/// in child axes, `R_zᵀ y`, so that the turn's angular velocity in child axes is
/// `R_zᵀ y θ̇y + z θ̇z`. The simulator turns the modal body's IMU section the same way.
pub fn turn_y_then_z(theta_y: f64, theta_z: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let rz = axis_angle(&Vector3::z(), theta_z);
    (axis_angle(&Vector3::y(), theta_y) * rz, rz.transpose() * Vector3::y())
}

impl ModalShapes {
    /// The node's turns (about Y, about Z) and translation at modal coordinates `q`.
    fn deformation(&self, q: &[f64]) -> (f64, f64, Vector3<f64>) {
        let (mut ty, mut tz, mut d) = (0.0, 0.0, Vector3::zeros());
        for (k, qk) in q.iter().enumerate().take(self.n) {
            ty += self.turn_y[k] * qk;
            tz += self.turn_z[k] * qk;
            d += self.translation[k] * *qk;
        }
        (ty, tz, d)
    }
}

/// A linear spring-damper on each degree of freedom of a revolute or
/// universal joint (entries beyond the joint's dof are unused).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpringDamper {
    /// Stiffness `k` per dof, N·m/rad.
    pub stiffness: [f64; 2],
    /// Damping `c` per dof, N·m·s/rad.
    pub damping: [f64; 2],
    /// Rest angle per dof, rad.
    pub q_rest: [f64; 2],
}

/// A joint: its kind and an optional spring-damper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    pub kind: JointKind,
    pub spring: Option<SpringDamper>,
}

impl Joint {
    pub fn fixed() -> Self {
        Self { kind: JointKind::Fixed, spring: None }
    }

    /// A revolute joint about `axis` (normalised here; must be non-zero).
    pub fn revolute(axis: Vector3<f64>) -> Result<Self, MultibodyError> {
        Ok(Self { kind: JointKind::Revolute { axis: unit_axis(axis, "revolute axis")? }, spring: None })
    }

    /// A universal (gimbal) joint: about `axis1`, then about `axis2` of the
    /// intermediate frame. The axes must not be parallel.
    pub fn universal(axis1: Vector3<f64>, axis2: Vector3<f64>) -> Result<Self, MultibodyError> {
        let (a1, a2) = (unit_axis(axis1, "universal axis1")?, unit_axis(axis2, "universal axis2")?);
        if a1.cross(&a2).norm() < 1e-9 {
            return Err(MultibodyError::BadJoint { problem: "universal joint axes are parallel".into() });
        }
        Ok(Self { kind: JointKind::Universal { axis1: a1, axis2: a2 }, spring: None })
    }

    pub fn free() -> Self {
        Self { kind: JointKind::Free, spring: None }
    }

    /// A modal joint (module doc): 1 to 6 modes, every value finite, masses > 0, stiffness
    /// and damping ≥ 0.
    pub fn modal(shapes: ModalShapes) -> Result<Self, MultibodyError> {
        let n = shapes.n;
        if !(1..=6).contains(&n) {
            return Err(MultibodyError::BadJoint { problem: format!("a modal joint carries 1 to 6 modes, not {n}") });
        }
        for k in 0..n {
            let values = [shapes.turn_y[k], shapes.turn_z[k], shapes.mass[k], shapes.stiffness[k], shapes.damping[k]];
            let finite = values.iter().chain(shapes.translation[k].iter()).all(|x| x.is_finite());
            if !finite || shapes.mass[k] <= 0.0 || shapes.stiffness[k] < 0.0 || shapes.damping[k] < 0.0 {
                return Err(MultibodyError::BadJoint {
                    problem: format!(
                        "modal joint, mode {}: values must be finite, the mass > 0 and k, c ≥ 0 (mass {}, stiffness {}, damping {})",
                        k + 1,
                        shapes.mass[k],
                        shapes.stiffness[k],
                        shapes.damping[k]
                    ),
                });
            }
        }
        Ok(Self { kind: JointKind::Modal(shapes), spring: None })
    }

    /// The joint's armature: the generalised mass of each dof of a modal joint, 0 otherwise
    /// (`D = Sᵀ IA S + diag(armature)` in ABA, `H_ii += armature` in CRBA).
    #[inline]
    pub fn armature(&self, k: usize) -> f64 {
        match &self.kind {
            JointKind::Modal(m) => m.mass[k],
            _ => 0.0,
        }
    }

    /// Attach a spring-damper (revolute and universal joints only; a
    /// revolute joint reads entry 0). Stiffness and damping must be ≥ 0.
    pub fn with_spring(mut self, spring: SpringDamper) -> Result<Self, MultibodyError> {
        if !matches!(self.kind, JointKind::Revolute { .. } | JointKind::Universal { .. }) {
            return Err(MultibodyError::BadJoint {
                problem: format!("a spring-damper needs a revolute or universal joint, not {:?}", self.kind),
            });
        }
        let all = spring.stiffness.iter().chain(spring.damping.iter());
        if all.clone().any(|x| !x.is_finite() || *x < 0.0) || spring.q_rest.iter().any(|x| !x.is_finite()) {
            return Err(MultibodyError::BadJoint {
                problem: format!("spring-damper values must be finite and k, c ≥ 0: {spring:?}"),
            });
        }
        self.spring = Some(spring);
        Ok(self)
    }

    /// Number of position variables.
    pub fn nq(&self) -> usize {
        match self.kind {
            JointKind::Fixed => 0,
            JointKind::Revolute { .. } => 1,
            JointKind::Universal { .. } => 2,
            JointKind::Free => 7,
            JointKind::Modal(m) => m.n,
        }
    }

    /// Number of velocity variables (degrees of freedom).
    pub fn nv(&self) -> usize {
        match self.kind {
            JointKind::Free => 6,
            _ => self.nq(),
        }
    }

    /// The neutral position: zero angles, origin and identity quaternion.
    pub fn neutral(&self, q: &mut [f64]) {
        q.fill(0.0);
        if let JointKind::Free = self.kind {
            q[3] = 1.0;
        }
    }

    /// Joint transform `X_J` (parent joint frame to child), motion subspace
    /// `S` (first `nv` columns of `s`, child coordinates) and `c_J = S̊ q̇`
    /// (ch. 4: `v_J = S q̇`, `a_J = S q̈ + c_J`).
    ///
    /// Columns of `s` beyond `nv` are left untouched (the algorithms never
    /// read them).
    #[inline]
    pub fn kinematics(&self, q: &[f64], qd: &[f64], x_j: &mut Xform, s: &mut Matrix6<f64>, c_j: &mut Motion) {
        match self.kind {
            JointKind::Fixed => {
                *x_j = Xform::identity();
                *c_j = Motion::zeros();
            }
            JointKind::Revolute { axis } => {
                *x_j = Xform::rotation(axis_angle(&axis, q[0]).transpose());
                for k in 0..3 {
                    s[(k, 0)] = axis[k];
                    s[(k + 3, 0)] = 0.0;
                }
                *c_j = Motion::zeros();
            }
            JointKind::Universal { axis1, axis2 } => {
                let r2 = axis_angle(&axis2, q[1]);
                let r = axis_angle(&axis1, q[0]) * r2;
                *x_j = Xform::rotation(r.transpose());
                // ω_rel in child axes = R₂ᵀ a₁ q̇₀ + a₂ q̇₁.
                let s0 = r2.transpose() * axis1;
                for k in 0..3 {
                    s[(k, 0)] = s0[k];
                    s[(k, 1)] = axis2[k];
                    s[(k + 3, 0)] = 0.0;
                    s[(k + 3, 1)] = 0.0;
                }
                // S̊ q̇: d/dt (R₂ᵀ a₁) = −q̇₁ a₂ × R₂ᵀ a₁, hence
                // c_J = q̇₀ q̇₁ (R₂ᵀ a₁) × a₂ (angular only).
                let w = s0.cross(&axis2) * (qd[0] * qd[1]);
                *c_j = Motion::new(w[0], w[1], w[2], 0.0, 0.0, 0.0);
            }
            JointKind::Free => {
                let rot = quat_rotation(&q[3..7]);
                *x_j = Xform::from_pose(rot, Vector3::new(q[0], q[1], q[2]));
                *s = Matrix6::identity();
                *c_j = Motion::zeros();
            }
            JointKind::Modal(m) => {
                // The universal joint's turn (axes Y then Z) after the translation d(q):
                // ω_rel = R_zᵀ y θ̇y + z θ̇z, and the node origin moves with Rᵀ ḋ in child axes.
                let (ty, tz, d) = m.deformation(q);
                let z = Vector3::z();
                let (r, y_child) = turn_y_then_z(ty, tz);
                *x_j = Xform::from_pose(r, d);
                let (mut w_rel, mut d_dot) = (Vector3::zeros(), Vector3::zeros());
                let (mut ty_dot, mut tz_dot) = (0.0, 0.0);
                for k in 0..m.n {
                    let ang = y_child * m.turn_y[k] + z * m.turn_z[k];
                    let lin = r.transpose() * m.translation[k];
                    for row in 0..3 {
                        s[(row, k)] = ang[row];
                        s[(row + 3, k)] = lin[row];
                    }
                    w_rel += ang * qd[k];
                    d_dot += m.translation[k] * qd[k];
                    ty_dot += m.turn_y[k] * qd[k];
                    tz_dot += m.turn_z[k] * qd[k];
                }
                // S̊ q̇: the universal joint's θ̇y θ̇z (R_zᵀ y) × z, and d/dt (Rᵀ) ḋ = −ω_rel × Rᵀ ḋ.
                let w = y_child.cross(&z) * (ty_dot * tz_dot);
                let l = -w_rel.cross(&(r.transpose() * d_dot));
                *c_j = Motion::new(w[0], w[1], w[2], l[0], l[1], l[2]);
            }
        }
    }

    /// `q̇` from the velocity variables `v` (identity except for `Free`).
    pub fn q_dot(&self, q: &[f64], v: &[f64], qdot: &mut [f64]) {
        match self.kind {
            JointKind::Free => {
                let rot = quat_rotation(&q[3..7]);
                let pd = rot * Vector3::new(v[3], v[4], v[5]);
                qdot[..3].copy_from_slice(pd.as_slice());
                // q̇uat = ½ quat ⊗ [0, ω] (body rate), scalar first.
                let (w, x, y, z) = (q[3], q[4], q[5], q[6]);
                let (p, r, s) = (v[0], v[1], v[2]);
                qdot[3] = 0.5 * (-x * p - y * r - z * s);
                qdot[4] = 0.5 * (w * p + y * s - z * r);
                qdot[5] = 0.5 * (w * r + z * p - x * s);
                qdot[6] = 0.5 * (w * s + x * r - y * p);
            }
            _ => qdot.copy_from_slice(v),
        }
    }

    /// `q ⊕ v dt`: the position reached after `dt` at constant velocity
    /// `v`. Exact for every joint: angles add; the free joint follows the
    /// exponential of the constant body twist (rotation `exp(ω dt)`,
    /// translation `R V(ω dt) v dt` with the SE(3) left Jacobian `V`), and
    /// its quaternion is renormalised.
    pub fn integrate(&self, q: &[f64], v: &[f64], dt: f64, q_out: &mut [f64]) {
        match self.kind {
            JointKind::Free => {
                let quat = unit_quat(&q[3..7]);
                let phi = Vector3::new(v[0], v[1], v[2]) * dt;
                let th = phi.norm();
                let px = skew(&phi);
                // V = 1 + (1 − cos θ)/θ² φ× + (θ − sin θ)/θ³ φ×², Taylor
                // series below θ = 1e-4 to avoid cancellation.
                let (b, c) = if th < 1e-4 {
                    (0.5 - th * th / 24.0, 1.0 / 6.0 - th * th / 120.0)
                } else {
                    ((1.0 - th.cos()) / (th * th), (th - th.sin()) / (th * th * th))
                };
                let vmat = Matrix3::identity() + px * b + px * px * c;
                let dp = quat * (vmat * Vector3::new(v[3], v[4], v[5]) * dt);
                let new = quat * UnitQuaternion::from_scaled_axis(phi);
                q_out[0] = q[0] + dp[0];
                q_out[1] = q[1] + dp[1];
                q_out[2] = q[2] + dp[2];
                q_out[3] = new.w;
                q_out[4] = new.i;
                q_out[5] = new.j;
                q_out[6] = new.k;
            }
            _ => {
                for k in 0..q.len() {
                    q_out[k] = q[k] + v[k] * dt;
                }
            }
        }
    }

    /// Renormalise the quaternion of a free joint (no-op otherwise).
    pub fn normalize(&self, q: &mut [f64]) {
        if let JointKind::Free = self.kind {
            let n = (q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]).sqrt();
            if n > 0.0 {
                for x in &mut q[3..7] {
                    *x /= n;
                }
            }
        }
    }

    /// Add `sign · τ_passive`, `τ_passive = −k (q − q_rest) − c q̇`, to `tau` (a modal joint's
    /// modes rest at 0).
    #[inline]
    pub fn add_passive(&self, q: &[f64], qd: &[f64], sign: f64, tau: &mut [f64]) {
        if let JointKind::Modal(m) = &self.kind {
            for k in 0..m.n {
                tau[k] -= sign * (m.stiffness[k] * q[k] + m.damping[k] * qd[k]);
            }
        }
        if let Some(sp) = &self.spring {
            for k in 0..q.len() {
                tau[k] -= sign * (sp.stiffness[k] * (q[k] - sp.q_rest[k]) + sp.damping[k] * qd[k]);
            }
        }
    }

    /// The spring potential `½ k (q − q_rest)²` summed over the dof.
    pub fn spring_energy(&self, q: &[f64]) -> f64 {
        if let JointKind::Modal(m) = &self.kind {
            return (0..m.n).map(|k| 0.5 * m.stiffness[k] * q[k] * q[k]).sum();
        }
        match &self.spring {
            Some(sp) => (0..q.len()).map(|k| 0.5 * sp.stiffness[k] * (q[k] - sp.q_rest[k]).powi(2)).sum(),
            None => 0.0,
        }
    }
}

fn unit_axis(a: Vector3<f64>, what: &str) -> Result<Vector3<f64>, MultibodyError> {
    let n = a.norm();
    if !n.is_finite() || n < 1e-12 {
        return Err(MultibodyError::BadJoint { problem: format!("{what} {a:?} is zero or not finite") });
    }
    Ok(a / n)
}

/// The unit quaternion of a scalar-first slice `[w, x, y, z]` (normalised:
/// the dynamics use `quat/|quat|`, so a slightly drifted state is still a
/// rotation).
#[inline]
pub fn unit_quat(q: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// The rotation matrix (child axes to parent axes) of `[w, x, y, z]`.
#[inline]
pub fn quat_rotation(q: &[f64]) -> Matrix3<f64> {
    unit_quat(q).to_rotation_matrix().into_inner()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::testutil::Rng;

    /// Velocity of the child frame relative to the parent, in child axes,
    /// by central differences of `X_J(q(t))` with `q(t) = q ⊕ v t`: the
    /// angular part from `Rᵀ Ṙ`, the linear part from `Rᵀ ṗ`.
    fn numeric_vj(j: &Joint, q: &[f64], v: &[f64]) -> Motion {
        let h = 1e-6;
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        j.integrate(q, v, h, &mut qp);
        j.integrate(q, v, -h, &mut qm);
        let mut s = Matrix6::zeros();
        let mut c = Motion::zeros();
        let (mut x0, mut xp, mut xm) = (Xform::identity(), Xform::identity(), Xform::identity());
        j.kinematics(q, v, &mut x0, &mut s, &mut c);
        j.kinematics(&qp, v, &mut xp, &mut s, &mut c);
        j.kinematics(&qm, v, &mut xm, &mut s, &mut c);
        // R = Eᵀ (child to parent); p = r.
        let rdot = (xp.e.transpose() - xm.e.transpose()) / (2.0 * h);
        let wx = x0.e * rdot;
        let pdot = (xp.r - xm.r) / (2.0 * h);
        let vl = x0.e * pdot;
        Motion::new(wx[(2, 1)], wx[(0, 2)], wx[(1, 0)], vl[0], vl[1], vl[2])
    }

    #[test]
    fn multibody_joint_subspace_matches_numeric_velocity() {
        let mut rng = Rng::new(3);
        let joints = [
            Joint::revolute(rng.vec3(1.0)).unwrap(),
            Joint::universal(Vector3::new(1.0, 0.2, 0.0), Vector3::new(0.1, 1.0, 0.3)).unwrap(),
            Joint::free(),
            Rng::new(5).modal_joint(true),
            modal_joint_with(6),
        ];
        for j in &joints {
            for _ in 0..5 {
                let mut q = vec![0.0; j.nq()];
                for x in q.iter_mut() {
                    *x = rng.uniform(-1.0, 1.0);
                }
                j.normalize(&mut q);
                let v: Vec<f64> = (0..j.nv()).map(|_| rng.uniform(-1.0, 1.0)).collect();
                let mut s = Matrix6::zeros();
                let (mut x, mut c) = (Xform::identity(), Motion::zeros());
                j.kinematics(&q, &v, &mut x, &mut s, &mut c);
                let vj = s.columns(0, j.nv()) * nalgebra::DVector::from_column_slice(&v);
                let num = numeric_vj(j, &q, &v);
                for k in 0..6 {
                    assert!((vj[k] - num[k]).abs() < 1e-8, "{:?}: S q̇ = {vj:?}, numeric {num:?}", j.kind);
                }
                // q̇ from q_dot agrees with the derivative of integrate().
                let mut qd = vec![0.0; j.nq()];
                j.q_dot(&q, &v, &mut qd);
                let (mut qp, mut qm) = (q.clone(), q.clone());
                j.integrate(&q, &v, 1e-6, &mut qp);
                j.integrate(&q, &v, -1e-6, &mut qm);
                for k in 0..j.nq() {
                    assert!((qd[k] - (qp[k] - qm[k]) / 2e-6).abs() < 1e-8);
                }
            }
        }
    }

    /// A modal joint of `n` modes, each turning about both axes and translating.
    fn modal_joint_with(n: usize) -> Joint {
        let mut rng = Rng::new(11);
        let mut m = ModalShapes { n, ..Default::default() };
        for k in 0..n {
            m.turn_y[k] = rng.uniform(-1.0, 1.0);
            m.turn_z[k] = rng.uniform(-1.0, 1.0);
            m.translation[k] = rng.vec3(1.0);
            m.mass[k] = 1.0;
        }
        Joint::modal(m).unwrap()
    }

    /// `c_J = S̊ q̇` against a central difference of `S(q(t)) q̇`.
    fn check_bias_is_subspace_derivative(j: &Joint, q: &[f64], v: &[f64]) {
        let h = 1e-6;
        let step = |sign: f64| q.iter().zip(v).map(|(q, v)| q + sign * h * v).collect::<Vec<f64>>();
        let mut sp = Matrix6::zeros();
        let mut sm = Matrix6::zeros();
        let mut c = Motion::zeros();
        let mut x = Xform::identity();
        j.kinematics(&step(1.0), v, &mut x, &mut sp, &mut c);
        j.kinematics(&step(-1.0), v, &mut x, &mut sm, &mut c);
        let sdot = (sp - sm) / (2.0 * h);
        let mut s = Matrix6::zeros();
        j.kinematics(q, v, &mut x, &mut s, &mut c);
        let num: Motion = (0..v.len()).map(|k| sdot.column(k) * v[k]).sum();
        assert!((num - c).norm() < 1e-8, "{:?}: numeric {num:?} vs c_J {c:?}", j.kind);
        assert!(c.norm() > 0.1, "the test must exercise a non-zero c_J");
    }

    #[test]
    fn multibody_joint_universal_bias_is_subspace_derivative() {
        let j = Joint::universal(Vector3::new(0.0, 0.0, 1.0), Vector3::new(1.0, 0.3, 0.0)).unwrap();
        check_bias_is_subspace_derivative(&j, &[0.4, -0.7], &[1.3, -0.8]);
    }

    #[test]
    fn multibody_joint_modal_bias_is_subspace_derivative() {
        // both parts of c_J: the turn's θ̇y θ̇z term and the translation's −ω_rel × Rᵀ ḋ
        let j = modal_joint_with(3);
        check_bias_is_subspace_derivative(&j, &[0.4, -0.7, 0.2], &[1.3, -0.8, 0.6]);
    }

    #[test]
    fn multibody_joint_modal_rejects_bad_shapes() {
        let ok = ModalShapes { n: 1, mass: [1.0; 6], ..Default::default() };
        assert!(Joint::modal(ok).is_ok());
        for (bad, says) in [
            (ModalShapes { n: 0, ..ok }, "1 to 6 modes, not 0"),
            (ModalShapes { n: 7, ..ok }, "1 to 6 modes, not 7"),
            (ModalShapes { mass: [0.0; 6], ..ok }, "mode 1"),
            (ModalShapes { stiffness: [-1.0; 6], ..ok }, "stiffness -1"),
            (ModalShapes { turn_y: [f64::NAN; 6], ..ok }, "finite"),
        ] {
            let e = Joint::modal(bad).unwrap_err().to_string();
            assert!(e.contains(says), "{e}");
        }
    }

    #[test]
    fn multibody_joint_free_integrate_matches_fine_kinematics() {
        // The exact constant-twist step against many small steps of the
        // kinematic ODE q̇ = q_dot(q, v) (RK4, 10 000 steps).
        let j = Joint::free();
        let q0 = [0.5, -1.0, 2.0, 0.9, 0.1, -0.3, 0.2];
        let mut q = q0;
        j.normalize(&mut q);
        let v = [0.7, -1.1, 0.4, 2.0, 0.5, -1.5];
        let mut exact = [0.0; 7];
        j.integrate(&q, &v, 2.0, &mut exact);
        let n = 10_000;
        let h = 2.0 / n as f64;
        let mut y = q;
        let f = |y: &[f64; 7]| {
            let mut d = [0.0; 7];
            j.q_dot(y, &v, &mut d);
            d
        };
        let add = |y: &[f64; 7], d: &[f64; 7], s: f64| {
            let mut o = *y;
            for k in 0..7 {
                o[k] += s * d[k];
            }
            o
        };
        for _ in 0..n {
            let k1 = f(&y);
            let k2 = f(&add(&y, &k1, h / 2.0));
            let k3 = f(&add(&y, &k2, h / 2.0));
            let k4 = f(&add(&y, &k3, h));
            for k in 0..7 {
                y[k] += h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]);
            }
        }
        for k in 0..7 {
            assert!((y[k] - exact[k]).abs() < 1e-9, "component {k}: {} vs {}", y[k], exact[k]);
        }
    }

    #[test]
    fn multibody_joint_rejects_bad_input() {
        assert!(Joint::revolute(Vector3::zeros()).is_err());
        assert!(Joint::universal(Vector3::x(), Vector3::x() * 2.0).is_err());
        let sp = SpringDamper { stiffness: [1.0, 1.0], ..Default::default() };
        assert!(Joint::free().with_spring(sp).is_err());
        let neg = SpringDamper { stiffness: [-1.0, 0.0], ..Default::default() };
        assert!(Joint::revolute(Vector3::z()).unwrap().with_spring(neg).is_err());
        let err = Joint::fixed().with_spring(sp).unwrap_err().to_string();
        assert!(err.contains("revolute or universal"), "{err}");
    }
}
