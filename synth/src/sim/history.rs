//! A run's time history as the commands write it: the CSV table and the six
//! panels of Figure 4-19 (the layout of Figure 6-1 too).

use std::fmt::Write as _;

use analysis::plot::{LineSeries, Panel};

use super::run::Sample;

/// CSV columns of run<N>.csv (docs/cli.md).
pub const COLUMNS: &str =
    "t_s,theta_err_deg,psi_err_deg,phi_deg,p_deg_s,traj_err_pitch_m,traj_err_yaw_m,alpha_deg,beta_deg,\
qalpha_kpa_deg,delta_deg,eps_deg,consumption_deg_s";

pub fn to_csv(h: &[Sample]) -> String {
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

/// The six panels of Figure 4-19: angular errors, trajectory errors,
/// incidence, q·α, TVC deflections, TVC consumption (3 rows × 2 columns).
pub fn six_panels(h: &[Sample]) -> Vec<Panel> {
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
