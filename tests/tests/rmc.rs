//! Robust modal control end to end: the paper's Steps 1 to 4 with the
//! bundled design files (issue "what must be shown").

use std::path::PathBuf;

use models::{Trajectory, Vehicle};
use synth::design_file::Design;
use synth::rmc::{design_plant, gain_matrix, run};
use synth_tests::{nan_max, nan_min};

fn design(name: &str, v: &Vehicle) -> Design {
    let p = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../gains")).join(format!("{name}.toml"));
    Design::from_file(&p, v.time_range_s()).unwrap()
}

fn setup() -> (Vehicle, Trajectory) {
    let v = Vehicle::embedded().unwrap();
    let t = Trajectory::integrate(&v).unwrap();
    (v, t)
}

#[test]
fn step1_places_the_eigenvalues_and_meets_the_time_specifications() {
    let (v, t) = setup();
    let d = design("t55_p20", &v);
    let out = run(&d, &v, &t).unwrap();
    let tm = &out.treated[0];
    assert_eq!(tm.wanted.len(), 8);
    assert!(tm.max_relative_error < 1e-8, "placed to {:e}", tm.max_relative_error);
    let m = out.grid.iter().find(|m| m.t_s == 55.0 && m.p0_deg_s == 20.0).unwrap();
    for s in [&m.theta, &m.psi] {
        assert!(s.settling_time_s.unwrap() <= 3.0, "{s:?}");
        assert!(s.overshoot_pct <= 20.0, "{s:?}");
    }
    assert!(m.coupling_theta_to_psi <= 0.05 && m.coupling_psi_to_theta <= 0.05, "{m:?}");
    // the gains really close this loop: recompute one closed-loop eigenvalue
    let plant = design_plant(&v, &t, 55.0, 20.0, &out.gains.measurements).unwrap();
    let k = gain_matrix(&out.gains, 20.0, 55.0);
    let acl = &plant.a + &plant.b * &k * &plant.c;
    let ev = acl.eigenvalues().unwrap();
    assert!(ev.iter().any(|z| (z.re + 6.0).abs() < 1e-8 && z.im.abs() < 1e-8));
}

#[test]
fn final_schedule_keeps_the_grid_stable_and_improved_extends_it() {
    let (v, t) = setup();
    let fin = run(&design("final", &v), &v, &t).unwrap();
    assert_eq!(fin.treated.len(), 3);
    for m in &fin.grid {
        assert!(m.stable, "final: unstable at T = {} s, P0 = {} deg/s ({})", m.t_s, m.p0_deg_s, m.max_real);
    }
    let imp = run(&design("improved", &v), &v, &t).unwrap();
    assert!(imp.grid.iter().any(|m| m.p0_deg_s == 50.0) && imp.grid.iter().any(|m| m.p0_deg_s == -50.0));
    for m in &imp.grid {
        assert!(m.stable, "improved: unstable at T = {} s, P0 = {} deg/s", m.t_s, m.p0_deg_s);
    }
    // the paper notes the faster poles cost larger gains
    let norm = |g: &synth::gains::GainSchedule| g.k0.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    assert!(norm(&imp.gains) > norm(&fin.gains), "{} vs {}", norm(&imp.gains), norm(&fin.gains));
}

