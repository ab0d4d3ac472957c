//! The simulated flight (paper Sec. 3.2): the multibody launcher of
//! [`super::launcher`] with its loads, integrated by fixed-step RK4.
//!
//! * Inertial frame: SI axes (X_I up through the pad, the nominal trajectory
//!   heading to −Z_I), origin at the pad; the Earth centre is at
//!   `−R_E X_I`. Gravity is central, evaluated at the nose segment every
//!   derivative call (uniform over the vehicle). No Earth rotation (as the
//!   nominal trajectory).
//! * Thrust: the delivered thrust `tc_vac − p(h) A_e` along the nozzle axis,
//!   through the pivot, optionally misaligned (two small angles in the
//!   nozzle frame) and offset (lateral point of application).
//! * Aerodynamics: axial `q̄ S CA0` on the nose segment along −X; normal
//!   loads distributed along every segment, `dF = −½ ρ |V| S dCN/dα(η) V⊥ dη`
//!   with `V⊥` the local lateral air velocity of the station (segment
//!   velocity at the station less the wind): the local incidence of Eq. 3-3
//!   in its small-angle form, integrated exactly over the piecewise-linear
//!   load distribution (per segment, three moments of the load shapes).
//! * Actuators: second-order (Eq. 3-14) with rate and stroke limits (the
//!   limits applied after each step); their positions are the rest angles of
//!   the gimbal's servo springs.
//! * External roll torque on the nose segment.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::environment::Environment;
use super::launcher::Launcher;
use super::modal::{GridPoint, StationShapes, MAX_MODES_PER_PLANE};
use super::SimError;
use crate::atmosphere::us76;
use crate::beam::GAUSS4;
use crate::multibody::{aba_after_kinematics, forward_kinematics, Force, OdeSystem, Rk4, Workspace};
use crate::nolila3d::t_bi;
use crate::trajectory::{delivered_thrust_n, Trajectory, MU_EARTH_M3_S2, R_EARTH_M};
use crate::vehicle::Vehicle;

/// What an ideal IMU on the IMU segment reads (gyro rates in that
/// segment's axes; the segment's attitude as Euler angles of T_BI =
/// R1(φ) R2(θ) R3(ψ)); plus the navigation velocity in those axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuReading {
    pub t_s: f64,
    pub rate_rad_s: [f64; 3],
    pub phi_rad: f64,
    pub theta_rad: f64,
    pub psi_rad: f64,
    /// Inertial velocity of the IMU point in IMU-segment axes [u, v, w].
    pub velocity_b_m_s: [f64; 3],
}

/// Flight quantities for the figures of merit at the current state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlightOutputs {
    pub altitude_m: f64,
    pub qbar_pa: f64,
    /// Total incidence at the nose (air-relative; the chain's nose segment, the modal body's nose
    /// section), rad.
    pub alpha_total_rad: f64,
    pub alpha_pitch_rad: f64,
    pub alpha_yaw_rad: f64,
    pub position_m: [f64; 3],
    pub velocity_m_s: [f64; 3],
}

/// Euler angles (φ, θ, ψ) of T_BI = R1(φ) R2(θ) R3(ψ) from the body→inertial rotation.
pub fn euler_from_rotation(r_bi: &Matrix3<f64>) -> [f64; 3] {
    let t = r_bi.transpose();
    let theta = (-t[(0, 2)]).clamp(-1.0, 1.0).asin();
    [t[(1, 2)].atan2(t[(2, 2)]), theta, t[(0, 1)].atan2(t[(0, 0)])]
}

/// The launcher, its environment and the actuator states, as an ODE.
pub struct Flight<'v> {
    pub vehicle: &'v Vehicle,
    /// The launcher flown; its segment cuts must stay those it had at [`Flight::new`] (the load
    /// quadrature is taken there; the mass update and the recalibrations keep them).
    pub launcher: Launcher,
    pub env: Environment,
    ws: Workspace,
    qdd: Vec<f64>,
    f_ext: Vec<Force>,
    tau: Vec<f64>,
    /// Commanded deflections [δ_c, ε_c], rad, held over a step.
    pub command_rad: [f64; 2],
    /// If set, mass properties and thrust frozen at this time.
    pub frozen_time_s: Option<f64>,
    /// Gravity on/off (off for the frozen-time cross-check).
    pub gravity: bool,
    /// Aerodynamic loads on/off.
    pub aero_on: bool,
    /// Thrust on/off (off for the conservation check).
    pub thrust_on: bool,
    /// Interval of the stiffness recalibration in flight, s.
    pub calibration_interval_s: f64,
    last_calibration_s: f64,
    /// The chain's spectral radius (rad/s), the flight time it was computed at and how long it
    /// stands (s).
    spectral_radius: Option<(f64, f64, f64)>,
    /// The chain's normal-load moments, one per segment ([`segment_load_moments`]); empty on
    /// the modal body.
    segment_moments: Vec<SegmentLoadMoments>,
    /// The modal body's load moments ([`Flight::update_load_moments`]), nose and body shapes, and
    /// their polynomials in the interpolation weight on each interval of the modal table.
    load_moments: [LoadMoments; 2],
    load_moment_poly: Vec<[[LoadMoments; 3]; 2]>,
}

/// Per interval `[t_i, t_i+1]` of the modal table, nose and body shapes: `G₀, G₁, G₂` with
/// `Σ_p w_p s_c(η_p) b_p(w) b_p(w)ᵀ = G₀ + w G₁ + w² G₂` for `b_p(w) = b_p(t_i) + w Δb_p`
/// ([`Flight::update_load_moments`]).
fn load_moment_polynomials(
    points: &[LoadPoint],
    point_shapes: &[StationShapes],
    intervals: usize,
) -> Vec<[[LoadMoments; 3]; 2]> {
    let basis = |p: &LoadPoint, (phi, dphi): ModeValues| {
        let mut b = LoadBasis::zeros();
        b[0] = 1.0;
        b[1] = p.x_m;
        for k in 0..MAX_MODES_PER_PLANE {
            b[2 + k] = phi[k];
            b[2 + MAX_MODES_PER_PLANE + k] = dphi[k];
        }
        b
    };
    (0..intervals)
        .map(|i| {
            let mut g = [[LoadMoments::zeros(); 3]; 2];
            for (p, shapes) in points.iter().zip(point_shapes) {
                let b0 = basis(p, shapes.at(GridPoint { i, w: 0.0 }));
                let db = basis(p, shapes.at(GridPoint { i, w: 1.0 })) - b0;
                let terms = [b0 * b0.transpose(), b0 * db.transpose() + db * b0.transpose(), db * db.transpose()];
                for (c, gc) in g.iter_mut().enumerate() {
                    for (gk, t) in gc.iter_mut().zip(&terms) {
                        *gk += t * (p.weight_m * p.shapes[c]);
                    }
                }
            }
            g
        })
        .collect()
}

/// The basis of a station's load on the modal body: `[1, x, φ_1..φ_3, φ'_1..φ'_3]`.
type LoadBasis = nalgebra::SVector<f64, { 2 + 2 * MAX_MODES_PER_PLANE }>;
type LoadMoments = nalgebra::SMatrix<f64, { 2 + 2 * MAX_MODES_PER_PLANE }, { 2 + 2 * MAX_MODES_PER_PLANE }>;

/// φ and dφ/dη of each mode at one station.
type ModeValues = ([f64; MAX_MODES_PER_PLANE], [f64; MAX_MODES_PER_PLANE]);

