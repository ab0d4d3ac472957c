//! The multibody model (Featherstone 2008, ch. 4 on kinematic
//! trees and their model data): a kinematic tree of bodies in
//! regular numbering (each parent precedes its children), a joint per body,
//! the fixed tree transform `X_tree` from the parent body frame to the joint
//! frame, and a rigid-body inertia per body that the user may update between
//! steps (time-varying mass). The [`Workspace`] holds every buffer the
//! algorithms need, allocated once.

use nalgebra::{DMatrix, Matrix6, Vector3};

use super::joint::Joint;
use super::spatial::{Force, Motion, RigidInertia, Xform};
use super::MultibodyError;

/// One body of the tree and the joint that connects it to its parent.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub name: String,
    /// The parent body, `None` for a body jointed to the inertial base.
    pub parent: Option<usize>,
    pub joint: Joint,
    /// `X_tree`: from the parent body frame (or the inertial frame) to the
    /// joint's predecessor frame, `Xup = X_J(q) X_tree` (ch. 4).
    pub x_tree: Xform,
    /// Spatial inertia in body coordinates.
    pub inertia: RigidInertia,
}

/// A kinematic tree: bodies, joints, inertias and gravity.
///
/// Gravity is a uniform field `g` in inertial coordinates (m/s²); the
/// algorithms apply it by giving the base the fictitious acceleration
/// `a₀ = [0; −g]` (the gravity trick of RNEA, ch. 5), so no body force is needed for it.
#[derive(Debug, Clone, PartialEq)]
pub struct MultibodyModel {
    bodies: Vec<Body>,
    q_offset: Vec<usize>,
    v_offset: Vec<usize>,
    nq: usize,
    nv: usize,
    gravity: Vector3<f64>,
}

impl Default for MultibodyModel {
    fn default() -> Self {
        Self::new(Vector3::zeros())
    }
}

impl MultibodyModel {
    /// An empty tree with gravity `g` (inertial coordinates).
    pub fn new(gravity: Vector3<f64>) -> Self {
        Self { bodies: Vec::new(), q_offset: Vec::new(), v_offset: Vec::new(), nq: 0, nv: 0, gravity }
    }

    /// Append a body; returns its index. The parent must be an earlier body
    /// (or `None` for the base) and the name must be new.
    pub fn add_body(
        &mut self,
        name: &str,
        parent: Option<usize>,
        joint: Joint,
        x_tree: Xform,
        inertia: RigidInertia,
    ) -> Result<usize, MultibodyError> {
        let count = self.bodies.len();
        if let Some(p) = parent {
            if p >= count {
                return Err(MultibodyError::BadParent { body: name.into(), parent: p, count });
            }
        }
        if self.bodies.iter().any(|b| b.name == name) {
            return Err(MultibodyError::DuplicateName(name.into()));
        }
        check_inertia(name, &inertia)?;
        if !(x_tree.e.iter().all(|x| x.is_finite()) && x_tree.r.iter().all(|x| x.is_finite()))
            || (x_tree.e * x_tree.e.transpose() - nalgebra::Matrix3::identity()).abs().max() > 1e-9
        {
            return Err(MultibodyError::BadTransform { body: name.into() });
        }
        self.q_offset.push(self.nq);
        self.v_offset.push(self.nv);
        self.nq += joint.nq();
        self.nv += joint.nv();
        self.bodies.push(Body { name: name.into(), parent, joint, x_tree, inertia });
        Ok(count)
    }

    /// Replace the inertia of body `i` (time-varying mass and inertia:
    /// call between integration steps).
    pub fn set_inertia(&mut self, i: usize, inertia: RigidInertia) -> Result<(), MultibodyError> {
        self.check_index(i)?;
        check_inertia(&self.bodies[i].name, &inertia)?;
        self.bodies[i].inertia = inertia;
        Ok(())
    }

    /// Replace the spring-damper of the joint of body `i` (e.g. stiffness
    /// interpolated in flight time).
    pub fn set_joint(&mut self, i: usize, joint: Joint) -> Result<(), MultibodyError> {
        self.check_index(i)?;
        let old = &self.bodies[i].joint;
        if old.nq() != joint.nq()
            || old.nv() != joint.nv()
            || std::mem::discriminant(&old.kind) != std::mem::discriminant(&joint.kind)
        {
            return Err(MultibodyError::BadJoint {
                problem: format!(
                    "body `{}`: a joint can only be replaced by one of the same kind",
                    self.bodies[i].name
                ),
            });
        }
        self.bodies[i].joint = joint;
        Ok(())
    }

