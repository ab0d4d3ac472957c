//! The VEGA-like launcher on the multibody engine (paper Sec. 3.2,
//! Figure 3-7): hinge 1 is the 6-dof free joint from the inertial frame to
//! the nose segment; the flexible body is the segment chain of
//! [`super::segments`], each segment on a 2-dof universal spring-damper
//! joint (axes Y then Z) to the segment ahead; hinge 2 is the nozzle, a
//! rigid body on a 2-dof universal joint (δ about Y_B, then ε about Z_B, the
//! convention of `nolila3d::thrust_direction`) at the pivot station.
//!
//! Body frames: segment `i` has its origin on the axis at its forward station
//! `a_i`, X forward along the undeformed axis, Y, Z as SB; a station η of
//! segment `i` is at `x = a_i − η`. The nozzle frame has its origin at the
//! pivot and X along the nozzle axis (forward, the thrust direction).
//!
//! The gimbal joint carries the actuators as a servo spring: stiffness
//! `k_g = J_pivot ω_g²`, damping `2 ζ_g J_pivot ω_g`, and rest angles set to the
//! actuator outputs every step (`set_gimbal_command`): a servo-torque model
//! of the electromechanical actuators, whose own second-order dynamics,
//! stroke and rate limits are integrated by the caller (`super::actuator`).

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use super::modal::{GridPoint, ModalTable, StationShapes};
use super::segments::{
    discretise, segment_moments, segments_from_moments, RotaryInertia, SegmentChain, SegmentMoments,
};
use super::SimError;
use crate::flex::{beam_at, beam_with_fill, propellant_fill};
use crate::multibody::{Joint, MultibodyModel, RigidInertia, SpringDamper, Xform};
use crate::vehicle::Vehicle;

/// How the nozzle hangs on the launcher.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NozzleMount {
    /// Rigidly fixed at the pivot (as the beam model of the data file has it).
    Locked,
    /// Gimbal with servo stiffness: nozzle frequency about the pivot
    /// `omega_rad_s` and damping ratio `damping_ratio`.
    Gimbal { omega_rad_s: f64, damping_ratio: f64 },
}

/// How the launcher's flexible body is carried.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Structure {
    /// A chain of `segments` rigid segments on spring-damper joints ([`super::segments`]).
    #[default]
    SegmentChain,
    /// One reference body and its beam modes, interpolated in flight time ([`super::modal`]):
    /// the nozzle hangs on a node that moves with the modes. `segments` must then be 1 (the one
    /// reference body); the aerodynamic load quadrature is exact on the stations of the load and
    /// mode tables (`flight::modal_load_points`).
    Modal { modes_per_plane: usize },
}

/// Structural options of the simulator's launcher.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LauncherConfig {
    /// Number of rigid segments of the flexible body (1 = rigid launcher); 1 with
    /// [`Structure::Modal`] (its one reference body).
    pub segments: usize,
    pub structure: Structure,
    pub rotary_inertia: RotaryInertia,
    pub nozzle: NozzleMount,
    /// Scale on every bending frequency (stiffness scaled by its square).
    pub bending_frequency_scale: f64,
    /// Scale on the structural damping.
    pub bending_damping_scale: f64,
}

impl Default for LauncherConfig {
    fn default() -> Self {
        Self {
            segments: 20,
            structure: Structure::SegmentChain,
            rotary_inertia: RotaryInertia::FromRollInertia,
            nozzle: NozzleMount::Gimbal { omega_rad_s: 2.0 * std::f64::consts::PI * 15.0, damping_ratio: 0.5 },
            bending_frequency_scale: 1.0,
            bending_damping_scale: 1.0,
        }
    }
}

