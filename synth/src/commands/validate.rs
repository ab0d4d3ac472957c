//! `synth validate`: the validation runs of paper section 5 (Table 5-1, and
//! run 8 of section 6) in the multibody simulator, with the modal gain table
//! or the NFLC autopilot in the loop: a markdown metrics table on stdout,
//! metrics.json (one object per run, "status" ok/failed with the reason),
//! a CSV time history and a six-panel figure (Figure 4-19) per run.

use std::fmt::Write as _;

use analysis::plot::{panels, Format, LineSeries, Panel};
use anyhow::Result;
use models::sim::LauncherConfig;
use serde::Serialize;
use synth::autopilot::Autopilot;
use synth::gains::GainSchedule;
use synth::nflc::{Nflc, NflcConfig};
use synth::sim::scenario::Scenario;
use synth::sim::{
    figures_of_merit, indexes, run as fly, FiguresOfMerit, IndexReferences, Indexes, ModalAutopilot, RunSettings,
    RunStatus, Sample,
};

use crate::args::{AutopilotKind, Cli, ValidateArgs};
use crate::commands::{vehicle_and_trajectory, UsageError};
use crate::output::Staging;

/// CSV columns of run<N>.csv (docs/cli.md).
pub const COLUMNS: &str =
    "t_s,theta_err_deg,psi_err_deg,phi_deg,p_deg_s,traj_err_pitch_m,traj_err_yaw_m,alpha_deg,beta_deg,\
qalpha_kpa_deg,delta_deg,eps_deg,consumption_deg_s";

