//! `synth nflc`: the feedback-linearising autopilot (section 4.1) flown in
//! NOLILA3D, the nominal run (Figure 4-1) and the roll-torque run (Figure
//! 4-2): CSV time histories, figures and a metrics JSON.

use std::fmt::Write as _;

use analysis::plot::{panels, Format, LineSeries, Panel};
use anyhow::Result;
use serde::Serialize;
use synth::nflc::{simulate, FilterConfig, Nflc, NflcConfig, Sample, SimConfig, SimResult};
use synth::sim::history::{six_panels, to_csv as history_csv};
use synth::sim::{fly_campaign, AutopilotPrototype, CampaignSettings, IndexReferences, RunRecord, Scenario};

use crate::args::{Cli, NflcArgs};
use crate::commands::{vehicle_and_trajectory, UsageError};
use crate::output::{announce, Staging};

/// Integration step of the runs, s (the autopilot rate must divide 1/DT).
const DT_S: f64 = 1e-3;

/// CSV columns of nominal.csv and roll_torque.csv (docs/cli.md).
pub const COLUMNS: &str = "t_s,theta_ref_deg,theta_err_deg,psi_err_deg,phi_deg,p_deg_s,alpha_deg,beta_deg,\
delta_c_deg,eps_c_deg,delta_deg,eps_deg";

/// The figures of merit of one run.
#[derive(Debug, Serialize)]
pub struct RunMetrics {
    pub max_deflection_deg: f64,
    pub max_attitude_error_deg: f64,
    pub final_attitude_error_deg: f64,
    pub final_theta_error_deg: f64,
    pub final_psi_error_deg: f64,
    pub max_incidence_deg: f64,
    pub final_roll_rate_deg_s: f64,
    pub saturated_samples: usize,
    pub autopilot_samples: usize,
}

#[derive(Debug, Serialize)]
struct MetricsFile {
    t0_s: f64,
    duration_s: f64,
    p0_deg_s: f64,
    roll_torque_n_m: f64,
    rate_hz: f64,
    refrozen_every_s: Option<f64>,
    flexible: bool,
    filter: Option<[f64; 2]>,
    drift_gain_rad_per_m_s: f64,
    nominal: RunMetrics,
    roll_torque: RunMetrics,
    /// Figure 4-4: scenario 0 in the multibody simulator, from 1 s to --sim-t-end.
    validation: RunRecord,
}

fn usage(message: String, hint: &str) -> anyhow::Error {
    UsageError { message, hint: Some(hint.into()) }.into()
}

/// Start of the simulator run, s (as `synth validate`'s default).
const SIM_T_START_S: f64 = 1.0;

fn validate(args: &NflcArgs, data_range_s: (f64, f64)) -> Result<()> {
    let positive = [
        ("--duration", args.duration),
        ("--rate-hz", args.rate_hz),
        ("--filter-omega", args.filter_omega),
        ("--filter-zeta", args.filter_zeta),
    ];
    for (name, value) in positive {
        if !(value.is_finite() && value > 0.0) {
            return Err(usage(format!("{name} {value}: must be a finite positive number"), "see `synth nflc --help`"));
        }
    }
    for (name, value) in [
        ("--t", args.t_s),
        ("--p0", args.p0_deg_s),
        ("--roll-torque", args.roll_torque),
        ("--drift-gain", args.drift_gain),
    ] {
        if !value.is_finite() {
            return Err(usage(format!("{name} {value}: must be a finite number"), "see `synth nflc --help`"));
        }
    }
    let hold = 1.0 / (args.rate_hz * DT_S);
    if (hold - hold.round()).abs() > 1e-9 {
        return Err(usage(
            format!("--rate-hz {}: the autopilot period must be a whole number of 1 ms steps", args.rate_hz),
            "give a divisor of 1000, e.g. 50, 100, 200",
        ));
    }
    let (lo, hi) = data_range_s;
    if !(args.sim_t_end.is_finite() && args.sim_t_end > SIM_T_START_S && args.sim_t_end <= hi) {
        return Err(usage(
            format!("--sim-t-end {}: must lie in ({SIM_T_START_S}, {hi}] s", args.sim_t_end),
            "the simulator run starts at 1 s and ends within the vehicle data",
        ));
    }
    if args.t_s < lo || args.t_s + args.duration > hi {
        return Err(usage(
            format!(
                "--t {} --duration {}: the run [{}, {}] s leaves the vehicle data",
                args.t_s,
                args.duration,
                args.t_s,
                args.t_s + args.duration
            ),
            &format!("runs must lie in [{lo}, {hi}] s"),
        ));
    }
    Ok(())
}