/// The built launcher: the multibody model and where its parts are.
#[derive(Debug, Clone)]
pub struct Launcher {
    pub model: MultibodyModel,
    pub config: LauncherConfig,
    pub chain: SegmentChain,
    /// Body index of the nozzle.
    pub nozzle: usize,
    /// Segment (= body index) holding the pivot, and the pivot in its frame.
    pub pivot_segment: usize,
    pub pivot_in_segment_m: Vector3<f64>,
    /// Segment holding the IMU, and the IMU in its frame.
    pub imu_segment: usize,
    pub imu_in_segment_m: Vector3<f64>,
    /// The nozzle's mass properties.
    pub nozzle_mass: NozzleMass,
    /// Stiffness-proportional structural damping factor β (c = β k) of the segment chain's
    /// joints, s; 0 for the modal body, whose modes carry their own damping ratios.
    pub beta_s: f64,
    /// Coefficients of the stiffness calibration profile (`modes::calibrate_stiffness`).
    pub stiffness_profile: [f64; 3],
    /// The modal flexible body, with [`Structure::Modal`].
    pub modal: Option<ModalBody>,
    /// The segments' mass moments with no propellant and with all of it: the moments at any
    /// flight time are their blend by the propellant fill ([`Self::update_mass`]).
    moments_dry: Vec<SegmentMoments>,
    moments_full: Vec<SegmentMoments>,
}

/// The modal flexible body of [`Structure::Modal`]: its modes, the node body that carries the
/// nozzle, and the shapes at the pivot and the IMU.
#[derive(Debug, Clone)]
pub struct ModalBody {
    /// The modes over the flight, shared by every build that was given the same table
    /// ([`Launcher::build_sharing`]).
    pub table: Arc<ModalTable>,
    /// Body index of the pivot node (massless, on the modal joint from the launcher).
    pub node: usize,
    pub pivot: StationShapes,
    pub imu: StationShapes,
    /// The shapes at the nose (the reference body's origin), where the flight's incidence is read
    /// (as on the segment chain's nose segment).
    pub nose: StationShapes,
    /// The grid point of the modes in the model now.
    pub at: GridPoint,
    /// The sections' slope-weighted roll inertia at `at` ([`ModalTable::polar_kg`]).
    pub polar_kg: [[f64; super::modal::MAX_MODES_PER_PLANE]; super::modal::MAX_MODES_PER_PLANE],
}

/// The modal body's slope-weighted section roll inertia at `at`: the table's, or none with
/// [`RotaryInertia::EulerBernoulli`] (the beam's own inertia only, as on the chain).
fn sections_roll_inertia(
    table: &ModalTable,
    at: GridPoint,
    rotary: RotaryInertia,
) -> [[f64; super::modal::MAX_MODES_PER_PLANE]; super::modal::MAX_MODES_PER_PLANE] {
    match rotary {
        RotaryInertia::FromRollInertia => table.polar_at(at),
        RotaryInertia::EulerBernoulli => Default::default(),
    }
}

/// The beam's point mass that is the nozzle: the one within 2 m aft of the pivot.
pub fn nozzle_point_mass(vehicle: &Vehicle, beam: &crate::beam::Beam) -> Result<usize, SimError> {
    let pivot = vehicle.geometry.pivot_station_m;
    beam.point_masses
        .iter()
        .position(|p| (p.eta_m - pivot).abs() < 2.0 && p.eta_m >= pivot)
        .ok_or_else(|| SimError::Config("no nozzle point mass aft of the pivot in the beam data".into()))
}

/// The segment holding station `eta_m`.
fn segment_of(chain: &SegmentChain, eta_m: f64) -> usize {
    chain.segments.iter().position(|s| eta_m < s.end_m).unwrap_or(chain.segments.len() - 1)
}

/// The nozzle's mass properties (the data file's `nozzle` point mass): mass, centre of mass aft
/// of the pivot, pitch inertia about its own centre of mass (its roll inertia is taken equal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NozzleMass {
    pub mass_kg: f64,
    pub cg_aft_of_pivot_m: f64,
    pub pitch_inertia_kg_m2: f64,
}

