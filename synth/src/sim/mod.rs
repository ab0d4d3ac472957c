//! The high-fidelity simulation of the closed loop (paper Sec. 3.2 and 5):
//! flight software ([`flight_software`]), runs ([`run`]), scenarios
//! ([`scenario`], Table 5-1), figures of merit and the indexes of Eq. 5-1
//! ([`metrics`]), campaigns of runs ([`campaign`]), their histories
//! ([`history`]) and the Inaccuracy-versus-Consumption map ([`ivc_map`]),
//! the measurement noise ([`imu_noise`], drawn by [`splitmix64`]), and
//! Monte Carlo campaigns of dispersed runs ([`monte_carlo`]). The launcher
//! itself is `models::sim`.

pub mod campaign;
pub mod flight_software;
pub mod history;
pub mod imu_noise;
pub mod ivc_map;
pub mod metrics;
pub mod monte_carlo;
pub mod run;
pub mod scenario;
pub mod splitmix64;

pub use campaign::{fly_campaign, fly_campaign_with_progress, AutopilotPrototype, CampaignSettings, RunRecord};
pub use flight_software::ModalAutopilot;
pub use imu_noise::MeasurementNoise;
pub use metrics::{figures_of_merit, indexes, FiguresOfMerit, IndexReferences, Indexes};
pub use run::{run, RunResult, RunSettings, RunStatus, Sample};
pub use scenario::Scenario;
