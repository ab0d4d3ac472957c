//! NOLILA3D: the nonlinear rigid-elastic launcher model (section 3.1.1).
//!
//! Eq. 3-1 (translation), 3-2 (rotation), 3-3 (local incidence), 3-4
//! (trajectory), 3-5 (Euler rates, yaw-pitch-roll), 3-6/3-7 (bending) and the
//! actuator of Eq. 3-14, with the wind inputs of Eq. 3-15 and an optional
//! roll torque.
//!
//! Frames and signs (docs/vehicle.md, "Conventions", derives each):
//! - SI: origin at the Earth's centre, X_I up through the pad; SB: X_B along
//!   the vehicle axis forward, Z_B in the pitch plane; T_BI = R1(φ) R2(θ) R3(ψ).
//! - Stations η from the nose, rearward (the sign of Eq. 3-3 implies it).
//! - The wind inputs are added to the body velocities as in Eq. 3-3: the air
//!   velocity relative to the body is (U, V + v_wind, W + w_wind).
//! - κ_i, ξ_i are the generalised coordinates of elastic displacements along
//!   −Y_B and −Z_B (displacement = −Σ κ_i φ_i(η), −Σ ξ_i φ_i(η)), φ' = dφ/dη.
//!   With this reading every sign of Eq. 3-1, 3-2, 3-6, 3-7 follows from
//!   first principles except one: the thrust-offset moment of the yaw
//!   equation, which first principles give as +(Tc + Ts) Σ κ_i φ_i(ηT)
//!   (the extracted paper prints −); this model uses the derived sign.
//!
//! The paper's bending equations neglect the aeroelastic effects (Eq. 3-6,
//! 3-7: only the thrust excites the modes) and so does this model by default.
//! [`Nolila3d::with_aeroelastic_coupling`] adds them, for the comparison with
//! the simulator, which loads the deformed, moving structure: the local
//! incidence of Eq. 3-3 gains the section's elastic turn and velocity, the
//! latter with the roll rate's share P × d of the displaced section,
//! α(η) = (W − (ηCG − η) Q − Σ (ξ̇_i + P κ_i) φ_i(η)) / U − Σ ξ_i φ'_i(η),
//! β(η) = (V + (ηCG − η) R − Σ (κ̇_i − P ξ_i) φ_i(η)) / U − Σ κ_i φ'_i(η),
//! and the distributed normal load does work on the modes:
//! Q_ξi = −∫ f_z φ_i dη = q̄ S ∫ dCN/dα φ_i α dη, Q_κi = q̄ S ∫ dCN/dα φ_i β dη.
//! The deflection in the moment arms and the section's turn in the force's
//! direction are second order and left out. The trim keeps ξ = κ = 0: the
//! generalised force that the programme pitch rate's incidence puts on the
//! modes there is left as a modal acceleration, not reported (the linear
//! model is affine in the modal coordinates, so its matrices do not see it).

use nalgebra::{Matrix3, Vector3};

use crate::atmosphere::us76;
use crate::error::ModelError;
use crate::flex::ModalData;
use crate::trajectory::{delivered_thrust_n, MU_EARTH_M3_S2, R_EARTH_M};
use crate::vehicle::{MassProperties, Vehicle};

/// Indices of the NOLILA3D state vector; the bending coordinates follow.
pub mod ix {
    pub const U: usize = 0;
    pub const V: usize = 1;
    pub const W: usize = 2;
    pub const P: usize = 3;
    pub const Q: usize = 4;
    pub const R: usize = 5;
    pub const PHI: usize = 6;
    pub const THETA: usize = 7;
    pub const PSI: usize = 8;
    pub const X: usize = 9;
    pub const Y: usize = 10;
    pub const Z: usize = 11;
    pub const DELTA: usize = 12;
    pub const DELTA_DOT: usize = 13;
    pub const EPS: usize = 14;
    pub const EPS_DOT: usize = 15;
    /// First bending index: κ_1, κ̇_1, κ_2, ... then ξ_1, ξ̇_1, ...
    pub const BENDING: usize = 16;
    pub const fn kappa(i: usize) -> usize {
        BENDING + 2 * i
    }
    pub const fn xi(ne: usize, i: usize) -> usize {
        BENDING + 2 * ne + 2 * i
    }
}

