//! The controller interface every attitude autopilot of the toolchain plugs
//! into (the feedback-linearising law of section 4.1, the modal controller of
//! section 4.2). A simulator samples the vehicle at `rate_hz`, hands over
//! what the inertial unit measures, the attitude reference and a snapshot of
//! the plant parameters of that instant, and holds the commanded nozzle
//! deflections until the next sample (zero-order hold).

/// What the inertial measurement unit and the navigation give at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurements {
    pub t_s: f64,
    /// Body rates about X_B, Y_B, Z_B, rad/s.
    pub p_rad_s: f64,
    pub q_rad_s: f64,
    pub r_rad_s: f64,
    /// Euler angles of T_BI = R1(φ) R2(θ) R3(ψ), θ from the pad vertical, rad.
    pub phi_rad: f64,
    pub theta_rad: f64,
    pub psi_rad: f64,
    /// Lateral body velocities along Y_B and Z_B, m/s (the drift loop's input).
    pub v_m_s: f64,
    pub w_m_s: f64,
}

/// Attitude reference and its first two derivatives (the tracking law of
/// Eq. 4-34 needs y_R, ẏ_R and ÿ_R for a relative degree of 2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    pub theta_rad: f64,
    pub psi_rad: f64,
    pub theta_rate_rad_s: f64,
    pub psi_rate_rad_s: f64,
    pub theta_acc_rad_s2: f64,
    pub psi_acc_rad_s2: f64,
}

/// The drift-reduction loop of both autopilots (paper section 4.1.2.4: "proportional to the
/// lateral drift velocity along the transversal axes"; its structure and gain are ours): the
/// attitude reference turned by `k` rad per m/s of the measured lateral velocity. The body lateral
/// velocities are de-rolled into the non-rolling pitch and yaw planes (v', w'); w' > 0 is θ above
/// the flight path and v' > 0 is ψ short of it (v ≈ −ψ V cos γ), hence the signs. With k > 0 the
/// reference turns towards the velocity (less incidence: load relief); with k < 0 away from it,
/// against the drift (docs/validation.md measures both). `k = 0` returns `r` unchanged.
pub fn drift_corrected(k: f64, m: &Measurements, r: &Reference) -> Reference {
    if k == 0.0 {
        return *r;
    }
    let (sf, cf) = m.phi_rad.sin_cos();
    let v_pl = cf * m.v_m_s - sf * m.w_m_s;
    let w_pl = sf * m.v_m_s + cf * m.w_m_s;
    Reference { theta_rad: r.theta_rad - k * w_pl, psi_rad: r.psi_rad + k * v_pl / m.theta_rad.cos(), ..*r }
}

/// The plant parameters of the instant that a model-based law needs: the
/// inertias, the swivelled thrust and its lever arm (Eq. 4-12).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantSnapshot {
    pub ixx_kg_m2: f64,
    pub iyy_kg_m2: f64,
    pub izz_kg_m2: f64,
    /// Delivered thrust of the swivelled nozzle Tc, N.
    pub tc_n: f64,
    /// Distance lC from the centre of mass back to the nozzle pivot, m.
    pub lever_arm_m: f64,
}

impl PlantSnapshot {
    /// The first offending parameter, if one is not finite and positive.
    pub fn check(&self) -> Result<(), AutopilotError> {
        for (name, value) in [
            ("Ixx (kg m^2)", self.ixx_kg_m2),
            ("Iyy (kg m^2)", self.iyy_kg_m2),
            ("Izz (kg m^2)", self.izz_kg_m2),
            ("thrust Tc (N)", self.tc_n),
            ("lever arm lC (m)", self.lever_arm_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(AutopilotError::BadPlant { name: name.into(), value });
            }
        }
        Ok(())
    }
}

/// Why an autopilot produced no command.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AutopilotError {
    #[error(
        "decoupling matrix A(x) singular: |cos θ| = {cos_theta:.3e} at θ = {theta_deg:.3} deg is below the guard \
         {min_cos_theta:.3e} (Eq. 4-30: det A ∝ 1/cos θ, ψ undefined at θ = 90 deg + k·180 deg)"
    )]
    Singular { theta_deg: f64, cos_theta: f64, min_cos_theta: f64 },
    #[error(
        "yaw error undefined: |cos θ| = {cos_theta:.3e} at θ = {theta_deg:.3} deg (Δψ = ε_z / cos θ; ψ is \
         undefined at θ = 90 deg + k·180 deg)"
    )]
    EulerSingular { theta_deg: f64, cos_theta: f64 },
    #[error("measurement `{name}` = {value} is not a finite number")]
    BadMeasurement { name: String, value: f64 },
    #[error("plant parameter {name} = {value} must be finite and positive")]
    BadPlant { name: String, value: f64 },
    #[error("the control law gave a non-finite {what}; no command sent")]
    NonFinite { what: String },
}

/// An attitude autopilot: measurements and reference in, commanded nozzle
/// deflections [δ_c, ε_c] (rad, about Y_B and Z_B) out.
pub trait Autopilot {
    fn name(&self) -> &str;
    /// Sampling rate, Hz; the simulator holds each command for 1/rate_hz.
    fn rate_hz(&self) -> f64;
    /// Back to the initial state (filters emptied, held commands dropped).
    fn reset(&mut self);
    /// One sample. An error means no command: never a NaN to an actuator.
    fn step(&mut self, m: &Measurements, r: &Reference, plant: &PlantSnapshot) -> Result<[f64; 2], AutopilotError>;
}

impl Measurements {
    /// The first non-finite field, as an error.
    pub fn check(&self) -> Result<(), AutopilotError> {
        for (name, value) in [
            ("t_s", self.t_s),
            ("p_rad_s", self.p_rad_s),
            ("q_rad_s", self.q_rad_s),
            ("r_rad_s", self.r_rad_s),
            ("phi_rad", self.phi_rad),
            ("theta_rad", self.theta_rad),
            ("psi_rad", self.psi_rad),
            ("v_m_s", self.v_m_s),
            ("w_m_s", self.w_m_s),
        ] {
            if !value.is_finite() {
                return Err(AutopilotError::BadMeasurement { name: name.into(), value });
            }
        }
        Ok(())
    }
}
