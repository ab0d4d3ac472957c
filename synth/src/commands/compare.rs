//! `synth compare`: robust modal control against the feedback-linearising
//! autopilot (paper section 5.2 and 6) through runs 0 to 7 of Table 5-1 and
//! run 8 (run 7 with an amplified roll torque), in the multibody simulator,
//! with the IMU noise of one seed: the table of figures of merit and the
//! indexes of Eq. 5-1 per run and autopilot (compare.md, compare.json), the
//! Inaccuracy-versus-Consumption map (Figure 5-2) and the six-panel figures
//! of run 8 for each autopilot (Figure 6-1).

use std::fmt::Write as _;

use analysis::plot::{labelled_scatter, panels, Format};
use anyhow::Result;
use serde::Serialize;
use synth::gains::GainSchedule;
use synth::nflc::{Nflc, NflcConfig};
use synth::sim::campaign::{flexible_structure, TABLE_HEADER};
use synth::sim::history::{six_panels, to_csv};
use synth::sim::ivc_map::{ivc_series, IvcSeries};
use synth::sim::{
    fly_campaign, AutopilotPrototype, CampaignSettings, IndexReferences, MeasurementNoise, ModalAutopilot, RunRecord,
    Scenario,
};

use crate::args::{Cli, CompareArgs};
use crate::commands::{vehicle_and_trajectory, UsageError};
use crate::output::{announce, Staging};

/// Flight-software rate of both autopilots, Hz (as `synth validate`).
const RATE_HZ: f64 = 50.0;
/// Start of the runs, s (as `synth validate`).
const T_START_S: f64 = 1.0;
/// Segments of the flexible launcher (as `synth validate`).
const FLEX_SEGMENTS: usize = 20;
/// The run of Figure 6-1.
const AMPLIFIED_TORQUE_RUN: u32 = 8;

#[derive(Debug, Serialize)]
struct AutopilotRuns {
    autopilot: String,
    runs: Vec<RunRecord>,
}

#[derive(Debug, Serialize)]
struct CompareFile {
    /// The plant's name ([`synth::sim::campaign::plant_name`]); the three keys after it say the
    /// same for a program, as in `synth validate`'s metrics.json.
    plant: &'static str,
    rigid: bool,
    /// The flexible body as modes (`segments` then 1: its one reference body).
    modal: bool,
    /// The modal body's bending modes per plane; null for the segment chain and the rigid body.
    modes_per_plane: Option<usize>,
    segments: usize,
    rate_hz: f64,
    t_start_s: f64,
    t_end_s: f64,
    gains: String,
    /// The noise levels and the campaign seed; null without noise.
    measurement_noise: Option<MeasurementNoise>,
    references: IndexReferences,
    autopilots: Vec<AutopilotRuns>,
    ivc_map: Vec<IvcSeries>,
}

fn usage(message: String) -> anyhow::Error {
    UsageError { message, hint: Some("see `synth compare --help`".into()) }.into()
}