/// Where the launcher is one body (the rigid launcher, the modal body's reference body), its
/// pitch (= yaw) inertia about its centre of mass becomes the data file's `iyy(T)` less the
/// nozzle's part about the launcher's centre of mass, so that body and nozzle have the vehicle's
/// pitch inertia. A chain of several segments is left as `segments_from_moments` cut it.
///
/// Why not the beam's: the data file's `iyy` carries the cross-section term m r²/4 of the
/// distributed mass (docs/vehicle.md), which the beam's axial distribution does not. A chain's
/// short segments get it back through the floor `ixx_seg / 2` of `segments_from_moments`, their
/// own axial second moment being smaller than that; one body's axial second moment is far
/// larger, the floor does nothing, and the body came out 1.3 to 1.6 % below `iyy` at 0, 55 and
/// 107 s (the chain of 20 segments: 0.3 to 0.4 % below).
fn carry_data_pitch_inertia(
    segments: &mut [super::segments::Segment],
    rotary: RotaryInertia,
    vehicle: &Vehicle,
    t_s: f64,
    nozzle: NozzleMass,
) -> Result<(), SimError> {
    let ([body], RotaryInertia::FromRollInertia) = (segments, rotary) else { return Ok(()) };
    let iyy = vehicle.mass_properties(t_s).iyy_kg_m2;
    let (m_n, j_n) = (nozzle.mass_kg, nozzle.pitch_inertia_kg_m2);
    let x_n = vehicle.geometry.pivot_station_m + nozzle.cg_aft_of_pivot_m;
    let (m_b, x_b) = (body.mass_kg, body.cg_station_m);
    let x_cg = (m_b * x_b + m_n * x_n) / (m_b + m_n);
    let j_b = iyy - j_n - m_b * (x_b - x_cg).powi(2) - m_n * (x_n - x_cg).powi(2);
    // a rigid body's pitch inertia is at least half its roll inertia (triangle inequality)
    if j_b.is_nan() || j_b < 0.5 * body.roll_inertia_kg_m2 {
        return Err(SimError::Config(format!(
            "{}: key `mass_properties.iyy_kg_m2` at T = {t_s} s: {iyy:.6e} kg m² leaves the launcher less \
             its nozzle {j_b:.6e} kg m² about its centre of mass, below half its roll inertia ({:.6e} kg m²)",
            vehicle.origin.display(),
            0.5 * body.roll_inertia_kg_m2
        )));
    }
    body.pitch_inertia_kg_m2 = j_b;
    Ok(())
}

fn segment_inertia(s: &super::segments::Segment) -> RigidInertia {
    RigidInertia::new(
        s.mass_kg,
        Vector3::new(s.start_m - s.cg_station_m, 0.0, 0.0),
        Matrix3::from_diagonal(&Vector3::new(s.roll_inertia_kg_m2, s.pitch_inertia_kg_m2, s.pitch_inertia_kg_m2)),
    )
}

impl Launcher {
    /// The launcher at flight time `t_s` (masses of that time), gravity
    /// `gravity_m_s2` in inertial axes. `damping_ratio_mode1` sets the
    /// stiffness-proportional damping so that the first bending mode has it.
    pub fn build(
        vehicle: &Vehicle,
        t_s: f64,
        config: LauncherConfig,
        gravity_m_s2: Vector3<f64>,
    ) -> Result<Self, SimError> {
        Self::build_sharing(vehicle, t_s, config, gravity_m_s2, None)
    }

    /// The modal table a build of `structure` needs ([`Structure::Modal`]; `None` for the segment
    /// chain). It depends on the vehicle alone, not on the flight time or the dispersions (those
    /// scale the table's modes as each build reads them), so a campaign computes it once and
    /// hands it to every run's [`Self::build_sharing`]: 23 modal analyses, about 9 ms, saved
    /// per run.
    pub fn modal_table(vehicle: &Vehicle, structure: Structure) -> Result<Option<Arc<ModalTable>>, SimError> {
        let Structure::Modal { modes_per_plane } = structure else {
            return Ok(None);
        };
        let (t0, _) = vehicle.time_range_s();
        let beam = beam_at(vehicle, t0).ok_or_else(|| SimError::Config("the vehicle has no beam data".into()))?;
        let nozzle_k = nozzle_point_mass(vehicle, &beam)?;
        Ok(Some(Arc::new(ModalTable::build(vehicle, modes_per_plane, nozzle_k)?)))
    }

