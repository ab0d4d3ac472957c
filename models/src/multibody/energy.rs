//! Energy and momentum of the whole tree (Featherstone 2008 ch. 2, spatial inertia and
//! momentum: kinetic energy `½ vᵀ I v`, momentum `h = I v`, which transforms as
//! a force vector), for conservation checks and the simulator's telemetry.

use nalgebra::Vector3;

use super::kinematics::{outward_pass, position_pass};
use super::model::{MultibodyModel, Workspace};
use super::spatial::Force;
use super::MultibodyError;

/// Kinetic energy `Σ ½ v_iᵀ I_i v_i` (body coordinates) plus the joints' armature `Σ ½ m q̇²`.
pub fn kinetic_energy(model: &MultibodyModel, ws: &mut Workspace, q: &[f64], v: &[f64]) -> Result<f64, MultibodyError> {
    model.check_call(ws, q, v, None)?;
    outward_pass(model, ws, q, v);
    let bodies: f64 =
        (0..model.nbodies()).map(|i| 0.5 * ws.v[i].dot(&model.body(i).inertia.mul_motion(&ws.v[i]))).sum();
    // the joints' armature (a modal joint's generalised masses): ½ m η̇²
    let armature: f64 = (0..model.nbodies())
        .map(|i| {
            model.v_range(i).enumerate().map(|(k, c)| 0.5 * model.body(i).joint.armature(k) * v[c] * v[c]).sum::<f64>()
        })
        .sum();
    Ok(bodies + armature)
}

/// Potential energy: gravity `−Σ m_i g · c_i` (centres of mass in inertial
/// coordinates, zero at the inertial origin) plus the joint springs
/// `Σ ½ k (q − q_rest)²`.
pub fn potential_energy(model: &MultibodyModel, ws: &mut Workspace, q: &[f64]) -> Result<f64, MultibodyError> {
    position_pass(model, ws, q)?;
    let g = model.gravity();
    let mut e = 0.0;
    for (i, b) in model.bodies().iter().enumerate() {
        let (rot, p) = ws.body_pose(i);
        let c_world: Vector3<f64> = p + rot * b.inertia.com();
        e -= b.inertia.mass * g.dot(&c_world);
        e += b.joint.spring_energy(&q[model.q_range(i)]);
    }
    Ok(e)
}

/// Total spatial momentum `Σ X_0i* I_i v_i = Σ X_i0ᵀ (I_i v_i)`: angular
/// momentum about the inertial origin and linear momentum, inertial axes,
/// `[L; p]`.
pub fn spatial_momentum(
    model: &MultibodyModel,
    ws: &mut Workspace,
    q: &[f64],
    v: &[f64],
) -> Result<Force, MultibodyError> {
    model.check_call(ws, q, v, None)?;
    outward_pass(model, ws, q, v);
    let mut h = Force::zeros();
    for i in 0..model.nbodies() {
        h += ws.x_base[i].tr_apply_force(&model.body(i).inertia.mul_motion(&ws.v[i]));
    }
    Ok(h)
}