pub fn run(cli: &Cli, args: &CompareArgs) -> Result<()> {
    let (vehicle, tr) = vehicle_and_trajectory(cli)?;
    let (_, t_max) = vehicle.time_range_s();
    if !(args.t_end.is_finite() && args.t_end > T_START_S + 1.0 && args.t_end <= t_max) {
        return Err(usage(format!(
            "--t-end {}: the runs start at {T_START_S} s; the end must lie in ({}, {t_max}] s (the vehicle data)",
            args.t_end,
            T_START_S + 1.0
        )));
    }
    // every input checked before any simulation
    let gains = GainSchedule::from_file(&args.gains)?;
    let rmc = ModalAutopilot::new(gains, tr.clone(), RATE_HZ)?;
    let nflc = Nflc::new(NflcConfig { rate_hz: RATE_HZ, ..NflcConfig::paper(vehicle.actuator.max_deflection_rad) });
    let autopilots = [AutopilotPrototype::Rmc(Box::new(rmc)), AutopilotPrototype::Nflc(Box::new(nflc))];
    let scenarios = Scenario::all_bundled()?;
    let settings = CampaignSettings {
        t_start_s: T_START_S,
        t_end_s: args.t_end,
        rigid: !(args.flex || args.modal),
        segments: FLEX_SEGMENTS,
        structure: flexible_structure(args.modal),
        step_s: synth::sim::run::DEFAULT_STEP_S,
        noise: (!args.no_noise).then(|| MeasurementNoise::tactical(args.seed)),
        keep_history: true,
    };
    let references = IndexReferences::default();
    let flown = fly_campaign(&vehicle, &tr, &autopilots, &scenarios, &settings, &references)?;
    let plant = settings.plant();

    let mut stage = Staging::new(&args.out)?;
    let map: Vec<IvcSeries> = autopilots.iter().zip(&flown).map(|(a, runs)| ivc_series(a.name(), runs)).collect();
    let title = format!("Inaccuracy vs Consumption, runs 0 to 8 ({plant} launcher)");
    let series: Vec<_> = map.iter().map(IvcSeries::scatter).collect();
    if series.iter().any(|s| !s.points.is_empty()) {
        for (ext, format) in [("png", Format::Png), ("svg", Format::Svg)] {
            let p = stage.path(&format!("ivc_map.{ext}"));
            labelled_scatter(&p, format, &title, "Consumption", "Inaccuracy", &series)?;
        }
    }
    for (a, runs) in autopilots.iter().zip(&flown) {
        let Some(r) = runs.iter().find(|r| r.scenario == AMPLIFIED_TORQUE_RUN) else { continue };
        let stem = format!("run{}_{}", r.scenario, a.name());
        stage.write(&format!("{stem}.csv"), to_csv(&r.history).as_bytes())?;
        if r.history.len() >= 2 {
            let title = format!("{} – run {}: {} ({plant})", a.name().to_uppercase(), r.scenario, r.name);
            for (ext, format) in [("png", Format::Png), ("svg", Format::Svg)] {
                let p = stage.path(&format!("{stem}.{ext}"));
                panels(&p, format, &title, 3, 2, &six_panels(&r.history))?;
            }
        }
    }
    let file = CompareFile {
        plant,
        rigid: settings.rigid,
        modal: settings.modes_per_plane_flown().is_some(),
        modes_per_plane: settings.modes_per_plane_flown(),
        segments: settings.segments_flown(),
        rate_hz: RATE_HZ,
        t_start_s: T_START_S,
        t_end_s: args.t_end,
        gains: args.gains.display().to_string(),
        measurement_noise: settings.noise,
        references,
        autopilots: autopilots
            .iter()
            .zip(flown)
            .map(|(a, runs)| AutopilotRuns { autopilot: a.name().into(), runs })
            .collect(),
        ivc_map: map,
    };
    let table = markdown(&file, &settings.plant_detail());
    stage.write_json("compare.json", &file)?;
    stage.write("compare.md", table.as_bytes())?;
    let written = stage.commit()?;
    print!("{table}");
    announce(&written);
    Ok(())
}

/// The table, one row per run and autopilot (runs in order, RMC then NFLC).
/// `plant_detail`: [`CampaignSettings::plant_detail`] of the campaign flown.
fn markdown(f: &CompareFile, plant_detail: &str) -> String {
    let mut s = format!(
        "Plant: {} launcher ({plant_detail}), runs {} to {} s, flight software at {} Hz; measurement noise: {}.\n\n",
        f.plant,
        f.t_start_s,
        f.t_end_s,
        f.rate_hz,
        match &f.measurement_noise {
            Some(n) => format!(
                "seed {}, gyro ARW {} deg/√h, bias {} deg/h, attitude {} deg, velocity {} m/s (1σ)",
                n.seed, n.gyro_arw_deg_rt_h, n.gyro_bias_deg_h, n.attitude_deg, n.velocity_m_s
            ),
            None => "none".into(),
        }
    );
    let _ = writeln!(s, "| run | scenario | autopilot | {TABLE_HEADER} |");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let runs = f.autopilots.first().map_or(0, |a| a.runs.len());
    for i in 0..runs {
        for a in &f.autopilots {
            let r = &a.runs[i];
            let _ =
                writeln!(s, "| {} | {} | {} | {} |", r.scenario, r.name, a.autopilot.to_uppercase(), r.table_cells());
        }
    }
    s
}
