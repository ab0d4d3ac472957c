use analysis::crossing::{lower_bound_of_system, CrossingSettings};
use analysis::freq::FrequencyEvaluator;
use analysis::mu::descent::DescentSettings;
use analysis::mu::quasi_newton::upper_bound_quasi_newton;
use analysis::mu::{BlockStructure, MuSettings};
use analysis::robust_margin::robust_stability_margin_given_lower;
use faer::{c64, Mat};
use models::{Kind, Trajectory, Vehicle};
use synth::design_file::Design;
use synth::robust::{RobustModel, Uncertainty, DEFAULT_RANK_TOL};

fn main() {
    let kind = if std::env::var("FLEX").is_ok() { Kind::Flexible } else { Kind::Aeroelastic };
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let path = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../gains/final.toml"));
    let design = Design::from_file(&path, v.time_range_s()).unwrap();
    let gains = synth::rmc::run(&design, &v, &tr).unwrap().gains;
    let unc5 = Uncertainty::default();
    let model5 = RobustModel::build(&v, &tr, &gains, kind, 55.0, 20.0, &unc5).unwrap();
    let lft5 = model5.lft(DEFAULT_RANK_TOL).unwrap();
    let blocks = BlockStructure::from_mussv(&lft5.mussv_blocks()).unwrap();
    let sys = lft5.stability_system().unwrap();
    let t = std::time::Instant::now();
    let (known, _) = lower_bound_of_system(&sys, &blocks, &CrossingSettings::default()).unwrap().unwrap();
    let r = robust_stability_margin_given_lower(&sys, &blocks, &MuSettings::default(), 30, known).unwrap();
    eprintln!("margin [{:.4}, {:.4}] in {:.1?}", r.k_max_lower, r.k_max_upper, t.elapsed());
    let mut pts: Vec<_> = r.curve.iter().collect();
    pts.sort_by(|a, b| b.upper.partial_cmp(&a.upper).unwrap());
    for p in pts.iter().take(6) {
        eprintln!("  w {:.4} lower {:.4} upper {:.4}", p.omega_rad_s, p.lower, p.upper);
    }
    let ev = FrequencyEvaluator::new(&sys).unwrap();
    let iters: usize = std::env::var("QN_MAX").map(|v| v.parse().unwrap()).unwrap_or(1000);
    for p in pts.iter().take(3) {
        let g = ev.eval(p.omega_rad_s);
        let m = Mat::from_fn(g.nrows(), g.ncols(), |i, j| c64::new(g[(i, j)].re, g[(i, j)].im));
        let t = std::time::Instant::now();
        let qn = upper_bound_quasi_newton(
            m.as_ref(),
            &blocks,
            &DescentSettings { max_iterations: iters, ..DescentSettings::default() },
        )
        .unwrap();
        eprintln!("  w {:.4}: cold {iters}: {:.5} ({} it) {:.2?}", p.omega_rad_s, qn.value, qn.iterations, t.elapsed());
        let lb = analysis::mu::lower::lower_bound(m.as_ref(), &blocks, &MuSettings::default()).unwrap();
        eprintln!("      lower {:.5}", lb.value);
    }
}
