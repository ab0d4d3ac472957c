//! One simulated flight with the flight software in the loop: the IMU
//! sampled at the autopilot's rate, the command held between samples
//! (zero-order hold), the multibody launcher integrated by RK4 at 1 kHz by
//! default (each step cut where the segment chain needs it: `Flight::step`).
//! A run stops as failed (time and cause) when the attitude error exceeds
//! the bound, a state is not finite, or the autopilot refuses a command.
//! With `measurement_noise` set, the autopilot reads noisy measurements
//! (`imu_noise`); the history records the true state.

use std::sync::Arc;

use models::multibody::Rk4;
use models::sim::modal::ModalTable;
use models::sim::{Environment, Flight, Launcher, LauncherConfig};
use models::{Trajectory, Vehicle};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::imu_noise::{MeasurementNoise, NoiseSource};
use crate::autopilot::{Autopilot, Measurements, PlantSnapshot, Reference};

/// The default integration step, s (RK4 at 1 kHz).
pub const DEFAULT_STEP_S: f64 = 1e-3;

/// Settings of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    pub t_start_s: f64,
    pub t_end_s: f64,
    /// Integration step, s: the largest RK4 step; `Flight::step` cuts it into equal steps where
    /// the segment chain's spectral radius needs it (h·ρ ≤ 2). The flight-software period must be
    /// a whole number of steps.
    pub step_s: f64,
    /// Attitude error beyond which the run is declared diverged, rad.
    pub max_error_rad: f64,
    pub launcher: LauncherConfig,
    /// History sample interval, s.
    pub record_every_s: f64,
    /// Noise on what the flight software reads (none: the true state).
    pub measurement_noise: Option<MeasurementNoise>,
}

impl Default for RunSettings {
    fn default() -> Self {
        Self {
            t_start_s: 1.0,
            t_end_s: 100.0,
            step_s: DEFAULT_STEP_S,
            max_error_rad: 20f64.to_radians(),
            launcher: LauncherConfig::default(),
            record_every_s: 0.02,
            measurement_noise: None,
        }
    }
}

/// One row of the time history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Sample {
    pub t_s: f64,
    pub theta_err_deg: f64,
    pub psi_err_deg: f64,
    pub phi_deg: f64,
    pub p_deg_s: f64,
    /// Deviation of the position from the nominal trajectory: in the pitch
    /// plane normal to the nominal velocity, and out of plane (Y_I), m.
    pub traj_err_pitch_m: f64,
    pub traj_err_yaw_m: f64,
    pub alpha_deg: f64,
    pub beta_deg: f64,
    pub qalpha_kpa_deg: f64,
    pub delta_deg: f64,
    pub eps_deg: f64,
    /// ∫ (|δ| + |ε|) dt, deg s.
    pub consumption_deg_s: f64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum RunStatus {
    Ok,
    Failed { t_s: f64, reason: String },
}

/// A run's history and status.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub history: Vec<Sample>,
    pub status: RunStatus,
}

/// Fly `settings.t_start_s` to `t_end_s` in `env` with `autopilot`.
pub fn run(
    vehicle: &Vehicle,
    nominal: &Trajectory,
    env: Environment,
    autopilot: &mut dyn Autopilot,
    settings: &RunSettings,
) -> Result<RunResult, models::sim::SimError> {
    run_sharing(vehicle, None, nominal, env, autopilot, settings)
}

