//! Evidence for the simulator's launcher (docs/simulator.md).

use nalgebra::Vector3;

use super::launcher::{Launcher, LauncherConfig, NozzleMount};
use super::modes::bending_frequencies_rad_s;
use super::segments::RotaryInertia;
use crate::flex::bending_modes;
use crate::multibody::testutil::nan_max;
use crate::vehicle::Vehicle;

fn config(segments: usize, rotary: RotaryInertia) -> LauncherConfig {
    LauncherConfig { segments, rotary_inertia: rotary, nozzle: NozzleMount::Locked, ..LauncherConfig::default() }
}

/// The segment chain's first three bending frequencies against the data
/// file's beam (Hermite finite elements, `flex::bending_modes`) at
/// T = 5, 55, 95 s, the nozzle locked at the pivot (the beam carries it as
/// a point mass). (1) The Euler–Bernoulli chain (no section rotary
/// inertia, as the beam), 40 segments, no calibration: within 0.3 %.
/// (2) The flight configuration (20 segments, section rotary inertia
/// `ixx/2` per segment): calibrated 5 s earlier (T = 0, 50, 90: the flight
/// recalibrates every 5 s), masses then burnt to T: within 2 %; and the
/// same with 12 segments (measured within 0.4 %; 6 segments miss mode 3 at
/// 95 s by 2.2 %).
#[test]
fn sim_bending_frequencies_match_the_beam_within_2_percent() {
    let v = Vehicle::embedded().unwrap();
    let g = Vector3::new(-9.81, 0.0, 0.0);
    for &t in &[5.0, 55.0, 95.0] {
        let beam: Vec<f64> = bending_modes(&v, t).unwrap().iter().map(|m| m.omega_rad_s).collect();
        let l = Launcher::build(&v, t, config(40, RotaryInertia::EulerBernoulli), g).unwrap();
        let sim = bending_frequencies_rad_s(&l, 3).unwrap();
        let err: Vec<f64> = sim.iter().zip(&beam).map(|(s, b)| (s - b) / b).collect();
        println!("EB 40 T={t}: beam {beam:.3?} sim {sim:.3?} rel {err:.4?}");
        assert!(err.iter().all(|e| e.abs() < 0.003), "{err:?}");
        // the flight configuration, uncalibrated and calibrated at T − 5 s
        let mut l = Launcher::build(&v, t - 5.0, config(20, RotaryInertia::FromRollInertia), g).unwrap();
        {
            // the coarser chain that Monte Carlo campaigns may fly (`--segments 12`)
            let mut l12 = Launcher::build(&v, t - 5.0, config(12, RotaryInertia::FromRollInertia), g).unwrap();
            let fit = l12.calibrate(&v, t - 5.0).unwrap();
            l12.update_mass(&v, t).unwrap();
            let cal = bending_frequencies_rad_s(&l12, 3).unwrap();
            let cal_err: Vec<f64> = cal.iter().zip(&beam).map(|(s, b)| (s - b) / b).collect();
            println!("flight 12 T={t}: calibrated at T-5 (fit {fit:.1e}) rel {cal_err:.4?}");
            assert!(fit < 1e-4 && cal_err.iter().all(|e| e.abs() < 0.02), "12 segments, T = {t}: {fit}, {cal_err:?}");
        }
        l.update_mass(&v, t).unwrap();
        let raw = bending_frequencies_rad_s(&l, 3).unwrap();
        let raw_err: Vec<f64> = raw.iter().zip(&beam).map(|(s, b)| (s - b) / b).collect();
        let fit = l.calibrate(&v, t - 5.0).unwrap();
        l.update_mass(&v, t).unwrap();
        let cal = bending_frequencies_rad_s(&l, 3).unwrap();
        let cal_err: Vec<f64> = cal.iter().zip(&beam).map(|(s, b)| (s - b) / b).collect();
        println!("flight 20 T={t}: uncalibrated rel {raw_err:.4?}; calibrated at T-5 (fit {fit:.1e}) sim {cal:.3?} rel {cal_err:.4?}, profile {:.4?}", l.stiffness_profile);
        assert!(fit < 1e-4, "{fit}");
        assert!(cal_err.iter().all(|e| e.abs() < 0.02), "{cal_err:?}");
        // and without calibration the rotary inertia puts mode 2 below 2 %
        assert!(raw_err[1] < -0.02, "{raw_err:?}");
    }
}

/// The chain's total mass equals the data file's mass at T, and its rigid pitch inertia about
/// the centre of mass the data file's iyy within 0.5 % (measured 0.30 to 0.37 % below: the
/// segments' floor ixx_seg/2 stands for the cross-section term, which the data file takes as
/// m r²/4). The rigid launcher's one body and the modal launcher's reference body take their
/// pitch inertia from iyy itself (`carry_data_pitch_inertia`): with the nozzle they have it to
/// rounding (before, the beam's axial distribution alone left them 1.3 to 1.6 % below).
#[test]
fn sim_launcher_mass_properties_match_the_data_file() {
    let v = Vehicle::embedded().unwrap();
    for &t in &[0.0, 55.0, 107.0] {
        let l = Launcher::build(&v, t, LauncherConfig::default(), Vector3::zeros()).unwrap();
        let mp = v.mass_properties(t);
        let m = l.mass_kg();
        println!("T={t}: mass {m} data {}", mp.mass_kg);
        assert!((m - mp.mass_kg).abs() < 0.005 * mp.mass_kg);
        // the modal launcher (its reference body one segment of the same beam, the massless
        // node, the same nozzle) has the chain's mass and centre of mass, built at lift-off and
        // burnt to T as in flight
        let cfg = LauncherConfig {
            segments: 1,
            structure: super::launcher::Structure::Modal { modes_per_plane: 3 },
            ..LauncherConfig::default()
        };
        let mut modal = Launcher::build(&v, 0.0, cfg, Vector3::zeros()).unwrap();
        modal.update_mass(&v, t).unwrap();
        assert!((modal.mass_kg() - m).abs() < 1e-9 * m, "modal {} chain {m}", modal.mass_kg());
        let com = |l: &Launcher| {
            let mut ws = crate::multibody::Workspace::new(&l.model);
            crate::multibody::center_of_mass(&l.model, &mut ws, &l.model.neutral_q()).unwrap().1
        };
        let (c_modal, c_chain) = (com(&modal), com(&l));
        assert!((c_modal - c_chain).norm() < 1e-9 * (1.0 + c_chain.norm()), "{c_modal:?} vs {c_chain:?}");
        // The rigid pitch inertia about the centre of mass, from the kinetic energy of a unit
        // pitch rate about it with every joint still (the free joint's v = [ω; v_origin] in
        // its own axes, the base at the neutral pose: v_origin = c × ω).
        let pitch_inertia = |l: &Launcher| {
            let mut ws = crate::multibody::Workspace::new(&l.model);
            let q = l.model.neutral_q();
            let c = com(l);
            let w = Vector3::new(0.0, 1.0, 0.0);
            let mut v = vec![0.0; l.model.nv()];
            v[..3].copy_from_slice(w.as_slice());
            v[3..6].copy_from_slice(c.cross(&w).as_slice());
            2.0 * crate::multibody::kinetic_energy(&l.model, &mut ws, &q, &v).unwrap()
        };
        // the rigid launcher (one segment), built at lift-off and burnt to T, and built at T
        let rigid_cfg = LauncherConfig { segments: 1, ..LauncherConfig::default() };
        let mut rigid = Launcher::build(&v, 0.0, rigid_cfg, Vector3::zeros()).unwrap();
        rigid.update_mass(&v, t).unwrap();
        let rigid_at_t = Launcher::build(&v, t, rigid_cfg, Vector3::zeros()).unwrap();
        let (iyy_chain, iyy_modal) = (pitch_inertia(&l), pitch_inertia(&modal));
        let (iyy_rigid, iyy_rigid_built) = (pitch_inertia(&rigid), pitch_inertia(&rigid_at_t));
        let iyy = mp.iyy_kg_m2;
        println!(
            "T={t}: pitch inertia about the centre of mass: chain {iyy_chain:.6e}, modal {iyy_modal:.6e}, \
             rigid {iyy_rigid:.6e} (built at T {iyy_rigid_built:.6e}), data {iyy:.6e}"
        );
        assert!((iyy_chain - iyy).abs() < 0.005 * iyy, "chain {iyy_chain} data {iyy}");
        for (name, got) in [("modal", iyy_modal), ("rigid", iyy_rigid), ("rigid built at T", iyy_rigid_built)] {
            assert!((got - iyy).abs() < 1e-9 * iyy, "{name} {got} data {iyy}");
        }
    }
}

