//! One module per subcommand, and what they share.

pub mod export;
pub mod lila3d;
pub mod lqr;
pub mod margins;
pub mod mu;
pub mod nflc;
pub mod poles;
pub mod report;
pub mod rmc;
pub mod steps;
pub mod trajectory;
pub mod validate;

pub mod compare;
pub mod merge;

use anyhow::Result;
use models::{DataError, ModelError, Trajectory, Vehicle};

use crate::args::Cli;
use crate::{EXIT_BAD_INPUT, EXIT_NUMERICAL};

/// The vehicle of `--vehicle`, or the embedded one.
pub fn load_vehicle(cli: &Cli) -> Result<Vehicle, DataError> {
    match &cli.vehicle {
        Some(p) => Vehicle::from_file(p),
        None => Vehicle::embedded(),
    }
}

/// Vehicle and nominal trajectory.
pub fn vehicle_and_trajectory(cli: &Cli) -> Result<(Vehicle, Trajectory)> {
    let v = load_vehicle(cli)?;
    let tr = Trajectory::integrate(&v)?;
    Ok((v, tr))
}

/// The model kind of the `--flex` and `--aeroelastic` flags (`--aeroelastic` implies `--flex`).
pub fn model_kind(flex: bool, aeroelastic: bool) -> models::Kind {
    match (flex, aeroelastic) {
        (_, true) => models::Kind::Aeroelastic,
        (true, false) => models::Kind::Flexible,
        (false, false) => models::Kind::Rigid,
    }
}

/// The LILA3D grid of the flight times × roll rates, with a progress bar (one step per flight time)
/// on a terminal.
pub fn build_grid(
    vehicle: &Vehicle,
    tr: &Trajectory,
    t_s: &[f64],
    p0_deg_s: &[f64],
    kind: models::Kind,
) -> Result<models::ModelGrid, ModelError> {
    let label = format!("{} models", kind.name());
    let progress = std::sync::Mutex::new(synth::progress::Progress::new(&label, t_s.len()));
    models::ModelGrid::build_with_progress(vehicle, tr, t_s, p0_deg_s, kind, &|| {
        progress.lock().unwrap_or_else(std::sync::PoisonError::into_inner).tick()
    })
}

/// Exit status and hint for an error.
pub fn classify(e: &anyhow::Error) -> (u8, Option<String>) {
    if let Some(d) = e.downcast_ref::<DataError>() {
        return (EXIT_BAD_INPUT, Some(data_hint(d)));
    }
    if let Some(m) = e.downcast_ref::<ModelError>() {
        return match m {
            ModelError::Data(d) => (EXIT_BAD_INPUT, Some(data_hint(d))),
            ModelError::TimeOutOfRange { min_s, max_s, .. } => {
                (EXIT_BAD_INPUT, Some(format!("flight times must lie in the vehicle data, [{min_s}, {max_s}] s")))
            }
            ModelError::NotFinite { .. } => (EXIT_BAD_INPUT, Some("give finite numbers".into())),
            ModelError::Aeroelastic { .. } => (
                EXIT_BAD_INPUT,
                Some("--aeroelastic takes the modes' shapes from the data file's [flexibility.beam]; --flex is the paper's model, without the coupling".into()),
            ),
            _ => (EXIT_NUMERICAL, None),
        };
    }
    if e.downcast_ref::<synth::design_file::DesignError>().is_some() {
        return (EXIT_BAD_INPUT, Some("docs/design-files.md describes every key of a design file".into()));
    }
    if e.downcast_ref::<synth::gains::GainError>().is_some() {
        return (
            EXIT_BAD_INPUT,
            Some("gain tables are written by `synth rmc`; docs/design-files.md gives their schema".into()),
        );
    }
    if let Some(x) = e.downcast_ref::<synth::export::ExportError>() {
        return (EXIT_BAD_INPUT, Some(export::hint(x)));
    }
    if let Some(synth::rmc::RmcError::Assignment(_)) = e.downcast_ref::<synth::rmc::RmcError>() {
        return (
            EXIT_NUMERICAL,
            Some("relax or change the eigenvalues of the model named, or treat fewer models".into()),
        );
    }
    if let Some(s) = e.downcast_ref::<synth::nflc::SimError>() {
        use synth::nflc::SimError;
        return match s {
            SimError::Config { .. } => (EXIT_BAD_INPUT, None),
            SimError::Model { source: ModelError::TimeOutOfRange { min_s, max_s, .. }, .. } => {
                (EXIT_BAD_INPUT, Some(format!("runs must lie in the vehicle data, [{min_s}, {max_s}] s")))
            }
            SimError::Autopilot { source: synth::autopilot::AutopilotError::Singular { .. }, .. } => (
                EXIT_NUMERICAL,
                Some("the Euler angles are singular at θ = 90 deg; fly a segment with θ away from it".into()),
            ),
            _ => (EXIT_NUMERICAL, None),
        };
    }
    if e.downcast_ref::<synth::sim::scenario::ScenarioError>().is_some() {
        return (EXIT_BAD_INPUT, Some("docs/simulator.md lists the keys of a scenario file".into()));
    }
    if e.downcast_ref::<synth::sim::flight_software::FlightSoftwareError>().is_some() {
        return (EXIT_BAD_INPUT, Some("the gain table must be one `synth rmc` writes".into()));
    }
    if let Some(x) = e.downcast_ref::<synth::report::inputs::InputError>() {
        use synth::report::inputs::InputError;
        let hint = match x {
            InputError::Io { .. } => "check the path",
            _ => "--mu takes the margins.json of `synth mu`, --validation the metrics.json of `synth validate` (docs/cli.md)",
        };
        return (EXIT_BAD_INPUT, Some(hint.into()));
    }
    if let Some(u) = e.downcast_ref::<UsageError>() {
        return (EXIT_BAD_INPUT, u.hint.clone());
    }
    (EXIT_NUMERICAL, None)
}

fn data_hint(d: &DataError) -> String {
    match d {
        DataError::Io { .. } => "check the path given to --vehicle".into(),
        _ => "docs/vehicle.md describes every key of the vehicle data file".into(),
    }
}

/// A bad combination of arguments the parser cannot see.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct UsageError {
    pub message: String,
    pub hint: Option<String>,
}
