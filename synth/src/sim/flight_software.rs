//! Flight software in the loop (paper Sec. 3.2 and 4.2): the discrete modal
//! autopilot of a gain table, `u = K(δP0, δt) y` with the measurement vector
//! of the design model, `y = [v, r, ψ, ∫ψ, w, q, θ, ∫θ]` as deviations from
//! the nominal (ψ₀ = 0, θ₀ and Q₀ of the nominal trajectory, W₀ = V₀ sin α₀),
//! the integrals of the tracking errors (d/dt ∫θ = θ − θ_ref, forward Euler at
//! the sample rate), the roll-off filter per command (Tustin biquad of
//! `export::rolloff::discretise`), and the optional drift-reduction loop of
//! `autopilot::drift_corrected` (the attitude reference turned by the lateral
//! velocity, off by default), the NFLC's.

use models::Trajectory;

use crate::autopilot::{drift_corrected, Autopilot, AutopilotError, Measurements, PlantSnapshot, Reference};
use crate::export::rolloff::{discretise, Biquad, RollOffError};
use crate::gains::GainSchedule;

/// The modal autopilot of a gain table.
#[derive(Debug, Clone)]
pub struct ModalAutopilot {
    gains: GainSchedule,
    nominal: Trajectory,
    rate_hz: f64,
    /// Index of each design measurement in `gains.measurements`.
    order: Vec<usize>,
    filters: Option<[Biquad; 2]>,
    fresh: Option<[Biquad; 2]>,
    int_theta_rad_s: f64,
    int_psi_rad_s: f64,
    /// Gain of the drift-reduction loop, rad of attitude reference per m/s of lateral velocity
    /// (`autopilot::drift_corrected`; 0 is off).
    pub drift_gain_rad_per_m_s: f64,
    /// Resolve the attitude errors into the rolled body axes (on by default).
    pub resolve_roll: bool,
}

/// Why a gain table cannot be flown.
#[derive(Debug, thiserror::Error)]
pub enum FlightSoftwareError {
    #[error("gain table: measurement `{0}` is not one the flight software provides (v, r, psi, int_psi, w, q, theta, int_theta)")]
    UnknownMeasurement(String),
    #[error("gain table: {0} inputs, the flight software drives 2 (delta, eps)")]
    Inputs(usize),
    #[error("gain table: inputs {0:?}, the flight software drives [\"delta\", \"eps\"] in that order (the rows of K)")]
    InputOrder(Vec<String>),
    #[error("roll-off filter at {rate_hz} Hz: {source}")]
    RollOff {
        rate_hz: f64,
        #[source]
        source: RollOffError,
    },
}

const NAMES: [&str; 8] = ["v", "r", "psi", "int_psi", "w", "q", "theta", "int_theta"];

/// The commands the flight software drives, in this order (the rows of K).
const INPUTS: [&str; 2] = ["delta", "eps"];

/// The yaw error Δψ = ε_z / cos θ is refused where |cos θ| is below this (θ within 2.9 deg of
/// 90 deg, where ψ is undefined: the design model's Δψ̇ = r / cos θ0 has the same singularity).
const MIN_COS_THETA: f64 = 0.05;

