//! Command-line arguments (clap derive), one struct per subcommand.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

#[derive(Debug, Parser)]
#[command(name = "synth", version, about = "Autopilot toolchain for a rolling launcher: models, synthesis, analysis")]
pub struct Cli {
    /// Vehicle data file (TOML); the embedded VEGA-like vehicle when absent.
    #[arg(long, global = true, value_name = "FILE")]
    pub vehicle: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Integrate the nominal trajectory: trajectory.csv and a plot.
    Trajectory(TrajectoryArgs),
    /// Trim and linearise NOLILA3D at one (T, P0): one LILA3D model.
    Lila3d(Lila3dArgs),
    /// Open-loop poles of the LILA3D family: pole map (PNG, SVG) and poles.json.
    Poles(PolesArgs),
    /// Robust modal control: design file in, gain table out (gains/out/).
    Rmc(RmcArgs),
    /// The LQR seed on the rigid design model (Step 0, Eq. 4-40), as JSON.
    Lqr(LqrArgs),
    /// Attitude step responses of a gain table over a grid: figures and metrics.
    Steps(StepsArgs),
    /// Stability margins of a gain table: loop at a time, disk, bending modes.
    Margins(MarginsArgs),
    /// Export a gain table to flight code (C, Rust no_std) or tool files (CSV, JSON).
    Export(ExportArgs),
    /// Feedback-linearising autopilot in NOLILA3D: nominal and roll-torque runs.
    Nflc(NflcArgs),
    /// Bounds of the structured singular value µ of a matrix (JSON in, JSON out).
    Mussv(MussvArgs),
    /// Robust stability margin k_max of an LFT M(s) with a block structure (JSON in, JSON out).
    MuMargin(MuMarginArgs),
    /// Robust stability margins of a gain table on the launcher: µ plots, margin table, worst case.
    Mu(MuArgs),
    /// High-fidelity validation runs (Table 5-1) in the multibody simulator: metrics, histories, figures.
    Validate(ValidateArgs),
    /// RMC against NFLC through runs 0 to 8: table, Inaccuracy-versus-Consumption map, run-8 figures.
    Compare(CompareArgs),
    /// Combine the montecarlo.json files of a sharded Monte Carlo campaign into the whole campaign's.
    Merge(MergeArgs),
    /// Margin analysis report of a gain table: one self-contained HTML file and its Markdown twin.
    Report(ReportArgs),
}

#[derive(Debug, Args)]
pub struct TrajectoryArgs {
    /// Output directory.
    #[arg(long, default_value = "out/trajectory", value_name = "DIR")]
    pub out: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelFormat {
    Json,
    Csv,
    Npz,
}

#[derive(Debug, Args)]
pub struct Lila3dArgs {
    /// Flight time T, s.
    #[arg(long = "t", value_name = "T_S", allow_negative_numbers = true)]
    pub t_s: f64,
    /// Roll rate P0, deg/s.
    #[arg(long = "p0", value_name = "P0_DEG_S", allow_negative_numbers = true)]
    pub p0_deg_s: f64,
    /// The rigid model (6 states; the default).
    #[arg(long, conflicts_with_all = ["flex", "aeroelastic"])]
    pub rigid: bool,
    /// The flexible model (actuators and bending added).
    #[arg(long)]
    pub flex: bool,
    /// The flexible model with the aeroelastic coupling the paper neglects: the distributed
    /// load on the deformed, moving body (docs/vehicle.md). Implies --flex.
    #[arg(long)]
    pub aeroelastic: bool,
    /// The design model instead: the integrals of ψ and θ added, inputs the
    /// two (commanded) deflections, states [v, r, ψ, ∫ψ, w, q, θ, ∫θ, ...].
    #[arg(long)]
    pub design: bool,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    pub format: ModelFormat,
    /// Output file (standard output when absent; required for npz).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct PolesArgs {
    /// Flight times, s (comma-separated).
    #[arg(
        long = "t",
        value_delimiter = ',',
        default_value = "5,15,25,35,45,55,65,75,85,95",
        allow_negative_numbers = true
    )]
    pub t_s: Vec<f64>,
    /// Roll rates, deg/s (comma-separated).
    #[arg(long = "p0", value_delimiter = ',', default_value = "0,0.1,0.5,1,10,20,50", allow_negative_numbers = true)]
    pub p0_deg_s: Vec<f64>,
    /// Flexible models (rigid when absent).
    #[arg(long)]
    pub flex: bool,
    /// The flexible model with the aeroelastic coupling the paper neglects: the distributed
    /// load on the deformed, moving body (docs/vehicle.md). Implies --flex.
    #[arg(long)]
    pub aeroelastic: bool,
    /// Output directory.
    #[arg(long, default_value = "out/poles", value_name = "DIR")]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct RmcArgs {
    /// Design file (TOML, docs/design-files.md).
    #[arg(long, value_name = "FILE")]
    pub models: PathBuf,
    /// Output directory of the gain table [default: gains/out].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also write the closed-loop pole map and step-response grid here.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct LqrArgs {
    /// Flight time T, s.
    #[arg(long = "t", value_name = "T_S", default_value_t = 55.0, allow_negative_numbers = true)]
    pub t_s: f64,
    /// Roll rate P0, deg/s.
    #[arg(long = "p0", value_name = "P0_DEG_S", default_value_t = 20.0, allow_negative_numbers = true)]
    pub p0_deg_s: f64,
    /// Diagonal state weights over [v, r, psi, int_psi, w, q, theta, int_theta] (Eq. 4-40 by default).
    #[arg(long, value_delimiter = ',', default_value = "0,0.1,0.1,1,0,0.1,0.1,1")]
    pub q: Vec<f64>,
    /// Diagonal input weights over [delta, eps].
    #[arg(long, value_delimiter = ',', default_value = "0.001,0.001")]
    pub r: Vec<f64>,
    /// Output format (JSON only).
    #[arg(long, value_enum, default_value = "json")]
    pub format: LqrFormat,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LqrFormat {
    Json,
}

