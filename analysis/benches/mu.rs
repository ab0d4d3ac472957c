//! µ upper bound at one frequency for a launcher-sized closed loop:
//! `cargo bench --bench mu`.
//!
//! M (14×14) is C (jωI − A)⁻¹ B + D of a fixed stable 10-state system at
//! ω = 2 rad/s, with four repeated real parameters [-4,0], [-4,0], [-3,0],
//! [-3,0] (e.g. aerodynamic, thrust, bending-frequency and slosh
//! coefficients pulled out as δ I blocks). Target: under 20 ms.
use analysis::mu::descent::{upper_bound_descent, DescentSettings};
use analysis::mu::quasi_newton::upper_bound_quasi_newton;
use analysis::mu::upper::upper_bound;
use analysis::mu::{mu_bounds, BlockStructure, MuSettings};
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