/// One Gauss point of the modal body's normal-load quadrature ([`modal_load_points`]).
#[derive(Debug, Clone, Copy)]
struct LoadPoint {
    /// Position in the segment frame: `a_i − η` along X, m.
    x_m: f64,
    /// Station η from the nose, m.
    eta_m: f64,
    /// Gauss weight times the half-length, m.
    weight_m: f64,
    /// The nose and body load shapes at the station (`Vehicle::normal_force_shapes_at`).
    shapes: [f64; 2],
}

/// Gauss–Legendre nodes and weights on [−1, 1], two points (exact to degree 3).
const GAUSS_2: [(f64, f64); 2] = [(-0.577_350_269_189_625_8, 1.0), (0.577_350_269_189_625_8, 1.0)];

/// The stations of `[a, b]` where the load distribution's shapes may kink, with both ends, and
/// `extra` stations (ascending, the ones within 1e-9 of the span of another dropped).
fn load_cuts(vehicle: &Vehicle, a: f64, b: f64, extra: &[f64]) -> Vec<f64> {
    let mut cuts: Vec<f64> = vehicle
        .distribution_stations()
        .iter()
        .chain(extra)
        .copied()
        .filter(|&eta| eta > a && eta < b)
        .chain([a, b])
        .collect();
    cuts.sort_by(f64::total_cmp);
    // a station shared by both tables to rounding makes no interval
    cuts.dedup_by(|hi, lo| *hi - *lo <= 1e-9 * (b - a));
    cuts
}

/// One segment's normal-load moments: for the nose and the body load shapes `s_c`,
/// `[∫ s_c, ∫ s_c x, ∫ s_c x²]` over the segment, `x = a_i − η` the station in its frame.
///
/// A rigid segment's lateral air velocity is affine in `x` (its origin's plus `ω × r`), so its
/// normal load and that load's moment about the origin are these three numbers times the state
/// ([`Flight::loads`]): no sum over stations per derivative.
#[derive(Debug, Clone, Copy)]
struct SegmentLoadMoments {
    body: usize,
    shapes: [[f64; 3]; 2],
}

/// The chain's [`SegmentLoadMoments`], exact: two Gauss points on each interval between the
/// segment's ends and the load distribution's stations inside it, on which each shape is linear
/// and the integrand, a linear times `x²` at most, is a cubic.
///
/// Before 2026-12-25 the chain took three Gauss points on each whole segment, across the shapes'
/// kinks: on the rigid launcher's one 30 m segment that made the nose shape's normal force 27 %
/// too large and moved its centroid from 2.54 to 3.38 m (the 20 segments' 1.5 m: 0.4 %). Empty
/// on the modal body.
fn segment_load_moments(vehicle: &Vehicle, launcher: &Launcher) -> Vec<SegmentLoadMoments> {
    if launcher.modal.is_some() {
        return Vec::new();
    }
    launcher
        .chain
        .segments
        .iter()
        .enumerate()
        .map(|(body, seg)| {
            let mut shapes = [[0.0; 3]; 2];
            for w in load_cuts(vehicle, seg.start_m, seg.end_m, &[]).windows(2) {
                let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
                for (xi, wt) in GAUSS_2 {
                    let eta = mid + half * xi;
                    let x = seg.start_m - eta;
                    for (m, s) in shapes.iter_mut().zip(vehicle.normal_force_shapes_at(eta)) {
                        let ws = wt * half * s;
                        m[0] += ws;
                        m[1] += ws * x;
                        m[2] += ws * x * x;
                    }
                }
            }
            SegmentLoadMoments { body, shapes }
        })
        .collect()
}

/// The modal body's normal-load quadrature: four Gauss points on each interval between
/// consecutive breakpoints of the tables the load moments multiply, the stations of the load
/// distribution (on which the nose and body shapes are linear) and the nodes of the modes' beam
/// mesh (on which each mode shape is one Hermite cubic). A moment's integrand `s(η) b_i b_j` is
/// then at most a linear times two cubics on each interval, degree 7, which four points
/// integrate exactly: the quadrature has no error of its own. (Ten equal intervals with three
/// points, before, moved the open-loop divergence of the 0.1 deg nozzle step at 50 s by 4 % of
/// its pitch rate at 3 s: `sim_nozzle_step_matches_flexible_lila3d`.) Empty on the chain.
fn modal_load_points(vehicle: &Vehicle, launcher: &Launcher) -> Vec<LoadPoint> {
    let Some(m) = &launcher.modal else { return Vec::new() };
    let s = launcher.chain.segments[0];
    let cuts = load_cuts(vehicle, s.start_m, s.end_m, &m.table.mesh_nodes_m());
    cuts.windows(2)
        .flat_map(|w| {
            let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
            GAUSS4.map(|(xi, wt)| {
                let eta = mid + half * xi;
                LoadPoint {
                    x_m: s.start_m - eta,
                    eta_m: eta,
                    weight_m: wt * half,
                    shapes: vehicle.normal_force_shapes_at(eta),
                }
            })
        })
        .collect()
}

/// h·ρ (ρ the largest |λ| of the linearised chain) kept at or below this, against RK4's
/// stability limits 2√2 ≈ 2.83 on the imaginary axis and 2.79 on the real one: a margin for the
/// chain's frequencies rising between two checks.
pub const RK4_STABLE_H_RHO: f64 = 2.0;

/// Flight time between two computations of the chain's spectral radius, s: late in the burn it
/// rises by about 4 % in that time (5000 rad/s at 96 s, 8500 at 100 s, 20 segments), within the
/// margin of [`RK4_STABLE_H_RHO`]. Where the step is far inside the limit (the rigid launcher,
/// whose fastest mode is the nozzle's 94 rad/s servo mode: h·ρ ≈ 0.2 at 2 ms) the interval is
/// stretched by the margin, `(RK4_STABLE_H_RHO / (h·ρ))` times, up to [`RHO_CHECK_MAX_S`]: ρ would
/// have to grow by that factor before the next check to break the limit.
const RHO_CHECK_INTERVAL_S: f64 = 0.5;

/// The longest interval between two computations of the spectral radius, s.
const RHO_CHECK_MAX_S: f64 = 5.0;

impl<'v> Flight<'v> {
    pub fn new(vehicle: &'v Vehicle, launcher: Launcher, env: Environment) -> Self {
        let ws = Workspace::new(&launcher.model);
        let (nv, nb) = (launcher.model.nv(), launcher.model.nbodies());
        let segment_moments = segment_load_moments(vehicle, &launcher);
        let load_points = modal_load_points(vehicle, &launcher);
        let point_shapes: Vec<StationShapes> = match &launcher.modal {
            Some(m) => load_points.iter().map(|p| m.table.station(p.eta_m)).collect(),
            None => Vec::new(),
        };
        let load_moment_poly = match &launcher.modal {
            Some(m) => load_moment_polynomials(&load_points, &point_shapes, m.table.times_s.len().max(2) - 1),
            None => Vec::new(),
        };
        let mut flight = Self {
            segment_moments,
            load_moments: [LoadMoments::zeros(); 2],
            load_moment_poly,
            vehicle,
            launcher,
            env,
            ws,
            qdd: vec![0.0; nv],
            f_ext: vec![Force::zeros(); nb],
            tau: vec![0.0; nv],
            command_rad: [0.0; 2],
            frozen_time_s: None,
            gravity: true,
            aero_on: true,
            thrust_on: true,
            calibration_interval_s: 5.0,
            last_calibration_s: f64::NEG_INFINITY,
            spectral_radius: None,
        };
        flight.update_load_moments();
        flight
    }

    pub fn nq(&self) -> usize {
        self.launcher.model.nq()
    }