    /// [`Self::build`] with the modal table given (from [`Self::modal_table`] of the same vehicle
    /// and structure) instead of computed. A table that cannot be this vehicle's (another number
    /// of modes, another nozzle point mass or time grid), or a table given to a segment chain, is
    /// refused.
    pub fn build_sharing(
        vehicle: &Vehicle,
        t_s: f64,
        config: LauncherConfig,
        gravity_m_s2: Vector3<f64>,
        table: Option<Arc<ModalTable>>,
    ) -> Result<Self, SimError> {
        vehicle.check_time(t_s)?;
        if config.segments == 0 || config.segments > 400 {
            return Err(SimError::Config(format!("segments = {} (1 to 400)", config.segments)));
        }
        let n_bodies = config.segments;
        if matches!(config.structure, Structure::Modal { .. }) && n_bodies != 1 {
            return Err(SimError::Config(format!(
                "segments = {n_bodies} with the modal body: it is one reference body (segments = 1), its modes carry the bending and its load quadrature is exact on the vehicle's tables"
            )));
        }
        let mut beam = beam_at(vehicle, t_s).ok_or_else(|| SimError::Config("the vehicle has no beam data".into()))?;
        let nozzle_k = nozzle_point_mass(vehicle, &beam)?;
        let nozzle_mass = {
            let p = beam.point_masses[nozzle_k];
            NozzleMass {
                mass_kg: p.mass_kg,
                cg_aft_of_pivot_m: p.eta_m - vehicle.geometry.pivot_station_m,
                pitch_inertia_kg_m2: p.pitch_inertia_kg_m2,
            }
        };
        let NozzleMass { mass_kg: m_n, cg_aft_of_pivot_m: x_n, pitch_inertia_kg_m2: j_n } = nozzle_mass;
        let mp = vehicle.mass_properties(t_s);
        let roll_total = (mp.ixx_kg_m2 - j_n).max(0.0);
        let mut chain = discretise(&beam, n_bodies, &[nozzle_k], roll_total, config.rotary_inertia);
        carry_data_pitch_inertia(&mut chain.segments, config.rotary_inertia, vehicle, t_s, nozzle_mass)?;
        beam.point_masses.clear();
        let s2 = config.bending_frequency_scale.powi(2);
        chain.joint_stiffness_n_m_rad.iter_mut().for_each(|k| *k *= s2);
        // damping: c = β k with β = 2 ζ₁ / ω₁ (ζ₁ of the data file at ω₁ of the
        // beam, both scaled by the dispersions); higher modes get ζ ω/ω₁. The modal body has no
        // chain joints to damp (one reference segment).
        let beta_s = match config.structure {
            Structure::SegmentChain => {
                let modes = crate::flex::bending_modes(vehicle, t_s)?;
                let (omega1, zeta1) = modes
                    .first()
                    .map(|m| {
                        (m.omega_rad_s * config.bending_frequency_scale, m.damping_ratio * config.bending_damping_scale)
                    })
                    .unwrap_or((1.0, 0.0));
                2.0 * zeta1 / omega1
            }
            Structure::Modal { .. } => 0.0,
        };

        let mut model = MultibodyModel::new(gravity_m_s2);
        let (y, z) = (Vector3::y(), Vector3::z());
        for (i, s) in chain.segments.iter().enumerate() {
            let inertia = segment_inertia(s);
            if i == 0 {
                model.add_body("segment0", None, Joint::free(), Xform::identity(), inertia)?;
            } else {
                let k = chain.joint_stiffness_n_m_rad[i - 1];
                let spring = SpringDamper { stiffness: [k; 2], damping: [beta_s * k; 2], q_rest: [0.0; 2] };
                let prev = chain.segments[i - 1];
                let joint = Joint::universal(y, z)?.with_spring(spring)?;
                let x_tree = Xform::translation(Vector3::new(prev.start_m - s.start_m, 0.0, 0.0));
                model.add_body(&format!("segment{i}"), Some(i - 1), joint, x_tree, inertia)?;
            }
        }
        let pivot_station = vehicle.geometry.pivot_station_m;
        let pivot_segment = segment_of(&chain, pivot_station);
        let pivot_in_segment_m = Vector3::new(chain.segments[pivot_segment].start_m - pivot_station, 0.0, 0.0);
        let imu_station = vehicle.geometry.imu_station_m;
        let modal = match (config.structure, table) {
            (Structure::SegmentChain, None) => None,
            (Structure::SegmentChain, Some(_)) => {
                return Err(SimError::Config("a modal table was given to a segment-chain launcher".into()))
            }
            (Structure::Modal { modes_per_plane }, table) => {
                let table = match table {
                    Some(t) => {
                        t.check_matches(vehicle, modes_per_plane, nozzle_k)?;
                        t
                    }
                    None => Arc::new(ModalTable::build(vehicle, modes_per_plane, nozzle_k)?),
                };
                let (pivot, imu) = (table.station(pivot_station), table.station(imu_station));
                let nose = table.station(chain.segments[0].start_m);
                let at = table.locate(t_s);
                let shapes =
                    table.joint_shapes(&pivot, at, config.bending_frequency_scale, config.bending_damping_scale);
                let node = model.add_body(
                    "pivot_node",
                    Some(pivot_segment),
                    Joint::modal(shapes)?,
                    Xform::translation(pivot_in_segment_m),
                    RigidInertia::new(0.0, Vector3::zeros(), Matrix3::zeros()),
                )?;
                let polar_kg = sections_roll_inertia(&table, at, config.rotary_inertia);
                Some(ModalBody { table, node, pivot, imu, nose, at, polar_kg })
            }
        };
        let (nozzle_parent, nozzle_x_tree) = match &modal {
            Some(m) => (m.node, Xform::identity()),
            None => (pivot_segment, Xform::translation(pivot_in_segment_m)),
        };
        let nozzle_inertia =
            RigidInertia::new(m_n, Vector3::new(-x_n, 0.0, 0.0), Matrix3::from_diagonal(&Vector3::new(j_n, j_n, j_n)));
        let joint = match config.nozzle {
            NozzleMount::Locked => Joint::fixed(),
            NozzleMount::Gimbal { omega_rad_s, damping_ratio } => {
                let j = j_n + m_n * x_n.powi(2);
                let k = j * omega_rad_s * omega_rad_s;
                let c = 2.0 * damping_ratio * j * omega_rad_s;
                Joint::universal(y, z)?.with_spring(SpringDamper {
                    stiffness: [k; 2],
                    damping: [c; 2],
                    q_rest: [0.0; 2],
                })?
            }
        };
        let nozzle = model.add_body("nozzle", Some(nozzle_parent), joint, nozzle_x_tree, nozzle_inertia)?;
        let no_beam = || SimError::Config("the vehicle has no beam data".into());
        let exclude = [nozzle_k];
        let moments_dry = segment_moments(&beam_with_fill(vehicle, 0.0).ok_or_else(no_beam)?, n_bodies, &exclude);
        let moments_full = segment_moments(&beam_with_fill(vehicle, 1.0).ok_or_else(no_beam)?, n_bodies, &exclude);
        let imu_segment = segment_of(&chain, imu_station);
        let imu_in_segment_m = Vector3::new(chain.segments[imu_segment].start_m - imu_station, 0.0, 0.0);
        Ok(Self {
            model,
            config,
            chain,
            nozzle,
            pivot_segment,
            pivot_in_segment_m,
            imu_segment,
            imu_in_segment_m,
            nozzle_mass,
            beta_s,
            stiffness_profile: [0.0; 3],
            modal,
            moments_dry,
            moments_full,
        })
    }

