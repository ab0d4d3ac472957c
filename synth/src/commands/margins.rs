//! `synth margins`: stability margins of a gain table, the launcher way.

use std::fmt::Write as _;

use analysis::disk_margin::disk_margin_multiloop;
use analysis::freq::{bode, log_grid};
use analysis::margins::{bending_margins, loop_margins, BendingMargin, Crossing};
use analysis::plot::{panels, Format, LineSeries, Panel};
use anyhow::Result;
use models::{Kind, ModelGrid};
use serde::Serialize;
use synth::gains::GainSchedule;
use synth::loops::{loop_at_input, loop_at_plant_input, loop_at_plant_output};
use synth::rmc::{analysed_plant, gain_matrix};

use crate::args::{Cli, MarginFormat, MarginsArgs};
use crate::commands::vehicle_and_trajectory;
use crate::output::{write_atomic, Staging};

#[derive(Serialize)]
pub struct LoopJson {
    pub input: String,
    pub gm_lower_db: Option<f64>,
    pub gm_upper_db: Option<f64>,
    pub pm_deg: Option<f64>,
    pub delay_margin_s: Option<f64>,
    pub disk_alpha: f64,
    pub nominally_stable: bool,
    pub crossings: Vec<Crossing>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub bending: Vec<BendingMargin>,
}

#[derive(Serialize)]
pub struct ModelMargins {
    pub t_s: f64,
    pub p0_deg_s: f64,
    pub loops: Vec<LoopJson>,
    pub disk_alpha_multiloop: f64,
    pub disk_alpha_multiloop_output: f64,
}

#[derive(Serialize)]
pub struct MarginsJson {
    pub gains: String,
    pub kind: Kind,
    pub models: Vec<ModelMargins>,
}

/// Margins of every model of a grid with a gain table.
pub fn margins_of(
    gains: &GainSchedule,
    grid: &ModelGrid,
    vehicle: &models::Vehicle,
    omega: &[f64],
) -> Result<Vec<ModelMargins>> {
    let mut out = Vec::new();
    let mut progress = synth::progress::Progress::new("margins", grid.models.len());
    for lila in &grid.models {
        let plant = analysed_plant(gains, lila);
        let k = gain_matrix(gains, lila.p0_deg_s, lila.t_s);
        let modes: Vec<f64> = if grid.kind.has_bending() {
            models::flex::bending_modes(vehicle, lila.t_s)?.iter().map(|m| m.omega_rad_s).collect()
        } else {
            Vec::new()
        };
        let mut loops = Vec::new();
        for i in 0..plant.inputs.len() {
            let l = loop_at_input(&plant, &k, i);
            let lm = loop_margins(&l, omega)?;
            let bending = if modes.is_empty() { Vec::new() } else { bending_margins(&l, omega, &modes)? };
            loops.push(LoopJson {
                input: plant.inputs[i].clone(),
                gm_lower_db: lm.gm_lower_db,
                gm_upper_db: lm.gm_upper_db,
                pm_deg: lm.pm_deg,
                delay_margin_s: lm.delay_margin_s,
                disk_alpha: lm.disk_alpha,
                nominally_stable: lm.nominally_stable,
                crossings: lm.crossings,
                bending,
            });
        }
        out.push(ModelMargins {
            t_s: lila.t_s,
            p0_deg_s: lila.p0_deg_s,
            loops,
            disk_alpha_multiloop: disk_margin_multiloop(&loop_at_plant_input(&plant, &k), omega)?,
            disk_alpha_multiloop_output: disk_margin_multiloop(&loop_at_plant_output(&plant, &k), omega)?,
        });
        progress.tick();
    }
    // worst cases first: smallest multi-loop disk margin
    out.sort_by(|a, b| a.disk_alpha_multiloop.total_cmp(&b.disk_alpha_multiloop));
    Ok(out)
}

pub fn to_markdown(m: &MarginsJson) -> String {
    let f = |x: Option<f64>, d: usize| x.map_or("—".to_string(), |v| format!("{v:.d$}"));
    let mut s = format!("# Stability margins of `{}` ({:?} models), worst first\n\n", m.gains, m.kind);
    s.push_str("| T (s) | P0 (deg/s) | loop | closed loop | GM lower (dB) | GM upper (dB) | PM (deg) | delay margin (s) | disk α | multi-loop disk α (input) | (output) |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (idx, mm) in m.models.iter().enumerate() {
        for l in &mm.loops {
            let mark = if idx == 0 { "**" } else { "" };
            let _ = writeln!(
                s,
                "| {mark}{}{mark} | {mark}{}{mark} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.3} |",
                mm.t_s,
                mm.p0_deg_s,
                l.input,
                if l.nominally_stable { "stable" } else { "**unstable**" },
                f(l.gm_lower_db, 2),
                f(l.gm_upper_db, 2),
                f(l.pm_deg, 1),
                f(l.delay_margin_s, 3),
                l.disk_alpha,
                mm.disk_alpha_multiloop,
                mm.disk_alpha_multiloop_output
            );
        }
    }
    let bend: Vec<_> = m
        .models
        .iter()
        .flat_map(|mm| mm.loops.iter().map(move |l| (mm, l)))
        .filter(|(_, l)| !l.bending.is_empty())
        .collect();
    if !bend.is_empty() {
        s.push_str("\n## Bending-mode stabilisation\n\n| T (s) | P0 (deg/s) | loop | mode (rad/s) | peak (dB) | stabilised by | attenuation (dB) | phase margin (deg) |\n|---|---|---|---|---|---|---|---|\n");
        for (mm, l) in bend {
            for b in &l.bending {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:.1} | {:.1} | {} | {} | {} |",
                    mm.t_s,
                    mm.p0_deg_s,
                    l.input,
                    b.mode_omega_rad_s,
                    b.peak_db,
                    b.stabilisation(),
                    f(b.attenuation_db, 1),
                    f(b.phase_margin_deg, 1)
                );
            }
        }
    }
    s
}