/// A gain table and the grid of models to analyse it on (shared by the
/// analysis commands).
#[derive(Debug, Args)]
pub struct GainGridArgs {
    /// Gain table (`.toml` or `.json`, as `synth rmc` writes it).
    #[arg(long, value_name = "FILE")]
    pub gains: PathBuf,
    /// Flight times, s (comma-separated).
    #[arg(
        long = "t",
        value_delimiter = ',',
        default_value = "5,15,25,35,45,55,65,75,85,95",
        allow_negative_numbers = true
    )]
    pub t_s: Vec<f64>,
    /// Roll rates, deg/s (comma-separated).
    #[arg(long = "p0", value_delimiter = ',', default_value = "-30,-20,-10,0,10,20,30", allow_negative_numbers = true)]
    pub p0_deg_s: Vec<f64>,
}

#[derive(Debug, Args)]
pub struct StepsArgs {
    #[command(flatten)]
    pub grid: GainGridArgs,
    /// Output directory.
    #[arg(long, default_value = "out/steps", value_name = "DIR")]
    pub out: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MarginFormat {
    Md,
    Json,
}

#[derive(Debug, Args)]
pub struct MarginsArgs {
    #[command(flatten)]
    pub grid: GainGridArgs,
    /// Flexible models (actuators and bending; bending-mode margins added).
    #[arg(long)]
    pub flex: bool,
    /// The flexible model with the aeroelastic coupling the paper neglects: the distributed
    /// load on the deformed, moving body (docs/vehicle.md). Implies --flex.
    #[arg(long)]
    pub aeroelastic: bool,
    /// Output format.
    #[arg(long, value_enum, default_value = "md")]
    pub format: MarginFormat,
    /// Write Bode and Nichols figures (margins marked) of the worst model, or
    /// of every model of a grid of at most 4, into this directory.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Output file (standard output when absent).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportLang {
    C,
    Rust,
    Csv,
    Json,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Gain table (`.toml` or `.json`, as `synth rmc` writes it).
    #[arg(long, value_name = "FILE")]
    pub gains: PathBuf,
    /// What to write: C99 (synth_gains.h/.c), a Rust no_std module, a CSV grid, JSON.
    #[arg(long, value_enum)]
    pub lang: ExportLang,
    /// Output directory [default: gains/out/export/<LANG>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Sample rate of the discrete roll-off filter, Hz (Nyquist must lie above its omega).
    #[arg(long, value_name = "HZ", default_value_t = 100.0, allow_negative_numbers = true)]
    pub rate_hz: f64,
    /// Flight times of the CSV grid, s (comma-separated).
    #[arg(
        long = "t",
        value_delimiter = ',',
        default_value = "5,10,15,20,25,30,35,40,45,50,55,60,65,70,75,80,85,90,95",
        allow_hyphen_values = true
    )]
    pub t_s: Vec<f64>,
    /// Roll rates of the CSV grid, deg/s (comma-separated).
    #[arg(
        long = "p0",
        value_delimiter = ',',
        default_value = "-50,-40,-30,-20,-10,0,10,20,30,40,50",
        allow_hyphen_values = true
    )]
    pub p0_deg_s: Vec<f64>,
}