/// `update_mass` blends the segments' moments from the dry and full beams by the propellant
/// fill; cutting the beam of that time again (`beam_at`, `discretise`) must give the same
/// segments, to rounding, at any time (built at lift-off, updated through the burn). The one
/// body of the rigid launcher takes its pitch inertia from the data file's iyy
/// (`carry_data_pitch_inertia`) both at the build and at every update: there the reference is
/// a launcher built at T.
#[test]
fn sim_mass_update_blend_equals_a_fresh_cut_of_the_beam() {
    use super::segments::discretise;
    let v = Vehicle::embedded().unwrap();
    for segments in [1, 7, 20] {
        let cfg = LauncherConfig { segments, ..LauncherConfig::default() };
        let mut l = Launcher::build(&v, 0.0, cfg, Vector3::zeros()).unwrap();
        for t in [0.0, 13.7, 55.0, 96.3, 110.0] {
            l.update_mass(&v, t).unwrap();
            let roll = v.mass_properties(t).ixx_kg_m2 - l.nozzle_mass.pitch_inertia_kg_m2;
            let beam = crate::flex::beam_at(&v, t).unwrap();
            let nozzle = beam.point_masses.iter().position(|p| p.mass_kg == l.nozzle_mass.mass_kg).unwrap();
            let fresh = if segments == 1 {
                Launcher::build(&v, t, cfg, Vector3::zeros()).unwrap().chain.segments
            } else {
                discretise(&beam, segments, &[nozzle], roll, cfg.rotary_inertia).segments
            };
            assert_eq!(fresh.len(), segments);
            let mut worst = 0.0f64;
            for (a, b) in l.chain.segments.iter().zip(&fresh) {
                for (x, y) in [
                    (a.mass_kg, b.mass_kg),
                    (a.cg_station_m, b.cg_station_m),
                    (a.pitch_inertia_kg_m2, b.pitch_inertia_kg_m2),
                    (a.roll_inertia_kg_m2, b.roll_inertia_kg_m2),
                ] {
                    worst = nan_max([worst, (x - y).abs() / y.abs()]);
                }
            }
            assert!(worst < 1e-11, "{segments} segments, T = {t} s: {worst:e}");
        }
    }
}

/// The plane a step response is read in: the pitch nozzle's step and (θ, q) at the IMU, or the
/// yaw nozzle's and (ψ, r).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Plane {
    Pitch,
    Yaw,
}

/// Run the simulator at frozen mass from the nominal state at `t0`, with a
/// constant command, for `duration_s`; samples (t, θ, q) of the IMU every
/// 10 ms, (t, ψ, r) in the yaw plane.
fn run_frozen(
    v: &Vehicle,
    t0: f64,
    command_rad: [f64; 2],
    duration_s: f64,
    segments: usize,
    structure: super::launcher::Structure,
    plane: Plane,
) -> Vec<[f64; 3]> {
    use crate::multibody::Rk4;
    use crate::trajectory::Trajectory;
    let tr = Trajectory::integrate(v).unwrap();
    let l =
        Launcher::build(v, t0, LauncherConfig { segments, structure, ..LauncherConfig::default() }, Vector3::zeros())
            .unwrap();
    let mut f = super::flight::Flight::new(v, l, super::environment::Environment::default());
    f.frozen_time_s = Some(t0);
    f.command_rad = command_rad;
    let mut x = f.initial_state(&tr, t0);
    let mut rk = Rk4::new(x.len());
    let h = 5e-4;
    let mut out = Vec::new();
    let steps = (duration_s / h).round() as usize;
    for k in 0..=steps {
        if k % 20 == 0 {
            let m = f.imu(t0 + k as f64 * h, &x).unwrap();
            out.push(match plane {
                Plane::Pitch => [k as f64 * h, m.theta_rad, m.rate_rad_s[1]],
                Plane::Yaw => [k as f64 * h, m.psi_rad, m.rate_rad_s[2]],
            });
        }
        if k < steps {
            f.step(&mut rk, t0 + k as f64 * h, &mut x, h).unwrap();
        }
    }
    out
}

/// The step response of `ẋ = A x + b` from rest (RK4, 1 ms), sampled every 10 ms as
/// (t, y₀, y₁) with `y_k = c_k · x + d_k`.
fn linear_step_response(a: &[Vec<f64>], b: &[f64], c: [&[f64]; 2], d: [f64; 2], duration_s: f64) -> Vec<[f64; 3]> {
    let n = b.len();
    let f = |x: &[f64]| -> Vec<f64> {
        (0..n).map(|i| a[i].iter().zip(x).map(|(p, q)| p * q).sum::<f64>() + b[i]).collect()
    };
    let y = |x: &[f64], k: usize| c[k].iter().zip(x).map(|(p, q)| p * q).sum::<f64>() + d[k];
    let (h, steps) = (1e-3, (duration_s / 1e-3).round() as usize);
    let mut x = vec![0.0; n];
    let mut out = Vec::new();
    for k in 0..=steps {
        if k % 10 == 0 {
            out.push([k as f64 * h, y(&x, 0), y(&x, 1)]);
        }
        let k1 = f(&x);
        let x2: Vec<f64> = x.iter().zip(&k1).map(|(a, b)| a + 0.5 * h * b).collect();
        let k2 = f(&x2);
        let x3: Vec<f64> = x.iter().zip(&k2).map(|(a, b)| a + 0.5 * h * b).collect();
        let k3 = f(&x3);
        let x4: Vec<f64> = x.iter().zip(&k3).map(|(a, b)| a + h * b).collect();
        let k4 = f(&x4);
        for i in 0..n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    out
}

/// The names of a plane's nozzle command (flexible model), deflection (rigid model) and outputs.
fn plane_names(plane: Plane) -> (&'static str, &'static str, [&'static str; 2]) {
    match plane {
        Plane::Pitch => ("delta_c", "delta", ["theta", "q"]),
        Plane::Yaw => ("eps_c", "eps", ["psi", "r"]),
    }
}

/// The flexible LILA3D's (t, θ, q) response to a commanded pitch-nozzle step of `step_rad`
/// through its own actuator states, over 3 s (as [`linear_step_response`]); (t, ψ, r) to the
/// yaw nozzle's.
fn flexible_lila3d_step(lin: &analysis::StateSpace, step_rad: f64, plane: Plane) -> Vec<[f64; 3]> {
    let (command, _, outputs) = plane_names(plane);
    let n = lin.a.nrows();
    let iu = lin.inputs.iter().position(|s| s == command).unwrap();
    let out = |name: &str| lin.outputs.iter().position(|s| s == name).unwrap();
    let (ith, iq) = (out(outputs[0]), out(outputs[1]));
    let a: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| lin.a[(i, j)]).collect()).collect();
    let b: Vec<f64> = (0..n).map(|i| lin.b[(i, iu)] * step_rad).collect();
    let c = [ith, iq].map(|o| (0..n).map(|j| lin.c[(o, j)]).collect::<Vec<f64>>());
    linear_step_response(&a, &b, [&c[0], &c[1]], [lin.d[(ith, iu)] * step_rad, lin.d[(iq, iu)] * step_rad], 3.0)
}

