//! µ upper bound at one frequency for a launcher-sized closed loop:
//! `cargo bench --bench mu`.
//!
//! M (14×14) is C (jωI − A)⁻¹ B + D of a fixed stable 10-state system at
//! ω = 2 rad/s, with four repeated real parameters [-4,0], [-4,0], [-3,0],
//! [-3,0] (e.g. aerodynamic, thrust, bending-frequency and slosh
//! coefficients pulled out as δ I blocks). Target: under 20 ms.
use analysis::branch_bound::{branch_and_bound, BranchBoundSettings};
use analysis::mu::descent::{upper_bound_descent, DescentSettings};
use analysis::mu::quasi_newton::upper_bound_quasi_newton;
use analysis::mu::scalar_dg::scalar_dg_bound;
use analysis::mu::upper::upper_bound;
use analysis::mu::{mu_bounds, BlockStructure, MuSettings};
use analysis::uncertain::{Monomial, ParametricModel, UncertainParameter};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use faer::linalg::solvers::Solve;
use faer::{c64, Mat};

/// Deterministic uniform(-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn launcher_sized_m() -> Mat<c64> {
    let (n, p) = (10, 14);
    let mut rng = Lcg(2008);
    // A = −(I + 0.3 R) with a stable shift; B, C, D moderate.
    let a =
        Mat::from_fn(n, n, |i, j| c64::new(if i == j { -1.0 - 0.2 * i as f64 } else { 0.0 } + 0.3 * rng.next(), 0.0));
    let b = Mat::from_fn(n, p, |_, _| c64::new(0.5 * rng.next(), 0.0));
    let c = Mat::from_fn(p, n, |_, _| c64::new(0.5 * rng.next(), 0.0));
    let d = Mat::from_fn(p, p, |_, _| c64::new(0.1 * rng.next(), 0.0));
    let w = 2.0;
    let jwi_a = Mat::from_fn(n, n, |i, j| if i == j { c64::new(0.0, w) } else { c64::new(0.0, 0.0) } - a[(i, j)]);
    let x = jwi_a.partial_piv_lu().solve(&b);
    &c * &x + &d
}

fn bench(cr: &mut Criterion) {
    let m = launcher_sized_m();
    let s = BlockStructure::from_mussv(&[[-4, 0], [-4, 0], [-3, 0], [-3, 0]]).expect("structure");
    let settings = MuSettings::default();
    let t0 = std::time::Instant::now();
    let full = mu_bounds(m.as_ref(), &s, &settings).expect("mu bounds");
    eprintln!(
        "launcher 14x14, 4 repeated real blocks: upper {:.6} lower {:.6} relative gap {:.4} ({} SDPs, {:?}), mu_bounds {:.1} ms",
        full.upper,
        full.lower,
        (full.upper - full.lower) / full.upper,
        full.sdp_solves,
        full.status,
        t0.elapsed().as_secs_f64() * 1e3
    );
    let fast = upper_bound_descent(m.as_ref(), &s, &DescentSettings::default()).expect("descent");
    eprintln!(
        "descent bound {:.6} ({} iterations), {:.2} % above the SDP bound",
        fast.value,
        fast.iterations,
        100.0 * (fast.value / full.upper - 1.0)
    );
    let qn_settings = DescentSettings { max_iterations: 200, ..DescentSettings::default() };
    let qn = upper_bound_quasi_newton(m.as_ref(), &s, &qn_settings).expect("quasi-Newton");
    eprintln!(
        "quasi-Newton bound {:.6} ({} iterations), {:.2} % above the SDP bound",
        qn.value,
        qn.iterations,
        100.0 * (qn.value / full.upper - 1.0)
    );
    let scalar = scalar_dg_bound(m.as_ref(), &s, 400, 0.0).expect("scalar D-G");
    eprintln!(
        "scalar D-G bound {:.6} (one d and g per block), {:.2} % above the SDP bound",
        scalar.level,
        100.0 * (scalar.level / full.upper - 1.0)
    );
    let mut g = cr.benchmark_group("mu");
    g.bench_function("upper_bound_quasi_newton_14x14_four_repeated_real", |bch| {
        bch.iter(|| upper_bound_quasi_newton(black_box(m.as_ref()), &s, &qn_settings).expect("quasi-Newton"))
    });
    g.bench_function("upper_bound_descent_14x14_four_repeated_real", |bch| {
        bch.iter(|| upper_bound_descent(black_box(m.as_ref()), &s, &DescentSettings::default()).expect("descent"))
    });
    g.sample_size(10);
    g.bench_function("upper_bound_14x14_four_repeated_real", |bch| {
        bch.iter(|| upper_bound(black_box(m.as_ref()), &s, &settings, 0.0).expect("upper"))
    });
    g.bench_function("upper_bound_14x14_balanced_only", |bch| {
        let quick = MuSettings { balanced_only: true, ..MuSettings::default() };
        bch.iter(|| upper_bound(black_box(m.as_ref()), &s, &quick, 0.0).expect("upper"))
    });
    g.bench_function("upper_bound_scalar_dg_14x14_four_repeated_real", |bch| {
        bch.iter(|| scalar_dg_bound(black_box(m.as_ref()), &s, 400, 0.0).expect("scalar D-G"))
    });
    g.finish();
}

/// The damped oscillator ẍ + (2ζω − c δ₂) ẋ + ω²(1 + a δ₁) x = 0 (ω = 2, ζ = 0.1, a = 0.3,
/// c = 0.2): k_max = 2ζω/c = 2 exactly, the case of `branch_bound`'s unit test.
fn bench_branch_bound(cr: &mut Criterion) {
    let (w, z, a, c) = (2.0, 0.1, 0.3, 0.2);
    let params = vec![
        UncertainParameter::new("stiffness", 0.0, -1.0, 1.0).expect("range"),
        UncertainParameter::new("damping", 0.0, -1.0, 1.0).expect("range"),
    ];
    let a0 = Mat::from_fn(2, 2, |i, j| [[0.0, 1.0], [-w * w, -2.0 * z * w]][i][j]);
    let a1 = Mat::from_fn(2, 2, |i, j| if (i, j) == (1, 0) { -w * w * a } else { 0.0 });
    let a2 = Mat::from_fn(2, 2, |i, j| if (i, j) == (1, 1) { c } else { 0.0 });
    let model = ParametricModel::new(
        params,
        2,
        a0,
        vec![Monomial { exponents: vec![1, 0], matrix: a1 }, Monomial { exponents: vec![0, 1], matrix: a2 }],
    )
    .expect("model");
    let lft = model.to_lft(0.0).expect("LFT");
    let sys = lft.stability_system().expect("system");
    let blocks = BlockStructure::from_mussv(&lft.mussv_blocks()).expect("structure");
    let settings = BranchBoundSettings::default();
    let bb = branch_and_bound(&sys, &blocks, 2.0, &settings).expect("branch and bound");
    eprintln!(
        "oscillator: k_max in [{:.5}, {:.5}] (exact 2), {} boxes, {:?}",
        bb.k_max_lower, bb.k_max_upper, bb.boxes_examined, bb.status
    );
    let mut g = cr.benchmark_group("branch_bound");
    g.sample_size(10);
    g.bench_function("oscillator_damping_margin_to_5_percent", |bch| {
        bch.iter(|| branch_and_bound(black_box(&sys), &blocks, 2.0, &settings).expect("branch and bound"))
    });
    g.finish();
}

criterion_group!(benches, bench, bench_branch_bound);
criterion_main!(benches);