    /// Update the segment masses to flight time `t_s` (propellant burn; the
    /// segment cuts, stiffnesses and damping stay those of the build), and the modal body's
    /// modes to those of `t_s`. The
    /// moments are blended from the dry and full ones by the propellant fill,
    /// exact because they are linear in the line mass (the same segments as
    /// cutting `beam_at(t_s)` again, to rounding: see the tests).
    pub fn update_mass(&mut self, vehicle: &Vehicle, t_s: f64) -> Result<(), SimError> {
        vehicle.check_time(t_s)?;
        let fill =
            propellant_fill(vehicle, t_s).ok_or_else(|| SimError::Config("the vehicle has no beam data".into()))?;
        let roll_total = (vehicle.roll_inertia_kg_m2(t_s) - self.nozzle_mass.pitch_inertia_kg_m2).max(0.0);
        let moments: Vec<SegmentMoments> =
            self.moments_dry.iter().zip(&self.moments_full).map(|(d, f)| d.blend(f, fill)).collect();
        let mut segments = segments_from_moments(&moments, roll_total, self.config.rotary_inertia);
        carry_data_pitch_inertia(&mut segments, self.config.rotary_inertia, vehicle, t_s, self.nozzle_mass)?;
        for (i, s) in segments.iter().enumerate() {
            self.model.set_inertia(i, segment_inertia(s))?;
        }
        self.chain.segments = segments;
        if let Some(m) = self.modal.as_mut() {
            m.at = m.table.locate(t_s);
            m.polar_kg = sections_roll_inertia(&m.table, m.at, self.config.rotary_inertia);
            let (fs, ds) = (self.config.bending_frequency_scale, self.config.bending_damping_scale);
            let shapes = m.table.joint_shapes(&m.pivot, m.at, fs, ds);
            self.model.set_joint(m.node, Joint::modal(shapes)?)?;
        }
        Ok(())
    }