/// The rigid LILA3D's (t, θ, q) response to the same step, driven through the data file's
/// second-order actuator (Eq. 3-14: δ̈ = ω²(δ_c − δ) − 2ζω δ̇), whose δ the rigid model takes
/// as its input: the state [x; δ; δ̇] (ε in the yaw plane).
fn rigid_lila3d_step(v: &Vehicle, lin: &analysis::StateSpace, step_rad: f64, plane: Plane) -> Vec<[f64; 3]> {
    let (_, deflection, outputs) = plane_names(plane);
    let n = lin.a.nrows();
    let iu = lin.inputs.iter().position(|s| s == deflection).unwrap();
    let out = |name: &str| lin.outputs.iter().position(|s| s == name).unwrap();
    let (ith, iq) = (out(outputs[0]), out(outputs[1]));
    let (w, z) = (v.actuator.natural_frequency_rad_s, v.actuator.damping_ratio);
    let mut a = vec![vec![0.0; n + 2]; n + 2];
    for (i, row) in a.iter_mut().enumerate().take(n) {
        for (j, aij) in row.iter_mut().enumerate().take(n) {
            *aij = lin.a[(i, j)];
        }
        row[n] = lin.b[(i, iu)];
    }
    a[n][n + 1] = 1.0;
    a[n + 1][n] = -w * w;
    a[n + 1][n + 1] = -2.0 * z * w;
    let mut b = vec![0.0; n + 2];
    b[n + 1] = w * w * step_rad;
    let c = [ith, iq].map(|o| {
        let mut row: Vec<f64> = (0..n).map(|j| lin.c[(o, j)]).collect();
        row.extend([lin.d[(o, iu)], 0.0]);
        row
    });
    linear_step_response(&a, &b, [&c[0], &c[1]], [0.0, 0.0], 3.0)
}

/// The simulator's step response (`stepped − base`, samples of [`run_frozen`]) against the linear
/// one: per output (θ, q) and window (1, 2, 3 s), the largest |sim − lin| relative to the linear
/// response's peak over the window.
fn step_errors(
    label: &str,
    base: &[[f64; 3]],
    stepped: &[[f64; 3]],
    lin: &[[f64; 3]],
) -> std::collections::HashMap<(&'static str, usize), f64> {
    let mut err_of = std::collections::HashMap::new();
    for (c, name) in [(1, "theta"), (2, "q")] {
        for window_s in [1, 2, 3] {
            let n_w = lin.iter().filter(|s| s[0] <= window_s as f64 + 1e-9).count();
            let peak = nan_max(lin[..n_w].iter().map(|s| s[c].abs()));
            let err = nan_max(
                base[..n_w].iter().zip(&stepped[..n_w]).zip(&lin[..n_w]).map(|((b, s), l)| (s[c] - b[c] - l[c]).abs()),
            );
            println!(
                "{label}, {name} over {window_s} s: linear peak {peak:e}, max |sim - lin| / peak {:.4}",
                err / peak
            );
            err_of.insert((name, window_s), err / peak);
        }
    }
    err_of
}

/// The simulator's response to a 0.1 deg commanded nozzle step, at a frozen flight time with the
/// mass held, against the flexible LILA3D model's: θ and q at the IMU, as the difference of two
/// simulator runs (with and without the step, same initial state), against the linear model's
/// step response (RK4, 1 ms); the error is the largest |sim − lin| over a window relative to the
/// linear response's peak over it.
///
/// The simulator freezes the mass, not the trajectory: its vehicle keeps accelerating and
/// climbing, so its dynamic pressure moves while LILA3D's is that of the trim point. At the
/// nominal's maximum dynamic pressure (T = 50 s) q̄ is stationary and the comparison isolates the
/// models: within 5 % over 2 and 3 s (measured 2026-12-25, the load quadrature exact on the
/// load distribution's stations: θ 2.8 % and 1.2 %, q 3.3 % and 1.7 %; over the first second,
/// where the response is small and the bending and the nozzle's 15 Hz servo mode, absent from
/// LILA3D, weigh most, q 6.8 %; with three Gauss points per segment across the distribution's
/// kinks, before: θ 2.4 and 0.8 %, q 2.9 and 2.7 %). The airframe is aerodynamically unstable there and
/// the open-loop response diverges: θ reaches 3.2 deg at 2 s and 21 deg at 3 s (the simulator's
/// normal force is proportional to the local lateral air velocity, so it stays close to the
/// linear model at those incidences). At T = 15 s (V ≈ 150 m/s, 13 m/s² of acceleration: q̄ +50 % in 3 s) the
/// gap grows with the window: θ 1.5 / 2.4 / 8.0 %, q 9.7 / 8.7 / 17 % over 1 / 2 / 3 s.
/// The 12-segment chain at 50 s meets the same 5 % (θ 3.8 and 2.6 %, q 4.3 and 1.6 % over 2 and
/// 3 s; 4.0, 2.9, 4.5 and 1.8 % before the exact quadrature; on 2026-12-22 10 segments gave
/// 2.8, 0.9, 3.1, 3.0 % and 6 segments missed with q 5.4 % over 3 s). The two structures now
/// agree with each other closer than with LILA3D: over 2 and 3 s the 20-segment chain's θ 2.8
/// and 1.2 %, q 3.3 and 1.7 %, the modal body's 2.9 and 1.5 %, 3.3 and 1.2 %.
/// That agreement is partly a compensation (`sim_rigid_nozzle_step_matches_rigid_lila3d` says
/// by what probes): the simulator's flight condition moves on (ρ|V| falls) while LILA3D's is
/// frozen, and what the flexible structures add over the one rigid body, which the flexible
/// LILA3D does not show, makes up for it. With ρ and |V| of the loads held, the 20-segment chain is θ 9.6
/// / 20.6 % and q 13.4 / 26.6 % off over 2 / 3 s.
///
/// The modal launcher at 50 s: θ 1.1 / 2.9 / 1.5 %, q 6.6 / 3.3 / 1.2 % over 1 / 2 / 3 s
/// (2026-12-25), since its load quadrature is exact on the vehicle's tables (`flight::modal_load_points`).
/// With the ten equal intervals of three Gauss points it had before, q over 3 s was 5.04 %: the
/// open-loop divergence amplifies the quadrature's error on the centre of pressure (the same
/// figure with 20, 40, 80 and 160 such intervals: 2.1, 1.5, 1.26, 1.22 %).
#[test]
fn sim_nozzle_step_matches_flexible_lila3d() {
    use crate::lila3d::{lila3d, Kind};
    use crate::trajectory::Trajectory;
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let step = 0.1_f64.to_radians();
    use super::launcher::Structure;
    let (chain, modal) = (Structure::SegmentChain, Structure::Modal { modes_per_plane: 3 });
    for (t0, segments, structure) in [(50.0, 20, chain), (15.0, 20, chain), (50.0, 12, chain), (50.0, 1, modal)] {
        let base = run_frozen(&v, t0, [0.0, 0.0], 3.0, segments, structure, Plane::Pitch);
        let stepped = run_frozen(&v, t0, [step, 0.0], 3.0, segments, structure, Plane::Pitch);
        let lin_out = flexible_lila3d_step(&lila3d(&v, &tr, t0, 0.0, Kind::Flexible).unwrap().ss, step, Plane::Pitch);
        let err_of =
            step_errors(&format!("{segments} segments ({structure:?}), T = {t0} s"), &base, &stepped, &lin_out);
        if t0 == 50.0 {
            for w in [2, 3] {
                assert!(
                    err_of[&("theta", w)] < 0.05 && err_of[&("q", w)] < 0.05,
                    "T = {t0} s, {structure:?}: {err_of:?}"
                );
            }
        } else {
            assert!(err_of[&("theta", 2)] < 0.05, "{err_of:?}");
            assert!(err_of[&("theta", 3)] < 0.10, "{err_of:?}");
            assert!(err_of[&("q", 3)] < 0.20, "{err_of:?}");
        }
    }
}