#[derive(Debug, Args)]
pub struct NflcArgs {
    /// Output directory.
    #[arg(long, default_value = "out/nflc", value_name = "DIR")]
    pub out: PathBuf,
    /// Flight time at which the runs start (NOLILA3D trimmed there), s.
    #[arg(long = "t", value_name = "T_S", default_value_t = 10.0, allow_negative_numbers = true)]
    pub t_s: f64,
    /// Roll rate P0 (held in the nominal run, initial in the roll-torque run), deg/s.
    #[arg(long = "p0", value_name = "P0_DEG_S", default_value_t = 0.0, allow_negative_numbers = true)]
    pub p0_deg_s: f64,
    /// Length of the runs, s.
    #[arg(long, value_name = "S", default_value_t = 80.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Roll torque of the roll-torque run, N·m.
    #[arg(long, value_name = "N_M", default_value_t = 5000.0, allow_negative_numbers = true)]
    pub roll_torque: f64,
    /// Autopilot sampling rate, Hz (a divisor of the 1 kHz integration rate).
    #[arg(long, value_name = "HZ", default_value_t = 100.0, allow_negative_numbers = true)]
    pub rate_hz: f64,
    /// Keep NOLILA3D frozen at --t for the whole run (re-frozen every second otherwise).
    #[arg(long)]
    pub frozen: bool,
    /// Bending modes in the plant (the design model stays rigid).
    #[arg(long)]
    pub flex: bool,
    /// Add the flexibility roll-off of Figure 4-3 on q, r, θ, ψ.
    #[arg(long)]
    pub filter: bool,
    /// Corner of the roll-off, rad/s.
    #[arg(long, value_name = "RAD_S", default_value_t = 30.0, allow_negative_numbers = true)]
    pub filter_omega: f64,
    /// Damping of the roll-off.
    #[arg(long, value_name = "ZETA", default_value_t = 0.7, allow_negative_numbers = true)]
    pub filter_zeta: f64,
    /// Drift-loop gain, rad of attitude correction per m/s of lateral velocity (0: off).
    #[arg(long, value_name = "RAD_PER_M_S", default_value_t = 0.0, allow_negative_numbers = true)]
    pub drift_gain: f64,
    /// End of the nominal run in the high-fidelity simulator (Figure 4-4; from 1 s), s.
    #[arg(long, value_name = "S", default_value_t = 100.0, allow_negative_numbers = true)]
    pub sim_t_end: f64,
}