/// Total mass and centre of mass (inertial coordinates).
pub fn center_of_mass(
    model: &MultibodyModel,
    ws: &mut Workspace,
    q: &[f64],
) -> Result<(f64, Vector3<f64>), MultibodyError> {
    position_pass(model, ws, q)?;
    let (mut m, mut mc) = (0.0, Vector3::zeros());
    for (i, b) in model.bodies().iter().enumerate() {
        let (rot, p) = ws.body_pose(i);
        m += b.inertia.mass;
        mc += (p + rot * b.inertia.com()) * b.inertia.mass;
    }
    Ok((m, if m > 0.0 { mc / m } else { mc }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::integrate::Rk4;
    use crate::multibody::joint::{Joint, SpringDamper};
    use crate::multibody::spatial::Xform;
    use crate::multibody::system::MultibodySystem;
    use crate::multibody::testutil::Rng;

    /// A free-floating chain: free base and `n` bodies alternating
    /// revolute and universal joints with undamped springs, every third a modal joint
    /// (its modes undamped).
    fn floating_chain(rng: &mut Rng, n: usize) -> MultibodyModel {
        let mut m = MultibodyModel::new(Vector3::zeros());
        m.add_body("base", None, Joint::free(), Xform::identity(), rng.inertia()).unwrap();
        for i in 1..=n {
            let sp = SpringDamper {
                stiffness: [rng.uniform(5.0, 20.0), rng.uniform(5.0, 20.0)],
                damping: [0.0; 2],
                q_rest: [rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)],
            };
            let j = if i % 3 == 0 {
                let j = rng.modal_joint(true);
                let x_tree = Xform::from_pose(rng.rotation(), Vector3::new(0.0, 0.0, 0.6) + rng.vec3(0.2));
                m.add_body(&format!("seg{i}"), Some(i - 1), j, x_tree, rng.inertia()).unwrap();
                continue;
            } else if i % 2 == 1 {
                Joint::revolute(rng.vec3(1.0) + Vector3::z()).unwrap()
            } else {
                Joint::universal(Vector3::x(), Vector3::y() + rng.vec3(0.3)).unwrap()
            };
            let x_tree = Xform::from_pose(rng.rotation(), Vector3::new(0.0, 0.0, 0.6) + rng.vec3(0.2));
            m.add_body(&format!("seg{i}"), Some(i - 1), j.with_spring(sp).unwrap(), x_tree, rng.inertia()).unwrap();
        }
        m
    }

    /// Integrate the chain for `t_end` s with RK4 at 1 kHz; return the worst
    /// relative drift of the energy, linear and angular momentum.
    fn drift(t_end: f64) -> (f64, f64, f64) {
        let mut rng = Rng::new(41);
        let model = floating_chain(&mut rng, 8);
        let mut ws = Workspace::new(&model);
        let (q0, v0) = rng.state(&model, 1.0);
        let energy = |ws: &mut Workspace, q: &[f64], v: &[f64]| {
            kinetic_energy(&model, ws, q, v).unwrap() + potential_energy(&model, ws, q).unwrap()
        };
        let e0 = energy(&mut ws, &q0, &v0);
        let h0 = spatial_momentum(&model, &mut ws, &q0, &v0).unwrap();
        let (l0, p0) = (super::super::spatial::ang(&h0), super::super::spatial::lin(&h0));
        assert!(e0 > 1.0 && l0.norm() > 1.0 && p0.norm() > 1.0, "the test needs motion: {e0}, {h0:?}");
        let nq = model.nq();
        let mut sys = MultibodySystem::new(model.clone());
        let mut x = sys.state(&q0, &v0);
        let (mut de, mut dl, mut dp) = (0.0f64, 0.0f64, 0.0f64);
        let mut k = 0usize;
        Rk4::new(x.len())
            .integrate(&mut sys, 0.0, t_end, &mut x, 1e-3, |_, x| {
                k += 1;
                if k == 100 {
                    k = 0;
                    let (q, v) = x.split_at(nq);
                    de = de.max((energy(&mut ws, q, v) - e0).abs() / e0);
                    let h = spatial_momentum(&model, &mut ws, q, v).unwrap();
                    dl = dl.max((super::super::spatial::ang(&h) - l0).norm() / l0.norm());
                    dp = dp.max((super::super::spatial::lin(&h) - p0).norm() / p0.norm());
                }
            })
            .unwrap();
        (de, dl, dp)
    }

    /// 100 s of simulated time (100 000 RK4 steps of a 9-body tree with 20
    /// dof): about 7 s in the test profile on the 2-core sandbox.
    #[test]
    fn multibody_energy_floating_chain_conserves_100s() {
        let (de, dl, dp) = drift(100.0);
        eprintln!("floating chain, 100 s RK4 1 kHz: energy {de:e}, angular momentum {dl:e}, linear momentum {dp:e}");
        assert!(de < 1e-6 && dl < 1e-6 && dp < 1e-6, "drift: energy {de:e}, L {dl:e}, p {dp:e}");
    }

    #[test]
    fn multibody_energy_gravity_work_balance() {
        // Under gravity alone (no springs, no damping) kinetic plus gravity
        // potential energy is constant, and the linear momentum grows as
        // M g t; the centre of mass falls as c₀ + ċ₀ t + ½ g t².
        let mut rng = Rng::new(43);
        let g = Vector3::new(0.0, 0.0, -9.81);
        let model = rng.tree(6, true, false, g);
        let mut ws = Workspace::new(&model);
        let (q0, v0) = rng.state(&model, 1.0);
        let e = |ws: &mut Workspace, q: &[f64], v: &[f64]| {
            kinetic_energy(&model, ws, q, v).unwrap() + potential_energy(&model, ws, q).unwrap()
        };
        let e0 = e(&mut ws, &q0, &v0);
        let p0 = super::super::spatial::lin(&spatial_momentum(&model, &mut ws, &q0, &v0).unwrap());
        let (mass, c0) = center_of_mass(&model, &mut ws, &q0).unwrap();
        let mut sys = MultibodySystem::new(model.clone());
        let mut x = sys.state(&q0, &v0);
        let t_end = 2.0;
        Rk4::new(x.len()).integrate(&mut sys, 0.0, t_end, &mut x, 1e-3, |_, _| {}).unwrap();
        let (q, v) = x.split_at(model.nq());
        let e1 = e(&mut ws, q, v);
        assert!((e1 - e0).abs() < 1e-7 * e0.abs().max(1.0), "energy {e0} → {e1}");
        let p1 = super::super::spatial::lin(&spatial_momentum(&model, &mut ws, q, v).unwrap());
        assert!((p1 - p0 - g * (mass * t_end)).norm() < 1e-8 * p1.norm(), "p {p0:?} → {p1:?}");
        let (_, c1) = center_of_mass(&model, &mut ws, q).unwrap();
        let c_exact = c0 + p0 / mass * t_end + g * (0.5 * t_end * t_end);
        assert!((c1 - c_exact).norm() < 1e-8 * c_exact.norm(), "CoM {c1:?} vs {c_exact:?}");
    }
}
