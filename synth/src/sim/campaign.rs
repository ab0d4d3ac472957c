//! A validation campaign: a list of scenarios flown with one or more
//! autopilots in the multibody simulator, each run measured by its figures
//! of merit and the indexes of Eq. 5-1. Shared by `synth validate` and
//! `synth compare`.
//!
//! The runs are independent: they are spread over the cores by a work
//! queue and the records put back in the order of the jobs, so the result
//! does not depend on the number of threads or on their timing. A noisy
//! run's seed is derived from the campaign seed and the scenario only, so
//! every autopilot meets the same noise sequence in a scenario (common
//! random numbers: the comparison sees the autopilots' difference, not the
//! draws').

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use models::sim::modal::ModalTable;
use models::sim::{Launcher, LauncherConfig, SimError, Structure};
use models::{Trajectory, Vehicle};
use serde::Serialize;

use super::imu_noise::MeasurementNoise;
use super::metrics::{figure_values, figures_of_merit, indexes, FiguresOfMerit, IndexReferences, Indexes};
use super::run::{run_sharing, RunSettings, RunStatus, Sample};
use super::scenario::Scenario;
use super::splitmix64::derive_seed;
use super::ModalAutopilot;
use crate::autopilot::Autopilot;
use crate::nflc::Nflc;

/// An autopilot ready to fly: every run gets a fresh copy.
#[derive(Debug, Clone)]
pub enum AutopilotPrototype {
    /// Robust modal control: the flight software of a gain table.
    Rmc(Box<ModalAutopilot>),
    /// The feedback-linearising law of section 4.1.
    Nflc(Box<Nflc>),
}

impl AutopilotPrototype {
    /// `rmc` or `nflc`.
    pub fn name(&self) -> &'static str {
        match self {
            AutopilotPrototype::Rmc(_) => "rmc",
            AutopilotPrototype::Nflc(_) => "nflc",
        }
    }

    fn instance(&self) -> Box<dyn Autopilot + Send> {
        match self {
            AutopilotPrototype::Rmc(a) => a.clone(),
            AutopilotPrototype::Nflc(a) => a.clone(),
        }
    }
}

/// What every run of a campaign shares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CampaignSettings {
    pub t_start_s: f64,
    pub t_end_s: f64,
    /// One rigid body when true; else `segments` rigid segments with bending.
    pub rigid: bool,
    pub segments: usize,
    /// The flexible body's structure (ignored when `rigid`).
    pub structure: Structure,
    /// Integration step, s ([`RunSettings::step_s`]).
    pub step_s: f64,
    /// Noise levels and the campaign seed (each run's seed derived from it).
    pub noise: Option<MeasurementNoise>,
    /// Keep each run's time history in its record (a Monte Carlo campaign
    /// keeps only the figures: a 100 s history is ~1 MB).
    pub keep_history: bool,
}

/// The flexible body a command's `--modal` flag asks for: the modal body with three bending modes
/// per plane, or the segment chain.
pub fn flexible_structure(modal: bool) -> Structure {
    if modal {
        Structure::Modal { modes_per_plane: models::sim::modal::MAX_MODES_PER_PLANE }
    } else {
        Structure::SegmentChain
    }
}

/// The plant as the tables and figures name it: `rigid`, `flexible` (the segment chain) or
/// `flexible, modal`.
pub fn plant_name(rigid: bool, modal: bool) -> &'static str {
    match (rigid, modal) {
        (true, _) => "rigid",
        (false, true) => "flexible, modal",
        (false, false) => "flexible",
    }
}

/// How a flown launcher is carried, for the tables' headers: the modal body's modes per plane
/// (`modes_per_plane` given), or the segments.
pub fn structure_detail(modes_per_plane: Option<usize>, segments: usize) -> String {
    match modes_per_plane {
        Some(n) => format!("{n} bending modes per plane"),
        None => format!("{segments} segment{}", if segments == 1 { "" } else { "s" }),
    }
}