    /// Set the rest angles of the spring-damper of body `i`'s joint in place (the simulator's
    /// gimbal servo, every derivative: no copy of the joint). A joint without a spring-damper
    /// is left as it is.
    pub fn set_spring_rest(&mut self, i: usize, q_rest: [f64; 2]) -> Result<(), MultibodyError> {
        self.check_index(i)?;
        // not checked for NaN: a diverging run's state is caught, with its time and cause, by
        // the run's divergence check, as before this in-place update
        if let Some(s) = self.bodies[i].joint.spring.as_mut() {
            s.q_rest = q_rest;
        }
        Ok(())
    }

    pub fn set_gravity(&mut self, g: Vector3<f64>) {
        self.gravity = g;
    }

    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// The base acceleration `a₀ = [0; −g]` of the gravity trick.
    #[inline]
    pub fn a0(&self) -> Motion {
        Motion::new(0.0, 0.0, 0.0, -self.gravity[0], -self.gravity[1], -self.gravity[2])
    }

    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    pub fn body(&self, i: usize) -> &Body {
        &self.bodies[i]
    }

    pub fn nbodies(&self) -> usize {
        self.bodies.len()
    }

    /// Number of position variables (free joints count 7).
    pub fn nq(&self) -> usize {
        self.nq
    }

    /// Number of velocity variables (degrees of freedom).
    pub fn nv(&self) -> usize {
        self.nv
    }

    /// The index of the body called `name`.
    pub fn body_index(&self, name: &str) -> Result<usize, MultibodyError> {
        self.bodies.iter().position(|b| b.name == name).ok_or_else(|| MultibodyError::UnknownBody(name.into()))
    }

    /// Where body `i`'s joint positions sit in `q`.
    #[inline]
    pub fn q_range(&self, i: usize) -> std::ops::Range<usize> {
        self.q_offset[i]..self.q_offset[i] + self.bodies[i].joint.nq()
    }

    /// Where body `i`'s joint velocities (and accelerations, forces) sit.
    #[inline]
    pub fn v_range(&self, i: usize) -> std::ops::Range<usize> {
        self.v_offset[i]..self.v_offset[i] + self.bodies[i].joint.nv()
    }