    /// State `[q; v; δ, δ̇, ε, ε̇]` on the nominal trajectory at `t_s`:
    /// undeformed, attitude θ0, pitch rate Q0, velocity along γ.
    pub fn initial_state(&self, tr: &Trajectory, t_s: f64) -> Vec<f64> {
        let s = tr.at(t_s);
        let model = &self.launcher.model;
        let mut q = model.neutral_q();
        let r_bi = t_bi(0.0, s.theta0_rad, 0.0).transpose();
        let quat = UnitQuaternion::from_matrix(&r_bi);
        // nose origin: centre of mass position on the trajectory + the arm
        let cg = self.vehicle.mass_properties(t_s).cg_station_m;
        let x_nose_b = Vector3::new(cg, 0.0, 0.0);
        let p_cg = Vector3::new(s.x_m - R_EARTH_M, 0.0, s.z_m);
        let p = p_cg + r_bi * x_nose_b;
        q[0..3].copy_from_slice(p.as_slice());
        q[3..7].copy_from_slice(&[quat.w, quat.i, quat.j, quat.k]);
        let v_i = Vector3::new(s.gamma_rad.cos(), 0.0, -s.gamma_rad.sin()) * s.velocity_m_s;
        let w_b = Vector3::new(0.0, s.q0_rad_s, 0.0);
        let v_b = r_bi.transpose() * v_i + w_b.cross(&x_nose_b);
        let mut x = q;
        let mut v = vec![0.0; model.nv()];
        v[0..3].copy_from_slice(w_b.as_slice());
        v[3..6].copy_from_slice(v_b.as_slice());
        x.extend(v);
        x.extend([0.0; 4]);
        x
    }

    fn mass_time(&self, t_s: f64) -> f64 {
        self.frozen_time_s.unwrap_or(t_s)
    }

    /// Gravity at inertial position `p` (pad origin), m/s².
    fn gravity_at(p: &Vector3<f64>) -> Vector3<f64> {
        let r = p + Vector3::new(R_EARTH_M, 0.0, 0.0);
        -r * (MU_EARTH_M3_S2 / r.norm().powi(3))
    }

    /// External loads for state `(q, v)` into `self.f_ext` (needs the
    /// kinematics of that state in `self.ws`); returns the outputs, their
    /// incidence angles only `with_angles` (the derivative does not read them).
    fn loads(&mut self, t_s: f64, with_angles: bool, x: &[f64]) -> Result<FlightOutputs, SimError> {
        let l = &self.launcher;
        let v = self.vehicle;
        // the modal body's quadrature follows the vehicle's tables, which no update changes
        let n_seg = l.chain.segments.len();
        if l.modal.is_none() && self.segment_moments.len() != n_seg {
            return Err(SimError::Config(format!(
                "the launcher has {n_seg} segments, the load moments taken at Flight::new {}: build a new Flight for another launcher",
                self.segment_moments.len()
            )));
        }
        self.f_ext.iter_mut().for_each(|f| *f = Force::zeros());
        self.tau.iter_mut().for_each(|t| *t = 0.0);
        // the modal body's coordinates and rates, [pitch 1..n, yaw 1..n]
        let modal = l.modal.as_ref().map(|m| {
            let (qr, vr) = (l.model.q_range(m.node), l.model.v_range(m.node));
            let nq = l.model.nq();
            (m.table.modes_per_plane, vr.start, &x[qr], &x[nq + vr.start..nq + vr.end])
        });
        let (r0, p0) = self.ws.body_pose(0);
        let altitude = ((p0 + Vector3::new(R_EARTH_M, 0.0, 0.0)).norm() - R_EARTH_M).max(0.0);
        let atm = us76(altitude.min(84_000.0)).map_err(|e| SimError::Config(format!("atmosphere: {e}")))?;
        let wind_i = self.env.wind_m_s(t_s, altitude);
        let v0 = self.ws.body_velocity(0);
        let vel0_b = Vector3::new(v0[3], v0[4], v0[5]);
        let air0_b = vel0_b - r0.transpose() * wind_i;
        let speed = air0_b.norm();
        let qbar = 0.5 * atm.density_kg_m3 * speed * speed;
        let mach = speed / atm.speed_of_sound_m_s;
        let mut aero = v.aero(mach.min(*v.mach_table().last().unwrap_or(&8.0)));
        aero.cn_alpha_per_rad *= self.env.aero_scale;
        aero.ca0 *= self.env.aero_scale;
        let sref = v.geometry.reference_area_m2;
        let mut out = FlightOutputs {
            altitude_m: altitude,
            qbar_pa: qbar,
            position_m: [p0[0], p0[1], p0[2]],
            velocity_m_s: {
                let vi = r0 * vel0_b;
                [vi[0], vi[1], vi[2]]
            },
            ..FlightOutputs::default()
        };
        if with_angles && speed > 1.0 {
            // the incidence at the nose, in the nose section's axes: the chain's nose segment, or
            // the modal body's nose section, deflected and turned with the modes
            let air = match (&modal, &l.modal) {
                (Some((n, _, q, qd)), Some(m)) => {
                    let s = m.nose.section_motion(m.at, *n, q, qd);
                    let a = air0_b + s.deflection_rate;
                    a - s.turn.cross(&a)
                }
                _ => air0_b,
            };
            out.alpha_pitch_rad = air[2].atan2(air[0]);
            out.alpha_yaw_rad = air[1].atan2(air[0]);
            out.alpha_total_rad = air[1].hypot(air[2]).atan2(air[0]);
        }
        if self.aero_on && speed > 1.0 {
            // axial force on the nose segment
            self.f_ext[0][3] -= qbar * sref * aero.ca0;
            if let Some((n, v0, q, qd)) = modal {
                let k_aero = -0.5 * atm.density_kg_m3 * speed * sref;
                let (w, vo, wind_b) = self.body_motion(0, &wind_i);
                let weights =
                    [aero.cn_alpha_per_rad * (1.0 - aero.body_weight), aero.cn_alpha_per_rad * aero.body_weight];
                let g = self.load_moments[0] * weights[0] + self.load_moments[1] * weights[1];
                let air = vo - wind_b;
                // the coefficients of the basis [1, x, φ_k, φ'_k] in the lateral air velocity across
                // each station's section, planes y and z (module doc of `load_moments`)
                let (mut cy, mut cz) = (LoadBasis::zeros(), LoadBasis::zeros());
                cy[0] = air[1];
                cy[1] = w[2];
                cz[0] = air[2];
                cz[1] = -w[1];
                for k in 0..n {
                    // the deflection rate, and the roll rate's ω × d of the displaced section
                    // (first order: the roll rate is a flight condition, not a perturbation)
                    cy[2 + k] = qd[n + k] - w[0] * q[k];
                    cz[2 + k] = qd[k] + w[0] * q[n + k];
                    cy[2 + MAX_MODES_PER_PLANE + k] = air[0] * q[n + k];
                    cz[2 + MAX_MODES_PER_PLANE + k] = air[0] * q[k];
                }
                let (gy, gz) = (g * cy, g * cz);
                let mut fx = 0.0;
                for k in 0..n {
                    let d = 2 + MAX_MODES_PER_PLANE + k;
                    fx += q[k] * gz[d] + q[n + k] * gy[d];
                    self.tau[v0 + k] += k_aero * gz[2 + k];
                    self.tau[v0 + n + k] += k_aero * gy[2 + k];
                }
                let (f, m) = (Vector3::new(fx, gy[0], gz[0]) * k_aero, Vector3::new(0.0, -gz[1], gy[1]) * k_aero);
                for k in 0..3 {
                    self.f_ext[0][k] += m[k];
                    self.f_ext[0][3 + k] += f[k];
                }
            } else {
                // Σ over the segment of K s(η) (air_y, air_z) and of its moment r × dF, with
                // air = u + ω × (x, 0, 0): the moments A_k = Σ s x^k times the state
                let k_aero = -0.5 * atm.density_kg_m3 * speed * sref;
                for sm in &self.segment_moments {
                    let (w, vo, wind_b) = self.body_motion(sm.body, &wind_i);
                    let u = vo - wind_b;
                    let a: [f64; 3] = std::array::from_fn(|k| {
                        Vehicle::normal_force_slope_from_shapes(&aero, [sm.shapes[0][k], sm.shapes[1][k]])
                    });
                    let (fy, fz) = (k_aero * (a[0] * u[1] + a[1] * w[2]), k_aero * (a[0] * u[2] - a[1] * w[1]));
                    let (my, mz) = (-k_aero * (a[1] * u[2] - a[2] * w[1]), k_aero * (a[1] * u[1] + a[2] * w[2]));
                    let f = &mut self.f_ext[sm.body];
                    f[1] += my;
                    f[2] += mz;
                    f[4] += fy;
                    f[5] += fz;
                }
            }
        }
        if self.thrust_on {
            // thrust through the pivot along the (misaligned) nozzle axis
            let (tc_vac, ts_vac) = v.vacuum_thrust_n(self.mass_time(t_s));
            let (tc, _) = delivered_thrust_n(tc_vac, ts_vac, atm.pressure_pa, v.geometry.nozzle_exit_area_m2);
            let [ay, az] = self.env.thrust_misalignment_rad;
            let dir = Vector3::new(1.0, az, -ay).normalize();
            let f = dir * tc;
            let at = Vector3::new(0.0, self.env.thrust_offset_m[0], self.env.thrust_offset_m[1]);
            let m = at.cross(&f);
            let nz = l.nozzle;
            for k in 0..3 {
                self.f_ext[nz][k] += m[k];
                self.f_ext[nz][3 + k] += f[k];
            }
        }
        self.f_ext[0][0] += self.env.roll_torque_n_m(t_s);
        Ok(out)
    }