/// Indices of the NOLILA3D input vector.
pub mod iu {
    /// Commanded pitch-plane deflection ΔδC (about Y_B), rad.
    pub const DELTA_C: usize = 0;
    /// Wind incidence velocity w_wind (added to W, Eq. 3-3), m/s.
    pub const W_WIND: usize = 1;
    /// Commanded yaw-plane deflection ΔεC (about Z_B), rad.
    pub const EPS_C: usize = 2;
    /// Wind sideslip velocity v_wind (added to V), m/s.
    pub const V_WIND: usize = 3;
    /// External roll torque M_x, N·m (active only with `RollMode::Torque`).
    pub const ROLL_TORQUE: usize = 4;
    pub const COUNT: usize = 5;
}

/// How the roll rate evolves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RollMode {
    /// P held at its initial value (the parameter P0 of the linear models).
    Fixed,
    /// Ixx Ṗ + (Izz − Iyy) Q R = M_x (Eq. 3-2), M_x from the roll-torque input.
    Torque,
}

/// NOLILA3D frozen at one flight time: mass properties, thrust table values
/// and bending modes of that time.
#[derive(Debug, Clone)]
pub struct Nolila3d<'v> {
    pub vehicle: &'v Vehicle,
    pub t_s: f64,
    pub mass: MassProperties,
    pub modes: Vec<ModalData>,
    pub roll: RollMode,
    /// Factor on the aerodynamic coefficients (CA0 and CNα) of the data, 1 nominally: the
    /// dispersion of Table 5-1, run 1, and the `cna` parameter of the µ analysis.
    pub aero_scale: f64,
    /// Gauss points (η, weight) of the distributed-load quadrature.
    pub(crate) quadrature: Vec<(f64, f64)>,
    /// With the aeroelastic coupling, each mode's `[φ, φ']` at each quadrature point
    /// (`[point][mode]`); `None` for the paper's model.
    pub(crate) aero_shapes: Option<Vec<Vec<[f64; 2]>>>,
}

/// The quantities of one evaluation that the outputs and the trim look at.
#[derive(Debug, Clone)]
pub struct Loads {
    pub force_b_n: Vector3<f64>,
    pub moment_b_n_m: Vector3<f64>,
    pub thrust_b_n: Vector3<f64>,
    pub gravity_b_m_s2: Vector3<f64>,
    /// The distributed normal load's generalised forces `[Q_κi, Q_ξi]` per mode, N (empty
    /// without the aeroelastic coupling).
    pub modal_aero_n: Vec<[f64; 2]>,
}

/// T_BI = R1(φ) R2(θ) R3(ψ): components in SB of a vector given in SI.
pub fn t_bi(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    let r1 = Matrix3::new(1.0, 0.0, 0.0, 0.0, cf, sf, 0.0, -sf, cf);
    let r2 = Matrix3::new(ct, 0.0, -st, 0.0, 1.0, 0.0, st, 0.0, ct);
    let r3 = Matrix3::new(cp, sp, 0.0, -sp, cp, 0.0, 0.0, 0.0, 1.0);
    r1 * r2 * r3
}

/// Direction of a thrust rotated by δ about Y_B and ε about Z_B (unit vector).
pub fn thrust_direction(delta: f64, eps: f64) -> Vector3<f64> {
    let (sd, cd) = delta.sin_cos();
    let (se, ce) = eps.sin_cos();
    Vector3::new(ce * cd, se, -ce * sd)
}