/// `gains/final.toml` assigns its eigenvalues with the roll-off in the plant (`[rolloff]
/// in_design`): they are placed on that plant (fresh eigenvalues of A + B K C, to 1e-8
/// relative), and the table holds the flexible models (actuators, three bending modes per plane)
/// late in flight. Assigned on the rigid model alone, the same eigenvalues do not: at (55 s,
/// 20 deg/s) the flexible closed loop then has a pair at about +1.2 ± 10.2j.
#[test]
fn final_table_is_assigned_with_its_rolloff_and_holds_the_flexible_models() {
    let (v, t) = setup();
    let d = design("final", &v);
    assert!(d.rolloff_in_design);
    let fin = run(&d, &v, &t).unwrap();
    for tm in fin.treated.iter().take(3) {
        let plant = synth::rmc::assignment_plant(&d, &v, &t, tm.t_s, tm.p0_deg_s).unwrap();
        assert_eq!(plant.n_states(), 12, "8 design states and 4 filter states");
        let k = gain_matrix(&fin.gains, tm.p0_deg_s, tm.t_s);
        let ev = (&plant.a + &plant.b * &k * &plant.c).eigenvalues().unwrap();
        for w in &tm.wanted {
            let e = nan_min(ev.iter().map(|z| ((z.re - w.re).powi(2) + (z.im - w.im).powi(2)).sqrt()));
            assert!(e <= 1e-8 * w.norm(), "({} s, {} deg/s): {w} missed by {e:e}", tm.t_s, tm.p0_deg_s);
        }
    }
    let flexible_max_real = |g: &synth::gains::GainSchedule, t_s: f64, p0: f64| {
        let lila = models::lila3d(&v, &t, t_s, p0, models::Kind::Flexible).unwrap();
        let plant = synth::rmc::analysed_plant(g, &lila);
        let k = gain_matrix(g, p0, t_s);
        nan_max((&plant.a + &plant.b * &k * &plant.c).eigenvalues().unwrap().iter().map(|z| z.re))
    };
    for (t_s, p0) in [(35.0, -30.0), (55.0, 20.0), (75.0, 30.0), (95.0, -30.0)] {
        let r = flexible_max_real(&fin.gains, t_s, p0);
        println!("flexible ({t_s} s, {p0} deg/s): largest real part {r:.4}");
        assert!(r < 0.0, "flexible ({t_s} s, {p0} deg/s) unstable: {r}");
    }
    let mut rigid_only = d.clone();
    rigid_only.rolloff_in_design = false;
    rigid_only.max_iterations = 0;
    let old = run(&rigid_only, &v, &t).unwrap();
    let r = flexible_max_real(&old.gains, 55.0, 20.0);
    println!("assigned on the rigid model: flexible (55 s, 20 deg/s) largest real part {r:.4}");
    assert!(r > 0.5, "{r}");
}

/// A model between grid points behaves like its neighbours.
#[test]
fn off_grid_models_behave_like_their_neighbours() {
    let (v, t) = setup();
    let fin = run(&design("final", &v), &v, &t).unwrap();
    let spec = design("final", &v).spec;
    // judged as the grid is: the design model with the table's roll-off ahead of its inputs
    let at = |ts: f64, p0: f64| {
        let lila = models::lila3d(&v, &t, ts, p0, models::Kind::Rigid).unwrap();
        let plant = synth::rmc::analysed_plant(&fin.gains, &lila);
        synth::closed_loop::analyse(&plant, &gain_matrix(&fin.gains, p0, ts), ts, p0, &spec).unwrap()
    };
    for (ts, p0) in [(50.0, 15.0), (60.0, -5.0), (40.0, 25.0)] {
        let mid = at(ts, p0);
        let (a, b) = (at(ts - 5.0, p0 - 5.0), at(ts + 5.0, p0 + 5.0));
        let lo = a.max_real.min(b.max_real);
        let hi = a.max_real.max(b.max_real);
        assert!(
            mid.max_real >= lo - 0.05 * lo.abs() - 1e-3 && mid.max_real <= hi + 0.05 * hi.abs() + 1e-3,
            "{ts} {p0}: {} not in [{lo}, {hi}]",
            mid.max_real
        );
        // the settling time (a first passage into the 5 % band) does not interpolate; it stays
        // within half a second of the range its neighbours span
        assert!(mid.theta.settling_time_s.is_some(), "{ts} {p0}: θ does not settle");
        let st = |m: &synth::closed_loop::ClosedLoopMetrics| m.theta.settling_time_s.unwrap_or(99.0);
        assert!(
            st(&mid) >= st(&a).min(st(&b)) - 0.5 && st(&mid) <= st(&a).max(st(&b)) + 0.5,
            "{ts} {p0}: settling {} vs {} {}",
            st(&mid),
            st(&a),
            st(&b)
        );
    }
}

