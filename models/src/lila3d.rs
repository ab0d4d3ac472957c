//! LILA3D: the linear models of section 3.1.2, by numerical linearisation of
//! NOLILA3D at its trim point.
//!
//! State (Eq. 3-16): [v, r, Δψ, w, q, Δθ, ΔδR, Δδ̇R, ΔεR, Δε̇R, κ1, κ̇1, …,
//! ξ1, ξ̇1, …]; inputs (Eq. 3-15): [ΔδC, w_wind, ΔεC, v_wind]; outputs: what
//! the IMU measures, [v, r, ψ, w, q, θ] with the elastic motion at its
//! station. The rigid model keeps the six rigid states and takes the realised
//! deflections as inputs: [Δδ, w_wind, Δε, v_wind].
//!
//! The Jacobians are central differences with one Richardson step (error of
//! order h⁴); `lila3d_analytic` builds the same matrices by hand from
//! Eq. 3-8 to 3-14, and a test compares the two entry by entry.

use analysis::StateSpace;
use faer::Mat;
use serde::Serialize;

use crate::error::ModelError;
use crate::flex::{bending_mode_shapes, bending_modes, modal_data_of};
use crate::nolila3d::{iu, ix, Nolila3d, RollMode};
use crate::trajectory::Trajectory;
use crate::trim::{trim, TrimPoint};
use crate::vehicle::Vehicle;

/// Rigid (6 states) or flexible (actuators and bending added), the flexible one as the paper
/// writes it or with the aeroelastic coupling it neglects (the same states;
/// [`Nolila3d::with_aeroelastic_coupling`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Rigid,
    Flexible,
    Aeroelastic,
}

impl Kind {
    /// Whether the model carries the actuators and the bending modes.
    pub fn has_bending(self) -> bool {
        self != Kind::Rigid
    }

    /// The kind's name in titles and progress labels (as it is serialised).
    pub fn name(self) -> &'static str {
        match self {
            Kind::Rigid => "rigid",
            Kind::Flexible => "flexible",
            Kind::Aeroelastic => "aeroelastic",
        }
    }
}

/// One member of the LILA3D family.
#[derive(Debug, Clone)]
pub struct Lila3d {
    pub t_s: f64,
    pub p0_deg_s: f64,
    pub kind: Kind,
    pub ss: StateSpace,
    pub trim: TrimPoint,
}

/// Where a LILA3D variable sits in NOLILA3D.
#[derive(Debug, Clone, Copy)]
enum Var {
    State(usize),
    Input(usize),
}

impl Var {
    fn get(self, x: &[f64], u: &[f64]) -> f64 {
        match self {
            Var::State(i) => x[i],
            Var::Input(i) => u[i],
        }
    }
    fn set(self, x: &mut [f64], u: &mut [f64], value: f64) {
        match self {
            Var::State(i) => x[i] = value,
            Var::Input(i) => u[i] = value,
        }
    }
}

/// Named LILA3D states (with their NOLILA3D index) and inputs.
type Layout = (Vec<(String, usize)>, Vec<(String, Var)>);

/// Names and NOLILA3D positions of the LILA3D states and inputs.
fn layout(kind: Kind, ne: usize) -> Layout {
    let mut states: Vec<(String, usize)> =
        [("v", ix::V), ("r", ix::R), ("psi", ix::PSI), ("w", ix::W), ("q", ix::Q), ("theta", ix::THETA)]
            .iter()
            .map(|&(n, i)| (n.to_string(), i))
            .collect();
    let inputs: Vec<(String, Var)> = match kind {
        Kind::Rigid => vec![
            ("delta".into(), Var::State(ix::DELTA)),
            ("w_wind".into(), Var::Input(iu::W_WIND)),
            ("eps".into(), Var::State(ix::EPS)),
            ("v_wind".into(), Var::Input(iu::V_WIND)),
        ],
        Kind::Flexible | Kind::Aeroelastic => {
            for (n, i) in
                [("delta", ix::DELTA), ("delta_dot", ix::DELTA_DOT), ("eps", ix::EPS), ("eps_dot", ix::EPS_DOT)]
            {
                states.push((n.into(), i));
            }
            for i in 0..ne {
                states.push((format!("kappa{}", i + 1), ix::kappa(i)));
                states.push((format!("kappa{}_dot", i + 1), ix::kappa(i) + 1));
            }
            for i in 0..ne {
                states.push((format!("xi{}", i + 1), ix::xi(ne, i)));
                states.push((format!("xi{}_dot", i + 1), ix::xi(ne, i) + 1));
            }
            vec![
                ("delta_c".into(), Var::Input(iu::DELTA_C)),
                ("w_wind".into(), Var::Input(iu::W_WIND)),
                ("eps_c".into(), Var::Input(iu::EPS_C)),
                ("v_wind".into(), Var::Input(iu::V_WIND)),
            ]
        }
    };
    (states, inputs)
}

/// Output names shared by both kinds.
pub const OUTPUTS: [&str; 6] = ["v", "r", "psi", "w", "q", "theta"];

/// The NOLILA3D model of a kind at flight time T.
pub fn nolila3d_for(vehicle: &Vehicle, t_s: f64, kind: Kind) -> Result<Nolila3d<'_>, ModelError> {
    match kind {
        Kind::Rigid => Nolila3d::frozen(vehicle, t_s, Vec::new(), RollMode::Fixed),
        Kind::Flexible => Nolila3d::frozen(vehicle, t_s, bending_modes(vehicle, t_s)?, RollMode::Fixed),
        Kind::Aeroelastic => {
            // the beam solved once for the modes and their shapes
            let shapes = bending_mode_shapes(vehicle, t_s)?;
            Nolila3d::frozen(vehicle, t_s, modal_data_of(vehicle, &shapes), RollMode::Fixed)?.with_mode_shapes(&shapes)
        }
    }
}