impl ModalAutopilot {
    pub fn new(gains: GainSchedule, nominal: Trajectory, rate_hz: f64) -> Result<Self, FlightSoftwareError> {
        if gains.inputs.len() != 2 {
            return Err(FlightSoftwareError::Inputs(gains.inputs.len()));
        }
        if gains.inputs.iter().zip(INPUTS).any(|(a, b)| a != b) {
            return Err(FlightSoftwareError::InputOrder(gains.inputs.clone()));
        }
        let order = gains
            .measurements
            .iter()
            .map(|m| {
                NAMES.iter().position(|n| n == m).ok_or_else(|| FlightSoftwareError::UnknownMeasurement(m.clone()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let filters = match &gains.rolloff {
            Some(r) => {
                let d = discretise(r, rate_hz).map_err(|source| FlightSoftwareError::RollOff { rate_hz, source })?;
                Some([Biquad::new(d), Biquad::new(d)])
            }
            None => None,
        };
        Ok(Self {
            gains,
            nominal,
            rate_hz,
            order,
            fresh: filters,
            filters,
            int_theta_rad_s: 0.0,
            int_psi_rad_s: 0.0,
            drift_gain_rad_per_m_s: 0.0,
            resolve_roll: true,
        })
    }
}

impl Autopilot for ModalAutopilot {
    fn name(&self) -> &str {
        "rmc"
    }

    fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    fn reset(&mut self) {
        self.filters = self.fresh;
        self.int_theta_rad_s = 0.0;
        self.int_psi_rad_s = 0.0;
    }

    fn step(&mut self, m: &Measurements, r: &Reference, _plant: &PlantSnapshot) -> Result<[f64; 2], AutopilotError> {
        m.check()?;
        let r = &drift_corrected(self.drift_gain_rad_per_m_s, m, r);
        let s = self.nominal.at(m.t_s);
        let w0 = s.velocity_m_s * s.alpha_rad.sin();
        // The attitude error as a small rotation in the rolled body axes: Δθ turns about
        // (0, cos φ, −sin φ) and Δψ about (−sin θ, sin φ cos θ, cos φ cos θ) (T_BI = R1 R2 R3), so
        // [ε_y; ε_z] = R1(φ) [Δθ; Δψ cos θ]. The design model, linearised at φ = 0, has
        // Δθ = ε_y and Δψ = ε_z / cos θ (its Δψ̇ = r / cos θ0): the ψ column and its integral
        // get ε_z / cos θ. (Until 2026-12-25 they got ε_z, every ψ gain cut by cos θ: 0.74 at
        // 55 s, 0.59 at 85 s.) The reference's rates go through the same axes.
        let cos_theta = m.theta_rad.cos();
        if cos_theta.abs() < MIN_COS_THETA {
            return Err(AutopilotError::EulerSingular { theta_deg: m.theta_rad.to_degrees(), cos_theta });
        }
        let (e_th, e_ps) = (m.theta_rad - r.theta_rad, (m.psi_rad - r.psi_rad) * cos_theta);
        let (sf, cf) = if self.resolve_roll { m.phi_rad.sin_cos() } else { (0.0, 1.0) };
        let (e_theta, e_psi) = (cf * e_th + sf * e_ps, (-sf * e_th + cf * e_ps) / cos_theta);
        let (th_rate, ps_rate) = (r.theta_rate_rad_s, r.psi_rate_rad_s * cos_theta);
        let (q_ref, r_ref) = (cf * th_rate + sf * ps_rate, -sf * th_rate + cf * ps_rate);
        // nominal body velocity in the rolled axes: R1(φ) [U₀, 0, W₀]
        let (v_dev, w_dev) = (m.v_m_s - sf * w0, m.w_m_s - cf * w0);
        let all = [
            v_dev,
            m.r_rad_s - r_ref,
            e_psi,
            self.int_psi_rad_s,
            w_dev,
            m.q_rad_s - q_ref,
            e_theta,
            self.int_theta_rad_s,
        ];
        let k = self.gains.eval(m.p_rad_s.to_degrees(), m.t_s);
        let mut u = [0.0; 2];
        for (row, out) in k.iter().zip(u.iter_mut()) {
            *out = row.iter().zip(&self.order).map(|(g, &i)| g * all[i]).sum();
        }
        if let Some(f) = self.filters.as_mut() {
            u = [f[0].step(u[0]), f[1].step(u[1])];
        }
        // integrate the tracking errors for the next sample
        let dt = 1.0 / self.rate_hz;
        self.int_theta_rad_s += dt * e_theta;
        self.int_psi_rad_s += dt * e_psi;
        if u.iter().any(|x| !x.is_finite()) {
            return Err(AutopilotError::NonFinite { what: "nozzle command".into() });
        }
        Ok(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gains::{Provenance, SCHEMA_VERSION};
    use models::nolila3d::t_bi;
    use models::sim::flight::euler_from_rotation;
    use models::Vehicle;
    use nalgebra::{Matrix3, Rotation3, Vector3};

    /// A table without schedule whose two rows pick two measurements: `u = [y_a, y_b]`.
    fn picking(a: &str, b: &str) -> GainSchedule {
        let row = |name: &str| NAMES.iter().map(|n| if *n == name { 1.0 } else { 0.0 }).collect();
        GainSchedule {
            schema_version: SCHEMA_VERSION,
            name: "pick".into(),
            convention: "u = K y".into(),
            inputs: INPUTS.iter().map(|s| s.to_string()).collect(),
            measurements: NAMES.iter().map(|s| s.to_string()).collect(),
            schedule: vec![],
            k0: vec![row(a), row(b)],
            k1: None,
            k2: None,
            rolloff: None,
            mirror: None,
            treated: vec![],
            provenance: Provenance {
                tool: "test".into(),
                tool_version: "0".into(),
                created_utc: String::new(),
                vehicle: "embedded".into(),
                vehicle_hash: "0".into(),
                design_file: "none".into(),
                design_hash: "0".into(),
            },
        }
    }

    /// The body→inertial rotation of Euler angles (φ, θ, ψ) of T_BI = R1(φ) R2(θ) R3(ψ).
    fn attitude(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
        t_bi(phi, theta, psi).transpose()
    }

    fn measured(r_bi: &Matrix3<f64>, rates: Vector3<f64>) -> Measurements {
        let [phi, theta, psi] = euler_from_rotation(r_bi);
        Measurements {
            t_s: 55.0,
            p_rad_s: rates[0],
            q_rad_s: rates[1],
            r_rad_s: rates[2],
            phi_rad: phi,
            theta_rad: theta,
            psi_rad: psi,
            v_m_s: 0.0,
            w_m_s: 0.0,
        }
    }

    /// The measurements the flight software gives the table are the design model's: an attitude
    /// error ε, a small rotation in the rolled body axes, made from rotation matrices (the
    /// reference's attitude turned by ε in body axes, its Euler angles read back), reaches the θ
    /// column as ε_y and the ψ column as ε_z / cos θ (LILA3D's Δθ̇ = q, Δψ̇ = r / cos θ0, at
    /// φ = 0), at roll angles 0, 30, 90 and −120 deg and θ of 10 and 60 deg, to 1e-3 of |ε|
    /// (ε of 1e-4 rad: the second order); and the ψ integral grows by ε_z / cos θ per second.
    /// Body rates equal to the reference's (by finite differences of its rotation matrices)
    /// leave q and r columns at zero, to 1e-9 rad/s. Until 2026-12-25 the ψ column got ε_z: at
    /// θ = 60 deg, half the design's value.
    #[test]
    fn flight_software_feeds_the_design_model_measurements() {
        let v = Vehicle::embedded().unwrap();
        let nominal = models::Trajectory::integrate(&v).unwrap();
        let mut worst = 0.0f64;
        for &theta_deg in &[10.0, 60.0_f64] {
            for &phi_deg in &[0.0, 30.0, 90.0, -120.0_f64] {
                let (phi, theta, psi) = (phi_deg.to_radians(), theta_deg.to_radians(), 0.02);
                let reference = Reference {
                    theta_rad: theta,
                    psi_rad: psi,
                    theta_rate_rad_s: 0.03,
                    psi_rate_rad_s: -0.02,
                    ..Reference::default()
                };
                // attitude errors: the θ and ψ columns, then the ψ integral after one sample
                for eps in [Vector3::new(0.0, 1e-4, 0.0), Vector3::new(0.0, 0.0, 1e-4), Vector3::new(0.0, -6e-5, 8e-5)]
                {
                    let r_bi = attitude(phi, theta, psi) * Rotation3::new(eps).into_inner();
                    let m = measured(&r_bi, Vector3::zeros());
                    let still = Reference { theta_rate_rad_s: 0.0, psi_rate_rad_s: 0.0, ..reference };
                    let mut ap = ModalAutopilot::new(picking("theta", "psi"), nominal.clone(), 50.0).unwrap();
                    let u = ap.step(&m, &still, &dummy_plant()).unwrap();
                    let want = [eps[1], eps[2] / theta.cos()];
                    for k in 0..2 {
                        worst = worst.max((u[k] - want[k]).abs() / eps.norm());
                    }
                    let mut ap = ModalAutopilot::new(picking("int_theta", "int_psi"), nominal.clone(), 50.0).unwrap();
                    ap.step(&m, &still, &dummy_plant()).unwrap();
                    let u = ap.step(&m, &still, &dummy_plant()).unwrap();
                    for k in 0..2 {
                        worst = worst.max((u[k] * 50.0 - want[k]).abs() / eps.norm());
                    }
                }
                // rates: the reference's body rates, ω× = Rᵀ Ṙ by central differences
                let h = 1e-5;
                let at = |dt: f64| {
                    attitude(phi, theta + reference.theta_rate_rad_s * dt, psi + reference.psi_rate_rad_s * dt)
                };
                let (r0, rd) = (at(0.0), (at(h) - at(-h)) / (2.0 * h));
                let w = r0.transpose() * rd;
                let rates = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                let mut ap = ModalAutopilot::new(picking("q", "r"), nominal.clone(), 50.0).unwrap();
                let u = ap.step(&measured(&r0, rates), &reference, &dummy_plant()).unwrap();
                assert!(u[0].abs() < 1e-9 && u[1].abs() < 1e-9, "φ {phi_deg}, θ {theta_deg}: q, r errors {u:?}");
            }
        }
        println!("attitude errors against the design model's: {worst:e} of |ε|");
        assert!(worst < 1e-3, "{worst:e}");
    }

    fn dummy_plant() -> PlantSnapshot {
        PlantSnapshot { ixx_kg_m2: 1.0, iyy_kg_m2: 1.0, izz_kg_m2: 1.0, tc_n: 1.0, lever_arm_m: 1.0 }
    }

    /// A table whose rows are not [delta, eps] is refused, naming them; so is θ at the Euler
    /// singularity, where the yaw error is undefined.
    #[test]
    fn flight_software_refuses_swapped_inputs_and_the_euler_singularity() {
        let v = Vehicle::embedded().unwrap();
        let nominal = models::Trajectory::integrate(&v).unwrap();
        let mut swapped = picking("theta", "psi");
        swapped.inputs.reverse();
        let e = ModalAutopilot::new(swapped, nominal.clone(), 50.0).unwrap_err().to_string();
        assert!(e.contains("\"eps\", \"delta\"") && e.contains("in that order"), "{e}");
        let mut ap = ModalAutopilot::new(picking("theta", "psi"), nominal, 50.0).unwrap();
        let m = measured(&attitude(0.0, 89.0_f64.to_radians(), 0.0), Vector3::zeros());
        let e = ap.step(&m, &Reference::default(), &dummy_plant()).unwrap_err();
        assert!(matches!(e, AutopilotError::EulerSingular { .. }), "{e}");
        assert!(e.to_string().contains("θ = 89.000 deg"), "{e}");
    }
}