/// The (Mu-µ) iteration with the real-µ criterion (gains/final_mu.toml), on the part of the grid
/// where the Step 3 table is least robust (T = 65, 75 s; P0 = ±30 deg/s): step B.1 finds a
/// model with k_max < 1 and its critical triplet (the drift pair the worst parameters carry onto
/// the axis); steps are accepted on the real-µ criterion, and the iteration ends with every
/// model's judged k_max (the smallest of the fitted model's destabilising perturbation, the
/// true closed loop's on the same ray and on the rays of the box's unstable corners) at or above 1 while the three design-file models keep the eigenvalues Step 3
/// assigned (checked
/// on fresh eigenvalues of the final gains). The models the iteration adds are assigned on their
/// analysed plants (roll-off in the loop) and are not re-checked here; an accepted step lowers
/// the grid's total violation, not necessarily the smallest k_max of each step.
#[test]
fn mu_iteration_raises_the_robust_margin_and_keeps_the_treated_eigenvalues() {
    let (v, t) = setup();
    let mut d = design("final_mu", &v);
    d.grid_t_s = vec![65.0, 75.0];
    d.grid_p0_deg_s = vec![-30.0, 30.0];
    let mut initial = d.clone();
    initial.max_iterations = 0;
    let before = run(&initial, &v, &t).unwrap();
    let k_min = |g: &[synth::closed_loop::ClosedLoopMetrics]| {
        nan_min(g.iter().map(|m| m.mu.as_ref().unwrap().judged_k_max().unwrap_or(f64::INFINITY)))
    };
    let out = run(&d, &v, &t).unwrap();
    for l in &out.log {
        println!("{l}");
    }
    println!("smallest judged k_max: {:.4} -> {:.4}", k_min(&before.grid), k_min(&out.grid));
    // every crossing of the fit was followed on the true loop, and the judged value is the smaller
    for m in before.grid.iter().chain(&out.grid) {
        let mu = m.mu.as_ref().unwrap();
        if let Some(k) = mu.k_max_upper {
            assert!(mu.true_ray_checked_to > 0.0, "({} s, {} deg/s): ray not followed", m.t_s, m.p0_deg_s);
            assert!(mu.judged_k_max().unwrap() <= k.min(mu.k_true_on_ray.unwrap_or(f64::INFINITY)));
        }
        // and the true loop was seen at the required box's eight corners, the fit or not
        let c = &mu.corners;
        assert_eq!((c.computed, c.of), (8, 8), "({} s, {} deg/s): {c:?}", m.t_s, m.p0_deg_s);
        assert!(mu.judged_k_max().unwrap_or(f64::INFINITY) <= c.k_true.unwrap_or(f64::INFINITY));
    }
    assert!(k_min(&before.grid) < 1.0, "the Step 3 table is not robust there: {}", k_min(&before.grid));
    let accepted: Vec<_> = out.iterations.iter().filter(|s| s.outcome.contains("accepted")).collect();
    assert!(!accepted.is_empty(), "{:?}", out.iterations);
    assert!(accepted.iter().all(|s| s.criterion == synth::rmc::MU_CRITERION));
    assert!(k_min(&out.grid) >= 1.0, "smallest k_max {}", k_min(&out.grid));
    assert!(out.log.iter().any(|l| l.contains("every model of the grid meets")), "{:?}", out.log);
    // The Step 3 assignments are kept, checked on fresh eigenvalues of the new gains: every
    // eigenvalue of the three design-file models within 1e-6.
    for (tm, (t_s, p0)) in out.treated.iter().zip([(55.0, 0.0), (55.0, 20.0), (85.0, 20.0)]) {
        assert_eq!((tm.t_s, tm.p0_deg_s), (t_s, p0));
        let plant = design_plant(&v, &t, t_s, p0, &out.gains.measurements).unwrap();
        let k = gain_matrix(&out.gains, p0, t_s);
        let ev = (&plant.a + &plant.b * &k * &plant.c).eigenvalues().unwrap();
        for w in &tm.wanted {
            let d = nan_min(ev.iter().map(|z| ((z.re - w.re).powi(2) + (z.im - w.im).powi(2)).sqrt()));
            assert!(d <= 1e-6 * w.norm(), "({t_s} s, {p0} deg/s): {w} missed by {d:e}");
        }
    }
    assert!(out.treated.len() > 3, "the iteration's models join the treated ones");
}

