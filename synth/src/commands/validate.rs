//! `synth validate`: the validation runs of paper section 5 (Table 5-1, and
//! run 8 of section 6) in the multibody simulator, with the modal gain table
//! or the NFLC autopilot in the loop: a markdown metrics table on stdout,
//! metrics.json (one object per run, "status" ok/failed with the reason),
//! a CSV time history and a six-panel figure (Figure 4-19) per run.

use std::fmt::Write as _;

use analysis::plot::{panels, Format};
use anyhow::Result;
use serde::Serialize;
use synth::gains::GainSchedule;
use synth::nflc::{Nflc, NflcConfig};
use synth::sim::campaign::TABLE_HEADER;
use synth::sim::history::{six_panels, to_csv};
use synth::sim::scenario::Scenario;
use synth::sim::{fly_campaign, AutopilotPrototype, CampaignSettings, IndexReferences, ModalAutopilot, RunRecord};

use crate::args::{AutopilotKind, Cli, ValidateArgs};
use crate::commands::{vehicle_and_trajectory, UsageError};
use crate::output::Staging;

#[derive(Debug, Serialize)]
struct MetricsFile {
    autopilot: String,
    rigid: bool,
    segments: usize,
    rate_hz: f64,
    t_start_s: f64,
    t_end_s: f64,
    references: IndexReferences,
    runs: Vec<RunRecord>,
}

fn usage(message: String) -> anyhow::Error {
    UsageError { message, hint: Some("see `synth validate --help`".into()) }.into()
}

fn validate(args: &ValidateArgs, range: (f64, f64)) -> Result<()> {
    if !(args.rate_hz.is_finite() && args.rate_hz > 0.0)
        || ((2000.0 / args.rate_hz) - (2000.0 / args.rate_hz).round()).abs() > 1e-9
    {
        return Err(usage(format!(
            "--rate-hz {}: must divide the 2 kHz integration rate (e.g. 50, 100)",
            args.rate_hz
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
    if !(1..=400).contains(&args.segments) {
        return Err(usage(format!("--segments {}: must be 1 to 400", args.segments)));
    }
    if args.scenario.is_none() && !args.all && args.scenario_file.is_none() {
        return Err(usage("give --scenario N, --scenario-file FILE or --all".into()));
    }
    if args.autopilot == AutopilotKind::Rmc && args.gains.is_none() {
        return Err(usage("--autopilot rmc needs --gains FILE".into()));
    }
    Ok(())
}

pub fn run(cli: &Cli, args: &ValidateArgs) -> Result<()> {
    let (vehicle, tr) = vehicle_and_trajectory(cli)?;
    validate(args, vehicle.time_range_s())?;
    // every input checked before any simulation
    let scenarios: Vec<Scenario> = if args.all {
        Scenario::all_bundled()?
    } else if let Some(n) = args.scenario {
        vec![Scenario::bundled(n).map_err(|e| usage(e.to_string()))?]
    } else {
        let p = args.scenario_file.as_ref().expect("checked");
        let text = std::fs::read_to_string(p).map_err(|e| usage(format!("{}: cannot read: {e}", p.display())))?;
        vec![Scenario::from_toml_str(&text, p)?]
    };
    let autopilot = match (&args.gains, args.autopilot) {
        (Some(p), AutopilotKind::Rmc) => {
            let g = GainSchedule::from_file(p)?;
            AutopilotPrototype::Rmc(Box::new(ModalAutopilot::new(g, tr.clone(), args.rate_hz)?))
        }
        _ => AutopilotPrototype::Nflc(Box::new(Nflc::new(NflcConfig {
            rate_hz: args.rate_hz,
            ..NflcConfig::paper(vehicle.actuator.max_deflection_rad)
        }))),
    };
    let references = IndexReferences::default();
    let settings = CampaignSettings {
        t_start_s: args.t_start,
        t_end_s: args.t_end,
        rigid: args.rigid,
        segments: args.segments,
        noise: None,
    };
    let records =
        fly_campaign(&vehicle, &tr, &[autopilot], &scenarios, &settings, &references)?.pop().expect("one autopilot");
    let mut stage = Staging::new(&args.out)?;
    for r in &records {
        let stem = format!("run{}", r.scenario);
        stage.write(&format!("{stem}.csv"), to_csv(&r.history).as_bytes())?;
        if r.history.len() >= 2 {
            let title = format!("Run {}: {} ({})", r.scenario, r.name, if args.rigid { "rigid" } else { "flexible" });
            for (ext, format) in [("png", Format::Png), ("svg", Format::Svg)] {
                let p = stage.path(&format!("{stem}.{ext}"));
                panels(&p, format, &title, 3, 2, &six_panels(&r.history))?;
            }
        }
    }
    let metrics = MetricsFile {
        autopilot: match args.autopilot {
            AutopilotKind::Rmc => "rmc".into(),
            AutopilotKind::Nflc => "nflc".into(),
        },
        rigid: args.rigid,
        segments: settings.segments_flown(),
        rate_hz: args.rate_hz,
        t_start_s: args.t_start,
        t_end_s: args.t_end,
        references,
        runs: records,
    };
    let table = markdown(&metrics.runs);
    stage.write("metrics.json", (serde_json::to_string_pretty(&metrics)? + "\n").as_bytes())?;
    stage.write("metrics.md", table.as_bytes())?;
    let written = stage.commit()?;
    print!("{table}");
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn markdown(runs: &[RunRecord]) -> String {
    let mut s = format!("| run | scenario | {TABLE_HEADER} |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in runs {
        let _ = writeln!(s, "| {} | {} | {} |", r.scenario, r.name, r.table_cells());
    }
    s
}