/// The rigid launcher (`--rigid`, one body) against the rigid LILA3D model at T = 50 s: the same
/// 0.1 deg commanded nozzle step, the linear model driven through the data file's second-order
/// actuator (Eq. 3-14: δ̈ = ω²(δ_c − δ) − 2ζω δ̇, ω = 40 rad/s, ζ = 0.7), which the rigid LILA3D
/// takes as its input. The simulator keeps what that cascade lacks: the nozzle's 15 Hz servo
/// mode and its inertia (tail-wags-dog).
///
/// Measured 2026-12-25: θ 2.1 / 4.2 / 9.7 %, q 2.0 / 6.2 / 13.9 % over 1 / 2 / 3 s (the same with
/// a 0.01 deg step: not the large angles). Held to 5 % in θ and 7 % in q over 2 s, 11 % and 15 %
/// over 3 s. With the three Gauss points per whole segment of before that day, across the load
/// distribution's kinks, the same test gives θ 13.2 / 23.5 % and q 19.1 / 27.6 % over 2 / 3 s,
/// and fails.
///
/// What the rest of the gap is made of, by probes (2026-12-25):
/// - Not the loads. The rigid and the 20-segment launchers carry the same aerodynamic loads at
///   the same rigid-body state, and M_w and M_q are LILA3D's within 0.2 % (1.9399e4 against
///   1.9443e4 N m s/m, −3.385e5 against −3.392e5 N m s/rad).
/// - Mostly the flight condition. The simulator flies on at frozen mass, climbing and
///   accelerating, so the ρ|V| of its loads falls while LILA3D sits at its trim point. Holding ρ
///   and |V| of the loads at their initial values brought this launcher to θ 1.3 / 5.8 %, q 3.1 /
///   8.5 % over 2 / 3 s; with the nozzle's centre of mass also at the pivot (no tail-wags-dog),
///   to 0.4 / 4.5 % and 2.0 / 6.9 %.
/// - The same hold moves the 20-segment chain away from the flexible LILA3D, to θ 9.6 / 20.6 %
///   and q 13.4 / 26.6 %. So the chain's and the modal body's agreement with LILA3D
///   (`sim_nozzle_step_matches_flexible_lila3d`) is a compensation: what their flexibility adds
///   (+11 % in θ at 3 s over this one body, with the flight condition as it is) against the
///   flight condition. The flexible LILA3D's flexibility adds next to nothing: its unstable pole
///   equals the rigid one's to four digits, 1.8033 rad/s, and its 3 s response is within 1 %.
///   That is the design model's simplification: the paper's bending equations (Eq. 3-6, 3-7)
///   neglect the aeroelastic effects, and LILA3D follows them, where the simulator loads the
///   deformed, moving structure. `sim_flexibility_increment_matches_aeroelastic_lila3d` checks
///   that destabilisation against LILA3D with the aeroelastic coupling.
#[test]
fn sim_rigid_nozzle_step_matches_rigid_lila3d() {
    use crate::lila3d::{lila3d, Kind};
    use crate::trajectory::Trajectory;
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let (t0, step) = (50.0, 0.1_f64.to_radians());
    let chain = super::launcher::Structure::SegmentChain;
    let base = run_frozen(&v, t0, [0.0, 0.0], 3.0, 1, chain, Plane::Pitch);
    let stepped = run_frozen(&v, t0, [step, 0.0], 3.0, 1, chain, Plane::Pitch);
    let lin_out = rigid_lila3d_step(&v, &lila3d(&v, &tr, t0, 0.0, Kind::Rigid).unwrap().ss, step, Plane::Pitch);
    let err_of = step_errors("rigid launcher, T = 50 s", &base, &stepped, &lin_out);
    for (w, theta_max, q_max) in [(2, 0.05, 0.07), (3, 0.11, 0.15)] {
        assert!(err_of[&("theta", w)] < theta_max && err_of[&("q", w)] < q_max, "{err_of:?}");
    }
}

/// With gravity, aerodynamics, thrust and every damper off (structure and gimbal servo), the mass
/// frozen and the actuators at rest, the flexible launcher (10 segments, the nozzle on its sprung
/// gimbal) is a free conservative system: energy (kinetic plus joint springs) and spatial
/// momentum are held to 1e-6 relative over 100 s. Started tumbling (body rates 0.05, 0.02,
/// −0.03 rad/s) with bending rates in a first-mode shape. RK4 at 0.25 ms: measured, the energy
/// drifts by 3.1e-7 (linearly in time: RK4's numerical damping of the oscillating joints); at the
/// flight's 0.5 ms it drifts by 1.6e-6, the momenta by 1.4e-11 either way. The same for the modal
/// launcher (three modes per plane on the modal joint, their damping off too) at the flight's
/// 1 ms: energy 2.1e-7, momenta 2.7e-13.
#[test]
fn sim_free_flexible_launcher_conserves_energy_and_momentum() {
    use super::launcher::Structure;
    let (e, l, p) = free_flight_drift(Structure::SegmentChain, 10, 2.5e-4);
    println!("chain, 100 s free flight: energy {e:e}, angular momentum {l:e}, linear momentum {p:e}");
    assert!(e <= 1e-6 && l <= 1e-6 && p <= 1e-6, "drift: energy {e:e}, L {l:e}, p {p:e}");
    let (e, l, p) = free_flight_drift(Structure::Modal { modes_per_plane: 3 }, 1, 1e-3);
    println!("modal, 100 s free flight: energy {e:e}, angular momentum {l:e}, linear momentum {p:e}");
    assert!(e <= 1e-6 && l <= 1e-6 && p <= 1e-6, "drift: energy {e:e}, L {l:e}, p {p:e}");
}

/// The nozzle's gimbal at its 15 Hz, undamped: the free launchers' conservative mount.
const UNDAMPED_GIMBAL: NozzleMount =
    NozzleMount::Gimbal { omega_rad_s: 2.0 * std::f64::consts::PI * 15.0, damping_ratio: 0.0 };

/// A free launcher of `cfg` at flight time `t0`: structural damping off, mass frozen, no gravity,
/// loads or thrust.
fn free_launcher(v: &Vehicle, t0: f64, cfg: LauncherConfig) -> super::flight::Flight<'_> {
    let cfg = LauncherConfig { bending_damping_scale: 0.0, ..cfg };
    let l = Launcher::build(v, t0, cfg, Vector3::zeros()).unwrap();
    let mut f = super::flight::Flight::new(v, l, super::environment::Environment::default());
    f.frozen_time_s = Some(t0);
    f.gravity = false;
    f.aero_on = false;
    f.thrust_on = false;
    f
}

