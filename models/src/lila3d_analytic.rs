//! LILA3D built by hand from Eq. 3-8 to 3-14: the independent check of the
//! numerical linearisation in `lila3d`.
//!
//! Every entry is a closed-form partial derivative at the trim point, written
//! in the conventions of `nolila3d` (η from the nose, elastic displacements
//! along −Y_B/−Z_B). Where this file departs from the extracted equations it
//! says so; docs/vehicle.md lists the departures:
//! - gravity is differentiated through T_BI at the trim position (the
//!   extracted Eq. 3-8 prints m g cos θ0 Δθ in the v equation and
//!   −m g sin θ0 Δθ in the w equation; with θ from the pad vertical the
//!   derivation gives the terms below, ≈ m g Δψ and −m g cos θ0 Δθ);
//! - the thrust-offset moment of the yaw equation has the sign first
//!   principles give (+(Tc+Ts) Σ κ φ(ηT));
//! - the thrust direction derivatives are taken at the trimmed deflections
//!   (δ0, ε0), which reduces to the paper's when δ0 = ε0 = 0;
//! - the aerodynamic integrals use the exact moments of the distributed
//!   slope (∫ dCN/dα, ∫ dCN/dα (ηCG − η), ∫ dCN/dα (ηCG − η)²), the last one
//!   being the aerodynamic pitch damping that Eq. 3-9 carries through α(η).

use analysis::StateSpace;
use faer::Mat;
use nalgebra::{Matrix3, Vector3};

use crate::atmosphere::us76;
use crate::error::ModelError;
use crate::lila3d::{check_coupling, names, Kind, OUTPUTS};
use crate::nolila3d::{ix, thrust_direction, Nolila3d};
use crate::trajectory::{delivered_thrust_n, MU_EARTH_M3_S2, R_EARTH_M};
use crate::trim::TrimPoint;

