//! The µ upper bound at one frequency on the launcher's own flexible closed loop, the case the
//! µ issue names: `final.toml`'s table at (55 s, 20 deg/s), flexible model (actuators, three
//! bending modes per plane, roll-off), four repeated real parameters (roll rate ±10 deg/s,
//! flight time ±5 s, aerodynamic coefficients ±20 %, bending frequencies −15 %), the LFT that
//! `synth mu --flex` builds (quadratic fit, each term truncated at `DEFAULT_RANK_TOL`, 1e-6 since
//! 2026-12-22), at the frequency of the flexible margin's critical point at 1e-4. `cargo bench -p synth --bench
//! mu_launcher`. The analysis crate's `mu` bench times a random 14 × 14 problem of four
//! blocks; this one is the real thing. Only the quasi-Newton bound (the one `synth mu` uses
//! beyond 8 Δ rows) is timed: the steepest descent takes 29 s here (docs/performance.md).
//! The second bench is the whole k_max of the same model with its five parameters (bending
//! damping −20 % added), the other target (under 2 s).

use analysis::crossing::{lower_bound_of_system, CrossingSettings};
use analysis::freq::FrequencyEvaluator;
use analysis::mu::descent::DescentSettings;
use analysis::mu::lower::lower_bound;
use analysis::mu::quasi_newton::upper_bound_quasi_newton;
use analysis::mu::{BlockStructure, MuSettings};
use analysis::robust_margin::robust_stability_margin_given_lower;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use faer::{c64, Mat};
use models::{Kind, Trajectory, Vehicle};
use synth::design_file::Design;
use synth::robust::{RobustModel, Uncertainty, DEFAULT_RANK_TOL};

/// The flexible margin's critical frequency at (55 s, 20 deg/s) at the rank tolerance 1e-4
/// (docs/mu.md, 0.485 rad/s); at the default 1e-6 it is 0.53 rad/s. Kept for comparison with
/// the earlier figures of docs/performance.md.
const OMEGA_RAD_S: f64 = 0.485;

fn benches(c: &mut Criterion) {
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let path = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../gains/final.toml"));
    let design = Design::from_file(&path, v.time_range_s()).unwrap();
    let gains = synth::rmc::run(&design, &v, &tr).unwrap().gains;
    let unc = Uncertainty { zeta: None, ..Uncertainty::default() };
    let model = RobustModel::build(&v, &tr, &gains, Kind::Flexible, 55.0, 20.0, &unc).unwrap();
    let lft = model.lft(DEFAULT_RANK_TOL).unwrap();
    let blocks = BlockStructure::from_mussv(&lft.mussv_blocks()).unwrap();
    let sys = lft.stability_system().unwrap();
    let g = FrequencyEvaluator::new(&sys).unwrap().eval(OMEGA_RAD_S);
    let m = Mat::from_fn(g.nrows(), g.ncols(), |i, j| c64::new(g[(i, j)].re, g[(i, j)].im));
    let qn_settings = DescentSettings { max_iterations: 200, ..DescentSettings::default() };
    let qn = upper_bound_quasi_newton(m.as_ref(), &blocks, &qn_settings).unwrap();
    let lower = lower_bound(m.as_ref(), &blocks, &MuSettings::default()).unwrap();
    eprintln!(
        "launcher flexible LFT at (55 s, 20 deg/s): {} states, Δ {:?} ({} rows), ω = {OMEGA_RAD_S} rad/s: \
         µ lower {:.4}, quasi-Newton upper {:.4} (gap {:.1} %)",
        sys.n_states(),
        lft.mussv_blocks(),
        m.nrows(),
        lower.value,
        qn.value,
        100.0 * (qn.value - lower.value) / qn.value,
    );
    let mut group = c.benchmark_group("mu_launcher");
    group.sample_size(10);
    group.bench_function("flexible_t55_p20_four_real_upper_quasi_newton", |b| {
        b.iter(|| upper_bound_quasi_newton(black_box(m.as_ref()), &blocks, &qn_settings).unwrap())
    });
    // The whole k_max of one flexible model, as `synth mu --flex --points 30` computes it: the
    // five parameters of Table 5-1 (damping included), µ's lower bound from the parameter-space
    // crossing, the 30-point grid with its refinements, the continuation along the curve and
    // both interval certificates. About 35 s an iteration: criterion's ten samples take 6 min.
    let unc5 = Uncertainty::default();
    let model5 = RobustModel::build(&v, &tr, &gains, Kind::Flexible, 55.0, 20.0, &unc5).unwrap();
    let lft5 = model5.lft(DEFAULT_RANK_TOL).unwrap();
    let blocks5 = BlockStructure::from_mussv(&lft5.mussv_blocks()).unwrap();
    let sys5 = lft5.stability_system().unwrap();
    let k_max = || {
        let (known, _) = lower_bound_of_system(&sys5, &blocks5, &CrossingSettings::default()).unwrap().unwrap();
        robust_stability_margin_given_lower(&sys5, &blocks5, &MuSettings::default(), 30, known).unwrap()
    };
    let r = k_max();
    eprintln!(
        "flexible k_max at (55 s, 20 deg/s), Δ {:?}: [{:.4}, {:.4}] (gap {:.1} %), certified {:?}",
        lft5.mussv_blocks(),
        r.k_max_lower,
        r.k_max_upper,
        100.0 * (r.k_max_upper - r.k_max_lower) / r.k_max_upper,
        r.k_max_lower_certified
    );
    group.bench_function("flexible_t55_p20_whole_k_max_five_real", |b| b.iter(k_max));
    group.finish();
}

criterion_group!(group, benches);
criterion_main!(group);
