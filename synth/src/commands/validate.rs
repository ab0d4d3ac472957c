//! `synth validate`: the validation runs of paper section 5 (Table 5-1, and
//! run 8 of section 6) in the multibody simulator, with the modal gain table
//! or the NFLC autopilot in the loop: a markdown metrics table on stdout,
//! metrics.json (one object per run, "status" ok/failed with the reason),
//! a CSV time history and a six-panel figure (Figure 4-19) per run.

use std::fmt::Write as _;

use analysis::plot::{panels, Format};
use anyhow::Result;
use models::{Trajectory, Vehicle};
use serde::Serialize;
use std::sync::Mutex;
use synth::gains::GainSchedule;
use synth::nflc::{Nflc, NflcConfig};
use synth::progress::Progress;
use synth::sim::campaign::{flexible_structure, TABLE_HEADER};
use synth::sim::history::{six_panels, to_csv};
use synth::sim::monte_carlo::{
    dispersed_scenario, markdown as monte_carlo_markdown, run_seed, CampaignId, Dispersions, MonteCarloFile,
    MonteCarloRun, Shard,
};
use synth::sim::scenario::Scenario;
use synth::sim::{
    fly_campaign_with_progress, AutopilotPrototype, CampaignSettings, IndexReferences, MeasurementNoise,
    ModalAutopilot, RunRecord,
};

use crate::args::{AutopilotKind, Cli, ValidateArgs};
use crate::commands::{vehicle_and_trajectory, UsageError};
use crate::output::{announce, Staging};

#[derive(Debug, Serialize)]
struct MetricsFile {
    autopilot: String,
    rigid: bool,
    /// The flexible body as modes (`segments` then 1: its one reference body).
    modal: bool,
    /// The modal body's bending modes per plane; null for the segment chain and the rigid body.
    modes_per_plane: Option<usize>,
    segments: usize,
    rate_hz: f64,
    step_s: f64,
    drift_gain_rad_per_m_s: f64,
    t_start_s: f64,
    t_end_s: f64,
    references: IndexReferences,
    runs: Vec<RunRecord>,
}

fn usage(message: String) -> anyhow::Error {
    UsageError { message, hint: Some("see `synth validate --help`".into()) }.into()
}

fn validate(args: &ValidateArgs, range: (f64, f64)) -> Result<()> {
    if !(args.step_ms.is_finite() && (0.05..=10.0).contains(&args.step_ms)) {
        return Err(usage(format!("--step-ms {}: must be 0.05 to 10 ms", args.step_ms)));
    }
    let steps_per_period = 1000.0 / (args.rate_hz * args.step_ms);
    if !(args.rate_hz.is_finite() && args.rate_hz > 0.0)
        || steps_per_period < 1.0 - 1e-9
        || (steps_per_period - steps_per_period.round()).abs() > 1e-9
    {
        return Err(usage(format!(
            "--rate-hz {} with --step-ms {}: the flight-software period must be a whole number of integration \
             steps (e.g. 50 or 100 Hz with 1 ms)",
            args.rate_hz, args.step_ms
        )));
    }
    if !(args.t_start.is_finite()
        && args.t_end.is_finite()
        && args.t_start >= range.0
        && args.t_end <= range.1
        && args.t_end > args.t_start)
    {
        return Err(usage(format!(
            "--t-start {} --t-end {}: the run must lie in the vehicle data [{}, {}] s and end after it starts",
            args.t_start, args.t_end, range.0, range.1
        )));
    }
    if !(args.drift_gain.is_finite() && args.drift_gain.abs() <= 0.1) {
        return Err(usage(format!(
            "--drift-gain {}: must be finite, at most 0.1 rad/(m/s) in magnitude",
            args.drift_gain
        )));
    }
    if !(args.segments == 1 || (4..=400).contains(&args.segments)) {
        return Err(usage(format!(
            "--segments {}: must be 1 (rigid) or 4 to 400 (the chain must carry three bending modes per plane)",
            args.segments
        )));
    }
    if args.scenario.is_none()
        && !args.all
        && args.scenario_file.is_none()
        && args.monte_carlo.is_none()
        && args.replay.is_none()
    {
        return Err(usage("give --scenario N, --scenario-file FILE, --all, --monte-carlo N or --replay SEED".into()));
    }
    if let Some(n) = args.monte_carlo {
        if !(1..=1_000_000).contains(&n) {
            return Err(usage(format!("--monte-carlo {n}: must be 1 to 1000000 runs")));
        }
    }
    if let Some(s) = &args.shard {
        let shard = Shard::parse(s).map_err(usage)?;
        let n = args.monte_carlo.expect("clap: --shard requires --monte-carlo");
        if shard.m > n {
            return Err(usage(format!("--shard {s}: more shards than the {n} runs")));
        }
    }
    if args.autopilot == AutopilotKind::Rmc && args.gains.is_none() {
        return Err(usage("--autopilot rmc needs --gains FILE".into()));
    }
    Ok(())
}