/// The worst relative drifts of energy, angular and linear momentum over 100 s of free flight
/// (the conditions of the test above) at step `h`.
fn free_flight_drift(structure: super::launcher::Structure, segments: usize, h: f64) -> (f64, f64, f64) {
    use super::flight::Flight;
    use crate::multibody::energy::{kinetic_energy, potential_energy, spatial_momentum};
    use crate::multibody::{Rk4, Workspace};
    use crate::trajectory::Trajectory;
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let t0 = 55.0;
    let cfg = LauncherConfig { segments, structure, nozzle: UNDAMPED_GIMBAL, ..LauncherConfig::default() };
    let mut f = free_launcher(&v, t0, cfg);
    let mut x = f.initial_state(&tr, t0);
    let (nq, nv) = (f.nq(), f.launcher.model.nv());
    // The free joint's velocity [ω; v] first: tumbling, no translation.
    x[nq..nq + 6].copy_from_slice(&[0.05, 0.02, -0.03, 0.0, 0.0, 0.0]);
    let joints = nv - 6;
    for k in 0..joints {
        let shape = (std::f64::consts::PI * (k as f64 + 0.5) / joints as f64).sin();
        x[nq + 6 + k] = 0.02 * shape;
    }
    // The actuators held where they start, so that the gimbal springs' anchors do not move.
    let a = nq + nv;
    f.command_rad = [x[a], x[a + 2]];
    x[a + 1] = 0.0;
    x[a + 3] = 0.0;
    let mut ws = Workspace::new(&f.launcher.model);
    let mut measure = |f: &Flight, x: &[f64]| {
        let (q, vel) = (&x[..nq], &x[nq..nq + nv]);
        let e = kinetic_energy(&f.launcher.model, &mut ws, q, vel).unwrap()
            + potential_energy(&f.launcher.model, &mut ws, q).unwrap();
        let h = spatial_momentum(&f.launcher.model, &mut ws, q, vel).unwrap();
        (e, Vector3::new(h[0], h[1], h[2]), Vector3::new(h[3], h[4], h[5]))
    };
    let (e0, l0, p0) = measure(&f, &x);
    assert!(e0 > 0.0 && l0.norm() > 0.0 && p0.norm() > 0.0);
    let mut rk = Rk4::new(x.len());
    let (mut worst_e, mut worst_l, mut worst_p) = (0.0_f64, 0.0_f64, 0.0_f64);
    let steps = (100.0 / h).round() as usize;
    for k in 0..steps {
        f.step(&mut rk, t0 + k as f64 * h, &mut x, h).unwrap();
        if k % (steps / 100) == steps / 100 - 1 {
            let (e, l, p) = measure(&f, &x);
            worst_e = worst_e.max((e - e0).abs() / e0);
            worst_l = worst_l.max((l - l0).norm() / l0.norm());
            worst_p = worst_p.max((p - p0).norm() / p0.norm());
        }
    }
    (worst_e, worst_l, worst_p)
}

/// The chain's stiffest local modes rise as the propellant burns and turn overdamped: with the
/// flight configuration (20 segments, built at lift-off, burnt and recalibrated as in flight) the
/// linearised chain's spectral radius is beyond RK4's stability limit at the default 0.5 ms
/// step late in the burn, where an uncut run blew up within 0.2 s (docs/simulator.md).
/// `Flight::step` cuts the step there, and only there: one RK4 step per 0.5 ms at 50 s, two or
/// more at 99 s, and a 1 s run at 99 s (mass frozen, nozzle held) then stays quiet.
#[test]
fn sim_step_is_cut_where_the_chain_outruns_rk4() {
    use super::flight::{Flight, RK4_STABLE_H_RHO};
    use super::modes::{chain_frequencies_rad_s, chain_spectral_radius_rad_s};
    use crate::multibody::Rk4;
    use crate::trajectory::Trajectory;
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let h = 5e-4;
    let mut cut = Vec::new();
    for t in [50.0, 99.0] {
        let mut l = Launcher::build(&v, 1.0, LauncherConfig::default(), Vector3::zeros()).unwrap();
        l.update_mass(&v, t).unwrap();
        l.calibrate(&v, t).unwrap();
        let rho = chain_spectral_radius_rad_s(&l).unwrap();
        let w = *chain_frequencies_rad_s(&l).unwrap().last().unwrap();
        let mut f = Flight::new(&v, l, super::environment::Environment::default());
        f.frozen_time_s = Some(t);
        let n = f.substeps(t, h).unwrap();
        println!(
            "T = {t} s: highest frequency {w:.0} rad/s, spectral radius {rho:.0} rad/s, h·ρ = {:.2}: {n} RK4 steps",
            h * rho
        );
        assert!(rho >= w * (1.0 - 1e-9) && (h / n as f64) * rho <= RK4_STABLE_H_RHO + 1e-12);
        cut.push((rho, n));
        if t == 99.0 {
            let mut x = f.initial_state(&tr, t);
            let mut rk = Rk4::new(x.len());
            let mut q_max: f64 = 0.0;
            for k in 0..2000 {
                f.step(&mut rk, t + k as f64 * h, &mut x, h).unwrap();
                q_max = q_max.max(f.imu(t, &x).unwrap().rate_rad_s[1].abs());
            }
            println!("1 s at 99 s: |q| up to {q_max:.2e} rad/s");
            assert!(x.iter().all(|s| s.is_finite()) && q_max < 1e-2, "q up to {q_max} rad/s");
        }
    }
    assert_eq!(cut[0].1, 1, "no extra cost mid-flight: {cut:?}");
    assert!(h * cut[1].0 > 8f64.sqrt() && cut[1].1 >= 2, "{cut:?}");
}

/// Chains of 4 to 16 segments at 1 s: the stiffness calibration either reaches the beam's first
/// three frequencies within 2 % or a flight on that chain fails with the calibration's error,
/// and the spectral radius returns, at the highest undamped frequency or above it (within 1 %: a
/// lightly damped mode has |λ| = ω at proportional damping; an overdamped one, late in the
/// burn, exceeds it). Before 2026-12-22 `synth validate --segments 10` hung in nalgebra's Schur
/// iteration, and the undamped Newton of the calibration left NaN profiles at 10 segments.
#[test]
fn sim_coarse_chains_calibrate_or_fail_loudly() {
    use super::flight::Flight;
    use super::modes::{chain_frequencies_rad_s, chain_spectral_radius_rad_s, CALIBRATION_LIMIT};
    use super::SimError;
    use crate::multibody::Rk4;
    use crate::trajectory::Trajectory;
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let mut failed = Vec::new();
    for segments in [4, 6, 8, 10, 12, 16] {
        let config = LauncherConfig { segments, ..LauncherConfig::default() };
        let mut l = Launcher::build(&v, 1.0, config, Vector3::zeros()).unwrap();
        let worst = l.calibrate(&v, 1.0).unwrap();
        let rho = chain_spectral_radius_rad_s(&l).unwrap();
        let w = *chain_frequencies_rad_s(&l).unwrap().last().unwrap();
        println!(
            "{segments} segments: calibrated to {:.3} %, profile {:.3?}, highest frequency {w:.0} rad/s, spectral radius {rho:.0} rad/s",
            100.0 * worst,
            l.stiffness_profile
        );
        assert!(l.stiffness_profile.iter().all(|c| c.is_finite()), "{segments} segments: {:?}", l.stiffness_profile);
        assert!(rho.is_finite() && rho >= 0.99 * w, "{segments} segments: ρ {rho}, ω_max {w}");
        let mut f = Flight::new(&v, Launcher::build(&v, 1.0, config, Vector3::zeros()).unwrap(), Default::default());
        let mut x = f.initial_state(&tr, 1.0);
        let mut rk = Rk4::new(x.len());
        match f.step(&mut rk, 1.0, &mut x, 1e-3) {
            Ok(()) => assert!(worst <= CALIBRATION_LIMIT, "{segments} segments flew at {worst}"),
            Err(SimError::Calibration { segments: s, worst_percent, .. }) => {
                assert!(s == segments && worst > CALIBRATION_LIMIT && (worst_percent - 100.0 * worst).abs() < 1e-9);
                failed.push(segments);
            }
            Err(e) => panic!("{segments} segments: {e}"),
        }
    }
    println!("refused: {failed:?}");
    assert!(failed.len() <= 1, "{failed:?}");
}

