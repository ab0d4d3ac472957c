//! The design models that synthesis works on.
//!
//! Rigid: the six rigid LILA3D states plus the integrals of ψ and θ, in the
//! order of the paper's LQR weights (Eq. 4-40): [v, r, ψ, ∫ψ, w, q, θ, ∫θ],
//! inputs the two deflections [Δδ, Δε] (pitch row first, as in Eq. 4-39),
//! outputs the eight states. Flexible: the same eight, then the actuators and
//! the bending coordinates; inputs the commanded deflections; the outputs are
//! the IMU measurements and the integrals of the *measured* angles, since the
//! flight software integrates what it measures.

use analysis::StateSpace;
use faer::Mat;

use crate::lila3d::{Kind, Lila3d};

/// Measurement order of the design model (the paper's Eq. 4-39 columns).
pub const DESIGN_OUTPUTS: [&str; 8] = ["v", "r", "psi", "int_psi", "w", "q", "theta", "int_theta"];

/// The design model of a LILA3D member.
pub fn design_model(lila: &Lila3d) -> StateSpace {
    let ss = &lila.ss;
    let n = ss.n_states();
    let (u_pitch, u_yaw) = match lila.kind {
        Kind::Rigid => (idx(&ss.inputs, "delta"), idx(&ss.inputs, "eps")),
        Kind::Flexible | Kind::Aeroelastic => (idx(&ss.inputs, "delta_c"), idx(&ss.inputs, "eps_c")),
    };
    let (y_psi, y_theta) = (idx(&ss.outputs, "psi"), idx(&ss.outputs, "theta"));
    // new state k takes old state map[k], or is an integrator (None)
    let mut map: Vec<Option<usize>> = Vec::with_capacity(n + 2);
    let mut names = Vec::with_capacity(n + 2);
    for (i, s) in ss.states.iter().enumerate() {
        map.push(Some(i));
        names.push(s.clone());
        if s == "psi" {
            map.push(None);
            names.push("int_psi".to_string());
        } else if s == "theta" {
            map.push(None);
            names.push("int_theta".to_string());
        }
    }
    let nn = n + 2;
    let int_of = |k: usize| if names[k] == "int_psi" { y_psi } else { y_theta };
    let a = Mat::from_fn(nn, nn, |i, j| match (map[i], map[j]) {
        (Some(oi), Some(oj)) => ss.a[(oi, oj)],
        // d/dt ∫ψ = measured ψ (C row of ψ), likewise θ
        (None, Some(oj)) => ss.c[(int_of(i), oj)],
        _ => 0.0,
    });
    let cols = [u_pitch, u_yaw];
    let b = Mat::from_fn(nn, 2, |i, j| match map[i] {
        Some(oi) => ss.b[(oi, cols[j])],
        None => ss.d[(int_of(i), cols[j])],
    });
    // outputs: measured v, r, ψ, w, q, θ and the two integrals
    let c = Mat::from_fn(8, nn, |i, j| {
        let name = DESIGN_OUTPUTS[i];
        if name.starts_with("int_") {
            f64::from(names[j] == name)
        } else {
            match map[j] {
                Some(oj) => ss.c[(idx(&ss.outputs, name), oj)],
                None => 0.0,
            }
        }
    });
    let d = Mat::from_fn(8, 2, |i, j| {
        let name = DESIGN_OUTPUTS[i];
        if name.starts_with("int_") {
            0.0
        } else {
            ss.d[(idx(&ss.outputs, name), cols[j])]
        }
    });
    let inputs = match lila.kind {
        Kind::Rigid => vec!["delta".to_string(), "eps".to_string()],
        Kind::Flexible | Kind::Aeroelastic => vec!["delta_c".to_string(), "eps_c".to_string()],
    };
    StateSpace::new(a, b, c, d, names, inputs, DESIGN_OUTPUTS.iter().map(|s| s.to_string()).collect())
        .expect("design model dimensions")
}

fn idx(names: &[String], name: &str) -> usize {
    names.iter().position(|s| s == name).unwrap_or_else(|| panic!("no signal `{name}`"))
}