    /// The joint positions of the body called `name` within `q`.
    pub fn joint_q<'a>(&self, name: &str, q: &'a [f64]) -> Result<&'a [f64], MultibodyError> {
        check_len("q", q.len(), self.nq)?;
        Ok(&q[self.q_range(self.body_index(name)?)])
    }

    /// The joint velocities of the body called `name` within `v`.
    pub fn joint_v<'a>(&self, name: &str, v: &'a [f64]) -> Result<&'a [f64], MultibodyError> {
        check_len("v", v.len(), self.nv)?;
        Ok(&v[self.v_range(self.body_index(name)?)])
    }

    /// The neutral configuration (zero angles, identity quaternions).
    pub fn neutral_q(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq];
        for (i, b) in self.bodies.iter().enumerate() {
            b.joint.neutral(&mut q[self.q_range(i)]);
        }
        q
    }

    /// `q̇` from the velocity variables (differs from `v` for free joints).
    pub fn q_dot(&self, q: &[f64], v: &[f64], qdot: &mut [f64]) -> Result<(), MultibodyError> {
        check_len("q", q.len(), self.nq)?;
        check_len("v", v.len(), self.nv)?;
        check_len("q_dot", qdot.len(), self.nq)?;
        for (i, b) in self.bodies.iter().enumerate() {
            let (qr, vr) = (self.q_range(i), self.v_range(i));
            b.joint.q_dot(&q[qr.clone()], &v[vr], &mut qdot[qr]);
        }
        Ok(())
    }

    /// `q ⊕ v dt` joint by joint (exact for constant `v`; free-joint
    /// quaternions come back normalised), into `q_out`.
    pub fn integrate_q(&self, q: &[f64], v: &[f64], dt: f64, q_out: &mut [f64]) -> Result<(), MultibodyError> {
        check_len("q", q.len(), self.nq)?;
        check_len("v", v.len(), self.nv)?;
        check_len("q_out", q_out.len(), self.nq)?;
        for (i, b) in self.bodies.iter().enumerate() {
            let (qr, vr) = (self.q_range(i), self.v_range(i));
            b.joint.integrate(&q[qr.clone()], &v[vr], dt, &mut q_out[qr]);
        }
        Ok(())
    }

    /// Renormalise every free-joint quaternion in `q`.
    pub fn normalize_q(&self, q: &mut [f64]) {
        for (i, b) in self.bodies.iter().enumerate() {
            b.joint.normalize(&mut q[self.q_range(i)]);
        }
    }

    /// Whether any joint is free (has a quaternion to renormalise).
    pub fn has_free_joint(&self) -> bool {
        self.bodies.iter().any(|b| matches!(b.joint.kind, super::joint::JointKind::Free))
    }

    /// The passive joint forces `τ_passive = −k (q − q_rest) − c q̇` of all
    /// spring-damper and modal joints, written into `tau` (zero elsewhere).
    pub fn passive_forces(&self, q: &[f64], v: &[f64], tau: &mut [f64]) {
        tau.fill(0.0);
        self.add_passive(q, v, 1.0, tau);
    }

    /// `tau += sign · τ_passive`.
    #[inline]
    pub(crate) fn add_passive(&self, q: &[f64], v: &[f64], sign: f64, tau: &mut [f64]) {
        for (i, b) in self.bodies.iter().enumerate() {
            if b.joint.spring.is_some() || matches!(b.joint.kind, super::joint::JointKind::Modal(_)) {
                let vr = self.v_range(i);
                b.joint.add_passive(&q[self.q_range(i)], &v[vr.clone()], sign, &mut tau[vr]);
            }
        }
    }

    fn check_index(&self, i: usize) -> Result<(), MultibodyError> {
        if i >= self.bodies.len() {
            return Err(MultibodyError::BodyIndex { index: i, count: self.bodies.len() });
        }
        Ok(())
    }

    /// Check the lengths of the inputs of a dynamics call and that the
    /// workspace was made for this model.
    pub(crate) fn check_call(
        &self,
        ws: &Workspace,
        q: &[f64],
        v: &[f64],
        f_ext: Option<&[Force]>,
    ) -> Result<(), MultibodyError> {
        if ws.nbodies() != self.bodies.len() || ws.nv != self.nv {
            return Err(MultibodyError::WorkspaceMismatch {
                ws_bodies: ws.nbodies(),
                ws_nv: ws.nv,
                bodies: self.bodies.len(),
                nv: self.nv,
            });
        }
        check_len("q", q.len(), self.nq)?;
        check_len("v", v.len(), self.nv)?;
        if let Some(f) = f_ext {
            check_len("f_ext", f.len(), self.bodies.len())?;
        }
        Ok(())
    }

    /// [`Self::check_call`] and the lengths of `tau` and `qdd`: the inputs of the forward
    /// dynamics (ABA, with or without its outward pass, and the Lagrange route).
    pub(crate) fn check_forward_dynamics_call(
        &self,
        ws: &Workspace,
        q: &[f64],
        v: &[f64],
        tau: &[f64],
        f_ext: Option<&[Force]>,
        qdd: &[f64],
    ) -> Result<(), MultibodyError> {
        self.check_call(ws, q, v, f_ext)?;
        check_len("tau", tau.len(), self.nv)?;
        check_len("qdd", qdd.len(), self.nv)
    }
}

pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), MultibodyError> {
    if got != expected {
        return Err(MultibodyError::Dimension { what, got, expected });
    }
    Ok(())
}

fn check_inertia(name: &str, i: &RigidInertia) -> Result<(), MultibodyError> {
    let bad = |problem: String| Err(MultibodyError::BadInertia { body: name.into(), problem });
    if !(i.mass.is_finite() && i.h.iter().all(|x| x.is_finite()) && i.ibar.iter().all(|x| x.is_finite())) {
        return bad("not finite".into());
    }
    if i.mass < 0.0 {
        return bad(format!("negative mass {}", i.mass));
    }
    if (i.ibar - i.ibar.transpose()).abs().max() > 1e-9 * (1.0 + i.ibar.abs().max()) {
        return bad("rotational inertia is not symmetric".into());
    }
    // A physical body has principal moments about its centre of mass that
    // are ≥ 0 and obey the triangle inequality (each at most the sum of the
    // other two; equality for a thin rod or plate).
    let i_com = i.i_com();
    // Diagonal in the body axes (the simulator's segments, refreshed every step): the principal
    // moments are the diagonal, exactly; otherwise the symmetric eigenvalues.
    let diagonal = (0..3).all(|r| (0..3).all(|c| r == c || i_com[(r, c)] == 0.0));
    let p = if diagonal { i_com.diagonal() } else { i_com.symmetric_eigenvalues() };
    let tol = 1e-9 * (1.0 + p.abs().max());
    if p.min() < -tol {
        return bad(format!("principal moment {:e} about the centre of mass is negative", p.min()));
    }
    for k in 0..3 {
        if p[k] > p[(k + 1) % 3] + p[(k + 2) % 3] + tol {
            return bad(format!("principal moments {:?} violate the triangle inequality", p.as_slice()));
        }
    }
    Ok(())
}