/// `[spec] damping_min_frequency_rad_s` keeps the slow drift pair out of the damping floor: the
/// damping judged is the smallest over the poles at or above that natural frequency, recomputed
/// here from the poles each grid model reports, and the specification follows it: a model meets
/// it exactly when it is stable, that damping reaches the floor and the step-response limits hold.
#[test]
fn damping_floor_applies_above_its_frequency() {
    let (v, t) = setup();
    let mut d = design("final", &v);
    d.grid_t_s = vec![55.0, 75.0];
    d.grid_p0_deg_s = vec![0.0, 30.0];
    d.max_iterations = 0;
    d.spec.min_damping = 0.1;
    d.spec.damping_min_frequency_rad_s = 0.6;
    let out = run(&d, &v, &t).unwrap();
    // the floor judged above the frequency lets a model meet the specification with its drift
    // pair below it: measured (55 s, 30 deg/s), damping 0.067 overall, 0.617 above 0.6 rad/s
    assert!(
        out.grid.iter().any(|m| m.p0_deg_s != 0.0 && m.min_damping < 0.1 && m.meets_spec),
        "no rolling model meets the specification with its drift pair below the floor"
    );
    for m in &out.grid {
        let zeta = |p: &[f64; 2]| -p[0] / p[0].hypot(p[1]);
        let all = nan_min(m.poles.iter().map(zeta));
        let above = nan_min(m.poles.iter().filter(|p| p[0].hypot(p[1]) >= 0.6).map(zeta));
        assert!((m.min_damping - all).abs() < 1e-12 && (m.min_damping_spec - above).abs() < 1e-12, "{m:?}");
        // rolling, the drift pair (at ±j·P0, 0.52 rad/s at 30 deg/s) is below 0.6 rad/s and
        // the least damped; at P0 = 0 the drift poles are real
        assert!(
            m.p0_deg_s == 0.0 || m.min_damping < 0.1 && m.min_damping_spec > m.min_damping,
            "{}: {} {}",
            m.t_s,
            m.min_damping,
            m.min_damping_spec
        );
        let violated = m.min_damping_spec < 0.1
            || m.coupling_theta_to_psi > d.spec.coupling
            || m.coupling_psi_to_theta > d.spec.coupling
            || m.theta.settling_time_s.is_none_or(|s| s > d.spec.settling_s)
            || m.psi.settling_time_s.is_none_or(|s| s > d.spec.settling_s)
            || m.theta.overshoot_pct > d.spec.overshoot_pct
            || m.psi.overshoot_pct > d.spec.overshoot_pct;
        assert_eq!(m.meets_spec, m.stable && !violated, "{m:?}");
    }
}

/// The mirror symmetry `final.toml` relies on (`mirror_p0`), checked on the models themselves:
/// with K(−P0) = S_u K(|P0|) S_y the rigid closed loop at −P0 has the eigenvalues of the one at
/// +P0 (the LILA3D plant at −P0 is the plant at +P0 in the mirror y → −y), to 1e-9 relative, and
/// so does the flexible one. Without the mirror (every gain even in P0) they differ.
#[test]
fn the_mirrored_table_gives_the_same_loops_at_opposite_roll_rates() {
    let (v, t) = setup();
    let fin = run(&design("final", &v), &v, &t).unwrap();
    assert!(fin.gains.mirror.is_some());
    let mut even = fin.gains.clone();
    even.mirror = None;
    let poles = |g: &synth::gains::GainSchedule, t_s: f64, p0: f64, kind: models::Kind| {
        let lila = models::lila3d(&v, &t, t_s, p0, kind).unwrap();
        let plant = synth::rmc::analysed_plant(g, &lila);
        let k = gain_matrix(g, p0, t_s);
        let mut ev: Vec<(f64, f64)> =
            (&plant.a + &plant.b * &k * &plant.c).eigenvalues().unwrap().iter().map(|z| (z.re, z.im)).collect();
        ev.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        ev
    };
    let distance = |a: &[(f64, f64)], b: &[(f64, f64)]| {
        assert_eq!(a.len(), b.len());
        nan_max(a.iter().zip(b).map(|(x, y)| ((x.0 - y.0).hypot(x.1 - y.1)) / x.0.hypot(x.1).max(1.0)))
    };
    for (t_s, p0, kind) in [
        (15.0, 30.0, models::Kind::Rigid),
        (65.0, 10.0, models::Kind::Rigid),
        (95.0, 20.0, models::Kind::Rigid),
        (55.0, 20.0, models::Kind::Flexible),
    ] {
        let d = distance(&poles(&fin.gains, t_s, p0, kind), &poles(&fin.gains, t_s, -p0, kind));
        let d_even = distance(&poles(&even, t_s, p0, kind), &poles(&even, t_s, -p0, kind));
        println!("({t_s} s, ±{p0} deg/s, {kind:?}): mirrored {d:.1e}, every gain even {d_even:.1e}");
        assert!(d < 1e-9, "({t_s} s, ±{p0}): {d:e}");
        assert!(d_even > 1e-4, "({t_s} s, ±{p0}): the even table is as symmetric ({d_even:e})");
    }
    // So are the multi-loop disk margins, at the plant input and output. Until 2026-12-25 they
    // were not on the flexible models: the two identical roll-off filters give an exactly
    // repeated pole pair whose eigenvectors faer returned far off, and the modal frequency
    // response built on them gave α = 0.0067 at (5 s, −30 deg/s) against 0.540 at +30 (0.4253 at
    // (5 s, 0), 0.3160 against 0.3236 at (75 s, ±10)); now such a basis is refused
    // (`analysis::freq::MODAL_RESIDUAL_LIMIT`).
    let omega = analysis::freq::log_grid(1e-3, 1e3, 2000);
    let disk = |t_s: f64, p0: f64| {
        let lila = models::lila3d(&v, &t, t_s, p0, models::Kind::Flexible).unwrap();
        let plant = synth::rmc::analysed_plant(&fin.gains, &lila);
        let k = gain_matrix(&fin.gains, p0, t_s);
        [synth::loops::loop_at_plant_input(&plant, &k), synth::loops::loop_at_plant_output(&plant, &k)]
            .map(|l| analysis::disk_margin::disk_margin_multiloop(&l, &omega).unwrap())
    };
    for (t_s, p0) in [(5.0, 30.0), (75.0, 10.0)] {
        let (plus, minus) = (disk(t_s, p0), disk(t_s, -p0));
        println!("({t_s} s, ±{p0} deg/s, flexible): multi-loop disk margins {plus:?} and {minus:?}");
        for (a, b) in plus.iter().zip(&minus) {
            assert!((a - b).abs() < 1e-6 * a, "({t_s} s, ±{p0}): {plus:?} against {minus:?}");
        }
    }
    let at_zero = disk(5.0, 0.0);
    assert!(at_zero[0] > 0.5, "(5 s, 0): {at_zero:?}");
}