/// The modal launcher (three modes per plane of the beam without the nozzle, the nozzle put back
/// as its own body on the node at the pivot, locked there as the beam carries it) against the
/// data file's beam modes at T = 5, 55 and 95 s: within 2 %. The frequencies come from the
/// multibody engine's linearisation (CRBA at the undeformed state, the modal joint's stiffness),
/// not from the table, so the nozzle's coupling through the node and the truncation to three
/// modes are both in what is measured. T = 55 s lies between two analyses of the table
/// (50 and 55 are grid times, so 57.5 s is also checked, against the beam's modes there).
#[test]
fn sim_modal_launcher_frequencies_match_the_beam_within_2_percent() {
    use super::launcher::Structure;
    let v = Vehicle::embedded().unwrap();
    for rotary in [RotaryInertia::FromRollInertia, RotaryInertia::EulerBernoulli] {
        for &t in &[5.0, 55.0, 57.5, 95.0] {
            let beam: Vec<f64> = bending_modes(&v, t).unwrap().iter().map(|m| m.omega_rad_s).collect();
            let cfg = LauncherConfig { structure: Structure::Modal { modes_per_plane: 3 }, ..config(1, rotary) };
            let l = Launcher::build(&v, t, cfg, Vector3::zeros()).unwrap();
            assert_eq!(l.model.nbodies(), 3, "launcher, pivot node, nozzle");
            let sim = bending_frequencies_rad_s(&l, 3).unwrap();
            let err: Vec<f64> = sim.iter().zip(&beam).map(|(s, b)| (s - b) / b).collect();
            println!("modal {rotary:?} T={t}: beam {beam:.3?} sim {sim:.3?} rel {err:.4?}");
            assert!(err.iter().all(|e| e.abs() < 0.02), "T = {t}: {err:?}");
        }
    }
    // In flight (the nozzle on its servo gimbal, frequencies raised 20 % as the campaign's
    // extreme draws) the spectral radius is the third mode's and the servo's: h·ρ stays within
    // RK4's margin (`RK4_STABLE_H_RHO`) at 4 ms, where the 20-segment chain needs 0.25 ms late in
    // the burn. Measured: 134, 152, 190 and 206 rad/s at 5, 55, 95 and 107 s.
    for &t in &[5.0, 55.0, 95.0, 107.0] {
        let cfg = LauncherConfig {
            segments: 1,
            structure: Structure::Modal { modes_per_plane: 3 },
            bending_frequency_scale: 1.2,
            ..LauncherConfig::default()
        };
        let l = Launcher::build(&v, t, cfg, Vector3::zeros()).unwrap();
        let rho = super::modes::chain_spectral_radius_rad_s(&l).unwrap();
        println!("modal in flight T={t}: spectral radius {rho:.1} rad/s");
        assert!(4e-3 * rho < super::flight::RK4_STABLE_H_RHO, "T = {t}: ρ = {rho}");
    }
}

/// A modal launcher built on a campaign's shared table (`Launcher::modal_table`, then
/// `build_sharing`) is the launcher `build` makes: the same node joint after the build and after
/// the burn to another grid interval, with the dispersions applied, and the same frequencies to
/// the last bit. A table that is not the build's (another number of modes), or one handed to a
/// segment chain, is refused with what differs; so is a modal body cut into segments.
#[test]
fn sim_modal_launcher_on_a_shared_table_is_the_launcher_build_makes() {
    use super::launcher::Structure;
    let v = Vehicle::embedded().unwrap();
    let cfg = LauncherConfig {
        segments: 1,
        structure: Structure::Modal { modes_per_plane: 3 },
        bending_frequency_scale: 0.85,
        bending_damping_scale: 0.8,
        ..LauncherConfig::default()
    };
    let shared = Launcher::modal_table(&v, cfg.structure).unwrap().expect("a modal structure has a table");
    let mut own = Launcher::build(&v, 20.0, cfg, Vector3::zeros()).unwrap();
    let mut on_shared = Launcher::build_sharing(&v, 20.0, cfg, Vector3::zeros(), Some(shared.clone())).unwrap();
    let node = own.modal.as_ref().unwrap().node;
    for t in [20.0, 63.0] {
        own.update_mass(&v, t).unwrap();
        on_shared.update_mass(&v, t).unwrap();
        assert_eq!(own.model.body(node).joint, on_shared.model.body(node).joint, "T = {t}");
        let (a, b) = (bending_frequencies_rad_s(&own, 3).unwrap(), bending_frequencies_rad_s(&on_shared, 3).unwrap());
        assert_eq!(a, b, "T = {t}");
    }
    assert!(std::sync::Arc::ptr_eq(&on_shared.modal.as_ref().unwrap().table, &shared));
    let two = LauncherConfig { structure: Structure::Modal { modes_per_plane: 2 }, ..cfg };
    let other = Launcher::modal_table(&v, two.structure).unwrap();
    let e = Launcher::build_sharing(&v, 20.0, cfg, Vector3::zeros(), other).unwrap_err().to_string();
    assert!(e.contains("2 modes per plane") && e.contains("not this launcher's"), "{e}");
    let chain = LauncherConfig { structure: Structure::SegmentChain, ..cfg };
    assert!(Launcher::modal_table(&v, chain.structure).unwrap().is_none());
    let e = Launcher::build_sharing(&v, 20.0, chain, Vector3::zeros(), Some(shared)).unwrap_err().to_string();
    assert!(e.contains("segment-chain"), "{e}");
    // the modal body is one body: a segment count other than 1 is refused, not ignored
    let cut = LauncherConfig { segments: 10, ..cfg };
    let e = Launcher::build(&v, 20.0, cut, Vector3::zeros()).unwrap_err().to_string();
    assert!(e.contains("segments = 10 with the modal body"), "{e}");
}

/// A data file whose iyy leaves the one-body launcher less than half its roll inertia is refused
/// at the build, naming the file, the key, the time and the value; the segment chain, which does
/// not read iyy, still builds.
#[test]
fn sim_one_body_launcher_refuses_an_impossible_pitch_inertia() {
    let from = "iyy_kg_m2 = [4925452,";
    assert!(crate::vehicle::EMBEDDED_VEHICLE.contains(from));
    let text = crate::vehicle::EMBEDDED_VEHICLE.replacen(from, "iyy_kg_m2 = [49254,", 1);
    let v = Vehicle::from_toml_str(&text, std::path::Path::new("small_iyy.toml")).unwrap();
    let rigid = LauncherConfig { segments: 1, ..LauncherConfig::default() };
    let e = Launcher::build(&v, 0.0, rigid, Vector3::zeros()).unwrap_err().to_string();
    assert!(
        e.contains("small_iyy.toml")
            && e.contains("mass_properties.iyy_kg_m2")
            && e.contains("T = 0 s")
            && e.contains("4.925400e4"),
        "{e}"
    );
    assert!(Launcher::build(&v, 0.0, LauncherConfig::default(), Vector3::zeros()).is_ok());
}