#[derive(Debug, Serialize)]
struct RunRecord {
    scenario: u32,
    name: String,
    #[serde(flatten)]
    status: RunStatus,
    figures_of_merit: Option<FiguresOfMerit>,
    indexes: Option<Indexes>,
}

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
    let gains = match (&args.gains, args.autopilot) {
        (Some(p), AutopilotKind::Rmc) => {
            let g = GainSchedule::from_file(p)?;
            ModalAutopilot::new(g.clone(), tr.clone(), args.rate_hz)?;
            Some(g)
        }
        _ => None,
    };
    let references = IndexReferences::default();
    let make_autopilot = || -> Box<dyn Autopilot + Send> {
        match &gains {
            Some(g) => Box::new(ModalAutopilot::new(g.clone(), tr.clone(), args.rate_hz).expect("checked above")),
            None => Box::new(Nflc::new(NflcConfig {
                rate_hz: args.rate_hz,
                ..NflcConfig::paper(vehicle.actuator.max_deflection_rad)
            })),
        }
    };
    let settings_of = |s: &Scenario| RunSettings {
        t_start_s: args.t_start,
        t_end_s: args.t_end,
        launcher: LauncherConfig {
            segments: if args.rigid { 1 } else { args.segments },
            bending_frequency_scale: s.bending_frequency_scale,
            bending_damping_scale: s.bending_damping_scale,
            ..LauncherConfig::default()
        },
        ..RunSettings::default()
    };
    // the runs in parallel, one per core
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).max(1);
    // one step per run, ticked by whichever thread finishes it
    let progress = std::sync::Mutex::new(synth::progress::Progress::new("validation runs", scenarios.len()));
    let mut results = Vec::new();
    for chunk in scenarios.chunks(cores) {
        let out: Vec<_> = std::thread::scope(|sc| {
            let handles: Vec<_> = chunk
                .iter()
                .map(|s| {
                    let mut ap = make_autopilot();
                    let settings = settings_of(s);
                    let (vehicle, tr, progress) = (&vehicle, &tr, &progress);
                    sc.spawn(move || {
                        let result = fly(vehicle, tr, s.environment(), ap.as_mut(), &settings);
                        progress.lock().unwrap_or_else(std::sync::PoisonError::into_inner).tick();
                        result
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().expect("run thread")).collect()
        });
        results.extend(out);
    }
    let mut stage = Staging::new(&args.out)?;
    let mut records = Vec::new();
    for (s, res) in scenarios.iter().zip(results) {
        let res = res?;
        let fom = figures_of_merit(&res.history);
        let (fom, idx) = match (&res.status, fom) {
            (RunStatus::Ok, Some(f)) => (Some(f), Some(indexes(&f, &references))),
            _ => (None, None),
        };
        let stem = format!("run{}", s.id);
        stage.write(&format!("{stem}.csv"), to_csv(&res.history).as_bytes())?;
        if res.history.len() >= 2 {
            let title = format!("Run {}: {} ({})", s.id, s.name, if args.rigid { "rigid" } else { "flexible" });
            for (ext, format) in [("png", Format::Png), ("svg", Format::Svg)] {
                let p = stage.path(&format!("{stem}.{ext}"));
                panels(&p, format, &title, 3, 2, &figure(&res.history))?;
            }
        }
        records.push(RunRecord {
            scenario: s.id,
            name: s.name.clone(),
            status: res.status,
            figures_of_merit: fom,
            indexes: idx,
        });
    }
    let metrics = MetricsFile {
        autopilot: match args.autopilot {
            AutopilotKind::Rmc => "rmc".into(),
            AutopilotKind::Nflc => "nflc".into(),
        },
        rigid: args.rigid,
        segments: if args.rigid { 1 } else { args.segments },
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
    let mut s = String::from(
        "| run | scenario | status | max TVC deg | consumption deg s | max ang err deg | final ang err deg | final traj err m | max q·α kPa deg | Consumption | Inaccuracy |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        match (&r.status, &r.figures_of_merit, &r.indexes) {
            (RunStatus::Ok, Some(f), Some(i)) => {
                let _ = writeln!(
                    s,
                    "| {} | {} | ok | {:.3} | {:.2} | {:.3} | {:.4} | {:.1} | {:.2} | {:.3} | {:.3} |",
                    r.scenario,
                    r.name,
                    f.max_deflection_deg,
                    f.consumption_deg_s,
                    f.max_angular_error_deg,
                    f.final_angular_error_deg,
                    f.final_trajectory_error_m,
                    f.max_qalpha_kpa_deg,
                    i.consumption,
                    i.inaccuracy
                );
            }
            (RunStatus::Failed { t_s, reason }, ..) => {
                let _ = writeln!(s, "| {} | {} | failed at {t_s:.2} s: {reason} | | | | | | | | |", r.scenario, r.name);
            }
            _ => {
                let _ = writeln!(s, "| {} | {} | no samples | | | | | | | | |", r.scenario, r.name);
            }
        }
    }
    s
}

fn to_csv(h: &[Sample]) -> String {
    let mut s = String::from(COLUMNS);
    s.push('\n');
    for x in h {
        let _ = writeln!(
            s,
            "{:.3},{:.6},{:.6},{:.4},{:.5},{:.3},{:.3},{:.5},{:.5},{:.4},{:.6},{:.6},{:.5}",
            x.t_s,
            x.theta_err_deg,
            x.psi_err_deg,
            x.phi_deg,
            x.p_deg_s,
            x.traj_err_pitch_m,
            x.traj_err_yaw_m,
            x.alpha_deg,
            x.beta_deg,
            x.qalpha_kpa_deg,
            x.delta_deg,
            x.eps_deg,
            x.consumption_deg_s
        );
    }
    s
}

/// The six panels of Figure 4-19.
fn figure(h: &[Sample]) -> Vec<Panel> {
    let t: Vec<f64> = h.iter().map(|s| s.t_s).collect();
    let series = |label: &str, f: &dyn Fn(&Sample) -> f64| LineSeries {
        label: label.into(),
        x: t.clone(),
        y: h.iter().map(f).collect(),
    };
    let panel = |title: &str, y_label: &str, series: Vec<LineSeries>| Panel {
        title: title.into(),
        x_label: "Time [s]".into(),
        y_label: y_label.into(),
        series,
    };
    vec![
        panel(
            "LV angular error",
            "deg",
            vec![series("pitch", &|s| s.theta_err_deg), series("yaw", &|s| s.psi_err_deg)],
        ),
        panel(
            "LV trajectory error",
            "m",
            vec![series("pitch plane", &|s| s.traj_err_pitch_m), series("yaw (Y_I)", &|s| s.traj_err_yaw_m)],
        ),
        panel("Angle of attack", "deg", vec![series("alpha", &|s| s.alpha_deg), series("beta", &|s| s.beta_deg)]),
        panel("q·alpha", "kPa deg", vec![series("q alpha", &|s| s.qalpha_kpa_deg)]),
        panel("TVC deflection", "deg", vec![series("delta", &|s| s.delta_deg), series("eps", &|s| s.eps_deg)]),
        panel("TVC consumption", "deg s", vec![series("int |delta|+|eps|", &|s| s.consumption_deg_s)]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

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
            segments: 20,
            rate_hz: 50.0,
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
                },
                RunRecord {
                    scenario: 3,
                    name: "gust".into(),
                    status: RunStatus::Failed { t_s: 42.5, reason: "attitude error beyond 20 deg".into() },
                    figures_of_merit: None,
                    indexes: None,
                },
            ],
        };
        let v: serde_json::Value = serde_json::from_str(&serde_json::to_string_pretty(&metrics).unwrap()).unwrap();
        let r = synth::report::inputs::validation_from_value(std::path::Path::new("metrics.json"), &v).unwrap();
        assert_eq!((r.segments, r.rigid, r.t_end_s), (20, false, 100.0));
        assert_eq!(r.runs[0].figures_of_merit, Some(fom));
        assert_eq!(r.runs[0].indexes, Some(indexes(&fom, &references)));
        assert_eq!(r.runs[1].status, metrics.runs[1].status);
        assert_eq!(r.runs[1].figures_of_merit, None);
    }
}