/// [`run`] with the modal launcher's table given ([`Launcher::modal_table`] of the same vehicle
/// and `settings.launcher`), as a campaign shares it among its runs; `None` computes it.
pub fn run_sharing(
    vehicle: &Vehicle,
    modal_table: Option<Arc<ModalTable>>,
    nominal: &Trajectory,
    env: Environment,
    autopilot: &mut dyn Autopilot,
    settings: &RunSettings,
) -> Result<RunResult, models::sim::SimError> {
    let t0 = settings.t_start_s;
    let launcher = Launcher::build_sharing(vehicle, t0, settings.launcher, Vector3::zeros(), modal_table)?;
    let mut flight = Flight::new(vehicle, launcher, env);
    let mut x = flight.initial_state(nominal, t0);
    let mut rk = Rk4::new(x.len());
    let h = settings.step_s;
    let steps = ((settings.t_end_s - t0) / h).round() as usize;
    let per_sample = ((1.0 / autopilot.rate_hz()) / h).round().max(1.0) as usize;
    let per_record = (settings.record_every_s / h).round().max(1.0) as usize;
    autopilot.reset();
    let mut noise = settings.measurement_noise.map(|n| NoiseSource::new(&n, autopilot.rate_hz()));
    let mut history = Vec::new();
    let mut consumption = 0.0;
    let fail = |history, t_s: f64, reason: String| Ok(RunResult { history, status: RunStatus::Failed { t_s, reason } });
    for k in 0..=steps {
        let t = t0 + k as f64 * h;
        if x.iter().any(|v| !v.is_finite()) {
            return fail(history, t, "state is not finite".into());
        }
        let record = k % per_record == 0;
        let sample_now = k % per_sample == 0;
        if record || sample_now {
            let s = nominal.at(t.min(nominal.samples.last().map(|s| s.t_s).unwrap_or(t)));
            let imu = flight.imu(t, &x)?;
            let e_theta = imu.theta_rad - s.theta0_rad;
            let e_psi = imu.psi_rad;
            if e_theta.abs().max(e_psi.abs()) > settings.max_error_rad {
                return fail(
                    history,
                    t,
                    format!(
                        "attitude error {:.1} deg beyond the bound {:.1} deg",
                        e_theta.abs().max(e_psi.abs()).to_degrees(),
                        settings.max_error_rad.to_degrees()
                    ),
                );
            }
            if sample_now {
                let mut m = Measurements {
                    t_s: t,
                    p_rad_s: imu.rate_rad_s[0],
                    q_rad_s: imu.rate_rad_s[1],
                    r_rad_s: imu.rate_rad_s[2],
                    phi_rad: imu.phi_rad,
                    theta_rad: imu.theta_rad,
                    psi_rad: imu.psi_rad,
                    v_m_s: imu.velocity_b_m_s[1],
                    w_m_s: imu.velocity_b_m_s[2],
                };
                if let Some(n) = noise.as_mut() {
                    n.corrupt(&mut m);
                }
                let r = Reference { theta_rad: s.theta0_rad, theta_rate_rad_s: s.q0_rad_s, ..Reference::default() };
                let mp = vehicle.mass_properties(t.min(vehicle.time_range_s().1));
                let plant = PlantSnapshot {
                    ixx_kg_m2: mp.ixx_kg_m2,
                    iyy_kg_m2: mp.iyy_kg_m2,
                    izz_kg_m2: mp.izz_kg_m2,
                    tc_n: s.tc_n.max(1.0),
                    lever_arm_m: vehicle.geometry.pivot_station_m - mp.cg_station_m,
                };
                match autopilot.step(&m, &r, &plant) {
                    Ok(u) => flight.command_rad = u,
                    Err(e) => return fail(history, t, format!("autopilot: {e}")),
                }
            }
            if record {
                let o = flight.outputs(t, &x)?;
                let nozzle = flight.nozzle_angles_rad(&x);
                let dp = Vector3::from(o.position_m) - Vector3::new(s.x_m - models::trajectory::R_EARTH_M, 0.0, s.z_m);
                let normal = Vector3::new(s.gamma_rad.sin(), 0.0, s.gamma_rad.cos());
                history.push(Sample {
                    t_s: t,
                    theta_err_deg: e_theta.to_degrees(),
                    psi_err_deg: e_psi.to_degrees(),
                    phi_deg: imu.phi_rad.to_degrees(),
                    p_deg_s: imu.rate_rad_s[0].to_degrees(),
                    traj_err_pitch_m: dp.dot(&normal),
                    traj_err_yaw_m: dp[1],
                    alpha_deg: o.alpha_pitch_rad.to_degrees(),
                    beta_deg: o.alpha_yaw_rad.to_degrees(),
                    qalpha_kpa_deg: o.qbar_pa * o.alpha_total_rad.to_degrees() / 1000.0,
                    delta_deg: nozzle[0].to_degrees(),
                    eps_deg: nozzle[1].to_degrees(),
                    consumption_deg_s: consumption,
                });
            }
        }
        if k == steps {
            break;
        }
        let a = flight.nozzle_angles_rad(&x);
        consumption += h * (a[0].abs() + a[1].abs()).to_degrees();
        if let Err(e) = flight.step(&mut rk, t, &mut x, h) {
            return fail(history, t, e.to_string());
        }
    }
    Ok(RunResult { history, status: RunStatus::Ok })
}
