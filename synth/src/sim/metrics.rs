//! Figures of merit of a run (paper Sec. 5) and the two indexes of Eq. 5-1,
//! `K = Σ wᵢ aᵢ / aᵢ₀`: Consumption = 0.7 consumption + 0.3 maximum
//! deflection; Inaccuracy = 0.3 maximum angular error + 0.3 angular error at
//! the final time + 0.3 trajectory error at the final time + 0.1 maximum q·α.

use serde::{Deserialize, Serialize};

use super::run::Sample;

/// Figures of merit of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FiguresOfMerit {
    /// max over time of √(δ² + ε²), deg.
    pub max_deflection_deg: f64,
    /// ∫ (|δ| + |ε|) dt, deg s.
    pub consumption_deg_s: f64,
    /// max over time of √(e_θ² + e_ψ²), deg.
    pub max_angular_error_deg: f64,
    pub final_angular_error_deg: f64,
    /// √(pitch² + yaw²) position deviation at the final time, m.
    pub final_trajectory_error_m: f64,
    pub max_qalpha_kpa_deg: f64,
}

/// Reference values aᵢ₀ of Eq. 5-1 (configurable).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IndexReferences {
    pub consumption_deg_s: f64,
    pub max_deflection_deg: f64,
    pub max_angular_error_deg: f64,
    pub final_angular_error_deg: f64,
    pub final_trajectory_error_m: f64,
    pub max_qalpha_kpa_deg: f64,
}

impl Default for IndexReferences {
    /// Maximum allowed values: the stroke (5.7 deg) for the deflection, the
    /// stroke held for 20 s for the consumption, 5 deg and 1 deg for the
    /// angular errors, 1 km for the trajectory, 200 kPa deg for q·α.
    fn default() -> Self {
        Self {
            consumption_deg_s: 114.0,
            max_deflection_deg: 5.7,
            max_angular_error_deg: 5.0,
            final_angular_error_deg: 1.0,
            final_trajectory_error_m: 1000.0,
            max_qalpha_kpa_deg: 200.0,
        }
    }
}

/// The two indexes of Eq. 5-1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Indexes {
    pub consumption: f64,
    pub inaccuracy: f64,
}

pub fn figures_of_merit(history: &[Sample]) -> Option<FiguresOfMerit> {
    let last = history.last()?;
    let max = |f: &dyn Fn(&Sample) -> f64| history.iter().map(f).fold(0.0, f64::max);
    Some(FiguresOfMerit {
        max_deflection_deg: max(&|s| s.delta_deg.hypot(s.eps_deg)),
        consumption_deg_s: last.consumption_deg_s,
        max_angular_error_deg: max(&|s| s.theta_err_deg.hypot(s.psi_err_deg)),
        final_angular_error_deg: last.theta_err_deg.hypot(last.psi_err_deg),
        final_trajectory_error_m: last.traj_err_pitch_m.hypot(last.traj_err_yaw_m),
        max_qalpha_kpa_deg: max(&|s| s.qalpha_kpa_deg.abs()),
    })
}

pub fn indexes(f: &FiguresOfMerit, r: &IndexReferences) -> Indexes {
    Indexes {
        consumption: 0.7 * f.consumption_deg_s / r.consumption_deg_s
            + 0.3 * f.max_deflection_deg / r.max_deflection_deg,
        inaccuracy: 0.3 * f.max_angular_error_deg / r.max_angular_error_deg
            + 0.3 * f.final_angular_error_deg / r.final_angular_error_deg
            + 0.3 * f.final_trajectory_error_m / r.final_trajectory_error_m
            + 0.1 * f.max_qalpha_kpa_deg / r.max_qalpha_kpa_deg,
    }
}

/// The figures a run is judged by, in the order of every table: the six figures of merit of
/// section 5.1, then the two indexes of Eq. 5-1.
pub const FIGURES: [&str; 8] = [
    "max TVC deg",
    "consumption deg s",
    "max ang err deg",
    "final ang err deg",
    "final traj err m",
    "max q·α kPa deg",
    "Consumption",
    "Inaccuracy",
];

/// The values of [`FIGURES`] for one run.
pub fn figure_values(f: &FiguresOfMerit, i: &Indexes) -> [f64; 8] {
    [
        f.max_deflection_deg,
        f.consumption_deg_s,
        f.max_angular_error_deg,
        f.final_angular_error_deg,
        f.final_trajectory_error_m,
        f.max_qalpha_kpa_deg,
        i.consumption,
        i.inaccuracy,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed figures of a two-sample history and Eq. 5-1 weights.
    #[test]
    fn sim_metrics_and_indexes_by_hand() {
        let a =
            Sample { theta_err_deg: 3.0, psi_err_deg: 4.0, delta_deg: 1.0, qalpha_kpa_deg: -50.0, ..Sample::default() };
        let b = Sample {
            t_s: 1.0,
            theta_err_deg: 0.6,
            psi_err_deg: 0.8,
            eps_deg: 2.0,
            traj_err_pitch_m: 300.0,
            traj_err_yaw_m: 400.0,
            consumption_deg_s: 1.5,
            ..Sample::default()
        };
        let f = figures_of_merit(&[a, b]).unwrap();
        assert_eq!(f.max_angular_error_deg, 5.0);
        assert!((f.final_angular_error_deg - 1.0).abs() < 1e-12);
        assert_eq!(f.final_trajectory_error_m, 500.0);
        assert_eq!(f.max_deflection_deg, 2.0);
        assert_eq!(f.max_qalpha_kpa_deg, 50.0);
        let r = IndexReferences {
            consumption_deg_s: 1.5,
            max_deflection_deg: 2.0,
            max_angular_error_deg: 5.0,
            final_angular_error_deg: 1.0,
            final_trajectory_error_m: 500.0,
            max_qalpha_kpa_deg: 50.0,
        };
        let i = indexes(&f, &r);
        assert!((i.consumption - 1.0).abs() < 1e-12 && (i.inaccuracy - 1.0).abs() < 1e-12, "{i:?}");
        assert!(figures_of_merit(&[]).is_none());
    }
}