    /// The modal body's inertial forces of the rotating reference body, on the modes, into
    /// `self.tau`: the modes are deflections `u = (0, Σ φ_k q_yaw,k, Σ φ_k q_pitch,k)` in the
    /// reference body's axes, which turn at ω = (P, Q, R), so the structure's mass feels the
    /// Coriolis force −2 ω × u̇ and the centrifugal force −ω × (ω × u) as well as the modal
    /// joint's armature `m_k q̈_k`. Projected on the modes (`∫ m φ_j φ_k = m_k δ_jk`) they are the
    /// first-order terms of the kinetic energy `½ ∫ m |ω × u + u̇|²` (Lagrange):
    /// `τ_pitch,k += m_k ((P² + Q²) q_pitch,k − Q R q_yaw,k − 2 P q̇_yaw,k)`,
    /// `τ_yaw,k += m_k ((P² + R²) q_yaw,k − Q R q_pitch,k + 2 P q̇_pitch,k)`.
    /// The roll rate's share is the one that matters: it splits each mode into whirls at ω ± P in
    /// the body's axes, so that the bending of the spinning, axisymmetric launcher keeps its plane
    /// in inertial space (`sim_spinning_launcher_bending_plane_turns_with_the_sections_roll_inertia`).
    /// Left out: the roll acceleration's `−Ṗ e_x × u` (it needs the accelerations being solved
    /// for; Ṗ is the roll torque over Ixx), and the reaction of these forces on the reference
    /// body, second order in the deformation (the deformed body's added roll inertia
    /// `Σ m_k |q_k|²` and angular momentum `Σ m_k (q_yaw,k q̇_pitch,k − q_pitch,k q̇_yaw,k)`).
    ///
    /// And the gyroscopic moments of the spinning sections' own roll inertia `j_x(η)`, which the
    /// beam's modes (no rotary inertia) do not carry: a section turned by the bending,
    /// `θ = (0, θy, θz)` with `θy = Σ φ'_k q_pitch,k`, `θz = −Σ φ'_k q_yaw,k`, spins about its
    /// own axis at `ω_x' = P (1 − ½|θ|²) − (θy R − θz Q) − ½ (θ × θ̇)_x`, and the first-order
    /// terms of `½ ∫ j_x ω_x'²` give the moments `−j_x (P θ̇z + (P² − R²) θy + Q R θz)` about Y
    /// and `−j_x (−P θ̇y + (P² − Q²) θz + Q R θy)` about Z, projected on the slopes through
    /// `G_kl = ∫ j_x φ'_k φ'_l` ([`super::modal::ModalTable::polar_kg`]):
    /// `τ_pitch,k += Σ_l G_kl (P q̇_yaw,l − (P² − R²) q_pitch,l + Q R q_yaw,l)`,
    /// `τ_yaw,k += Σ_l G_kl (−P q̇_pitch,l − (P² − Q²) q_yaw,l + Q R q_pitch,l)`.
    /// The P q̇ term opposes the mass's Coriolis term: in inertial space the plane of a bending
    /// mode turns in the sense of the spin at about `P G_kk / (2 m_k)` (docs/simulator.md,
    /// `sim_spinning_launcher_bending_plane_turns_with_the_sections_roll_inertia`). The
    /// section's transverse rotary inertia (`j_x / 2` for a thin axisymmetric slice), whose
    /// Coriolis term would add `2 j_t P θ̇` and its inertia `j_t θ̈`, stays out with the beam's (the Euler–Bernoulli
    /// modes whose frequencies are the data file's); so does the zeroth-order distributed
    /// moment `−j_x P (R, −Q)` of the rigid rotation, whose resultant the reference body's own
    /// `ω × I ω` carries, and the roll acceleration's `½ j_x Ṗ θ` terms as above.
    fn add_rotating_frame_forces(&mut self, x: &[f64]) {
        let l = &self.launcher;
        let Some(m) = &l.modal else { return };
        let model = &l.model;
        let (qr, vr) = (model.q_range(m.node), model.v_range(m.node));
        let (nq, n) = (model.nq(), m.table.modes_per_plane);
        let (q, qd) = (&x[qr], &x[nq + vr.start..nq + vr.end]);
        // the reference body's ω = (P, Q, R)
        let w = self.ws.body_velocity(0);
        let (wx, wy, wz) = (w[0], w[1], w[2]);
        let joint = &model.body(m.node).joint;
        let g = &m.polar_kg;
        for k in 0..n {
            let (mp, my) = (joint.armature(k), joint.armature(n + k));
            let (mut gyro_p, mut gyro_y) = (0.0, 0.0);
            for l in 0..n {
                gyro_p += g[k][l] * (wx * qd[n + l] - (wx * wx - wz * wz) * q[l] + wy * wz * q[n + l]);
                gyro_y += g[k][l] * (-wx * qd[l] - (wx * wx - wy * wy) * q[n + l] + wy * wz * q[l]);
            }
            self.tau[vr.start + k] +=
                mp * ((wx * wx + wy * wy) * q[k] - wy * wz * q[n + k] - 2.0 * wx * qd[n + k]) + gyro_p;
            self.tau[vr.start + n + k] +=
                my * ((wx * wx + wz * wz) * q[n + k] - wy * wz * q[k] + 2.0 * wx * qd[k]) + gyro_y;
        }
    }

    /// Body `i`'s angular velocity and origin velocity (body axes) and the wind in its axes.
    fn body_motion(&self, i: usize, wind_i: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (ri, _) = self.ws.body_pose(i);
        let vi = self.ws.body_velocity(i);
        (Vector3::new(vi[0], vi[1], vi[2]), Vector3::new(vi[3], vi[4], vi[5]), ri.transpose() * wind_i)
    }