/// What `final.toml` reaches on the rigid grid (T = 5..95 s, P0 = −30..30 deg/s, roll-off in the
/// loop; docs/rmc-results.md): every model stable, the cross-coupling at most 10 % on every
/// model, the damping of every pole above 0.6 rad/s at least 0.3, and every pole below 0.3 the
/// drift pair seen from the rolling body axes: on a rolling model, oscillating at the roll rate
/// itself (within 3 %), none at P0 = 0 (where the drift modes are real).
#[test]
fn final_table_meets_the_damping_floor_and_the_coupling_limit_on_the_grid() {
    let (v, t) = setup();
    let d = design("final", &v);
    let fin = run(&d, &v, &t).unwrap();
    assert_eq!(fin.grid.len(), 70);
    let coupling = |m: &synth::closed_loop::ClosedLoopMetrics| m.coupling_theta_to_psi.max(m.coupling_psi_to_theta);
    for m in &fin.grid {
        assert!(m.stable, "({} s, {} deg/s)", m.t_s, m.p0_deg_s);
        let zeta = nan_min(
            m.poles
                .iter()
                .map(|p| (p[0].hypot(p[1]), -p[0] / p[0].hypot(p[1])))
                .filter(|(w, _)| *w >= 0.6)
                .map(|(_, z)| z),
        );
        assert!(zeta >= 0.3, "({} s, {} deg/s): damping {zeta} above 0.6 rad/s", m.t_s, m.p0_deg_s);
        let p0_rad_s = m.p0_deg_s.abs().to_radians();
        for p in m.poles.iter().filter(|p| -p[0] / p[0].hypot(p[1]) < 0.3) {
            assert!(
                p0_rad_s > 0.0 && (p[1].abs() - p0_rad_s).abs() <= 0.03 * p0_rad_s,
                "({} s, {} deg/s): pole {:?} below the damping floor is not the drift pair at ±jP0",
                m.t_s,
                m.p0_deg_s,
                p
            );
        }
        assert!(coupling(m) <= 0.10, "({} s, {} deg/s): coupling {}", m.t_s, m.p0_deg_s, coupling(m));
    }
    let worst = nan_max(fin.grid.iter().map(coupling));
    println!("final.toml: worst coupling {worst:.4}");
}