    /// Set the gimbal's servo rest angles to the actuator positions [δ, ε].
    pub fn set_gimbal_command(&mut self, angles_rad: [f64; 2]) -> Result<(), SimError> {
        Ok(self.model.set_spring_rest(self.nozzle, angles_rad)?)
    }

    /// Calibrate the joint stiffnesses to the beam's first three bending
    /// frequencies at `t_s` (times the frequency dispersion), on a twin with
    /// the nozzle locked (the beam's configuration), and apply the profile
    /// here. Returns the largest remaining relative error. One segment (the
    /// rigid launcher) is left as it is; 2 or 3 carry fewer than three bending
    /// modes per plane and are refused.
    ///
    /// The modal body takes its frequencies from the beam's own modes and has nothing to
    /// calibrate (0 returned; its match to the data file is measured in the tests).
    pub fn calibrate(&mut self, vehicle: &Vehicle, t_s: f64) -> Result<f64, SimError> {
        if self.modal.is_some() {
            return Ok(0.0);
        }
        match self.config.segments {
            1 => return Ok(0.0),
            n @ 2..=3 => {
                return Err(SimError::Config(format!(
                    "a {n}-segment chain has {} bending mode(s) per plane, the calibration matches three: use 1 segment (rigid) or at least 4",
                    n - 1
                )))
            }
            _ => {}
        }
        let twin_config = LauncherConfig { nozzle: NozzleMount::Locked, ..self.config };
        let mut twin = Launcher::build(vehicle, t_s, twin_config, Vector3::zeros())?;
        twin.stiffness_profile = self.stiffness_profile;
        let targets: Vec<f64> = crate::flex::bending_modes(vehicle, t_s)?
            .iter()
            .map(|m| m.omega_rad_s * self.config.bending_frequency_scale)
            .collect();
        let (c, worst) = super::modes::calibrate_stiffness(&mut twin, &targets)?;
        super::modes::apply_stiffness_profile(self, &c)?;
        Ok(worst)
    }

    /// Total mass of the built model, kg.
    pub fn mass_kg(&self) -> f64 {
        self.model.bodies().iter().map(|b| b.inertia.mass).sum()
    }
}