/// The simulator's aeroelastic response against an independent model of it: what the flexible
/// structures add over the one rigid body, in the response to the 0.1 deg commanded nozzle step
/// at T = 50 s (frozen mass, as `sim_nozzle_step_matches_flexible_lila3d`), against what the
/// aeroelastic coupling adds to LILA3D (`Nolila3d::with_aeroelastic_coupling`: the local
/// incidence with the sections' elastic turn and velocity, the distributed load's generalised
/// forces on the beam's modes; its linearisation checked against the hand-written partials in
/// `lila3d_analytic`). The increment is the ratio of the flexible to the rigid response at the
/// end of the 2 s and 3 s windows; the two simulator runs share their flight condition, which
/// moves on while LILA3D's stays at the trim point, and the ratio cancels most of that.
///
/// Measured 2026-12-25 (θ, q at the IMU):
///
/// | at | 20-segment chain / rigid | modal body / rigid | aeroelastic / rigid LILA3D | paper's flexible / rigid LILA3D |
/// |---|---|---|---|---|
/// | 2 s | θ 1.0618, q 1.0855 | 1.0630, 1.0906 | 1.0690, 1.1010 | 0.9899, 0.9996 |
/// | 3 s | θ 1.1082, q 1.1316 | 1.1123, 1.1378 | 1.1278, 1.1619 | 0.9906, 0.9918 |
/// | 2 s, yaw nozzle | ψ 1.0612, r 1.0855 | 1.0624, 1.0907 | 1.0687, 1.1007 | 0.9899, 0.9996 |
/// | 3 s, yaw nozzle | ψ 1.0993, r 1.1332 | 1.1028, 1.1395 | 1.1275, 1.1616 | 0.9906, 0.9918 |
///
/// So the simulator's flexibility makes the airframe more unstable, by 78 to 91 % of what the
/// linear aeroelastic model predicts (the increment `sim − 1` over `lin − 1`), and the paper's
/// model, whose modes only the thrust excites (Eq. 3-6, 3-7), predicts none of it. The coupling
/// moves LILA3D's unstable pole at 50 s from 1.8033 to 1.8609 rad/s (+3.2 %; at 55 s it
/// softens the first mode's stiffness by 3.3 %, `lila3d_analytic`'s test prints the entries).
/// Held: the increment between 75 and 100 % of the linear model's, at both times, for both
/// outputs of both planes, on both structures; the paper's model misses the ratio by more than
/// 0.1 at 3 s. The shortfall
/// is explained in part: the open-loop divergence (21 deg of attitude at 3 s) is not small, and
/// with a step of 0.01 deg (a probe, 2026-12-25, modal body, pitch) the share at 3 s rises from
/// 0.879 to 0.898 in θ and from 0.852 to 0.897 in q, so the amplitude is a third of q's
/// shortfall. The rest, about 10 % at both amplitudes, is not: the flight condition that the
/// ratio does not cancel, or what the linear model leaves out (the nozzle on its own gimbal and
/// the modes of the beam without it, the chain's discretisation against the beam's modes).
/// At P0 = 0 only: the roll rate's share of the sections' velocity is compared across the two
/// models by `sim_modal_loads_match_the_aeroelastic_nolila3d` (the loads themselves, on the same
/// shapes, at a rolling state), not here.
#[test]
fn sim_flexibility_increment_matches_aeroelastic_lila3d() {
    use super::launcher::Structure;
    use crate::lila3d::{lila3d_of, nolila3d_for, Kind};
    use crate::trajectory::Trajectory;
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let (t0, step) = (50.0, 0.1_f64.to_radians());
    let model = |kind| nolila3d_for(&v, t0, kind).unwrap();
    let rigid = lila3d_of(&model(Kind::Rigid), &tr, 0.0, Kind::Rigid).unwrap();
    let paper = lila3d_of(&model(Kind::Flexible), &tr, 0.0, Kind::Flexible).unwrap();
    let aero = lila3d_of(&model(Kind::Aeroelastic), &tr, 0.0, Kind::Aeroelastic).unwrap();
    let unstable = |l: &crate::lila3d::Lila3d| nan_max(l.ss.poles().unwrap().iter().map(|z| z.re));
    println!("unstable pole: paper's model {:.4}, aeroelastic {:.4} rad/s", unstable(&paper), unstable(&aero));
    let chain = Structure::SegmentChain;
    for plane in [Plane::Pitch, Plane::Yaw] {
        let command = if plane == Plane::Pitch { [step, 0.0] } else { [0.0, step] };
        let rigid_lin = rigid_lila3d_step(&v, &rigid.ss, step, plane);
        let (paper_lin, aero_lin) =
            (flexible_lila3d_step(&paper.ss, step, plane), flexible_lila3d_step(&aero.ss, step, plane));
        let response = |segments, structure| {
            let base = run_frozen(&v, t0, [0.0, 0.0], 3.0, segments, structure, plane);
            let stepped = run_frozen(&v, t0, command, 3.0, segments, structure, plane);
            base.iter().zip(&stepped).map(|(b, s)| [s[0], s[1] - b[1], s[2] - b[2]]).collect::<Vec<_>>()
        };
        let rigid_sim = response(1, chain);
        let names = plane_names(plane).2;
        for (segments, structure) in [(20, chain), (1, Structure::Modal { modes_per_plane: 3 })] {
            let flex_sim = response(segments, structure);
            for k in [200, 300] {
                assert!((flex_sim[k][0] - aero_lin[k][0]).abs() < 1e-9, "samples at the same times");
                for (c, name) in [(1, names[0]), (2, names[1])] {
                    let sim = flex_sim[k][c] / rigid_sim[k][c];
                    let (with, without) = (aero_lin[k][c] / rigid_lin[k][c], paper_lin[k][c] / rigid_lin[k][c]);
                    println!(
                    "{structure:?}, {name} at {} s: simulator flexible / rigid {sim:.4}, aeroelastic LILA3D {with:.4}, paper's {without:.4}",
                    flex_sim[k][0]
                );
                    let share = (sim - 1.0) / (with - 1.0);
                    assert!(
                        (0.75..=1.0).contains(&share),
                        "{structure:?}, {name} at {} s: {sim} against {with}, {share:.3} of the increment",
                        flex_sim[k][0]
                    );
                    if k == 300 {
                        assert!(
                            (sim - without).abs() > 0.1,
                            "{structure:?}, {name}: the paper's model {without} too close"
                        );
                    }
                }
            }
        }
    }
}

/// An axisymmetric launcher spinning about its axis, free (no gravity, loads or thrust, mass
/// frozen at 55 s, structural and gimbal damping off), bent in its first pitch mode (0.01 m) and
/// at rest in inertial space, spun at 1 rad/s for 1.5 s (1.5 rad of roll).
///
/// A beam without rotary inertia keeps bending in that plane of inertial space, whatever the
/// spin: the Coriolis and centrifugal forces of the rolling axes undo the roll in the modal
/// equations (the whirls at ω ± P in the body's axes are ω in inertial space). Asserted under
/// 0.5 % out of plane on the modal body and on the 10-segment chain (nozzle locked) with
/// Euler–Bernoulli sections (no roll inertia), whose exact kinematics need no such forces;
/// measured 1.7e-3 and 7e-4 (the modal body without its rotating-frame forces rolls with the
/// body, 0.966).
///
/// With the sections' roll inertia `j_x` the plane turns in the sense of the spin: the
/// sections' gyroscopic moments oppose the mass's Coriolis force, and a mode's whirls split
/// about `P G_11 / (2 m_1)` in inertial space (`G_11 = ∫ j_x φ'₁²`, 9.1 % of m₁ here). The
/// modal body (`Flight::add_rotating_frame_forces`) and the 20-segment chain, whose rigid
/// segments carry the same roll inertia shared by mass and need no such term, two formulations
/// that share only the data, turn at 0.0444 and 0.0450 rad/s: asserted within 4 % of each
/// other, and the modal body within 5 % of the closed form of its first mode alone (0.0456).
/// The 10-segment chain turns at 0.0470 (5.8 % above the modal body), the 40-segment one at
/// 0.0451. Before 2026-12-25 the modal body had no such moments, and the chain's test started
/// from a half sine of joint rotations read at the mid joint, a mix of modes (0.14 out of plane).
#[test]
fn sim_spinning_launcher_bending_plane_turns_with_the_sections_roll_inertia() {
    use super::launcher::Structure;
    use super::segments::RotaryInertia::{EulerBernoulli, FromRollInertia};
    let spin = 1.0;
    let run = |structure, n, h, rotary| spinning_out_of_plane(structure, n, h, UNDAMPED_GIMBAL, rotary, spin);
    let modal = Structure::Modal { modes_per_plane: 3 };
    let beam_modal = run(modal, 1, 1e-3, EulerBernoulli);
    // nozzle locked: on its gimbal this chain leaves its plane by 4.3e-3 (2.8e-3 from a half
    // sine of joint turns), the modal body on it by 1.7e-3; not explained
    let beam_chain =
        spinning_out_of_plane(Structure::SegmentChain, 10, 2.5e-4, NozzleMount::Locked, EulerBernoulli, spin);
    let flown_modal = run(modal, 1, 1e-3, FromRollInertia);
    let flown_chain = run(Structure::SegmentChain, 20, 6e-5, FromRollInertia);
    let v = Vehicle::embedded().unwrap();
    let cfg = LauncherConfig { segments: 1, structure: modal, nozzle: UNDAMPED_GIMBAL, ..LauncherConfig::default() };
    let f = free_launcher(&v, 55.0, cfg);
    let m = f.launcher.modal.as_ref().unwrap();
    let g1 = m.polar_kg[0][0] / f.launcher.model.body(m.node).joint.armature(0);
    let closed_form = 0.5 * g1 * spin;
    let rate = |s: Spin| s.turn_rad / s.at_s;
    println!(
        "spinning launcher: out of plane without roll inertia, modal {:e}, chain {:e}; turn rate with it, modal {:e}, chain {:e}, closed form {closed_form:e} rad/s (G11/m1 {g1:e})",
        beam_modal.out_of_plane,
        beam_chain.out_of_plane,
        rate(flown_modal),
        rate(flown_chain)
    );
    assert!(beam_modal.out_of_plane < 5e-3 && beam_chain.out_of_plane < 5e-3, "{beam_modal:?} {beam_chain:?}");
    assert!(
        (rate(flown_modal) - rate(flown_chain)).abs() < 0.04 * rate(flown_chain),
        "{flown_modal:?} {flown_chain:?}"
    );
    assert!((rate(flown_modal) - closed_form).abs() < 0.05 * closed_form, "{flown_modal:?} against {closed_form}");
}