/// The autopilot of the runs, and for `rmc` the identity of its gain table.
fn autopilot(args: &ValidateArgs, vehicle: &Vehicle, tr: &Trajectory) -> Result<(AutopilotPrototype, Option<String>)> {
    Ok(match (&args.gains, args.autopilot) {
        (Some(p), AutopilotKind::Rmc) => {
            let g = GainSchedule::from_file(p)?;
            let id = format!("{} (design {}, vehicle {})", g.name, g.provenance.design_hash, g.provenance.vehicle_hash);
            let mut rmc = ModalAutopilot::new(g, tr.clone(), args.rate_hz)?;
            rmc.drift_gain_rad_per_m_s = args.drift_gain;
            (AutopilotPrototype::Rmc(Box::new(rmc)), Some(id))
        }
        _ => (
            AutopilotPrototype::Nflc(Box::new(Nflc::new(NflcConfig {
                rate_hz: args.rate_hz,
                drift_gain_rad_per_m_s: args.drift_gain,
                ..NflcConfig::paper(vehicle.actuator.max_deflection_rad)
            }))),
            None,
        ),
    })
}

/// The launcher and time span of the arguments, with the noise and history policy given.
fn campaign_settings(args: &ValidateArgs, noise: Option<MeasurementNoise>, keep_history: bool) -> CampaignSettings {
    CampaignSettings {
        t_start_s: args.t_start,
        t_end_s: args.t_end,
        rigid: args.rigid,
        segments: args.segments,
        structure: flexible_structure(args.modal),
        step_s: args.step_ms * 1e-3,
        noise,
        keep_history,
    }
}

pub fn run(cli: &Cli, args: &ValidateArgs) -> Result<()> {
    let (vehicle, tr) = vehicle_and_trajectory(cli)?;
    validate(args, vehicle.time_range_s())?;
    if let Some(n) = args.monte_carlo {
        return monte_carlo(args, n, &vehicle, &tr);
    }
    // every input checked before any simulation
    let scenarios: Vec<Scenario> = if args.all {
        Scenario::all_bundled()?
    } else if let Some(n) = args.scenario {
        vec![Scenario::bundled(n).map_err(|e| usage(e.to_string()))?]
    } else if let Some(seed) = args.replay {
        vec![Scenario {
            name: format!("dispersed run, seed {seed}"),
            ..dispersed_scenario(&Dispersions::default(), 0, seed)
        }]
    } else {
        let p = args.scenario_file.as_ref().expect("checked");
        let text = std::fs::read_to_string(p).map_err(|e| usage(format!("{}: cannot read: {e}", p.display())))?;
        vec![Scenario::from_toml_str(&text, p)?]
    };
    let (autopilot, _) = autopilot(args, &vehicle, &tr)?;
    let autopilot_name = autopilot.name();
    let references = IndexReferences::default();
    // A replayed Monte Carlo run flies with its noise (its scenario carries the noise seed).
    let settings = campaign_settings(args, args.replay.map(MeasurementNoise::tactical), true);
    let progress = Mutex::new(Progress::new("validate", scenarios.len()));
    let records = fly_campaign_with_progress(&vehicle, &tr, &[autopilot], &scenarios, &settings, &references, &|| {
        progress.lock().expect("progress").tick()
    })?
    .pop()
    .expect("one autopilot");
    let mut stage = Staging::new(&args.out)?;
    for r in &records {
        let stem = format!("run{}", r.scenario);
        stage.write(&format!("{stem}.csv"), to_csv(&r.history).as_bytes())?;
        if r.history.len() >= 2 {
            let title = format!("Run {}: {} ({})", r.scenario, r.name, settings.plant());
            for (ext, format) in [("png", Format::Png), ("svg", Format::Svg)] {
                let p = stage.path(&format!("{stem}.{ext}"));
                panels(&p, format, &title, 3, 2, &six_panels(&r.history))?;
            }
        }
    }
    let metrics = MetricsFile {
        autopilot: autopilot_name.into(),
        rigid: args.rigid,
        modal: args.modal,
        modes_per_plane: settings.modes_per_plane_flown(),
        segments: settings.segments_flown(),
        rate_hz: args.rate_hz,
        step_s: settings.step_s,
        drift_gain_rad_per_m_s: args.drift_gain,
        t_start_s: args.t_start,
        t_end_s: args.t_end,
        references,
        runs: records,
    };
    let table = markdown(&metrics.runs);
    stage.write_json("metrics.json", &metrics)?;
    stage.write("metrics.md", table.as_bytes())?;
    let written = stage.commit()?;
    print!("{table}");
    announce(&written);
    Ok(())
}

fn markdown(runs: &[RunRecord]) -> String {
    let mut s = format!("| run | scenario | {TABLE_HEADER} |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in runs {
        let _ = writeln!(s, "| {} | {} | {} |", r.scenario, r.name, r.table_cells());
    }
    s
}