/// Preallocated buffers of the dynamics algorithms, one entry per body
/// (book names: `x_up` = Xup, `s` = S, `c`, `ia` = IA, `pa` = pA, `big_u` =
/// U, `d_inv` = D⁻¹ (for a free joint IA⁻¹), `u`, `ic` = composite inertia). Results of the last
/// call stay readable: poses, velocities, accelerations.
#[derive(Debug, Clone)]
pub struct Workspace {
    pub(crate) nv: usize,
    /// `Xup_i = X_J X_tree`: parent frame to body frame.
    pub(crate) x_up: Vec<Xform>,
    /// `X_i0`: inertial frame to body frame.
    pub(crate) x_base: Vec<Xform>,
    /// Motion subspace per body, columns `0..nv_i` (child coordinates).
    pub(crate) s: Vec<Matrix6<f64>>,
    /// Body spatial velocity (body coordinates).
    pub(crate) v: Vec<Motion>,
    /// Body spatial acceleration including the gravity offset `a₀ = −g`.
    pub(crate) a: Vec<Motion>,
    /// Velocity-product acceleration `c_i = c_J + v_i × v_J`.
    pub(crate) c: Vec<Motion>,
    pub(crate) ia: Vec<Matrix6<f64>>,
    pub(crate) pa: Vec<Force>,
    pub(crate) big_u: Vec<Matrix6<f64>>,
    pub(crate) d_inv: Vec<Matrix6<f64>>,
    pub(crate) u: Vec<nalgebra::Vector6<f64>>,
    /// Body forces of RNEA.
    pub(crate) f: Vec<Force>,
    pub(crate) ic: Vec<RigidInertia>,
    /// Joint-space inertia matrix (CRBA) and its Cholesky factor.
    pub(crate) h: DMatrix<f64>,
    pub(crate) chol: DMatrix<f64>,
    /// Joint forces scratch: applied + passive, bias.
    pub(crate) tau_tot: Vec<f64>,
    pub(crate) bias: Vec<f64>,
    /// A zero velocity, for the position-only passes.
    pub(crate) zero_v: Vec<f64>,
    /// The `(q, v)` whose kinematics the last [`super::forward_kinematics`] left, `[q; v]`
    /// (emptied by every other pass): what [`super::aba::aba_after_kinematics`] checks its
    /// inputs against.
    pub(crate) kinematics_of: Vec<f64>,
}

impl Workspace {
    pub fn new(model: &MultibodyModel) -> Self {
        let n = model.nbodies();
        let nv = model.nv();
        Self {
            nv,
            x_up: vec![Xform::identity(); n],
            x_base: vec![Xform::identity(); n],
            s: vec![Matrix6::zeros(); n],
            v: vec![Motion::zeros(); n],
            a: vec![Motion::zeros(); n],
            c: vec![Motion::zeros(); n],
            ia: vec![Matrix6::zeros(); n],
            pa: vec![Force::zeros(); n],
            big_u: vec![Matrix6::zeros(); n],
            d_inv: vec![Matrix6::zeros(); n],
            u: vec![nalgebra::Vector6::zeros(); n],
            f: vec![Force::zeros(); n],
            ic: vec![RigidInertia::zero(); n],
            h: DMatrix::zeros(nv, nv),
            chol: DMatrix::zeros(nv, nv),
            tau_tot: vec![0.0; nv],
            bias: vec![0.0; nv],
            zero_v: vec![0.0; nv],
            kinematics_of: Vec::with_capacity(model.nq() + nv),
        }
    }

    pub fn nbodies(&self) -> usize {
        self.x_up.len()
    }

    /// The joint-space inertia matrix of the last [`super::crba::mass_matrix`]
    /// call.
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::aba::aba;
    use crate::multibody::testutil::Rng;
    use nalgebra::Matrix3;