/// The largest component of the bending out of its initial inertial plane over 1.5 s of free
/// spin at `spin_rad_s`, relative to the largest in it (the conditions of the test above).
fn spinning_out_of_plane(
    structure: super::launcher::Structure,
    segments: usize,
    h: f64,
    nozzle: NozzleMount,
    rotary_inertia: super::segments::RotaryInertia,
    spin_rad_s: f64,
) -> Spin {
    use crate::multibody::{forward_kinematics, Rk4, Workspace};
    use crate::trajectory::Trajectory;
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let t0 = 55.0;
    let cfg = LauncherConfig { segments, structure, nozzle, rotary_inertia, ..LauncherConfig::default() };
    let mut f = free_launcher(&v, t0, cfg);
    let modal_node = f.launcher.modal.as_ref().map(|m| m.node);
    let mut x = f.initial_state(&tr, t0);
    let (nq, nv) = (f.nq(), f.launcher.model.nv());
    let model = f.launcher.model.clone();
    x[nq..nq + 6].copy_from_slice(&[spin_rad_s, 0.0, 0.0, 0.0, 0.0, 0.0]);
    x[nq + 6..nq + nv].iter_mut().for_each(|r| *r = 0.0);
    // Bent in the first pitch mode and at rest in inertial space: the modal coordinate, or the
    // chain's joints turned about Y by the mode's slope steps between segment centres, with the
    // body-axes rates −ω × u that hold the bent sections still as the body rolls under them
    // (left out, the roll's P × u sets the bending whirling from the start, out of its plane by
    // P/ω₁ = 4 %). `bending` reads the bending as a vector in the body's axes: the first mode's
    // deflection (0, q_yaw, q_pitch), or the most turned joint's rotation (0, θy, θz).
    let (i_y, i_z) = match modal_node {
        Some(node) => {
            let (qr, vr) = (model.q_range(node), model.v_range(node));
            x[qr.start] = 0.01;
            x[nq + vr.start + 3] = spin_rad_s * 0.01;
            (qr.start + 3, qr.start)
        }
        None => {
            // the first mode's 0.01 m of deflection, read at the joint turned most
            let turns: Vec<f64> = {
                let beam = crate::flex::beam_at(&v, t0).unwrap();
                let nozzle_k = super::launcher::nozzle_point_mass(&v, &beam).unwrap();
                let table = super::modal::ModalTable::build(&v, 1, nozzle_k).unwrap();
                let at = table.locate(t0);
                let chain = &f.launcher.chain;
                // a joint turns its segment against the one before: the slope's step between
                // the two segments' centres
                let slope = |i: usize| {
                    let s = &chain.segments[i];
                    table.station(0.5 * (s.start_m + s.end_m)).at(at).1[0]
                };
                (0..segments).map(|i| if i == 0 { 0.0 } else { slope(i) - slope(i - 1) }).collect()
            };
            for (i, turn) in turns.iter().enumerate().skip(1) {
                let (qr, vr) = (model.q_range(i), model.v_range(i));
                x[qr.start] = 0.01 * turn;
                x[qr.start + 1] = 0.0;
                x[nq + vr.start + 1] = -spin_rad_s * x[qr.start];
            }
            let probe = (1..segments).max_by(|a, b| turns[*a].abs().total_cmp(&turns[*b].abs())).unwrap();
            let qr = model.q_range(probe);
            (qr.start, qr.start + 1)
        }
    };
    let bending = |x: &[f64]| Vector3::new(0.0, x[i_y], x[i_z]);
    let a = nq + nv;
    f.command_rad = [x[a], x[a + 2]];
    x[a + 1] = 0.0;
    x[a + 3] = 0.0;
    let mut ws = Workspace::new(&model);
    forward_kinematics(&model, &mut ws, &x[..nq], &x[nq..nq + nv]).unwrap();
    let axis = ws.body_pose(0).0 * Vector3::x();
    let mut inertial = |x: &[f64]| {
        forward_kinematics(&model, &mut ws, &x[..nq], &x[nq..nq + nv]).unwrap();
        ws.body_pose(0).0 * bending(x)
    };
    let b0 = inertial(&x);
    let (along, across) = (b0.normalize(), axis.cross(&b0).normalize());
    let mut rk = Rk4::new(x.len());
    let (mut in_plane, mut out_of_plane) = (0.0f64, 0.0f64);
    let steps = (SPIN_S / h).round() as usize;
    // the plane's turn, read where the bending is largest over the last 0.3 s (more than a
    // period of the first mode, 0.25 s)
    let (mut peak, mut turn) = (0.0f64, (0.0, 0.0));
    for k in 0..steps {
        f.step(&mut rk, t0 + k as f64 * h, &mut x, h).unwrap();
        let b = inertial(&x);
        in_plane = in_plane.max(b.dot(&along).abs());
        out_of_plane = out_of_plane.max(b.dot(&across).abs());
        let t = (k + 1) as f64 * h;
        if t > SPIN_S - 0.3 && b.norm() > peak {
            peak = b.norm();
            turn = ((b.dot(&across) / b.dot(&along)).atan(), t);
        }
    }

    assert!((x[nq] - spin_rad_s).abs() < 1e-3 * spin_rad_s, "the spin holds: {}", x[nq]);
    Spin { out_of_plane: out_of_plane / in_plane, turn_rad: turn.0, at_s: turn.1 }
}

/// How long [`spinning_out_of_plane`] spins the launcher, s.
const SPIN_S: f64 = 1.5;

/// What [`spinning_out_of_plane`] measures.
#[derive(Debug, Clone, Copy)]
struct Spin {
    /// The largest component of the bending out of its initial inertial plane over the spin,
    /// relative to the largest in it.
    out_of_plane: f64,
    /// The bending's plane, turned about the roll axis from its initial one (rad, in the sense of
    /// the spin), read at `at_s` after the start.
    turn_rad: f64,
    at_s: f64,
}