/// `--monte-carlo N [--shard K/M]`: the dispersed runs of the campaign (or of its shard), with
/// IMU noise; montecarlo.json, and for a whole campaign montecarlo.md with the statistics.
fn monte_carlo(args: &ValidateArgs, runs: usize, vehicle: &Vehicle, tr: &Trajectory) -> Result<()> {
    let shard = args.shard.as_deref().map(Shard::parse).transpose().map_err(usage)?;
    let dispersions = Dispersions::default();
    let indices: Vec<usize> = shard.map_or_else(|| (0..runs).collect(), |s| s.indices(runs));
    let seeds: Vec<u64> = indices.iter().map(|&i| run_seed(args.seed, i)).collect();
    let scenarios: Vec<Scenario> =
        indices.iter().zip(&seeds).map(|(&i, &s)| dispersed_scenario(&dispersions, i, s)).collect();
    let (autopilot, gains) = autopilot(args, vehicle, tr)?;
    let noise = MeasurementNoise::tactical(args.seed);
    let references = IndexReferences::default();
    let settings = campaign_settings(args, Some(noise), false);
    let campaign = CampaignId {
        runs,
        seed: args.seed,
        autopilot: autopilot.name().into(),
        gains,
        rigid: args.rigid,
        modal: args.modal,
        segments: settings.segments_flown(),
        rate_hz: args.rate_hz,
        step_s: settings.step_s,
        drift_gain_rad_per_m_s: args.drift_gain,
        t_start_s: args.t_start,
        t_end_s: args.t_end,
        references,
        dispersions,
        noise,
    };
    let progress = Mutex::new(Progress::new("monte carlo", scenarios.len()));
    let records = fly_campaign_with_progress(vehicle, tr, &[autopilot], &scenarios, &settings, &references, &|| {
        progress.lock().expect("progress").tick()
    })?
    .pop()
    .expect("one autopilot");
    let flown: Vec<MonteCarloRun> = indices
        .into_iter()
        .zip(seeds)
        .zip(scenarios)
        .zip(records)
        .map(|(((i, seed), scenario), record)| MonteCarloRun::from_record(i, seed, scenario, record))
        .collect();
    let file = MonteCarloFile::new(campaign, shard, flown);
    let mut stage = Staging::new(&args.out)?;
    stage.write_json("montecarlo.json", &file)?;
    let summary = match (&file.statistics, shard) {
        (Some(stats), _) => {
            let table = monte_carlo_markdown(stats);
            stage.write("montecarlo.md", table.as_bytes())?;
            table
        }
        (None, Some(s)) => format!(
            "shard {}/{}: {} of the {runs} runs flown; combine the shards with `synth merge`\n",
            s.k,
            s.m,
            file.runs.len()
        ),
        (None, None) => unreachable!("a whole campaign has statistics"),
    };
    let written = stage.commit()?;
    print!("{summary}");
    announce(&written);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use synth::sim::{indexes, FiguresOfMerit, RunStatus};

    /// What `synth validate` writes is what `synth report --validation` reads.
    #[test]
    fn metrics_file_reads_back_in_the_report() {
        let fom = FiguresOfMerit {
            max_deflection_deg: 1.5,
            consumption_deg_s: 20.0,
            max_angular_error_deg: 0.3,
            final_angular_error_deg: 0.01,
            final_trajectory_error_m: 12.0,
            max_qalpha_kpa_deg: 80.0,
        };
        let references = IndexReferences::default();
        let metrics = MetricsFile {
            autopilot: "rmc".into(),
            rigid: false,
            modal: true,
            modes_per_plane: Some(2),
            segments: 20,
            rate_hz: 50.0,
            step_s: 1e-3,
            drift_gain_rad_per_m_s: 0.0,
            t_start_s: 1.0,
            t_end_s: 100.0,
            references,
            runs: vec![
                RunRecord {
                    scenario: 0,
                    name: "nominal".into(),
                    status: RunStatus::Ok,
                    figures_of_merit: Some(fom),
                    indexes: Some(indexes(&fom, &references)),
                    history: Vec::new(),
                },
                RunRecord {
                    scenario: 3,
                    name: "gust".into(),
                    status: RunStatus::Failed { t_s: 42.5, reason: "attitude error beyond 20 deg".into() },
                    figures_of_merit: None,
                    indexes: None,
                    history: Vec::new(),
                },
            ],
        };
        let v: serde_json::Value = serde_json::from_str(&serde_json::to_string_pretty(&metrics).unwrap()).unwrap();
        let r = synth::report::inputs::validation_from_value(std::path::Path::new("metrics.json"), &v).unwrap();
        assert_eq!((r.segments, r.rigid, r.t_end_s), (20, false, 100.0));
        assert_eq!((r.modal, r.modes_per_plane), (true, Some(2)));
        assert_eq!(r.runs[0].figures_of_merit, Some(fom));
        assert_eq!(r.runs[0].indexes, Some(indexes(&fom, &references)));
        assert_eq!(r.runs[1].status, metrics.runs[1].status);
        assert_eq!(r.runs[1].figures_of_merit, None);
    }
}