impl CampaignSettings {
    /// [`plant_name`] of this campaign's plant.
    pub fn plant(&self) -> &'static str {
        plant_name(self.rigid, self.modes_per_plane_flown().is_some())
    }

    /// How the plant is carried, for the tables' headers: [`structure_detail`] of the flown
    /// structure.
    pub fn plant_detail(&self) -> String {
        structure_detail(self.modes_per_plane_flown(), self.segments_flown())
    }

    /// The modal body's bending modes per plane as flown; None for the segment chain (and the
    /// rigid body, one segment).
    pub fn modes_per_plane_flown(&self) -> Option<usize> {
        match self.structure_flown() {
            Structure::Modal { modes_per_plane } => Some(modes_per_plane),
            Structure::SegmentChain => None,
        }
    }

    /// The structure as flown: `structure`, or the one-segment chain when `rigid`.
    pub fn structure_flown(&self) -> Structure {
        if self.rigid {
            Structure::SegmentChain
        } else {
            self.structure
        }
    }

    /// The launcher's segments as flown: 1 for the rigid body and for the modal body (one
    /// reference body; its modes carry the bending).
    pub fn segments_flown(&self) -> usize {
        if self.rigid || matches!(self.structure, Structure::Modal { .. }) {
            1
        } else {
            self.segments
        }
    }

    /// The settings of the run of scenario `s`.
    pub fn run_settings(&self, s: &Scenario) -> RunSettings {
        RunSettings {
            t_start_s: self.t_start_s,
            t_end_s: self.t_end_s,
            step_s: self.step_s,
            launcher: LauncherConfig {
                segments: self.segments_flown(),
                structure: self.structure_flown(),
                bending_frequency_scale: s.bending_frequency_scale,
                bending_damping_scale: s.bending_damping_scale,
                ..LauncherConfig::default()
            },
            measurement_noise: self.noise.map(|n| MeasurementNoise {
                seed: s.noise_seed.unwrap_or_else(|| derive_seed(n.seed, &[u64::from(s.id)])),
                ..n
            }),
            ..RunSettings::default()
        }
    }
}

/// One run: how it ended, its figures of merit and indexes (none for a
/// failed run: a diverged run has no meaningful figures), its history.
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    pub scenario: u32,
    pub name: String,
    #[serde(flatten)]
    pub status: RunStatus,
    pub figures_of_merit: Option<FiguresOfMerit>,
    pub indexes: Option<Indexes>,
    #[serde(skip)]
    pub history: Vec<Sample>,
}

/// Fly every scenario with every autopilot: `result[a][s]` is the run of
/// scenario `s` with autopilot `a`.
pub fn fly_campaign(
    vehicle: &Vehicle,
    nominal: &Trajectory,
    autopilots: &[AutopilotPrototype],
    scenarios: &[Scenario],
    settings: &CampaignSettings,
    references: &IndexReferences,
) -> Result<Vec<Vec<RunRecord>>, SimError> {
    fly_campaign_with_progress(vehicle, nominal, autopilots, scenarios, settings, references, &|| {})
}

/// [`fly_campaign`], calling `run_done` (from the worker threads) as each run ends: the hook of a
/// progress bar.
pub fn fly_campaign_with_progress(
    vehicle: &Vehicle,
    nominal: &Trajectory,
    autopilots: &[AutopilotPrototype],
    scenarios: &[Scenario],
    settings: &CampaignSettings,
    references: &IndexReferences,
    run_done: &(dyn Fn() + Sync),
) -> Result<Vec<Vec<RunRecord>>, SimError> {
    let jobs: Vec<(usize, usize)> =
        (0..autopilots.len()).flat_map(|a| (0..scenarios.len()).map(move |s| (a, s))).collect();
    let slots: Vec<Mutex<Option<Result<RunRecord, SimError>>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    // the modal table depends on the vehicle and the structure only: one for every run
    let modal_table = Launcher::modal_table(vehicle, settings.structure_flown())?;
    let next = AtomicUsize::new(0);
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).clamp(1, jobs.len().max(1));
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::Relaxed);
                let Some(&(a, s)) = jobs.get(j) else { break };
                let record =
                    fly_one(vehicle, modal_table.clone(), nominal, &autopilots[a], &scenarios[s], settings, references);
                *slots[j].lock().expect("no panic while holding the slot") = Some(record);
                run_done();
            });
        }
    });
    let mut out: Vec<Vec<RunRecord>> = autopilots.iter().map(|_| Vec::with_capacity(scenarios.len())).collect();
    for (&(a, _), slot) in jobs.iter().zip(slots) {
        out[a].push(slot.into_inner().expect("slot").expect("every job ran")?);
    }
    Ok(out)
}

