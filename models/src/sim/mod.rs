//! The high-fidelity launcher of the VEGA-DCAP-like simulator (paper
//! Sec. 3.2, Figure 3-7) on the multibody engine: structural discretisation
//! ([`segments`]), the multibody launcher ([`launcher`]), its linearised
//! modes ([`modes`]). Written independently of LILA3D/NOLILA3D; it shares
//! only the vehicle data, the atmosphere and the nominal trajectory.

pub mod environment;
pub mod flight;
pub mod launcher;
pub mod modal;
pub mod modes;
pub mod segments;

pub use environment::{Environment, Gust};
pub use flight::{Flight, FlightOutputs, ImuReading};
pub use launcher::{Launcher, LauncherConfig, NozzleMass, NozzleMount, Structure};
pub use segments::RotaryInertia;

/// Errors of the simulator's vehicle part.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("simulator configuration: {0}")]
    Config(String),
    #[error(
        "stiffness calibration at {t_s} s: the {segments}-segment chain matches the beam's first three bending frequencies only to {worst_percent:.2} % (at most {limit_percent} %)"
    )]
    Calibration { segments: usize, t_s: f64, worst_percent: f64, limit_percent: f64 },
    #[error(transparent)]
    Model(#[from] crate::error::ModelError),
    #[error(transparent)]
    Multibody(#[from] crate::multibody::MultibodyError),
}

#[cfg(test)]
mod tests;
