//! The LILA3D family across roll rates reproduces the paper's finding
//! (section 3.1.2, Figure 3-6): the real parts of the rigid poles barely
//! move while their imaginary parts grow with P0; the actuator and elastic
//! poles are insensitive to P0 up to 20 deg/s.

use models::grid::default_times_s;
use models::{design_model, Kind, ModelGrid, Trajectory, Vehicle};
use num_complex::Complex64;
use synth_tests::{nan_max, nan_min};

fn sorted(mut p: Vec<Complex64>) -> Vec<Complex64> {
    p.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    p
}

#[test]
fn rigid_poles_keep_their_real_parts_and_gain_imaginary_parts() {
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let p0 = [0.0, 0.1, 0.5, 1.0, 10.0, 20.0, 50.0];
    let grid = ModelGrid::build(&v, &tr, &default_times_s(), &p0, Kind::Rigid).unwrap();
    for (it, t) in grid.t_s.iter().enumerate() {
        let base = sorted(grid.get(it, 0).ss.poles().unwrap());
        let scale = nan_max(base.iter().map(|z| z.norm()));
        assert!(scale.is_finite() && scale > 0.0, "T={t}: poles {base:?}");
        let mut last_im = 0.0;
        for (ip, p) in p0.iter().enumerate().skip(1) {
            let poles = sorted(grid.get(it, ip).ss.poles().unwrap());
            // The short-period poles (the aerodynamic instability and its
            // stable twin, |Re| above 20% of the largest) keep their real
            // parts within 6% up to 50 deg/s; the slow drift poles near the
            // origin within 6% of the largest up to 20 deg/s (at 50 deg/s
            // the roll rate reshapes them too). Not at T = 5 s: there the rigid poles (~0.3 rad/s) are
            // slower than the roll rate itself and the coupling reshapes them
            // (docs/vehicle.md reports it).
            if *t > 10.0 {
                for (a, b) in base.iter().zip(&poles) {
                    let short_period = a.re.abs() > 0.2 * scale;
                    if !short_period && *p > 20.0 {
                        continue;
                    }
                    let tol = if short_period { 0.06 * a.re.abs() } else { 0.06 * scale };
                    assert!((a.re - b.re).abs() < tol, "T={t} P0={p}: {a} -> {b}");
                }
            }
            // the aerodynamically unstable pole (largest real part) gains an
            // imaginary part of the order of the roll rate, within 10 % of it, growing with it
            let unstable = poles.iter().max_by(|a, b| a.re.total_cmp(&b.re)).unwrap();
            let im = unstable.im.abs();
            assert!(im >= last_im, "T={t} P0={p}: imaginary part {im} fell from {last_im}");
            let p_rad = p.to_radians();
            // (from 10 deg/s on: below, the coupling is smaller than the
            // split between the pitch and yaw poles that gravity causes)
            // (measured 0.986 to 1.049 times P0, 2026-12-25)
            if *t > 10.0 && *p >= 10.0 {
                assert!(im > 0.9 * p_rad && im < 1.1 * p_rad, "T={t} P0={p}: {im} rad/s vs P0 {p_rad}");
            }
            last_im = im;
        }
    }
}

#[test]
fn actuator_and_elastic_poles_are_insensitive_to_roll_rate() {
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let grid = ModelGrid::build(&v, &tr, &[15.0, 55.0, 95.0], &[0.0, 20.0], Kind::Flexible).unwrap();
    for it in 0..3 {
        let base = grid.get(it, 0).ss.poles().unwrap();
        let rolled = grid.get(it, 1).ss.poles().unwrap();
        assert!(base.iter().chain(&rolled).all(|z| z.re.is_finite() && z.im.is_finite()), "T={}", grid.t_s[it]);
        let fast: Vec<_> = base.iter().filter(|z| z.norm() > 10.0).collect();
        // the actuator pair and the twelve elastic poles at least (three modes per plane)
        assert!(fast.len() >= 14, "T={}: {} poles above 10 rad/s", grid.t_s[it], fast.len());
        for a in fast {
            let nearest = nan_min(rolled.iter().map(|b| (a - b).norm()));
            assert!(nearest < 0.01 * a.norm(), "T={}: pole {a} moved by {nearest}", grid.t_s[it]);
        }
    }
}

#[test]
fn design_model_integrates_the_measured_angles() {
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    for kind in [Kind::Rigid, Kind::Flexible] {
        let m = models::lila3d(&v, &tr, 55.0, 20.0, kind).unwrap();
        let d = design_model(&m);
        assert_eq!(&d.states[..8], &["v", "r", "psi", "int_psi", "w", "q", "theta", "int_theta"]);
        let (ip, ith) = (d.state_index("int_psi").unwrap(), d.state_index("int_theta").unwrap());
        let (psi, th) = (m.ss.outputs.iter().position(|s| s == "psi").unwrap(), 5);
        // d/dt ∫θ is the measured θ: the C row of θ, state by state
        for (j, name) in m.ss.states.iter().enumerate() {
            let jd = d.state_index(name).unwrap();
            assert_eq!(d.a[(ith, jd)], m.ss.c[(th, j)]);
            assert_eq!(d.a[(ip, jd)], m.ss.c[(psi, j)]);
        }
        // two integrators add two poles at the origin
        let at_origin = |p: Vec<Complex64>| p.iter().filter(|z| z.norm() < 1e-9).count();
        let (zeros, base_zeros) = (at_origin(d.poles().unwrap()), at_origin(m.ss.poles().unwrap()));
        assert_eq!(zeros, base_zeros + 2, "{kind:?}: {zeros} poles at 0, {base_zeros} before the integrators");
    }
}

/// The progress hook of a grid build is called once per flight time, and the models are those of
/// the plain build, bit for bit (A, B, C, D and the names).
#[test]
fn grid_build_reports_each_flight_time_once() {
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let (t, p0) = ([15.0, 35.0, 55.0, 75.0, 95.0], [0.0, 20.0]);
    let ticks = std::sync::atomic::AtomicUsize::new(0);
    let grid = ModelGrid::build_with_progress(&v, &tr, &t, &p0, Kind::Rigid, &|| {
        ticks.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(ticks.into_inner(), t.len());
    let plain = ModelGrid::build(&v, &tr, &t, &p0, Kind::Rigid).unwrap();
    assert_eq!(grid.models.len(), plain.models.len());
    for (a, b) in grid.models.iter().zip(&plain.models) {
        assert_eq!((&a.ss.a, &a.ss.b, &a.ss.c, &a.ss.d), (&b.ss.a, &b.ss.b, &b.ss.c, &b.ss.d));
        assert_eq!((&a.ss.states, &a.ss.inputs, &a.ss.outputs), (&b.ss.states, &b.ss.inputs, &b.ss.outputs));
    }
}