pub fn run(cli: &Cli, args: &NflcArgs) -> Result<()> {
    let (vehicle, tr) = vehicle_and_trajectory(cli)?;
    validate(args, vehicle.time_range_s())?;
    let filter = args.filter.then_some(FilterConfig { omega_rad_s: args.filter_omega, zeta: args.filter_zeta });
    let config = NflcConfig {
        rate_hz: args.rate_hz,
        filter,
        drift_gain_rad_per_m_s: args.drift_gain,
        ..NflcConfig::paper(vehicle.actuator.max_deflection_rad)
    };
    let base = SimConfig {
        t0_s: args.t_s,
        duration_s: args.duration,
        dt_s: DT_S,
        p0_deg_s: args.p0_deg_s,
        roll_torque_n_m: None,
        flexible: args.flex,
        refreeze_s: (!args.frozen).then_some(1.0),
        step: None,
        record_dt_s: 0.02,
    };
    let fly = |cfg: &SimConfig| -> Result<(SimResult, usize)> {
        let mut ap = Nflc::new(config);
        let res = simulate(&vehicle, &tr, cfg, &mut ap)?;
        Ok((res, ap.saturated_samples))
    };
    let (nominal, sat_n) = fly(&base)?;
    let torque_cfg = SimConfig { roll_torque_n_m: Some(args.roll_torque), ..base.clone() };
    let (torque, sat_t) = fly(&torque_cfg)?;
    // Figure 4-4: the nominal validation run in the high-fidelity simulator, through the same
    // Autopilot trait; the launcher is flexible with --flex, rigid otherwise (as the runs above).
    let sim_settings = CampaignSettings {
        t_start_s: SIM_T_START_S,
        t_end_s: args.sim_t_end,
        rigid: !args.flex,
        segments: 20,
        structure: models::sim::Structure::SegmentChain,
        step_s: synth::sim::run::DEFAULT_STEP_S,
        noise: None,
        keep_history: true,
    };
    let validation = fly_campaign(
        &vehicle,
        &tr,
        &[AutopilotPrototype::Nflc(Box::new(Nflc::new(config)))],
        &[Scenario::bundled(0)?],
        &sim_settings,
        &IndexReferences::default(),
    )?
    .remove(0)
    .remove(0);

    let metrics = MetricsFile {
        t0_s: args.t_s,
        duration_s: args.duration,
        p0_deg_s: args.p0_deg_s,
        roll_torque_n_m: args.roll_torque,
        rate_hz: args.rate_hz,
        refrozen_every_s: base.refreeze_s,
        flexible: args.flex,
        filter: filter.map(|f| [f.omega_rad_s, f.zeta]),
        drift_gain_rad_per_m_s: args.drift_gain,
        nominal: metrics_of(&nominal, sat_n),
        roll_torque: metrics_of(&torque, sat_t),
        validation,
    };
    let mut stage = Staging::new(&args.out)?;
    for (stem, res, title) in [
        ("nominal", &nominal, format!("NFLC in NOLILA3D, nominal (P0 = {} deg/s)", args.p0_deg_s)),
        ("roll_torque", &torque, format!("NFLC in NOLILA3D, roll torque {} N·m", args.roll_torque)),
    ] {
        stage.write(&format!("{stem}.csv"), to_csv(&res.samples).as_bytes())?;
        let figs = figure(&res.samples);
        for (ext, format) in [("png", Format::Png), ("svg", Format::Svg)] {
            let p = stage.path(&format!("{stem}.{ext}"));
            panels(&p, format, &title, 2, 2, &figs)?;
        }
    }
    let v = &metrics.validation;
    stage.write("validation_run0.csv", history_csv(&v.history).as_bytes())?;
    if v.history.len() >= 2 {
        let plant = if args.flex { "flexible" } else { "rigid" };
        let title = format!("NFLC in the high-fidelity simulator, nominal run ({plant} launcher)");
        for (ext, format) in [("png", Format::Png), ("svg", Format::Svg)] {
            let p = stage.path(&format!("validation_run0.{ext}"));
            panels(&p, format, &title, 3, 2, &six_panels(&v.history))?;
        }
    }
    stage.write_json("metrics.json", &metrics)?;
    let written = stage.commit()?;
    println!("simulator, nominal run: {}", v.table_cells().replace(" | | | | | | | |", ""));
    for (name, m) in [("nominal", &metrics.nominal), ("roll torque", &metrics.roll_torque)] {
        println!(
            "{name}: max deflection {:.3} deg, max attitude error {:.3} deg, final error {:.4} deg, final P {:.2} deg/s",
            m.max_deflection_deg, m.max_attitude_error_deg, m.final_attitude_error_deg, m.final_roll_rate_deg_s
        );
    }
    announce(&written);
    Ok(())
}