    #[test]
    fn multibody_model_building_errors_and_names() {
        let mut m = MultibodyModel::new(Vector3::zeros());
        let i = RigidInertia::new(1.0, Vector3::zeros(), Matrix3::identity());
        let e = m.add_body("a", Some(0), Joint::free(), Xform::identity(), i).unwrap_err();
        assert!(matches!(e, MultibodyError::BadParent { parent: 0, count: 0, .. }), "{e}");
        m.add_body("base", None, Joint::free(), Xform::identity(), i).unwrap();
        let e = m.add_body("base", Some(0), Joint::fixed(), Xform::identity(), i).unwrap_err();
        assert_eq!(e, MultibodyError::DuplicateName("base".into()));
        let neg = RigidInertia { mass: -1.0, ..i };
        let e = m.add_body("n", Some(0), Joint::fixed(), Xform::identity(), neg).unwrap_err();
        assert!(e.to_string().contains("negative mass"), "{e}");
        // I_zz > I_xx + I_yy: no body has it; a thin rod (0, 1, 1) is fine.
        let bad = RigidInertia::new(1.0, Vector3::x(), Matrix3::from_diagonal(&Vector3::new(0.1, 0.1, 1.0)));
        let e = m.add_body("t", Some(0), Joint::fixed(), Xform::identity(), bad).unwrap_err();
        assert!(e.to_string().contains("triangle inequality"), "{e}");
        let rod = RigidInertia::new(1.0, Vector3::x(), Matrix3::from_diagonal(&Vector3::new(0.0, 1.0, 1.0)));
        m.add_body("rod", Some(0), Joint::fixed(), Xform::identity(), rod).unwrap();
        let skewed = Xform { e: Matrix3::identity() * 2.0, r: Vector3::zeros() };
        let e = m.add_body("x", Some(0), Joint::fixed(), skewed, i).unwrap_err();
        assert!(matches!(e, MultibodyError::BadTransform { .. }), "{e}");
        let noz = m
            .add_body("nozzle", Some(0), Joint::universal(Vector3::x(), Vector3::y()).unwrap(), Xform::identity(), i)
            .unwrap();
        assert_eq!(m.body_index("nozzle").unwrap(), noz);
        assert_eq!(m.body_index("nope").unwrap_err(), MultibodyError::UnknownBody("nope".into()));
        let mut q = m.neutral_q();
        q[m.q_range(noz)].copy_from_slice(&[0.1, -0.2]);
        assert_eq!(m.joint_q("nozzle", &q).unwrap(), &[0.1, -0.2]);
        assert_eq!(m.joint_q("base", &q).unwrap(), &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!((m.nq(), m.nv()), (7 + 2, 6 + 2));
        assert!(m.set_inertia(9, i).is_err());
        assert!(m.set_joint(noz, Joint::revolute(Vector3::x()).unwrap()).is_err());
    }

    #[test]
    fn multibody_model_set_inertia_takes_effect() {
        // A free body pushed by a constant body force: doubling the mass
        // between calls halves the acceleration (time-varying mass).
        let mut rng = Rng::new(61);
        let inertia = RigidInertia::new(2.0, Vector3::zeros(), Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 2.5)));
        let mut m = MultibodyModel::new(Vector3::zeros());
        m.add_body("body", None, Joint::free(), Xform::identity(), inertia).unwrap();
        let mut ws = Workspace::new(&m);
        let (q, _) = rng.state(&m, 1.0);
        let v = [0.0; 6];
        let f = [Force::new(0.0, 0.0, 0.0, 3.0, 0.0, 0.0)];
        let mut a1 = [0.0; 6];
        aba(&m, &mut ws, &q, &v, &[0.0; 6], Some(&f), &mut a1).unwrap();
        m.set_inertia(0, RigidInertia { mass: 4.0, h: inertia.h, ibar: inertia.ibar }).unwrap();
        let mut a2 = [0.0; 6];
        aba(&m, &mut ws, &q, &v, &[0.0; 6], Some(&f), &mut a2).unwrap();
        assert!((a1[3] - 1.5).abs() < 1e-14 && (a2[3] - 0.75).abs() < 1e-14, "{a1:?} {a2:?}");
    }

    #[test]
    fn multibody_model_system_keeps_unit_quaternions() {
        // A spinning, tumbling free chain integrated with RK4 at a coarse
        // step: after projection the quaternion norm is 1 to rounding.
        use crate::multibody::integrate::Rk4;
        use crate::multibody::system::MultibodySystem;
        let mut rng = Rng::new(63);
        let m = rng.tree(4, true, false, Vector3::zeros());
        let (q, v) = rng.state(&m, 3.0);
        let mut sys = MultibodySystem::new(m);
        let mut x = sys.state(&q, &v);
        Rk4::new(x.len()).integrate(&mut sys, 0.0, 1.0, &mut x, 0.01, |_, _| {}).unwrap();
        let quat = &sys.split(&x).0[3..7];
        let norm = quat.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-15, "|quat| = {norm}");
    }
}