impl<'v> Nolila3d<'v> {
    /// The model at flight time T with the given modes (`modes` may be
    /// shorter than the data's count, or empty for a rigid model).
    pub fn frozen(vehicle: &'v Vehicle, t_s: f64, modes: Vec<ModalData>, roll: RollMode) -> Result<Self, ModelError> {
        vehicle.check_time(t_s)?;
        // 3-point Gauss-Legendre on every segment of the load table: exact for
        // the piecewise-linear slope times a linear incidence.
        let st = vehicle.distribution_stations();
        let g = [(-(0.6f64).sqrt(), 5.0 / 9.0), (0.0, 8.0 / 9.0), ((0.6f64).sqrt(), 5.0 / 9.0)];
        let mut quadrature = Vec::with_capacity(3 * st.len());
        for w in st.windows(2) {
            let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
            for &(s, wt) in &g {
                quadrature.push((mid + half * s, half * wt));
            }
        }
        Ok(Self {
            vehicle,
            t_s,
            mass: vehicle.mass_properties(t_s),
            modes,
            roll,
            aero_scale: 1.0,
            quadrature,
            aero_shapes: None,
        })
    }

    /// The same model with the aeroelastic coupling (module doc): the modes' shapes along the
    /// body come from the data file's beam, the one source that has them, and must be the modes
    /// this model carries (the same frequency and pivot shape, to 1e-9). The load quadrature then
    /// runs four Gauss points between every load-distribution station and beam-mesh node, exact
    /// for the linear load slope times the modes' cubic shapes and quadratic slopes.
    pub fn with_aeroelastic_coupling(self) -> Result<Self, ModelError> {
        let shapes = crate::flex::bending_mode_shapes(self.vehicle, self.t_s)?;
        self.with_mode_shapes(&shapes)
    }

    /// [`Self::with_aeroelastic_coupling`] with the beam's modes at this time already solved
    /// (`flex::bending_mode_shapes`), so that a caller who built `modes` from them does not solve
    /// the beam twice.
    pub(crate) fn with_mode_shapes(mut self, shapes: &[crate::beam::BendingMode]) -> Result<Self, ModelError> {
        let t_s = self.t_s;
        if shapes.len() < self.modes.len() {
            return Err(ModelError::Aeroelastic {
                t_s,
                reason: format!("the model carries {} modes, the beam gives {}", self.modes.len(), shapes.len()),
            });
        }
        let pivot = self.vehicle.geometry.pivot_station_m;
        for (i, (m, s)) in self.modes.iter().zip(shapes).enumerate() {
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
            if !close(m.omega_rad_s, s.omega_rad_s) || !close(m.phi_pivot, s.phi(pivot)) {
                return Err(ModelError::Aeroelastic {
                    t_s,
                    reason: format!(
                        "mode {}: the model's ω = {} rad/s, φ(pivot) = {} are not the beam's {} rad/s, {}",
                        i + 1,
                        m.omega_rad_s,
                        m.phi_pivot,
                        s.omega_rad_s,
                        s.phi(pivot)
                    ),
                });
            }
        }
        let st = self.vehicle.distribution_stations();
        let (first, last) = (st[0], st[st.len() - 1]);
        let mut cuts: Vec<f64> = st.to_vec();
        if let Some(s) = shapes.first() {
            let mesh = s.mesh();
            cuts.extend((0..mesh.n_nodes()).map(|i| mesh.node_eta_m(i)).filter(|&e| e > first && e < last));
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        self.quadrature = cuts
            .windows(2)
            .flat_map(|w| {
                let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
                crate::beam::GAUSS4.map(|(x, wt)| (mid + half * x, half * wt))
            })
            .collect();
        let n = self.modes.len();
        self.aero_shapes = Some(
            self.quadrature
                .iter()
                .map(|&(eta, _)| shapes[..n].iter().map(|s| [s.phi(eta), s.dphi_deta(eta)]).collect())
                .collect(),
        );
        Ok(self)
    }

    /// Whether the aeroelastic coupling is on ([`Self::with_aeroelastic_coupling`]).
    pub fn is_aeroelastic(&self) -> bool {
        self.aero_shapes.is_some()
    }

    /// Number of bending modes per plane in this model.
    pub fn ne(&self) -> usize {
        self.modes.len()
    }

    /// Length of the state vector.
    pub fn n_states(&self) -> usize {
        ix::BENDING + 4 * self.ne()
    }

    /// Sums Σ_i c_i(mode) q_i over one plane's coordinates starting at `first`.
    fn modal_sum(&self, x: &[f64], first: usize, rate: bool, f: impl Fn(&ModalData) -> f64) -> f64 {
        let off = usize::from(rate);
        self.modes.iter().enumerate().map(|(i, m)| f(m) * x[first + 2 * i + off]).sum()
    }

    /// Forces and moments about the CG in SB, and gravity.
    pub fn loads(&self, x: &[f64], u: &[f64]) -> Result<Loads, ModelError> {
        let v = self.vehicle;
        let g = &v.geometry;
        let ne = self.ne();
        let (uu, vv, ww) = (x[ix::U], x[ix::V], x[ix::W]);
        let (q, r) = (x[ix::Q], x[ix::R]);
        let pos = Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]);
        let rn = pos.norm();
        let atm = us76((rn - R_EARTH_M).max(0.0))?;