    /// The modal body's load moments at the shapes of now: `Σ_p w_p s_c(η_p) b_p b_pᵀ` over the
    /// quadrature points, `s_c` the nose and body load shapes, `b_p = [1, x_p, φ_k(η_p), φ'_k(η_p)]`.
    ///
    /// At a station the normal load is `dF = K s(η) w (b · c)` in each plane, `K = −½ ρ |V| S`,
    /// `s = CNα ((1 − β) s_nose + β s_body)` and `c` the state's coefficients of the lateral air
    /// velocity across the section (the origin's, the rate times the arm, the deflection rates
    /// with the roll rate times the deflection, the section's turn times the axial air speed).
    /// The totals the dynamics need (the force, its moment about the origin, the modes'
    /// generalised forces `Σ φ_k dF` and the axial part `Σ θ dF` of the load across the turned
    /// sections) are each a row of these moments times `c`: two 8 × 8 products per derivative
    /// instead of a sum over the stations. The same
    /// quadrature to rounding, less the second-order terms the station sum would add (the
    /// deflection in the moment arm, and in `ω × r` but for the roll rate's share).
    ///
    /// The shapes are linear in the table's interpolation weight `w` between two grid times, so
    /// the moments are quadratic in it: per grid interval `G₀ + w G₁ + w² G₂`, taken once at
    /// [`Flight::new`] ([`load_moment_polynomials`]) and evaluated here at every mass update.
    fn update_load_moments(&mut self) {
        let Some(m) = &self.launcher.modal else { return };
        let at = m.at;
        if let Some(poly) = self.load_moment_poly.get(at.i) {
            self.load_moments = std::array::from_fn(|c| poly[c][0] + (poly[c][1] + poly[c][2] * at.w) * at.w);
        }
    }

    /// Outputs at a state (kinematics, loads; no dynamics).
    pub fn outputs(&mut self, t_s: f64, x: &[f64]) -> Result<FlightOutputs, SimError> {
        let (nq, nv) = (self.nq(), self.launcher.model.nv());
        forward_kinematics(&self.launcher.model, &mut self.ws, &x[..nq], &x[nq..nq + nv])?;
        self.loads(t_s, true, x)
    }

    /// The IMU at a state.
    pub fn imu(&mut self, t_s: f64, x: &[f64]) -> Result<ImuReading, SimError> {
        let (nq, nv) = (self.nq(), self.launcher.model.nv());
        forward_kinematics(&self.launcher.model, &mut self.ws, &x[..nq], &x[nq..nq + nv])?;
        let i = self.launcher.imu_segment;
        let (mut r, _) = self.ws.body_pose(i);
        let vel = self.ws.body_velocity(i);
        let mut w = Vector3::new(vel[0], vel[1], vel[2]);
        let mut u = Vector3::new(vel[3], vel[4], vel[5]) + w.cross(&self.launcher.imu_in_segment_m);
        if let Some(m) = &self.launcher.modal {
            // The IMU's section on the modal body: deflected and turned with the modes (the
            // turn composed as the modal joint's, about Y then Z).
            let model = &self.launcher.model;
            let (qr, vr) = (model.q_range(m.node), model.v_range(m.node));
            let (q, qd) = (&x[qr], &x[nq + vr.start..nq + vr.end]);
            let s = m.imu.section_motion(m.at, m.table.modes_per_plane, q, qd);
            let (turn, y_section) = crate::multibody::joint::turn_y_then_z(s.turn[1], s.turn[2]);
            let w_rel = y_section * s.turn_rate[1] + Vector3::z() * s.turn_rate[2];
            w = turn.transpose() * w + w_rel;
            u = turn.transpose() * (u + s.deflection_rate);
            r *= turn;
        }
        let [phi, theta, psi] = euler_from_rotation(&r);
        Ok(ImuReading {
            t_s,
            rate_rad_s: [w[0], w[1], w[2]],
            phi_rad: phi,
            theta_rad: theta,
            psi_rad: psi,
            velocity_b_m_s: [u[0], u[1], u[2]],
        })
    }

    /// Nozzle angles [δ, ε] (joint angles, rad) and actuator positions.
    pub fn nozzle_angles_rad(&self, x: &[f64]) -> [f64; 2] {
        let r = self.launcher.model.q_range(self.launcher.nozzle);
        if r.is_empty() {
            let a = self.actuator_offset();
            [x[a], x[a + 2]]
        } else {
            [x[r.start], x[r.start + 1]]
        }
    }

    fn actuator_offset(&self) -> usize {
        self.nq() + self.launcher.model.nv()
    }

    /// Actuator positions [δ_a, ε_a], rad.
    pub fn actuator_rad(&self, x: &[f64]) -> [f64; 2] {
        let a = self.actuator_offset();
        [x[a], x[a + 2]]
    }

    /// Advance `x` by `h` s from `t` in [`Self::substeps`] equal RK4 steps, then apply the
    /// actuator limits and renormalise the quaternion.
    ///
    /// The segment chain's stiffest local modes rise as the propellant burns (the segment
    /// masses fall, the joint stiffness and damping stay) and become overdamped, one real root
    /// beyond the undamped frequency: with 20 segments the linearised chain's spectral radius
    /// passes 2√2 / 0.5 ms ≈ 5660 rad/s, RK4's stability limit at the default step, at about
    /// 96.5 s, and a run then blew up within 0.2 s. The step is therefore cut so that h·ρ stays
    /// within [`RK4_STABLE_H_RHO`], ρ (`modes::chain_spectral_radius_rad_s`) recomputed every
    /// 0.5 s of flight (less often where h·ρ is far inside the limit: [`RHO_CHECK_INTERVAL_S`]).
    pub fn step(&mut self, rk: &mut Rk4, t: f64, x: &mut [f64], h: f64) -> Result<(), SimError> {
        let tm = self.frozen_time_s.unwrap_or(t).min(self.vehicle.time_range_s().1);
        if self.frozen_time_s.is_none() {
            self.launcher.update_mass(self.vehicle, tm)?;
            self.update_load_moments();
        }
        if t - self.last_calibration_s >= self.calibration_interval_s {
            let worst = self.launcher.calibrate(self.vehicle, tm)?;
            if worst > super::modes::CALIBRATION_LIMIT {
                return Err(SimError::Calibration {
                    segments: self.launcher.config.segments,
                    t_s: tm,
                    worst_percent: 100.0 * worst,
                    limit_percent: 100.0 * super::modes::CALIBRATION_LIMIT,
                });
            }
            self.last_calibration_s = t;
            self.spectral_radius = None;
        }
        let n = self.substeps(tm, h)?;
        let hs = h / n as f64;
        for i in 0..n {
            rk.step(self, t + i as f64 * hs, x, hs).map_err(|e| SimError::Config(format!("integration: {e}")))?;
        }
        Ok(())
    }

    /// RK4 steps that one step of `h` s is cut into at flight time `tm`: the smallest n with
    /// (h / n)·ρ ≤ [`RK4_STABLE_H_RHO`], ρ the linearised chain's spectral radius with its joint
    /// damping (recomputed when `tm` has moved 0.5 s, or after a stiffness recalibration; up to
    /// 5 s where `h`·ρ is a small fraction of the limit).
    pub fn substeps(&mut self, tm: f64, h: f64) -> Result<usize, SimError> {
        let rho = match self.spectral_radius {
            Some((t_at, rho, valid_s)) if (tm - t_at).abs() < valid_s => rho,
            _ => {
                let rho = super::modes::chain_spectral_radius_rad_s(&self.launcher)?;
                let margin = RK4_STABLE_H_RHO / (h * rho).max(f64::MIN_POSITIVE);
                let valid_s = (RHO_CHECK_INTERVAL_S * margin.max(1.0)).min(RHO_CHECK_MAX_S);
                self.spectral_radius = Some((tm, rho, valid_s));
                rho
            }
        };
        Ok(((h * rho / RK4_STABLE_H_RHO).ceil() as usize).max(1))
    }
}

