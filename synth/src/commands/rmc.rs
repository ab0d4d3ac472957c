//! `synth rmc`: robust modal control from a design file to a gain table.

use std::path::PathBuf;

use anyhow::{Context, Result};
use synth::closed_loop::ClosedLoopMetrics;
use synth::design_file::Design;
use synth::rmc::{fmt_c, run as run_design};

use crate::args::{Cli, RmcArgs};
use crate::commands::vehicle_and_trajectory;
use crate::output::{announce, Staging};

pub fn run(cli: &Cli, args: &RmcArgs) -> Result<()> {
    let (vehicle, tr) = vehicle_and_trajectory(cli)?;
    let design = Design::from_file(&args.models, vehicle.time_range_s())?;
    let outcome = run_design(&design, &vehicle, &tr)?;
    let stem = args.models.file_stem().map_or("design".into(), |s| s.to_string_lossy().into_owned());
    let out_dir: PathBuf = args.out.clone().unwrap_or_else(|| PathBuf::from("gains/out"));
    let mut stage = Staging::new(&out_dir)?;
    stage.write(&format!("{stem}.gains.toml"), outcome.gains.to_toml().as_bytes())?;
    stage.write(&format!("{stem}.gains.json"), outcome.gains.to_json().as_bytes())?;
    stage.write(&format!("{stem}.analysis.json"), serde_json::to_string_pretty(&outcome.grid)?.as_bytes())?;
    if let Some(dir) = &args.plots {
        let g = crate::commands::steps::step_grid(
            &outcome.gains,
            &vehicle,
            &tr,
            &design.grid_t_s,
            &design.grid_p0_deg_s,
            &design.spec,
        )?;
        let mut plots = Staging::new(dir)?;
        crate::commands::steps::write_figures(&mut plots, &g, &design.name)?;
        announce(&plots.commit()?);
    }
    let written = stage.commit().context("writing the gain table")?;

    println!("{}", design.name);
    for line in &outcome.log {
        println!("  {line}");
    }
    for t in &outcome.treated {
        println!(
            "treated model T = {} s, P0 = {} deg/s (largest relative error {:.1e}):",
            t.t_s, t.p0_deg_s, t.max_relative_error
        );
        for (w, a) in t.wanted.iter().zip(&t.achieved) {
            println!("  wanted {:>22}   achieved {:>22}", fmt_c(*w), fmt_c(*a));
        }
    }
    print_grid_summary(&outcome.grid);
    announce(&written);
    Ok(())
}

/// Worst model of the grid for each criterion.
pub fn print_grid_summary(grid: &[ClosedLoopMetrics]) {
    let pass = grid.iter().filter(|m| m.meets_spec).count();
    println!(
        "grid: {} models, {} meet the specification, {} unstable",
        grid.len(),
        pass,
        grid.iter().filter(|m| !m.stable).count()
    );
    let worst = |name: &str, f: &dyn Fn(&ClosedLoopMetrics) -> f64, unit: &str| {
        if let Some(m) = grid.iter().max_by(|a, b| f(a).total_cmp(&f(b))) {
            println!("  worst {name:<28} {:>10.4} {unit:<6} at T = {} s, P0 = {} deg/s", f(m), m.t_s, m.p0_deg_s);
        }
    };
    worst("largest real part", &|m| m.max_real, "rad/s");
    worst("smallest damping (negated)", &|m| -m.min_damping, "");
    worst("theta settling (5%)", &|m| m.theta.settling_time_s.unwrap_or(f64::INFINITY), "s");
    worst("psi settling (5%)", &|m| m.psi.settling_time_s.unwrap_or(f64::INFINITY), "s");
    worst("theta overshoot", &|m| m.theta.overshoot_pct, "%");
    worst("psi overshoot", &|m| m.psi.overshoot_pct, "%");
    worst("coupling theta -> psi", &|m| m.coupling_theta_to_psi, "");
    worst("coupling psi -> theta", &|m| m.coupling_psi_to_theta, "");
    // The real-µ criterion, when the design asked for it.
    let with_mu: Vec<_> = grid.iter().filter_map(|m| m.mu.as_ref().map(|mu| (m, mu))).collect();
    if let Some((m, mu)) = with_mu.iter().min_by(|a, b| {
        a.1.judged_k_max().unwrap_or(f64::INFINITY).total_cmp(&b.1.judged_k_max().unwrap_or(f64::INFINITY))
    }) {
        match (mu.judged_k_max(), mu.omega_rad_s) {
            (Some(k), Some(w)) => {
                println!(
                    "  worst robust margin k_max (≤) {k:>10.4}        at T = {} s, P0 = {} deg/s: a pole on the axis at {w:.4} rad/s for {} = {:?}",
                    m.t_s,
                    m.p0_deg_s,
                    mu.parameters.join(", "),
                    mu.worst_delta.iter().map(|d| (d * 1e4).round() / 1e4).collect::<Vec<_>>()
                );
                let fitted = mu.k_max_upper.map_or("none".to_string(), |k| format!("{k:.4}"));
                let truth = mu
                    .k_true_on_ray
                    .map_or(format!("stable to {:.4} times the box", mu.true_ray_checked_to), |k| format!("{k:.4}"));
                println!("    (fitted model {fitted}; true closed loop on the same ray {truth})");
            }
            _ => {
                println!("  robust margin: no destabilising parameters within {} times the box on any model", mu.k_box)
            }
        }
        println!("    {}", corner_line(&mu.corners));
    }
}

/// The true closed loop at the required box's corners, for the summary.
fn corner_line(c: &synth::robust::CornerCheck) -> String {
    let top = c.abscissa_rad_s.map_or("none computed".to_string(), |re| format!("largest real part {re:.4e} rad/s"));
    let crossing = c.k_true.map_or(String::new(), |k| format!(", a pole on the axis at {k:.4} times the box"));
    let missing = if c.computed < c.of { format!(" ({} of {} computed)", c.computed, c.of) } else { String::new() };
    format!(
        "true closed loop at the {} corners of the required box ({} times it){missing}: {top}{crossing}",
        c.of, c.size
    )
}