/// Bode (magnitude, phase) and Nichols panels of one broken loop, with its
/// gain crossovers and −180° crossings marked as vertical lines.
pub fn bode_panels(l: &analysis::StateSpace, omega: &[f64], lm: &LoopJson, title: &str) -> Result<Vec<Panel>> {
    let fr = l.frequency_response(omega)?;
    let b = bode(&fr, 0, 0);
    let lw: Vec<f64> = b.omega_rad_s.iter().map(|w| w.log10()).collect();
    let (mmin, mmax) = b.magnitude_db.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| (a.0.min(x), a.1.max(x)));
    let (pmin, pmax) = b.phase_deg.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| (a.0.min(x), a.1.max(x)));
    let marks = |lo: f64, hi: f64| -> Vec<LineSeries> {
        // a crossing at ω = 0 (L(0) < 0) is in the table, not on the logarithmic axis
        lm.crossings
            .iter()
            .filter(|c| c.omega_rad_s > 0.0)
            .enumerate()
            .map(|(i, c)| LineSeries {
                label: if i == 0 { "crossings".into() } else { String::new() },
                x: vec![c.omega_rad_s.log10(); 2],
                y: vec![lo, hi],
            })
            .collect()
    };
    let line = |label: &str, x: Vec<f64>, y: Vec<f64>| LineSeries { label: label.into(), x, y };
    let mut mag = vec![
        line("|L|", lw.clone(), b.magnitude_db.clone()),
        line("0 dB", vec![lw[0], lw[lw.len() - 1]], vec![0.0, 0.0]),
    ];
    mag.extend(marks(mmin, mmax));
    let mut ph = vec![line("arg L", lw.clone(), b.phase_deg.clone())];
    ph.extend(marks(pmin, pmax));
    let nichols = vec![line("L", b.phase_deg.clone(), b.magnitude_db.clone())];
    Ok(vec![
        Panel {
            title: format!("{title}: gain"),
            x_label: "log10 frequency [rad/s]".into(),
            y_label: "dB".into(),
            series: mag,
        },
        Panel {
            title: format!("{title}: phase"),
            x_label: "log10 frequency [rad/s]".into(),
            y_label: "deg".into(),
            series: ph,
        },
        Panel {
            title: format!("{title}: Nichols"),
            x_label: "phase [deg]".into(),
            y_label: "dB".into(),
            series: nichols,
        },
    ])
}

pub fn run(cli: &Cli, args: &MarginsArgs) -> Result<()> {
    let (vehicle, tr) = vehicle_and_trajectory(cli)?;
    let gains = GainSchedule::from_file(&args.grid.gains)?;
    let kind = crate::commands::model_kind(args.flex, args.aeroelastic);
    let grid = crate::commands::build_grid(&vehicle, &tr, &args.grid.t_s, &args.grid.p0_deg_s, kind)?;
    let omega = log_grid(1e-3, 1e3, 2000);
    let json = MarginsJson {
        gains: args.grid.gains.display().to_string(),
        kind,
        models: margins_of(&gains, &grid, &vehicle, &omega)?,
    };
    let text = match args.format {
        MarginFormat::Json => serde_json::to_string_pretty(&json)? + "\n",
        MarginFormat::Md => to_markdown(&json),
    };
    if let Some(dir) = &args.plots {
        // the worst model (first), and every model of a small grid
        let mut stage = Staging::new(dir)?;
        for mm in json.models.iter().take(if json.models.len() <= 4 { 4 } else { 1 }) {
            let lila = grid.models.iter().find(|x| x.t_s == mm.t_s && x.p0_deg_s == mm.p0_deg_s).expect("grid model");
            let plant = analysed_plant(&gains, lila);
            let k = gain_matrix(&gains, lila.p0_deg_s, lila.t_s);
            let mut figs = Vec::new();
            for (i, lj) in mm.loops.iter().enumerate() {
                figs.extend(bode_panels(&loop_at_input(&plant, &k, i), &omega, lj, &format!("loop at {}", lj.input))?);
            }
            let name = format!("bode_t{}_p{}", mm.t_s, mm.p0_deg_s);
            for (ext, f) in [("png", Format::Png), ("svg", Format::Svg)] {
                let p = stage.path(&format!("{name}.{ext}"));
                panels(&p, f, &format!("T = {} s, P0 = {} deg/s", mm.t_s, mm.p0_deg_s), mm.loops.len(), 3, &figs)?;
            }
        }
        for p in stage.commit()? {
            eprintln!("wrote {}", p.display());
        }
    }
    match &args.out {
        Some(p) => write_atomic(p, text.as_bytes())?,
        None => print!("{text}"),
    }
    Ok(())
}