        // gravity, spherical (Eq. 3-1's −m g X_I / R terms), in SB
        let tbi = t_bi(x[ix::PHI], x[ix::THETA], x[ix::PSI]);
        let gravity_b = tbi * (-MU_EARTH_M3_S2 / (rn * rn * rn) * pos);

        // aerodynamics: air velocity relative to the body (Eq. 3-3's wind sign)
        let (va, wa) = (vv + u[iu::V_WIND], ww + u[iu::W_WIND]);
        let vrel2 = uu * uu + va * va + wa * wa;
        let mach = vrel2.sqrt() / atm.speed_of_sound_m_s;
        let mut aero = v.aero(mach);
        aero.ca0 *= self.aero_scale;
        aero.cn_alpha_per_rad *= self.aero_scale;
        let qs = 0.5 * atm.density_kg_m3 * vrel2 * g.reference_area_m2;
        let cg = self.mass.cg_station_m;
        let (mut fy, mut fz, mut my, mut mz) = (0.0, 0.0, 0.0, 0.0);
        let mut modal_aero_n = vec![[0.0; 2]; if self.aero_shapes.is_some() { ne } else { 0 }];
        for (p, &(eta, wt)) in self.quadrature.iter().enumerate() {
            let dcn = v.normal_force_slope_per_m(&aero, eta) * wt;
            let arm = cg - eta; // forward of the CG is positive
            let mut alpha = (wa - arm * q) / uu; // Eq. 3-3
            let mut beta = (va + arm * r) / uu;
            if let Some(shapes) = &self.aero_shapes {
                // the section's elastic velocity (−Σ ξ̇ φ along Z_B, and P × d of its
                // displacement d = (0, −Σ κ φ, −Σ ξ φ)) and turn (−Σ ξ φ' about Y_B)
                let roll = x[ix::P];
                for (i, [phi, dphi]) in shapes[p].iter().take(ne).enumerate() {
                    let (k, s) = (ix::kappa(i), ix::xi(ne, i));
                    alpha -= phi * (x[s + 1] + roll * x[k]) / uu + dphi * x[s];
                    beta -= phi * (x[k + 1] - roll * x[s]) / uu + dphi * x[k];
                }
                for (q_aero, [phi, _]) in modal_aero_n.iter_mut().zip(&shapes[p]) {
                    q_aero[0] += qs * dcn * phi * beta;
                    q_aero[1] += qs * dcn * phi * alpha;
                }
            }
            fz -= qs * dcn * alpha;
            fy -= qs * dcn * beta;
            my += qs * dcn * arm * alpha; // Eq. 3-2, pitch
            mz -= qs * dcn * arm * beta; // Eq. 3-2, yaw
        }
        let fx = -qs * aero.ca0;