#[derive(Debug, Args)]
pub struct MussvArgs {
    /// `{"m_re": [[...]], "m_im": [[...]], "blocks": [[-1, 0], [2, 2], ...]}` (blocks as MATLAB's mussv).
    #[arg(long, value_name = "FILE")]
    pub input: PathBuf,
    /// Output file (standard output when absent).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct MuMarginArgs {
    /// `{"a", "b", "c", "d", "blocks"}`: M(s) = C (sI − A)⁻¹ B + D seen by Δ, A stable.
    #[arg(long, value_name = "FILE")]
    pub lft: PathBuf,
    /// Points of the logarithmic frequency grid (ω = 0 and points around lightly damped poles added).
    #[arg(long, default_value_t = 60)]
    pub points: usize,
    /// Most boxes of the parameter-space branch and bound on a purely real Δ, as for `synth mu`
    /// (0: not run).
    #[arg(long, default_value_t = 0)]
    pub boxes: usize,
    /// Output file (standard output when absent).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct MuArgs {
    /// Gain table (`.toml` or `.json`, as `synth rmc` writes it).
    #[arg(long, value_name = "FILE")]
    pub gains: PathBuf,
    /// Flight times, s (comma-separated).
    #[arg(long = "t", value_delimiter = ',', default_value = "15,55,95", allow_negative_numbers = true)]
    pub t_s: Vec<f64>,
    /// Roll rates, deg/s (comma-separated).
    #[arg(long = "p0", value_delimiter = ',', default_value = "20", allow_negative_numbers = true)]
    pub p0_deg_s: Vec<f64>,
    /// Uncertain parameters and their sizes: p0 (± deg/s), t (± s), cna (± fraction), omega and zeta
    /// (signed one-sided fractions; flexible models only).
    #[arg(long, default_value = "p0=10,t=5,cna=0.2,omega=-0.15,zeta=-0.2")]
    pub uncertain: String,
    /// Flexible models (actuators and bending).
    #[arg(long)]
    pub flex: bool,
    /// The flexible model with the aeroelastic coupling the paper neglects: the distributed
    /// load on the deformed, moving body (docs/vehicle.md). Implies --flex.
    #[arg(long)]
    pub aeroelastic: bool,
    /// Points of the logarithmic frequency grid.
    #[arg(long, default_value_t = 40)]
    pub points: usize,
    /// Also sweep the fitted model on a grid of this many points per parameter over [−3, 3]
    /// (at most 3 parameters; 0: no sweep) for a brute-force k_max.
    #[arg(long, default_value_t = 0)]
    pub brute: usize,
    /// Most parameter boxes of the branch and bound that narrows the gap between the k_max
    /// bounds (purely real Δ; each box one stability check and one certificate over all
    /// frequencies, both cores; 0: not run). It stops earlier at a 5 % gap. A rigid launcher
    /// model costs about 0.2 s a box (docs/mu.md).
    #[arg(long, default_value_t = 0)]
    pub boxes: usize,
    /// Singular values of each term of the fitted model kept in the LFT, relative to ‖A₀‖: a
    /// smaller value makes the LFT closer to the fitted model and Δ larger (docs/mu.md).
    #[arg(long, default_value_t = synth::robust::DEFAULT_RANK_TOL)]
    pub rank_tol: f64,
    /// Output directory.
    #[arg(long, default_value = "out/mu", value_name = "DIR")]
    pub out: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AutopilotKind {
    /// The modal gain table of --gains (robust modal control).
    Rmc,
    /// The feedback-linearising autopilot (section 4.1).
    Nflc,
}

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Gain table (`.toml` or `.json`, as `synth rmc` writes it); needed by --autopilot rmc.
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// One bundled scenario, 0 to 8 (Table 5-1; 8 = run 7 with an amplified roll torque).
    #[arg(long, value_name = "N", conflicts_with_all = ["all", "scenario_file"])]
    pub scenario: Option<u32>,
    /// Every bundled scenario, 0 to 8.
    #[arg(long)]
    pub all: bool,
    /// A scenario file (TOML, docs/simulator.md gives its keys).
    #[arg(long, value_name = "FILE", conflicts_with = "all")]
    pub scenario_file: Option<PathBuf>,
    /// Rigid launcher (one body, no bending).
    #[arg(long)]
    pub rigid: bool,
    /// Flexible launcher as a modal body: three bending modes per plane of the data file's beam,
    /// interpolated in flight time, the nozzle on a node at the pivot, the aerodynamic load
    /// quadrature exact on the vehicle's tables (docs/simulator.md).
    #[arg(long, conflicts_with = "rigid")]
    pub modal: bool,
    /// Autopilot in the loop.
    #[arg(long, value_enum, default_value = "rmc")]
    pub autopilot: AutopilotKind,
    /// Output directory.
    #[arg(long, default_value = "out/validate", value_name = "DIR")]
    pub out: PathBuf,
    /// Start of the runs, s.
    #[arg(long, value_name = "S", default_value_t = 1.0, allow_negative_numbers = true)]
    pub t_start: f64,
    /// End of the runs, s.
    #[arg(long, value_name = "S", default_value_t = 100.0, allow_negative_numbers = true)]
    pub t_end: f64,
    /// Flight-software rate, Hz (its period a whole number of integration steps).
    #[arg(long, value_name = "HZ", default_value_t = 50.0, allow_negative_numbers = true)]
    pub rate_hz: f64,
    /// Integration step, ms: the largest RK4 step (1 kHz by default); each step is cut into equal
    /// steps where the segment chain's stiffness needs it, so the flexible launcher's step is set
    /// by its stability whatever is given here (docs/simulator.md).
    #[arg(long, value_name = "MS", default_value_t = 1.0, allow_negative_numbers = true)]
    pub step_ms: f64,
    /// Gain of the flight software's drift-reduction loop, attitude-reference rad per m/s of
    /// lateral velocity, both autopilots (0, the default, is off; negative turns against the drift,
    /// positive relieves the load; docs/validation.md).
    #[arg(long, value_name = "RAD_PER_M_S", default_value_t = 0.0, allow_negative_numbers = true)]
    pub drift_gain: f64,
    /// Rigid segments of the flexible launcher: 1 (rigid) or 4 to 400 (not with `--modal`: the
    /// modal body is one reference body).
    #[arg(long, value_name = "N", default_value_t = 20, conflicts_with = "modal")]
    pub segments: usize,
    /// Monte Carlo: N dispersed runs with IMU noise, on all cores; montecarlo.json and the statistics
    /// (mean, 3σ, worst with its run's seed, failures) instead of the bundled scenarios.
    #[arg(long, value_name = "N", conflicts_with_all = ["all", "scenario", "scenario_file", "replay"])]
    pub monte_carlo: Option<usize>,
    /// Seed of the Monte Carlo campaign (the same seed gives the same runs).
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Fly shard K of M of the Monte Carlo campaign (runs i with i mod M = K − 1), for an array job;
    /// `synth merge` combines the shards' montecarlo.json.
    #[arg(long, value_name = "K/M", requires = "monte_carlo")]
    pub shard: Option<String>,
    /// Fly one dispersed Monte Carlo run again from its seed (a `seed` of montecarlo.json), with its
    /// history and figure.
    #[arg(long, value_name = "SEED", conflicts_with_all = ["all", "scenario", "scenario_file"])]
    pub replay: Option<u64>,
}