/// Trim and linearise NOLILA3D numerically at (T, P0).
pub fn lila3d(
    vehicle: &Vehicle,
    trajectory: &Trajectory,
    t_s: f64,
    p0_deg_s: f64,
    kind: Kind,
) -> Result<Lila3d, ModelError> {
    let model = nolila3d_for(vehicle, t_s, kind)?;
    lila3d_of(&model, trajectory, p0_deg_s, kind)
}

/// Trim and linearise a given NOLILA3D (its modes already computed).
pub fn lila3d_of(model: &Nolila3d, trajectory: &Trajectory, p0_deg_s: f64, kind: Kind) -> Result<Lila3d, ModelError> {
    let tp = trim(model, trajectory, p0_deg_s)?;
    let ss = linearise(model, &tp, kind)?;
    Ok(Lila3d { t_s: model.t_s, p0_deg_s, kind, ss, trim: tp })
}

/// Refuses to linearise a model with the aeroelastic coupling as another kind than
/// [`Kind::Aeroelastic`], or one without it as that kind: the result would say one model and be
/// the other.
pub(crate) fn check_coupling(model: &Nolila3d, kind: Kind) -> Result<(), ModelError> {
    if (kind == Kind::Aeroelastic) == model.is_aeroelastic() {
        return Ok(());
    }
    Err(ModelError::Aeroelastic {
        t_s: model.t_s,
        reason: format!(
            "a {kind:?} linearisation of a model {} the coupling",
            if model.is_aeroelastic() { "with" } else { "without" }
        ),
    })
}

/// Central-difference Jacobians with a Richardson step, about the trim point.
pub fn linearise(model: &Nolila3d, tp: &TrimPoint, kind: Kind) -> Result<StateSpace, ModelError> {
    check_coupling(model, kind)?;
    let (states, inputs) = layout(kind, model.ne());
    let (n, m) = (states.len(), inputs.len());
    let nx = model.n_states();
    let theta_ref = tp.flight.theta0_rad;
    let mut x = tp.x.clone();
    let mut u = tp.u;
    let mut dx = vec![0.0; nx];

    // f restricted to the LILA3D rows: derivatives then outputs
    let mut eval = |x: &[f64], u: &[f64], out: &mut [f64]| -> Result<(), ModelError> {
        model.rhs(x, u, &mut dx)?;
        for (k, (_, i)) in states.iter().enumerate() {
            out[k] = dx[*i];
        }
        out[n..].copy_from_slice(&model.outputs(x, theta_ref));
        Ok(())
    };
    let rows = n + OUTPUTS.len();
    let (mut a, mut b) = (Mat::zeros(n, n), Mat::zeros(n, m));
    let (mut c, mut d) = (Mat::zeros(OUTPUTS.len(), n), Mat::zeros(OUTPUTS.len(), m));
    let mut fp = vec![0.0; rows];
    let mut fm = vec![0.0; rows];
    let mut column = |var: Var, x: &mut Vec<f64>, u: &mut [f64; iu::COUNT]| -> Result<Vec<f64>, ModelError> {
        // Richardson: D = (4 D(h/2) − D(h)) / 3
        let h = 1e-3;
        let mut dcol = |step: f64, x: &mut Vec<f64>, u: &mut [f64; iu::COUNT]| -> Result<Vec<f64>, ModelError> {
            let x0 = var.get(x, u);
            var.set(x, u, x0 + step);
            eval(x, u, &mut fp)?;
            var.set(x, u, x0 - step);
            eval(x, u, &mut fm)?;
            var.set(x, u, x0);
            Ok(fp.iter().zip(&fm).map(|(p, q)| (p - q) / (2.0 * step)).collect())
        };
        let d1 = dcol(h, x, u)?;
        let d2 = dcol(0.5 * h, x, u)?;
        Ok(d2.iter().zip(&d1).map(|(f2, f1)| (4.0 * f2 - f1) / 3.0).collect())
    };
    for (j, (_, i)) in states.iter().enumerate() {
        let col = column(Var::State(*i), &mut x, &mut u)?;
        for k in 0..n {
            a[(k, j)] = col[k];
        }
        for k in 0..OUTPUTS.len() {
            c[(k, j)] = col[n + k];
        }
    }
    for (j, (_, var)) in inputs.iter().enumerate() {
        let col = column(*var, &mut x, &mut u)?;
        for k in 0..n {
            b[(k, j)] = col[k];
        }
        for k in 0..OUTPUTS.len() {
            d[(k, j)] = col[n + k];
        }
    }
    Ok(StateSpace::new(
        a,
        b,
        c,
        d,
        states.into_iter().map(|s| s.0).collect(),
        inputs.into_iter().map(|s| s.0).collect(),
        OUTPUTS.iter().map(|s| s.to_string()).collect(),
    )
    .expect("layout dimensions are consistent"))
}

/// Names of the LILA3D states and inputs of a kind (for the analytic builder).
pub fn names(kind: Kind, ne: usize) -> (Vec<String>, Vec<String>) {
    let (s, i) = layout(kind, ne);
    (s.into_iter().map(|x| x.0).collect(), i.into_iter().map(|x| x.0).collect())
}