fn metrics_of(res: &SimResult, saturated: usize) -> RunMetrics {
    let s = &res.samples;
    let max = |f: &dyn Fn(&Sample) -> f64| s.iter().map(f).fold(0.0, f64::max);
    let last = s[s.len() - 1];
    RunMetrics {
        max_deflection_deg: max(&|x| x.delta_rad.abs().max(x.eps_rad.abs())).to_degrees(),
        max_attitude_error_deg: max(&|x| x.theta_err_rad.hypot(x.psi_err_rad)).to_degrees(),
        final_attitude_error_deg: last.theta_err_rad.hypot(last.psi_err_rad).to_degrees(),
        final_theta_error_deg: last.theta_err_rad.to_degrees(),
        final_psi_error_deg: last.psi_err_rad.to_degrees(),
        max_incidence_deg: max(&|x| x.alpha_rad.hypot(x.beta_rad)).to_degrees(),
        final_roll_rate_deg_s: last.p_rad_s.to_degrees(),
        saturated_samples: saturated,
        autopilot_samples: res.autopilot_samples,
    }
}

fn to_csv(samples: &[Sample]) -> String {
    let mut s = String::from(COLUMNS);
    s.push('\n');
    for x in samples {
        let d = f64::to_degrees;
        let _ = writeln!(
            s,
            "{:.3},{:.6},{:.6},{:.6},{:.4},{:.5},{:.5},{:.5},{:.6},{:.6},{:.6},{:.6}",
            x.t_s,
            d(x.theta_ref_rad),
            d(x.theta_err_rad),
            d(x.psi_err_rad),
            d(x.phi_rad),
            d(x.p_rad_s),
            d(x.alpha_rad),
            d(x.beta_rad),
            d(x.delta_c_rad),
            d(x.eps_c_rad),
            d(x.delta_rad),
            d(x.eps_rad)
        );
    }
    s
}

fn figure(samples: &[Sample]) -> Vec<Panel> {
    let t: Vec<f64> = samples.iter().map(|s| s.t_s).collect();
    let series = |label: &str, f: &dyn Fn(&Sample) -> f64| LineSeries {
        label: label.into(),
        x: t.clone(),
        y: samples.iter().map(|s| f(s).to_degrees()).collect(),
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
            vec![series("pitch", &|s| s.theta_err_rad), series("yaw", &|s| s.psi_err_rad)],
        ),
        panel("Angle of attack", "deg", vec![series("alpha", &|s| s.alpha_rad), series("beta", &|s| s.beta_rad)]),
        panel(
            "TVC deflection",
            "deg",
            vec![series("delta (about Y_B)", &|s| s.delta_rad), series("eps (about Z_B)", &|s| s.eps_rad)],
        ),
        panel("Roll rate", "deg/s", vec![series("P", &|s| s.p_rad_s)]),
    ]
}