impl OdeSystem for Flight<'_> {
    type Error = SimError;

    fn dim(&self) -> usize {
        self.nq() + self.launcher.model.nv() + 4
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        let (nq, nv) = (self.nq(), self.launcher.model.nv());
        let a = nq + nv;
        let act = [x[a], x[a + 2]];
        self.launcher.set_gimbal_command(act)?;
        let (q, v) = (&x[..nq], &x[nq..a]);
        forward_kinematics(&self.launcher.model, &mut self.ws, q, v)?;
        let g = if self.gravity { Self::gravity_at(&self.ws.body_pose(0).1) } else { Vector3::zeros() };
        self.launcher.model.set_gravity(g);
        self.loads(t, false, x)?;
        self.add_rotating_frame_forces(x);
        let (dq, rest) = dx.split_at_mut(nq);
        self.launcher.model.q_dot(q, v, dq)?;
        aba_after_kinematics(&self.launcher.model, &mut self.ws, q, v, &self.tau, Some(&self.f_ext), &mut self.qdd)?;
        rest[..nv].copy_from_slice(&self.qdd);
        let ac = self.vehicle.actuator;
        let (w, z) = (ac.natural_frequency_rad_s, ac.damping_ratio);
        for k in 0..2 {
            let (pos, rate) = (x[a + 2 * k], x[a + 2 * k + 1]);
            let cmd = self.command_rad[k].clamp(-ac.max_deflection_rad, ac.max_deflection_rad);
            rest[nv + 2 * k] = rate;
            rest[nv + 2 * k + 1] = w * w * (cmd - pos) - 2.0 * z * w * rate;
        }
        Ok(())
    }

    fn project(&mut self, x: &mut [f64]) -> bool {
        let (nq, nv) = (self.nq(), self.launcher.model.nv());
        self.launcher.model.normalize_q(&mut x[..nq]);
        let ac = self.vehicle.actuator;
        let a = nq + nv;
        for k in 0..2 {
            let r = &mut x[a + 2 * k + 1];
            *r = r.clamp(-ac.max_rate_rad_s, ac.max_rate_rad_s);
            let p = &mut x[a + 2 * k];
            if p.abs() > ac.max_deflection_rad {
                *p = p.clamp(-ac.max_deflection_rad, ac.max_deflection_rad);
                x[a + 2 * k + 1] = 0.0;
            }
        }
        true
    }
}