/// The analytic LILA3D of `kind` about `tp`.
pub fn lila3d_analytic(model: &Nolila3d, tp: &TrimPoint, kind: Kind) -> Result<StateSpace, ModelError> {
    let v = model.vehicle;
    let g = &v.geometry;
    let mp = &model.mass;
    check_coupling(model, kind)?;
    let modes: &[crate::flex::ModalData] = if kind.has_bending() { &model.modes } else { &[] };
    let ne = modes.len();
    let (state_names, input_names) = names(kind, ne);
    let (n, m) = (state_names.len(), input_names.len());
    let s = |name: &str| state_names.iter().position(|x| x == name).expect("state name");
    let inp = |name: &str| input_names.iter().position(|x| x == name).expect("input name");
    let mut a = Mat::<f64>::zeros(n, n);
    let mut b = Mat::<f64>::zeros(n, m);
    let mut c = Mat::<f64>::zeros(OUTPUTS.len(), n);
    let d = Mat::<f64>::zeros(OUTPUTS.len(), m);

    // trim quantities
    let x = &tp.x;
    let (u0, p0, theta0) = (x[ix::U], x[ix::P], x[ix::THETA]);
    let pos = Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]);
    let atm = us76(pos.norm() - R_EARTH_M)?;
    let qs = 0.5 * atm.density_kg_m3 * u0 * u0 * g.reference_area_m2;
    let mut aero = v.aero(u0 / atm.speed_of_sound_m_s);
    aero.cn_alpha_per_rad *= model.aero_scale;
    let [n0, n1, n2] = v.normal_force_slope_moments(&aero);
    let cg = mp.cg_station_m;
    let s0 = n0; // ∫ dCN/dα dη = CNα
    let s1 = cg * n0 - n1; // ∫ dCN/dα (ηCG − η) dη = CNα lF
    let s2 = cg * cg * n0 - 2.0 * cg * n1 + n2; // ∫ dCN/dα (ηCG − η)² dη
    let (mass, ixx, iyy, izz) = (mp.mass_kg, mp.ixx_kg_m2, mp.iyy_kg_m2, mp.izz_kg_m2);

    // aerodynamic derivatives (Eq. 3-8, 3-9 with Eq. 3-10)
    let fz_w = -qs * s0 / u0;
    let fz_q = qs * s1 / u0;
    let my_w = qs * s1 / u0;
    let my_q = -qs * s2 / u0;
    let fy_v = -qs * s0 / u0;
    let fy_r = -qs * s1 / u0;
    let mz_v = -qs * s1 / u0;
    let mz_r = -qs * s2 / u0;

    // gravity derivatives through T_BI = R1(φ) R2(θ) R3(ψ) at φ = ψ = 0
    let g_i = -MU_EARTH_M3_S2 / pos.norm().powi(3) * pos;
    let (st, ct) = theta0.sin_cos();
    let r2 = Matrix3::new(ct, 0.0, -st, 0.0, 1.0, 0.0, st, 0.0, ct);
    let dr2 = Matrix3::new(-st, 0.0, -ct, 0.0, 0.0, 0.0, ct, 0.0, -st);
    let dr3 = Matrix3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let dg_dtheta = dr2 * g_i;
    let dg_dpsi = r2 * dr3 * g_i;

    // thrust (Eq. 3-8, 3-9 thrust terms) at the trimmed deflections
    let (tc, ts) = delivered_thrust_n(mp.tc_vac_n, mp.ts_vac_n, atm.pressure_pa, g.nozzle_exit_area_m2);
    let (d0, e0) = (tp.deflection_rad[0], tp.deflection_rad[1]);
    let (sd, cd) = d0.sin_cos();
    let (se, ce) = e0.sin_cos();
    let dir_d = Vector3::new(-ce * sd, 0.0, -ce * cd); // ∂d/∂δ
    let dir_e = Vector3::new(-se * cd, ce, se * sd); // ∂d/∂ε
    let fixed_d = Vector3::new(0.0, 0.0, -1.0); // non-swivelled thrust, ∂/∂θy at 0
    let fixed_e = Vector3::new(0.0, 1.0, 0.0);
    let f_t = tc * thrust_direction(d0, e0) + ts * Vector3::x();
    let r_t = Vector3::new(cg - g.pivot_station_m, 0.0, 0.0);
    // (∂F_T, ∂M_T) for each variable the thrust depends on
    let mut thrust_partials: Vec<(usize, Vector3<f64>, Vector3<f64>)> = Vec::new();
    let push = |list: &mut Vec<_>, col: usize, df: Vector3<f64>, dr: Vector3<f64>| {
        list.push((col, df, dr.cross(&f_t) + r_t.cross(&df)));
    };
    let zero = Vector3::zeros();
    if kind.has_bending() {
        push(&mut thrust_partials, s("delta"), tc * dir_d, zero);
        push(&mut thrust_partials, s("eps"), tc * dir_e, zero);
        for (j, md) in modes.iter().enumerate() {
            // θz = +Σ κ φ'(ηT), lateral offset −Σ κ φ(ηT) along Y_B
            let dfk = md.dphi_pivot_per_m * (tc * dir_e + ts * fixed_e);
            push(&mut thrust_partials, s(&format!("kappa{}", j + 1)), dfk, Vector3::new(0.0, -md.phi_pivot, 0.0));
            // θy = −Σ ξ φ'(ηT), lateral offset −Σ ξ φ(ηT) along Z_B
            let dfx = -md.dphi_pivot_per_m * (tc * dir_d + ts * fixed_d);
            push(&mut thrust_partials, s(&format!("xi{}", j + 1)), dfx, Vector3::new(0.0, 0.0, -md.phi_pivot));
        }
    }

    let (iv, ir, ipsi, iw, iq, ith) = (s("v"), s("r"), s("psi"), s("w"), s("q"), s("theta"));
    // Eq. 3-8, v: m v̇ = m(−r U0 + P0 w) + F_y + m g_y
    a[(iv, iv)] = fy_v / mass;
    a[(iv, ir)] = fy_r / mass - u0;
    a[(iv, iw)] = p0;
    a[(iv, ipsi)] = dg_dpsi.y;
    a[(iv, ith)] = dg_dtheta.y;
    // Eq. 3-8, w: m ẇ = m(−P0 v + U0 q) + F_z + m g_z
    a[(iw, iw)] = fz_w / mass;
    a[(iw, iq)] = fz_q / mass + u0;
    a[(iw, iv)] = -p0;
    a[(iw, ith)] = dg_dtheta.z;
    a[(iw, ipsi)] = dg_dpsi.z;
    // Eq. 3-11
    a[(ipsi, ir)] = 1.0 / ct;
    a[(ith, iq)] = 1.0;
    // Eq. 3-9
    a[(iq, ir)] = -(ixx - izz) * p0 / iyy;
    a[(iq, iw)] = my_w / iyy;
    a[(iq, iq)] = my_q / iyy;
    a[(ir, iq)] = -(iyy - ixx) * p0 / izz;
    a[(ir, iv)] = mz_v / izz;
    a[(ir, ir)] = mz_r / izz;
    // winds enter as the body velocities do in the aerodynamic terms (Eq. 3-10)
    let (iww, ivw) = (inp("w_wind"), inp("v_wind"));
    b[(iw, iww)] = fz_w / mass;
    b[(iq, iww)] = my_w / iyy;
    b[(iv, ivw)] = fy_v / mass;
    b[(ir, ivw)] = mz_v / izz;

    match kind {
        Kind::Rigid => {
            // realised deflections are the inputs
            for (col, df, dm) in [
                (inp("delta"), tc * dir_d, r_t.cross(&(tc * dir_d))),
                (inp("eps"), tc * dir_e, r_t.cross(&(tc * dir_e))),
            ] {
                b[(iv, col)] = df.y / mass;
                b[(iw, col)] = df.z / mass;
                b[(iq, col)] = dm.y / iyy;
                b[(ir, col)] = dm.z / izz;
            }
        }
        Kind::Flexible | Kind::Aeroelastic => {
            let act = &v.actuator;
            let (wa, za) = (act.natural_frequency_rad_s, act.damping_ratio);
            // Eq. 3-14
            for (pos_name, rate_name, cmd) in [("delta", "delta_dot", "delta_c"), ("eps", "eps_dot", "eps_c")] {
                let (p, r) = (s(pos_name), s(rate_name));
                a[(p, r)] = 1.0;
                a[(r, p)] = -wa * wa;
                a[(r, r)] = -2.0 * za * wa;
                b[(r, inp(cmd))] = wa * wa;
            }
            // thrust terms of Eq. 3-8, 3-9 and the excitation of Eq. 3-12, 3-13
            for (col, df, dm) in &thrust_partials {
                a[(iv, *col)] += df.y / mass;
                a[(iw, *col)] += df.z / mass;
                a[(iq, *col)] += dm.y / iyy;
                a[(ir, *col)] += dm.z / izz;
                for (i, md) in modes.iter().enumerate() {
                    let k = s(&format!("kappa{}_dot", i + 1));
                    a[(k, *col)] += -df.y * md.phi_pivot / md.generalized_mass_kg;
                    let xr = s(&format!("xi{}_dot", i + 1));
                    a[(xr, *col)] += -df.z * md.phi_pivot / md.generalized_mass_kg;
                }
            }
            for (i, md) in modes.iter().enumerate() {
                let (w2, zw) = (md.omega_rad_s * md.omega_rad_s, 2.0 * md.damping_ratio * md.omega_rad_s);
                for plane in ["kappa", "xi"] {
                    let (q, qd) = (s(&format!("{plane}{}", i + 1)), s(&format!("{plane}{}_dot", i + 1)));
                    a[(q, qd)] = 1.0;
                    a[(qd, q)] -= w2;
                    a[(qd, qd)] = -zw;
                }
            }
        }
    }

    // the aeroelastic coupling (Nolila3d's module doc): ∂α(η)/∂ξ_i = −φ'_i(η), ∂α(η)/∂ξ̇_i =
    // −φ_i(η)/U0, ∂α(η)/∂κ_i = −P0 φ_i(η)/U0; ∂β(η)/∂κ_i = −φ'_i(η), ∂β(η)/∂κ̇_i = −φ_i(η)/U0,
    // ∂β(η)/∂ξ_i = +P0 φ_i(η)/U0; F_z = −∫c α, M_y = ∫c (ηCG − η) α, F_y = −∫c β,
    // M_z = −∫c (ηCG − η) β, Q_ξi = ∫c φ_i α, Q_κi = ∫c φ_i β, c = q̄ S dCN/dα(η)
    if let Some(shapes) = &model.aero_shapes {
        let (iww, ivw) = (inp("w_wind"), inp("v_wind"));
        let name = |plane: &str, i: usize| (s(&format!("{plane}{}", i + 1)), s(&format!("{plane}{}_dot", i + 1)));
        for (p, &(eta, wt)) in model.quadrature.iter().enumerate() {
            let c = qs * v.normal_force_slope_per_m(&aero, eta) * wt;
            let arm = cg - eta;
            for (i, &[phi_i, dphi_i]) in shapes[p].iter().take(modes.len()).enumerate() {
                let ((xp, xd), (kp, kd)) = (name("xi", i), name("kappa", i));
                a[(iw, xp)] += c * dphi_i / mass;
                a[(iw, xd)] += c * phi_i / u0 / mass;
                a[(iw, kp)] += c * p0 * phi_i / u0 / mass;
                a[(iq, xp)] -= c * arm * dphi_i / iyy;
                a[(iq, xd)] -= c * arm * phi_i / u0 / iyy;
                a[(iq, kp)] -= c * arm * p0 * phi_i / u0 / iyy;
                a[(iv, kp)] += c * dphi_i / mass;
                a[(iv, kd)] += c * phi_i / u0 / mass;
                a[(iv, xp)] -= c * p0 * phi_i / u0 / mass;
                a[(ir, kp)] += c * arm * dphi_i / izz;
                a[(ir, kd)] += c * arm * phi_i / u0 / izz;
                a[(ir, xp)] -= c * arm * p0 * phi_i / u0 / izz;
                let gm = modes[i].generalized_mass_kg;
                a[(xd, iw)] += c * phi_i / u0 / gm;
                b[(xd, iww)] += c * phi_i / u0 / gm;
                a[(xd, iq)] -= c * phi_i * arm / u0 / gm;
                a[(kd, iv)] += c * phi_i / u0 / gm;
                b[(kd, ivw)] += c * phi_i / u0 / gm;
                a[(kd, ir)] += c * phi_i * arm / u0 / gm;
                for (j, &[phi_j, dphi_j]) in shapes[p].iter().take(modes.len()).enumerate() {
                    let ((xpj, xdj), (kpj, kdj)) = (name("xi", j), name("kappa", j));
                    a[(xd, xpj)] -= c * phi_i * dphi_j / gm;
                    a[(xd, xdj)] -= c * phi_i * phi_j / u0 / gm;
                    a[(xd, kpj)] -= c * phi_i * p0 * phi_j / u0 / gm;
                    a[(kd, kpj)] -= c * phi_i * dphi_j / gm;
                    a[(kd, kdj)] -= c * phi_i * phi_j / u0 / gm;
                    a[(kd, xpj)] += c * phi_i * p0 * phi_j / u0 / gm;
                }
            }
        }
    }

    // outputs: the IMU (see Nolila3d::outputs)
    for (k, name) in OUTPUTS.iter().enumerate() {
        c[(k, s(name))] = 1.0;
    }
    for (j, md) in modes.iter().enumerate() {
        let (kp, kd) = (s(&format!("kappa{}", j + 1)), s(&format!("kappa{}_dot", j + 1)));
        let (xp, xd) = (s(&format!("xi{}", j + 1)), s(&format!("xi{}_dot", j + 1)));
        c[(0, kd)] = -md.phi_imu;
        c[(1, kd)] = md.dphi_imu_per_m;
        c[(2, kp)] = md.dphi_imu_per_m / ct;
        c[(3, xd)] = -md.phi_imu;
        c[(4, xd)] = -md.dphi_imu_per_m;
        c[(5, xp)] = -md.dphi_imu_per_m;
    }

    Ok(StateSpace::new(a, b, c, d, state_names, input_names, OUTPUTS.iter().map(|s| s.to_string()).collect())
        .expect("dimensions follow the layout"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lila3d::{lila3d_of, nolila3d_for};
    use crate::trajectory::Trajectory;
    use crate::vehicle::Vehicle;

    /// Largest relative entry error over entries above 1e-9 of the norm.
    fn worst(name: &str, num: &Mat<f64>, ana: &Mat<f64>, names: (&[String], &[String])) -> f64 {
        let norm = (0..num.nrows())
            .flat_map(|i| (0..num.ncols()).map(move |j| (i, j)))
            .map(|(i, j)| ana[(i, j)].abs())
            .fold(0.0, f64::max);
        let mut w: f64 = 0.0;
        for i in 0..num.nrows() {
            for j in 0..num.ncols() {
                let (x, y) = (num[(i, j)], ana[(i, j)]);
                let big = x.abs().max(y.abs());
                if big > 1e-9 * norm {
                    let e = (x - y).abs() / big;
                    assert!(
                        e < 1e-6,
                        "{name}[{}, {}]: numerical {x:e} vs analytic {y:e} (rel {e:e})",
                        names.0[i],
                        names.1[j]
                    );
                    w = w.max(e);
                } else {
                    // below the threshold both must still be negligible
                    assert!((x - y).abs() <= 1e-9 * norm, "{name}[{i},{j}]: {x:e} vs {y:e}");
                }
            }
        }
        w
    }

    #[test]
    fn numerical_and_analytic_linearisations_agree() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        for kind in [Kind::Rigid, Kind::Flexible, Kind::Aeroelastic] {
            for &t in &[5.0, 15.0, 55.0, 95.0] {
                let model = nolila3d_for(&v, t, kind).unwrap();
                for &p0 in &[0.0, 20.0, -50.0] {
                    let num = lila3d_of(&model, &tr, p0, kind).unwrap();
                    let ana = lila3d_analytic(&model, &num.trim, kind).unwrap();
                    let ss = &num.ss;
                    let label = format!("{kind:?} T={t} P0={p0}");
                    worst(&format!("{label} A"), &ss.a, &ana.a, (&ss.states, &ss.states));
                    worst(&format!("{label} B"), &ss.b, &ana.b, (&ss.states, &ss.inputs));
                    worst(&format!("{label} C"), &ss.c, &ana.c, (&ss.outputs, &ss.states));
                    worst(&format!("{label} D"), &ss.d, &ana.d, (&ss.outputs, &ss.inputs));
                    assert_eq!(ss.states, ana.states);
                }
            }
        }
    }

    /// The aeroelastic coupling's entries (`Nolila3d::with_aeroelastic_coupling`), which the test
    /// above checks against the hand-written partials, are not negligible, else that comparison
    /// would check nothing, and four of them equal their closed forms: with the trim's q̄S and U
    /// and the integrals I[f] = ∫ dCN/dα(η) f(η) dη of the load slope against the first mode,
    /// taken by a 20,000-point midpoint sum that knows nothing of the model's quadrature,
    /// A[ξ̇1, w] = q̄S I[φ1] / (U M_G1) and A[w, ξ̇1] = q̄S I[φ1] / (U m) (∂α/∂w = 1/U,
    /// ∂α/∂ξ̇1 = −φ1/U), and beyond the paper's model's entries (the thrust's) A[ξ̇1, ξ1] gains
    /// −q̄S I[φ1 φ1'] / M_G1 and A[q, ξ1] gains −q̄S I[(η_CG − η) φ1'] / Iyy (∂α/∂ξ1 = −φ1'), to
    /// 1e-4. Measured: 6.1e-8 at worst (15, 55 and 95 s, P0 0 and 20 deg/s). The analytic
    /// builder refuses a kind that is not its model's.
    #[test]
    fn aeroelastic_entries_are_not_negligible() {
        let v = Vehicle::embedded().unwrap();
        let tr = Trajectory::integrate(&v).unwrap();
        let mut worst_closed = 0.0f64;
        for &t in &[15.0, 55.0, 95.0] {
            let model = nolila3d_for(&v, t, Kind::Aeroelastic).unwrap();
            for &p0 in &[0.0, 20.0] {
                let num = lila3d_of(&model, &tr, p0, Kind::Aeroelastic).unwrap();
                let ss = &num.ss;
                let label = format!("aeroelastic T={t} P0={p0}");
                let e = lila3d_analytic(&model, &num.trim, Kind::Flexible).unwrap_err().to_string();
                assert!(e.contains("Flexible") && e.contains("with the coupling"), "{e}");
                // the paper's model has none of these entries (A[q, ξ1] its thrust part only)
                let plain = lila3d_of(&nolila3d_for(&v, t, Kind::Flexible).unwrap(), &tr, p0, Kind::Flexible).unwrap();
                let at = |m: &Mat<f64>, r: &str, c: &str| {
                    m[(ss.states.iter().position(|x| x == r).unwrap(), ss.states.iter().position(|x| x == c).unwrap())]
                };
                // the closed forms at the trim
                let x = &num.trim.x;
                let atm = us76((Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]).norm() - R_EARTH_M).max(0.0)).unwrap();
                let vrel2 = x[ix::U] * x[ix::U] + x[ix::V] * x[ix::V] + x[ix::W] * x[ix::W];
                let aero = v.aero(vrel2.sqrt() / atm.speed_of_sound_m_s);
                let qs = 0.5 * atm.density_kg_m3 * vrel2 * v.geometry.reference_area_m2;
                let mode = &crate::flex::bending_mode_shapes(&v, t).unwrap()[0];
                let st = v.distribution_stations();
                let (a, b, n) = (st[0], st[st.len() - 1], 20_000);
                let h = (b - a) / n as f64;
                let integral = |f: &dyn Fn(f64) -> f64| -> f64 {
                    (0..n)
                        .map(|k| a + (k as f64 + 0.5) * h)
                        .map(|eta| v.normal_force_slope_per_m(&aero, eta) * f(eta) * h)
                        .sum()
                };
                let i_phi = integral(&|eta| mode.phi(eta));
                let i_phi_dphi = integral(&|eta| mode.phi(eta) * mode.dphi_deta(eta));
                let cg = model.mass.cg_station_m;
                let i_arm_dphi = integral(&|eta| (cg - eta) * mode.dphi_deta(eta));
                let (u, mg) = (x[ix::U], model.modes[0].generalized_mass_kg);
                let closed = [
                    ("xi1_dot", "w", qs * i_phi / (u * mg)),
                    ("w", "xi1_dot", qs * i_phi / (u * model.mass.mass_kg)),
                    ("xi1_dot", "xi1", -qs * i_phi_dphi / mg),
                    ("q", "xi1", -qs * i_arm_dphi / model.mass.iyy_kg_m2),
                ];
                // (the aerodynamic stiffness on the first mode: 0.6 % of ω² at 15 s, 3.3 % at 55 s,
                // 0.13 % at 95 s)
                for (r, c, want) in closed {
                    let (coupled, paper) = (at(&ss.a, r, c), at(&plain.ss.a, r, c));
                    let e = ((coupled - paper) - want).abs() / want.abs();
                    println!(
                        "{label}: A[{r}, {c}] {coupled:e}, the paper's model {paper:e}, the coupling {:e} against its closed form {want:e} (rel {e:e})",
                        coupled - paper
                    );
                    assert!(want.abs() > 1e-6 && e < 1e-4, "A[{r}, {c}]: rel {e:e}");
                    worst_closed = worst_closed.max(e);
                }
            }
        }
        println!("the coupling's entries against their closed forms: {worst_closed:e} at worst");
    }
}