        // thrust at the pivot, along the local elastic axis plus the deflection
        let (tc, ts) =
            delivered_thrust_n(self.mass.tc_vac_n, self.mass.ts_vac_n, atm.pressure_pa, g.nozzle_exit_area_m2);
        let theta_y = -self.modal_sum(x, ix::xi(ne, 0), false, |m| m.dphi_pivot_per_m);
        let theta_z = self.modal_sum(x, ix::kappa(0), false, |m| m.dphi_pivot_per_m);
        let thrust_b = tc * thrust_direction(x[ix::DELTA] + theta_y, x[ix::EPS] + theta_z)
            + ts * thrust_direction(theta_y, theta_z);
        let r_t = Vector3::new(
            cg - g.pivot_station_m,
            -self.modal_sum(x, ix::kappa(0), false, |m| m.phi_pivot),
            -self.modal_sum(x, ix::xi(ne, 0), false, |m| m.phi_pivot),
        );
        let mut moment = r_t.cross(&thrust_b) + Vector3::new(0.0, my, mz);
        if self.roll == RollMode::Torque {
            moment.x += u[iu::ROLL_TORQUE];
        }
        Ok(Loads {
            force_b_n: thrust_b + Vector3::new(fx, fy, fz),
            moment_b_n_m: moment,
            thrust_b_n: thrust_b,
            gravity_b_m_s2: gravity_b,
            modal_aero_n,
        })
    }

    /// The state derivative ẋ = f(x, u), written into `dx`.
    pub fn rhs(&self, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), ModelError> {
        let ne = self.ne();
        let mp = &self.mass;
        let l = self.loads(x, u)?;
        let (uu, vv, ww) = (x[ix::U], x[ix::V], x[ix::W]);
        let (p, q, r) = (x[ix::P], x[ix::Q], x[ix::R]);
        let (phi, theta) = (x[ix::PHI], x[ix::THETA]);
        let m = mp.mass_kg;
        let a = l.force_b_n / m + l.gravity_b_m_s2;
        // Eq. 3-1
        dx[ix::U] = a.x - (q * ww - r * vv);
        dx[ix::V] = a.y - (r * uu - p * ww);
        dx[ix::W] = a.z - (p * vv - q * uu);
        // Eq. 3-2
        let (ixx, iyy, izz) = (mp.ixx_kg_m2, mp.iyy_kg_m2, mp.izz_kg_m2);
        dx[ix::P] = match self.roll {
            RollMode::Fixed => 0.0,
            RollMode::Torque => (l.moment_b_n_m.x - (izz - iyy) * q * r) / ixx,
        };
        dx[ix::Q] = (l.moment_b_n_m.y - (ixx - izz) * p * r) / iyy;
        dx[ix::R] = (l.moment_b_n_m.z - (iyy - ixx) * p * q) / izz;
        // Eq. 3-5
        let (sf, cf) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        dx[ix::PHI] = p + (sf * q + cf * r) * st / ct;
        dx[ix::THETA] = cf * q - sf * r;
        dx[ix::PSI] = (sf * q + cf * r) / ct;
        // Eq. 3-4
        let vel_i = t_bi(phi, theta, x[ix::PSI]).transpose() * Vector3::new(uu, vv, ww);
        dx[ix::X] = vel_i.x;
        dx[ix::Y] = vel_i.y;
        dx[ix::Z] = vel_i.z;
        // Eq. 3-14, both planes
        let act = &self.vehicle.actuator;
        let (wa, za) = (act.natural_frequency_rad_s, act.damping_ratio);
        dx[ix::DELTA] = x[ix::DELTA_DOT];
        dx[ix::DELTA_DOT] = wa * wa * (u[iu::DELTA_C] - x[ix::DELTA]) - 2.0 * za * wa * x[ix::DELTA_DOT];
        dx[ix::EPS] = x[ix::EPS_DOT];
        dx[ix::EPS_DOT] = wa * wa * (u[iu::EPS_C] - x[ix::EPS]) - 2.0 * za * wa * x[ix::EPS_DOT];
        // Eq. 3-6, 3-7: only the thrust excites the modes; the generalised
        // force is the thrust's lateral component times the shape at the
        // pivot, with the −Y/−Z displacement convention. With the aeroelastic
        // coupling the distributed normal load's generalised force is added.
        for (i, md) in self.modes.iter().enumerate() {
            let (w2, zw) = (md.omega_rad_s * md.omega_rad_s, 2.0 * md.damping_ratio * md.omega_rad_s);
            let [aero_k, aero_x] = l.modal_aero_n.get(i).copied().unwrap_or([0.0; 2]);
            let k = ix::kappa(i);
            let qk = (aero_k - l.thrust_b_n.y * md.phi_pivot) / md.generalized_mass_kg;
            dx[k] = x[k + 1];
            dx[k + 1] = qk - zw * x[k + 1] - w2 * x[k];
            let s = ix::xi(ne, i);
            let qx = (aero_x - l.thrust_b_n.z * md.phi_pivot) / md.generalized_mass_kg;
            dx[s] = x[s + 1];
            dx[s + 1] = qx - zw * x[s + 1] - w2 * x[s];
        }
        Ok(())
    }

    /// What the IMU measures, as perturbations about the reference attitude
    /// (θ_ref, ψ = 0): [v, r, Δψ, w, q, Δθ] with the elastic motion at the IMU
    /// station (gyros see the local section rotation, the navigation's lateral
    /// velocities the local elastic velocity).
    pub fn outputs(&self, x: &[f64], theta_ref: f64) -> [f64; 6] {
        let ne = self.ne();
        let (k0, x0) = (ix::kappa(0), ix::xi(ne, 0));
        let s = |first, rate, f: fn(&ModalData) -> f64| self.modal_sum(x, first, rate, f);
        [
            x[ix::V] - s(k0, true, |m| m.phi_imu),
            x[ix::R] + s(k0, true, |m| m.dphi_imu_per_m),
            x[ix::PSI] + s(k0, false, |m| m.dphi_imu_per_m) / x[ix::THETA].cos(),
            x[ix::W] - s(x0, true, |m| m.phi_imu),
            x[ix::Q] - s(x0, true, |m| m.dphi_imu_per_m),
            x[ix::THETA] - theta_ref - s(x0, false, |m| m.dphi_imu_per_m),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lila3d::{lila3d_of, nolila3d_for, Kind};
    use crate::trajectory::Trajectory;

    /// The coupling refuses modes that are not the beam's at the model's time, naming the mode.
    #[test]
    fn aeroelastic_coupling_refuses_modes_of_another_time() {
        let v = Vehicle::embedded().unwrap();
        let other = crate::flex::bending_modes(&v, 50.0).unwrap();
        let e = Nolila3d::frozen(&v, 55.0, other, RollMode::Fixed)
            .unwrap()
            .with_aeroelastic_coupling()
            .unwrap_err()
            .to_string();
        assert!(e.contains("T = 55 s") && e.contains("mode 1"), "{e}");
        let own = Nolila3d::frozen(&v, 55.0, crate::flex::bending_modes(&v, 55.0).unwrap(), RollMode::Fixed).unwrap();
        assert!(own.with_aeroelastic_coupling().unwrap().is_aeroelastic());
    }

    /// The aerodynamic force and moment scale with `aero_scale` and nothing else does:
    /// (L(1.2) − L(1)) = 0.2 (L(1) − L(0)) component by component, at an incidence.
    #[test]
    fn aero_scale_scales_the_aerodynamic_loads_only() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let mut model = nolila3d_for(&v, 55.0, Kind::Rigid).unwrap();
        let tp = crate::trim::trim(&model, &tr, 0.0).unwrap();
        let mut x = tp.x.clone();
        x[ix::W] += 15.0;
        x[ix::V] -= 10.0;
        let mut at = |k: f64| {
            model.aero_scale = k;
            let l = model.loads(&x, &tp.u).unwrap();
            [l.force_b_n, l.moment_b_n_m]
        };
        let (l0, l1, l12) = (at(0.0), at(1.0), at(1.2));
        for (a, (b, c)) in l0.iter().zip(l1.iter().zip(&l12)) {
            let (aero, extra) = (b - a, c - b);
            assert!(aero.norm() > 1e3, "an incidence must load the vehicle: {aero}");
            assert!((extra - 0.2 * aero).norm() <= 1e-9 * aero.norm(), "{extra} vs 0.2 x {aero}");
        }
    }

    /// Euler's equation for the roll axis (Eq. 3-2) with Q = R = 0: Ṗ = M_x / Ixx, the roll
    /// torque alone; with the roll held (`RollMode::Fixed`) Ṗ = 0.
    #[test]
    fn roll_torque_drives_the_roll_rate() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let mut model = nolila3d_for(&v, 55.0, Kind::Rigid).unwrap();
        let tp = crate::trim::trim(&model, &tr, 0.0).unwrap();
        model.roll = RollMode::Torque;
        let mut x = tp.x.clone();
        x[ix::Q] = 0.0;
        let mut u = tp.u;
        u[iu::ROLL_TORQUE] = 5_000.0;
        let mut dx = vec![0.0; model.n_states()];
        model.rhs(&x, &u, &mut dx).unwrap();
        assert!((dx[ix::P] - 5_000.0 / model.mass.ixx_kg_m2).abs() < 1e-12);
        model.roll = RollMode::Fixed;
        model.rhs(&x, &u, &mut dx).unwrap();
        assert_eq!(dx[ix::P], 0.0);
    }

    fn rk4(model: &Nolila3d, x: &mut [f64], u: &[f64], h: f64) {
        let n = x.len();
        let f = |x: &[f64]| {
            let mut d = vec![0.0; n];
            model.rhs(x, u, &mut d).unwrap();
            d
        };
        let k1 = f(x);
        let x2: Vec<f64> = (0..n).map(|i| x[i] + 0.5 * h * k1[i]).collect();
        let k2 = f(&x2);
        let x3: Vec<f64> = (0..n).map(|i| x[i] + 0.5 * h * k2[i]).collect();
        let k3 = f(&x3);
        let x4: Vec<f64> = (0..n).map(|i| x[i] + h * k3[i]).collect();
        let k4 = f(&x4);
        for i in 0..n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    /// The nonlinear model and its linearisation give the same response to a
    /// small nozzle step over 1 s (the nominal drift of the frozen trim point
    /// is removed by differencing two nonlinear runs).
    #[test]
    fn nonlinear_response_to_a_small_step_matches_lila3d() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let model = nolila3d_for(&v, 55.0, Kind::Flexible).unwrap();
        let lin = lila3d_of(&model, &tr, 20.0, Kind::Flexible).unwrap();
        let step = 1e-3; // rad on the commanded pitch deflection
        let (h, steps) = (1e-3, 1000);
        let (mut xs, mut x0) = (lin.trim.x.clone(), lin.trim.x.clone());
        let mut us = lin.trim.u;
        us[iu::DELTA_C] += step;
        // linear model, explicit RK4 on ẋ = A x + B u
        let ss = &lin.ss;
        let n = ss.n_states();
        let mut xl = vec![0.0; n];
        let lin_rhs = |x: &[f64]| -> Vec<f64> {
            (0..n).map(|i| (0..n).map(|j| ss.a[(i, j)] * x[j]).sum::<f64>() + ss.b[(i, 0)] * step).collect()
        };
        for _ in 0..steps {
            rk4(&model, &mut xs, &us, h);
            rk4(&model, &mut x0, &lin.trim.u, h);
            let k1 = lin_rhs(&xl);
            let t2: Vec<f64> = (0..n).map(|i| xl[i] + 0.5 * h * k1[i]).collect();
            let k2 = lin_rhs(&t2);
            let t3: Vec<f64> = (0..n).map(|i| xl[i] + 0.5 * h * k2[i]).collect();
            let k3 = lin_rhs(&t3);
            let t4: Vec<f64> = (0..n).map(|i| xl[i] + h * k3[i]).collect();
            let k4 = lin_rhs(&t4);
            for i in 0..n {
                xl[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        for (name, idx) in [("w", ix::W), ("q", ix::Q), ("theta", ix::THETA), ("v", ix::V), ("r", ix::R)] {
            let nonlinear = xs[idx] - x0[idx];
            let linear = xl[ss.state_index(name).unwrap()];
            let scale = linear.abs().max(1e-6);
            assert!((nonlinear - linear).abs() < 0.02 * scale, "{name}: nonlinear {nonlinear:e} vs linear {linear:e}");
        }
    }
}