fn fly_one(
    vehicle: &Vehicle,
    modal_table: Option<Arc<ModalTable>>,
    nominal: &Trajectory,
    autopilot: &AutopilotPrototype,
    scenario: &Scenario,
    settings: &CampaignSettings,
    references: &IndexReferences,
) -> Result<RunRecord, SimError> {
    let mut ap = autopilot.instance();
    let run_settings = settings.run_settings(scenario);
    let res = run_sharing(vehicle, modal_table, nominal, scenario.environment(), ap.as_mut(), &run_settings)?;
    let (fom, idx) = match (&res.status, figures_of_merit(&res.history)) {
        (RunStatus::Ok, Some(f)) => (Some(f), Some(indexes(&f, references))),
        _ => (None, None),
    };
    Ok(RunRecord {
        scenario: scenario.id,
        name: scenario.name.clone(),
        status: res.status,
        figures_of_merit: fom,
        indexes: idx,
        history: if settings.keep_history { res.history } else { Vec::new() },
    })
}

/// Header of the measured columns of [`RunRecord::table_cells`].
pub const TABLE_HEADER: &str = "status | max TVC deg | consumption deg s | max ang err deg | final ang err deg | \
final traj err m | max q·α kPa deg | Consumption | Inaccuracy";

impl RunRecord {
    /// The measured cells of a markdown table row (columns of
    /// [`TABLE_HEADER`]); a failed run gives its time and cause.
    pub fn table_cells(&self) -> String {
        match (&self.status, &self.figures_of_merit, &self.indexes) {
            (RunStatus::Ok, Some(f), Some(i)) => {
                // Decimals per column of TABLE_HEADER (metrics::FIGURES).
                const DECIMALS: [usize; 8] = [3, 2, 3, 4, 1, 2, 3, 3];
                let cells: Vec<String> =
                    figure_values(f, i).iter().zip(DECIMALS).map(|(v, d)| format!("{v:.d$}")).collect();
                format!("ok | {}", cells.join(" | "))
            }
            (RunStatus::Failed { t_s, reason }, ..) => format!("failed at {t_s:.2} s: {reason} | | | | | | | |"),
            _ => "no samples | | | | | | | |".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table's columns are the figures every summary uses, in order.
    #[test]
    fn sim_table_header_lists_the_figures() {
        assert_eq!(TABLE_HEADER, format!("status | {}", super::super::metrics::FIGURES.join(" | ")));
    }

    /// A run's noise seed depends on the campaign seed and the scenario
    /// only (the same for every autopilot, different between runs); the
    /// launcher is one body when rigid and carries the scenario's bending.
    #[test]
    fn sim_campaign_run_settings_key_the_noise_by_run() {
        let all = Scenario::all_bundled().unwrap();
        let settings = |seed, rigid| CampaignSettings {
            t_start_s: 1.0,
            t_end_s: 2.0,
            rigid,
            segments: 20,
            structure: Structure::SegmentChain,
            step_s: 1e-3,
            noise: Some(MeasurementNoise::tactical(seed)),
            keep_history: true,
        };
        let seeds = |c: &CampaignSettings| -> Vec<u64> {
            all.iter().map(|s| c.run_settings(s).measurement_noise.unwrap().seed).collect()
        };
        let a = seeds(&settings(5, true));
        assert_eq!(a, seeds(&settings(5, false)));
        let mut distinct = a.clone();
        distinct.sort_unstable();
        distinct.dedup();
        assert_eq!(distinct.len(), all.len());
        assert!(a.iter().zip(seeds(&settings(6, true))).all(|(x, y)| *x != y));
        assert_eq!(settings(5, true).run_settings(&all[2]).launcher.segments, 1);
        let flex = settings(5, false).run_settings(&all[2]);
        assert_eq!((flex.launcher.segments, flex.launcher.bending_frequency_scale), (20, 0.85));
        let quiet = CampaignSettings { noise: None, ..settings(5, true) };
        assert!(quiet.run_settings(&all[0]).measurement_noise.is_none());
    }
}