/// `Matrix3` re-export for callers building attitudes.
pub type Rotation = Matrix3<f64>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::testutil::nan_max;
    use crate::sim::launcher::{LauncherConfig, Structure};

    /// The modal launcher as flown (three modes per plane), built at `t_s`, in still air.
    fn modal_flight(v: &Vehicle, t_s: f64) -> Flight<'_> {
        let cfg =
            LauncherConfig { segments: 1, structure: Structure::Modal { modes_per_plane: 3 }, ..Default::default() };
        Flight::new(v, Launcher::build(v, t_s, cfg, Vector3::zeros()).unwrap(), Environment::default())
    }

    /// The modal body's load moments `∫ s_c(η) b_i(η) b_j(η) dη` (`modal_load_points`' four-point Gauss
    /// rule on the tables' breakpoints) against two independent integrals at two grid times:
    /// (1) the rows of 1 and x against the load shapes' exact moments (the data's unit integral
    /// and centroid, [`crate::vehicle::Shape`]), to 1e-12; (2) every entry against a 60,000-point
    /// midpoint sum that knows nothing of the breakpoints, to 1e-6 of `√(G_ii G_jj)`.
    /// Measured: 4.4e-16 and 2.8e-9. The ten equal intervals of three points each that the modal
    /// body had before 2026-12-25 miss them by 1.5e-2 and 5.5e-2 (the load shapes' kinks).
    #[test]
    fn sim_modal_load_quadrature_is_exact_on_the_tables() {
        let v = Vehicle::embedded().unwrap();
        let f = modal_flight(&v, 30.0);
        let m = f.launcher.modal.as_ref().unwrap();
        let s = f.launcher.chain.segments[0];
        let basis = |eta: f64, (phi, dphi): ModeValues| {
            let mut b = LoadBasis::zeros();
            b[0] = 1.0;
            b[1] = s.start_m - eta;
            for k in 0..MAX_MODES_PER_PLANE {
                b[2 + k] = phi[k];
                b[2 + MAX_MODES_PER_PLANE + k] = dphi[k];
            }
            b
        };
        let n = 60_000;
        let h = (s.end_m - s.start_m) / n as f64;
        let stations: Vec<(f64, [f64; 2], StationShapes)> = (0..n)
            .map(|k| {
                let eta = s.start_m + (k as f64 + 0.5) * h;
                (eta, v.normal_force_shapes_at(eta), m.table.station(eta))
            })
            .collect();
        let (mut exact_worst, mut midpoint_worst) = (0.0f64, 0.0f64);
        for i in [0, 12] {
            let mut midpoint = [LoadMoments::zeros(); 2];
            for (eta, shapes, st) in &stations {
                let b = basis(*eta, st.at(GridPoint { i, w: 0.0 }));
                for c in 0..2 {
                    midpoint[c] += b * b.transpose() * (shapes[c] * h);
                }
            }
            for (c, shape) in [&v.nose_shape, &v.body_shape].into_iter().enumerate() {
                let g = f.load_moment_poly[i][c][0];
                let (m0, m1) = (shape.moments[0], s.start_m * shape.moments[0] - shape.moments[1]);
                exact_worst = nan_max([exact_worst, (g[(0, 0)] - m0).abs(), (g[(0, 1)] - m1).abs() / s.end_m]);
                for a in 0..8 {
                    for b in 0..8 {
                        let scale = (g[(a, a)] * g[(b, b)]).sqrt();
                        midpoint_worst = nan_max([midpoint_worst, (g[(a, b)] - midpoint[c][(a, b)]).abs() / scale]);
                    }
                }
            }
        }
        println!(
            "modal load moments on {} intervals: against the exact shape moments {exact_worst:e}, against the midpoint sum {midpoint_worst:e}",
            modal_load_points(&v, &f.launcher).len() / GAUSS4.len()
        );
        assert!(exact_worst < 1e-12, "{exact_worst:e}");
        assert!(midpoint_worst < 1e-6, "{midpoint_worst:e}");
    }

    /// The chain's segment load moments summed over the segments are the load distribution's own
    /// moments `[∫ s_c, ∫ s_c η, ∫ s_c η²]` ([`crate::vehicle::Shape`], exact from its table), for
    /// the rigid launcher (one 30 m segment), 12 and 20 segments, to 1e-12. Measured: 3.1e-16.
    /// (The three Gauss points per whole segment of before 2026-12-25 miss by 0.70 on one segment,
    /// 4.2e-3 on 20.)
    #[test]
    fn sim_chain_load_moments_are_the_distribution_exactly() {
        let v = Vehicle::embedded().unwrap();
        let mut worst = 0.0f64;
        for segments in [1, 12, 20] {
            let cfg = LauncherConfig { segments, ..Default::default() };
            let f = Flight::new(&v, Launcher::build(&v, 40.0, cfg, Vector3::zeros()).unwrap(), Environment::default());
            assert_eq!(f.segment_moments.len(), segments);
            for (c, shape) in [&v.nose_shape, &v.body_shape].into_iter().enumerate() {
                let mut total = [0.0; 3];
                for sm in &f.segment_moments {
                    // back from x = a_i − η to η: η = a_i − x
                    let a_i = f.launcher.chain.segments[sm.body].start_m;
                    let [m0, m1, m2] = sm.shapes[c];
                    total[0] += m0;
                    total[1] += a_i * m0 - m1;
                    total[2] += a_i * a_i * m0 - 2.0 * a_i * m1 + m2;
                }
                for (got, want) in total.iter().zip(shape.moments) {
                    worst = nan_max([worst, (got - want).abs() / want.abs()]);
                }
            }
        }
        println!("chain load moments against the distribution's: {worst:e}");
        assert!(worst < 1e-12, "{worst:e}");
    }

    /// The chain's normal loads through the segment moments against the station sum written out
    /// here (a 40,000-point midpoint rule on each segment, `dF = −½ ρ |V| S dCN/dα(η) dη` times the
    /// section's lateral air velocity, its moment `r × dF`), at a moving, pitching, yawing state in
    /// a crosswind, on the rigid launcher and on 12 segments: every segment's lateral force and
    /// moment to 1e-6 of the largest. Measured: 5.6e-9 (the three Gauss points per whole segment
    /// of before 2026-12-25: 1.4).
    #[test]
    fn sim_chain_loads_equal_the_station_sum() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let t = 40.0;
        let mut worst = 0.0f64;
        for segments in [1, 12] {
            let cfg = LauncherConfig { segments, ..Default::default() };
            let env = Environment {
                wind_speed_m_s: vec![15.0],
                wind_direction: Vector3::new(0.0, 0.6, -0.8),
                ..Environment::default()
            };
            let mut f = Flight::new(&v, Launcher::build(&v, t, cfg, Vector3::zeros()).unwrap(), env);
            f.thrust_on = false;
            let mut x = f.initial_state(&tr, t);
            let nq = f.nq();
            x[nq] += 0.02; // roll rate
            x[nq + 1] -= 0.03; // pitch rate
            x[nq + 2] += 0.025; // yaw rate
            x[nq + 4] += 8.0; // sideslip
            x[nq + 5] -= 5.0;
            f.outputs(t, &x).unwrap();

            let (r0, p0) = f.ws.body_pose(0);
            let altitude = (p0 + Vector3::new(R_EARTH_M, 0.0, 0.0)).norm() - R_EARTH_M;
            let atm = us76(altitude).unwrap();
            let wind_i = f.env.wind_m_s(t, altitude);
            let v0 = f.ws.body_velocity(0);
            let speed = (Vector3::new(v0[3], v0[4], v0[5]) - r0.transpose() * wind_i).norm();
            let aero = v.aero(speed / atm.speed_of_sound_m_s);
            let k = -0.5 * atm.density_kg_m3 * speed * v.geometry.reference_area_m2;
            let mut sums = Vec::new();
            for (i, seg) in f.launcher.chain.segments.iter().enumerate() {
                let (w, vo, wind_b) = f.body_motion(i, &wind_i);
                let (mut force, mut moment) = (Vector3::zeros(), Vector3::zeros());
                let n = 40_000;
                let h = (seg.end_m - seg.start_m) / n as f64;
                for j in 0..n {
                    let eta = seg.start_m + (j as f64 + 0.5) * h;
                    let r = Vector3::new(seg.start_m - eta, 0.0, 0.0);
                    let air = vo + w.cross(&r) - wind_b;
                    let df = k * v.normal_force_slope_per_m(&aero, eta) * h;
                    let fp = Vector3::new(0.0, df * air[1], df * air[2]);
                    force += fp;
                    moment += r.cross(&fp);
                }
                sums.push((force, moment));
            }
            let scale = nan_max(sums.iter().map(|(fo, m)| fo.norm().max(m.norm() / 10.0)));
            assert!(scale > 100.0, "the state must load: {scale}");
            for (i, (force, moment)) in sums.iter().enumerate() {
                let got = f.f_ext[i];
                // the nose segment also carries the axial force, along x only
                for (g, want) in [(got[1], moment[1]), (got[2], moment[2]), (got[4], force[1]), (got[5], force[2])] {
                    worst = nan_max([worst, (g - want).abs() / scale]);
                }
            }
        }
        println!("chain loads against the station sum: {worst:e}");
        assert!(worst < 1e-6, "{worst:e}");
    }

    /// The modal body's aerodynamic loads through the load moments (two 8 × 8 products) against
    /// the sum over the quadrature's stations written out here, at a deformed, moving, yawed
    /// state, at a flight time between two of the modal table's analyses (the moments' quadratic
    /// in the interpolation weight): the force, the moment and the modes' generalised forces
    /// agree to 1e-10 of their size.
    #[test]
    fn sim_modal_load_moments_equal_the_station_sum() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let t = 52.3;
        let mut f = modal_flight(&v, t);
        let mut x = f.initial_state(&tr, t);
        let (nq, node) = (f.nq(), f.launcher.modal.as_ref().unwrap().node);
        let (qr, vr) = (f.launcher.model.q_range(node), f.launcher.model.v_range(node));
        let (q_m, v_m) = ([0.02, -0.01, 0.005, -0.015, 0.01, 0.003], [0.3, -0.2, 0.1, 0.25, -0.15, 0.05]);
        x[qr.clone()].copy_from_slice(&q_m);
        x[nq + vr.start..nq + vr.end].copy_from_slice(&v_m);
        x[nq] += 0.02; // roll rate
        x[nq + 1] -= 0.01; // pitch rate
        x[nq + 2] += 0.015; // yaw rate
        x[nq + 4] += 8.0; // sideslip
        f.outputs(t, &x).unwrap();
        let (f_got, tau_got) = (f.f_ext[0], f.tau[vr.clone()].to_vec());

        // the station sum, first order in the deformation
        let m = f.launcher.modal.as_ref().unwrap();
        assert!(m.at.w > 0.1 && m.at.w < 0.9, "between two analyses: {:?}", m.at);
        let (r0, p0) = f.ws.body_pose(0);
        let altitude = (p0 + Vector3::new(R_EARTH_M, 0.0, 0.0)).norm() - R_EARTH_M;
        let atm = us76(altitude).unwrap();
        let v0 = f.ws.body_velocity(0);
        let (w, vo) = (Vector3::new(v0[0], v0[1], v0[2]), Vector3::new(v0[3], v0[4], v0[5]));
        let air0 = vo - r0.transpose() * f.env.wind_m_s(t, altitude);
        let speed = air0.norm();
        let aero = v.aero(speed / atm.speed_of_sound_m_s);
        let (mut force, mut moment, mut tau) = (Vector3::zeros(), Vector3::zeros(), [0.0; 6]);
        for p in &modal_load_points(&v, &f.launcher) {
            let station = m.table.station(p.eta_m);
            let (phi, _) = station.at(m.at);
            let s = station.section_motion(m.at, 3, &q_m, &v_m);
            let (rate, turn) = (s.deflection_rate, s.turn);
            let r = Vector3::new(p.x_m, 0.0, 0.0);
            // the section displaced by d = (0, Σ φ q_yaw, Σ φ q_pitch): the roll rate's ω × d
            let d: [f64; 2] = std::array::from_fn(|c| (0..3).map(|k| phi[k] * q_m[3 * (1 - c) + k]).sum());
            let air = air0 + w.cross(&r) + rate + Vector3::new(0.0, -w[0] * d[1], w[0] * d[0]);
            let across = air - turn.cross(&air);
            let slope = Vehicle::normal_force_slope_from_shapes(&aero, p.shapes);
            let df = -0.5 * atm.density_kg_m3 * speed * v.geometry.reference_area_m2 * slope * p.weight_m;
            let f_section = Vector3::new(0.0, df * across[1], df * across[2]);
            let fp = f_section + turn.cross(&f_section);
            force += fp;
            moment += r.cross(&fp);
            for k in 0..3 {
                tau[k] += phi[k] * fp[2];
                tau[3 + k] += phi[k] * fp[1];
            }
        }
        force[0] -= 0.5 * atm.density_kg_m3 * speed * speed * v.geometry.reference_area_m2 * aero.ca0;
        moment[0] += f.env.roll_torque_n_m(t);
        let scale = force.norm().max(moment.norm() / 10.0);
        for k in 0..3 {
            assert!((f_got[3 + k] - force[k]).abs() < 1e-10 * scale, "force {k}: {} vs {}", f_got[3 + k], force[k]);
            assert!((f_got[k] - moment[k]).abs() < 1e-10 * moment.norm(), "moment {k}: {} vs {}", f_got[k], moment[k]);
        }
        let tau_scale = tau.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(
            tau_scale > 1.0 && force[1].abs() > 1.0 && force[0].abs() > 1.0,
            "the state must load: {tau:?} {force:?}"
        );
        for k in 0..6 {
            assert!((tau_got[k] - tau[k]).abs() < 1e-10 * tau_scale, "mode dof {k}: {} vs {}", tau_got[k], tau[k]);
        }
    }

    /// The simulator's modal loads against NOLILA3D's with the aeroelastic coupling
    /// (`Nolila3d::loads`): two formulations written apart (load moments of the reference body,
    /// about the nose, in the modal table's coordinates; Gauss points along the body, about the
    /// CG, in the paper's −Y/−Z coordinates) on the same modes, those of the modal table at a
    /// grid time, at a deformed, rolling, pitching and yawing state with sideslip. The lateral
    /// force, its moment about the nose and the six generalised forces agree to 1e-5 of their
    /// size, and so does the roll rate's share of the generalised forces (the difference between
    /// P and −P), which no other test compares across the two models. The models differ in the
    /// second order only (the nose's speed for the CG's, |V| for V²/U): measured 4.2e-7 and
    /// 4.1e-7. With the sign of the simulator's roll term flipped, the roll share is off by 2.0.
    #[test]
    fn sim_modal_loads_match_the_aeroelastic_nolila3d() {
        use crate::flex::modal_data_of;
        use crate::nolila3d::{iu, ix, Nolila3d, RollMode};
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let t = 50.0;
        let mut f = modal_flight(&v, t);
        f.thrust_on = false;
        let (at, table) = {
            let m = f.launcher.modal.as_ref().unwrap();
            (m.at, m.table.clone())
        };
        assert_eq!(at.w, 0.0, "a grid time of the modal table: {at:?}");
        let (shapes, signs) = table.modes_at(at.i).unwrap();
        let model = Nolila3d::frozen(&v, t, modal_data_of(&v, shapes), RollMode::Fixed)
            .unwrap()
            .with_mode_shapes(shapes)
            .unwrap();
        let x_start = f.initial_state(&tr, t);
        let (nq, node) = (f.nq(), f.launcher.modal.as_ref().unwrap().node);
        let (qr, vr) = (f.launcher.model.q_range(node), f.launcher.model.v_range(node));
        let (q_m, v_m) = ([0.02, -0.01, 0.005, -0.015, 0.01, 0.003], [0.03, -0.02, 0.01, 0.025, -0.015, 0.005]);
        // the CG's x in the reference body's axes (origin at the nose, x forward)
        let x_cg = f.launcher.chain.segments[0].start_m - model.mass.cg_station_m;
        // [lateral force y, z; moment about the nose y, z; generalised forces pitch 1-3, yaw 1-3]
        let mut both = |roll: f64| -> ([f64; 10], [f64; 10]) {
            let mut x = x_start.clone();
            x[qr.clone()].copy_from_slice(&q_m);
            x[nq + vr.start..nq + vr.end].copy_from_slice(&v_m);
            x[nq] = roll;
            x[nq + 1] -= 0.004;
            x[nq + 2] += 0.003;
            x[nq + 4] += 0.6;
            x[nq + 5] -= 0.4;
            f.outputs(t, &x).unwrap();
            let (fe, tau) = (f.f_ext[0], &f.tau[vr.clone()]);
            let sim = [fe[4], fe[5], fe[1], fe[2], tau[0], tau[1], tau[2], tau[3], tau[4], tau[5]];
            // the same state in NOLILA3D's variables: the CG's velocity, the Earth-centred
            // altitude, ξ = −q_pitch and κ = −q_yaw on the same shapes (up to the table's signs)
            let (_, p0) = f.ws.body_pose(0);
            let vel = f.ws.body_velocity(0);
            let w = Vector3::new(vel[0], vel[1], vel[2]);
            let v_cg = Vector3::new(vel[3], vel[4], vel[5]) + w.cross(&Vector3::new(x_cg, 0.0, 0.0));
            let mut xn = vec![0.0; model.n_states()];
            for k in 0..3 {
                xn[ix::U + k] = v_cg[k];
                xn[ix::P + k] = w[k];
                xn[ix::xi(3, k)] = -signs[k] * q_m[k];
                xn[ix::xi(3, k) + 1] = -signs[k] * v_m[k];
                xn[ix::kappa(k)] = -signs[k] * q_m[3 + k];
                xn[ix::kappa(k) + 1] = -signs[k] * v_m[3 + k];
            }
            xn[ix::X] = (p0 + Vector3::new(R_EARTH_M, 0.0, 0.0)).norm();
            let l = model.loads(&xn, &[0.0; iu::COUNT]).unwrap();
            let force = l.force_b_n - l.thrust_b_n;
            // the thrust's moment about the CG (NOLILA3D's r_t × T), then the aerodynamic moment
            // carried from the CG to the nose
            let modal = |first: usize| -> f64 { (0..3).map(|k| model.modes[k].phi_pivot * xn[first + 2 * k]).sum() };
            let r_t = Vector3::new(
                model.mass.cg_station_m - v.geometry.pivot_station_m,
                -modal(ix::kappa(0)),
                -modal(ix::xi(3, 0)),
            );
            let moment_cg = l.moment_b_n_m - r_t.cross(&l.thrust_b_n);
            let moment = moment_cg + Vector3::new(x_cg, 0.0, 0.0).cross(&force);
            let q = |k: usize, c: usize| -signs[k] * l.modal_aero_n[k][c];
            let nolila = [force.y, force.z, moment.y, moment.z, q(0, 1), q(1, 1), q(2, 1), q(0, 0), q(1, 0), q(2, 0)];
            (sim, nolila)
        };
        let rel =
            |a: &[f64], b: &[f64], scale: f64| a.iter().zip(b).map(|(x, y)| (x - y).abs() / scale).fold(0.0, f64::max);
        let ((sim_p, nol_p), (sim_m, nol_m)) = (both(0.3), both(-0.3));
        let scale_of = |x: &[f64]| x.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let (f_scale, tau_scale) = (scale_of(&nol_p[..4]), scale_of(&nol_p[4..]));
        let full = rel(&sim_p[..4], &nol_p[..4], f_scale).max(rel(&sim_p[4..], &nol_p[4..], tau_scale));
        let roll_sim: Vec<f64> = (4..10).map(|k| sim_p[k] - sim_m[k]).collect();
        let roll_nol: Vec<f64> = (4..10).map(|k| nol_p[k] - nol_m[k]).collect();
        let roll_scale = scale_of(&roll_nol);
        let roll = rel(&roll_sim, &roll_nol, roll_scale);
        println!("sim against NOLILA3D (aeroelastic): loads {full:e}, the roll rate's share {roll:e} (of {roll_scale:e} N, the generalised forces {tau_scale:e} N)");
        println!("  sim     {sim_p:?}\n  nolila3d {nol_p:?}");
        assert!(f_scale > 1e3 && tau_scale > 10.0 && roll_scale > 1e-3 * tau_scale, "the state must load");
        assert!(full < 1e-5, "{full:e}");
        assert!(roll < 1e-5, "{roll:e}");
    }
}
