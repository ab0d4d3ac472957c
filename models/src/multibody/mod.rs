//! An Order(n) multibody engine for kinematic trees of rigid bodies
//! (Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008), the
//! dynamics core of the high-fidelity simulator of paper Sec. 3.2 (the
//! DCAP-like "VEGA problem" of Figure 3-7: a 6-dof hinge to the inertial
//! frame, the launcher, and the nozzle on a 2-dof hinge with springs).
//!
//! * [`spatial`]: spatial vectors, Plücker transforms, rigid-body inertia;
//! * [`joint`]: fixed, revolute, universal (gimbal) and free joints, with
//!   spring-dampers on revolute and universal joints;
//! * [`model`]: the tree ([`MultibodyModel`]) and the preallocated
//!   [`Workspace`];
//! * [`aba`]: forward dynamics, articulated-body algorithm, O(n);
//! * [`crba`]: joint-space inertia matrix and the Lagrange route
//!   `H q̈ = τ − C` (Cholesky), O(n³);
//! * [`rnea`]: inverse dynamics and bias forces, O(n);
//! * `small_spd`: the small SPD inverses and LDLᵀ of ABA's joint inertias;
//! * [`kinematics`]: poses, velocities, accelerations, specific force;
//! * [`energy`]: kinetic and potential energy, spatial momentum;
//! * [`integrate`]: RK4 and Dormand–Prince 5(4) on an [`OdeSystem`];
//! * [`system`]: the tree as an [`OdeSystem`].
//!
//! Conventions (docs/multibody.md): spatial vectors angular part first;
//! body velocities, accelerations and external forces in body coordinates;
//! quaternions scalar first `[w, x, y, z]`, rotating body axes to parent
//! axes; gravity a uniform field in inertial axes, applied as the base
//! acceleration `a₀ = −g`.

pub mod aba;
pub mod crba;
pub mod energy;
pub mod integrate;
pub mod joint;
pub mod kinematics;
pub mod model;
pub mod rnea;
pub(crate) mod small_spd;
pub mod spatial;
pub mod system;
#[cfg(test)]
pub(crate) mod testutil;

pub use aba::{aba, aba_after_kinematics};
pub use crba::{forward_dynamics_crba, mass_matrix};
pub use energy::{center_of_mass, kinetic_energy, potential_energy, spatial_momentum};
pub use integrate::{Dopri5, Dopri5Settings, Dopri5Stats, FnSystem, IntegrateError, OdeSystem, Rk4};
pub use joint::{Joint, JointKind, ModalShapes, SpringDamper};
pub use kinematics::{force_at_point, forward_kinematics};
pub use model::{Body, MultibodyModel, Workspace};
pub use rnea::{bias_forces, inverse_dynamics};
pub use spatial::{Force, Motion, RigidInertia, Xform};
pub use system::MultibodySystem;

/// What went wrong in building or evaluating a multibody model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MultibodyError {
    #[error("body `{body}`: parent index {parent} is not an earlier body (the tree has {count} so far; parents must precede children)")]
    BadParent { body: String, parent: usize, count: usize },
    #[error("body name `{0}` is already used")]
    DuplicateName(String),
    #[error("no body named `{0}`")]
    UnknownBody(String),
    #[error("body index {index} out of range: the model has {count} bodies")]
    BodyIndex { index: usize, count: usize },
    #[error("bad joint: {problem}")]
    BadJoint { problem: String },
    #[error("body `{body}`: bad inertia: {problem}")]
    BadInertia { body: String, problem: String },
    #[error("body `{body}`: tree transform is not finite or its rotation is not orthonormal")]
    BadTransform { body: String },
    #[error("{what} has length {got}, expected {expected}")]
    Dimension { what: &'static str, got: usize, expected: usize },
    #[error("workspace was made for {ws_bodies} bodies and {ws_nv} dof, the model has {bodies} and {nv}")]
    WorkspaceMismatch { ws_bodies: usize, ws_nv: usize, bodies: usize, nv: usize },
    #[error("body `{body}`: articulated inertia D = Sᵀ IA S is not positive definite (pivot {pivot:e}): the subtree beyond this joint has no inertia about its axes")]
    SingularArticulated { body: String, pivot: f64 },
    #[error("the workspace holds the kinematics of another state: call forward_kinematics with this (q, v) before aba_after_kinematics")]
    StaleKinematics,
    #[error("joint-space inertia matrix H is not positive definite at column {column} (pivot {pivot:e})")]
    MassMatrixNotPd { column: usize, pivot: f64 },
}
