//! Errors of the vehicle-model layer.

use std::path::PathBuf;

/// What went wrong while reading or checking a vehicle data file.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    // Not a #[source]: the binary prints error chains, and the cause is in the message already.
    #[error("{file}: cannot read: {cause}")]
    Io { file: PathBuf, cause: std::io::Error },
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    #[error("{file}: key `{key}`: {problem} (value {value})")]
    Invalid { file: PathBuf, key: String, value: String, problem: String },
}

/// A failure of the model layer once the data are loaded.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Data(#[from] DataError),
    #[error("flight time T = {t_s} s is outside the vehicle data [{min_s}, {max_s}] s")]
    TimeOutOfRange { t_s: f64, min_s: f64, max_s: f64 },
    #[error("{what} = {value} is not a finite number")]
    NotFinite { what: String, value: f64 },
    #[error("Mach {mach} is outside the aerodynamic table [{min}, {max}]")]
    MachOutOfRange { mach: f64, min: f64, max: f64 },
    #[error(transparent)]
    Atmosphere(#[from] crate::atmosphere::AtmosphereError),
    #[error("bending modes at T = {t_s} s: {source}")]
    Beam {
        t_s: f64,
        #[source]
        source: crate::beam::BeamError,
    },
    #[error("aeroelastic coupling at T = {t_s} s: {reason}")]
    Aeroelastic { t_s: f64, reason: String },
    #[error("trajectory: {0}")]
    Trajectory(String),
    #[error("trim at T = {t_s} s, P0 = {p0_deg_s} deg/s did not converge: residual {residual:e} after {iterations} iterations")]
    TrimNoConvergence { t_s: f64, p0_deg_s: f64, residual: f64, iterations: usize },
}