// ---- synth merge ------------------------------------------------------------

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' montecarlo.json files (or the directories holding them).
    #[arg(required = true, value_name = "FILE")]
    pub shards: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out/montecarlo", value_name = "DIR")]
    pub out: PathBuf,
}

// ---- synth compare ----------------------------------------------------------

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Gain table of the modal autopilot (`.toml` or `.json`, as `synth rmc` writes it).
    #[arg(long, value_name = "FILE")]
    pub gains: PathBuf,
    /// Output directory.
    #[arg(long, default_value = "out/compare", value_name = "DIR")]
    pub out: PathBuf,
    /// Rigid launcher, one body (the default: about 13 times faster than the flexible one;
    /// on both, both autopilots fly every run, docs/results.md).
    #[arg(long, conflicts_with = "flex")]
    pub rigid: bool,
    /// Flexible launcher instead: 20 rigid segments, bending on.
    #[arg(long)]
    pub flex: bool,
    /// Flexible launcher as the modal body instead (three bending modes per plane; docs/simulator.md):
    /// about ten times faster than `--flex`.
    #[arg(long, conflicts_with_all = ["rigid", "flex"])]
    pub modal: bool,
    /// Seed of the IMU measurement noise (the same seed gives the same table).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Fly without measurement noise (the true state to the autopilots, as `synth validate`).
    #[arg(long)]
    pub no_noise: bool,
    /// End of the runs, s (they start at 1 s).
    #[arg(long, value_name = "S", default_value_t = 100.0, allow_negative_numbers = true)]
    pub t_end: f64,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    #[command(flatten)]
    pub grid: GainGridArgs,
    /// Also the flexible models (actuators and bending): pole map, margins, bending-mode margins.
    #[arg(long)]
    pub flex: bool,
    /// Output directory: report.html, report.md and the figures (SVG) it references.
    #[arg(long, default_value = "out/report", value_name = "DIR")]
    pub out: PathBuf,
    /// µ results to include: the margins.json that `synth mu` writes.
    #[arg(long, value_name = "FILE")]
    pub mu: Option<PathBuf>,
    /// Validation runs to include: the metrics.json that `synth validate` writes.
    #[arg(long, value_name = "FILE")]
    pub validation: Option<PathBuf>,
}
